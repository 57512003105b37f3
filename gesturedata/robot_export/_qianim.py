"""Choregraphe / QiSDK timeline animations (``.qianim``, ``Animation typeVersion="2.0"``).

Written as SoftBank's own files are (``shared/data/robot_animations/qianim_softbank_solitaries``):
the same elements and attributes (``Animation typeVersion xmlns:editor``; ``ActuatorCurve
actuator mute alwaysVisible unit fps``; ``Key frame value``; ``Tangent side abscissaParam
ordinateParam editor:interpType``), NAOqi actuator names, angles in degrees and hands
``dimensionless`` 0 … 1, and Choregraphe's automatic (``bezier_auto``) tangents — the first key
with a right tangent only, the last with a left one only, abscissa a third of the neighbouring
interval (frames), ordinate from the neighbours' slope, flat at a local extremum, scaled down
where it would overshoot a neighbour. A Bézier segment with such tangents stays between its two
keys' values, so positions within the limits at the keys are within them in between. Its speed
between the keys can pass the chord's (up to 3 times it in the worst case; 1.33 times on
smooth data): a segment whose peak speed (:func:`peak_speeds`) would pass the joint's maximum
is given straight tangents on its chord (``editor:interpType="bezier"``, Choregraphe's name for
a tangent set by hand), whose speed is the keys' step, within the limit. ``export.json`` counts
them (``straight_segments``).

Keys lie at integer frames. At the default frame rate (the data's rate when it is a whole
number of Hz) there is one key per frame of the data, its value the data's; at another ``fps``
(Choregraphe's timeline default is 25, as in SoftBank's files) the data is resampled linearly
onto every frame of the animation first.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np
import numpy.typing as npt

from gesturedata.errors import DatasetError
from gesturedata.robot_export._limit_check import LimitCounts, enforce, warn_counts
from gesturedata.robot_export._meta import ExportResult, metadata
from gesturedata.robot_export._source import ExportSource, Piece, load_source, pieces
from gesturedata.robots import get_robot
from gesturedata.types import F64
from gesturedata.util.files import atomic_dir

__all__ = ["EDITOR_NS", "auto_tangents", "export_qianim", "peak_speeds", "qianim_text"]


EDITOR_NS = "http://www.aldebaran.com/animation/editor"
"""The ``editor`` namespace of SoftBank's ``.qianim`` files."""
HANDS = frozenset({"LHand", "RHand"})
_DEG = 180.0 / math.pi


def auto_tangents(frames: F64, values: F64) -> tuple[F64, F64]:
    """Choregraphe's automatic (``bezier_auto``) tangents of a key curve.

    Parameters
    ----------
    frames
        (K,) strictly increasing key frames.
    values
        (K,) key values, in the curve's unit (degrees, or hand opening).

    Returns
    -------
    left, right
        Each (K, 2): ``(abscissaParam, ordinateParam)`` offsets from the key (frames, curve unit);
        the left abscissa is negative. The first key's left and the last key's right tangent are
        the degenerate ``(0, 0)`` (not written).
    """
    f = np.asarray(frames, dtype=np.float64)
    v = np.asarray(values, dtype=np.float64)
    n = f.size
    if n == 0:
        return np.zeros((0, 2)), np.zeros((0, 2))
    fl, fr = np.r_[f[:1], f[:-1]], np.r_[f[1:], f[-1:]]
    vl, vr = np.r_[v[:1], v[:-1]], np.r_[v[1:], v[-1:]]
    slope = np.zeros(n)
    inner = np.zeros(n, dtype=bool)
    inner[1:-1] = True
    between = inner & (np.minimum(vl, vr) < v) & (v < np.maximum(vl, vr))
    slope[between] = (vr[between] - vl[between]) / (fr[between] - fl[between])
    # anti-overshoot: the tangent's height may not pass a neighbour's value
    for far, near in ((fr - f, vr - v), (f - fl, v - vl)):
        h = slope * far / 3.0
        over = between & (np.abs(h) > np.abs(near))
        slope[over] *= near[over] / h[over]
    dx_left, dx_right = -(f - fl) / 3.0, (fr - f) / 3.0
    left = np.stack([dx_left, dx_left * slope], axis=1)
    right = np.stack([dx_right, dx_right * slope], axis=1)
    return left, right


def _num(x: float) -> str:
    """A number in at most 10 significant digits (``-0`` kept, as SoftBank's files write it)."""
    return format(float(x), ".10g")


def peak_speeds(frames: F64, values: F64, left: F64, right: F64) -> F64:
    """Largest speed of each Bézier segment between consecutive keys, curve units per frame.

    With tangent abscissas at a third of the interval (as :func:`auto_tangents` gives) the
    abscissa is linear in the curve parameter ``u``, so the speed is ``|y'(u)| / dx`` with
    ``y'(u) / 3 = a (1-u)^2 + 2 c u (1-u) + b u^2`` (``a`` the right tangent's height at the
    first key, ``b`` the left one's at the second, negated, ``c = dy - a - b``): largest at an
    end or at the parabola's vertex.

    Parameters
    ----------
    frames
        (K,) key frames.
    values
        (K,) key values (curve unit).
    left, right
        (K, 2) tangents (abscissa, ordinate) from :func:`auto_tangents`.

    Returns
    -------
    numpy.ndarray
        (K - 1,) float64 peak ``|dy/dframe|`` per segment.
    """
    dx = np.diff(frames)
    a, b = right[:-1, 1], -left[1:, 1]
    c = np.diff(values) - a - b
    u = np.clip(
        np.divide(a - c, a - 2 * c + b, out=np.zeros_like(a), where=(a - 2 * c + b) != 0), 0, 1
    )
    at_u = a * (1 - u) ** 2 + 2 * c * u * (1 - u) + b * u**2
    peak = np.maximum(np.maximum(np.abs(a), np.abs(b)), np.abs(at_u))
    out: F64 = 3.0 * peak / dx
    return out


def _curve_lines(
    joint: str, fps: int, frames: npt.NDArray[np.int64], values: F64, vmax: float
) -> tuple[list[str], int]:
    hand = joint in HANDS
    unit = "dimensionless" if hand else "degree"
    shown = [_num(x) for x in (values if hand else values * _DEG)]
    written = np.array([float(s) for s in shown])
    f = frames.astype(np.float64)
    left, right = auto_tangents(f, written)
    kind_left = np.full(f.size, "bezier_auto", dtype=object)
    kind_right = kind_left.copy()
    # a segment whose curve would pass the joint's maximum speed between its keys (the keys'
    # own steps respect it) is made straight: both its tangents on the chord ("bezier", as
    # Choregraphe calls a tangent set by hand)
    limit = (vmax if hand else vmax * _DEG) / fps * (1 + 1e-9)
    fast: list[int] = (
        np.flatnonzero(peak_speeds(f, written, left, right) > limit).tolist() if f.size > 1 else []
    )
    for k in fast:
        step = (written[k + 1] - written[k]) / 3.0
        right[k, 1], left[k + 1, 1] = step, -step
        kind_right[k] = kind_left[k + 1] = "bezier"
    lines = [
        f'  <ActuatorCurve actuator={quoteattr(joint)} mute="0" alwaysVisible="1" '
        f'unit="{unit}" fps="{fps}">'
    ]
    n = frames.size
    for k in range(n):
        lines.append(f'    <Key frame="{int(frames[k])}" value="{shown[k]}">')
        for side, tan, kind, present in (
            ("left", left[k], kind_left[k], k > 0),
            ("right", right[k], kind_right[k], k < n - 1),
        ):
            if present:
                lines.append(
                    f'      <Tangent side="{side}" abscissaParam="{_num(tan[0])}" '
                    f'ordinateParam="{_num(tan[1])}" editor:interpType="{kind}"/>'
                )
        lines.append("    </Key>")
    lines.append("  </ActuatorCurve>")
    return lines, len(fast)


def qianim_text(
    joints: tuple[str, ...],
    fps: int,
    frames: npt.NDArray[np.int64],
    q: F64,
    vmax: F64,
    comment: str = "",
) -> tuple[str, int]:
    """The ``.qianim`` XML of keys at integer ``frames``.

    Parameters
    ----------
    joints
        J actuator names (NAOqi naming).
    fps
        Frames per second of the animation.
    frames
        (K,) strictly increasing integer key frames, from 0.
    q
        (K, J) key values: radians (written in degrees), hands 0 … 1 (``dimensionless``).
    vmax
        (J,) maximum speeds, rad/s (hands 1/s): a segment whose Bézier would pass its joint's
        between the keys gets straight tangents.
    comment
        Text of an XML comment after the declaration (provenance); ``--`` is not allowed there
        and is replaced.

    Returns
    -------
    text, straightened
        The document (UTF-8 declared, one element per line as SoftBank's files) and the number
        of segments given straight tangents.
    """
    lines = ['<?xml version="1.0" encoding="utf-8"?>']
    if comment:
        lines.append(f"<!-- {comment.replace('--', '- -')} -->")
    lines.append(f'<Animation typeVersion="2.0" xmlns:editor="{EDITOR_NS}">')
    straightened = 0
    for j, joint in enumerate(joints):
        curve, n = _curve_lines(joint, fps, frames, q[:, j], float(vmax[j]))
        lines.extend(curve)
        straightened += n
    lines.append("</Animation>")
    return "\n".join(lines) + "\n", straightened


def _default_fps(rate_hz: float) -> int:
    whole = round(rate_hz)
    return int(whole) if whole >= 1 and abs(rate_hz - whole) < 1e-6 else 25


def _keys(piece: Piece, fps: int) -> tuple[npt.NDArray[np.int64], F64, F64]:
    """Integer key frames, their times (s from the recording start) and (K, J) values: the
    data's own frames when they lie on the animation's frame grid, else the data resampled
    linearly onto every frame."""
    t0 = float(piece.times_s[0])
    pos = (piece.times_s - t0) * fps
    frames = np.rint(pos).astype(np.int64)
    if np.all(np.abs(pos - frames) < 1e-6) and np.all(np.diff(frames) > 0):
        return frames, piece.times_s, piece.q
    last = math.floor(float(pos[-1]) + 1e-9)
    frames = np.arange(last + 1, dtype=np.int64)
    times = t0 + frames / fps
    q = np.stack(
        [np.interp(times, piece.times_s, piece.q[:, j]) for j in range(piece.q.shape[1])], axis=1
    )
    return frames, times, q


def export_qianim(
    source: str | Path | ExportSource,
    out: str | Path,
    *,
    robot: str | None = None,
    per: str = "sequence",
    fps: int | None = None,
    force: bool = False,
) -> ExportResult:
    """Write Choregraphe timeline animations, one ``.qianim`` per unit sequence or recording.

    Parameters
    ----------
    source
        Dataset folder, trajectory parquet, or an :class:`ExportSource` loaded already.
    out
        Folder to create (atomically): ``NAME.qianim`` files and ``export.json`` (metadata: robot,
        rate, source path and hash, per-animation frames and times, the limits' changes).
    robot
        Export target (None: the data's robot); another robot's data is refused.
    per
        ``"sequence"`` (one animation per unit sequence, the default) or ``"recording"``.
    fps
        Frames per second of the animations (default: the data's rate when it is a whole
        number, else 25); other rates resample the data linearly.
    force
        Replace an existing ``out``.

    Returns
    -------
    ExportResult
        What was written.
    """
    src = source if isinstance(source, ExportSource) else load_source(source, robot=robot)
    rate = _default_fps(src.rate_hz) if fps is None else int(fps)
    if fps is not None and (int(fps) != fps or not 1 <= fps <= 1000):
        raise DatasetError(
            f"fps {fps!r} is not a whole number of frames per second in 1 … 1000",
            field="fps",
            value=fps,
        )
    counts = LimitCounts()
    docs: list[tuple[str, str]] = []
    items: list[dict[str, object]] = []
    n_values = n_keys = straightened = 0
    _, _, vmax = get_robot(src.robot).limits(src.joints)
    for piece in pieces(src, per):
        frames, times, q = _keys(piece, rate)
        segs = None if per == "recording" else np.zeros(frames.size, dtype=np.int32)
        q = enforce(src.robot, src.joints, times, q, segs, counts)
        n_values += q.size
        n_keys += int(frames.size)
        name = f"{piece.name}.qianim"
        comment = (
            f"gesturedata export: robot {src.robot}, data rate {src.rate_hz:g} Hz, "
            f"animation {rate} fps; source {src.path} (sha256 {src.sha256}); "
            f"recording {piece.recording}"
            + (f" segment {piece.segment}" if piece.segment >= 0 else "")
        )
        text, n_straight = qianim_text(src.joints, rate, frames, q, vmax, comment)
        straightened += n_straight
        docs.append((name, text))
        items.append(
            {
                "file": name,
                "recording": piece.recording,
                "segment": piece.segment if piece.segment >= 0 else None,
                "keys": int(frames.size),
                "last_frame": int(frames[-1]),
                "start_s": round(float(times[0]), 6),
                "duration_s": round(float(frames[-1]) / rate, 6),
            }
        )
    warn_counts(counts, src.robot, "qianim", n_values)
    meta = metadata("qianim", src, per, counts, items)
    meta["fps"] = rate
    meta["straight_segments"] = straightened
    out = Path(out)
    with atomic_dir(out, force=force) as tmp:
        for name, text in docs:
            (tmp / name).write_text(text, encoding="utf-8")
        (tmp / "export.json").write_text(json.dumps(meta, indent=2) + "\n")
    files = (*(out / name for name, _ in docs), out / "export.json")
    return ExportResult(
        "qianim",
        out,
        files,
        src.robot,
        src.rate_hz,
        per,
        len(docs),
        n_keys,
        counts.as_dict(),
        meta,
    )
