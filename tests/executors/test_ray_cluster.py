"""`convert` on a real two-node Ray cluster on this machine, where the second node cannot see the
inputs: shipped, the dataset is byte-identical to a local run; not shipped, the run fails with
nothing published and a message naming the node (or, asked to skip, lists those inputs as
failed). Also: ``--executor ray`` without an address starts its own instance beside a running
cluster, and the task window follows a node that joins.

The cluster: ``ray start --head`` (0 CPUs, as a KubeRay head) and ``ray start --address`` (1 CPU)
in separate process groups, with their own ``RAY_TMPDIR`` and a token of their own
(``RAY_AUTH_TOKEN``: Ray 2.61's token authentication). The second node runs in a private mount
namespace (``unshare -rm``) in which a tmpfs hides the inputs' ``hidden/`` folder: a node whose
file system lacks part of the corpus, as a machine without the shared disk. Every process is
killed by its process group at the end.
"""

from __future__ import annotations

import json
import os
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

pytest.importorskip("ray", reason="Ray is not installed (extra gesturedata[ray])")

pytestmark = [pytest.mark.ray, pytest.mark.slow]
HERE = Path(__file__).parent
ROOT = HERE.parents[1]
RAY = str(Path(sys.executable).with_name("ray"))
GESTUREDATA = [sys.executable, "-m", "gesturedata"]
FILES = ("manifest.json", "frames.parquet", "units.parquet")
LIST = ["shared/speaker_a.mcap", "hidden/speaker_b.bag", "shared/speaker_c_openpose",
        "hidden/speaker_d_openpose", "hidden/user_1_body_world.csv"]  # fmt: skip


def _unshare_works() -> bool:
    try:
        return subprocess.run(["unshare", "-rm", "true"], capture_output=True).returncode == 0
    except OSError:
        return False


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@dataclass
class Cluster:
    root: Path
    inputs: Path
    env: dict[str, str]
    address: str
    groups: list[subprocess.Popen[bytes]]

    def add_node(self, cpus: int, blind: bool = False) -> subprocess.Popen[bytes]:
        start = [RAY, "start", f"--address={self.address}", "--node-ip-address=127.0.0.1",
                 f"--num-cpus={cpus}", "--block"]  # fmt: skip
        cwd = self.root / f"node{len(self.groups)}"  # its own working directory
        cwd.mkdir()
        if blind:
            hidden = self.inputs / "hidden"
            cmd = ["unshare", "-rm", "sh", "-c",
                   f"mount -t tmpfs none '{hidden}' && exec \"$@\"", "sh", *start]  # fmt: skip
        else:
            cmd = start
        log = open(self.root / f"node{len(self.groups)}.log", "wb")  # noqa: SIM115
        proc = subprocess.Popen(
            cmd, cwd=cwd, env=self.env, stdout=log, stderr=subprocess.STDOUT,
            start_new_session=True,
        )  # fmt: skip
        self.groups.append(proc)
        return proc

    def wait_cpus(self, cpus: int) -> None:
        deadline = time.monotonic() + 120  # a hang guard, not a timing
        while time.monotonic() < deadline:
            res = subprocess.run([RAY, "status", f"--address={self.address}"], env=self.env,
                                 capture_output=True, text=True)  # fmt: skip
            if f"/{cpus}.0 CPU" in res.stdout:
                return
            time.sleep(1.0)
        raise AssertionError(f"the cluster never had {cpus} CPUs:\n{res.stdout}{res.stderr}")

    def convert(self, *args: str, env: dict[str, str] | None = None, address: bool = True):
        cmd = [*GESTUREDATA, "convert", *args, "--fps", "30", "--json", "-q"]
        if address:
            cmd += ["--executor", "ray", "--ray-address", self.address]
        return subprocess.run(cmd, cwd=self.inputs, env=env or self.env, capture_output=True,
                              text=True, timeout=600)  # fmt: skip


def _stop(proc: subprocess.Popen[bytes]) -> None:
    for sig, wait_s in ((signal.SIGTERM, 10.0), (signal.SIGKILL, 10.0)):
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            return
        deadline = time.monotonic() + wait_s
        while time.monotonic() < deadline:
            try:
                os.killpg(proc.pid, 0)
            except ProcessLookupError:
                proc.wait()
                return
            time.sleep(0.2)


@pytest.fixture(scope="module")
def cluster() -> Iterator[Cluster]:
    if not _unshare_works():
        pytest.skip("unshare -rm (a private mount namespace) is not available here")
    from gesturedata.demo import write_demo

    root = Path(tempfile.mkdtemp(prefix="gdray", dir="/tmp"))  # short: Ray's socket paths
    demo = root / "demo"
    write_demo(demo, duration_s=20.0)
    inputs = root / "inputs"
    for sub, names in (("shared", ["speaker_a.mcap", "speaker_c_openpose"]),
                       ("hidden", ["speaker_b.bag", "speaker_d_openpose",
                                   "commands/user_1_body_world.csv"])):  # fmt: skip
        (inputs / sub).mkdir(parents=True)
        for name in names:
            src = demo / name
            copy = shutil.copytree if src.is_dir() else shutil.copyfile
            copy(src, inputs / sub / src.name)
    (inputs / "corpus.txt").write_text("# relative to this list\n" + "\n".join(LIST) + "\n")
    (root / "rt").mkdir()
    env = {
        k: v for k, v in os.environ.items() if k not in ("RAY_ADDRESS", "GESTUREDATA_RAY_ADDRESS")
    }
    env |= {
        "RAY_TMPDIR": str(root / "rt"),
        "RAY_AUTH_TOKEN": secrets.token_hex(32),
        "PYTHONPATH": os.pathsep.join([str(ROOT), str(HERE)]),
    }
    port = _free_port()
    c = Cluster(root, inputs, env, f"127.0.0.1:{port}", [])
    head_cmd = [RAY, "start", "--head", "--node-ip-address=127.0.0.1", f"--port={port}",
                "--num-cpus=0", "--include-dashboard=false", "--block"]  # fmt: skip
    head_log = open(root / "head.log", "wb")  # noqa: SIM115
    c.groups.append(subprocess.Popen(head_cmd, cwd=root, env=env, stdout=head_log,
                                     stderr=subprocess.STDOUT, start_new_session=True))  # fmt: skip
    try:
        c.add_node(1, blind=True)
        c.wait_cpus(1)
        yield c
    finally:
        for proc in reversed(c.groups):
            _stop(proc)
        shutil.rmtree(root, ignore_errors=True)


@pytest.fixture(scope="module")
def local(cluster: Cluster) -> Path:
    """The same list converted locally, from the same working directory."""
    out = cluster.root / "local"
    res = cluster.convert("--from-list", "corpus.txt", "-o", str(out), address=False)
    assert res.returncode == 0, res.stderr
    return out


def _same(a: Path, b: Path) -> None:
    for name in FILES:
        assert (a / name).read_bytes() == (b / name).read_bytes(), name


def test_a_node_that_cannot_see_inputs_gets_their_bytes_and_the_dataset_equals_local(
    cluster, local
):
    out = cluster.root / "auto"
    # relative paths everywhere: the list (relative to itself) and a PATH (relative to the cwd);
    # the node runs in another directory and sees no hidden/
    res = cluster.convert("--from-list", "corpus.txt", "-o", str(out))
    assert res.returncode == 0, res.stderr
    _same(local, out)
    assert json.loads(res.stdout)["files"] == 5


def test_not_shipped_the_run_fails_naming_the_node_and_publishes_nothing(cluster):
    out = cluster.root / "never"
    res = cluster.convert("--from-list", "corpus.txt", "--ship-inputs", "never", "-o", str(out))
    assert res.returncode == 1
    assert "hidden/speaker_b.bag cannot be read on node" in res.stderr and "Ray node" in res.stderr
    assert "nothing was written" in res.stderr and "Traceback" not in res.stderr
    assert not out.exists() and not list(cluster.root.glob(".never*"))


def test_asked_to_skip_the_unreachable_inputs_are_failures_and_the_rest_published(cluster, local):
    out = cluster.root / "skip"
    args = ["--from-list", "corpus.txt", "--ship-inputs", "never", "--skip-unreachable"]
    res = cluster.convert(*args, "-o", str(out))
    assert res.returncode == 1  # files failed
    doc = json.loads(res.stdout)
    assert [f["path"] for f in doc["failures"]] == [p for p in LIST if p.startswith("hidden/")]
    assert all("cannot be read on node" in f["reason"] for f in doc["failures"])
    shared = [r["path"] for r in doc["recordings"]]
    assert shared == ["shared/speaker_a.mcap", "shared/speaker_c_openpose"]


_MIRROR_RIG = """units = "cm"
[joints]
Head = "Head"
Neck = "Neck"
LShoulder = "RightShoulder"
LElbow = "RightElbow"
LWrist = "RightWrist"
RShoulder = "LeftShoulder"
RElbow = "LeftElbow"
RWrist = "LeftWrist"
LHip = "RightHip"
RHip = "LeftHip"
LKnee = "RightKnee"
RKnee = "LeftKnee"
LAnkle = "RightAnkle"
RAnkle = "LeftAnkle"
"""


def test_a_bvh_mapping_file_the_node_cannot_see_travels_with_the_bvh(cluster, shared_data):
    """--mapping names a file under hidden/ (relative to the working directory): the node gets
    its bytes with the BVH's and reads the copy, so the dataset equals a local run's (which the
    mapping changes: it swaps the sides); not shipped, the run fails naming the mapping."""
    bvh = cluster.inputs / "shared" / "mocap.bvh"
    shutil.copyfile(shared_data / "bvh" / "test_mocapbank.bvh", bvh)
    (cluster.inputs / "hidden" / "rigs").mkdir()
    (cluster.inputs / "hidden" / "rigs" / "mirror.toml").write_text(_MIRROR_RIG)
    args = ["shared/mocap.bvh", "--mapping", "hidden/rigs/mirror.toml"]
    here, there, plain = (cluster.root / n for n in ("bvh_local", "bvh_ray", "bvh_plain"))
    res = cluster.convert(*args, "-o", str(here), address=False)
    assert res.returncode == 0, res.stderr
    res = cluster.convert("shared/mocap.bvh", "-o", str(plain), address=False)
    assert res.returncode == 0, res.stderr
    assert (here / "frames.parquet").read_bytes() != (plain / "frames.parquet").read_bytes()
    res = cluster.convert(*args, "-o", str(there))
    assert res.returncode == 0, res.stderr
    _same(here, there)
    assert "user mapping" in (there / "manifest.json").read_text()
    never = cluster.root / "bvh_never"
    res = cluster.convert(*args, "--ship-inputs", "never", "-o", str(never))
    assert res.returncode == 1 and "cannot be read on node" in res.stderr
    assert "hidden/rigs/mirror.toml" in res.stderr and not never.exists()


def test_executor_ray_without_an_address_starts_its_own_instance_beside_a_cluster(cluster):
    """The cluster runs (its address is in RAY_TMPDIR's ray_current_cluster, where a bare
    ray.init() finds it): --jobs 2 gets an own 2-CPU instance; --ray-address auto and
    RAY_ADDRESS attach to the 1-CPU cluster."""
    one = ["shared/speaker_a.mcap"]
    own = cluster.convert(*one, "--executor", "ray", "--jobs", "2", "-o", "../own", address=False)
    assert own.returncode == 0, own.stderr
    assert json.loads(own.stdout)["jobs"] == 2
    auto = cluster.convert(*one, "--executor", "ray", "--ray-address", "auto", "-o", "../auto1",
                           address=False)  # fmt: skip
    assert auto.returncode == 0, auto.stderr
    assert json.loads(auto.stdout)["jobs"] == 1
    env = {**cluster.env, "RAY_ADDRESS": cluster.address}
    by_env = cluster.convert(*one, "--executor", "ray", "-o", "../env1", env=env, address=False)
    assert by_env.returncode == 0, by_env.stderr
    assert json.loads(by_env.stdout)["jobs"] == 1


_WINDOW_DRIVER = """
import json, sys
from hooks import Slow, where
from gesturedata.executors._ray import RayExecutor
ex = RayExecutor(sys.argv[1])
flag = sys.argv[2]
nodes = []
with ex.map_ordered(Slow(where, 1.5, None), range(12)) as stream:
    for out in stream:
        nodes.append(out.value[1])
        if out.index == 0:
            open(flag, "w").close()  # the test adds a 2-CPU node now
print(json.dumps({"windows": ex.windows, "nodes": nodes}))
"""


def test_the_task_window_follows_a_node_that_joins(cluster):
    """Last in the module: it leaves a third node in the cluster."""
    flag = cluster.root / "first-done"
    driver = subprocess.Popen(
        [sys.executable, "-c", _WINDOW_DRIVER, cluster.address, str(flag)],
        cwd=cluster.root, env=cluster.env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        text=True,
    )  # fmt: skip
    try:
        deadline = time.monotonic() + 120
        while not flag.exists():
            assert driver.poll() is None and time.monotonic() < deadline, driver.stderr.read()
            time.sleep(0.1)
        cluster.add_node(2)
        out, err = driver.communicate(timeout=300)
    finally:
        if driver.poll() is None:
            driver.kill()
    assert driver.returncode == 0, err
    doc = json.loads(out.strip().splitlines()[-1])
    assert doc["windows"][0] == 2  # 1 CPU: two tasks queued (one running)
    assert 6 in doc["windows"]  # 3 CPUs: six
    assert len(set(doc["nodes"])) == 2  # tasks ran on the new node too
