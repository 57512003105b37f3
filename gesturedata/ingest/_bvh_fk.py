"""Forward kinematics of a BVH skeleton, vectorised over frames (a loop over joints only).

Each joint's local rotation is built from its rotation channels with
:meth:`scipy.spatial.transform.Rotation.from_euler` (intrinsic, in channel order, degrees) for all
frames at once; global rotations and positions are composed parent before child.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
from scipy.spatial.transform import Rotation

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


def _local(
    hier: BvhHierarchy, j: int, motion: F64, additive: bool
) -> tuple[Rotation | None, F64 | None]:
    """Joint ``j``'s local rotation (None = identity) and (T, 3) translation (None = offset)."""
    chans = hier.channels[j]
    first = int(hier.first_channel[j])
    rot_axes = "".join(c[0] for c in chans if c.endswith("rotation"))
    rot_cols = [first + i for i, c in enumerate(chans) if c.endswith("rotation")]
    pos = [(first + i, _AXIS[c[0]]) for i, c in enumerate(chans) if c.endswith("position")]
    rot = Rotation.from_euler(rot_axes, motion[:, rot_cols], degrees=True) if rot_axes else None
    trans = None
    if pos:
        trans = np.broadcast_to(hier.offsets[j], (motion.shape[0], 3)).copy()
        for col, axis in pos:
            if additive:
                trans[:, axis] += motion[:, col]
            else:
                trans[:, axis] = motion[:, col]
    return rot, trans


def forward_kinematics(
    hier: BvhHierarchy,
    motion: F64,
    *,
    rotations_of: tuple[int, ...] = (),
    additive: frozenset[int] | None = None,
) -> tuple[F64, dict[int, F64]]:
    """World positions of every joint and End Site, and global rotations of chosen joints.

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
    out = np.empty((n_t, n_j + n_e, 3), np.float64)
    glob: list[Rotation | None] = [None] * n_j  # None = identity
    want = set(rotations_of)
    rots: dict[int, F64] = {}
    add = additive_position_joints(hier, motion) if additive is None else additive
    for j in range(n_j):
        rot, trans = _local(hier, j, motion, j in add)
        p = int(hier.parents[j])
        t = hier.offsets[j] if trans is None else trans
        if p < 0:
            out[:, j] = t
            glob[j] = rot
        else:
            pr = glob[p]
            out[:, j] = out[:, p] + (np.broadcast_to(t, (n_t, 3)) if pr is None else pr.apply(t))
            glob[j] = rot if pr is None else (pr if rot is None else pr * rot)
        if j in want:
            g = glob[j]
            rots[j] = np.broadcast_to(np.eye(3), (n_t, 3, 3)).copy() if g is None else g.as_matrix()
    for e in range(n_e):
        p = int(hier.end_parents[e])
        pr = glob[p]
        off = hier.end_offsets[e]
        out[:, n_j + e] = out[:, p] + (off if pr is None else pr.apply(off))
    return out, rots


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
