"""``gesturedata convert``: recordings -> a unit-of-movement dataset folder."""

from __future__ import annotations

import sys
from pathlib import Path

import click

from gesturedata.cli._bvh_options import bvh_options, bvh_read_options
from gesturedata.cli._common import emit_json, json_option, quiet_option, rate_option, robot_option


@click.command("convert")
@click.argument("paths", nargs=-1, required=True, type=click.Path(path_type=Path))
@click.option(
    "--output",
    "-o",
    "out",
    required=True,
    type=click.Path(path_type=Path),
    help="Dataset folder to write.",
)
@click.option("--topic", default=None, help="Keypoint topic to read (default: found by type).")
@robot_option()
@rate_option(help="Dataset frame rate, Hz (also the sampling rate of Choregraphe .py exports).")
@click.option(
    "--unit-length",
    type=click.IntRange(min=1),
    default=4,
    show_default=True,
    help="Poses per unit of movement.",
)
@click.option(
    "--stride",
    type=click.IntRange(min=1),
    default=4,
    show_default=True,
    help="Frames between the starts of consecutive units.",
)
@click.option(
    "--fps",
    type=click.FloatRange(min=0, min_open=True),
    default=None,
    help="Frame rate of files without timestamps (OpenPose JSON folders), Hz.",
)
@click.option("--mirror", is_flag=True, help="Swap left and right (the robot mirrors the person).")
@click.option(
    "--speaker",
    "speakers",
    multiple=True,
    help="Speaker label per PATH, in order (default: the recording name).",
)
@click.option("--force", is_flag=True, help="Replace an existing dataset.")
@click.option("--strict", is_flag=True, help="Stop at the first file that fails.")
@click.option(
    "--jobs",
    "-j",
    type=click.IntRange(min=1),
    default=None,
    help="Worker processes (default: one per file, at most the CPU count).",
)
@click.option(
    "--moving-only", is_flag=True, help="Keep only moving stretches (needs gesture segmentation)."
)
@bvh_options
@quiet_option
@json_option
def command(
    paths: tuple[Path, ...],
    out: Path,
    topic: str | None,
    robot: str,
    rate_hz: float,
    unit_length: int,
    stride: int,
    fps: float | None,
    mirror: bool,
    speakers: tuple[str, ...],
    force: bool,
    strict: bool,
    jobs: int | None,
    moving_only: bool,
    units: str | None,
    up: str | None,
    mapping: Path | None,
    keep_tpose: bool,
    quiet: bool,
    as_json: bool,
) -> None:
    """Convert recordings (MCAP, ROS 1 bags, rosbag2 folders, OpenPose JSON folders, MediaPipe
    CSV, robot /joint_states recordings, Choregraphe animations, BVH files or folders of them)
    into one dataset folder of units of movement. Exit code 1 when any file failed (the others
    are converted)."""
    from tqdm import tqdm

    from gesturedata.dataset.conversion import convert

    bar = tqdm(
        total=len(paths),
        desc="convert",
        unit="file",
        file=sys.stderr,
        leave=False,
        disable=quiet or not sys.stderr.isatty(),
    )

    def tick(done: int, total: int, path: str) -> None:
        bar.set_postfix_str(Path(path).name, refresh=False)
        bar.update(1)

    try:
        summary = convert(
            list(paths),
            out,
            topic=topic,
            robot=robot,
            rate_hz=rate_hz,
            unit_length=unit_length,
            stride=stride,
            fps=fps,
            mirror=mirror,
            force=force,
            strict=strict,
            jobs=jobs,
            moving_only=moving_only,
            speakers=list(speakers) if speakers else None,
            progress=tick,
            read_options=bvh_read_options(units, up, mapping, keep_tpose),
        )
    finally:
        bar.close()
    doc = summary.to_dict()
    if as_json:
        emit_json(doc)
    else:
        click.echo(f"wrote {summary.out}")
        click.echo(
            f"  files {summary.files}, frames {summary.frames}, segments {summary.segments}, "
            f"units {summary.units}"
        )
        click.echo(
            f"  dropped frames {summary.dropped_frames} (pipeline), "
            f"{summary.dropped_tail_frames} (segment tails shorter than a unit)"
        )
        clipped = {j: n for j, n in summary.clipped_frames.items() if n}
        click.echo(
            "  clipped frames: "
            + (", ".join(f"{j} {n}" for j, n in clipped.items()) if clipped else "none")
        )
    for path, reason in summary.skipped:
        click.echo(f"skipped: {path}: {reason}", err=True)
    for path, reason in summary.failures:
        click.echo(f"failed: {path}: {reason}", err=True)
    if summary.failures:
        sys.exit(1)
