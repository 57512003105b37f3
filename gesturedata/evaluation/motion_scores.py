"""Table 1 of one system: the seed's motion battery plus jerk within units and at unit boundaries.

A third difference over frames ``t … t+3`` is *within* a unit when all four frames belong to the
same unit, and *at a boundary* otherwise (it touches a transition frame or two units). For a
continuous recording (human, recorded robot) the units are the grid its dataset cuts (``L``
frames from the start of every segment), so its within/boundary split is the control: motion that
was never cut has the same jerk on both sides of the grid.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from gesturedata.evaluation.document import SystemInfo, Table1Record
from gesturedata.metrics.battery import EFFECTORS
from gesturedata.types import I64, JointTrajectory

__all__ = ["SystemMotion", "jerk_split", "run_motion_task", "unit_grid"]


@dataclass(frozen=True, eq=False)
class SystemMotion:
    """A system's motion as the evaluation sees it.

    Attributes
    ----------
    name, kind
        Name and a description (e.g. ``"generator 'gmm'"``).
    trajectories
        The played (unit systems) or recorded (continuous) motion.
    unit_of_frame
        Per trajectory, (T,) unit index of every frame (-1: transition frames), unique over all
        trajectories of the system.
    units
        (N, L, J) the system's units (flattened for the unit-based feature spaces).
    info
        How the motion was made (``motion``; for played units the transition, its frames and
        the values clipped), recorded in the system's entry of ``systems``.
    played
        True for unit-based systems (played by
        :func:`~gesturedata.generators.playback.play_units_smoothly`).
    """

    name: str
    kind: str
    trajectories: tuple[JointTrajectory, ...]
    unit_of_frame: tuple[I64, ...]
    units: NDArray[np.float64]
    played: bool
    info: SystemInfo = field(default_factory=lambda: SystemInfo())


def unit_grid(segments: NDArray[np.int32], length: int) -> I64:
    """(T,) unit index of every frame of a continuous trajectory cut into ``length``-frame units
    from the start of each segment (tail frames: -1)."""
    from gesturedata.dataset.units import unit_starts

    starts, _ = unit_starts(segments, length=length, stride=length)
    out = np.full(segments.shape[0], -1, dtype=np.int64)
    if starts.size:
        idx = starts[:, None] + np.arange(length)[None, :]
        out[idx.ravel()] = np.repeat(np.arange(starts.size, dtype=np.int64), length)
    return out


def jerk_split(
    positions: NDArray[np.float64], segments: NDArray[np.int32], unit_of_frame: I64, fps: float
) -> dict[str, float]:
    """Mean jerk (m/s³) of third differences within units and at unit boundaries, and the share
    of the path length (m) travelled on steps between units.

    Parameters
    ----------
    positions
        (T, 3) positions, m.
    segments
        (T,) segment ids (differences never span two segments).
    unit_of_frame
        (T,) unit of every frame, -1 for frames in no unit.
    fps
        Frame rate, Hz.
    """
    t = positions.shape[0]
    out = {"jerk_within": float("nan"), "jerk_boundary": float("nan"),
           "boundary_path_share": float("nan"), "n_within": 0, "n_boundary": 0}  # fmt: skip
    if t < 4:
        return out
    j = np.linalg.norm(np.diff(positions, n=3, axis=0), axis=1) * fps**3  # (T-3,)
    same_seg = segments[3:] == segments[:-3]
    u0, u3 = unit_of_frame[:-3], unit_of_frame[3:]
    within = same_seg & (u0 == u3) & (u0 >= 0)
    boundary = same_seg & ~within
    step = np.linalg.norm(np.diff(positions, axis=0), axis=1)
    step_ok = segments[1:] == segments[:-1]
    cross = step_ok & ((unit_of_frame[1:] != unit_of_frame[:-1]) | (unit_of_frame[1:] < 0))
    total = float(step[step_ok].sum())
    out.update(
        jerk_within=float(j[within].mean()) if within.any() else float("nan"),
        jerk_boundary=float(j[boundary].mean()) if boundary.any() else float("nan"),
        boundary_path_share=float(step[cross].sum() / total) if total > 0 else float("nan"),
        n_within=int(within.sum()),
        n_boundary=int(boundary.sum()),
    )
    return out


def _concat(trajs: Sequence[JointTrajectory], owners: Sequence[I64]) -> tuple[JointTrajectory, I64]:
    from gesturedata.evaluation.reference import concat_trajectories

    return concat_trajectories(list(trajs)), np.concatenate(list(owners))


def run_motion_task(system: SystemMotion) -> Table1Record:
    """Table 1 of one system: :func:`~gesturedata.metrics.motion_battery` of its motion, plus
    :func:`jerk_split` per effector (``effectors.EFF.jerk_within`` …). Pure: depends only on
    ``system``."""
    from gesturedata.metrics.battery import motion_battery
    from gesturedata.robots import get_robot

    traj, owner = _concat(system.trajectories, system.unit_of_frame)
    measured = motion_battery(traj)
    pos = get_robot(traj.robot).forward_kinematics(traj.q, traj.joints)
    seg = traj.segment_ids()
    effectors = {k: dict(v) for k, v in measured.effectors.items()}
    for eff in EFFECTORS:
        effectors[eff].update(
            jerk_split(np.asarray(pos[eff], dtype=np.float64), seg, owner, measured.fps)
        )
    return {
        "effectors": effectors,
        "head": dict(measured.head),
        "duration_s": measured.duration_s,
        "fps": measured.fps,
        "parameters": dict(measured.parameters),
        "n_units": int(system.units.shape[0]),
        "played": system.played,
    }
