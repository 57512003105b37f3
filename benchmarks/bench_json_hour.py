"""JSON keypoint channel benchmark: one hour (108,000 messages at 30 Hz, one person) of the
project's ``gesturedata/Keypoints`` JSON MCAP channel (issue 16; ``python -m benchmarks json``).

Baselines measured in the same run: iterating the raw messages with mcap's reader, and
``orjson.loads`` of every payload alone (the parse a JSON reader built on it pays). Then the
read's own parts, each timed alone on the previous part's output: the scan (the chunks'
message records, :class:`~gesturedata.ingest._mcap.McapSource`), the decode
(:class:`~gesturedata.ingest._jsonkp_fast.SkeletonDecoder`) and the assembly
(:class:`~gesturedata.ingest._assemble.PeopleAccumulator`); then ``read()`` itself and
``convert`` of the hour end to end (one job). Targets: read() < 3 s and convert < 10 s wall,
absolute, so only meaningful on a quiet machine: every figure carries CPU time and the load
average, and the ratios to the baselines are the comparable figures. The recording
(:func:`benchmarks.bench_convert.write_recording`) is written once into the temp dir and reused.
"""

from __future__ import annotations

import gc
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks._timing import prepared_recording, raw_mcap_payloads, timed
from benchmarks.bench_convert import (
    HOUR_S,
    RATE_HZ,
    TARGET_HOUR_S,
    TARGET_JSON_READ_S,
    write_recording,
)

N_MSGS = round(HOUR_S * RATE_HZ)
TOPIC = "/humans/keypoints"


def _recording() -> Path:
    folder = Path(tempfile.gettempdir()) / "gesturedata-bench"
    folder.mkdir(exist_ok=True)
    path = folder / f"keypoints_json_{N_MSGS}_v1.mcap"
    if not path.exists():
        tmp = path.with_suffix(".part")
        write_recording(tmp, duration_s=HOUR_S, seed=0)
        tmp.rename(path)
    return path


def _parse_all(payloads: list[bytes]) -> None:
    import orjson

    was = gc.isenabled()
    gc.disable()  # parse alone, as the general decoder does it (see _jsonkp._gc_paused)
    try:
        for b in payloads:
            orjson.loads(b)
    finally:
        if was:
            gc.enable()


def _parts(path: Path) -> tuple[Any, Any, Any, int]:
    """Scan, decode and assembly of ``read()``, each timed alone; and the messages the fast
    path decoded."""
    from gesturedata.ingest._assemble import PeopleAccumulator
    from gesturedata.ingest._jsonkp_fast import SkeletonDecoder
    from gesturedata.ingest._mcap import McapSource

    source = McapSource([path], path)
    try:
        scan = timed(lambda: list(source.batches(TOPIC)))
        decoder = SkeletonDecoder(source.decoder(TOPIC))
        seen = [0]

        def decode_all() -> list[Any]:
            out = []
            for b in scan.value:
                out.append(decoder.decode_parts(b.data, seen[0]))
                seen[0] += len(b.data)
            return out

        decode = timed(decode_all)

        def assemble() -> object:
            meta = decode.value[0].meta
            acc = PeopleAccumulator(meta["k"], meta["d"], capacity=N_MSGS)
            for b, parts in zip(scan.value, decode.value, strict=True):
                parts.add_to(acc, np.asarray(b.log_ns, np.int64))
            return acc.finish()

        assembly = timed(assemble)
    finally:
        source.close()
    return scan, decode, assembly, decoder.fast_messages


def _one_process_read(path: Path, read: Any) -> Any:
    """``read(path)`` with the two-process read switched off (the same-run baseline)."""
    from gesturedata.ingest import _split_read

    may_split = _split_read.may_split
    _split_read.may_split = lambda *a: False  # type: ignore[assignment]
    try:
        return read(path)
    finally:
        _split_read.may_split = may_split


def main() -> bool:
    """Run the benchmark; print figures and ratios; False when a target is missed."""
    from gesturedata.dataset import convert
    from gesturedata.ingest import read

    path = prepared_recording("json_hour", _recording, N_MSGS)
    raw = raw_mcap_payloads(path)
    payloads = raw.value[1]
    parse = timed(lambda: _parse_all(payloads))
    mb = sum(map(len, payloads)) / 1e6
    payloads.clear()  # not needed any more (230 MB)
    print(
        f"json_hour: baselines: raw mcap iteration {raw.show()}; orjson.loads of the {mb:.0f} MB "
        f"of payloads {parse.show()}"
    )
    scan, decode, assembly, n_fast = _parts(path)
    print(
        f"json_hour: read's parts alone: scan {scan.show()}, decode {decode.show()} "
        f"({n_fast} of {N_MSGS} messages by the fast path), assembly {assembly.show()}"
    )
    rec = timed(lambda: read(path))
    rec_wall = rec.wall_s
    people = rec.value.people
    ok_count = people is not None and people.n_frames == N_MSGS
    ok_read = ok_count and rec.wall_s < TARGET_JSON_READ_S
    print(
        f"json_hour: read() {rec.show()} ({'' if ok_count else 'WRONG frame count, '}target "
        f"< {TARGET_JSON_READ_S:.0f} s: {'ok' if ok_read else 'MISSED'}); read/raw = "
        f"{rec.wall_s / raw.wall_s:.2f}x, read/orjson = {rec.wall_s / parse.wall_s:.2f}x, "
        f"read/(raw + orjson) = {rec.wall_s / (raw.wall_s + parse.wall_s):.2f}x (cpu: "
        f"{rec.cpu_s / raw.cpu_s:.2f}x, {rec.cpu_s / parse.cpu_s:.2f}x, "
        f"{rec.cpu_s / (raw.cpu_s + parse.cpu_s):.2f}x)"
    )
    del rec
    one = timed(lambda: _one_process_read(path, read))
    print(
        f"json_hour: read() decodes in two processes (gesturedata.ingest._split_read; the "
        f"child's CPU time is not in the figure above); in one process it takes {one.show()}: "
        f"two / one = {rec_wall / one.wall_s:.2f}"
    )
    del one
    with tempfile.TemporaryDirectory() as tmp:
        conv = timed(lambda: convert([path], Path(tmp) / "ds", jobs=1))
    ok_conv = conv.wall_s < TARGET_HOUR_S
    print(
        f"json_hour: convert of the hour end to end (jobs=1) {conv.show()}, {conv.value.frames} "
        f"frames, {conv.value.units} units (target < {TARGET_HOUR_S:.0f} s: "
        f"{'ok' if ok_conv else 'MISSED'})"
    )
    return ok_read and ok_conv


if __name__ == "__main__":
    raise SystemExit(0 if main() else 1)
