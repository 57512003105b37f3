"""MCAP writer variants: every option of the real ``mcap`` writer, each file inspected and read.

The matrix is compression (none, lz4, zstd) x chunking x index types (all, none, chunk, chunk +
message, message) x repeated channels x repeated schemas x statistics x summary offsets x
attachments/metadata x chunk size (512 B: many chunks; 1 MiB: one): 1,120 combinations, of which
unchunked files ignore compression and chunk size. Each file carries the project's JSON keypoint
channel and a CDR OpenPose channel with interleaved log times; the oracle is what was written.
The full product runs in one test over a shared message set (writing and checking a file takes a
few milliseconds); a covering subset of it is also read through ``read()`` point by point.
"""

from __future__ import annotations

import io
import itertools
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from ingest_builders import OP, keypoint_channels, make_people, openpose_msgs, serialize, to_layout

from gesturedata.ingest import KEYPOINTS_SCHEMA, inspect, keypoints_json, read

N = 12
T0 = 1_700_000_000_000_000_000
STEP = 33_333_333
JSON_TOPIC, CDR_TOPIC = "/gesturedata/keypoints", "/openpose/humans"

COMPRESSIONS = ("none", "lz4", "zstd")
INDEXES = ("all", "none", "chunk", "chunk+message", "message")
CHUNK_SIZES = (512, 1 << 20)


def _variants() -> list[dict[str, Any]]:
    out, seen = [], set()
    for comp, chunked, idx, rc, rs, st, so, extra, cs in itertools.product(
        COMPRESSIONS,
        (True, False),
        INDEXES,
        (True, False),
        (True, False),
        (True, False),
        (True, False),
        (True, False),
        CHUNK_SIZES,
    ):
        if not chunked:
            comp, cs = "none", 0
        key = (comp, chunked, idx, rc, rs, st, so, extra, cs)
        if key in seen:
            continue
        seen.add(key)
        out.append(dict(zip(FACTORS, key, strict=True)))
    return out


def _pairwise(variants: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """A subset (greedy, deterministic) in which every pair of factor levels that occurs in
    ``variants`` occurs at least once."""

    def pairs(v: dict[str, Any]) -> set[tuple[Any, ...]]:
        return {(a, v[a], b, v[b]) for a, b in itertools.combinations(FACTORS, 2)}

    todo = set().union(*(pairs(v) for v in variants))
    chosen = []
    while todo:
        best = max(variants, key=lambda v: len(pairs(v) & todo))
        chosen.append(best)
        todo -= pairs(best)
    return chosen


FACTORS = ("comp", "chunked", "idx", "rc", "rs", "st", "so", "extra", "cs")
VARIANTS = _variants()
COVERING = _pairwise(VARIANTS)


def _vid(v: dict[str, Any]) -> str:
    return "-".join(str(v[k]) for k in FACTORS)


@pytest.fixture(scope="module")
def payloads() -> dict[str, Any]:
    """The messages every variant writes, with the expected arrays."""
    rng = np.random.default_rng(13)
    jpts = rng.uniform(1, 600, (N, 1, 25, 2)).astype(np.float32).astype(np.float64)
    jconf = rng.uniform(0.1, 1, (N, 1, 25)).astype(np.float32).astype(np.float64)
    jlog = [T0 + i * STEP for i in range(N)]
    jdata = [
        keypoints_json(jpts[i], jconf[i], stamp_ns=jlog[i], layout="BODY_25", space="pixel")
        for i in range(N)
    ]
    stored = make_people(N, [1, 2, 1])
    cstamps = [T0 + 5_000_000 + i * STEP for i in range(N)]
    cdata = serialize(openpose_msgs(stored, cstamps, 2), OP, 2)
    clog = [s + 1_000 for s in cstamps]
    v = to_layout(stored)
    missing = ((v[..., 0] == 0) & (v[..., 1] == 0) & (v[..., 2] == 0)) | np.isnan(v[..., 0])
    cpts = v[..., :2].astype(np.float32)
    cpts[missing] = np.nan
    return {
        "json": (jdata, jlog, jpts.astype(np.float32), jconf.astype(np.float32)),
        "cdr": (cdata, clog, cpts, np.where(missing, 0, v[..., 2]).astype(np.float32), cstamps),
    }


def write_variant(v: dict[str, Any], p: dict[str, Any]) -> bytes:
    """One MCAP file of variant ``v`` written with the mcap library's Writer."""
    from mcap.writer import CompressionType, IndexType, Writer

    comp = {"none": CompressionType.NONE, "lz4": CompressionType.LZ4, "zstd": CompressionType.ZSTD}
    idx = {
        "all": IndexType.ALL,
        "none": IndexType.NONE,
        "chunk": IndexType.CHUNK,
        "chunk+message": IndexType.CHUNK | IndexType.MESSAGE,
        "message": IndexType.MESSAGE,
    }[v["idx"]]
    if v["extra"] and v["idx"] != "none":
        idx |= IndexType.ATTACHMENT | IndexType.METADATA
    buf = io.BytesIO()
    w = Writer(
        buf,
        chunk_size=v["cs"] or 1 << 20,
        compression=comp[v["comp"]],
        index_types=idx,
        repeat_channels=v["rc"],
        repeat_schemas=v["rs"],
        use_chunking=v["chunked"],
        use_statistics=v["st"],
        use_summary_offsets=v["so"],
    )
    w.start(profile="ros2", library="gesturedata-variant-tests")
    jc, cc = keypoint_channels(w, JSON_TOPIC, CDR_TOPIC)
    if v["extra"]:
        w.add_attachment(T0, T0, "calib.txt", "text/plain", b"fx 500\n" * 50)
        w.add_metadata("session", {"speaker": "p0", "site": "lab"})
    jdata, jlog = p["json"][:2]
    cdata, clog = p["cdr"][:2]
    for i in range(N):
        w.add_message(jc, log_time=jlog[i], data=jdata[i], publish_time=jlog[i])
        w.add_message(cc, log_time=clog[i], data=cdata[i], publish_time=clog[i])
    w.finish()
    return buf.getvalue()


def _check_inspect(path: Path, p: dict[str, Any]) -> str:
    res = inspect(path)
    got = {t.name: (t.type, t.count) for t in res.topics}
    want = {JSON_TOPIC: (KEYPOINTS_SCHEMA, N), CDR_TOPIC: (OP, N)}
    assert got == want, got
    jlog, clog = p["json"][1], p["cdr"][1]
    assert res.start_time_ns == min(jlog[0], clog[0])
    assert res.duration_s == (max(jlog[-1], clog[-1]) - res.start_time_ns) / 1e9
    assert res.counts_from in ("message_index", "statistics", "scan")
    return res.counts_from


def _check_read(path: Path, p: dict[str, Any]) -> None:
    seq = read(path, topic=JSON_TOPIC).people
    assert seq is not None
    _, jlog, jpts, jconf = p["json"]
    np.testing.assert_array_equal(seq.points, jpts)
    np.testing.assert_array_equal(seq.confidence, jconf)
    assert seq.start_ns == jlog[0]
    seq = read(path, topic=CDR_TOPIC).people
    assert seq is not None
    _, _, cpts, cconf, cstamps = p["cdr"]
    np.testing.assert_array_equal(seq.points, cpts)
    np.testing.assert_array_equal(seq.confidence, cconf)
    assert seq.start_ns == cstamps[0] and seq.provenance.time_source == "header"


def test_variant_matrix_is_the_full_product() -> None:
    assert len(VARIANTS) == 1120
    assert 10 < len(COVERING) < 60


@pytest.mark.slow  # several seconds: the fuller target (make test-slow, CI)
def test_every_variant_inspects_exactly(tmp_path: Path, payloads: dict) -> None:
    """All 1,120 variants: exact topics, counts, start and end (the counts' source is the best
    one the file allows)."""
    sources: dict[str, int] = {}
    path = tmp_path / "v.mcap"
    for v in VARIANTS:
        path.write_bytes(write_variant(v, payloads))
        try:
            src = _check_inspect(path, payloads)
        except AssertionError as err:
            raise AssertionError(f"variant {_vid(v)}: {err}") from err
        sources[src] = sources.get(src, 0) + 1
        chunk_index = v["chunked"] and v["idx"] in ("all", "chunk", "chunk+message")
        if chunk_index and v["idx"] != "chunk" and v["rc"] and v["rs"]:
            assert src == "message_index", _vid(v)
        if chunk_index and v["idx"] == "chunk" and v["st"] and v["rc"] and v["rs"]:
            assert src == "statistics", _vid(v)
    assert set(sources) == {"message_index", "statistics", "scan"}


@pytest.mark.parametrize("v", COVERING, ids=_vid)
def test_covering_variants_read_exact_points(tmp_path: Path, payloads: dict, v: dict) -> None:
    """Every pair of factor levels (all 2-way combinations of the matrix) read point by point;
    the full product is read in :func:`test_full_product_reads`."""
    path = tmp_path / "v.mcap"
    path.write_bytes(write_variant(v, payloads))
    _check_read(path, payloads)


@pytest.mark.slow
def test_full_product_reads(tmp_path: Path, payloads: dict) -> None:
    """Every one of the 1,120 variants read point by point (about a minute)."""
    path = tmp_path / "v.mcap"
    for v in VARIANTS:
        path.write_bytes(write_variant(v, payloads))
        try:
            _check_read(path, payloads)
        except AssertionError as err:
            raise AssertionError(f"variant {_vid(v)}: {err}") from err


def test_schemaless_json_channel_reads_with_topic(tmp_path: Path, payloads: dict) -> None:
    from mcap.writer import Writer

    path = tmp_path / "schemaless.mcap"
    with path.open("wb") as fh:
        w = Writer(fh)
        w.start()
        cid = w.register_channel(JSON_TOPIC, "json", 0)
        jdata, jlog, jpts, _ = payloads["json"]
        for i in range(N):
            w.add_message(cid, log_time=jlog[i], data=jdata[i], publish_time=jlog[i])
        w.finish()
    res = inspect(path)
    assert [(t.name, t.type, t.count, t.role) for t in res.topics] == [
        (JSON_TOPIC, "(json without schema)", N, None)
    ]
    seq = read(path, topic=JSON_TOPIC).people
    assert seq is not None
    np.testing.assert_array_equal(seq.points, jpts)


def test_footer_ends_the_linear_scan(tmp_path: Path, payloads: dict) -> None:
    """A summary-less file whose DataEnd record is missing: the scan stops at the Footer and
    does not call the trailing magic a cut-short record."""
    v = dict(VARIANTS[0], chunked=False, idx="none", rc=False, rs=False, st=False, so=False)
    v.update(extra=False, cs=0)
    data = write_variant(v, payloads)
    foot = data.rindex(b"\x02" + (20).to_bytes(8, "little"))
    end = data.rindex(b"\x0f" + (4).to_bytes(8, "little"), 0, foot)
    path = tmp_path / "nodataend.mcap"
    path.write_bytes(data[:end] + data[foot:])
    assert _check_inspect(path, payloads) == "scan"
    _check_read(path, payloads)


def test_json_batches_with_varying_people_are_exact() -> None:
    """The batch decoder on frames of 1, 0, 2 and 1 people (and a null point, which sends that
    batch through the message-by-message checks): the arrays the messages were made from."""
    import orjson

    from gesturedata.ingest._jsonkp import decode_keypoints_json

    rng = np.random.default_rng(3)
    counts = [1, 0, 2, 1]
    pts = rng.uniform(0, 9, (4, 2, 25, 3))
    conf = rng.uniform(0.1, 1, (4, 2, 25))
    docs = [
        orjson.loads(
            keypoints_json(
                pts[i, :n], conf[i, :n], stamp_ns=i + 1, layout="BODY_25", space="metric"
            )
        )
        for i, n in enumerate(counts)
    ]
    for with_null in (False, True):
        if with_null:
            docs[3]["people"][0]["points"][7] = None
        values, stamps, people, meta = decode_keypoints_json(docs)
        assert values.shape == (4, 2, 25, 4) and meta["d"] == 3
        np.testing.assert_array_equal(people, counts)
        np.testing.assert_array_equal(stamps, [1, 2, 3, 4])
        for i, n in enumerate(counts):
            want_p, want_c = pts[i, :n].copy(), conf[i, :n].copy()
            if with_null and i == 3:
                want_p[0, 7], want_c[0, 7] = 0.0, 0.0
            np.testing.assert_array_equal(values[i, :n, :, :3], want_p)
            np.testing.assert_array_equal(values[i, :n, :, 3], want_c)
            assert np.isnan(values[i, n:]).all()


def test_json_batch_fast_path_matches_the_message_by_message_decoder() -> None:
    """The one-array batch path against the general decoder, message by message (each message
    alone plus one with a null point, which the batch path refuses): ints among the floats, a
    frame with nobody, one person at most (its own assembly branch), 2-D points."""
    import gc

    import orjson

    from gesturedata.ingest._jsonkp import _decode_uniform, decode_keypoints_batch

    rng = np.random.default_rng(11)
    n = 6
    pts = np.round(rng.uniform(0, 600, (n, 1, 25, 2)), 2)
    pts[2, 0, :5] = np.round(pts[2, 0, :5])  # written as JSON ints below
    conf = rng.uniform(0.1, 1, (n, 1, 25))
    raw = []
    for i in range(n):
        who = slice(0, 0) if i == 4 else slice(0, 1)
        msg = keypoints_json(pts[i, who], conf[i, who], stamp_ns=i, layout="BODY_25", space="pixel")
        raw.append(msg.replace(b".0,", b",").replace(b".0]", b"]"))
    assert b"[" + str(int(pts[2, 0, 0, 0])).encode() + b"," in raw[2]  # an int really is there
    docs = [orjson.loads(b) for b in raw]
    fast = _decode_uniform(docs)
    assert fast is not None  # the batch path took it
    values, stamps, people, meta = decode_keypoints_batch(raw, orjson.loads)
    np.testing.assert_array_equal(values, fast[0])
    np.testing.assert_array_equal(people, [1, 1, 1, 1, 0, 1])
    np.testing.assert_array_equal(stamps, np.arange(n))
    null = orjson.loads(raw[0])
    null["people"][0]["points"][3] = None
    for i, doc in enumerate(docs):
        if i == 4:
            continue
        # oracle: the general decoder on this message next to one it must check point by point
        alone = decode_keypoints_json_general([doc, null])
        np.testing.assert_array_equal(values[i, 0], alone)
        assert isinstance(values[i, 0, 0, 0], np.floating)
    assert np.isnan(values[4]).all() and meta["d"] == 2
    # a bool among the numbers: the batch path makes of it what the general path does (1, 0)
    docs[1]["people"][0]["points"][0] = [True, False]
    got = _decode_uniform([docs[1]])
    assert got is not None
    np.testing.assert_array_equal(got[0][0, 0], decode_keypoints_json_general([docs[1], null]))
    assert got[0][0, 0, 0, :2].tolist() == [1.0, 0.0]
    # a string among the numbers: refused by the batch path (the general path says what it is)
    docs[1]["people"][0]["points"][0] = ["1", 2.0]
    assert _decode_uniform([docs[1]]) is None
    # the collector runs again after a batch that raises
    assert gc.isenabled()
    with pytest.raises(orjson.JSONDecodeError):
        decode_keypoints_batch([raw[0], b"{"], orjson.loads)
    assert gc.isenabled()


def decode_keypoints_json_general(docs: list[object]) -> np.ndarray:
    """Person 0 of message 0 as the general (message-by-message) decoder gives it; the second
    message carries a null point, so the batch path cannot take the pair."""
    from gesturedata.ingest._jsonkp import _decode_uniform, decode_keypoints_json

    assert _decode_uniform(docs) is None
    values = decode_keypoints_json(docs)[0]
    return np.asarray(values[0, 0])
