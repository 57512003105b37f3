"""The project's own JSON keypoint channel (MCAP ``message_encoding="json"``).

Schema name ``gesturedata/Keypoints`` (encoding ``jsonschema``). One message per frame::

    {"stamp_ns": 1700000000033333333,     # int, ns since the Unix epoch (0: use the log time)
     "layout": "BODY_25+HANDS",           # a name from gesturedata.layouts
     "space": "pixel",                    # pixel | normalized | metric (metres)
     "frame_id": "camera_optical",        # coordinate frame of the points
     "image_size": [640, 480],            # optional, pixels
     "people": [{"points": [[x, y], ...], # K points of D = 2 or 3 numbers; null = missing
                 "confidence": [c, ...]}]}# optional, K values in [0, 1] (default 1)

A message is refused before it is parsed when its bytes show that it is larger than any real
frame (see :func:`refusal`): more people than
:data:`~gesturedata.ingest._reader_limits.MAX_PEOPLE_PER_MESSAGE`, more points than that many people
of :data:`~gesturedata.ingest._reader_limits.MAX_POINTS_PER_PERSON`, or more than
:data:`~gesturedata.ingest._reader_limits.MAX_JSON_MESSAGE_BYTES`. The JSON parser is never given
such a message: a 7.5 KB MCAP of one message of 200,000 people made it build 1.5 GB of Python lists
(and crash).
"""

from __future__ import annotations

import contextlib
import gc
import json
from collections.abc import Callable, Iterator, Sequence
from itertools import chain
from typing import Any

import numpy as np
import numpy.typing as npt

from gesturedata.ingest._reader_limits import (
    MAX_JSON_MESSAGE_BYTES,
    MAX_PEOPLE_PER_MESSAGE,
    MAX_POINTS_PER_PERSON,
)
from gesturedata.layouts import n_points

__all__ = [
    "KEYPOINTS_JSONSCHEMA",
    "SCAN_FROM_BYTES",
    "JsonKeypointError",
    "JsonKeypointLimitError",
    "check_sizes",
    "decode_keypoints_batch",
    "decode_keypoints_json",
    "keypoints_json",
    "refusal",
]

KEYPOINTS_JSONSCHEMA: dict[str, Any] = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "title": "gesturedata/Keypoints",
    "type": "object",
    "required": ["stamp_ns", "layout", "space", "people"],
    "properties": {
        "stamp_ns": {"type": "integer", "minimum": 0},
        "layout": {"type": "string"},
        "space": {"enum": ["pixel", "normalized", "metric"]},
        "frame_id": {"type": "string"},
        "image_size": {"type": "array", "items": {"type": "integer"}, "minItems": 2, "maxItems": 2},
        "people": {
            "type": "array",
            "items": {
                "type": "object",
                "required": ["points"],
                "properties": {
                    "points": {
                        "type": "array",
                        "items": {
                            "anyOf": [
                                {"type": "null"},
                                {"type": "array", "items": {"type": "number"}},
                            ]
                        },
                    },
                    "confidence": {"type": "array", "items": {"type": "number"}},
                },
            },
        },
    },
}


class JsonKeypointError(ValueError):
    """A JSON keypoint message does not follow the schema (message index and reason)."""


class JsonKeypointLimitError(JsonKeypointError):
    """A JSON keypoint message is over one of the readers' limits (message index, the limit's
    name and value)."""


SCAN_FROM_BYTES = 1 << 16
"""Messages up to this size are parsed without the byte counts of :func:`refusal` (64 KiB hold
at most ~30,000 JSON values, milliseconds of parsing; a message of a few people is ~5-30 KB)."""

_MAX_ARRAYS = MAX_PEOPLE_PER_MESSAGE * (MAX_POINTS_PER_PERSON + 2) + 2
"""Most ``[`` and ``null`` a message of the most people of the most points can hold (a points
and a confidence array per person, a point an array or null, and ``image_size``)."""


def refusal(payload: bytes, start: int = 0, stop: int | None = None) -> str | None:
    """Why a raw JSON keypoint message (``payload[start:stop]``, counted in place) is refused
    before it is parsed, or None.

    Upper bounds from byte counts (C speed, no parsing): every person is a JSON object, so the
    ``{`` other than the message's own bound its people; every point is an array or ``null``, so
    ``[`` and ``null`` bound its points. Braces and brackets inside strings only raise the
    bounds, which real messages (short ``layout``, ``space`` and ``frame_id`` strings) stay far
    below. Messages up to :data:`SCAN_FROM_BYTES` are not counted (the caller skips them).
    """
    stop = len(payload) if stop is None else stop
    size = stop - start
    objects = payload.count(b"{", start, stop) - 1
    if objects > MAX_PEOPLE_PER_MESSAGE:
        return (
            f"holds up to {objects} people ({objects + 1} JSON objects in {size} bytes), over "
            f"the limit of MAX_PEOPLE_PER_MESSAGE = {MAX_PEOPLE_PER_MESSAGE} people per message"
        )
    arrays = payload.count(b"[", start, stop) + payload.count(b"null", start, stop)
    if arrays > _MAX_ARRAYS:
        return (
            f"holds up to {arrays} points (JSON arrays and nulls in {size} bytes), more than "
            f"{MAX_PEOPLE_PER_MESSAGE} people of at most MAX_POINTS_PER_PERSON = "
            f"{MAX_POINTS_PER_PERSON} points each can have"
        )
    if size > MAX_JSON_MESSAGE_BYTES:
        return (
            f"is {size} bytes, over the limit of MAX_JSON_MESSAGE_BYTES = "
            f"{MAX_JSON_MESSAGE_BYTES} bytes per JSON keypoint message"
        )
    return None


def check_sizes(data: Sequence[bytes], offset: int = 0) -> None:
    """Raise :class:`JsonKeypointLimitError` for the first message of ``data`` that
    :func:`refusal` refuses (``offset``: index of the batch's first message in the channel)."""
    if not data or max(map(len, data)) <= SCAN_FROM_BYTES:
        return
    for i, payload in enumerate(data):
        if len(payload) > SCAN_FROM_BYTES:
            why = refusal(payload)
            if why is not None:
                raise JsonKeypointLimitError(f"message {offset + i} {why}")


def keypoints_json(
    points: npt.ArrayLike,
    confidence: npt.ArrayLike | None,
    *,
    stamp_ns: int,
    layout: str,
    space: str,
    frame_id: str = "",
    image_size: tuple[int, int] | None = None,
) -> bytes:
    """Encode one frame as a ``gesturedata/Keypoints`` JSON message.

    Parameters
    ----------
    points
        (P, K, D) coordinates in ``space`` units; NaN points are written as null.
    confidence
        (P, K) in [0, 1], or None.
    """
    pts = np.asarray(points, dtype=np.float64)
    conf = None if confidence is None else np.asarray(confidence, dtype=np.float64)
    people = []
    for j in range(pts.shape[0]):
        plist = [None if np.isnan(p).any() else [float(v) for v in p] for p in pts[j]]
        person: dict[str, Any] = {"points": plist}
        if conf is not None:
            person["confidence"] = [float(c) for c in conf[j]]
        people.append(person)
    doc: dict[str, Any] = {
        "stamp_ns": int(stamp_ns),
        "layout": layout,
        "space": space,
        "frame_id": frame_id,
        "people": people,
    }
    if image_size is not None:
        doc["image_size"] = [int(image_size[0]), int(image_size[1])]
    return json.dumps(doc, allow_nan=False).encode()


def _full_points(pts: list[Any]) -> npt.NDArray[np.float64] | None:
    """(K, D) array of a person's points when every point is present with 2 or 3 numbers, else
    None (a null point or a ragged list: the caller checks point by point)."""
    try:
        arr = np.asarray(pts, dtype=np.float64)
    except (TypeError, ValueError):
        return None
    if arr.ndim != 2 or arr.shape[1] not in (2, 3):
        return None
    return arr


def _decode_uniform(
    docs: Sequence[Any],
) -> (
    tuple[npt.NDArray[np.float64], npt.NDArray[np.int64], npt.NDArray[np.int64], dict[str, Any]]
    | None
):
    """Batch decoder for the common case: one layout and space, every present person with all
    K points of the same dimension D and K confidences (frames may hold any number of people,
    none included). Python touches each message and each person once (list comprehensions);
    the points and the confidences of the whole batch become one array each by a single
    ``numpy.array`` over the nested lists, whose inferred dtype and shape are the checks: a
    null point, a string, a ragged list or an int past 64 bits gives another dtype or shape
    (or raises). Numbers become float64 exactly as the general decoder's ``numpy.asarray``
    makes them. None when the batch is not of that kind: the general decoder then validates
    it message by message and says what is wrong."""
    if not docs or not all(type(d) is dict for d in docs):
        return None
    try:
        layouts = {d["layout"] for d in docs}
        spaces = {d["space"] for d in docs}
        if len(layouts) != 1 or len(spaces) != 1:
            return None
        first = docs[0]
        layout, space = first["layout"], first["space"]
        k = n_points(layout)
        stamps = np.fromiter((d["stamp_ns"] for d in docs), np.int64, count=len(docs))
        people_lists = [d["people"] for d in docs]
        if set(map(type, people_lists)) != {list}:
            return None
        counts = np.fromiter(map(len, people_lists), np.int64, count=len(docs))
        if int(counts.max()) > MAX_PEOPLE_PER_MESSAGE:
            return None  # the general decoder names the message
        persons = list(chain.from_iterable(people_lists))
        if not persons or set(map(type, persons)) != {dict}:
            return None
        pts_lists = [p["points"] for p in persons]
        conf_lists = [p["confidence"] for p in persons]
        if set(map(type, pts_lists)) != {list} or set(map(type, conf_lists)) != {list}:
            return None
        pts = np.array(pts_lists)
        conf = np.array(conf_lists)
    except (KeyError, TypeError, ValueError, OverflowError):
        return None
    m = len(persons)
    if pts.dtype.kind not in "if" or conf.dtype.kind not in "if":
        return None  # null points (object), strings, bools only, ints past 64 bits
    if pts.ndim != 3 or pts.shape[:2] != (m, k) or pts.shape[2] not in (2, 3):
        return None
    if conf.shape != (m, k):
        return None
    d = int(pts.shape[2])
    p_max = int(counts.max())
    values = np.full((len(docs), p_max, k, d + 1), np.nan)
    if p_max == 1:  # the common case: at most one person per frame
        rows = np.flatnonzero(counts)
        values[rows, 0, :, :d] = pts
        values[rows, 0, :, d] = conf
    else:
        rows = np.repeat(np.arange(len(docs)), counts)
        slots = np.arange(m) - np.repeat(np.cumsum(counts) - counts, counts)
        values[rows, slots, :, :d] = pts
        values[rows, slots, :, d] = conf
    return values, stamps, counts, _stream_meta(first, layout, space, k, d)


def _stream_meta(doc: dict[str, Any], layout: str, space: str, k: int, d: int) -> dict[str, Any]:
    """What a stream's first message says of all: layout, space, frame id, image size; ``k``
    points of ``d`` coordinates."""
    return {
        "layout": layout,
        "space": space,
        "frame_id": str(doc.get("frame_id", "")),
        "image_size": tuple(doc["image_size"]) if doc.get("image_size") else None,
        "k": k,
        "d": d,
    }


@contextlib.contextmanager
def _gc_paused() -> Iterator[None]:
    """Pause Python's cyclic garbage collector (restored afterwards, also on an error).

    Parsing a batch makes millions of lists and floats; each few hundred container allocations
    trigger a collection that walks the young objects, which on a 30 Hz hour of messages costs
    more than the parsing itself. Parsed JSON holds no reference cycles, so reference counting
    frees all of it: nothing is left for the collector to find.
    """
    was = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was:
            gc.enable()


def decode_keypoints_batch(
    data: Sequence[bytes], parse: Callable[[bytes], Any], offset: int = 0
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.int64], npt.NDArray[np.int64], dict[str, Any]]:
    """Parse a batch of raw JSON keypoint messages with ``parse`` (the channel's checked
    decoder, one message at a time so a damaged one is named as before) and decode them with
    :func:`decode_keypoints_json`, the garbage collector paused meanwhile (see
    :func:`_gc_paused`). Returns and raises as :func:`decode_keypoints_json`; ``parse``'s own
    errors pass through. A message that :func:`refusal` refuses is never parsed: it raises
    :class:`JsonKeypointLimitError`."""
    check_sizes(data, offset)
    with _gc_paused():
        return decode_keypoints_json([parse(b) for b in data], offset)


def decode_keypoints_json(
    docs: Sequence[Any], offset: int = 0
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.int64], npt.NDArray[np.int64], dict[str, Any]]:
    """Decode parsed JSON keypoint messages.

    Returns
    -------
    values
        (N, P, K, D+1) float64 coordinates then confidence; a null point is (0, .., 0) with
        confidence 0 (read as missing), empty slots NaN.
    stamps
        (N,) int64 ns.
    people
        (N,) int64 persons per message.
    meta
        ``layout``, ``space``, ``frame_id``, ``image_size`` and ``d`` of the first message.

    Raises
    ------
    JsonKeypointError
        A message lacks a field, changes layout or space mid-stream, or has a wrong point count;
        :class:`JsonKeypointLimitError` when it has more people than
        :data:`~gesturedata.ingest._reader_limits.MAX_PEOPLE_PER_MESSAGE`.
    """
    fast = _decode_uniform(docs)
    if fast is not None:
        return fast
    meta: dict[str, Any] = {}
    rows: list[list[Any]] = []
    stamps = np.zeros(len(docs), np.int64)
    for i, doc in enumerate(docs):
        where = f"message {offset + i}"
        if not isinstance(doc, dict):
            raise JsonKeypointError(f"{where} is not a JSON object")
        try:
            layout, space, people = doc["layout"], doc["space"], doc["people"]
            stamps[i] = int(doc["stamp_ns"])
        except (KeyError, TypeError, ValueError) as err:
            raise JsonKeypointError(f"{where} lacks or has a bad field {err}") from err
        if not meta:
            try:
                k = n_points(layout)
            except (KeyError, ValueError) as err:
                raise JsonKeypointError(f"{where} names an unknown layout {layout!r}") from err
            meta = _stream_meta(doc, layout, space, k, 0)
        elif (layout, space) != (meta["layout"], meta["space"]):
            raise JsonKeypointError(
                f"{where} switches to layout {layout!r} / space {space!r} from "
                f"{meta['layout']!r} / {meta['space']!r}"
            )
        if isinstance(people, list) and len(people) > MAX_PEOPLE_PER_MESSAGE:
            raise JsonKeypointLimitError(
                f"{where} holds {len(people)} people, over the limit of "
                f"MAX_PEOPLE_PER_MESSAGE = {MAX_PEOPLE_PER_MESSAGE} people per message"
            )
        persons: list[tuple[Any, Any]] = []
        for j, person in enumerate(people):
            pts = person.get("points") if isinstance(person, dict) else None
            if not isinstance(pts, list) or len(pts) != meta["k"]:
                got = len(pts) if isinstance(pts, list) else "no"
                raise JsonKeypointError(
                    f"{where}, person {j}: {got} points, layout {meta['layout']} needs {meta['k']}"
                )
            arr = _full_points(pts)
            if arr is not None:
                if meta["d"] == 0:
                    meta["d"] = arr.shape[1]
                if arr.shape[1] != meta["d"]:
                    raise JsonKeypointError(f"{where}: points must all have 2 or 3 numbers")
                persons.append((arr, person.get("confidence")))
                continue
            persons.append((pts, person.get("confidence")))
            for p in pts:
                if p is not None:
                    if meta["d"] == 0:
                        meta["d"] = len(p)
                    if len(p) != meta["d"] or meta["d"] not in (2, 3):
                        raise JsonKeypointError(f"{where}: points must all have 2 or 3 numbers")
        rows.append(persons)
    d = meta.get("d") or 2
    meta["d"] = d
    k = meta.get("k", 0)
    p_max = max((len(r) for r in rows), default=0)
    values = np.full((len(docs), p_max, k, d + 1), np.nan)
    people = np.array([len(r) for r in rows], np.int64)
    for i, persons in enumerate(rows):
        for j, (pts, conf) in enumerate(persons):
            if isinstance(pts, np.ndarray):
                null = np.zeros(k, dtype=bool)
                values[i, j, :, :d] = pts
            else:
                null = np.array([p is None for p in pts])
                filled = [p if p is not None else [0.0] * d for p in pts]
                values[i, j, :, :d] = np.asarray(filled, dtype=np.float64)
            c = np.ones(k) if conf is None else np.asarray(conf, dtype=np.float64)
            if c.shape != (k,):
                raise JsonKeypointError(f"message {offset + i}, person {j}: confidence needs {k}")
            values[i, j, :, d] = np.where(null, 0.0, c)
    return values, stamps, people, meta
