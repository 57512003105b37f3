"""Batch decoders for the fixed-layout keypoint messages, straight from serialised bytes.

``openpose_ros_msgs/OpenPoseHumanList`` and ``hri_msgs/Skeleton2D`` have a fixed layout apart from
two header strings and the number of humans, so the byte offset of every point follows from three
integers per message. Messages are grouped by byte length, each group stacked into one
``(n, length)`` uint8 array, the offsets computed for all rows at once, and the points taken out
with :func:`numpy.frombuffer`-style views — no Python object per point or per message. A message
whose bytes do not match the expected layout exactly (another definition, big-endian CDR) goes to
the generic decoder instead, so the result never depends on which path decoded it.

Encodings: ``"cdr"`` (ROS 2, 4-byte encapsulation header then fields aligned to their size,
relative to the end of that header) and ``"ros1"`` (packed, no alignment, header with ``seq``).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from gesturedata.ingest._generic import openpose_from_msg, skeleton_from_msg
from gesturedata.types import F64, I64

__all__ = ["HUMAN_BYTES", "decode_openpose", "decode_skeleton2d"]

HUMAN_BYTES = 16 + 419 * 8
"""One OpenPoseHuman: 4 int32 counters, 2 bounding boxes and 137 points of 3 float64."""
_BODY, _FACE, _HAND = 25, 70, 21
# float64 index of each block inside one human's 419 doubles
_B0 = 8
_R0 = _B0 + 3 * (_BODY + _FACE)
_L0 = _R0 + 3 * _HAND

Decoded = tuple[F64, I64, I64]
U8 = npt.NDArray[np.uint8]
BoolArr = npt.NDArray[np.bool_]
_Parts = list[tuple[npt.NDArray[np.intp], F64]]
"""Blocks of decoded messages: their indices and (R, P, K, 3) values."""
"""(N, P, K, 3) float64 (x, y, confidence; NaN in empty slots), (N,) int64 header stamps in ns,
(N,) int64 number of people in each message."""


def _align(x: I64, n: int) -> I64:
    return (x + (n - 1)) // n * n


def _gather_u32(buf: U8, col: I64) -> I64:
    """Little-endian uint32 at byte ``col[i]`` of row i (0 where out of range)."""
    n, width = buf.shape
    safe = np.clip(col, 0, max(width - 4, 0))
    raw = buf[np.arange(n)[:, None], safe[:, None] + np.arange(4)]
    vals = np.ascontiguousarray(raw).view("<u4").reshape(n).astype(np.int64)
    vals[(col < 0) | (col + 4 > width)] = -1
    return vals


def _stamps(buf: npt.NDArray[np.uint8], signed: bool) -> I64:
    sec = np.ascontiguousarray(buf[:, 4:8]).view("<i4" if signed else "<u4").reshape(-1)
    nsec = np.ascontiguousarray(buf[:, 8:12]).view("<u4").reshape(-1)
    return sec.astype(np.int64) * 1_000_000_000 + nsec.astype(np.int64)


def _f64_block(buf: npt.NDArray[np.uint8], start: int, count: int) -> F64:
    return np.ascontiguousarray(buf[:, start : start + 8 * count]).view("<f8")


def _groups(datas: Sequence[bytes]) -> list[tuple[npt.NDArray[np.intp], npt.NDArray[np.uint8]]]:
    lengths = np.fromiter(map(len, datas), np.int64, len(datas))
    out = []
    for length in np.unique(lengths):
        idx = np.flatnonzero(lengths == length)
        if length < 16:
            out.append((idx, np.zeros((len(idx), 0), np.uint8)))
            continue
        joined = b"".join([datas[int(i)] for i in idx])
        out.append((idx, np.frombuffer(joined, np.uint8).reshape(len(idx), int(length))))
    return out


def _openpose_offsets(buf: npt.NDArray[np.uint8], encoding: str) -> tuple[I64, I64, I64]:
    """Per row: byte offset of the first human's doubles, number of humans, expected length."""
    n = buf.shape[0]
    if encoding == "cdr":
        ok = (buf[:, 0] == 0) & (buf[:, 1] == 1)  # classic CDR, little endian
        l1 = _gather_u32(buf, np.full(n, 12))
        oa = _align(12 + l1, 4)
        l2 = _gather_u32(buf, 4 + oa + 8)
        ob = _align(oa + 12 + l2, 4)
        count = _gather_u32(buf, 4 + ob + 4)
        s = ob + 8
        d0 = _align(s + 16, 8)
        end = np.where(count > 0, d0 + count * HUMAN_BYTES - 16, s) + 4
        first = d0 + 4
    else:
        ok = np.ones(n, bool)
        l1 = _gather_u32(buf, np.full(n, 12))
        a = 16 + l1
        l2 = _gather_u32(buf, a + 12)
        b = a + 16 + l2
        count = _gather_u32(buf, b + 4)
        s = b + 8
        end = s + count * HUMAN_BYTES
        first = s + 16
    ok &= (l1 >= 0) & (l2 >= 0) & (count >= 0) & (end == buf.shape[1])
    return np.where(ok, first, -1), np.where(ok, count, -1), end


def decode_openpose(
    datas: Sequence[bytes], encoding: str, generic: Callable[[bytes], object] | None
) -> Decoded:
    """Decode many serialised ``OpenPoseHumanList`` messages at once.

    Parameters
    ----------
    datas
        N serialised messages.
    encoding
        ``"cdr"`` or ``"ros1"``.
    generic
        Decoder used for messages whose bytes do not fit the fixed layout (None: such messages
        raise ``ValueError``).

    Returns
    -------
    values
        (N, P, 67, 3) float64: x, y in pixels and OpenPose's probability, BODY_25 then left hand
        then right hand (the message stores the right hand first); P = the most humans in one
        message, NaN in empty slots. Face points are not returned.
    stamps
        (N,) int64 header stamps in ns since the Unix epoch (0 where the header is unset).
    people
        (N,) int64 humans in each message.
    """
    return _decode_many(
        datas, encoding, generic, _openpose_group, openpose_from_msg, "OpenPoseHumanList", 67
    )


def _openpose_group(buf: U8, encoding: str) -> tuple[BoolArr, _Parts]:
    first, count, _ = _openpose_offsets(buf, encoding)
    parts: _Parts = []
    for f0, c in {(int(f), int(c)) for f, c in zip(first, count, strict=True) if f >= 0}:
        rows = np.flatnonzero((first == f0) & (count == c))
        vals = np.full((len(rows), c, 67, 3), np.nan)
        for j in range(c):
            block = _f64_block(buf[rows], f0 + j * HUMAN_BYTES, 419)
            vals[:, j, :_BODY] = block[:, _B0 : _B0 + 3 * _BODY].reshape(-1, _BODY, 3)
            vals[:, j, _BODY : _BODY + _HAND] = block[:, _L0 : _L0 + 3 * _HAND].reshape(
                -1, _HAND, 3
            )
            vals[:, j, _BODY + _HAND :] = block[:, _R0 : _R0 + 3 * _HAND].reshape(-1, _HAND, 3)
        parts.append((rows, vals))
    return first >= 0, parts


def decode_skeleton2d(
    datas: Sequence[bytes], encoding: str, generic: Callable[[bytes], object] | None
) -> Decoded:
    """Decode many serialised ``hri_msgs/Skeleton2D`` messages at once.

    Returns
    -------
    values
        (N, 1, 18, 3) float64: x, y normalised image coordinates in [0, 1] and confidence, in
        ``COCO_18`` (Skeleton2D) order.
    stamps
        (N,) int64 header stamps in ns since the Unix epoch.
    people
        (N,) int64, all ones.
    """
    return _decode_many(
        datas, encoding, generic, _skeleton2d_group, skeleton_from_msg, "Skeleton2D", 18
    )


def _skeleton2d_group(buf: U8, encoding: str) -> tuple[BoolArr, _Parts]:
    n = buf.shape[0]
    l1 = _gather_u32(buf, np.full(n, 12))
    if encoding == "cdr":
        start = 4 + _align(12 + l1, 4)
        ok = (buf[:, 0] == 0) & (buf[:, 1] == 1)
    else:
        start = 16 + l1
        ok = np.ones(n, bool)
    ok &= (l1 >= 0) & (start + 216 == buf.shape[1])
    parts: _Parts = []
    for s0 in {int(s) for s in start[ok]}:
        rows = np.flatnonzero(ok & (start == s0))
        block = np.ascontiguousarray(buf[rows, s0 : s0 + 216]).view("<f4")
        parts.append((rows, block.astype(np.float64).reshape(-1, 1, 18, 3)))
    return ok, parts


def _decode_many(
    datas: Sequence[bytes],
    encoding: str,
    generic: Callable[[bytes], object] | None,
    group: Callable[[U8, str], tuple[BoolArr, _Parts]],
    from_msg: Callable[[Any], tuple[F64, int]],
    layout: str,
    k: int,
) -> Decoded:
    """The batch decoder of a fixed-layout message: ``group`` reads the messages of one size
    (rows of ``buf``) that fit ``layout`` (the bool per row, and values (R, P, k, 3) per block of
    rows); the others, and empty messages, are decoded one by one by ``generic`` and read by
    ``from_msg``."""
    n_msgs = len(datas)
    parts: _Parts = []
    stamps = np.zeros(n_msgs, np.int64)
    slow: list[int] = []
    for idx, buf in _groups(datas):
        if buf.shape[1] == 0:
            slow.extend(idx.tolist())
            continue
        ok, blocks = group(buf, encoding)
        stamps[idx] = _stamps(buf, signed=encoding == "cdr")
        slow.extend(idx[~ok].tolist())
        parts.extend((idx[rows], vals) for rows, vals in blocks)
    for i in slow:
        if generic is None:
            raise ValueError(f"message {i} does not match the {layout} layout")
        vals1, stamp = from_msg(generic(datas[i]))
        parts.append((np.array([i]), vals1[None]))
        stamps[i] = stamp
    values, people = _stack(parts, n_msgs, k)
    return values, stamps, people


def _stack(parts: _Parts, n: int, k: int) -> tuple[F64, I64]:
    p = max((v.shape[1] for _, v in parts), default=0)
    out = np.full((n, p, k, 3), np.nan)
    people = np.zeros(n, np.int64)
    for idx, vals in parts:
        out[idx, : vals.shape[1]] = vals
        people[idx] = vals.shape[1]
    return out, people
