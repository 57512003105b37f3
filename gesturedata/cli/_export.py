"""``gesturedata export``: a dataset folder -> NumPy .npz, CSV or the LeRobot v3 layout; a dataset
or a trajectory -> a robot (Choregraphe .qianim, ROS 2 MCAP, ROS 1 bag, NAOqi script)."""

from __future__ import annotations

from pathlib import Path
from typing import TypedDict

import click

from gesturedata.cli._common import (
    choice_option,
    emit_json,
    force_option,
    json_option,
    output_option,
    refuse_existing,
    robot_option,
)

_LEARNING = ("npz", "csv", "lerobot")
_ROBOT = ("qianim", "ros2", "ros1", "naoqi")


class _RobotExportDocument(TypedDict):
    """``export --json`` for a robot format: the files written, the robot and its rate (Hz),
    what one item holds, the counts, the values the limits changed (``position_clipped`` and
    ``velocity_limited`` per joint, ``total``) and the source (``path``, ``kind``, ``sha256``)."""

    format: str
    out: str
    files: list[str]
    robot: str
    rate_hz: float
    per: str
    items: int
    frames: int
    limits: dict[str, dict[str, int] | int]
    source: dict[str, str]


@click.command("export")
@click.argument("dataset", type=click.Path(path_type=Path))
@click.option(
    "--to",
    "fmt",
    required=True,
    type=click.Choice([*_LEARNING, *_ROBOT]),
    help="npz: units array for training code; csv: one row per frame; lerobot: the "
    "LeRobot v3 dataset layout (a folder); qianim: Choregraphe animations (a folder); ros2: an "
    "MCAP file (JointTrajectory + JointState, CDR); ros1: a ROS 1 bag; naoqi: an ALMotion "
    "script (.py) and its data (.json).",
)
@output_option(
    "File (npz, csv, ros2 .mcap, ros1 .bag, naoqi .py) or folder (lerobot, qianim) to write."
)
@click.option("--keypoints", is_flag=True, help="csv: also write the human keypoint columns.")
@robot_option(
    default=None,
    help="Robot exports: the target robot (default: the data's); another robot's data is refused.",
)
@choice_option(
    "--per",
    choices=["sequence", "recording"],
    default="sequence",
    help="qianim, naoqi: one animation per unit sequence (a segment of a recording) or per "
    "recording. ros1/ros2 always hold one JointTrajectory per unit sequence.",
)
@click.option(
    "--timeline-fps",
    "timeline_fps",
    type=click.IntRange(1, 1000),
    default=None,
    help="qianim: the Choregraphe timeline's frames per second, a whole number (default: the "
    "data's rate when it is one, else 25, Choregraphe's default); another rate resamples the "
    "data linearly.",
)
@force_option
@json_option
def command(
    dataset: Path,
    fmt: str,
    out: Path,
    keypoints: bool,
    robot: str | None,
    per: str,
    timeline_fps: int | None,
    force: bool,
    as_json: bool,
) -> None:
    """Export DATASET (written by `gesturedata convert` or `generate`; for the robot formats
    also a trajectory .parquet written by `gesturedata retarget`)."""
    if fmt in _ROBOT:
        _robot_export(dataset, fmt, out, robot, per, timeline_fps, force, as_json)
        return
    from gesturedata.dataset.export import export_csv, export_npz
    from gesturedata.dataset.folder import read_dataset
    from gesturedata.dataset.lerobot import export_lerobot

    refuse_existing(out, force)
    ds = read_dataset(dataset)
    if fmt == "npz":
        path = export_npz(ds, out)
    elif fmt == "csv":
        path = export_csv(ds, out, keypoints=keypoints)
    else:
        path = export_lerobot(ds, out, force=force)
    doc = {
        "format": fmt,
        "out": str(path),
        "units": ds.units.n_units,
        "frames": ds.frames.height,
        "recordings": len(ds.recording_names()),
    }
    if as_json:
        emit_json(doc)
    else:
        click.echo(f"wrote {path} ({fmt}: {doc['units']} units, {doc['frames']} frames)")


def _robot_export(
    source: Path,
    fmt: str,
    out: Path,
    robot: str | None,
    per: str,
    fps: int | None,
    force: bool,
    as_json: bool,
) -> None:
    from gesturedata.robot_export import export_robot, load_source

    targets = [out, out.with_suffix(".json")] if fmt == "naoqi" and out.suffix == ".py" else [out]
    refuse_existing(targets, force)
    src = load_source(source, robot=robot)
    result = export_robot(fmt, src, out, per=per, fps=fps, force=force)
    doc: _RobotExportDocument = {
        "format": fmt,
        "out": str(result.path),
        "files": [str(f) for f in result.files],
        "robot": result.robot,
        "rate_hz": result.rate_hz,
        "per": result.per,
        "items": result.items,
        "frames": result.frames,
        "limits": result.limits,
        "source": result.metadata["source"],
    }
    if as_json:
        emit_json(doc)
        return
    what = {"qianim": "animations", "naoqi": "motions"}.get(fmt, "trajectory messages")
    click.echo(
        f"wrote {result.path} ({fmt}: {result.items} {what}, one per "
        f"{'unit sequence' if result.per == 'sequence' else 'recording'}, {result.frames} "
        f"frames; {result.robot} at {result.rate_hz:g} Hz; {result.limits['total']} values "
        "changed by the robot's limits)"
    )
