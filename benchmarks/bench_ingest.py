"""Ingest benchmark: one hour of 30 Hz OpenPoseHumanList messages (1 person) from an
uncompressed MCAP.

Targets (issue 2), all measured in this run on this machine:
  read()            <= 2x the time of iterating the raw messages with mcap's reader;
  mcap_ros2 decode  >= 5x the time of read() (decoding 5,000 messages, scaled to all);
  peak memory of read() <= 2x the result arrays + one chunk (tracemalloc).
The recording is written once into the temp dir and reused by later runs.
"""

from __future__ import annotations

import struct
import tempfile
import time
import tracemalloc
from pathlib import Path

import numpy as np

from benchmarks._timing import prepared_recording, raw_mcap_payloads

RATE_HZ = 30.0
SECONDS = 3600
N_MSGS = int(RATE_HZ * SECONDS)
SAMPLE = 5000
_TYPE = "openpose_ros_msgs/msg/OpenPoseHumanList"


def _recording() -> Path:
    from mcap.writer import CompressionType, Writer

    from gesturedata.ingest.msgdefs import typestore

    folder = Path(tempfile.gettempdir()) / "gesturedata-bench"
    folder.mkdir(exist_ok=True)
    path = folder / f"openpose_{N_MSGS}_v1.mcap"
    if path.exists():
        return path
    store = typestore(2)
    T = store.types
    rng = np.random.default_rng(7)
    pt, bb = T["openpose_ros_msgs/msg/PointWithProb"], T["openpose_ros_msgs/msg/BoundingBox"]
    templates = []
    for _ in range(300):  # 300 distinct poses, each message gets its own stamp
        v = rng.uniform(0, 640, (137, 3))
        v[:, 2] = rng.uniform(0, 1, 137)
        pts = [pt(x=float(a), y=float(b), prob=float(c)) for a, b, c in v]
        human = T["openpose_ros_msgs/msg/OpenPoseHuman"](
            25, 70, 21, 21, bb(0.0, 0.0, 1.0, 1.0), bb(0.0, 0.0, 1.0, 1.0),
            pts[:25], pts[25:95], pts[95:116], pts[116:],
        )  # fmt: skip
        hdr = T["std_msgs/msg/Header"](
            T["builtin_interfaces/msg/Time"](1, 0), "camera_color_optical"
        )
        msg = T[_TYPE](hdr, hdr, 1, [human])
        templates.append(bytearray(store.serialize_cdr(msg, _TYPE)))
    t0 = 1_700_000_000_000_000_000
    step = round(1e9 / RATE_HZ)
    tmp = path.with_suffix(".part")
    with tmp.open("wb") as fh:
        w = Writer(fh, compression=CompressionType.NONE)
        w.start(profile="ros2", library="gesturedata-bench")
        msgdef = store.generate_msgdef(_TYPE, ros_version=2)[0]
        cid = w.register_channel(
            "/openpose/humans", "cdr", w.register_schema(_TYPE, "ros2msg", msgdef.encode())
        )
        for i in range(N_MSGS):
            t = t0 + i * step
            data = templates[i % len(templates)]
            sec, nsec = divmod(t, 1_000_000_000)
            struct.pack_into("<iI", data, 4, sec, nsec)
            w.add_message(cid, log_time=t, data=bytes(data), publish_time=t)
        w.finish()  # type: ignore[no-untyped-call]  # mcap's writer lacks annotations
    tmp.rename(path)
    return path


def main() -> bool:
    """Run the benchmark; print figures and ratios; False when a target is missed."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    from gesturedata.ingest import read

    path = prepared_recording("ingest", _recording, N_MSGS)

    raw = raw_mcap_payloads(path, keep=False)
    raw_s, n = raw.wall_s, raw.value[0]
    with path.open("rb") as fh:
        summary = make_reader(fh).get_summary()
    chunk_bytes = max(c.uncompressed_size for c in summary.chunk_indexes) if summary else 0

    t = time.perf_counter()
    rec = read(path)
    read_s = time.perf_counter() - t
    seq = rec.people
    ok_count = seq is not None and seq.n_frames == N_MSGS

    with path.open("rb") as fh:
        reader = make_reader(fh)
        sample = []
        schema = None
        for sch, _, msg in reader.iter_messages():
            schema = sch
            sample.append(msg.data)
            if len(sample) >= SAMPLE:
                break
    decode = DecoderFactory().decoder_for("cdr", schema)
    if decode is None:
        raise RuntimeError(f"{path}: mcap-ros2 has no CDR decoder for its schema {schema!r}")
    t = time.perf_counter()
    for d in sample:
        decode(d)
    dec_s = (time.perf_counter() - t) * N_MSGS / len(sample)

    del rec, seq
    tracemalloc.start()
    rec = read(path)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    seq = rec.people
    result_bytes = seq.points.nbytes + seq.confidence.nbytes + seq.times.nbytes if seq else 0
    budget = 2 * result_bytes + chunk_bytes

    r_read = read_s / raw_s
    r_dec = dec_s / read_s
    print(
        f"ingest: raw mcap iteration {raw.show()} ({n} msgs); read() {read_s:.2f} s; "
        f"mcap_ros2 decode {dec_s:.1f} s (from {len(sample)} msgs)"
    )
    print(
        f"ingest: read/raw = {r_read:.2f}x (target <= 2x); decoder/read = {r_dec:.1f}x "
        f"(target >= 5x)"
    )
    print(
        f"ingest: peak memory {peak / 1e6:.0f} MB; results {result_bytes / 1e6:.0f} MB, "
        f"chunk {chunk_bytes / 1e6:.1f} MB, budget {budget / 1e6:.0f} MB (2x results + chunk)"
    )
    ok = ok_count and r_read <= 2.0 and r_dec >= 5.0 and peak <= budget
    if not ok_count:
        print("ingest: read() returned the wrong number of frames")
    print(f"ingest: {'OK' if ok else 'MISSED'}")
    return ok


if __name__ == "__main__":
    raise SystemExit(0 if main() else 1)
