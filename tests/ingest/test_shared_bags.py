"""Every real bag in ../shared/data/bags: counts equal what the bag itself states.

rosbag2 folders (MCAP and sqlite3 storage): each topic's count equals ``metadata.yaml`` (parsed
here with ruamel.yaml) and, for MCAP storage, the mcap library's own iteration; no count warning.
ROS 1 bags: counts equal rosbags' ROS 1 index. Also ROS 1 bags laid out the way rosbags' own
tests write them (bag header padded with spaces and no data length, a fake definition and md5).
"""

from __future__ import annotations

import struct
import warnings
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
from ingest_builders import OP, make_people, openpose_msgs, serialize, to_layout

from gesturedata.errors import IngestError
from gesturedata.ingest import inspect, read

BAGS = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "bags"
FOLDERS = sorted(p.parent for p in BAGS.rglob("metadata.yaml")) if BAGS.exists() else []
ROS1 = sorted((BAGS / "ros1").glob("*.bag")) if BAGS.exists() else []


def _ids(p: Path) -> str:
    return f"{p.parts[-5] if 'ros2' in str(p) else ''}-{p.name}"


def _yaml_counts(folder: Path) -> dict[str, int]:
    from ruamel.yaml import YAML

    info = YAML(typ="safe").load((folder / "metadata.yaml").read_text())
    info = info["rosbag2_bagfile_information"]
    return {
        t["topic_metadata"]["name"]: t["message_count"] for t in info["topics_with_message_count"]
    }


def test_the_shared_bag_folders_are_all_there(shared_data: Path) -> None:
    storages = Counter(p.relative_to(BAGS).parts[0] for p in FOLDERS)
    assert storages == {"ros2_mcap": 10, "ros2_sqlite3": 10}
    assert len(ROS1) == 2


@pytest.mark.parametrize("folder", FOLDERS, ids=_ids)
def test_rosbag2_counts_equal_metadata_yaml(shared_data: Path, folder: Path) -> None:
    want = _yaml_counts(folder)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a count warning would mean a disagreement
        res = inspect(folder)
    assert res.format == "rosbag2"
    assert {t.name: t.count for t in res.topics} == want
    assert sum(want.values()) > 0
    if "ros2_mcap" in str(folder):
        from mcap.reader import make_reader

        seen: Counter[str] = Counter()
        for f in sorted(folder.glob("*.mcap")):
            with f.open("rb") as fh:
                for _, ch, _ in make_reader(fh).iter_messages():
                    seen[ch.topic] += 1
        assert {t: n for t, n in want.items() if n} == dict(seen)


@pytest.mark.parametrize("bag", ROS1, ids=lambda p: p.name)
def test_ros1_counts_equal_the_bag_index(shared_data: Path, bag: Path) -> None:
    from rosbags.rosbag1 import Reader

    with Reader(bag) as r:
        want = {t: info.msgcount for t, info in r.topics.items()}
    res = inspect(bag)
    assert {t.name: t.count for t in res.topics} == want
    assert sum(want.values()) > 0


def test_sqlite3_folder_without_metadata_says_what_to_do(shared_data: Path) -> None:
    folder = next(p for p in BAGS.rglob("multiple_files") if "sqlite3" in str(p))
    with pytest.raises(IngestError, match=r"no metadata\.yaml.*ros2 bag reindex"):
        inspect(folder)


def test_mcap_folder_without_metadata_reads_its_files(shared_data: Path) -> None:
    from mcap.reader import make_reader

    folder = next(p for p in BAGS.rglob("multiple_files") if "ros2_mcap" in str(p))
    seen: Counter[str] = Counter()
    for f in folder.glob("*.mcap"):
        with f.open("rb") as fh:
            for _, ch, _ in make_reader(fh).iter_messages():
                seen[ch.topic] += 1
    res = inspect(folder)
    assert res.format == "mcap"
    assert {t.name: t.count for t in res.topics} == dict(seen)


# -- ROS 1 bags laid out as rosbags' tests write them -----------------------------------------
def _rec(header: dict[str, bytes], data: bytes | None) -> bytes:
    fields = b"".join(
        struct.pack("<I", len(k) + 1 + len(v)) + k.encode() + b"=" + v for k, v in header.items()
    )
    out = struct.pack("<I", len(fields)) + fields
    return out if data is None else out + struct.pack("<I", len(data)) + data


def _padded_bag(path: Path, typ: str, datas: list[bytes], times_s: list[int]) -> None:
    """A ROS 1 bag: header padded with spaces to 4096 bytes (no data length), one uncompressed
    chunk, connection 0 with md5 ``AAAA`` and the definition ``MSGDEF``."""
    conn = _rec(
        {"op": b"\x07", "conn": struct.pack("<I", 0), "topic": b"/openpose/humans"},
        _rec(
            {
                "type": typ.replace("/msg/", "/").encode(),
                "md5sum": b"AAAA",
                "message_definition": b"MSGDEF",
            },
            None,
        )[4:],
    )
    body, index = conn, b""
    for d, t in zip(datas, times_s, strict=True):
        index += struct.pack("<III", t, 0, len(body))
        body += _rec(
            {"op": b"\x02", "conn": struct.pack("<I", 0), "time": struct.pack("<II", t, 0)}, d
        )
    start = 13 + 4096
    chunk = _rec(
        {"op": b"\x05", "compression": b"none", "size": struct.pack("<I", len(body))}, body
    )
    chunk += _rec(
        {
            "op": b"\x04",
            "ver": struct.pack("<I", 1),
            "conn": struct.pack("<I", 0),
            "count": struct.pack("<I", len(datas)),
        },
        index,
    )
    info = _rec(
        {
            "op": b"\x06",
            "ver": struct.pack("<I", 1),
            "chunk_pos": struct.pack("<Q", start),
            "start_time": struct.pack("<II", min(times_s), 0),
            "end_time": struct.pack("<II", max(times_s), 0),
            "count": struct.pack("<I", 1),
        },
        struct.pack("<II", 0, len(datas)),
    )
    index_pos = start + len(chunk)
    header = _rec(
        {
            "op": b"\x03",
            "conn_count": struct.pack("<I", 1),
            "chunk_count": struct.pack("<I", 1),
            "index_pos": struct.pack("<Q", index_pos),
        },
        None,
    )
    header += b" " * (4096 - len(header))
    path.write_bytes(b"#ROSBAG V2.0\n" + header + chunk + conn + info)


@pytest.mark.parametrize("salvage", [False, True])
def test_ros1_bag_as_rosbags_tests_write_it(tmp_path: Path, salvage: bool) -> None:
    from rosbags.rosbag1 import Reader

    stored = make_people(6, [1, 2])
    stamps = [1_700_000_000_000_000_000 + i * 33_333_333 for i in range(6)]
    datas = serialize(openpose_msgs(stored, stamps, 1), OP, 1)
    path = tmp_path / "padded.bag"
    _padded_bag(path, OP, datas, [1_700_000_000 + i for i in range(6)])
    with Reader(path) as r:  # the reference reader accepts the layout
        assert r.topics["/openpose/humans"].msgcount == 6
    res = inspect(path)
    assert [(t.name, t.count) for t in res.topics] == [("/openpose/humans", 6)]
    seq = read(path, salvage=salvage).people
    assert seq is not None
    v = to_layout(stored)
    missing = ((v[..., 0] == 0) & (v[..., 1] == 0) & (v[..., 2] == 0)) | np.isnan(v[..., 0])
    want = v[..., :2].astype(np.float32)
    want[missing] = np.nan
    np.testing.assert_array_equal(seq.points, want)


def test_padded_ros1_bag_cut_short_says_where(tmp_path: Path) -> None:
    datas = serialize(openpose_msgs(make_people(4, [1]), [10**18 + i for i in range(4)], 1), OP, 1)
    path = tmp_path / "cut.bag"
    _padded_bag(path, OP, datas, [100 + i for i in range(4)])
    path.write_bytes(path.read_bytes()[:-200])
    with pytest.raises(IngestError) as err:
        read(path)
    assert "538976288" not in str(err.value)
    assert read(path, salvage=True).people is not None
