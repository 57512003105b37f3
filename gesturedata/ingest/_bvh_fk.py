"""Forward kinematics of a BVH skeleton, vectorised over frames (a loop over joints only).

Each joint's local rotation is built from its rotation channels (intrinsic, in channel order,
degrees) as a batch of quaternions for all frames at once; global rotations and positions are
composed parent before child. Plain numpy: scipy's ``Rotation.from_euler`` and ``*`` cost ~10x
more per frame here.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from gesturedata.ingest._bvh_parse import BvhHierarchy

__all__ = ["additive_position_joints", "forward_kinematics", "rest_positions"]

F64 = npt.NDArray[np.float64]

_AXIS = {"X": 0, "Y": 1, "Z": 2}


def additive_position_joints(hier: BvhHierarchy, motion: F64) -> frozenset[int]:
    """Non-root joints whose position channels hold offsets *from* their OFFSET, not the
    translation itself: their values stay nearer zero than the OFFSET (MakeHuman writes position
    channels on every joint this way; Blender and bvhio read such values as the translation,
    which collapses the skeleton)."""
    out = set()
    for j, chans in enumerate(hier.channels):
        pos = [i for i, c in enumerate(chans) if c.endswith("position")]
        if hier.parents[j] < 0 or not pos:
            continue
        first = int(hier.first_channel[j])
        axes = [_AXIS[chans[i][0]] for i in pos]
        vals = motion[:, [first + i for i in pos]]
        off = hier.offsets[j, axes]
        as_delta = float(np.median(np.linalg.norm(vals, axis=1)))
        as_value = float(np.median(np.linalg.norm(vals - off, axis=1)))
        if as_delta < as_value:
            out.add(j)
    return frozenset(out)


Quat = tuple[F64, F64, F64, F64]
"""A batch of unit quaternions as four (T,) component arrays (w, x, y, z)."""


def _mul_axis(q: Quat | None, axis: int, c: F64, s: F64) -> Quat:
    """``q ⊗ (c, s·e_axis)``: compose with an elementary rotation (half-angle cos / sin)."""
    if q is None:
        zero = np.zeros_like(c)
        parts = [zero, zero, zero]
        parts[axis] = s
        return (c, parts[0], parts[1], parts[2])
    w, x, y, z = q
    if axis == 0:
        return (w * c - x * s, w * s + x * c, y * c + z * s, z * c - y * s)
    if axis == 1:
        return (w * c - y * s, x * c - z * s, w * s + y * c, x * s + z * c)
    return (w * c - z * s, x * c + y * s, y * c - x * s, w * s + z * c)


def _mul(a: Quat, b: Quat) -> Quat:
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


def _rotate(q: Quat, v: F64) -> F64:
    """(3, T) ``q`` applied to ``v`` ((3, 1) or (3, T)): v + w·t + u × t with t = 2 u × v."""
    w, x, y, z = q
    vx, vy, vz = v[0], v[1], v[2]
    tx = 2.0 * (y * vz - z * vy)
    ty = 2.0 * (z * vx - x * vz)
    tz = 2.0 * (x * vy - y * vx)
    out = np.empty((3, w.shape[0]))
    out[0] = vx + w * tx + (y * tz - z * ty)
    out[1] = vy + w * ty + (z * tx - x * tz)
    out[2] = vz + w * tz + (x * ty - y * tx)
    return out


def _matrix(q: Quat) -> F64:
    w, x, y, z = q
    m = np.empty((w.shape[0], 3, 3))
    m[:, 0, 0] = 1 - 2 * (y * y + z * z)
    m[:, 0, 1] = 2 * (x * y - w * z)
    m[:, 0, 2] = 2 * (x * z + w * y)
    m[:, 1, 0] = 2 * (x * y + w * z)
    m[:, 1, 1] = 1 - 2 * (x * x + z * z)
    m[:, 1, 2] = 2 * (y * z - w * x)
    m[:, 2, 0] = 2 * (x * z - w * y)
    m[:, 2, 1] = 2 * (y * z + w * x)
    m[:, 2, 2] = 1 - 2 * (x * x + y * y)
    return m


def _local(
    hier: BvhHierarchy, j: int, channels: F64, cos: F64, sin: F64, additive: bool
) -> tuple[Quat | None, F64 | None]:
    """Joint ``j``'s local rotation (None = identity; intrinsic, in channel order) and (3, T)
    translation (None = its OFFSET), from (C, T) channel values and their half-angle cos / sin."""
    chans = hier.channels[j]
    first = int(hier.first_channel[j])
    rot: Quat | None = None
    trans = None
    for i, c in enumerate(chans):
        k = first + i
        if c.endswith("rotation"):
            rot = _mul_axis(rot, _AXIS[c[0]], cos[k], sin[k])
        else:
            if trans is None:
                trans = np.repeat(hier.offsets[j][:, None], channels.shape[1], axis=1)
            axis = _AXIS[c[0]]
            trans[axis] = trans[axis] + channels[k] if additive else channels[k]
    return rot, trans


def forward_kinematics(
    hier: BvhHierarchy,
    motion: F64,
    *,
    rotations_of: tuple[int, ...] = (),
    additive: frozenset[int] | None = None,
) -> tuple[F64, dict[int, F64]]:
    """World positions of every joint and End Site, and global rotations of chosen joints.

    Rotations are composed as quaternions in numpy, for all frames at once (a loop over joints
    only); the elementary rotations of each channel are applied in channel order.

    Parameters
    ----------
    hier
        The skeleton.
    motion
        (T, C) channel values (degrees, file units).
    rotations_of
        Joint indices whose (T, 3, 3) global rotation matrices to return.
    additive
        Joints whose position channels add to their OFFSET instead of replacing it; default
        :func:`additive_position_joints` of the motion.

    Returns
    -------
    positions
        (T, J + E, 3) float64, file units: the J joints in file order, then the E End Sites.
    rotations
        ``{joint: (T, 3, 3)}`` global rotation matrices (world ← joint) of ``rotations_of``.
    """
    n_t = motion.shape[0]
    n_j = len(hier.names)
    n_e = int(hier.end_parents.shape[0])
    add = additive_position_joints(hier, motion) if additive is None else additive
    out = np.empty((n_t, n_j + n_e, 3), np.float64)
    rots = {j: np.empty((n_t, 3, 3)) for j in rotations_of}
    # blocks of frames keep the temporaries in cache (one pass over the joints per block)
    for a in range(0, n_t, _BLOCK):
        b = min(n_t, a + _BLOCK)
        sub = {j: r[a:b] for j, r in rots.items()}
        _fk_block(hier, np.ascontiguousarray(motion[a:b].T), add, out[a:b], sub)
    return out, rots


_BLOCK = 8192


def _fk_block(
    hier: BvhHierarchy, channels: F64, add: frozenset[int], out: F64, rots: dict[int, F64]
) -> None:
    """Forward kinematics of one block of frames; ``channels`` is (C, T) (channel-major)."""
    n_j = len(hier.names)
    n_e = int(hier.end_parents.shape[0])
    n_t = channels.shape[1]
    half = np.radians(channels) * 0.5
    cos, sin = np.cos(half), np.sin(half)
    pos = np.empty((n_j + n_e, 3, n_t))  # point-major, transposed into ``out`` at the end
    glob: list[Quat | None] = [None] * n_j  # None = identity
    want = set(rots)
    for j in range(n_j):
        rot, trans = _local(hier, j, channels, cos, sin, j in add)
        p = int(hier.parents[j])
        t = hier.offsets[j][:, None] if trans is None else trans
        if p < 0:
            pos[j] = t
            glob[j] = rot
        else:
            pr = glob[p]
            pos[j] = pos[p] + (t if pr is None else _rotate(pr, t))
            glob[j] = rot if pr is None else (pr if rot is None else _mul(pr, rot))
        if j in want:
            g = glob[j]
            rots[j][:] = np.eye(3) if g is None else _matrix(g)
    for e in range(n_e):
        p = int(hier.end_parents[e])
        pr = glob[p]
        off = hier.end_offsets[e][:, None]
        pos[n_j + e] = pos[p] + (off if pr is None else _rotate(pr, off))
    out[:] = pos.transpose(2, 0, 1)


def rest_positions(hier: BvhHierarchy) -> F64:
    """(J + E, 3) positions in the rest pose the offsets describe (every rotation zero, every
    position channel at its joint's OFFSET), file units."""
    motion = np.zeros((1, hier.n_channels))
    for j, chans in enumerate(hier.channels):
        for i, c in enumerate(chans):
            if c.endswith("position"):
                motion[0, int(hier.first_channel[j]) + i] = hier.offsets[j, _AXIS[c[0]]]
    pos, _ = forward_kinematics(hier, motion, additive=frozenset())
    out: F64 = pos[0]
    return out
