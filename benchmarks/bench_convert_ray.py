"""Benchmark: `convert` on the local process pool and on a running Ray cluster, same inputs, same
run, and a scaling table that is measured.

12 recordings x 6 minutes (MCAP of the project's JSON keypoint channel at 30 Hz, the writer of
:mod:`benchmarks.bench_convert`; 4 distinct recordings copied) converted:

- alternately with ``local`` (2 workers) and ``ray`` against a running 2-CPU cluster (``ray
  start --head`` in its own process group, its own ``RAY_TMPDIR`` and token; this process
  attached once, its job's workers started by a warm-up conversion), ``REPEATS`` pairs;
  target: the median of the pairs' ray / local ratios <= 1.25, the datasets byte-identical;
- for the scaling table: ``local`` with 1 worker, and ``ray`` on a two-node cluster (two ``ray
  start`` nodes of 1 CPU each, separate process groups) besides the 2-worker runs above.

Model of the extrapolation, stated and checked in the same run: ``wall(w) = serial +
tasks / w``, with ``tasks`` the sum of the task wall times of the 1-worker run and ``serial`` its
wall time minus ``tasks`` (the driver's writing and merging, and the executor's start); its
prediction for 2 workers must fall within +-10 % of the measured 2-worker local run. The machine
is shared (2 cores): compare the ratios, not the seconds. The in-process start of a Ray instance
(``--executor ray`` without an address) is printed apart.
"""

from __future__ import annotations

import os
import secrets
import shutil
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

N_FILES = 12
N_DISTINCT = 4
SHORT_S = 360.0
REPEATS = 3
TARGET_RATIO = 1.25
MODEL_TOLERANCE = 0.10
EXTRAPOLATE = (8, 64)


def _same(a: Path, b: Path) -> bool:
    names = ("manifest.json", "frames.parquet", "units.parquet")
    return all((a / n).read_bytes() == (b / n).read_bytes() for n in names)


def _port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class _Cluster:
    """Ray nodes started with ``ray start --block``, each in its own process group."""

    def __init__(self, root: Path, cpus: list[int]) -> None:
        ray = str(Path(sys.executable).with_name("ray"))
        (root / "rt").mkdir(parents=True)
        self.env = {k: v for k, v in os.environ.items() if k != "RAY_ADDRESS"}
        self.env |= {"RAY_TMPDIR": str(root / "rt"), "RAY_AUTH_TOKEN": secrets.token_hex(32)}
        self.address = f"127.0.0.1:{_port()}"
        port = self.address.rsplit(":", 1)[1]
        self.procs: list[subprocess.Popen[bytes]] = []
        for k, n in enumerate(cpus):
            head = ["--head", f"--port={port}", "--include-dashboard=false"]
            where = head if k == 0 else [f"--address={self.address}"]
            cmd = [ray, "start", *where, "--node-ip-address=127.0.0.1", f"--num-cpus={n}"]
            self.procs.append(
                subprocess.Popen(
                    [*cmd, "--block"],
                    env=self.env,
                    cwd=root,
                    stdout=subprocess.DEVNULL,
                    stderr=subprocess.DEVNULL,
                    start_new_session=True,
                )
            )
            time.sleep(6.0 if k == 0 else 0.0)
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            res = subprocess.run(
                [ray, "status", f"--address={self.address}"],
                env=self.env,
                capture_output=True,
                text=True,
            )
            if f"/{sum(cpus)}.0 CPU" in res.stdout:
                return
            time.sleep(1.0)
        self.stop()
        raise RuntimeError("the benchmark's Ray cluster did not start")

    def stop(self) -> None:
        for proc in reversed(self.procs):
            for sig in (signal.SIGTERM, signal.SIGKILL):
                try:
                    os.killpg(proc.pid, sig)
                except ProcessLookupError:
                    break
                try:
                    proc.wait(10)
                    break
                except subprocess.TimeoutExpired:
                    continue


def _attached(cluster: _Cluster, files: list[Path], out: Path) -> tuple[float, object]:
    """Convert in a fresh driver process attached to ``cluster``: (wall s, summary dict)."""
    import json

    code = (
        "import json, sys, time\n"
        "from gesturedata.dataset import convert\n"
        "from gesturedata.executors._ray import RayExecutor\n"
        "ex = RayExecutor(sys.argv[1])\n"
        "t0 = time.perf_counter()\n"
        "s = convert(sys.argv[3:], sys.argv[2], executor=ex)\n"
        "print(json.dumps({'wall': time.perf_counter() - t0, 'cpu_s': s.cpu_s,"
        " 'tasks': sum(s.wall_s)}))\n"
        "ex.close()\n"
    )
    cmd = [sys.executable, "-c", code, cluster.address, str(out), *map(str, files)]
    res = subprocess.run(cmd, env=cluster.env, capture_output=True, text=True, timeout=1200)
    if res.returncode != 0:
        raise RuntimeError(res.stderr[-2000:])
    doc = json.loads(res.stdout.strip().splitlines()[-1])
    return float(doc["wall"]), doc


def main() -> bool:
    from benchmarks.bench_convert import write_recording
    from gesturedata.dataset import convert
    from gesturedata.executors._ray import RayExecutor

    ok = True
    load0 = os.getloadavg()
    root = Path(tempfile.mkdtemp(prefix="gdbench", dir="/tmp"))
    try:
        distinct = [
            write_recording(root / f"src{i}.mcap", duration_s=SHORT_S, seed=100 + i)
            for i in range(N_DISTINCT)
        ]
        files = []
        for i in range(N_FILES):
            files.append(root / f"rec{i:02d}.mcap")
            shutil.copyfile(distinct[i % N_DISTINCT], files[-1])

        def local(jobs: int, out: Path) -> tuple[float, object]:
            t0 = time.perf_counter()
            s = convert(files, out, jobs=jobs, force=True)
            return time.perf_counter() - t0, s

        one_wall, one = local(1, root / "ds_one")
        tasks_s = sum(one.wall_s)  # type: ignore[attr-defined]
        serial_s = max(0.0, one_wall - tasks_s)

        cluster = _Cluster(root / "c2", [2])
        saved = {k: os.environ.get(k) for k in ("RAY_TMPDIR", "RAY_AUTH_TOKEN")}
        os.environ.update({k: cluster.env[k] for k in saved})
        try:
            # a new driver (a new Ray job) starts its worker processes: measured apart, in a
            # fresh process; then this process attaches once and alternates with the pool
            cold_wall, _ = _attached(cluster, files, root / "ds_cold")
            ex = RayExecutor(cluster.address)
            convert(files[:2], root / "ds_warm", executor=ex)  # the job's workers start
            ratios, local_walls, ray_walls = [], [], []
            for k in range(REPEATS):
                lw, _ = local(2, root / "ds_local")
                t0 = time.perf_counter()
                convert(files, root / f"ds_ray{k}", executor=ex)
                rw = time.perf_counter() - t0
                ratios.append(rw / lw)
                local_walls.append(lw)
                ray_walls.append(rw)
            ex.close()
            same = _same(root / "ds_local", root / "ds_ray0")
        finally:
            cluster.stop()
            for name, v in saved.items():
                if v is None:
                    os.environ.pop(name, None)
                else:
                    os.environ[name] = v
        two = _Cluster(root / "c11", [1, 1])
        try:
            two_node_wall, _ = _attached(two, files, root / "ds_two")
        finally:
            two.stop()
        # its own in-process instance, as without --ray-address (a fresh process: Ray keeps
        # the first token it loaded for the life of a process)
        code = (
            "import time\nfrom gesturedata.executors._ray import RayExecutor\n"
            "t0 = time.perf_counter()\nex = RayExecutor(num_cpus=2)\n"
            "print(time.perf_counter() - t0)\nex.close()\n"
        )
        res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
        start_s = float(res.stdout.strip().splitlines()[-1]) if res.returncode == 0 else -1.0
    finally:
        shutil.rmtree(root, ignore_errors=True)
    load1 = os.getloadavg()

    ratio = statistics.median(ratios)
    hit = ratio <= TARGET_RATIO and same
    ok &= hit
    print(
        f"   {N_FILES} x {SHORT_S:.0f} s, {REPEATS} alternated pairs: ray (running 2-CPU "
        f"cluster) / local (2 workers) = {', '.join(f'{r:.2f}' for r in ratios)}; median "
        f"{ratio:.2f} (target <= {TARGET_RATIO}: {'ok' if hit else 'MISSED'}); identical "
        f"datasets: {same}"
    )
    print(
        f"   a fresh driver process (a new Ray job: its workers start) against the cluster: "
        f"{cold_wall / statistics.median(local_walls):.2f} x the local 2-worker run"
    )
    print(
        f"   an own in-process Ray instance (no --ray-address) adds its start: {start_s:.1f} s "
        f"here, {start_s / statistics.median(local_walls):.2f} x the local 2-worker run"
    )
    model = {w: serial_s + tasks_s / w for w in (1, 2, *EXTRAPOLATE)}
    two_local = statistics.median(local_walls)
    err = model[2] / two_local - 1.0
    fits = abs(err) <= MODEL_TOLERANCE
    ok &= fits
    print(
        f"   model: wall(w) = serial + tasks / w, from the 1-worker run: serial {serial_s:.1f} s "
        f"(driver writing and merging, pool start), tasks {tasks_s:.1f} s (sum of task walls)"
    )
    print(f"   {'run':<34}  {'wall, x 1-worker':>16}  {'model':>8}")
    rows = [
        ("local, 1 worker (measured)", one_wall, model[1]),
        ("local, 2 workers (measured)", two_local, model[2]),
        ("ray, 2-CPU cluster (measured)", statistics.median(ray_walls), model[2]),
        ("ray, two 1-CPU nodes (measured)", two_node_wall, model[2]),
    ]
    for name, wall, pred in rows:
        print(f"   {name:<34}  {wall / one_wall:>16.2f}  {pred / one_wall:>8.2f}")
    for w in EXTRAPOLATE:
        print(f"   {f'{w} workers (model only)':<34}  {'':>16}  {model[w] / one_wall:>8.2f}")
    print(
        f"   model vs measured 2-worker local run: {err:+.1%} (target within "
        f"+-{MODEL_TOLERANCE:.0%}: {'ok' if fits else 'MISSED'})"
    )
    print(
        f"   load average (1/5/15 min) before {load0[0]:.1f}/{load0[1]:.1f}/{load0[2]:.1f}, "
        f"after {load1[0]:.1f}/{load1[1]:.1f}/{load1[2]:.1f} on {os.cpu_count()} cores"
    )
    return ok


if __name__ == "__main__":
    sys.exit(0 if main() else 1)
