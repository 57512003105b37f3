"""Benchmark: `convert` on the local process pool and on Ray, same inputs, same run.

40 recordings x 6 minutes (MCAP of the project's JSON keypoint channel at 30 Hz, the writer of
:mod:`benchmarks.bench_convert`) converted with ``local`` (2 workers) and with ``ray`` (a local
2-CPU Ray instance, started before the timing as a cluster would already be running; its start
is printed apart). Targets: Ray's wall time within 1.25x of the local pool's, and both using
both cores (worker CPU seconds over wall seconds > 1.5); the two datasets byte-identical.

Then a simulated scaling table: the tasks' measured durations (local run) replayed on 1, 2, 8 and
64 workers with longest-processing-time-first scheduling (tasks sorted by duration, each to the
least-loaded worker), plus the driver's measured serial writing time, extrapolated to a 76-hour
corpus (BEAT's size) of 6-minute recordings. The machine's load average is printed before and
after (the machine is shared: compare the ratios, not the seconds).
"""

from __future__ import annotations

import heapq
import logging
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

N_FILES = 40
N_DISTINCT = 4  # writing 40 distinct 6-minute MCAPs takes longer than converting them
SHORT_S = 360.0
CORPUS_H = 76.0
WORKERS = (1, 2, 8, 64)
TARGET_RATIO = 1.25
TARGET_BUSY = 1.5


def lpt_makespan(durations: list[float], workers: int) -> float:
    """Wall time of ``durations`` on ``workers`` identical workers, LPT scheduling (s)."""
    loads = [0.0] * workers
    heapq.heapify(loads)
    for d in sorted(durations, reverse=True):
        heapq.heapreplace(loads, loads[0] + d)
    return max(loads)


def _same(a: Path, b: Path) -> bool:
    names = ("manifest.json", "frames.parquet", "units.parquet")
    return all((a / n).read_bytes() == (b / n).read_bytes() for n in names)


def main() -> bool:
    import ray

    from benchmarks.bench_convert import write_recording
    from gesturedata.dataset import convert
    from gesturedata.executors._ray import RayExecutor

    ok = True
    load0 = os.getloadavg()
    with tempfile.TemporaryDirectory() as tmp_str:
        tmp = Path(tmp_str)
        t0 = time.perf_counter()
        distinct = [
            write_recording(tmp / f"src{i}.mcap", duration_s=SHORT_S, seed=100 + i)
            for i in range(N_DISTINCT)
        ]
        files = []
        for i in range(N_FILES):
            files.append(tmp / f"rec{i:02d}.mcap")
            shutil.copyfile(distinct[i % N_DISTINCT], files[-1])
        print(
            f"   wrote {N_FILES} x {SHORT_S:.0f} s inputs ({N_DISTINCT} distinct recordings, "
            f"copied) in {time.perf_counter() - t0:.1f} s",
            flush=True,
        )

        t0 = time.perf_counter()
        local = convert(files, tmp / "ds_local", jobs=2)
        local_wall = time.perf_counter() - t0

        t0 = time.perf_counter()
        ex = RayExecutor(num_cpus=2)
        ray_start = time.perf_counter() - t0
        try:
            t0 = time.perf_counter()
            on_ray = convert(files, tmp / "ds_ray", executor=ex)
            ray_wall = time.perf_counter() - t0
        finally:
            ex.close()
            logging.getLogger("ray").setLevel(logging.ERROR)
        del ray
        same = _same(tmp / "ds_local", tmp / "ds_ray")
    load1 = os.getloadavg()

    ratio = ray_wall / local_wall
    busy_local = local.cpu_s / local_wall
    busy_ray = on_ray.cpu_s / ray_wall
    hit = ratio <= TARGET_RATIO and busy_local > TARGET_BUSY and busy_ray > TARGET_BUSY and same
    ok &= hit
    recorded = N_FILES * SHORT_S
    print(
        f"   {N_FILES} x {SHORT_S:.0f} s: local (2 workers) {local_wall:.1f} s wall, worker CPU / "
        f"wall {busy_local:.2f}; ray (2 CPUs) {ray_wall:.1f} s wall, worker CPU / wall "
        f"{busy_ray:.2f}; ray / local {ratio:.2f} (target <= {TARGET_RATIO}, CPU / wall > "
        f"{TARGET_BUSY}: {'ok' if hit else 'MISSED'}); identical datasets: {same}"
    )
    print(
        f"   ray start (local instance, not in the ray wall time) {ray_start:.1f} s; driver "
        f"writing {local.write_s:.1f} s (local) / {on_ray.write_s:.1f} s (ray); "
        f"{recorded / local_wall:.0f} recorded s per wall s locally"
    )
    print(
        f"   load average (1/5/15 min) before {load0[0]:.1f}/{load0[1]:.1f}/{load0[2]:.1f}, "
        f"after {load1[0]:.1f}/{load1[1]:.1f}/{load1[2]:.1f} on {os.cpu_count()} cores"
    )

    durations = list(local.wall_s)
    per_file_write = local.write_s / N_FILES
    scale = CORPUS_H * 3600.0 / recorded
    n_corpus = round(CORPUS_H * 3600.0 / SHORT_S)
    corpus = [durations[i % len(durations)] for i in range(n_corpus)]
    print(
        f"   simulated scaling (LPT replay of the {N_FILES} measured task times; corpus: "
        f"{CORPUS_H:.0f} h = {n_corpus} x {SHORT_S:.0f} s, task times cycled; wall = max(task "
        f"makespan, driver writing {per_file_write:.2f} s per file))"
    )
    print(f"   {'workers':>8}  {'40 files, s':>12}  {'speed-up':>8}  {'76 h corpus':>12}")
    one = lpt_makespan(durations, 1)
    for w in WORKERS:
        span = max(lpt_makespan(durations, w), per_file_write * N_FILES)
        big = max(lpt_makespan(corpus, w), per_file_write * n_corpus)
        print(f"   {w:>8}  {span:>12.1f}  {one / span:>8.2f}  {big / 3600.0:>10.2f} h")
    print(
        f"   (76 h = {scale:.0f}x this benchmark's {recorded / 3600.0:.0f} h; the driver's serial "
        "writing bounds the speed-up once task time / workers falls below it)"
    )
    return ok


if __name__ == "__main__":
    sys.exit(0 if main() else 1)
