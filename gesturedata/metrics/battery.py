"""Zabala et al. (2022) Table 1 on a robot joint trajectory: forward kinematics, then the motion
measures per gap-free segment, combined over segments.

References
----------
Zabala et al. (2022), section 4.1, Table 1.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from gesturedata.errors import MetricsError
from gesturedata.metrics.motion import mean_jerk, path_length
from gesturedata.types import F64, JointTrajectory

__all__ = ["EFFECTORS", "MotionBattery", "motion_battery"]


EFFECTORS: tuple[str, ...] = ("LHand", "RHand", "LElbow", "RElbow")
"""Points of Zabala et al. (2022) Table 1, as named by the robots' forward kinematics."""


class _Kinematics(Protocol):
    @property
    def name(self) -> str: ...

    def forward_kinematics(
        self, q: F64, joints: tuple[str, ...] | list[str] | None = None
    ) -> dict[str, F64]: ...


@dataclass(frozen=True)
class MotionBattery:
    """Zabala et al. (2022) Table 1 measures of one trajectory.

    Attributes
    ----------
    effectors
        ``LHand``, ``RHand``, ``LElbow``, ``RElbow`` → ``jerk`` (m/s³), ``path_length`` (m),
        ``path_length_per_min`` (m/min), ``acceleration`` (m/s²), ``speed`` (m/s); positions by
        forward kinematics in the ``torso`` frame.
    head
        ``pitch_jerk``, ``yaw_jerk``: angular jerk of HeadPitch and HeadYaw, rad/s³.
    duration_s
        Time covered, s: the sum over segments of ``last - first`` timestamp.
    fps
        Frame rate from the trajectory's timestamps, Hz.
    parameters
        Units, frame, hand point, robot, segments and frames used.
    """

    effectors: dict[str, dict[str, float]]
    head: dict[str, float]
    duration_s: float
    fps: float
    parameters: dict[str, Any]

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON form with keys ``effectors``, ``head``, ``duration_s``, ``fps``,
        ``parameters``."""
        return {
            "effectors": {k: dict(v) for k, v in self.effectors.items()},
            "head": dict(self.head),
            "duration_s": self.duration_s,
            "fps": self.fps,
            "parameters": dict(self.parameters),
        }


def _segment_bounds(traj: JointTrajectory) -> list[tuple[int, int]]:
    seg = traj.segment_ids()
    cuts = np.flatnonzero(np.diff(seg) != 0) + 1
    return list(zip(np.r_[0, cuts].tolist(), np.r_[cuts, traj.n_frames].tolist(), strict=True))


def _check_battery_input(traj: JointTrajectory, bounds: list[tuple[int, int]]) -> float:
    where = traj.provenance.file or "trajectory"
    if not np.all(np.isfinite(traj.q)):
        raise MetricsError(
            f"{where}: joint values hold NaN or infinite values; fill or drop them first",
            path=traj.provenance.file or None,
            field="q",
        )
    steps = np.concatenate([np.diff(traj.times[lo:hi]) for lo, hi in bounds])
    if steps.size == 0:
        raise MetricsError(f"{where}: needs segments of at least 4 frames, none has 2", field="q")
    dt = float(np.median(steps))
    if dt <= 0 or np.max(np.abs(steps - dt)) > 0.01 * dt:
        raise MetricsError(
            f"{where}: frames are not evenly spaced within segments (steps {steps.min():.4g} to "
            f"{steps.max():.4g} s); resample first "
            "(gesturedata.util.trajectory.resample_trajectory)",
            path=traj.provenance.file or None,
            field="times",
        )
    return 1.0 / dt


def _hand_point(model: object) -> str:
    points = getattr(model, "points", None)
    if isinstance(points, dict) and "LHand" in points:
        link, offset = points["LHand"]
        return (
            f"LHand/RHand points of the robot model (LHand: link {link}, offset {list(offset)} m)"
        )
    return "LHand/RHand points of the robot model's forward kinematics"


def motion_battery(
    traj: JointTrajectory, *, robot: str | _Kinematics | None = None
) -> MotionBattery:
    """Jerk and path length of hands and elbows and head angular jerk (Zabala et al., Table 1).

    Each measure is computed per segment (differences never span a gap between segments) and the
    segments are combined: means weighted by the number of difference terms each contributes
    (``T_s − 3`` for jerk), path lengths summed. Segments too short for a measure are left out of
    it; the counts are in ``parameters``.

    Parameters
    ----------
    traj
        Joint trajectory, evenly sampled within segments (radians; hands 0 … 1).
    robot
        Robot name for :func:`gesturedata.robots.get_robot`, or a model with
        ``forward_kinematics(q, joints) -> {point: (T, 3) m}``; default ``traj.robot``.

    Returns
    -------
    MotionBattery
        The measures with their units and parameters.

    References
    ----------
    Zabala et al. (2022), section 4.1, Table 1.
    """

    bounds = _segment_bounds(traj)
    fps = _check_battery_input(traj, bounds)
    if robot is None or isinstance(robot, str):
        from gesturedata.robots import get_robot

        model: _Kinematics = get_robot(robot or traj.robot)
    else:
        model = robot
    positions = model.forward_kinematics(traj.q, traj.joints)
    missing = [p for p in EFFECTORS if p not in positions]
    if missing:
        raise MetricsError(
            f"forward kinematics of {model.name!r} gives no {missing}", field="robot", value=missing
        )
    usable = [(lo, hi) for lo, hi in bounds if hi - lo >= 4]
    if not usable:
        raise MetricsError(
            f"{traj.provenance.file or 'trajectory'}: no segment has the 4 frames jerk needs "
            f"(longest {max(hi - lo for lo, hi in bounds)})",
            field="segments",
        )
    duration = float(sum(traj.times[hi - 1] - traj.times[lo] for lo, hi in bounds))

    def combine(x: F64) -> dict[str, float]:
        out: dict[str, float] = {}
        for key, order, scale in (
            ("speed", 1, fps),
            ("acceleration", 2, fps**2),
            ("jerk", 3, fps**3),
        ):
            sums, terms = 0.0, 0
            for lo, hi in bounds:
                if hi - lo > order:
                    d = np.linalg.norm(np.diff(x[lo:hi], n=order, axis=0), axis=-1)
                    sums += float(d.sum())
                    terms += d.size
            out[key] = sums / terms * scale if terms else float("nan")
        length = float(sum(path_length(x[lo:hi]) for lo, hi in bounds))
        out["path_length"] = length
        out["path_length_per_min"] = length / duration * 60.0 if duration > 0 else float("nan")
        return {
            k: out[k]
            for k in ("jerk", "path_length", "path_length_per_min", "acceleration", "speed")
        }

    effectors = {p: combine(np.asarray(positions[p], dtype=np.float64)) for p in EFFECTORS}
    head: dict[str, float] = {}
    absent: list[str] = []
    for key, joint in (("pitch_jerk", "HeadPitch"), ("yaw_jerk", "HeadYaw")):
        if joint in traj.joints:
            col = traj.column(joint)[:, None]
            terms = [(hi - lo - 3, mean_jerk(col[lo:hi], fps)) for lo, hi in usable]
            head[key] = sum(n * v for n, v in terms) / sum(n for n, _ in terms)
        else:
            head[key] = float("nan")
            absent.append(joint)
    params: dict[str, Any] = {
        "robot": model.name,
        "frame": "torso",
        "hand_point": _hand_point(model),
        "units": {
            "jerk": "m/s^3",
            "path_length": "m",
            "path_length_per_min": "m/min",
            "acceleration": "m/s^2",
            "speed": "m/s",
            "head": "rad/s^3",
            "duration_s": "s",
        },
        "fps_source": "median frame step of the trajectory's timestamps",
        "segments": len(bounds),
        "segments_used_for_jerk": len(usable),
        "frames": traj.n_frames,
        "head_joints_missing": absent,
    }
    return MotionBattery(
        effectors=effectors, head=head, duration_s=duration, fps=fps, parameters=params
    )
