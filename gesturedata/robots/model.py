"""Robot kinematic model: joint limits (plain and coupled) and vectorised forward kinematics."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import numpy.typing as npt

from gesturedata.errors import RetargetError
from gesturedata.robots import _fk, _limits
from gesturedata.robots._joint_tables import CoupledLimit, JointSpec
from gesturedata.types import F64, BoolArr

__all__ = ["UNIT_JOINTS", "RobotModel"]


UNIT_JOINTS: tuple[str, ...] = (
    "HeadYaw", "HeadPitch",
    "LShoulderPitch", "LShoulderRoll", "LElbowYaw", "LElbowRoll", "LWristYaw", "LHand",
    "RShoulderPitch", "RShoulderRoll", "RElbowYaw", "RElbowRoll", "RWristYaw", "RHand",
)  # fmt: skip
"""The 14 joints of a pose in a unit of movement (Zabala et al.), in this order."""

HAND_ACTUATORS = frozenset({"LHand", "RHand"})
"""Joints whose value is an opening 0 … 1, not an angle: they do not rotate their child frame."""


@dataclass(frozen=True, eq=False)
class RobotModel:
    """Kinematic model of one robot, built from a table in :mod:`gesturedata.robots._joint_tables`.

    Attributes
    ----------
    name
        Robot name (``"pepper"``, ``"nao"``).
    table
        Joint specifications (origins, axes, limits, velocity limits), in chain order.
    coupled
        Limits of a joint that depend on another joint's value (Pepper head and elbows).
    points
        Effector points: name → (link, offset (m) in that link).
    neutral
        A relaxed in-limit pose (arms hanging, elbows a little bent, head straight, hands half
        open), used where keypoints are missing for a whole sequence.
    unit_joints
        The 14 joints of :data:`UNIT_JOINTS`.
    """

    name: str
    table: tuple[JointSpec, ...]
    coupled: tuple[CoupledLimit, ...]
    points: dict[str, tuple[str, tuple[float, ...]]]
    neutral: dict[str, float] = field(default_factory=dict)
    unit_joints: tuple[str, ...] = UNIT_JOINTS

    @property
    def joints(self) -> tuple[str, ...]:
        """All modelled joint names (arms, head, hands, legs), in table order."""
        return tuple(j.name for j in self.table)

    @cached_property
    def _by_name(self) -> dict[str, JointSpec]:
        return {j.name: j for j in self.table}

    @cached_property
    def _by_child(self) -> dict[str, JointSpec]:
        return {j.child: j for j in self.table}

    def spec(self, joint: str) -> JointSpec:
        """The table entry of one joint (RetargetError naming the known joints otherwise)."""
        try:
            return self._by_name[joint]
        except KeyError:
            raise RetargetError(
                f"robot {self.name!r} has no joint {joint!r}; its joints are "
                f"{', '.join(self.joints)}",
                field="joints",
                value=joint,
            ) from None

    def _check_joints(self, joints: tuple[str, ...] | list[str] | None) -> tuple[str, ...]:
        joints = self.unit_joints if joints is None else tuple(joints)
        for j in joints:
            self.spec(j)
        return joints

    # ------------------------------------------------------------------------------ limits
    def limits(self, joints: tuple[str, ...] | list[str] | None = None) -> tuple[F64, F64, F64]:
        """Position and velocity limits of ``joints`` (default: :attr:`unit_joints`).

        Returns
        -------
        lower, upper, max_velocity
            Each (J,) float64: radians (hands 0 … 1) and rad/s (hands: units per second).
        """
        specs = [self.spec(j) for j in self._check_joints(joints)]
        return (
            np.array([s.lower for s in specs]),
            np.array([s.upper for s in specs]),
            np.array([s.velocity for s in specs]),
        )

    def coupled_bounds(self, joint: str, depends_value: F64) -> tuple[F64, F64]:
        """Range of a coupled joint at the given values (T,) of the joint it depends on (rad).

        The documented table is interpolated linearly and intersected with the joint's own limits;
        a joint without a coupled limit returns its plain limits.
        """
        spec = self.spec(joint)
        lo = np.full(depends_value.shape, spec.lower)
        hi = np.full(depends_value.shape, spec.upper)
        for c in self.coupled:
            if c.joint == joint:
                lo = np.maximum(lo, np.interp(depends_value, c.breakpoints, c.lower))
                hi = np.minimum(hi, np.interp(depends_value, c.breakpoints, c.upper))
        return lo, hi

    def clip(
        self, q: F64, joints: tuple[str, ...] | list[str] | None = None
    ) -> tuple[F64, BoolArr]:
        """Clip joint values to the position limits, coupled limits included.

        Parameters
        ----------
        q
            (T, J) joint values (rad; hands 0 … 1), columns in ``joints`` order.
        joints
            Column names (default :attr:`unit_joints`).

        Returns
        -------
        q_clipped, mask
            (T, J) clipped copy and (T, J) bool, True where a value was changed. A coupled limit
            applies when both joints are columns; it uses the (clipped) value of the joint it
            depends on.
        """
        joints = self._check_joints(joints)
        lower, upper, _ = self.limits(joints)
        return _limits.clip(self, np.asarray(q, dtype=np.float64), joints, lower, upper)

    def limit_velocity(
        self,
        q: F64,
        times: F64,
        joints: tuple[str, ...] | list[str] | None = None,
        *,
        segments: npt.NDArray[np.int32] | None = None,
    ) -> tuple[F64, BoolArr]:
        """Cap joint speeds at the robot's maxima with a forward (causal) rate limiter.

        Frame by frame, ``y[t] = y[t-1] + clip(q[t] - y[t-1], -v·Δt, +v·Δt)`` with ``v`` the
        joint's maximum velocity and ``Δt = times[t] - times[t-1]``; ``y`` starts at ``q`` at each
        segment's first frame (no limit across a gap). After a jump the output follows at the
        maximum speed until it meets the input again, then tracks it exactly. Only the stretches
        that lag are stepped one by one; the rest is vectorised.

        Parameters
        ----------
        q
            (T, J) joint values, rad (hands 0 … 1).
        times
            (T,) seconds, strictly increasing.
        joints
            Column names (default :attr:`unit_joints`).
        segments
            (T,) segment ids, or None for one segment.

        Returns
        -------
        q_limited, mask
            (T, J) limited copy and (T, J) bool, True where a value was changed.
        """
        joints = self._check_joints(joints)
        _, _, vmax = self.limits(joints)
        return _limits.limit_velocity(np.asarray(q, dtype=np.float64), times, vmax, segments)

    def enforce_limits(
        self,
        q: F64,
        times: F64,
        joints: tuple[str, ...] | list[str] | None = None,
        *,
        segments: npt.NDArray[np.int32] | None = None,
    ) -> tuple[F64, BoolArr]:
        """Clip positions (coupled included), then limit velocities, keeping both satisfied.

        Order: clip every joint; rate-limit the joints no coupled limit depends on (and the ones
        that depend on nothing); re-clip the dependent joints at the final values of the joints
        they depend on; rate-limit those. Because each coupled bound moves more slowly than the
        dependent joint's maximum speed, the result meets both the position and velocity limits.

        Returns
        -------
        q_limited, mask
            (T, J) result and (T, J) bool, True where clipping or rate limiting changed a value.
        """
        joints = self._check_joints(joints)
        q = np.asarray(q, dtype=np.float64)
        out, mask = self.clip(q, joints)
        dependent = [i for i, j in enumerate(joints) if any(c.joint == j for c in self.coupled)]
        free = [i for i in range(len(joints)) if i not in dependent]
        _, _, vmax = self.limits(joints)
        if free:
            out[:, free], m = _limits.limit_velocity(out[:, free], times, vmax[free], segments)
            mask[:, free] |= m
        if dependent:
            out2, m2 = self.clip(out, joints)
            out[:, dependent] = out2[:, dependent]
            mask[:, dependent] |= m2[:, dependent]
            out[:, dependent], m = _limits.limit_velocity(
                out[:, dependent], times, vmax[dependent], segments
            )
            mask[:, dependent] |= m
        return out, mask

    # -------------------------------------------------------------------- forward kinematics
    def link_poses(
        self, q: F64, joints: tuple[str, ...] | list[str] | None = None
    ) -> dict[str, tuple[F64, F64]]:
        """Poses of the effector points in the ``torso`` frame.

        Parameters
        ----------
        q
            (T, J) joint values (rad; hands 0 … 1); joints not among ``joints`` are at 0.
        joints
            Column names (default :attr:`unit_joints`). Columns the model does not have (e.g. the
            wheels or finger joints of a robot ``/joint_states`` recording) are ignored.

        Returns
        -------
        dict
            Point name → (R (T, 3, 3) orientation of the point's link, p (T, 3) position, m), both
            in the ``torso`` frame (X forward, Y left, Z up). See :meth:`forward_kinematics`.
        """
        joints = self.unit_joints if joints is None else tuple(joints)
        q = np.asarray(q, dtype=np.float64)
        if q.ndim != 2 or q.shape[1] != len(joints):
            raise RetargetError(
                f"joint values have shape {q.shape}; expected (frames, {len(joints)}) for "
                f"joints {list(joints)}",
                field="q",
                value=q.shape,
            )
        col = {j: i for i, j in enumerate(joints)}
        n = q.shape[0]
        # (3, 3, T) rotations, None for the identity; (3, T) positions
        cache: dict[str, tuple[F64 | None, F64]] = {"torso": (None, np.zeros((3, n)))}

        def pose(link: str) -> tuple[F64 | None, F64]:
            if link in cache:
                return cache[link]
            spec = self._by_child.get(link)
            if spec is None:
                raise RetargetError(f"robot {self.name!r} has no link {link!r}", value=link)
            r, p_par = pose(spec.parent)
            p = _fk.offset(r, p_par, spec.xyz)
            if any(spec.rpy):
                r = _fk.times_const(r, _fk.rot_rpy(spec.rpy), n)
            if spec.name in col and spec.name not in HAND_ACTUATORS:
                r = _fk.rotate(r, spec.axis, q[:, col[spec.name]])
            cache[link] = (r, p)
            return r, p

        out: dict[str, tuple[F64, F64]] = {}
        for name, (link, off) in self.points.items():
            r_l, p_l = pose(link)
            rot = (
                np.broadcast_to(np.eye(3), (n, 3, 3)).copy()
                if r_l is None
                else r_l.transpose(2, 0, 1)
            )
            out[name] = (rot, np.ascontiguousarray(_fk.offset(r_l, p_l, off).T))
        return out

    def forward_kinematics(
        self, q: F64, joints: tuple[str, ...] | list[str] | None = None
    ) -> dict[str, F64]:
        """Positions of the elbows, wrists, hands and head in the ``torso`` frame.

        Vectorised over frames (stacked 3×3 rotations, no loop over T).

        Parameters
        ----------
        q
            (T, J) joint values (rad; hands 0 … 1); modelled joints not in ``joints`` are at 0.
        joints
            Column names (default :attr:`unit_joints`); names the model lacks are ignored.

        Returns
        -------
        dict
            ``LShoulder, LElbow, LWrist, LHand, RShoulder, RElbow, RWrist, RHand, Head`` → (T, 3)
            metres in ``torso`` (NAOqi "Torso"; for this Pepper model 0.820 m above the floor with
            straight legs). Shoulder = ShoulderPitch origin, elbow = ElbowYaw origin, wrist =
            WristYaw origin, hand = the URDF gripper frame origin (Pepper: 0.025 m past the wrist
            along the forearm; NAO: 0.05775 m on, 0.0123 m below), head = the forehead camera
            (CameraTop_frame), which moves with both head joints.
        """
        return {k: p for k, (_, p) in self.link_poses(q, joints).items()}
