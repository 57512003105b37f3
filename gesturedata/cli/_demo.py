"""``gesturedata demo``: write the deterministic demo recordings."""

from __future__ import annotations

import time
from pathlib import Path

import click

from gesturedata.cli._common import (
    emit_json,
    force_option,
    json_option,
    output_option,
    refuse_existing,
    seed_option,
)


@click.command("demo")
@output_option(
    "Folder to write the demo recordings into (its demo files are replaced with --force).",
    dest="out_dir",
    path_type=click.Path(file_okay=False, path_type=Path),
    default=Path("recordings"),
)
@seed_option("Seed of every random choice; the same seed gives byte-identical files.")
@click.option(
    "--duration",
    "duration_s",
    type=click.FloatRange(20.0, 3600.0),
    default=120.0,
    show_default=True,
    help="Length of each recording, seconds.",
)
@click.option(
    "--if-missing",
    is_flag=True,
    help="Do nothing when every demo file already exists in the folder (else write them all).",
)
@force_option
@json_option
def command(
    out_dir: Path, seed: int, duration_s: float, if_missing: bool, force: bool, as_json: bool
) -> None:
    """Write the demo recordings: a ROS 2 MCAP, a ROS 1 bag and an OpenPose JSON folder of three
    synthetic speakers making beat gestures (with real captures' faults), and a Pepper
    /joint_states MCAP. See recordings/README.md."""
    from gesturedata.demo import DEMO_FILES, missing_files, write_demo

    missing = missing_files(out_dir)
    if not if_missing:
        refuse_existing([out_dir / n for n in DEMO_FILES], force)
    if if_missing and not missing:
        doc = {"output": str(out_dir), "written": [], "skipped": True, "seconds": 0.0}
        if as_json:
            emit_json(doc)
        else:
            click.echo(f"demo recordings already in {out_dir}; nothing to do")
        return
    t0 = time.perf_counter()
    paths = write_demo(out_dir, seed=seed, duration_s=duration_s)
    seconds = time.perf_counter() - t0
    if as_json:
        emit_json(
            {
                "output": str(out_dir),
                "written": [str(p) for p in paths],
                "skipped": False,
                "seed": seed,
                "duration_s": duration_s,
                "seconds": round(seconds, 3),
            }
        )
        return
    for p in paths:
        click.echo(str(p))
    click.echo(
        f"wrote {len(paths)} demo files to {out_dir} in {seconds:.1f} s (seed {seed})", err=True
    )
