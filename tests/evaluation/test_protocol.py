"""The evaluation protocol: split, one playback, matched sizes, leakage, uncertainty, bad input."""

from __future__ import annotations

import importlib
import sys
from concurrent.futures import ThreadPoolExecutor
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from plugin_copy import build_copy_plugin
from scipy import linalg

from gesturedata.dataset import read_dataset
from gesturedata.errors import GestureDataError, MetricsError
from gesturedata.evaluation import (
    Protocol,
    SplitSpec,
    continuous_system,
    cross_validated_document,
    evaluate_systems,
    load_reference_trajectories,
    make_folds,
    register_space,
    run_motion_task,
    split_dataset,
    system_from_dataset,
    write_part,
)
from gesturedata.evaluation.pairwise import holm
from gesturedata.evaluation.scoring import fd_of_features, frechet_batch
from gesturedata.evaluation.split import check_split
from gesturedata.generators.playback import play_units_smoothly
from gesturedata.metrics.feature_spaces import posterior_diagnostics
from gesturedata.report.config import ReportConfig
from gesturedata.report.stages import SHUFFLED, control_rows, train_and_generate
from gesturedata.robots import UNIT_JOINTS, get_robot

SPACES = ("kinematic", "posvel", "gmm_posterior")
PARAMS = {"gmm_posterior": {"n_components": 4}}


@pytest.fixture(scope="module")
def world(
    tmp_path_factory: pytest.TempPathFactory, human_path: Path, reference_path: Path
) -> dict[str, Any]:
    tmp = tmp_path_factory.mktemp("protocol")
    site = build_copy_plugin(tmp / "site")
    sys.path.insert(0, str(site))
    importlib.invalidate_caches()
    human = read_dataset(human_path)
    split = split_dataset(human, SplitSpec())
    train_path = write_part(split, "train", tmp / "train", unit_length=4, stride=4)
    n_train = split.train_units.n_units
    config = ReportConfig(
        source=None, recordings=(), fps=None, robot="pepper", rate_hz=25.0, unit_length=4,
        stride=4, robot_recording=None, reference="builtin", generators=("copy",),
        seconds=n_train * 4 / 25.0, seed=0,
    )  # fmt: skip
    gen = train_and_generate(config, "copy", train_path, tmp)
    assert gen.error is None, gen.error
    controls = control_rows(config, split, tmp)
    ref, _ = load_reference_trajectories(reference_path, rate_hz=25.0, joints=human.units.joints)
    systems = {
        "human": continuous_system("human", "train part", split.train, split.train_units),
        SHUFFLED: controls[SHUFFLED],
        "copy": system_from_dataset("copy", "plug-in", gen.dataset, transition="minjerk"),
        "random": controls["random"],
    }  # fmt: skip
    yield {"tmp": tmp, "split": split, "systems": systems, "ref": ref, "human": human}
    sys.path.remove(str(site))


def _protocol(**kw: Any) -> Protocol:
    base = {"spaces": SPACES, "space_params": PARAMS, "fits": 2, "n_boot": 60, "sanity": False}
    return Protocol(**(base | kw))


def test_split_by_time_is_contiguous_and_disjoint(world: dict[str, Any]) -> None:
    split = world["split"]
    assert split.method == "by-time"  # 2 speakers: auto picks by-time
    for name, test in split.test.items():
        train = split.train[name]
        # the test part is the last 30 % of each segment: every test time after every train time
        assert test.times.min() > train.times.max()
        assert test.n_frames == pytest.approx(0.3 * (test.n_frames + train.n_frames), abs=2)


def test_generator_trained_on_train_part_never_sees_test_units(world: dict[str, Any]) -> None:
    received = np.load(world["tmp"] / "models" / "copy" / "generator" / "units.npy")
    split = world["split"]
    train = {u.tobytes() for u in split.train_units.units}
    test = {u.tobytes() for u in split.test_units.units}
    got = [u.tobytes() for u in received]
    assert len(got) == split.train_units.n_units
    assert all(g in train for g in got)
    assert not any(g in test for g in got)


def test_copy_generator_gets_the_shuffled_rows_table1_exactly(world: dict[str, Any]) -> None:
    copy = run_motion_task(world["systems"]["copy"])
    shuffled = run_motion_task(world["systems"][SHUFFLED])
    for eff, vals in shuffled["effectors"].items():
        for key, v in vals.items():
            np.testing.assert_allclose(copy["effectors"][eff][key], v, rtol=0, atol=1e-9)
    for key, v in shuffled["head"].items():
        np.testing.assert_allclose(copy["head"][key], v, rtol=0, atol=1e-9)
    # back-to-back playback of shuffled units: boundaries far jerkier than the insides
    assert (
        shuffled["effectors"]["LHand"]["jerk_boundary"]
        > shuffled["effectors"]["LHand"]["jerk_within"]
    )


@pytest.mark.slow  # several seconds: the fuller target (make test-slow, CI)
def test_matched_sizes_memorisation_and_executor_independence(world: dict[str, Any]) -> None:
    res = evaluate_systems(world["split"], world["systems"], world["ref"], _protocol())
    n = res.protocol["matched_n"]
    smallest = min(e["n_items"] for s in res.systems.values() for e in s["fgd_spaces"].values())
    assert n <= smallest and n <= res.spaces["posvel"]["n_test_items"] // 2
    for name, s in res.systems.items():
        for space, e in s["fgd_spaces"].items():
            assert e["matched_n"] == n, (name, space)
            assert e["ci95"][0] <= e["ci95"][1]
        assert s["fgd"] == {**s["fgd_spaces"]["kinematic"], "space": "kinematic"}
    assert res.systems["copy"]["memorisation"]["flagged"]
    mem = res.systems["copy"]["memorisation"]
    # the copy's units are the train units: far closer to them than new motion of the train
    # speakers is to their earlier motion
    assert mem["copies"] > 0.9 and mem["ratio"] < 0.1
    assert not res.systems["random"]["memorisation"]["flagged"]
    # diversity: every system and the test part
    assert all(s["diversity"]["mean_pairwise_distance"] > 0 for s in res.systems.values())
    assert res.protocol["test_diversity"]["mean_pairwise_distance"] > 0
    assert {(r["a"], r["b"]) for r in res.pairwise} == {
        (a, b) for i, a in enumerate(res.systems) for b in list(res.systems)[i + 1 :]
    }
    # any executor's ordered map gives the same numbers (seeds are fixed per task). Threads of
    # one process share its BLAS thread limit, which the Gaussian-mixture fit sets while it
    # runs, and OpenBLAS sums in another order with another thread count: the last bits may
    # differ here (~1e-12 relative; compared to 1e-9). Separate processes (Ray, the local
    # pool) give identical numbers: see
    # tests/executors/test_ray.py::test_evaluate_on_ray_gives_the_local_numbers.
    with ThreadPoolExecutor(2) as pool:
        again = evaluate_systems(
            world["split"], world["systems"], world["ref"], _protocol(), map_fn=pool.map
        )
    _close(again.systems["copy"]["fgd_spaces"], res.systems["copy"]["fgd_spaces"])
    _close(again.pairwise, res.pairwise)
    # without the battery every space ranks, in the pooled document too
    doc = cross_validated_document(
        [(world["split"].description, res)], default_space="kinematic", alpha=0.05
    )
    assert doc["pairwise"] and set(doc["pairwise_spaces"]) == set(SPACES)


def _close(a: Any, b: Any) -> None:
    """``a == b`` with numbers compared to 1e-9 relative (nested dicts, lists, scalars)."""
    if isinstance(a, dict):
        assert isinstance(b, dict) and a.keys() == b.keys()
        for k in a:
            _close(a[k], b[k])
    elif isinstance(a, list | tuple):
        assert isinstance(b, list | tuple) and len(a) == len(b)
        for x, y in zip(a, b, strict=True):
            _close(x, y)
    elif isinstance(a, float) and not isinstance(a, bool):
        assert b == pytest.approx(a, rel=1e-9, abs=1e-12, nan_ok=True)
    else:
        assert a == b


def test_fgd_of_a_set_against_itself_is_zero_and_batch_matches_sqrtm() -> None:
    rng = np.random.default_rng(0)
    f = rng.normal(size=(300, 6)) @ rng.normal(size=(6, 6))
    assert fd_of_features(f, f) == pytest.approx(0.0, abs=1e-9)
    g = rng.normal(size=(200, 6)) * 2.0 + 1.0
    ma, sa, mb, sb = f.mean(0), np.cov(f, rowvar=False), g.mean(0), np.cov(g, rowvar=False)
    # independent oracle: the FID formula with scipy's matrix square root
    want = np.sum((ma - mb) ** 2) + np.trace(sa + sb - 2 * linalg.sqrtm(sa @ sb).real)
    got = frechet_batch(ma[None], sa[None], mb[None], sb[None])[0]
    assert got == pytest.approx(want, rel=1e-8)
    assert fd_of_features(f, g) == pytest.approx(want, rel=1e-8)


def test_minjerk_playback_respects_velocity_limits() -> None:
    robot = get_robot("pepper")
    lower, upper, vmax = robot.limits(UNIT_JOINTS)
    rng = np.random.default_rng(1)
    units = rng.uniform(lower, upper, size=(20, 4, 14))
    played = play_units_smoothly(units, rate_hz=15.0, joints=UNIT_JOINTS, robot="pepper")
    q = played.trajectory.q
    speed = np.abs(np.diff(q, axis=0)) * 15.0
    assert np.all(speed <= vmax * (1 + 1e-6))
    assert (played.unit_of_frame == -1).sum() > 0  # transitions were inserted
    # frames of units that needed no limiting are the units' own poses
    none = play_units_smoothly(units, rate_hz=15.0, joints=UNIT_JOINTS, robot="pepper",
                               transition="none")  # fmt: skip
    assert none.trajectory.n_frames == 80 and (none.unit_of_frame >= 0).all()
    with pytest.raises(GestureDataError, match="transition"):
        play_units_smoothly(units, rate_hz=15.0, joints=UNIT_JOINTS, robot="pepper",
                            transition="cubic")  # fmt: skip


def test_holm_matches_adjusted_p_values() -> None:
    rng = np.random.default_rng(3)
    for _ in range(50):
        p = rng.uniform(0, 0.1, size=6).tolist()
        order = np.argsort(p)
        adj = np.maximum.accumulate([(6 - i) * p[j] for i, j in enumerate(order)])
        want = np.empty(6, dtype=bool)
        want[order] = np.minimum(adj, 1) <= 0.05
        assert holm(p, 0.05) == want.tolist()


def test_posterior_diagnostics_of_one_hot_and_uniform() -> None:
    one_hot = np.eye(4)[[0, 1, 0, 1, 0]]
    d = posterior_diagnostics(one_hot)
    assert d["mean_max_posterior"] == 1.0 and d["components_used"] == 2
    assert d["mean_entropy"] == 0.0 and d["degenerate"] and d["warning"]
    soft = np.array([np.roll(r, k) for k, r in enumerate(np.tile([0.4, 0.2, 0.2, 0.2], (8, 1)))])
    u = posterior_diagnostics(soft)
    want = -(0.4 * np.log(0.4) + 3 * 0.2 * np.log(0.2))
    assert u["mean_entropy"] == pytest.approx(want) and u["components_used"] == 4
    assert u["mean_max_posterior"] == pytest.approx(0.4) and not u["degenerate"]


def test_bad_split_input(world: dict[str, Any]) -> None:
    from generator_helpers import make_dataset

    human, split = world["human"], world["split"]
    one = read_dataset(make_dataset(world["tmp"] / "one_speaker", recordings=1))
    with pytest.raises(MetricsError, match="at least 2 speakers"):
        split_dataset(one, SplitSpec(method="by-speaker"))
    with pytest.raises(MetricsError, match="not speakers"):
        split_dataset(human, SplitSpec(method="by-speaker", test_speakers=("nobody",)))
    leaky = replace(split, method="by-speaker")
    with pytest.raises(MetricsError, match="in both the train and the test part"):
        check_split(leaky)
    with pytest.raises(MetricsError, match=r"units in the train part .* at least 10000"):
        check_split(split, min_units=10_000)
    with pytest.raises(MetricsError, match="split fraction"):
        SplitSpec(fraction=1.5)
    # leave-one-speaker-out with 2 speakers: one by-time split, and it says why
    (fold,) = make_folds(human, SplitSpec(method="leave-one-speaker-out"))
    assert fold.method == "by-time"
    assert "needs at least 3" in fold.description["fallback"]
    assert "falls back to by-time" in fold.description["fallback"]
    # a fold too small: named, with its counts and what to change
    three = read_dataset(
        make_dataset(world["tmp"] / "three", recordings=3, frames_per_recording=60)
    )
    with pytest.raises(MetricsError, match=r"fold 1 of 3 \(test speaker speaker0\): .* units"):
        make_folds(three, SplitSpec(method="leave-one-speaker-out"))
    # who to hold out, said with auto: one by-speaker split; with leave-one-speaker-out: refused
    big = read_dataset(make_dataset(world["tmp"] / "three_big", recordings=3))
    (held,) = make_folds(big, SplitSpec(test_speakers=("speaker1",)))
    assert held.method == "by-speaker" and held.description["test_speakers"] == ["speaker1"]
    assert len(make_folds(big, SplitSpec())) == 3
    with pytest.raises(MetricsError, match="holds out every speaker in turn"):
        make_folds(big, SplitSpec(method="leave-one-speaker-out", test_speakers=("speaker1",)))


def test_failing_plugin_space_is_reported_not_fatal(world: dict[str, Any]) -> None:
    class NaNSpace:
        window = None

        def describe(self) -> dict[str, Any]:
            return {"kind": "nan"}

        def fit(self, reference: Any, rng: Any) -> Any:
            return self

        def transform(self, x: Any) -> Any:
            return np.full((x.shape[0], 3), np.nan)

    register_space("nan_space", lambda **_: NaNSpace())
    res = evaluate_systems(
        world["split"], world["systems"], world["ref"],
        _protocol(spaces=("kinematic", "nan_space"), fits=1),
    )  # fmt: skip
    assert res.spaces["nan_space"]["status"] == "failed"
    assert "NaN" in res.spaces["nan_space"]["error"]
    assert res.spaces["kinematic"]["status"] == "ok"
    with pytest.raises(MetricsError, match="default feature space"):
        only_nan = _protocol(spaces=("nan_space",), default_space="nan_space", fits=1)
        evaluate_systems(world["split"], world["systems"], world["ref"], only_nan)
    from gesturedata.evaluation import make_space

    with pytest.raises(MetricsError, match="unknown"):
        make_space("no_such_space", rate_hz=25.0, unit_length=4)


def test_entry_point_space_is_found(world: dict[str, Any]) -> None:
    from gesturedata.evaluation import available_spaces, make_space

    assert "posvel_plugin" in available_spaces()
    recipe = make_space("posvel_plugin", rate_hz=25.0, unit_length=4)
    assert recipe.window == 12


def test_seed_streams_are_the_protocols_seed_and_its_old_offsets() -> None:
    # the named streams replace `seed + k`: the same integers, so the same numbers
    from gesturedata.evaluation.space_runs import SeedStreams

    s = Protocol(seed=11).seeds
    assert s == SeedStreams(fits=11, bootstrap=12, matched=15, sanity=16)
