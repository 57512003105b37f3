"""Fast path of the JSON keypoint channel: simdjson, vouched for by one message per skeleton.

A message's *skeleton* is its bytes without the characters numbers are made of
(``0-9 . - + e E``). Two valid JSON messages with the same skeleton have the same structure:
the same objects with the same keys in the same order (up to those characters inside strings),
the same arrays with the same lengths, the same strings and literals in the same places; only
the numbers (and digits or ``e`` inside strings) differ. So the first message of each skeleton
(its *representative*) is checked with the general decoder (:mod:`gesturedata.ingest._jsonkp`,
whose checks and error messages are the reference), and only when that decoder accepts it, its
keys are the schema's own (no duplicate, no escape that could spell another key), its people
have all their points and confidences, and the simdjson decoding below gives the general
decoder's numbers bit for bit, are later messages of that skeleton decoded by simdjson alone:
parsed by a strict RFC 8259 parser, their stamp an int in [0, 2^63), their layout and space
the batch's, their people as many as the representative's, every point and confidence a
number (``as_buffer`` refuses null, bools and strings). The only structure the skeleton does
not fix is ``[]`` against ``[x]``, which these checks and the buffer lengths rule out.

Every message the fast path cannot vouch for (another skeleton, a null point, a missing
confidence, several layouts, a parse error) is decoded by the general decoder together with
the batch's first message, and the two parts are merged; a batch whose merge could differ from
the general decoder's result (points of another dimension, an error anywhere) is decoded whole
by the general decoder, which gives today's values and raises today's errors.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import simdjson

from gesturedata.ingest._jsonkp import (
    JsonKeypointLimitError,
    _gc_paused,
    check_sizes,
    decode_keypoints_batch,
    decode_keypoints_json,
)
from gesturedata.ingest._jsonkp_parts import Decoded, Fast, Parts, channel_major, fill_fast, merge

__all__ = ["SkeletonDecoder"]

NUMBER_BYTES = b"0123456789.-+eE"
"""Bytes a JSON number is made of; outside strings JSON has no other use for them."""

MAX_SKELETONS = 4096
"""Distinct skeletons remembered per channel; later new ones go to the general decoder."""

_TOP_KEYS = frozenset({"stamp_ns", "layout", "space", "frame_id", "image_size", "people"})
_PERSON_KEYS = frozenset({"points", "confidence"})
_STAMP_END = 1 << 63
_UNSEEN: Any = object()
_SIMDJSON_ERRORS = (ValueError, RuntimeError, TypeError, KeyError, IndexError, AttributeError)
"""What pysimdjson raises on a document it refuses or a field of another type (AttributeError:
a pysimdjson whose buffers lack ``size``, whose messages then all take the general decoder)."""


@dataclass(frozen=True)
class _Shape:
    """What a vouched skeleton fixes: layout, space, people P, points K and their dimension D
    (0 when P = 0)."""

    layout: str
    space: str
    people: int
    k: int
    d: int


class SkeletonDecoder:
    """Decoder of one JSON keypoint channel's batches (see the module docstring).

    Parameters
    ----------
    parse
        The channel's checked JSON decoder (payload -> object; raises the reader's error on a
        message that is not JSON), used for every message the fast path does not decode.

    Notes
    -----
    Not thread-safe (one simdjson parser); one instance per channel read. Starts no thread.
    """

    def __init__(self, parse: Callable[[bytes], Any]) -> None:
        self._parse = parse
        self._shapes: dict[bytes, _Shape | None] = {}
        self._parser = simdjson.Parser()
        self.fast_messages = 0
        """Messages decoded by the fast path so far (for tests and benchmarks)."""

    def decode(self, data: Sequence[bytes], offset: int = 0) -> Decoded:
        """Decode a batch of raw messages; returns and raises as
        :func:`~gesturedata.ingest._jsonkp.decode_keypoints_batch` (``offset``: index of the
        batch's first message in the channel, for error messages)."""
        return self.decode_parts(data, offset).full()

    def decode_parts(self, data: Sequence[bytes], offset: int = 0) -> Parts:
        """As :meth:`decode`, the batch kept in its general and its fast part (which
        :meth:`Parts.add_to` appends to an accumulator without assembling the whole)."""
        with _gc_paused():
            out = self._decode(data) if data else None
        if out is not None:
            return out
        values, stamps, people, meta = decode_keypoints_batch(data, self._parse, offset)
        k, d = int(meta["k"]), int(meta["d"])
        none = np.empty((0, k, d))
        return Parts(values, np.zeros(len(data), bool), none, none[..., 0], stamps, people,
                     values.shape[1], meta)  # fmt: skip

    # -- batch ------------------------------------------------------------------------------------
    def _decode(self, data: Sequence[bytes]) -> Parts | None:
        """The merged result, or None when the general decoder must decode the whole batch."""
        try:
            check_sizes(data)
        except JsonKeypointLimitError:
            return None  # never parsed: the general decoder raises it with the message's index
        try:
            doc0 = self._parse(data[0])
        except Exception:  # the general decoder raises it again, as today
            return None
        if type(doc0) is not dict:
            return None
        layout, space = doc0.get("layout"), doc0.get("space")
        fast = Fast([], [], [], [], [], set())
        slow = [0]
        shapes, extract = self._shapes, self._extract
        for i in range(1, len(data)):
            payload = data[i]
            shape = shapes.get(payload.translate(None, NUMBER_BYTES), _UNSEEN)
            if shape is _UNSEEN:
                shape = self._new_skeleton(payload)
            if (
                shape is not None
                and shape.layout == layout
                and shape.space == space
                and extract(payload, shape, fast)
            ):
                fast.rows.append(i)
            else:
                slow.append(i)
        if len(fast.d) > 1:
            return None
        try:
            docs = [doc0] + [self._parse(data[i]) for i in slow[1:]]
            part = decode_keypoints_json(docs, 0)
        except Exception:  # the general decoder raises it again, with its index
            return None
        merged = merge(len(data), slow, docs, part, fast)
        if merged is not None:
            self.fast_messages += len(fast.rows)
        return merged

    # -- skeletons --------------------------------------------------------------------------------
    def _new_skeleton(self, payload: bytes) -> _Shape | None:
        """Vouch for (or refuse) the skeleton of ``payload``, first seen, and remember it."""
        if len(self._shapes) >= MAX_SKELETONS:
            return None
        skeleton = payload.translate(None, NUMBER_BYTES)
        shape = self._shapes[skeleton] = self._vouch(payload, skeleton)
        return shape

    def _vouch(self, payload: bytes, skeleton: bytes) -> _Shape | None:
        """The shape of a new skeleton from its representative ``payload``, or None when the
        fast path may not decode messages of this skeleton."""
        if b"\\" in skeleton or b"null" in skeleton:
            return None  # an escape can spell any key; a null point needs the general decoder
        try:
            doc = self._parse(payload)
            values, stamps, people, meta = decode_keypoints_json([doc], 0)
        except Exception:  # not vouched: the general decoder decides about it
            return None
        if not (_keys_ok(self._parser, payload) and type(meta["layout"]) is str):
            return None
        n_people = int(people[0])
        d = int(meta["d"]) if n_people else 0
        shape = _Shape(meta["layout"], meta["space"], n_people, int(meta["k"]), d)
        trial = Fast([0], [], [], [], [], set())
        if not self._extract(payload, shape, trial) or trial.stamps[0] != int(stamps[0]):
            return None
        if n_people:  # the same float64 bits as the general decoder's
            mine = channel_major(values.shape[0], values.shape[1], values.shape[2], d)
            fill_fast(mine, trial, shape.k, d)
            if not np.array_equal(mine.view(np.uint64), values.view(np.uint64)):
                return None
        return shape

    def _extract(self, payload: bytes, shape: _Shape, out: Fast) -> bool:
        """Decode ``payload`` of a vouched skeleton into ``out``; False (``out`` unchanged)
        when any per-message check fails. The document's proxies are locals: they are gone
        when this returns, before the parser parses the next message."""
        n, k, d = shape.people, shape.k, shape.d
        try:
            doc: Any = self._parser.parse(payload)
            stamp = doc["stamp_ns"]
            if type(stamp) is not int or not 0 <= stamp < _STAMP_END:
                return False
            if doc["layout"] != shape.layout or doc["space"] != shape.space:
                return False
            people = doc["people"]
            if len(people) != n:
                return False
            if n <= 1:  # the common cases, without the per-person list below
                if n:
                    person = people[0]
                    pts = person["points"].as_buffer(of_type="d")
                    conf = person["confidence"].as_buffer(of_type="d")
                    if pts.size != 8 * k * d or conf.size != 8 * k:  # bytes
                        return False
                    out.points.append(pts)
                    out.confidence.append(conf)
                    out.d.add(d)
                out.stamps.append(stamp)
                out.people.append(n)
                return True
            found = []
            for j in range(n):
                person = people[j]
                pts = person["points"].as_buffer(of_type="d")
                conf = person["confidence"].as_buffer(of_type="d")
                if pts.size != 8 * k * d or conf.size != 8 * k:  # bytes
                    return False
                found.append((pts, conf))
        except _SIMDJSON_ERRORS:
            self._parser = simdjson.Parser()  # the traceback may keep proxies of the old one
            return False
        out.stamps.append(stamp)
        out.people.append(n)
        for pts, conf in found:
            out.points.append(pts)
            out.confidence.append(conf)
        if n:
            out.d.add(d)
        return True


def _keys_ok(parser: Any, payload: bytes) -> bool:
    """The message's keys are the schema's, each once (simdjson lists duplicates, which the
    general decoder's parser would silently merge), and every person has exactly points and
    confidence."""
    try:
        doc = parser.parse(payload)
        keys = list(doc.keys())
        ok = len(set(keys)) == len(keys) and _TOP_KEYS.issuperset(keys)
        people = doc["people"]
        for j in range(len(people) if ok else 0):
            person = people[j]
            pkeys = list(person.keys())
            ok = ok and len(pkeys) == 2 and _PERSON_KEYS.issuperset(pkeys)
            del person
        del people, doc
    except _SIMDJSON_ERRORS:
        return False
    return ok
