"""Salvage of truncated and corrupt ROS 1 bags: a prefix of the written messages, or a clear error.

Bags are written with rosbags' ``rosbag1.Writer`` (uncompressed, lz4 and bz2 chunks, several
chunks per bag) and cut or damaged byte-wise; the expected results come from the writer's input
and from rosbags' reader of the intact bag, never from the scanner under test.
"""

from __future__ import annotations

import struct
import warnings
from pathlib import Path

import numpy as np
import pytest
from ingest_builders import OP, make_people, openpose_msgs, read_damaged, serialize

from gesturedata.errors import DroppedFramesWarning, IngestError
from gesturedata.ingest import read
from gesturedata.ingest._bags import BagSource
from gesturedata.ingest.msgdefs import typestore

TOPIC = "/openpose/humans"
T0 = 1_700_000_000_000_000_000
DT = 33_333_333  # ns between frames, 30 Hz


def _write(path: Path, n: int, compression: str, chunk_bytes: int) -> list[bytes]:
    """An OpenPoseHumanList bag of ``n`` messages in chunks of about ``chunk_bytes``."""
    from rosbags.rosbag1 import Writer

    stored = make_people(n, [1, 2, 1, 0, 3])
    stamps = [T0 + i * DT for i in range(n)]
    datas = serialize(openpose_msgs(stored, stamps, ros=1), OP, ros=1)
    w = Writer(path)
    if compression:
        w.set_compression(Writer.CompressionFormat[compression.upper()])
    w.chunk_threshold = chunk_bytes
    with w:
        conn = w.add_connection(TOPIC, OP, typestore=typestore(1))
        for d, t in zip(datas, stamps, strict=True):
            w.write(conn, t + 5_000_000, d)
    return datas


def _offsets(size: int, n: int) -> list[int]:
    return sorted({*range(0, 24), *np.linspace(24, size - 1, n).astype(int).tolist()})


def _index_pos(blob: bytes) -> int:
    at = blob.index(b"index_pos=") + len(b"index_pos=")
    value: int = struct.unpack_from("<Q", blob, at)[0]
    return value


@pytest.mark.timeout(60)
@pytest.mark.parametrize("compression", ["", "lz4", "bz2"])
def test_written_bag_cut_at_many_offsets(tmp_path: Path, compression: str) -> None:
    path = tmp_path / "op.bag"
    datas = _write(path, 40, compression, chunk_bytes=40_000)
    full = read(path).people
    assert full is not None and full.n_frames == 40
    blob = path.read_bytes()
    index_pos = _index_pos(blob)
    assert blob.count(b"op=\x05") >= 3  # several chunks
    # where each payload ends in the file (only findable when the chunks are uncompressed)
    ends = [blob.index(d) + len(d) for d in datas] if not compression else []
    cut = tmp_path / "cut.bag"
    salvaged = 0
    for off in _offsets(len(blob), 60 if not compression else 30):
        cut.write_bytes(blob[:off])
        with pytest.raises(IngestError) as err:
            read(cut)
        assert str(cut) in str(err.value)
        if off > 0:  # a file with the start of the '#ROSBAG V2.0' line is taken as a bag
            assert "salvage" in str(err.value)
        try:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                rec = read(cut, salvage=True)
        except IngestError as no_data:
            assert str(cut) in str(no_data)
            continue
        salvaged += 1
        got = rec.people
        assert got is not None and 0 < got.n_frames <= full.n_frames
        np.testing.assert_array_equal(got.points, full.points[: got.n_frames, : got.n_slots])
        np.testing.assert_array_equal(
            got.confidence, full.confidence[: got.n_frames, : got.n_slots]
        )
        np.testing.assert_array_equal(got.times, full.times[: got.n_frames])
        lost_bytes = rec.counts.get("salvaged_bytes_lost", 0)
        assert 0 < lost_bytes <= off
        if ends:  # every message complete before the cut is recovered, and no other
            assert got.n_frames == sum(e <= off for e in ends)
        if off >= index_pos:  # only the index at the end is cut: nothing of the data is lost
            assert got.n_frames == full.n_frames
        if got.n_frames < full.n_frames:
            assert any(issubclass(w.category, DroppedFramesWarning) for w in caught)
    assert salvaged >= 10


@pytest.mark.parametrize(
    ("compression", "mark", "shift", "fill"),
    [
        ("lz4", b"\x04\x22\x4d\x18", 0, 0x00),  # the second chunk's lz4 frame magic
        ("bz2", b"BZh", 0, 0x00),  # the second chunk's bz2 stream header
        ("", b"op=\x02", -8, 0xFF),  # the header length of a message record inside a chunk
    ],
)
def test_corrupt_chunk_counts_lost_messages(
    tmp_path: Path, compression: str, mark: bytes, shift: int, fill: int
) -> None:
    path = tmp_path / "op.bag"
    _write(path, 40, compression, chunk_bytes=40_000)
    full = read(path).people
    assert full is not None
    blob = bytearray(path.read_bytes())
    starts = [i for i in range(len(blob)) if blob.startswith(mark, i)]
    hit = starts[1] if compression else starts[len(starts) // 3]
    assert len(starts) >= 3
    blob[hit + shift : hit + shift + 16] = bytes([fill]) * 16
    refusal = r"breaks in the chunk at byte \d+ of \d+.*salvage"
    rec = read_damaged(tmp_path / "bad.bag", bytes(blob), refusal)
    got = rec.people
    assert got is not None
    lost = rec.counts["salvaged_lost"]
    assert rec.counts["salvaged_damaged_chunks"] == 1
    assert lost > 0 and got.n_frames == full.n_frames - lost
    assert "salvaged_bytes_lost" not in rec.counts  # the framing after the chunk is intact
    # the frames kept are the written ones at their own times (before and after the damage)
    at = np.searchsorted(full.times, got.times)
    np.testing.assert_array_equal(full.times[at], got.times)
    np.testing.assert_array_equal(got.points, full.points[at, : got.n_slots])
    assert at[-1] == full.n_frames - 1  # the chunks after the damaged one are read


def test_cut_inside_header_is_a_clear_error(tmp_path: Path) -> None:
    path = tmp_path / "op.bag"
    _write(path, 5, "", chunk_bytes=1 << 20)
    blob = path.read_bytes()
    cut = tmp_path / "head.bag"
    for off in (13, 20, 100, 4000):
        cut.write_bytes(blob[:off])
        with pytest.raises(IngestError, match=r"nothing is readable before the damage.*at byte"):
            read(cut, salvage=True)


@pytest.mark.timeout(60)
@pytest.mark.parametrize("name", ["array_test.bag", "test_2.bag"])
def test_real_bag_cut_recovers_a_prefix(shared_data: Path, tmp_path: Path, name: str) -> None:
    from rosbags.highlevel import AnyReader

    real = shared_data / "bags/ros1" / name
    with AnyReader([real], default_typestore=typestore(1)) as reader:
        topic = reader.connections[0].topic
        conns = [c for c in reader.connections if c.topic == topic]
        want = [(t, bytes(d)) for _, t, d in reader.messages(connections=conns)]
        first = reader.deserialize(want[0][1], conns[0].msgtype)
    blob = real.read_bytes()
    cut = tmp_path / name
    recovered = set()
    for off in _offsets(len(blob), 80):
        cut.write_bytes(blob[:off])
        with pytest.raises(IngestError, match="salvage" if off > 0 else "not a recording"):
            read(cut)
        try:
            src = BagSource(cut, 1, salvage=True)
        except IngestError as err:
            assert "nothing is readable" in str(err)
            continue
        got = [(t, d) for b in src.batches(topic) for t, d in zip(b.log_ns, b.data, strict=True)]
        assert got == want[: len(got)]
        if got:  # the embedded definition decodes them (basic_msgs/Arrays is in no typestore)
            assert repr(src.decoder(topic)(got[0][1])) == repr(first)
        recovered.add(len(got))
        assert src.lost.get("salvaged_bytes_lost", 0) > 0
        with pytest.raises(IngestError, match="no keypoint"):  # read() says what is missing
            read(cut, salvage=True)
    assert len(want) in recovered and len(recovered) >= 2


@pytest.mark.parametrize("compression", ["", "lz4"])
def test_cut_at_record_boundaries(tmp_path: Path, compression: str) -> None:
    """A cut exactly between records leaves no broken record, yet the index is gone."""
    from rosbags.rosbag1 import Reader

    path = tmp_path / "op.bag"
    _write(path, 40, compression, chunk_bytes=40_000)
    full = read(path).people
    assert full is not None
    with Reader(path) as reader:  # rosbags' own index of the intact bag: chunk starts, counts
        chunks = [(c.pos, sum(c.connection_counts.values())) for c in reader.chunk_infos]
    blob = path.read_bytes()
    cut = tmp_path / "cut.bag"
    for pos in [p for p, _ in chunks[1:]] + [_index_pos(blob)]:
        before = sum(n for p, n in chunks if p < pos)
        cut.write_bytes(blob[:pos])
        with pytest.raises(IngestError, match=r"ends before the index.*salvage"):
            read(cut)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            rec = read(cut, salvage=True)
        assert rec.people is not None and rec.people.n_frames == before
        np.testing.assert_array_equal(rec.people.points, full.points[:before, : rec.people.n_slots])
        if before < full.n_frames:
            assert rec.counts["salvaged_bytes_lost"] > 0
            assert any(issubclass(w.category, DroppedFramesWarning) for w in caught)
        else:
            assert "salvaged_bytes_lost" not in rec.counts
