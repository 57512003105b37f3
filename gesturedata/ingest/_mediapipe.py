"""MediaPipe Holistic / Pose CSV exports (the layout of ``mediapipe_flesh``).

A trial is ``<name>_body.csv`` (``time`` in ms, then 33 landmarks x X, Y, Z, visibility in image-
normalised coordinates), optionally ``<name>_body_world.csv`` (the same in metres, hip-centred,
MediaPipe's world frame: x to the image right, y down, z away from the camera),
``<name>_hands.csv`` and ``<name>_hands_world.csv`` (``time``, then 21 x X, Y, Z of the left hand
and 21 of the right). Columns are read by position: the body header names ``RIGHT_EYE_OUTER``
twice. A hands row holds both hands (127 fields), one hand (64 fields: which one is found from
the body's wrists, nearest wins) or none; rows are matched to body rows by their time.
"""

from __future__ import annotations

import io
import warnings
from pathlib import Path

import numpy as np

from gesturedata.errors import GestureDataWarning, IngestError
from gesturedata.ingest import _arrow_text
from gesturedata.ingest._assemble import PeopleAccumulator, Stacked
from gesturedata.ingest._mediapipe_lift import Lift, estimate_lift, lift_landmarks
from gesturedata.types import F64

__all__ = ["SUFFIXES", "read_mediapipe_trial", "trial_prefix"]

SUFFIXES = ("_body_world.csv", "_hands_world.csv", "_body.csv", "_hands.csv")
_BODY_FIELDS = 1 + 33 * 4
_HAND_FIELDS = 21 * 3
_L_WRIST, _R_WRIST = 15, 16


_FAST_MIN_BYTES = _arrow_text.MIN_BYTES
"""Smaller files go straight to ``loadtxt``."""


def trial_prefix(path: Path) -> Path | None:
    """The trial prefix of any of a trial's files, or of a prefix itself; None if not a trial."""
    for suffix in SUFFIXES:
        if path.name.endswith(suffix):
            return path.with_name(path.name[: -len(suffix)])
    if Path(f"{path}_body.csv").is_file():
        return path
    return None


def _rows(path: Path) -> list[list[str]]:
    try:
        lines = path.read_text().splitlines()
    except (OSError, UnicodeDecodeError) as err:
        raise IngestError(f"cannot read MediaPipe CSV {path}: {err}", path=path) from err
    if not lines or not lines[0].startswith("time"):
        raise IngestError(
            f"{path} does not start with a 'time,...' header: not a MediaPipe CSV export",
            path=path,
        )
    return [ln.split(",") for ln in lines[1:] if ln.strip()]


def _numbers(path: Path, rows: list[list[str]], what: str) -> F64:
    """The rows as numbers; an empty cell (the tracker lost the point) is NaN, a missing value.

    Raises
    ------
    IngestError
        A cell that is neither empty nor a number (named, with its row and column).
    """
    cleaned = [[c if c.strip() else "nan" for c in r] for r in rows]
    try:
        return np.array(cleaned, dtype=np.float64)
    except ValueError:
        for i, r in enumerate(cleaned):
            for j, c in enumerate(r):
                try:
                    float(c)
                except ValueError:
                    raise IngestError(
                        f"{path}, row {i + 2}, column {j + 1}: a {what} value {c[:30]!r} is not a "
                        "number (empty cells are read as missing points; other text is not)",
                        path=path,
                        value=c[:30],
                    ) from None
        raise


def _nanmean_points(xy: F64) -> F64:
    """(N, 1, 2) mean of the finite points of each hand (N, 21, 2); NaN for a hand with none."""
    ok = np.isfinite(xy).all(axis=-1, keepdims=True)
    n = ok.sum(axis=1, keepdims=True)
    total = np.where(ok, xy, 0.0).sum(axis=1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        out: F64 = np.where(n > 0, total / np.maximum(n, 1), np.nan)
    return out


def _missing_cells(values: F64) -> int:
    """Empty or NaN values among the landmark columns (the time column excluded)."""
    return int(np.count_nonzero(np.isnan(values[:, 1:])))


def _read_numeric_csv(path: Path, n_fields: int) -> F64 | None:
    """Fast path: the whole CSV as (rows, n_fields) float64 (columns by position, the header
    skipped: it repeats a name; blank lines skipped, as the line-by-line reader does). None when
    the file is not that regular — an empty or non-numeric field, a row of another length — so the
    line-by-line reader says what is wrong. pyarrow's C++ reader for large files (the same values
    bit for bit, see :mod:`._arrow_text`), else numpy's; neither breaks in forked workers."""
    try:
        raw = path.read_bytes()
    except OSError:
        return None
    if not raw.startswith(b"time"):
        return None
    values: F64 | None = None
    if len(raw) >= _FAST_MIN_BYTES:
        start = raw.find(b"\n") + 1
        if start > 0:
            values = _arrow_text.read_regular(
                raw, start, n_fields, raw.count(b"\n") + 1, delimiter=","
            )
    if values is None:
        try:
            values = np.loadtxt(
                io.BytesIO(raw), delimiter=",", skiprows=1, ndmin=2, dtype=np.float64
            )
        except ValueError:
            return None
    if values.shape[0] == 0 or values.shape[1] != n_fields or not np.isfinite(values[:, 0]).all():
        return None
    out: F64 = np.ascontiguousarray(values)
    return out


def _read_body(path: Path) -> F64:
    fast = _read_numeric_csv(path, _BODY_FIELDS)
    if fast is not None:
        return fast
    rows = _rows(path)
    bad = [i for i, r in enumerate(rows) if len(r) != _BODY_FIELDS]
    if bad:
        raise IngestError(
            f"{path}: row {bad[0] + 2} has {len(rows[bad[0]])} fields; a MediaPipe body row needs "
            f"{_BODY_FIELDS} (time + 33 landmarks x 4). Is this a Pose export with another "
            "landmark set?",
            path=path,
            value=len(rows[bad[0]]),
        )
    if not rows:
        raise IngestError(f"{path} has a header but no rows", path=path)
    values = _numbers(path, rows, "body")
    timed = np.isfinite(values[:, 0])
    if not timed.all():
        warnings.warn(
            f"{path}: {int((~timed).sum())} of {timed.size} rows have no time; they are left out",
            GestureDataWarning,
            stacklevel=4,
        )
        values = values[timed]
        if not values.shape[0]:
            raise IngestError(f"{path}: no row has a time", path=path)
    return values


def _read_hands(path: Path, times: F64, body_img: F64 | None) -> tuple[F64, int]:
    """(T, 42, 3) hand points aligned to body ``times`` (ms), NaN where no hand or an empty
    cell; and the number of empty or NaN cells the file's hand rows hold."""
    out = np.full((times.shape[0], 42, 3), np.nan)
    empty = 0
    key = {round(float(t), 3): i for i, t in enumerate(times)}
    for n_fields in (1 + 2 * _HAND_FIELDS, 1 + _HAND_FIELDS):
        rows = [r for r in _rows(path) if len(r) == n_fields]
        if not rows:
            continue
        vals = _numbers(path, rows, "hand")
        empty += _missing_cells(vals)
        at = np.array([key.get(round(float(t), 3), -1) for t in vals[:, 0]])
        ok = at >= 0
        hands = vals[ok, 1:].reshape(-1, n_fields // _HAND_FIELDS, 21, 3)
        if hands.shape[1] == 2:
            out[at[ok]] = hands.reshape(-1, 42, 3)
            continue
        one = hands[:, 0]
        if body_img is None:
            left = np.ones(one.shape[0], bool)
        else:
            lw = body_img[at[ok], _L_WRIST, :2]
            rw = body_img[at[ok], _R_WRIST, :2]
            # the hand's wrist, or the mean of its points where an empty cell lost the wrist;
            # a body wrist that is missing counts as infinitely far
            wr = np.where(np.isnan(one[:, :1, :2]), _nanmean_points(one[..., :2]), one[:, :1, :2])
            dl = np.linalg.norm(wr[:, 0] - lw, axis=1)
            dr = np.linalg.norm(wr[:, 0] - rw, axis=1)
            left = np.nan_to_num(dl, nan=np.inf) <= np.nan_to_num(dr, nan=np.inf)
        out[at[ok][left], :21] = one[left]
        out[at[ok][~left], 21:] = one[~left]
    return out, empty


def _trial_hands(
    have: dict[str, Path],
    hand_file: Path | None,
    world: bool,
    times_ms: F64,
    img_lm: F64 | None,
    empty_cells: dict[str, int],
) -> F64:
    """(T, 42, 3) hands of a trial (NaN where none); ``empty_cells`` gets the hands file's
    count. World hands that repeat the image values are left missing, with a warning."""
    hands = np.full((times_ms.shape[0], 42, 3), np.nan)
    if world and hand_file is not None and "_hands.csv" in have:
        img_hands, _ = _read_hands(have["_hands.csv"], times_ms, img_lm)
        world_hands, hand_empty = _read_hands(hand_file, times_ms, img_lm)
        if np.array_equal(img_hands, world_hands, equal_nan=True):
            warnings.warn(
                f"{hand_file.name} repeats the image-normalised values of {have['_hands.csv'].name}"
                " (not metres), so the metric result leaves the hands missing; use "
                "--image-coords (Python: read_mediapipe(path, image_coords=True)) to read the "
                "image landmarks, lifted to 3-D, with hands",
                GestureDataWarning,
                stacklevel=4,
            )
            return hands
        empty_cells[hand_file.name] = hand_empty
        return world_hands
    if hand_file is not None:
        hands, empty_cells[hand_file.name] = _read_hands(hand_file, times_ms, img_lm)
    return hands


def read_mediapipe_trial(
    path: Path,
    *,
    world: bool = True,
    image_coords: bool = False,
    image_size: tuple[int, int] | None = None,
) -> tuple[Stacked, str, Path, Lift | None]:
    """Read one trial; returns (arrays, space, prefix, lift). ``log_ns`` holds the times in ns.

    ``world=True`` prefers the ``*_world.csv`` files (metres) and lifts the image landmarks to
    metric 3-D (:mod:`._mediapipe_lift`) where there are none; ``image_coords=True`` lifts the
    image landmarks even where world files exist (``image_size`` = (width, height) in pixels
    when known, else estimated); ``world=False`` reads the image coordinates as they are
    (normalised 2-D). ``lift`` says how the points were lifted (None when they were not).
    """
    if image_coords:
        world = False
    prefix = trial_prefix(path)
    if prefix is None:
        raise IngestError(f"{path} is not a MediaPipe trial file", path=path)
    files = {s: Path(f"{prefix}{s}") for s in SUFFIXES}
    have = {s: p for s, p in files.items() if p.is_file() and (world or "world" not in s)}
    if "_body.csv" not in have and "_body_world.csv" not in have:
        raise IngestError(
            f"{prefix}: no {prefix.name}_body.csv or _body_world.csv; a MediaPipe trial needs its "
            "body file",
            path=path,
        )
    body_img = _read_body(have["_body.csv"]) if "_body.csv" in have else None
    lifting = image_coords or (world and "_body_world.csv" not in have)
    world = "_body_world.csv" in have
    body = _read_body(have["_body_world.csv"]) if world or body_img is None else body_img
    times_ms = body[:, 0]
    body_file = have["_body_world.csv"] if world else have["_body.csv"]
    empty_cells = {body_file.name: _missing_cells(body)}
    lm = body[:, 1:].reshape(-1, 33, 4)
    img_lm = None if body_img is None else body_img[:, 1:].reshape(-1, 33, 4)
    if img_lm is not None and img_lm.shape[0] != lm.shape[0]:
        img_lm = None
    hands = np.full((lm.shape[0], 42, 3), np.nan)
    hand_file = have.get("_hands_world.csv") if world else have.get("_hands.csv")
    try:
        hands = _trial_hands(have, hand_file, world, times_ms, img_lm, empty_cells)
    except IngestError as err:
        # the body is still a recording: read it, and say why the hands are missing
        warnings.warn(
            f"{prefix.name}: the hands file cannot be read ({err}); the body is read and the "
            "hands are missing",
            GestureDataWarning,
            stacklevel=3,
        )
        hands = np.full((lm.shape[0], 42, 3), np.nan)
    lift = None
    if lifting and body_img is not None:
        lift = estimate_lift(lm, image_size=image_size, path=prefix)
        if lift.confidence == "low":
            lo, hi = lift.aspect_range
            warnings.warn(
                f"{prefix.name}: image landmarks lifted to 3-D with an estimated image aspect "
                f"(width/height) of {lift.aspect:.3g}, of low confidence (anything from "
                f"{lo:.3g} to {hi:.3g} fits the body about as well); pass --image-size "
                "WIDTHxHEIGHT (Python: image_size=(w, h)) when the video's size is known",
                GestureDataWarning,
                stacklevel=3,
            )
        lifted, hands = lift_landmarks(lm, hands, lift)
        lm = np.concatenate([lifted, lm[..., 3:]], axis=-1)
    d = 3 if world or lift is not None else 2
    # an empty or NaN coordinate or visibility: the point is missing (confidence 0), as an
    # undetected one
    body_gone = np.isnan(lm[..., :d]).any(axis=-1) | np.isnan(lm[..., 3])
    values = np.zeros((lm.shape[0], 1, 75, d + 1))
    values[:, 0, :33, :d] = np.where(body_gone[..., None], 0.0, lm[..., :d])
    values[:, 0, :33, d] = np.where(body_gone, 0.0, lm[..., 3])
    values[:, 0, 33:, :d] = hands[..., :d]
    values[:, 0, 33:, d] = np.where(np.isnan(hands[..., 0]), 0.0, 1.0)
    none = np.asarray(np.isnan(hands).any(axis=-1), dtype=bool)
    values[:, 0, 33:][none] = 0.0  # no hand: (0, 0) with confidence 0 = missing
    t_ns = np.round(times_ms * 1e6).astype(np.int64)
    acc = PeopleAccumulator(75, d, capacity=lm.shape[0], zero_missing=False)
    acc.add(values, np.ones(lm.shape[0], np.int64), np.zeros_like(t_ns), t_ns)
    stacked = acc.finish()
    miss = np.broadcast_to(none[:, None, :], stacked.confidence[:, :, 33:].shape)
    stacked.points[:, :, 33:][miss] = np.nan
    stacked.confidence[:, :, 33:][miss] = 0.0
    if body_gone.any():
        gone = np.broadcast_to(body_gone[:, None, :], stacked.confidence[:, :, :33].shape)
        stacked.points[:, :, :33][gone] = np.nan
        stacked.confidence[:, :, :33][gone] = 0.0
    found = {name: n for name, n in empty_cells.items() if n}
    if found:
        warnings.warn(
            f"{prefix.name}: "
            + ", ".join(f"{n} empty or NaN values in {name}" for name, n in found.items())
            + " (where the tracker lost a point): read as missing points",
            GestureDataWarning,
            stacklevel=3,
        )
    return stacked, ("metric" if d == 3 else "normalized"), prefix, lift
