"""Forward kinematics of a BVH skeleton, vectorised over frames (a loop over joints only).

Each joint's rotation channels (intrinsic, in channel order, degrees) right-multiply its parent's
global rotation matrix one elementary rotation at a time (each changes two columns), for a block
of frames at once; positions are composed parent before child. Plain numpy with reused buffers:
scipy's ``Rotation`` and batched 3x3 ``matmul`` cost several times more per frame here.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from gesturedata.ingest._bvh_parse import BvhHierarchy
from gesturedata.types import F64

__all__ = ["additive_position_joints", "forward_kinematics", "rest_positions"]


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


@dataclass(frozen=True)
class _Joint:
    """What forward kinematics does for one joint (or End Site), planned once per skeleton."""

    parent: int
    """Index into the point list; -1 for a root."""
    turns: tuple[tuple[int, int, int], ...]
    """Elementary rotations in channel order: (column i, column j, row of the angle tables),
    the two matrix columns a rotation about the third axis mixes."""
    offset: F64
    """(3,) OFFSET, file units."""
    moves: tuple[tuple[int, int, bool], ...]
    """Position channels: (axis, motion column, added to the OFFSET rather than replacing it)."""


_MIXED = {0: (1, 2), 1: (2, 0), 2: (0, 1)}
"""Axis → the columns (i, j) that a rotation about it mixes: R[i, i] = R[j, j] = c, R[j, i] = s."""


def _plan(hier: BvhHierarchy, add: frozenset[int]) -> tuple[list[_Joint], list[int]]:
    """The joints' and End Sites' steps, and the motion columns of the rotation channels."""
    rot_columns: list[int] = []
    joints = []
    for j, chans in enumerate(hier.channels):
        first = int(hier.first_channel[j])
        turns, moves = [], []
        for i, c in enumerate(chans):
            axis = _AXIS[c[0]]
            if c.endswith("rotation"):
                turns.append((*_MIXED[axis], len(rot_columns)))
                rot_columns.append(first + i)
            else:
                moves.append((axis, first + i, j in add))
        parent = int(hier.parents[j])
        joints.append(_Joint(parent, tuple(turns), hier.offsets[j], tuple(moves)))
    for e, p in enumerate(hier.end_parents):
        joints.append(_Joint(int(p), (), hier.end_offsets[e], ()))
    return joints, rot_columns


def forward_kinematics(
    hier: BvhHierarchy,
    motion: F64,
    *,
    rotations_of: tuple[int, ...] = (),
    additive: frozenset[int] | None = None,
) -> tuple[F64, dict[int, F64]]:
    """World positions of every joint and End Site, and global rotations of chosen joints.

    Rotation matrices are composed in numpy for blocks of frames at once (a loop over joints
    only): each channel's elementary rotation right-multiplies the running global matrix in
    channel order, which changes two of its columns; a joint's position is its parent's plus the
    parent's global rotation applied to its translation.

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
    add = additive_position_joints(hier, motion) if additive is None else additive
    joints, rot_columns = _plan(hier, add)
    # point-major, so that each block writes whole rows; returned as a (T, J + E, 3) view
    pos = np.empty((len(joints), 3, n_t), np.float64)
    rots = {j: np.empty((n_t, 3, 3)) for j in rotations_of}
    work = _Work(len(hier.names), len(rot_columns), min(n_t, _BLOCK))
    columns = np.asarray(rot_columns, np.intp)
    for a in range(0, n_t, _BLOCK):
        b = min(n_t, a + _BLOCK)
        sub = {j: r[a:b] for j, r in rots.items()}
        _fk_block(joints, motion[a:b], columns, work, pos[:, :, a:b], sub)
    out: F64 = pos.transpose(2, 0, 1)
    return out, rots


_BLOCK = 16384
"""Frames per block: one block's temporaries stay in cache."""


class _Work:
    """Buffers reused by every block of frames (last axis: frames)."""

    def __init__(self, n_joints: int, n_rot: int, n: int) -> None:
        self.cos = np.empty((n_rot, n))
        self.sin = np.empty((n_rot, n))
        self.glob = np.empty((n_joints, 3, 3, n))  # [joint, column, row]: world <- joint
        self.tmp = np.empty((2, 3, n))
        self.trans = np.empty((3, n))
        self.eye = np.zeros((3, 3, n))
        for k in range(3):
            self.eye[k, k] = 1.0


def _fk_block(
    joints: list[_Joint],
    motion: F64,
    rot_columns: npt.NDArray[np.intp],
    work: _Work,
    pos: F64,
    rots: dict[int, F64],
) -> None:
    """Forward kinematics of one block of n frames: (n, C) ``motion`` → (J + E, 3, n) ``pos``
    and the (n, 3, 3) ``rots``."""
    n = motion.shape[0]
    channels = np.ascontiguousarray(motion.T)  # (C, n)
    cos, sin = work.cos[:, :n], work.sin[:, :n]
    np.take(channels, rot_columns, axis=0, out=sin)
    # channels that stay zero in the block (unanimated joints: a fifth of the CMU rig's) are
    # identity rotations: no trigonometry and no matrix work for them
    turning: list[bool] = np.asarray(sin.any(axis=1), bool).tolist()
    for r in np.flatnonzero(turning).tolist():
        np.radians(sin[r], out=sin[r])
        np.cos(sin[r], out=cos[r])
        np.sin(sin[r], out=sin[r])
    tmp, tmp2 = work.tmp[0, :, :n], work.tmp[1, :, :n]
    glob: list[F64 | None] = []  # None: identity
    for k, jt in enumerate(joints):
        parent_rot = glob[jt.parent] if jt.parent >= 0 else None
        trans = _translation(jt, channels, work.trans[:, :n])
        v = jt.offset if trans is None else trans
        if jt.parent < 0:
            pos[k] = v[:, None] if v.ndim == 1 else v
        else:
            _place(pos[k], pos[jt.parent], parent_rot, v, tmp)
        turns = [t for t in jt.turns if turning[t[2]]]
        if not turns:
            glob.append(parent_rot)
            continue
        g = work.glob[k, :, :, :n]
        src = work.eye[:, :, :n] if parent_rot is None else parent_rot
        for i, j, r in turns:
            _turn(g, src, i, j, cos[r], sin[r], tmp, tmp2)
            src = g
        glob.append(g)
    for joint, dest in rots.items():
        rot = glob[joint]
        dest[:] = np.eye(3) if rot is None else rot.transpose(2, 1, 0)


def _translation(jt: _Joint, channels: F64, buf: F64) -> F64 | None:
    """(3, n) translation of a joint with position channels (in ``buf``); None: its OFFSET."""
    if not jt.moves:
        return None
    buf[:] = jt.offset[:, None]
    for axis, col, added in jt.moves:
        if added:
            buf[axis] += channels[col]
        else:
            buf[axis] = channels[col]
    return buf


def _turn(g: F64, src: F64, i: int, j: int, c: F64, s: F64, tmp: F64, tmp2: F64) -> None:
    """``g = src @ R`` for (3, 3, n) column-major ``g`` and ``src`` (the same array or not) and
    R the elementary rotation that mixes columns i and j: ``R[i, i] = R[j, j] = c``,
    ``R[j, i] = s = -R[i, j]`` ((n,) cos / sin)."""
    gi, gj = g[i], g[j]
    if src is g:
        np.multiply(gi, s, out=tmp2)  # the old column i, before it is overwritten
        gi *= c
        np.multiply(gj, s, out=tmp)
        gi += tmp
        gj *= c
        gj -= tmp2
        return
    np.multiply(src[j], s, out=tmp)
    np.multiply(src[i], c, out=gi)
    gi += tmp
    np.multiply(src[i], s, out=tmp)
    np.multiply(src[j], c, out=gj)
    gj -= tmp
    g[3 - i - j] = src[3 - i - j]


def _place(here: F64, base: F64, rot: F64 | None, v: F64, tmp: F64) -> None:
    """``here = base + rot @ v`` for (3, n) ``here`` and ``base``, (3, 3, n) column-major ``rot``
    (None: identity) and a (3,) or (3, n) ``v``."""
    if rot is None:
        np.add(base, v[:, None] if v.ndim == 1 else v, out=here)
        return
    axes = [a for a in range(3) if v.ndim == 2 or v[a] != 0.0]
    if not axes:
        here[:] = base
        return
    np.multiply(rot[axes[0]], v[axes[0]], out=here)
    here += base
    for a in axes[1:]:
        np.multiply(rot[a], v[a], out=tmp)
        here += tmp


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
