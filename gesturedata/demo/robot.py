"""A recorded Pepper: seeded beat-like joint motion, as ``/joint_states`` would log it.

Seventeen joints in NAOqi order (head, legs, left arm, right arm). The arms rise from a rest pose
into a gesture pose in front of the body and make beat strokes (shoulder lowers a little, elbow
opens, wrist turns, hand opens) on the same phrase/beat timing model as the human speakers; the head
turns slowly and nods with some strokes; the legs stay near zero. Every value stays inside the
joint limits (URDF limits, with a margin, and the coupled HeadPitch/ElbowRoll ranges of the Pepper
documentation are never approached).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from gesturedata.demo import _schedule as sch

F64 = npt.NDArray[np.float64]

__all__ = ["PEPPER_JOINTS", "PEPPER_LIMITS", "RobotMotion"]

PEPPER_JOINTS: tuple[str, ...] = (
    "HeadYaw", "HeadPitch", "HipRoll", "HipPitch", "KneePitch",
    "LShoulderPitch", "LShoulderRoll", "LElbowYaw", "LElbowRoll", "LWristYaw", "LHand",
    "RShoulderPitch", "RShoulderRoll", "RElbowYaw", "RElbowRoll", "RWristYaw", "RHand",
)  # fmt: skip
"""Joint names of ``/joint_states``, in NAOqi order."""

PEPPER_LIMITS: dict[str, tuple[float, float]] = {
    "HeadYaw": (-2.0857, 2.0857), "HeadPitch": (-0.7069, 0.6370),
    "HipRoll": (-0.514872, 0.514872), "HipPitch": (-1.03847, 1.03847),
    "KneePitch": (-0.514872, 0.514872),
    "LShoulderPitch": (-2.0857, 2.0857), "LShoulderRoll": (0.0087, 1.5621),
    "LElbowYaw": (-2.0857, 2.0857), "LElbowRoll": (-1.5621, -0.0087),
    "LWristYaw": (-1.8239, 1.8239), "LHand": (0.02, 0.98),
    "RShoulderPitch": (-2.0857, 2.0857), "RShoulderRoll": (-1.5621, -0.0087),
    "RElbowYaw": (-2.0857, 2.0857), "RElbowRoll": (0.0087, 1.5621),
    "RWristYaw": (-1.8239, 1.8239), "RHand": (0.02, 0.98),
}  # fmt: skip
"""(lower, upper) per joint: radians, hands 0..1 (Pepper URDF; see docs/retarget.md)."""

# left-arm values (the right arm mirrors the roll and yaw signs): rest, gesture pose, the pose's
# per-phrase spread, the change at the bottom of a stroke
_ARM = ("ShoulderPitch", "ShoulderRoll", "ElbowYaw", "ElbowRoll", "WristYaw", "Hand")
_REST = np.array([1.45, 0.12, -1.20, -0.40, -0.10, 0.55])
_POSE = np.array([0.80, 0.22, -1.05, -1.00, -0.55, 0.75])
_SPREAD = np.array([0.20, 0.08, 0.25, 0.20, 0.35, 0.12])
_STROKE = np.array([0.13, 0.0, 0.05, 0.28, 0.15, 0.12])
_MIRROR = np.array([1.0, -1.0, -1.0, -1.0, -1.0, 1.0])
_MARGIN = 0.03


@dataclass(frozen=True, eq=False)
class RobotMotion:
    """Seeded Pepper beat motion; evaluate with :meth:`positions`.

    Attributes
    ----------
    duration_s
        Length, seconds.
    seed
        The seed it was drawn from.
    schedule
        Phrases and beats.
    """

    duration_s: float
    seed: int
    schedule: sch.Schedule
    _phrase_pose: F64  # (P, 2, 6) offsets from _POSE (left-arm convention)
    _wobbles: dict[str, sch.Wobble]

    @classmethod
    def draw(cls, *, duration_s: float, seed: int, beat_interval_s: float = 0.85) -> RobotMotion:
        """Draw ``duration_s`` seconds of motion from ``seed``."""
        rng = np.random.default_rng(seed)
        schedule = sch.make_schedule(rng, duration_s, beat_interval_s=beat_interval_s)
        pose = rng.uniform(-1.0, 1.0, size=(len(schedule.phrase_start_s), 2, 6)) * _SPREAD
        wobbles = {
            "HeadYaw": sch.Wobble.draw(rng, 0.35, (0.03, 0.12)),
            "HeadPitch": sch.Wobble.draw(rng, 0.06, (0.05, 0.2)),
            "HipRoll": sch.Wobble.draw(rng, 0.01, (0.03, 0.1)),
            "HipPitch": sch.Wobble.draw(rng, 0.015, (0.03, 0.1)),
            "KneePitch": sch.Wobble.draw(rng, 0.008, (0.03, 0.1)),
            "arm": sch.Wobble.draw(rng, 0.06, (0.15, 0.4)),
        }
        return cls(float(duration_s), int(seed), schedule, pose, wobbles)

    def positions(self, times_s: F64) -> F64:
        """Joint positions at ``times_s``.

        Parameters
        ----------
        times_s
            (T,) seconds from the start.

        Returns
        -------
        (T, 17) float64 in :data:`PEPPER_JOINTS` order: radians, hands 0..1; within
        :data:`PEPPER_LIMITS`.
        """
        t = np.asarray(times_s, dtype=np.float64)
        env = sch.envelopes(self.schedule, t)  # (P, 2, T)
        raised = env.sum(axis=0)
        strokes, nod = sch.pulses(self.schedule, t)
        q = np.zeros((t.shape[0], len(PEPPER_JOINTS)))
        col = {name: i for i, name in enumerate(PEPPER_JOINTS)}
        w = self._wobbles
        q[:, col["HeadYaw"]] = w["HeadYaw"](t)
        q[:, col["HeadPitch"]] = -0.05 + 0.14 * nod + w["HeadPitch"](t)
        q[:, col["HipRoll"]] = w["HipRoll"](t)
        q[:, col["HipPitch"]] = -0.02 + w["HipPitch"](t)
        q[:, col["KneePitch"]] = w["KneePitch"](t)
        for h, side in enumerate("LR"):
            arm = (
                _REST[None, :]
                + raised[h][:, None] * (_POSE - _REST)[None, :]
                + np.einsum("pt,pc->tc", env[:, h, :], self._phrase_pose[:, h, :])
                + (raised[h] * strokes[h])[:, None] * _STROKE[None, :]
                + (raised[h] * w["arm"](t + 7.0 * h))[:, None]
            )
            for c, name in enumerate(_ARM):
                q[:, col[side + name]] = arm[:, c] * _MIRROR[c] if side == "R" else arm[:, c]
        lo = np.array([PEPPER_LIMITS[j][0] for j in PEPPER_JOINTS]) + _MARGIN
        hi = np.array([PEPPER_LIMITS[j][1] for j in PEPPER_JOINTS]) - _MARGIN
        out: F64 = np.clip(q, lo, hi)
        return out
