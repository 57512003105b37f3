"""Structural mutations of JSON keypoint documents: the project's JSON keypoint channel
(``gesturedata/Keypoints`` messages in MCAP files) and OpenPose ``--write_json`` frames.

A document is parsed, changed as a tree and written again, so the result is still JSON (or JSON
with one deliberately bad token): people counts (none, one, around and past the readers' limit
of 1,024), points per person (none, a few, the layout's count +- 1, past 1,024), point
dimensions, nesting (points wrapped deeper, a person as a list, documents nested past orjson's
depth limit), huge and tiny numbers (1e308, 1e309, 2^64, 1e-400), ``NaN`` / ``Infinity`` as bare
tokens and as strings, wrong types for any value, keys dropped, added or repeated, and
confidences whose count does not match the points.
"""

from __future__ import annotations

import json
import random
from typing import Any

_RAW = (
    "1e308",
    "1e309",
    "-1e309",
    "1e-400",
    "NaN",
    "Infinity",
    "-Infinity",
    "99999999999999999999999",
    "18446744073709551616",
    "-0",
    "2e9",
    "-9223372036854775809",
)
_WRONG: tuple[Any, ...] = (
    None,
    True,
    "",
    "NaN",
    "Infinity",
    "1.5",
    0,
    -1,
    1.5,
    2**64,
    [],
    {},
    [[]],
    {"x": 1},
    "x" * 1000,
)
_COUNTS = (0, 1, 2, 7, 1023, 1024, 1025, 3000)
_POINTS = (0, 1, 2, 24, 26, 67, 74, 75, 76, 1024, 1025, 5000)


class _Raw:
    """A token written as it is (not valid JSON on its own: NaN, 1e309, deep brackets)."""

    def __init__(self, text: str) -> None:
        self.text = text


def dumps(doc: Any) -> bytes:
    """JSON text of ``doc`` where :class:`_Raw` values are written verbatim."""
    raws: list[str] = []

    def default(o: object) -> str:
        if isinstance(o, _Raw):
            raws.append(o.text)
            return f"\x00raw{len(raws) - 1}\x00"
        raise TypeError(type(o).__name__)

    text = json.dumps(doc, default=default)
    for i, r in enumerate(raws):
        text = text.replace(f'"\\u0000raw{i}\\u0000"', r)
    return text.encode()


def _paths(node: Any, at: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    out = [at]
    if isinstance(node, dict):
        for k, v in node.items():
            out += _paths(v, (*at, k))
    elif isinstance(node, list):
        # long lists: a sample of their elements (the first, the last, a few between)
        idx = range(len(node)) if len(node) <= 8 else [0, 1, len(node) // 2, len(node) - 1]
        for i in idx:
            out += _paths(node[i], (*at, i))
    return out


def _get(doc: Any, path: tuple[Any, ...]) -> Any:
    for p in path:
        doc = doc[p]
    return doc


def _set(doc: Any, path: tuple[Any, ...], value: Any) -> Any:
    if not path:
        return value
    _get(doc, path[:-1])[path[-1]] = value
    return doc


def _deep(depth: int, inner: str = "0") -> _Raw:
    return _Raw("[" * depth + inner + "]" * depth)


def mutate_tree(doc: Any, rng: random.Random) -> Any:
    """One generic change at a random node: a wrong type, an extreme number, a list resized,
    a value wrapped, a key dropped or added, nesting past the depth limit."""
    path = rng.choice(_paths(doc))
    node = _get(doc, path)
    how = rng.choice(("wrong", "raw", "resize", "wrap", "drop", "add", "deep", "number"))
    if how == "resize" and isinstance(node, list) and node:
        n = rng.choice((0, 1, len(node) - 1, len(node) + 1, 2 * len(node), 1025, 10_000))
        return _set(doc, path, _repeat(node, n))
    if how == "drop" and isinstance(node, dict) and node:
        del node[rng.choice(list(node))]
        return doc
    if how == "add" and isinstance(node, dict):
        node[rng.choice(("", "people", "points", "x" * 200, "confidence", "\u0000"))] = rng.choice(
            _WRONG
        )
        return doc
    if how == "wrap":
        return _set(doc, path, [node] if rng.random() < 0.7 else {"v": node})
    if how == "deep":
        return _set(doc, path, _deep(rng.choice((100, 1000, 1023, 1024, 1025, 5000, 100_000))))
    if how == "number" and isinstance(node, (int, float)) and not isinstance(node, bool):
        return _set(doc, path, rng.choice((-node, node * 1e300, node + 0.5, 2**63, -(2**63))))
    if how == "raw":
        return _set(doc, path, _Raw(rng.choice(_RAW)))
    return _set(doc, path, rng.choice(_WRONG))


def _resize(items: list[Any], n: int) -> list[Any]:
    if not items:
        return items
    return (items * (n // len(items) + 1))[:n]


def _repeat(items: list[Any], n: int) -> _Raw:
    """``n`` elements of ``items`` over and over, as JSON text made once per element (fast for
    thousands of people)."""
    if not items or not n:
        return _Raw("[]")
    texts = [dumps(x).decode() for x in items]
    return _Raw("[" + ",".join((texts * (n // len(texts) + 1))[:n]) + "]")


def _object(data: bytes) -> dict[str, Any] | None:
    """``data`` parsed as a JSON object; None when it is not JSON, not an object, or nested too
    deeply for the json module (an earlier mutation of the same message nested it)."""
    try:
        doc = json.loads(data)
    except (ValueError, RecursionError):
        return None
    return doc if isinstance(doc, dict) else None


def mutate_keypoints(data: bytes, rng: random.Random) -> bytes:
    """A ``gesturedata/Keypoints`` message changed in shape, counts, numbers or types."""
    doc = _object(data)
    if doc is None:
        return data
    people = doc.get("people")
    how = rng.choice(("people", "points", "dims", "numbers", "confidence", "tree", "tree", "keys"))
    if how == "people" and isinstance(people, list):
        doc["people"] = _repeat(people, rng.choice(_COUNTS))
    elif how == "points" and isinstance(people, list) and people:
        n = rng.choice(_POINTS)
        for p in people if rng.random() < 0.5 else people[:1]:
            if isinstance(p, dict) and isinstance(p.get("points"), list):
                p["points"] = _resize(p["points"], n)
                if "confidence" in p and rng.random() < 0.5:
                    p["confidence"] = _resize(p["confidence"], n)
    elif how == "dims" and isinstance(people, list) and people:
        d = rng.choice((0, 1, 3, 4, 10))
        p = people[0]
        if isinstance(p, dict) and isinstance(p.get("points"), list):
            pts = p["points"]
            which = range(len(pts)) if rng.random() < 0.5 else [rng.randrange(len(pts) or 1)]
            for i in which:
                if i < len(pts) and isinstance(pts[i], list):
                    pts[i] = (pts[i] * 10)[:d]
    elif how == "numbers" and isinstance(people, list) and people:
        p = rng.choice(people)
        if isinstance(p, dict) and isinstance(p.get("points"), list) and p["points"]:
            pt = rng.choice(p["points"])
            if isinstance(pt, list) and pt:
                pt[rng.randrange(len(pt))] = rng.choice(
                    (_Raw(rng.choice(_RAW)), "NaN", "Infinity", None, 1e308, -1e308)
                )
    elif how == "confidence" and isinstance(people, list) and people:
        p = rng.choice(people)
        if isinstance(p, dict):
            k = len(p.get("points") or [])
            p["confidence"] = rng.choice(
                ([0.5] * max(0, k - 1), [0.5] * (k + 1), None, "x", 0.5, [_Raw("NaN")] * k, [])
            )
    elif how == "keys":
        key = rng.choice(("stamp_ns", "layout", "space", "frame_id", "people"))
        if rng.random() < 0.4:
            doc.pop(key, None)
        else:
            doc[key] = rng.choice(
                (*_WRONG, "BODY_25", "COCO_18", "MEDIAPIPE_33+HANDS", "metric", _Raw("1e309"))
            )
        if rng.random() < 0.2:  # the same key twice (the second wins in most parsers)
            text = dumps(doc)
            return text[:-1] + b', "people": [], "layout": "NOPE"}'
    else:
        doc = mutate_tree(doc, rng)
    return dumps(doc)


def mutate_openpose(data: bytes, rng: random.Random) -> bytes:
    """An OpenPose ``*_keypoints.json`` frame changed: people counts, flat keypoint arrays of
    the wrong length, 3D keys, extreme numbers, wrong types, nesting."""
    doc = _object(data)
    if doc is None:
        return data
    people = doc.get("people")
    how = rng.choice(("people", "length", "numbers", "key3d", "tree", "tree", "version"))
    if how == "people" and isinstance(people, list):
        doc["people"] = _repeat(people or [{}], rng.choice((0, 1, 2, 7, 100, 1025)))
    elif how == "length" and isinstance(people, list) and people:
        p = rng.choice(people)
        keys = [k for k, v in p.items() if isinstance(v, list)] if isinstance(p, dict) else []
        if keys:
            k = rng.choice(keys)
            n = rng.choice((0, 1, 2, 74, 76, 78, 100, 3 * 1025, 3 * 5000))
            p[k] = _resize(p[k], n) if p[k] else [0.5] * n
    elif how == "numbers" and isinstance(people, list) and people:
        p = rng.choice(people)
        keys = [k for k, v in p.items() if isinstance(v, list) and v] if isinstance(p, dict) else []
        if keys:
            arr = p[rng.choice(keys)]
            arr[rng.randrange(len(arr))] = rng.choice((_Raw(rng.choice(_RAW)), "NaN", None))
    elif how == "key3d" and isinstance(people, list) and people and isinstance(people[0], dict):
        p = people[0]
        flat = p.pop("pose_keypoints_2d", [0.0] * 75)
        p["pose_keypoints_3d"] = _resize(flat, rng.choice((100, 75, 99, 0)))
    elif how == "version":
        doc["version"] = rng.choice((*_WRONG, 1.0, 1.7, 99))
    else:
        doc = mutate_tree(doc, rng)
    return dumps(doc)
