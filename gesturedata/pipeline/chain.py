"""From a recording to a robot joint trajectory: ingest → normalise → retarget.

:func:`recording_to_trajectory` is what ``gesturedata retarget`` runs and what the dataset stage
calls per recording. A recording with keypoints is normalised (:func:`gesturedata.normalize.
normalize`) and retargeted (:func:`gesturedata.retarget.retarget`); a recording with only robot
joint states (``/joint_states``) is resampled to the output rate as it is.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from gesturedata.errors import DroppedFramesWarning, GestureDataError, RetargetError
from gesturedata.ingest import read
from gesturedata.normalize import normalize
from gesturedata.pipeline.pipeline_options import PipelineOptions
from gesturedata.retarget import retarget
from gesturedata.robots import KNOWN_ROBOTS, get_robot
from gesturedata.types import (
    DEFAULT_RATE_HZ,
    JointTrajectory,
    KeypointSequence,
    PeopleSequence,
    Recording,
)
from gesturedata.util.files import sha256_path
from gesturedata.util.trajectory import resample_trajectory

__all__ = ["PipelineResult", "recording_to_trajectory", "shape_error_of", "summarize"]


@dataclass(frozen=True, eq=False)
class PipelineResult:
    """What :func:`recording_to_trajectory` produced.

    Attributes
    ----------
    trajectory
        The robot joint trajectory at ``rate_hz`` (rad; hands 0 … 1), with segments.
    keypoints
        The normalised speaker keypoints (body frame, metres) the trajectory was retargeted from,
        or None for a joint-state recording.
    raw
        The keypoints as read (all people), or None.
    recording
        The recording as read.
    summary
        JSON-ready summary (see :func:`summarize`).
    """

    trajectory: JointTrajectory
    keypoints: KeypointSequence | None
    raw: PeopleSequence | None
    recording: Recording
    summary: dict[str, Any]


def _step_total(steps: tuple[dict[str, Any], ...], key: str) -> int:
    return int(sum(int(s.get(key, 0) or 0) for s in steps))


def _retarget_step(traj: JointTrajectory) -> dict[str, Any]:
    return next((s for s in reversed(traj.provenance.steps) if s.get("step") == "retarget"), {})


def shape_error_of(traj: JointTrajectory) -> dict[str, Any] | None:
    """The per-arm shape error the retarget step recorded (None where there was none)."""
    out: dict[str, Any] | None = _retarget_step(traj).get("shape_error")
    return out


def summarize(
    traj: JointTrajectory, keypoints: KeypointSequence | None, rec: Recording
) -> dict[str, Any]:
    """Summary of a pipeline run.

    Keys: ``source`` (path, format, sha256, topic), ``robot``, ``joints``, ``frames``,
    ``segments``, ``rate_hz``, ``duration_s`` (frames / rate, s), ``span_s`` (last − first time,
    s), ``person``, ``dropped_frames`` (frames dropped for long gaps of the arms or torso),
    ``clipped_frames`` (per joint: frames a position or velocity limit changed), ``shape_error``
    (per arm, :func:`gesturedata.retarget.shape.summary`; None for a joint-state recording),
    ``solver_counts`` (per arm: constrained, not converged and fallback frames), ``counts`` (what
    the reader and each normalisation step fixed, masked or filled) and ``steps`` (every step
    with its parameters).
    """
    prov = keypoints.provenance if keypoints is not None else traj.provenance
    sha = prov.sha256
    if not sha and Path(rec.path).exists():
        sha = sha256_path(rec.path)
    seg = traj.segment_ids()
    rate = float(traj.rate_hz()) if traj.n_frames > 1 else float("nan")
    clipped = (
        {j: int(n) for j, n in zip(traj.joints, traj.clipped.sum(axis=0), strict=True)}
        if traj.clipped is not None
        else dict.fromkeys(traj.joints, 0)
    )
    steps = traj.provenance.steps
    counts: dict[str, int] = {f"read.{k}": int(v) for k, v in rec.counts.items()}
    for key in (
        "masked_points",
        "no_depth_points",
        "missing_torso_frames",
        "degenerate_frames",
        "filled_points",
        "dropped_frames",
    ):
        if any(key in s for s in steps):
            counts[key] = _step_total(steps, key)
    return {
        "source": {
            "path": str(rec.path),
            "format": rec.format,
            "sha256": sha,
            "topic": prov.topic,
        },
        "robot": traj.robot,
        "joints": list(traj.joints),
        "frames": traj.n_frames,
        "segments": len(np.unique(seg)) if traj.n_frames else 0,
        "rate_hz": rate,
        "duration_s": float(traj.n_frames / rate) if np.isfinite(rate) and rate > 0 else 0.0,
        "span_s": float(traj.times[-1] - traj.times[0]) if traj.n_frames else 0.0,
        "person": keypoints.person if keypoints is not None else None,
        "dropped_frames": _step_total(steps, "dropped_frames"),
        "clipped_frames": clipped,
        "shape_error": shape_error_of(traj),
        "solver_counts": _retarget_step(traj).get("solver_counts"),
        "counts": counts,
        "steps": list(steps),
    }


def recording_to_trajectory(
    source: str | Path | Recording,
    options: PipelineOptions | None = None,
    *,
    topic: str | None = None,
    fps: float | None = None,
    robot: str = "pepper",
    rate_hz: float = DEFAULT_RATE_HZ,
    mirror: bool = False,
) -> PipelineResult:
    """Read a recording (or take one already read) and turn it into a robot joint trajectory.

    Parameters
    ----------
    source
        A recording path (MCAP, ROS 1 bag, rosbag2 folder, OpenPose JSON folder, MediaPipe CSV)
        or a :class:`~gesturedata.types.Recording` from :func:`gesturedata.ingest.read`.
    options
        The stages' options (:class:`~gesturedata.pipeline.PipelineOptions`: salvage and
        further reader options, normalisation parameters, arm method, solver and retarget
        parameters); default all at their defaults.
    topic, fps
        Passed to :func:`gesturedata.ingest.read` (ignored for a ``Recording``).
    robot
        ``"pepper"`` or ``"nao"``.
    rate_hz
        Output frame rate, Hz.
    mirror
        Mirror imitation (swap left and right).

    Returns
    -------
    PipelineResult

    Raises
    ------
    GestureDataError
        From each stage; a recording with neither keypoints nor joint states is an error that
        says what the file holds.
    """
    opts = options if options is not None else PipelineOptions()
    if isinstance(source, Recording):
        rec = source
    else:
        rec = read(source, opts.read, topic=topic, fps=fps, salvage=opts.salvage)
    if rec.people is None:
        if rec.joints is None:
            raise GestureDataError(
                f"{rec.path} holds neither keypoints nor joint states; pass --topic with a "
                "keypoint topic (run `gesturedata inspect` to list them)",
                path=rec.path,
                field="topic",
            )
        joints = replace(rec.joints, robot=_joint_state_robot(rec.joints, robot, rec.path))
        traj = resample_trajectory(_fill_joint_gaps(joints), rate_hz)
        return PipelineResult(traj, None, None, rec, summarize(traj, None, rec))
    keypoints = normalize(rec, opts.normalize, rate_hz=rate_hz)
    traj = retarget(
        keypoints,
        robot=robot,
        mirror=mirror,
        method=opts.method,
        solver=opts.solver,
        params=opts.retarget,
    )
    return PipelineResult(traj, keypoints, rec.people, rec, summarize(traj, keypoints, rec))


def _joint_state_robot(traj: JointTrajectory, robot: str, path: str) -> str:
    """The robot of a joint-state recording: ``robot`` (the caller's ``--robot``), checked.

    A recording that names only joints both robots have (the 14 head and arm joints) is the
    robot asked for; one whose leg or hip joints say it is another robot, or that names no joint
    of the robot asked for, is an error (never an empty robot name downstream).
    """
    model = get_robot(robot)
    names = set(traj.joints)
    if not names & set(model.joints):
        matching = [r for r in KNOWN_ROBOTS if names & set(get_robot(r).joints)]
        shown = ", ".join(sorted(names)[:8]) + (", ..." if len(names) > 8 else "")
        hint = (
            f"it looks like {' or '.join(matching)}: pass --robot {matching[0]}"
            if matching
            else f"it matches no known robot ({', '.join(KNOWN_ROBOTS)})"
        )
        raise RetargetError(
            f"{path}: the joint states name {shown}, none of them a joint of {model.name}; {hint}",
            path=path,
            field="robot",
            value=robot,
        )
    if traj.robot and traj.robot != model.name:
        raise RetargetError(
            f"{path}: the joint states are a {traj.robot} recording (its leg/hip joints say so), "
            f"not {model.name}; pass --robot {traj.robot}",
            path=path,
            field="robot",
            value=robot,
        )
    return model.name


def _fill_joint_gaps(traj: JointTrajectory) -> JointTrajectory:
    """Joint-state messages that name only some joints leave NaN in the others: interpolate each
    joint over its own valid samples (held at the ends), say how many values were filled, and drop
    a joint that no message names (never NaN passed on)."""
    bad = ~np.isfinite(traj.q)
    if not bad.any():
        return traj
    keep = [j for j in range(len(traj.joints)) if not bad[:, j].all()]
    dropped = [traj.joints[j] for j in range(len(traj.joints)) if bad[:, j].all()]
    q = traj.q[:, keep].copy()
    filled = 0
    for col in range(q.shape[1]):
        miss = ~np.isfinite(q[:, col])
        if miss.any():
            q[miss, col] = np.interp(traj.times[miss], traj.times[~miss], q[~miss, col])
            filled += int(miss.sum())
    warnings.warn(
        f"{traj.provenance.file}: joint states left {filled} value(s) unset (messages naming only "
        f"some joints); interpolated per joint"
        + (f"; no message names {dropped}, dropped" if dropped else ""),
        DroppedFramesWarning,
        stacklevel=3,
    )
    return replace(
        traj,
        q=q,
        joints=tuple(traj.joints[j] for j in keep),
        clipped=None if traj.clipped is None else traj.clipped[:, keep],
        provenance=traj.provenance.with_step(
            "fill_joint_gaps", filled_values=filled, dropped_joints=dropped
        ),
    )
