"""Write a rerun ``.rrd`` audit of a dataset folder or of one recording.

For each recording (a dataset's recordings, or the one recording given), under the entity prefix
``/{name}``:

``/{name}/world/human``
    The normalised human 3-D skeleton (body frame, m; points coloured by confidence, bones, hands
    included).
``/{name}/world/robot``
    The robot's forward-kinematics stick figure (torso frame, m), set beside the human
    (``ROBOT_OFFSET_M``, to the person's right).
``/{name}/joints/{group}/...``
    Joint series per group with limits, clipping markers and unit starts
    (:mod:`gesturedata.audit.joints`).
``/{name}/image/people``
    For a raw 2-D recording: every detected person's skeleton in image coordinates.

Timelines: ``time`` (s from the recording start) and ``frame`` (resampled frame index; the raw
2-D skeletons use ``time`` and ``raw_frame``). The blueprint (:func:`audit_blueprint`) has one tab
per recording, laid out from the data: the person and the robot side by side in one 3-D view
from the front, the joint curves below; the recordings of people come first and the first
of them is open. Open the file with ``rerun FILE.rrd``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from gesturedata.audit.joints import GROUP_TITLES, log_joint_series
from gesturedata.audit.skeleton import (
    ROBOT_BONES,
    ROBOT_POINTS,
    SkeletonStyle,
    log_skeleton_2d,
    log_skeleton_3d,
    robot_skeleton,
    time_columns,
)
from gesturedata.dataset.units import unit_starts
from gesturedata.errors import AuditError
from gesturedata.ingest import ReadOptions
from gesturedata.layouts import bones, layout_points
from gesturedata.types import JointTrajectory, KeypointSequence, PeopleSequence
from gesturedata.util.files import atomic_file

__all__ = [
    "ROBOT_OFFSET_M",
    "AuditItem",
    "audit_blueprint",
    "log_recording",
    "write_audit",
    "write_items",
]

ROBOT_OFFSET_M = (0.0, -0.9, 0.0)
"""Where the robot stick figure stands relative to the human skeleton, m (body frame)."""

APPLICATION_ID = "gesturedata_audit"


@dataclass(frozen=True, eq=False)
class AuditItem:
    """One recording to audit.

    Attributes
    ----------
    name
        Recording name (the entity prefix, sanitised).
    trajectory
        (T, J) joint trajectory.
    keypoints
        Normalised body-frame 3-D keypoints on the trajectory's frames, or None.
    raw
        Raw keypoints as read (2-D ones are drawn in image coordinates), or None.
    unit_length, stride
        Unit cutting parameters for the unit-start markers, frames.
    """

    name: str
    trajectory: JointTrajectory
    keypoints: KeypointSequence | None = None
    raw: PeopleSequence | None = None
    unit_length: int = 4
    stride: int = 4


def _entity_name(name: str) -> str:
    clean = "".join(c if c.isalnum() or c in "-_" else "_" for c in name)
    return clean or "recording"


def log_recording(rec: rr.RecordingStream, item: AuditItem, *, robot: str) -> dict[str, Any]:
    """Log one recording's skeletons and joint series to ``rec``.

    Returns
    -------
    dict
        What was logged (``prefix``, ``groups``, ``has_human``, ``has_image``), for the
        blueprint.
    """
    from gesturedata.robots import get_robot

    prefix = f"/{_entity_name(item.name)}"
    traj = item.trajectory
    model = get_robot(robot)
    frames = np.arange(traj.n_frames, dtype=np.int64)
    idx = time_columns(traj.times, frames)
    has_human = False
    kp = item.keypoints
    if kp is not None and kp.n_frames and kp.points.shape[-1] == 3:
        pts, conf = _on_frames(kp, traj.times)
        log_skeleton_3d(
            rec,
            f"{prefix}/world/human",
            pts,
            bones(kp.layout),
            idx,
            confidence=conf,
            labels=layout_points(kp.layout),
        )
        has_human = True
    fk_joints = tuple(j for j in traj.joints if j in model.unit_joints)
    if fk_joints and traj.n_frames:
        fk = model.forward_kinematics(
            traj.q[:, [traj.joints.index(j) for j in fk_joints]], fk_joints
        )
        log_skeleton_3d(
            rec,
            f"{prefix}/world/robot",
            robot_skeleton(fk),
            ROBOT_BONES,
            idx,
            labels=ROBOT_POINTS,
            style=SkeletonStyle(color=(250, 140, 20), offset_m=ROBOT_OFFSET_M, radius_m=0.012),
        )
    lower, upper = _limits(model, traj.joints)
    starts, _ = unit_starts(traj.segment_ids(), length=item.unit_length, stride=item.stride)
    groups = log_joint_series(rec, prefix, traj, lower=lower, upper=upper, unit_starts=starts)
    has_image = False
    raw = item.raw
    if raw is not None and raw.n_frames and raw.points.shape[-1] == 2:
        raw_idx = [
            rr.TimeColumn("time", duration=raw.times),
            rr.TimeColumn("raw_frame", sequence=np.arange(raw.n_frames)),
        ]
        log_skeleton_2d(
            rec, f"{prefix}/image/people", raw.points, raw.confidence, bones(raw.layout), raw_idx
        )
        has_image = True
    return {
        "prefix": prefix,
        "name": item.name,
        "groups": groups,
        "has_human": has_human,
        "has_image": has_image,
    }


def _limits(model: Any, joints: Sequence[str]) -> tuple[Any, Any]:
    """(J,) lower and upper limits; NaN for a joint the model does not have."""
    lower = np.full(len(joints), np.nan)
    upper = np.full(len(joints), np.nan)
    known = [j for j in joints if j in model.joints]
    if known:
        lo, hi, _ = model.limits(tuple(known))
        for k, j in enumerate(known):
            lower[joints.index(j)], upper[joints.index(j)] = lo[k], hi[k]
    return lower, upper


def _on_frames(kp: KeypointSequence, times: np.ndarray[Any, Any]) -> tuple[Any, Any]:
    from gesturedata.dataset import keypoints_on_frames

    return keypoints_on_frames(kp, times)


EYE_POSITION_M = (3.2, -0.45, -0.1)
"""Where the 3-D view's camera starts, body frame (m): in front of the person and the robot
beside them, at chest height, far enough to see both from head to feet."""
EYE_TARGET_M = (0.0, -0.45, -0.45)
"""What it looks at: between the person and the robot, at about hip height (m)."""


def audit_blueprint(logged: Sequence[dict[str, Any]]) -> rrb.Blueprint:
    """The viewer layout derived from what was logged: per recording, the person (3-D keypoints)
    and the robot side by side in one 3-D view seen from the front (and the image when there is
    one) on top, one time-series panel per joint group below; several recordings become tabs,
    the recordings of people first and the first of them open."""
    tabs = []
    ordered = [i for i in logged if i["has_human"]] + [i for i in logged if not i["has_human"]]
    for info in ordered:
        p = info["prefix"]
        eye = rrb.archetypes.EyeControls3D(
            position=EYE_POSITION_M, look_target=EYE_TARGET_M, eye_up=(0.0, 0.0, 1.0)
        )
        title = "person and robot (3-D)" if info["has_human"] else "robot (3-D)"
        left: list[Any] = [rrb.Spatial3DView(origin=f"{p}/world", name=title, eye_controls=eye)]
        if info["has_image"]:
            left.append(rrb.Spatial2DView(origin=f"{p}/image", name="raw 2-D keypoints"))
        series = [
            rrb.TimeSeriesView(
                origin=f"{p}/joints/{g}",
                name=f"{GROUP_TITLES[g]} (rad; hands 0-1)"
                if g == "hands"
                else f"{GROUP_TITLES[g]} (rad)",
            )
            for g in info["groups"]
        ]
        layout = rrb.Vertical(
            rrb.Horizontal(*left), rrb.Horizontal(*series), row_shares=[3, 2], name=info["name"]
        )
        tabs.append(layout)
    root = tabs[0] if len(tabs) == 1 else rrb.Tabs(*tabs, name="recordings", active_tab=0)
    return rrb.Blueprint(root, rrb.TimePanel(timeline="time"), collapse_panels=False)


def _items_from_source(
    source: Path,
    robot: str | None,
    topic: str | None,
    fps: float | None,
    read_options: ReadOptions | None = None,
) -> tuple[list[AuditItem], str]:
    if source.is_dir() and (source / "manifest.json").is_file():
        from gesturedata.dataset.folder import read_dataset

        ds = read_dataset(source, check_sources=False)
        ds_robot = str(ds.manifest["robot"])
        if robot is not None and robot != ds_robot:
            raise AuditError(
                f"dataset {source} holds {ds_robot} joints; audit it with --robot {ds_robot} "
                f"(or leave --robot out), not {robot}",
                path=source,
                field="robot",
                value=robot,
            )
        length, stride = int(ds.manifest["unit_length"]), int(ds.manifest["stride"])
        items = [
            AuditItem(name, ds.trajectory(name), ds.keypoints(name), None, length, stride)
            for name in ds.recording_names()
        ]
        return items, ds_robot
    if not source.exists():
        raise AuditError(
            f"{source} does not exist; give a recording or a dataset folder", path=source
        )
    if source.is_file() and source.suffix.lower() == ".parquet":
        # a joint trajectory (`gesturedata retarget`, `speak`, `keypose` output): robot only
        from gesturedata.dataset.trajectory_io import read_trajectory

        traj = read_trajectory(source)
        traj_robot = traj.robot or robot or "pepper"
        if robot is not None and traj.robot and robot != traj.robot:
            raise AuditError(
                f"trajectory {source} holds {traj.robot} joints; audit it with --robot "
                f"{traj.robot} (or leave --robot out), not {robot}",
                path=source,
                field="robot",
                value=robot,
            )
        return [AuditItem(source.stem, traj)], traj_robot
    from gesturedata.pipeline import PipelineOptions, recording_to_trajectory

    robot = robot or "pepper"
    opts = PipelineOptions(read=read_options) if read_options is not None else None
    res = recording_to_trajectory(source, opts, topic=topic, fps=fps, robot=robot)
    name = source.name if source.is_dir() or not source.suffix else source.stem
    return [AuditItem(name, res.trajectory, res.keypoints, res.raw)], robot


def write_audit(
    source: str | Path,
    out_rrd: str | Path,
    *,
    robot: str | None = None,
    topic: str | None = None,
    fps: float | None = None,
    read_options: ReadOptions | None = None,
) -> Path:
    """Write a rerun recording of a dataset folder or one recording (contents in the module
    docstring), with its blueprint.

    Parameters
    ----------
    source
        Dataset folder (``manifest.json`` inside), a joint-trajectory ``.parquet`` file (robot
        only), or a recording the pipeline reads.
    out_rrd
        ``.rrd`` file to write (atomically; replaced if present).
    robot
        Robot model (default: the dataset's robot, else ``"pepper"``).
    topic, fps
        For a recording: keypoint topic, and frame rate when the file has no timestamps, Hz.
    read_options
        For a recording: further :func:`gesturedata.ingest.read` options
        (:class:`~gesturedata.ingest.ReadOptions`: BVH ``units``, ``up``, ``mapping``,
        ``keep_tpose``; MediaPipe image landmarks).

    Returns
    -------
    Path
        ``out_rrd``.

    Raises
    ------
    AuditError
        When the source is missing or the robot does not match the dataset's.
    """
    items, robot_name = _items_from_source(Path(source), robot, topic, fps, read_options)
    return write_items(items, out_rrd, robot=robot_name, recording_id=f"audit-{Path(source).name}")


def write_items(
    items: Sequence[AuditItem],
    out_rrd: str | Path,
    *,
    robot: str = "pepper",
    recording_id: str = "audit",
) -> Path:
    """Write an audit of in-memory recordings (e.g. generated motion) to ``out_rrd``."""
    out = Path(out_rrd)
    with atomic_file(out) as tmp:
        rec = rr.RecordingStream(APPLICATION_ID, recording_id=recording_id)
        try:
            rec.save(tmp)
            logged = [log_recording(rec, item, robot=robot) for item in items]
            rec.send_blueprint(audit_blueprint(logged), make_active=True, make_default=True)
            rec.flush()
        except (ValueError, TypeError) as err:
            raise AuditError(f"rerun could not log the audit: {err}", path=out) from err
        finally:
            rec.disconnect()
    return out
