"""The Ray executor on a local Ray instance started here (``ray.init(num_cpus=2)``): `convert`
gives the local executor's bytes, a task whose process dies is retried, and failures are listed
like local ones. Skipped only where Ray is not installed."""

from __future__ import annotations

import json
import logging
import os
import shutil
import sys
import tempfile
from pathlib import Path

import pytest
from click.testing import CliRunner
from hooks import AlwaysCrash, CrashOnce, WrappedExecutor

from gesturedata.cli import _group
from gesturedata.dataset.conversion import ConvertOptions, convert
from gesturedata.executors import WORKER_DIED, LocalExecutor

ray = pytest.importorskip(
    "ray", reason="Ray is not installed (extra gesturedata[ray]); the Ray executor is untested"
)
from gesturedata.executors._ray import RayExecutor  # noqa: E402

pytestmark = [pytest.mark.ray, pytest.mark.slow]
HERE = Path(__file__).parent
ROOT = HERE.parents[1]
FILES = ("manifest.json", "frames.parquet", "units.parquet")


@pytest.fixture(scope="module")
def ray_instance(tmp_path_factory: pytest.TempPathFactory):
    """A 2-CPU local Ray instance of this test's own (``address="local"``, a private temporary
    folder, no dashboard: never a Ray that runs on the machine); its workers import gesturedata
    and the test hooks from this checkout (they inherit the driver's environment)."""
    old = os.environ.get("PYTHONPATH")
    os.environ["PYTHONPATH"] = os.pathsep.join([str(ROOT), str(HERE), *([old] if old else [])])
    temp = tempfile.mkdtemp(prefix="gdray", dir="/tmp")  # short: Ray's socket paths live in it
    ray.init(
        address="local",
        num_cpus=2,
        include_dashboard=False,
        logging_level=logging.WARNING,
        _temp_dir=temp,
    )
    try:
        yield
    finally:
        ray.shutdown()
        shutil.rmtree(temp, ignore_errors=True)
        if old is None:
            os.environ.pop("PYTHONPATH", None)
        else:
            os.environ["PYTHONPATH"] = old


@pytest.fixture(scope="module")
def demo(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The demo recordings, 20 s long (the test's time goes to Ray, not to long recordings)."""
    from gesturedata.demo import write_demo

    out = tmp_path_factory.mktemp("demo20")
    write_demo(out, duration_s=20.0)
    return out


@pytest.fixture(scope="module")
def mediapipe(shared_data: Path) -> list[Path]:
    return sorted((shared_data / "keypoints" / "mediapipe_flesh").glob("*_body_world.csv"))[:3]


def _same(a: Path, b: Path) -> None:
    for name in FILES:
        assert (a / name).read_bytes() == (b / name).read_bytes(), name


def test_convert_on_ray_equals_local_byte_for_byte(ray_instance, demo, mediapipe, tmp_path):
    inputs = [*sorted(demo.iterdir()), *mediapipe[:2]]
    local = convert(inputs, tmp_path / "local", ConvertOptions(fps=30.0), jobs=2)
    # the CLI, as a user runs it (Ray already initialised here: the executor attaches to it)
    args = ["convert", "--executor", "ray", *map(str, inputs), "--fps", "30", "-o"]
    res = CliRunner().invoke(_group, [*args, str(tmp_path / "ray"), "--json"])
    assert res.exit_code == 0, res.output
    _same(tmp_path / "local", tmp_path / "ray")
    # four speakers, the commands folder's five MediaPipe users, two shared trials; skipped: the
    # demo manifest, the questionnaire and the robot (a robot recording among people's)
    # (and the speech sidecars beside the recordings, where the demo writes them)
    skipped = [p for p, _ in local.skipped if ".envelope." not in p]
    assert local.files == 11 and not local.failures and len(skipped) == 3
    assert json.loads(res.stdout)["executor"] == "ray"  # stdout: the JSON document only


def test_a_task_whose_worker_dies_is_retried_and_gives_the_same_dataset(
    ray_instance, mediapipe, tmp_path
):
    convert(mediapipe, tmp_path / "local", jobs=1)
    victim = mediapipe[1].name
    marker = tmp_path / "crashed"
    ex = WrappedExecutor(RayExecutor(), lambda fn: CrashOnce(fn, victim, str(marker)))
    summary = convert(mediapipe, tmp_path / "ray", executor=ex)
    assert marker.exists()  # the task's process did exit once, mid-run
    assert not summary.failures and summary.files == 3
    _same(tmp_path / "local", tmp_path / "ray")


def test_failing_files_are_listed_as_failed_like_local(ray_instance, mediapipe, tmp_path):
    broken = tmp_path / "broken.mcap"
    broken.write_bytes(b"\x89MCAP0\r\n" + bytes(range(256)) * 4)
    inputs = [mediapipe[0], broken, mediapipe[2]]
    local = convert(inputs, tmp_path / "local", jobs=2)
    on_ray = convert(inputs, tmp_path / "ray", executor=RayExecutor())
    assert on_ray.failures == local.failures and [p for p, _ in local.failures] == [str(broken)]
    _same(tmp_path / "local", tmp_path / "ray")
    # a file whose process dies in every attempt: reported, the others converted
    victim = mediapipe[1].name
    dying = WrappedExecutor(RayExecutor(max_retries=1), lambda fn: AlwaysCrash(fn, victim))
    summary = convert(mediapipe, tmp_path / "dying", executor=dying)
    crashed = [p for p, _ in summary.failures]
    assert crashed == [str(mediapipe[1])] and summary.files == 2
    assert all(WORKER_DIED in r and "2 attempts" in r for _, r in summary.failures)
    local_dying = WrappedExecutor(
        LocalExecutor(2, max_retries=1), lambda fn: AlwaysCrash(fn, victim)
    )
    same = convert(mediapipe, tmp_path / "dying_local", executor=local_dying)
    assert [p for p, _ in same.failures] == crashed
    _same(tmp_path / "dying", tmp_path / "dying_local")


def _bootstrap_mean(task: tuple[int, int]) -> float:
    """A pure function of (task, seed), as the evaluation's bootstrap draws are."""
    import numpy as np

    n, seed = task
    x = np.random.default_rng(12345).normal(size=n)
    return float(x[np.random.default_rng(seed).integers(0, n, n)].mean())


def test_an_executor_is_a_drop_in_map_function(ray_instance):
    tasks = [(500, seed) for seed in range(16)]
    expected = list(map(_bootstrap_mean, tasks))  # oracle: the built-in map, in this process
    assert RayExecutor()(_bootstrap_mean, tasks) == expected
    assert LocalExecutor(2)(_bootstrap_mean, tasks) == expected
    with pytest.raises(TypeError):  # a task's exception reaches the caller as map's would
        RayExecutor()(_bootstrap_mean, [(5, 1), (5, "x")])


def _numbers(doc: object, path: str = "") -> dict[str, float]:
    """Every number of a ``metrics.json`` document by its key path (the run's provenance and
    timings included: they must agree too, except wall times)."""
    out: dict[str, float] = {}
    if isinstance(doc, dict):
        for k, v in doc.items():
            out |= _numbers(v, f"{path}/{k}")
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            out |= _numbers(v, f"{path}/{i}")
    elif isinstance(doc, int | float) and not isinstance(doc, bool):
        out[path] = float(doc)
    return out


def test_evaluate_on_ray_gives_the_local_numbers(ray_instance, tmp_path):
    """`evaluate --executor ray` maps the per-system measures, the feature-space fits and the
    bootstrap draws as Ray tasks: every number of metrics.json equals the in-process run's."""
    sys.path.insert(0, str(ROOT / "tests" / "generators"))
    from generator_helpers import make_dataset

    human = make_dataset(tmp_path / "human", recordings=2, frames_per_recording=600)
    other = make_dataset(tmp_path / "other", recordings=2, frames_per_recording=600, first_seed=7)
    ref = make_dataset(tmp_path / "ref", recordings=2, frames_per_recording=600, first_seed=20)
    common = ["evaluate", "--reference", str(ref), "--real", str(human), "--system",
              f"other={other}", "--repeats", "2", "--bootstrap", "20", "--json", "-q"]  # fmt: skip
    docs = {}
    for ex in ("local", "ray"):
        out = tmp_path / f"{ex}.json"
        res = CliRunner().invoke(_group, [*common, "--executor", ex, "-o", str(out)])
        assert res.exit_code == 0, res.output
        docs[ex] = json.loads(out.read_text())
    local, on_ray = _numbers(docs["local"]), _numbers(docs["ray"])
    assert local.keys() == on_ray.keys() and len(local) > 50
    assert {k: v for k, v in on_ray.items() if v != local[k]} == {}
