"""JSON keypoint channel benchmark: one hour (108,000 messages at 30 Hz, one person) of the
project's ``gesturedata/Keypoints`` JSON MCAP channel (issue 16; ``python -m benchmarks json``).

Baselines measured in the same run: iterating the raw messages with mcap's reader, and
``orjson.loads`` of every payload alone (the parse that any JSON reader pays). Target: read()
< 3 s (absolute, so only meaningful on a quiet machine: the ratios are the comparable figures).
The recording (:func:`benchmarks.bench_convert.write_recording`) is written once into the temp
dir and reused by later runs.
"""

from __future__ import annotations

import gc
import tempfile
import time
from pathlib import Path

from benchmarks.bench_convert import HOUR_S, RATE_HZ, TARGET_JSON_READ_S, write_recording

N_MSGS = round(HOUR_S * RATE_HZ)


def _recording() -> Path:
    folder = Path(tempfile.gettempdir()) / "gesturedata-bench"
    folder.mkdir(exist_ok=True)
    path = folder / f"keypoints_json_{N_MSGS}_v1.mcap"
    if not path.exists():
        tmp = path.with_suffix(".part")
        write_recording(tmp, duration_s=HOUR_S, seed=0)
        tmp.rename(path)
    return path


def main() -> bool:
    """Run the benchmark; print figures and ratios; False when the target is missed."""
    import orjson
    from mcap.reader import make_reader

    from gesturedata.ingest import read

    t = time.perf_counter()
    path = _recording()
    print(
        f"json_hour: recording {path} ({path.stat().st_size / 1e6:.0f} MB, {N_MSGS} messages), "
        f"ready in {time.perf_counter() - t:.1f} s"
    )
    with path.open("rb") as fh:
        t = time.perf_counter()
        payloads = [m.data for _, _, m in make_reader(fh).iter_messages()]
        raw_s = time.perf_counter() - t
    t = time.perf_counter()
    was = gc.isenabled()
    gc.disable()  # parse alone, as read() does it (see gesturedata.ingest._jsonkp._gc_paused)
    try:
        for b in payloads:
            orjson.loads(b)
    finally:
        if was:
            gc.enable()
    parse_s = time.perf_counter() - t
    mb = sum(map(len, payloads)) / 1e6
    del payloads
    t = time.perf_counter()
    rec = read(path)
    read_s = time.perf_counter() - t
    ok_count = rec.people is not None and rec.people.n_frames == N_MSGS
    ok = ok_count and read_s < TARGET_JSON_READ_S
    print(
        f"json_hour: raw mcap iteration {raw_s:.2f} s; orjson.loads of the {mb:.0f} MB of "
        f"payloads {parse_s:.2f} s; read() {read_s:.2f} s "
        f"({'' if ok_count else 'WRONG frame count, '}target < {TARGET_JSON_READ_S:.0f} s: "
        f"{'ok' if ok else 'MISSED'})"
    )
    print(
        f"json_hour: read/raw = {read_s / raw_s:.2f}x; read/(raw + parse) = "
        f"{read_s / (raw_s + parse_s):.2f}x (1.0: read costs what scanning plus parsing alone do)"
    )
    return ok


if __name__ == "__main__":
    raise SystemExit(0 if main() else 1)
