"""``gesturedata retarget``: a recording in, a robot joint trajectory (parquet) out."""

from __future__ import annotations

from pathlib import Path

import click

from gesturedata.cli._common import emit_json, json_option

__all__ = ["command"]


@click.command("retarget")
@click.argument("path", type=click.Path(exists=True, path_type=Path))
@click.option(
    "-o",
    "--output",
    required=True,
    type=click.Path(dir_okay=False, path_type=Path),
    help="Trajectory parquet file to write (one row per frame: time, segment, one column a joint).",
)
@click.option("--robot", type=click.Choice(["pepper", "nao"]), default="pepper", show_default=True)
@click.option("--mirror", is_flag=True, help="Mirror imitation (robot facing the person).")
@click.option("--topic", help="Keypoint topic or channel to read (default: the one found).")
@click.option("--fps", type=float, help="Frame rate of files without timestamps (OpenPose JSON).")
@click.option(
    "--rate", "rate_hz", type=float, default=15.0, show_default=True, help="Output rate, Hz."
)
@click.option("--person", type=int, help="Speaker track index (default: picked automatically).")
@click.option(
    "--method",
    type=click.Choice(["closed-form", "pantilt"]),
    default="closed-form",
    show_default=True,
    help="Arm inverse kinematics.",
)
@click.option(
    "--solver",
    type=click.Choice(["limit-aware", "closed-form"]),
    default="limit-aware",
    show_default=True,
    help="Joint limits: the in-limit arm pose of least shape error, or clip each joint "
    "(closed-form, the behaviour before).",
)
@click.option("--salvage", is_flag=True, help="Read what is readable of a damaged recording.")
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
    salvage: bool,
    as_json: bool,
) -> None:
    """Turn the recording PATH into a robot joint trajectory written to -o TRAJECTORY.parquet."""
    from gesturedata.pipeline import recording_to_trajectory
    from gesturedata.trajectory_io import write_trajectory

    result = recording_to_trajectory(
        path,
        topic=topic,
        fps=fps,
        robot=robot,
        rate_hz=rate_hz,
        mirror=mirror,
        person=person,
        method=method.replace("-", "_"),
        solver=solver.replace("-", "_"),
        salvage=salvage,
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
            )
