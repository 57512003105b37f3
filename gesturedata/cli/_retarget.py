"""``gesturedata retarget``: a recording in, a robot joint trajectory (parquet) out."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import click

from gesturedata.cli._common import (
    choice_option,
    emit_json,
    force_option,
    fps_option,
    json_option,
    method_option,
    output_option,
    rate_option,
    refuse_existing,
    robot_option,
)
from gesturedata.cli._reader_options import reader_options
from gesturedata.cli._velocity_options import retarget_params, velocity_options

if TYPE_CHECKING:
    from gesturedata.ingest import ReadOptions

__all__ = ["command"]


@click.command("retarget")
@click.argument("path", type=click.Path(exists=True, path_type=Path))
@output_option(
    "Trajectory parquet file to write (one row per frame: time, segment, one column a joint).",
    dest="output",
    path_type=click.Path(dir_okay=False, path_type=Path),
)
@robot_option()
@click.option("--mirror", is_flag=True, help="Mirror imitation (robot facing the person).")
@click.option("--topic", help="Keypoint topic or channel to read (default: the one found).")
@fps_option()
@rate_option()
@click.option(
    "--person",
    type=click.IntRange(min=0),
    help="Speaker track index (default: picked automatically).",
)
@method_option()
@choice_option(
    "--solver",
    choices=["limit-aware", "closed-form"],
    default="limit-aware",
    help="Joint limits: the in-limit arm pose of least shape error, or clip each joint "
    "(closed-form, the behaviour before).",
)
@velocity_options
@click.option("--salvage", is_flag=True, help="Read what is readable of a damaged recording.")
@reader_options
@force_option
@json_option
def command(
    path: Path,
    output: Path,
    robot: str,
    mirror: bool,
    topic: str | None,
    fps: float | None,
    rate_hz: float,
    person: int | None,
    method: str,
    solver: str,
    velocity: str,
    reach_sweeps: int,
    salvage: bool,
    read_options: ReadOptions,
    force: bool,
    as_json: bool,
) -> None:
    """Turn the recording PATH into a robot joint trajectory written to -o TRAJECTORY.parquet."""
    from gesturedata.dataset.trajectory_io import write_trajectory
    from gesturedata.normalize import NormalizeParams
    from gesturedata.pipeline import PipelineOptions, recording_to_trajectory
    from gesturedata.retarget import RetargetParams

    refuse_existing(output, force)
    options = PipelineOptions(
        salvage=salvage,
        read=read_options,
        normalize=NormalizeParams(person=person),
        method=method.replace("-", "_"),
        solver=solver.replace("-", "_"),
        retarget=RetargetParams.from_overrides(retarget_params(velocity, reach_sweeps)),
    )
    result = recording_to_trajectory(
        path, options, topic=topic, fps=fps, robot=robot, rate_hz=rate_hz, mirror=mirror
    )
    write_trajectory(result.trajectory, output)
    summary = {**result.summary, "output": str(output)}
    if as_json:
        emit_json(summary)
        return
    clipped = sum(summary["clipped_frames"].values())
    click.echo(
        f"{output}: {summary['frames']} frames of {len(summary['joints'])} {summary['robot']} "
        f"joints at {summary['rate_hz']:.3g} Hz, {summary['segments']} segments, "
        f"{summary['duration_s']:.1f} s; {summary['dropped_frames']} input frames dropped, "
        f"{clipped} joint values clipped to limits"
    )
    for side, se in (summary.get("shape_error") or {}).items():
        if se["frames"]:
            click.echo(
                f"  {side} arm shape error (deg, median / 95th pct): upper arm "
                f"{se['upper_arm_deg']['median']:.1f} / {se['upper_arm_deg']['p95']:.1f}, forearm "
                f"{se['forearm_deg']['median']:.1f} / {se['forearm_deg']['p95']:.1f}; "
                f"{100 * se['at_limit_fraction']:.0f} % of frames at a joint limit"
                + ("; depth monocular (image landmarks lifted)" if se.get("depth") else "")
            )
            fin, add = se.get("final_deg"), se.get("velocity_added_deg")
            if fin and add and fin.get("max") is not None:
                click.echo(
                    f"    played (larger of the two, median / 95th pct / max): "
                    f"{fin['median']:.1f} / {fin['p95']:.1f} / {fin['max']:.1f}; added by the "
                    f"velocity stage: {add['median']:.1f} / {add['p95']:.1f} / {add['max']:.1f}"
                )
