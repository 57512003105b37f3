"""Work bounded by the input's size (issue 33): the small hostile files that cost minutes of CPU,
gigabytes or a segfault are refused in milliseconds, with an error naming the limit and its value.

Each reproducer is written at test time by :mod:`bounded_builders` (the ``mcap`` Writer, or
hand-built MCAP and ROS 1 bag records) and read in a child process under a 2 GB address-space
cap, which reports its CPU seconds and peak memory; the CPU time is printed, never asserted (a
loaded machine can break timings), and the peak memory is asserted only far above what the
refusal takes and far below what the old behaviour took. Files just inside the limits still
read. The smaller messages: a symlink loop, an unreadable ``.db3`` and a damaged ROS 2 message
definition say what happened.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from bounded_builders import (
    T0,
    crowd_payload,
    json_person,
    write_json_crowd,
    write_json_mcap,
    write_many_connections,
    write_zero_chunks,
)
from ingest_builders import OP, make_people, openpose_msgs, serialize, write_bag2

from gesturedata.errors import IngestError
from gesturedata.ingest import inspect, read
from gesturedata.ingest._bags import BagSource
from gesturedata.ingest._jsonkp import (
    JsonKeypointLimitError,
    decode_keypoints_json,
    refusal,
)
from gesturedata.ingest._reader_limits import (
    MAX_BAG_CONNECTIONS,
    MAX_CHUNK_BYTES,
    MAX_CHUNK_OTHER_RECORDS,
    MAX_JSON_MESSAGE_BYTES,
    MAX_PEOPLE_PER_MESSAGE,
    MAX_POINTS_PER_PERSON,
)

# several seconds each (child processes, real conversions): in the fuller target, which CI runs
pytestmark = pytest.mark.slow

_CHILD = """\
import json, resource, sys, time, warnings
resource.setrlimit(resource.RLIMIT_AS, (2 << 30, 2 << 30))
warnings.simplefilter("ignore")
from gesturedata.errors import IngestError
from gesturedata.ingest import inspect, read
what, path = sys.argv[1], sys.argv[2]
t0 = time.process_time()
out = {}
try:
    if what == "inspect":
        out["topics"] = len(inspect(path).topics)
    else:
        rec = read(path, salvage=what == "salvage")
        out["shape"] = list(rec.people.points.shape)
        out["counts"] = rec.counts
except IngestError as err:
    out["error"] = str(err)
out["cpu_s"] = time.process_time() - t0
with open("/proc/self/status") as fh:  # VmHWM: this program's peak (ru_maxrss keeps the parent's)
    hwm = [line.split()[1] for line in fh if line.startswith("VmHWM:")]
peak_kb = float(hwm[0]) if hwm else resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
out["peak_mb"] = peak_kb / 1024
print(json.dumps(out))
"""


def _child(what: str, path: Path) -> dict[str, object]:
    """``inspect``, ``read`` or ``salvage`` (read with salvage=True) of ``path`` in a child
    process; its result or error, CPU seconds and peak RSS (MB), the numbers printed."""
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1")
    res = subprocess.run(
        [sys.executable, "-c", _CHILD, what, str(path)],
        capture_output=True,
        text=True,
        timeout=300,
        env=env,
    )
    assert res.returncode == 0, res.stdout + res.stderr[-3000:]
    out: dict[str, object] = json.loads(res.stdout.strip().splitlines()[-1])
    print(f"{what} {path.name}: {out['cpu_s']:.2f} s CPU, {out['peak_mb']:.0f} MB peak")
    return out


def _peak(out: dict[str, object]) -> float:
    peak = out["peak_mb"]
    assert isinstance(peak, float)
    return peak


# -- JSON keypoint messages ---------------------------------------------------------------------
@pytest.mark.timeout(300)
def test_message_of_200000_people_is_refused_unparsed(tmp_path: Path) -> None:
    """The segfault reproducer: 12 KB on disk, 113 MB of JSON in one message (was 19-150 s of
    CPU, 1.5-3.4 GB, then SIGSEGV inside orjson)."""
    path = write_json_crowd(tmp_path / "crowd.mcap", 200_000)
    assert path.stat().st_size < 50_000
    out = _child("read", path)
    error = str(out["error"])
    assert "up to 200000 people" in error
    assert f"MAX_PEOPLE_PER_MESSAGE = {MAX_PEOPLE_PER_MESSAGE}" in error
    assert "nothing of it was parsed" in error
    # the chunk itself (113 MB decompressed) is the floor; the parse took gigabytes
    assert _peak(out) < 400
    assert "topics" in _child("inspect", path)  # inspect counts messages, decodes none


def test_crowd_over_the_limit_in_a_small_chunk(tmp_path: Path) -> None:
    """Below the container's size check (one 1.2 MB message): refused by its ``{`` count."""
    path = write_json_mcap(tmp_path / "c.mcap", [crowd_payload(MAX_PEOPLE_PER_MESSAGE + 1)])
    with pytest.raises(IngestError, match="MAX_PEOPLE_PER_MESSAGE = 1024") as err:
        read(path)
    assert "message 0 holds up to 1025 people" in str(err.value)


def test_crowd_at_the_limit_reads(tmp_path: Path) -> None:
    """1,024 people in a frame (over the 64 KiB where the counts start) and 100 in others."""
    sizes = [1, MAX_PEOPLE_PER_MESSAGE, 100, 1]
    payloads = [crowd_payload(n, stamp_ns=T0 + i) for i, n in enumerate(sizes)]
    path = write_json_mcap(tmp_path / "c.mcap", payloads)
    seq = read(path).people
    assert seq is not None
    assert seq.points.shape == (4, MAX_PEOPLE_PER_MESSAGE, 67, 2)
    np.testing.assert_array_equal(seq.points[1, -1, 0], [1.5, 2.5])


def test_person_of_too_many_points_is_refused_unparsed(tmp_path: Path) -> None:
    n = MAX_PEOPLE_PER_MESSAGE * (MAX_POINTS_PER_PERSON + 2) + 1
    path = write_json_mcap(tmp_path / "p.mcap", [crowd_payload(1, person=json_person(n))])
    with pytest.raises(IngestError, match=f"MAX_POINTS_PER_PERSON = {MAX_POINTS_PER_PERSON}"):
        read(path)


def test_message_over_the_byte_limit_is_refused_in_its_chunk(tmp_path: Path) -> None:
    """Few people, few points, 16 MiB of white space: refused before it leaves its chunk."""
    pad = b" " * (MAX_JSON_MESSAGE_BYTES + 1)
    payload = crowd_payload(1)[:-1] + pad + b"}"
    path = write_json_mcap(tmp_path / "w.mcap", [crowd_payload(1), payload])
    with pytest.raises(IngestError, match=f"MAX_JSON_MESSAGE_BYTES = {MAX_JSON_MESSAGE_BYTES}"):
        read(path)


def test_refusal_counts_in_place() -> None:
    crowd = b"xx" + crowd_payload(2000) + b"yy"
    assert refusal(crowd, 2, len(crowd) - 2) == refusal(crowd[2:-2])
    assert "up to 2000 people" in str(refusal(crowd, 2, len(crowd) - 2))
    assert refusal(crowd_payload(500)) is None


def test_general_decoder_counts_people_after_parsing() -> None:
    """A message under the byte counts' threshold still has its people counted once parsed."""
    person = {"points": [[1.0, 2.0]] * 21, "confidence": [1.0] * 21}
    doc = {"stamp_ns": 1, "layout": "HAND_21", "space": "pixel", "people": [person] * 1025}
    with pytest.raises(JsonKeypointLimitError, match="message 7 holds 1025 people"):
        decode_keypoints_json([doc], 7)


# -- MCAP chunks of implausibly small records --------------------------------------------------
@pytest.mark.timeout(300)
def test_chunk_of_zero_bytes_is_damage_found_at_once(tmp_path: Path) -> None:
    """A chunk that decompresses to 256 MiB of zeros (30 million empty records; was 7.6-25 s
    of CPU per chunk): refused from its first 64 KiB, never decompressed whole."""
    path = write_zero_chunks(tmp_path / "z.mcap", 1, MAX_CHUNK_BYTES)
    for what in ("inspect", "read"):
        out = _child(what, path)
        error = str(out["error"])
        assert f"MAX_CHUNK_OTHER_RECORDS = {MAX_CHUNK_OTHER_RECORDS}" in error
        assert "--salvage" in error
        assert _peak(out) < 200  # decompressing the chunk would take 256 MiB


@pytest.mark.timeout(300)
def test_salvage_skips_eight_zero_chunks(tmp_path: Path) -> None:
    """77 KB, 8 such chunks after a good one (was 55 s of CPU and 621 MB in --salvage)."""
    path = write_zero_chunks(tmp_path / "z8.mcap", 8, MAX_CHUNK_BYTES)
    assert path.stat().st_size < 100_000
    out = _child("salvage", path)
    assert "error" not in out, out
    assert out["shape"] == [3, 1, 67, 2]  # the good chunk's three messages
    counts = out["counts"]
    assert isinstance(counts, dict)
    assert counts["salvaged_damaged_chunks"] == 8
    assert _peak(out) < 200


def test_small_zero_chunk_is_refused_by_its_records(tmp_path: Path) -> None:
    """Below the probe's size the walk itself stops at the limit (in normal and salvage mode)."""
    path = write_zero_chunks(tmp_path / "z.mcap", 2, 1 << 20)
    with pytest.raises(IngestError, match="MAX_CHUNK_OTHER_RECORDS = 1024"):
        read(path)
    rec = read(path, salvage=True)
    assert rec.counts["salvaged_damaged_chunks"] == 2


def test_a_few_unknown_records_are_skipped(tmp_path: Path) -> None:
    """The limit leaves room for records of kinds a reader does not know (MCAP extensions)."""
    path = write_zero_chunks(tmp_path / "z.mcap", 1, 9 * MAX_CHUNK_OTHER_RECORDS)
    rec = read(path)
    assert rec.people is not None and rec.people.n_frames == 3


def test_records_per_chunk_limit(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """More message records than MAX_CHUNK_RECORDS (lowered here to 2) in one chunk."""
    from gesturedata.ingest import _mcap_records

    path = write_json_mcap(
        tmp_path / "m.mcap", [crowd_payload(1, stamp_ns=T0 + i) for i in range(3)]
    )
    monkeypatch.setattr(_mcap_records, "MAX_CHUNK_RECORDS", 2)
    with pytest.raises(IngestError, match="more than 2 records, over gesturedata's limit"):
        read(path)


# -- ROS 1 bags of many connections -------------------------------------------------------------
@pytest.mark.timeout(300)
def test_bag_of_200000_connections_is_refused_from_its_header(tmp_path: Path) -> None:
    """33 MB, 200,000 connections declared in the index (was 24-69 s of CPU in inspect and
    read)."""
    path = write_many_connections(tmp_path / "c.bag", 200_000, messages=False)
    for what in ("inspect", "read"):
        out = _child(what, path)
        error = str(out["error"])
        assert "declares 200000 connections" in error
        assert f"MAX_BAG_CONNECTIONS = {MAX_BAG_CONNECTIONS}" in error
        assert _peak(out) < 200


def test_salvage_reads_connections_up_to_the_limit(tmp_path: Path) -> None:
    path = write_many_connections(tmp_path / "c.bag", MAX_BAG_CONNECTIONS + 1)
    with pytest.raises(IngestError, match="MAX_BAG_CONNECTIONS = 10000"):
        inspect(path)
    src = BagSource(path, 1, salvage=True)
    assert len(src.topics()) == MAX_BAG_CONNECTIONS
    assert src.lost.get("salvaged_bytes_lost", 0) > 0


def test_bag_at_the_connection_limit_reads(tmp_path: Path) -> None:
    path = write_many_connections(tmp_path / "c.bag", 500, messages=False)
    assert len(inspect(path).topics) == 500


# -- what happened, in words -----------------------------------------------------------------------
@pytest.mark.parametrize("hops", [1, 2])
def test_symlink_loop_is_said(tmp_path: Path, hops: int) -> None:
    a = tmp_path / "a.mcap"
    if hops == 1:
        a.symlink_to(a)
    else:
        (tmp_path / "b.mcap").symlink_to(a)
        a.symlink_to(tmp_path / "b.mcap")
    for fn in (inspect, read):
        with pytest.raises(IngestError, match="is a symlink loop") as err:
            fn(a)
        assert "does not exist" not in str(err.value)


def test_missing_file_still_does_not_exist(tmp_path: Path) -> None:
    with pytest.raises(IngestError, match="does not exist"):
        inspect(tmp_path / "nothing.mcap")


_UNREADABLE = """\
import sys
from gesturedata.errors import IngestError
from gesturedata.ingest import inspect
try:
    inspect(sys.argv[1])
except IngestError as err:
    print(err)
"""


def test_unreadable_db3_is_permission_denied(tmp_path: Path) -> None:
    """chmod 000 on the storage file, read by a process without CAP_DAC_OVERRIDE (root's
    capabilities dropped with setpriv, or an ordinary user)."""
    stored = make_people(4, [1])
    stamps = [10**18 + i * 33_333_333 for i in range(4)]
    datas = serialize(openpose_msgs(stored, stamps), OP)
    folder = write_bag2(tmp_path / "bag", {"/openpose/humans": (OP, datas, stamps)}, "sqlite3")
    (db3,) = folder.glob("*.db3")
    db3.chmod(0)
    prefix: list[str] = []
    if os.geteuid() == 0:
        setpriv = shutil.which("setpriv")
        if setpriv is None:
            pytest.skip("running as root without setpriv: cannot drop CAP_DAC_OVERRIDE")
        prefix = [setpriv, "--bounding-set=-dac_override,-dac_read_search", "--"]
    res = subprocess.run(
        [*prefix, sys.executable, "-c", _UNREADABLE, str(folder)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    db3.chmod(0o644)
    if res.returncode != 0 and "setpriv" in res.stderr:
        pytest.skip(f"setpriv cannot drop capabilities here: {res.stderr.strip()}")
    assert res.returncode == 0, res.stderr[-2000:]
    assert "permission denied" in res.stdout
    assert db3.name in res.stdout
    assert "damaged" not in res.stdout


def test_damaged_ros2_definition_prints_nothing(
    tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    """The vendored rosidl parser's ``Error with: ...`` goes into the error, not to stderr."""
    from mcap.writer import Writer

    path = tmp_path / "d.mcap"
    with path.open("wb") as fh:
        w = Writer(fh)
        w.start(profile="ros2", library="gesturedata-tests")
        sid = w.register_schema(OP, "ros2msg", b"std_msgs/Header header\nint32\n")
        cid = w.register_channel("/openpose/humans", "cdr", sid)
        w.add_message(cid, log_time=1, publish_time=1, data=bytes(24))
        w.finish()
    with pytest.raises(IngestError, match="does not parse") as err:
        read(path)
    assert "the parser says: Error with: openpose_ros_msgs OpenPoseHumanList int32" in str(
        err.value
    )
    out, errs = capfd.readouterr()
    assert "Error with" not in out + errs
