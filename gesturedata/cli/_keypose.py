"""``gesturedata keypose``: key-posture imitation of a trajectory or a dataset (De Silva et al.)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, TypedDict

import click

from gesturedata.cli._common import (
    emit_json,
    force_option,
    json_option,
    output_option,
    refuse_existing,
    seed_option,
)

if TYPE_CHECKING:
    from gesturedata.keypose import KeyPoseResult

__all__ = ["command"]


class _ImitateOptions(TypedDict):
    """Keyword arguments of :func:`gesturedata.keypose.imitate` (also recorded in the written
    dataset's ``params.keypose``): the similarity threshold, the read-out's ε and seed, and
    whether the robot's limits apply."""

    threshold: float
    epsilon: float
    seed: int
    limits: bool


@click.command("keypose")
@click.argument("path", type=click.Path(exists=True, path_type=Path))
@output_option(
    "Regenerated motion: a trajectory parquet file for a trajectory input, a dataset "
    "folder for a dataset input.",
    dest="output",
)
@click.option(
    "--threshold",
    type=click.FloatRange(min=0.0, max=2.0, max_open=True),
    default=0.8,
    show_default=True,
    help="Candidate threshold on eq. 1 over consecutive posture changes, in [0, 2).",
)
@click.option(
    "--epsilon",
    type=click.FloatRange(min=0.0, max=1.0),
    default=0.0,
    show_default=True,
    help="ε of the read-out, in [0, 1].",
)
@seed_option("Seed of the read-out.")
@click.option("--no-limits", is_flag=True, help="Do not apply the robot's limits.")
@force_option
@json_option
def command(
    path: Path,
    output: Path,
    threshold: float,
    epsilon: float,
    seed: int,
    no_limits: bool,
    force: bool,
    as_json: bool,
) -> None:
    """Pick the key postures of PATH (trajectory parquet or dataset) and regenerate its motion."""
    from gesturedata.keypose import imitate

    refuse_existing(output, force)
    opts: _ImitateOptions = {
        "threshold": threshold,
        "epsilon": epsilon,
        "seed": seed,
        "limits": not no_limits,
    }
    from_dataset = path.is_dir()
    per: dict[str, KeyPoseResult] = {}
    if from_dataset:
        from gesturedata.dataset.folder import DatasetRecording, read_dataset, write_dataset

        ds = read_dataset(path)
        recs = []
        speakers = {r["name"]: r["speaker"] for r in ds.manifest.get("recordings", [])}
        for name, traj in ds.trajectories().items():
            res = imitate(traj, **opts)
            per[name] = res
            speaker = str(speakers.get(name, name))
            recs.append(
                DatasetRecording(
                    name=name,
                    speaker=speaker,
                    trajectory=res.trajectory,
                    source={"path": str(path), "format": "gesturedata.dataset"},
                )
            )
        manifest = ds.manifest
        write_dataset(
            output,
            recs,
            unit_length=int(manifest.get("unit_length", 4)),
            stride=int(manifest.get("stride", 4)),
            params={"keypose": opts, "source_dataset": str(path)},
            force=force,
        )
    else:
        from gesturedata.dataset.trajectory_io import read_trajectory, write_trajectory

        res = imitate(read_trajectory(path), **opts)
        write_trajectory(res.trajectory, output)
        per[path.name] = res
    if as_json:
        summaries = {name: r.summary() for name, r in per.items()}
        if from_dataset:
            emit_json({"input": str(path), "output": str(output), "recordings": summaries})
        else:
            emit_json({"input": str(path), "output": str(output), **summaries[path.name]})
        return
    for name, r in per.items():
        s = r.summary()
        worst = max(s["rmse_per_joint_rad"].items(), key=lambda kv: kv[1])
        click.echo(
            f"{name}: {s['key_postures']} key postures of {s['frames']} frames "
            f"({s['keys_per_second']:.2f} per s, {s['candidates']} candidates); jerk "
            f"{s['jerk_before_rad_s3']:.1f} -> {s['jerk_after_rad_s3']:.1f} rad/s^3; "
            f"largest RMS error {worst[1]:.3f} rad ({worst[0]})"
        )
    click.echo(f"wrote {output}")
