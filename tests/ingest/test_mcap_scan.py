"""The MCAP reader's chunk scan against its reference path.

The fast scan (zstd chunks decompressed in one call, message records walked into two lists,
batches cut by bisection, the next chunk read in a thread) must give exactly the batches of the
reference (the bounded zstd stream, the record generator, a message-by-message cut, one chunk
after the other), the same salvage counts and the same errors: on the real MCAP files, on
files the mcap writer makes in every compression, and on hand-damaged chunks.
"""

from __future__ import annotations

import struct
import threading
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any, TypeVar

import pytest
import zstandard
from ingest_builders import OP, make_people, openpose_msgs, serialize, write_mcap

import gesturedata.ingest._mcap as mcap_module
import gesturedata.ingest._mcap_records as records_module
from gesturedata.errors import IngestError
from gesturedata.ingest._mcap import McapSource
from gesturedata.ingest._mcap_records import DamageError, decompress_chunk, records

T = TypeVar("T")
R = TypeVar("R")


def _sequential(items: list[T], load: Callable[[T], R]) -> Iterator[tuple[T, Callable[[], R]]]:
    for item in items:
        yield item, lambda item=item: load(item)


def _lists(buf: Any, ids: set[int], base: int) -> tuple[list[int], list[bytes]]:
    found = list(records(buf, ids, base))
    return [t for _, t, _ in found], [d for _, _, d in found]


def _cut(batches: list[Any], limit: int) -> list[tuple[list[int], list[bytes]]]:
    """The batches as a message-by-message loop cuts them (the reference)."""
    out: list[tuple[list[int], list[bytes]]] = []
    cur: tuple[list[int], list[bytes]] = ([], [])
    size = 0
    for b in batches:
        for t, d in zip(b.log_ns, b.data, strict=True):
            cur[0].append(t)
            cur[1].append(d)
            size += len(d)
            if size >= limit:
                out.append(cur)
                cur, size = ([], []), 0
    if cur[1]:
        out.append(cur)
    return out


def _scan(path: Path, **kw: Any) -> dict[str, Any]:
    """Every topic's batches, the salvage counts, or the error."""
    try:
        src = McapSource([path], path, **kw)
        got = {t.name: [(b.log_ns, b.data) for b in src.batches(t.name)] for t in src.topics()}
        got["(lost)"] = src.lost
        src.close()
    except IngestError as err:
        return {"error": str(err)}
    return got


def _scan_reference(path: Path, monkeypatch: pytest.MonkeyPatch, **kw: Any) -> dict[str, Any]:
    with monkeypatch.context() as m:
        m.setattr(records_module, "_zstd", records_module._zstd_stream)
        m.setattr(mcap_module, "message_lists", _lists)
        m.setattr(mcap_module, "ahead", _sequential)
        ref = _scan(path, **kw)
    if "error" in ref:
        return ref
    limit = mcap_module.BATCH_BYTES
    for name, batches in ref.items():
        if name != "(lost)":
            from gesturedata.ingest._common import RawBatch

            raw = [RawBatch(list(t), list(d), sum(map(len, d))) for t, d in batches]
            ref[name] = _cut(raw, limit)
    return ref


def assert_scan_same(path: Path, monkeypatch: pytest.MonkeyPatch, **kw: Any) -> dict[str, Any]:
    got = _scan(path, **kw)
    assert got == _scan_reference(path, monkeypatch, **kw)
    return got


def test_shared_mcap_files_scan_as_the_reference(
    shared_data: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    files = sorted((shared_data / "bags").rglob("*.mcap"))
    assert files
    monkeypatch.setattr(mcap_module, "BATCH_BYTES", 300)  # many batches even in small files
    n = sum(len(b[1]) for f in files for k, v in assert_scan_same(f, monkeypatch).items()
            if k not in ("(lost)", "error") for b in v)  # fmt: skip
    assert n > 100


@pytest.mark.parametrize("compression", ["zstd", "lz4", ""])
@pytest.mark.parametrize("chunk_size", [700, 1 << 20])
def test_written_files_scan_as_the_reference(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, compression: str, chunk_size: int
) -> None:
    stored = make_people(60, [1, 2, 0, 3])
    stamps = [1_700_000_000_000_000_000 + i * 33_333_333 for i in range(60)]
    datas = serialize(openpose_msgs(stored, stamps, 2), OP, 2)
    topics = {
        "/openpose/humans": (OP, datas, stamps),
        "/other": (OP, datas[:20], [s + 7 for s in stamps[:20]]),
    }
    path = write_mcap(tmp_path / "a.mcap", topics, compression, chunk_size)
    for limit in (1, 5000, 1 << 20):
        monkeypatch.setattr(mcap_module, "BATCH_BYTES", limit)
        got = assert_scan_same(path, monkeypatch)
        assert sum(len(d) for _, d in got["/openpose/humans"]) == 60


def _chunk_body(size: int, compressed: bytes, compression: str, crc: int) -> bytes:
    """A Chunk record's body (after opcode and length) stating ``size`` bytes decompressed."""
    head = struct.pack("<QQQI", 0, 0, size, crc)
    name = compression.encode()
    return (
        head + struct.pack("<I", len(name)) + name + struct.pack("<Q", len(compressed)) + compressed
    )


def _restated(frame: bytes, size: int) -> bytes:
    """A zstd frame whose header states ``size`` bytes of content (its data unchanged)."""
    fhd = frame[4]
    single, fcs = (fhd >> 5) & 1, fhd >> 6
    pos = 5 + (0 if single else 1) + (0, 1, 2, 4)[fhd & 3]
    width = (1 if single else 0, 2, 4, 8)[fcs]
    assert width in (2, 4)
    value = size - 256 if width == 2 else size
    return frame[:pos] + value.to_bytes(width, "little") + frame[pos + width :]


def _decompress(body: bytes) -> tuple[str, Any]:
    try:
        out, _ = decompress_chunk(body, 0, len(body))
    except DamageError as err:
        return ("damage", err.offset, err.what)
    return ("ok", bytes(out))


def test_zstd_one_call_and_stream_agree() -> None:
    """Every frame layout: the one-call path takes only a single frame stating the chunk's
    size, and gives what the stream gives; everything else is the stream's answer."""
    import zlib

    data = bytes(range(256)) * 40
    plain = zstandard.ZstdCompressor().compress(data)
    no_size = zstandard.ZstdCompressor(write_content_size=False).compress(data)
    half = zstandard.ZstdCompressor().compress(data[:5000])
    rest = zstandard.ZstdCompressor().compress(data[5000:])
    assert zstandard.frame_content_size(_restated(plain, len(data) - 1)) == len(data) - 1
    bodies = {
        "plain": plain,
        "no size in the header": no_size,
        "two frames": half + rest,
        "trailing bytes": plain + b"\x00\x01\x02",
        "truncated": plain[:-4],
        "garbage": b"\x28\xb5\x2f\xfd" + b"\x00" * 20,
        "bigger than stated": plain + rest,
    }
    lying = {"header one short": len(data) - 1, "header one long": len(data) + 1}
    crc = zlib.crc32(data)
    cases = [(name, len(data), frame) for name, frame in bodies.items()]
    cases += [(name, size, _restated(plain, size)) for name, size in lying.items()]
    cases += [("chunk states more", len(data) + 1, plain), ("chunk states less", 100, plain)]
    for name, size, compressed in cases:
        for stated_crc in (crc, 0, crc ^ 1):
            body = _chunk_body(size, compressed, "zstd", stated_crc)
            fast = _decompress(body)
            with pytest.MonkeyPatch.context() as m:
                m.setattr(records_module, "_zstd", records_module._zstd_stream)
                ref = _decompress(body)
            assert fast == ref, name
    ok = _decompress(_chunk_body(len(data), plain, "zstd", crc))
    assert ok == ("ok", data)
    assert _decompress(_chunk_body(len(data), plain, "zstd", crc ^ 1))[2] == "chunk CRC mismatch"


def _one_person_mcap(tmp_path: Path, frames: int, chunk_size: int) -> Path:
    """``a.mcap``: ``frames`` OpenPose messages of one person at 30 Hz on ``/openpose/humans``,
    zstd chunks of about ``chunk_size`` bytes."""
    stored = make_people(frames, [1])
    stamps = [1_700_000_000_000_000_000 + i * 33_333_333 for i in range(frames)]
    datas = serialize(openpose_msgs(stored, stamps, 2), OP, 2)
    topics = {"/openpose/humans": (OP, datas, stamps)}
    return write_mcap(tmp_path / "a.mcap", topics, "zstd", chunk_size)


def test_crc_mismatch_names_the_file_and_chunk(tmp_path: Path) -> None:
    path = _one_person_mcap(tmp_path, 30, 2000)
    src = McapSource([path], path)
    chunk = src._files[0]._summary.chunk_indexes[1].chunk_start_offset
    src.close()
    raw = bytearray(path.read_bytes())
    raw[chunk + 9 + 24] ^= 0xFF  # the stated CRC of the second chunk
    path.write_bytes(bytes(raw))
    with pytest.raises(
        IngestError,
        match=rf"a\.mcap is truncated or corrupt: chunk CRC mismatch, at byte {chunk + 9}",
    ):
        list(McapSource([path], path).batches("/openpose/humans"))
    salvaged = McapSource([path], path, salvage=True)
    got = [d for b in salvaged.batches("/openpose/humans") for d in b.data]
    assert 0 < len(got) < 30 and salvaged.lost["salvaged_damaged_chunks"] == 1


def test_the_chunk_thread_ends_with_the_iteration(tmp_path: Path) -> None:
    path = _one_person_mcap(tmp_path, 40, 1500)
    src = McapSource([path], path)

    def chunk_threads() -> list[threading.Thread]:
        return [t for t in threading.enumerate() if t.name.startswith("gesturedata-mcap")]

    assert len(src._files[0]._summary.chunk_indexes) > 3
    list(src.batches("/openpose/humans"))
    assert not chunk_threads()
    import gesturedata.ingest._common as common

    with pytest.MonkeyPatch.context() as m:
        m.setattr(mcap_module, "BATCH_BYTES", 1)
        it = src.batches("/openpose/humans")
        next(it)
        assert chunk_threads()
        it.close()  # abandoned early: the thread is joined
    assert not chunk_threads() and common.BATCH_BYTES == 1 << 20
    src.close()
