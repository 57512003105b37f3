"""The JSON keypoint channel's fast path (:class:`SkeletonDecoder`) against the general decoder.

The oracle is :func:`decode_keypoints_batch` (the general decoder, today's results and errors):
on every batch the fast path must give the same values (bit for bit), stamps, people counts
and metadata, or raise the same error with the same message. Batches are drawn at random (valid
and invalid messages, then mutated in the characters numbers are made of, which keeps their
skeleton and so reaches the fast path's own checks), plus hand-written cases for every rule the
fast path relies on. ``read()`` is compared with the fast path switched off on written files.
"""

from __future__ import annotations

import random
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gesturedata.ingest import KEYPOINTS_JSONSCHEMA, keypoints_json, read
from gesturedata.ingest._assemble import PeopleAccumulator
from gesturedata.ingest._jsonkp import decode_keypoints_batch
from gesturedata.ingest._jsonkp_fast import NUMBER_BYTES, SkeletonDecoder
from gesturedata.ingest._mcap import _decoder_for

PATH, TOPIC = Path("rec.mcap"), "/humans/keypoints"
K = {"COCO_18": 18, "HAND_21": 21}


def _parse() -> Callable[[bytes], object]:
    return _decoder_for(PATH, TOPIC, "json", None)


def _outcome(fn: Callable[[], Any]) -> tuple[Any, ...]:
    try:
        values, stamps, people, meta = fn()
    except Exception as err:  # the oracle's error is part of the result compared
        return ("error", type(err).__name__, str(err))
    return (
        "ok",
        values.shape,
        values.tobytes(),
        stamps.tobytes(),
        people.tobytes(),
        sorted(meta.items()),
    )


def assert_same(batches: Sequence[Sequence[bytes]]) -> int:
    """Decode ``batches`` in turn with one SkeletonDecoder and with the general decoder (as
    ``read()`` does, up to the first error); both must agree. Returns the fast messages."""
    parse = _parse()
    dec = SkeletonDecoder(parse)
    seen = 0
    for data in batches:
        want = _outcome(lambda d=data, s=seen: decode_keypoints_batch(d, parse, s))
        got = _outcome(lambda d=data, s=seen: dec.decode(d, s))
        assert got == want
        if want[0] == "error":
            break
        _assert_same_accumulated(data, dec, parse, seen)
        seen += len(data)
    return dec.fast_messages


def _assert_same_accumulated(
    data: Sequence[bytes], dec: SkeletonDecoder, parse: Callable[[bytes], object], seen: int
) -> None:
    """The batch's parts appended to an accumulator (dense rows apart) as the general
    decoder's whole batch is: the same float32 points, confidences and counts."""
    values, stamps, people, meta = decode_keypoints_batch(data, parse, seen)
    log_ns = np.arange(len(data), dtype=np.int64)
    fast = dec.fast_messages
    out = []
    for add in (
        lambda acc: acc.add(values, people, stamps, log_ns),
        lambda acc: dec.decode_parts(data, seen).add_to(acc, log_ns),
    ):
        acc = PeopleAccumulator(int(meta["k"]), int(meta["d"]), capacity=3)
        add(acc)
        got = acc.finish()
        out.append((got.points.tobytes(), got.points.shape, got.confidence.tobytes(),
                    got.stamps.tobytes(), got.nonfinite))  # fmt: skip
    assert out[0] == out[1]
    dec.fast_messages = fast  # decoded twice here: counted once


# -- messages -------------------------------------------------------------------------------------
def _number(rng: random.Random, odd: bool) -> str:
    """A JSON number in one of the spellings writers use; with ``odd``, now and then an edge
    case (signed zeros, sub-normals, ints past 2^53, 2^63 and 2^64, over- and underflow)."""
    kind = rng.random() if odd else 1.0
    if kind < 0.03:
        return rng.choice(["-0", "-0.0", "0e0", "1E+2", "1e-400", "5e-324", "1e400"])
    if kind < 0.05:  # orjson and simdjson differ past 2^64
        return str(rng.choice([1, -1]) * rng.choice([2**53 + 1, 2**63 - 1, 2**63 + 7, 2**64 + 1]))
    if rng.random() < 0.1:
        return str(rng.randint(-1000, 1000))
    x = rng.choice([rng.uniform(-700, 700), rng.uniform(0, 1), rng.uniform(-1e300, 1e300)])
    return rng.choice([repr(x), f"{x:.4f}", f"{x:.17e}", f"{x:E}", f"{x:.3f}"])


def _template(rng: random.Random, layout: str) -> dict[str, Any]:
    """A message structure: people, points, nulls, confidence, extra and odd keys."""
    k = K.get(layout, 18)
    n_people = rng.choice([0, 1, 1, 1, 2, 3])
    plain = rng.random() < 0.5  # what writers make; else any of the odd structures
    d = rng.choice([2, 3])

    def odd(p: float) -> bool:
        return not plain and rng.random() < p

    return {
        "layout": layout,
        "space": rng.choice(["pixel", "metric", "metric", "normalized"]),
        "people": n_people,
        "d": [4 if odd(0.1) else d if plain else rng.choice([2, 3]) for _ in range(n_people)],
        "k": [k - 1 if odd(0.05) else k for _ in range(n_people)],
        "nulls": [
            {rng.randrange(k) for _ in range(2)} if odd(0.3) else set() for _ in range(n_people)
        ],
        "conf": [rng.choice(["no", "short"]) if odd(0.2) else "yes" for _ in range(n_people)],
        "stamp": rng.choice(["float", "negative", "big", "string"]) if odd(0.2) else "int",
        "numbers": odd(0.5),
        "extra": odd(0.1),
        "dup": odd(0.1),
        "escape": odd(0.1),
        "image_size": rng.random() < 0.3,
        "space_after": rng.choice([" ", "", "\n "]),
    }


def _message(rng: random.Random, t: dict[str, Any], i: int) -> bytes:
    """One message of template ``t`` with fresh numbers."""
    sp = t["space_after"]

    def arr(items: list[str]) -> str:
        return "[" + f",{sp}".join(items) + "]"

    stamp = {
        "int": str(1_700_000_000_000_000_000 + i * 33_333_333 + rng.randint(0, 9)),
        "float": "1.7e18",
        "negative": "-5",
        "big": str(2**63 + rng.randint(0, 9)),
        "string": '"12"',
    }[t["stamp"]]
    people = []
    for j in range(t["people"]):
        pts = [
            "null"
            if p in t["nulls"][j]
            else arr([_number(rng, t["numbers"]) for _ in range(t["d"][j])])
            for p in range(t["k"][j])
        ]
        fields = [f'"points":{sp}{arr(pts)}']
        n_conf = {"yes": t["k"][j], "short": t["k"][j] - 1, "no": 0}[t["conf"][j]]
        if t["conf"][j] != "no":
            fields.append(
                f'"confidence":{sp}{arr([_number(rng, t["numbers"]) for _ in range(n_conf)])}'
            )
        if t["extra"]:
            fields.append('"id": 7')
        people.append("{" + f",{sp}".join(fields) + "}")
    key = '"stamp\\u005fns"' if t["escape"] else '"stamp_ns"'
    fields = [f"{key}:{sp}{stamp}", f'"layout": "{t["layout"]}"', f'"space": "{t["space"]}"']
    fields.append('"frame_id": "camera_color_optical_frame"')
    if t["image_size"]:
        fields.append('"image_size": [640, 480]')
    if t["dup"]:
        fields.append(f'"stamp_ns": {rng.randint(1, 99)}')
    fields.append(f'"people":{sp}{arr(people)}')
    return ("{" + f",{sp}".join(fields) + "}").encode()


def _mutate(rng: random.Random, payload: bytes) -> bytes:
    """Change, insert or delete one of the characters numbers are made of (the skeleton stays)
    or, rarely, any byte."""
    b = bytearray(payload)
    spots = [i for i, c in enumerate(b) if c in NUMBER_BYTES]
    if rng.random() < 0.1 or not spots:
        b[rng.randrange(len(b))] = rng.randrange(256)
        return bytes(b)
    i = rng.choice(spots)
    what = rng.random()
    if what < 0.5:
        b[i] = rng.choice(NUMBER_BYTES)
    elif what < 0.8:
        b.insert(i, rng.choice(NUMBER_BYTES))
    else:
        del b[i]
    return bytes(b)


def _batches(seed: int) -> list[list[bytes]]:
    rng = random.Random(seed)
    layout = rng.choice(list(K))
    templates = [_template(rng, layout) for _ in range(rng.randint(1, 3))]
    if rng.random() < 0.15:  # another layout mid-stream (an error) or an unknown one
        templates.append(_template(rng, rng.choice(["HAND_21", "NOPE"])))
    mutate = rng.random() < 0.5
    out, i = [], 0
    for _ in range(rng.randint(1, 3)):
        batch = []
        for _ in range(rng.randint(1, 12)):
            msg = _message(rng, rng.choice(templates), i)
            if mutate and rng.random() < 0.3:
                msg = _mutate(rng, msg)
            batch.append(msg)
            i += 1
        out.append(batch)
    return out


@settings(
    max_examples=80,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow],
)
@given(st.integers(0, 2**32 - 1))
def test_random_batches_decode_as_the_general_decoder(seed: int) -> None:
    assert_same(_batches(seed))


@pytest.mark.slow  # several seconds: the fuller target (make test-slow, CI)
def test_random_batches_reach_the_fast_path() -> None:
    """The random batches are not all refused: the comparison above covers the fast path."""
    fast = sum(assert_same(_batches(seed)) for seed in range(200))
    assert fast > 300  # of about 2,600 messages (410 when written)


# -- the rules, one by one ------------------------------------------------------------------------
def _clean(
    i: int,
    *,
    people: int = 1,
    d: int = 3,
    layout: str = "COCO_18",
    nulls: int = 0,
    odd: bool = False,
) -> bytes:
    """Message ``i`` as the project's writer makes it (``nulls`` null points in person 0;
    ``odd``: values the accumulator treats apart: a point at 0 with confidence 0 (missing),
    confidences past 1, below 0 and -0, a coordinate past float32's range)."""
    rng = np.random.default_rng(i)
    k = K.get(layout, 18)
    pts = np.round(rng.uniform(-2, 2, (people, k, d)), 4)
    pts[:1, :nulls] = np.nan
    conf = np.round(rng.uniform(0, 1, (people, k)), 3)
    if odd and people:
        pts[0, 1], conf[0, 1] = 0.0, 0.0
        conf[0, 2:5] = [1.5, -0.25, -0.0]
        pts[0, 5, 0] = 1e39 * (1 if i % 2 else -1)
        pts[0, 6, 1] = 5e-324
    return keypoints_json(pts, conf, stamp_ns=1000 + i, layout=layout, space="metric")


def _swap(msg: bytes, old: bytes, new: bytes) -> bytes:
    assert old in msg
    return msg.replace(old, new, 1)


def _stamp(msg: bytes, text: bytes) -> bytes:
    """``msg`` with its stamp written as ``text`` (the skeleton stays when ``text`` is a number)."""
    import re

    return re.sub(rb'"stamp_ns": \d+', b'"stamp_ns": ' + text, msg, count=1)


def _first_number(msg: bytes) -> bytes:
    start = msg.index(b"[[") + 2
    end = msg.index(b",", start)
    return msg[start:end]


CASES: dict[str, Callable[[int], bytes]] = {
    "clean": _clean,
    "minus zero int": lambda i: _swap(_clean(i), _first_number(_clean(i)), b"-0"),
    "minus zero float": lambda i: _swap(_clean(i), _first_number(_clean(i)), b"-0.0"),
    "int past 2^53": lambda i: _swap(_clean(i), _first_number(_clean(i)), str(2**53 + 1).encode()),
    "int past 2^63": lambda i: _swap(_clean(i), _first_number(_clean(i)), str(2**63 + 1).encode()),
    "int past 2^64": lambda i: _swap(_clean(i), _first_number(_clean(i)), str(2**64 + 1).encode()),
    "overflow": lambda i: _swap(_clean(i), _first_number(_clean(i)), b"1e400"),
    "underflow": lambda i: _swap(_clean(i), _first_number(_clean(i)), b"1e-400"),
    "bad number": lambda i: _swap(_clean(i), _first_number(_clean(i)), b"1.2.3"),
    "leading zero": lambda i: _swap(_clean(i), _first_number(_clean(i)), b"01"),
    "bool point": lambda i: _swap(_clean(i), _first_number(_clean(i)), b"true"),
    "string point": lambda i: _swap(_clean(i), _first_number(_clean(i)), b'"1"'),
    "null point": lambda i: _swap(_clean(i), b"[" + _first_number(_clean(i)), b"null, [0"),
    "float stamp": lambda i: _stamp(_clean(i), b"1.5e3"),
    "integral float stamp": lambda i: _stamp(_clean(i), b"1000.0"),
    "huge float stamp": lambda i: _stamp(_clean(i), b"1e19"),
    "negative stamp": lambda i: _stamp(_clean(i), b"-1"),
    "stamp 2^63": lambda i: _stamp(_clean(i), str(2**63).encode()),
    "stamp 2^64": lambda i: _stamp(_clean(i), str(2**64).encode()),
    "duplicate key, same value": lambda i: _swap(
        _clean(i), b'"layout"', b'"stamp_ns": 1000, "layout"'
    ),
    "duplicate key, other value": lambda i: _swap(
        _clean(i), b'"layout"', b'"stamp_ns": 1009, "layout"'
    ),
    "duplicate key": lambda i: _swap(_clean(i), b'"layout"', b'"stamp_ns": 7, "layout"'),
    "key spelt by digits": lambda i: _swap(_clean(i), b'"frame_id"', b'"stamp_n5s"'),
    "escaped key": lambda i: _swap(_clean(i), b'"stamp_ns"', b'"stamp\\u005fns"'),
    "confidence key altered": lambda i: _swap(_clean(i), b'"confidence"', b'"confidenc3e"'),
    "points key altered": lambda i: _swap(_clean(i), b'"points"', b'"point5s"'),
    "space altered": lambda i: _swap(_clean(i), b'"metric"', b'"m3etric"'),
    "layout altered": lambda i: _swap(_clean(i), b'"COCO_18"', b'"COCO_1"'),
    "layout to BODY_25": lambda i: _swap(_clean(i), b'"COCO_18"', b'"BODY_25"'),
    "nobody": lambda i: _clean(i, people=0),
    "people holds a number": lambda i: _swap(
        _clean(i, people=0), b'"people": []', b'"people": [5]'
    ),
    "people holds a list": lambda i: _swap(
        _clean(i, people=0), b'"people": []', b'"people": [[1]]'
    ),
    "two people": lambda i: _clean(i, people=2),
    "odd values": lambda i: _clean(i, odd=True),
    "odd values, two people": lambda i: _clean(i, people=2, odd=True),
    "2-D": lambda i: _clean(i, d=2),
    "no confidence": lambda i: _clean(i).split(b', "confidence"')[0] + b"}]}",
    "truncated": lambda i: _clean(i)[:-3],
    "bom": lambda i: b"\xef\xbb\xbf" + _clean(i),
    "not an object": lambda i: b"[1, 2]",
    "extra key": lambda i: _swap(_clean(i), b'"frame_id"', b'"extra": [1], "frame_id"'),
    "image size": lambda i: _swap(
        _clean(i), b'"frame_id"', b'"image_size": [640, 480], "frame_id"'
    ),
}


@pytest.mark.parametrize("name", list(CASES))
def test_each_rule_against_the_general_decoder(name: str) -> None:
    """A case's messages in every position of a batch of clean ones, alone, and repeated (so
    that a skeleton it shares is already vouched for, or its own is)."""
    make = CASES[name]
    cases = [make(i) for i in range(4)]
    # clean messages of every skeleton the cases are made from come first, so that a case
    # sharing one meets it vouched for
    clean = [_clean(10), _clean(11, people=0), _clean(12, people=2)]
    clean += [_clean(13), _clean(14, people=0), _clean(15, people=2)]
    for batch in (
        [*clean[:3], cases[0], *clean[3:]],
        [cases[0], *clean],
        [*clean, *cases],
        cases,
        [clean[0], cases[0], cases[1], clean[1], cases[2]],
    ):
        assert_same([batch])
        assert_same([clean, batch, clean])


def test_clean_messages_take_the_fast_path() -> None:
    """All but each batch's first message (and each new skeleton's first) by simdjson."""
    batches = [[_clean(i + 10 * b) for i in range(10)] for b in range(3)]
    assert assert_same(batches) == 27
    two_d = [[_clean(i, d=2, people=p) for i, p in enumerate([1, 0, 2, 1, 1, 0, 2])]]
    assert assert_same(two_d) == 6  # a skeleton's first message too, once vouched for


def test_null_first_message_then_fast_messages() -> None:
    """The batch's first message (general decoder) has only null points, so alone it says
    nothing of the dimension; the fast messages are 3-D: the merge makes them agree as the
    general decoder does."""
    null = _clean(0)
    doc = null.decode()
    import json

    parsed = json.loads(doc)
    parsed["people"][0]["points"] = [None] * 18
    first = json.dumps(parsed).encode()
    nobody = _clean(1, people=0)
    for head in ([first], [nobody], [first, nobody]):
        assert assert_same([[*head, *(_clean(i) for i in range(2, 8))]]) > 0


def test_dimension_change_is_the_general_decoders_error() -> None:
    batch = [_clean(0, d=2), _clean(1, d=3), _clean(2, d=3), _clean(3, d=3)]
    assert_same([batch])
    assert_same([[_clean(0, d=3), _clean(1, d=2), _clean(2, d=2), _clean(3, d=3)]])


def test_parser_survives_a_refused_message() -> None:
    """A message refused half way through its extraction (a bool among the points) and the
    clean ones after it: the parser is replaced, the next messages are still decoded fast."""
    bad = CASES["bool point"](3)
    batch = [_clean(0), _clean(1), bad, bad, *(_clean(i) for i in range(4, 9))]
    assert assert_same([batch]) >= 6


# -- read() with and without the fast path --------------------------------------------------------
def _write_json_mcap(path: Path, payloads: list[bytes], compression: str, chunk: int) -> Path:
    import json

    from mcap.writer import CompressionType, Writer

    comp = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "": CompressionType.NONE}
    with path.open("wb") as fh:
        w = Writer(fh, compression=comp[compression], chunk_size=chunk)
        w.start(profile="", library="gesturedata-tests")
        sid = w.register_schema(
            "gesturedata/Keypoints", "jsonschema", json.dumps(KEYPOINTS_JSONSCHEMA).encode()
        )
        cid = w.register_channel(TOPIC, "json", sid)
        for i, data in enumerate(payloads):
            t = 1_700_000_000_000_000_000 + i * 33_333_333
            w.add_message(cid, log_time=t, data=data, publish_time=t)
        w.finish()
    return path


def _read_both(path: Path, monkeypatch: pytest.MonkeyPatch) -> tuple[Any, Any]:
    def summary() -> tuple[Any, ...]:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                rec = read(path)
            except Exception as err:  # both reads must fail alike
                return ("error", type(err).__name__, str(err))
        seq = rec.people
        assert seq is not None
        return (
            seq.times.tobytes(),
            seq.points.tobytes(),
            seq.confidence.tobytes(),
            seq.start_ns,
            seq.provenance,
            seq.layout,
            seq.space,
            seq.frame_id,
            seq.image_size,
            rec.counts,
            # the reader's own warnings; numpy's RuntimeWarning for a coordinate past
            # float32's range is issued once per cast, and the fast path casts in other runs
            [str(w.message) for w in caught if not issubclass(w.category, RuntimeWarning)],
        )

    fast = summary()
    with monkeypatch.context() as m:
        m.setattr(SkeletonDecoder, "_decode", lambda self, data: None)
        general = summary()
    return fast, general


@pytest.mark.parametrize("compression", ["zstd", "lz4", ""])
def test_read_is_the_same_with_the_fast_path(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, compression: str
) -> None:
    """Written files with null points, nobody, several people, a repeated stamp and one out
    of order, in small chunks and small batches; and one with a bad number half way."""
    import gesturedata.ingest._mcap as mcap_module

    monkeypatch.setattr(mcap_module, "BATCH_BYTES", 4096)
    rng = random.Random(5)
    msgs = []
    for i in range(300):
        people = rng.choice([0, 1, 1, 1, 2])
        msg = _clean(
            i, people=people, layout="HAND_21", nulls=2 if i % 37 == 5 else 0, odd=i % 3 == 0
        )
        if i % 50 == 7:  # a repeated stamp, then one out of order
            msg = _swap(msg, b'"stamp_ns": ', b'"stamp_ns": 1' + b"0" * 3 + b', "x": ')
        msgs.append(msg)
    path = _write_json_mcap(tmp_path / "a.mcap", msgs, compression, 2048)
    fast, general = _read_both(path, monkeypatch)
    assert fast == general and fast[0] != "error"
    bad = [*msgs[:150], CASES["bad number"](1), *msgs[150:]]
    path = _write_json_mcap(tmp_path / "b.mcap", bad, compression, 2048)
    fast, general = _read_both(path, monkeypatch)
    assert fast == general and fast[0] == "error"


def test_read_is_the_same_on_the_shared_mcap_files(
    shared_data: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The real MCAP files (no keypoints in them: the same error, naming what they hold)."""
    files = sorted((shared_data / "bags").rglob("*.mcap"))
    assert files
    for path in files:
        fast, general = _read_both(path, monkeypatch)
        assert fast == general


def test_add_dense_is_add_of_one_person_rows() -> None:
    """PeopleAccumulator.add_dense against add() on the same rows as (N, 1, K, D+1) values,
    with what JSON cannot carry too (NaN, infinities), zero points, clipped confidences, rows
    without their person, several calls and a growing capacity."""
    rng = np.random.default_rng(4)
    k, d = 7, 3
    accs = [PeopleAccumulator(k, d, capacity=2), PeopleAccumulator(k, d, capacity=2)]
    for _ in range(5):
        n = int(rng.integers(1, 9))
        has = rng.random(n) < 0.7
        m = int(has.sum())
        pts = rng.normal(size=(m, k, d))
        conf = rng.uniform(-0.5, 1.5, (m, k))
        pts[rng.random((m, k, d)) < 0.05] = np.nan
        pts[rng.random((m, k, d)) < 0.05] = np.inf
        conf[rng.random((m, k)) < 0.05] = -np.inf
        zero = rng.random((m, k)) < 0.2
        pts[zero], conf[zero] = 0.0, 0.0
        conf[rng.random((m, k)) < 0.1] = 0.0
        values = np.full((n, 1, k, d + 1), np.nan)
        values[has, 0, :, :d], values[has, 0, :, d] = pts, conf
        stamps = rng.integers(0, 1000, n)
        accs[0].add(values, has.astype(np.int64), stamps, stamps + 1)
        accs[1].add_dense(pts, conf, has, stamps, stamps + 1)
    a, b = (acc.finish() for acc in accs)
    assert a.points.tobytes() == b.points.tobytes() and a.points.shape == b.points.shape
    assert a.confidence.tobytes() == b.confidence.tobytes()
    assert (a.nonfinite, a.stamps.tolist(), a.log_ns.tolist()) == (
        b.nonfinite,
        b.stamps.tolist(),
        b.log_ns.tolist(),
    )
    assert a.nonfinite > 0
