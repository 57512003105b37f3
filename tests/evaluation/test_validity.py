"""Is the evaluation valid? The null rejection rate of the block bootstrap, honest p values, the
battery against useless spaces in every fold of the demo, the shuffled control, the memorisation
flag on new motion of seen speakers, rate invariance, and the statistics against scipy.

Oracles: a simulation of the null (two stretches of one stationary process cannot differ), scipy
(``kendalltau``, Student's t), hand-built bootstrap arrays, copies and noisy copies of the train
part, and the same recordings decimated from 30 to 15 Hz.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from scipy import stats

from gesturedata.dataset import (
    ConvertOptions,
    DatasetRecording,
    convert,
    read_dataset,
    write_dataset,
)
from gesturedata.evaluation import (
    Protocol,
    SplitSpec,
    continuous_system,
    cross_validated_document,
    evaluate_systems,
    kendall_tau_b,
    load_reference_trajectories,
    make_folds,
    register_space,
    run_motion_task,
    split_dataset,
    write_units_dataset,
)
from gesturedata.evaluation.folds import t_interval
from gesturedata.evaluation.pairwise import (
    holdout_units,
    memorisation,
    nearest_distances,
    pairwise_table,
)
from gesturedata.evaluation.scoring import SpaceTask, run_space_task, time_blocks
from gesturedata.report.config import ReportConfig
from gesturedata.report.stages import SHUFFLED, control_rows
from gesturedata.types import JointTrajectory

SPEAKERS = ("speaker_a.mcap", "speaker_b.bag", "speaker_c_openpose", "speaker_d_openpose")


# --- toy one-number spaces (plug-ins): each 0.8 s window becomes ONE number -------------------


class _OneNumber:
    """A window of ``window`` frames → log RMS of its velocity or acceleration (one number)."""

    deterministic = True

    def __init__(self, order: int, rate_hz: float) -> None:
        self.order, self.rate_hz = order, rate_hz
        self.window = max(3, round(0.8 * rate_hz))

    def describe(self) -> dict[str, Any]:
        return {"kind": f"toy log RMS derivative {self.order}", "window": self.window}

    def fit(self, reference: np.ndarray, rng: np.random.Generator) -> _OneNumber:
        return self

    def transform(self, x: np.ndarray) -> np.ndarray:
        w = x.reshape(x.shape[0], self.window, -1)
        d = np.diff(w, n=self.order, axis=1) * self.rate_hz**self.order
        return np.log(np.sqrt((d**2).mean(axis=(1, 2))) + 1e-3)[:, None]


register_space("toy_log_rms_vel", lambda *, rate_hz, unit_length, **_: _OneNumber(1, rate_hz))
register_space("toy_log_rms_acc", lambda *, rate_hz, unit_length, **_: _OneNumber(2, rate_hz))
TOYS = ("toy_log_rms_vel", "toy_log_rms_acc")


# --- the demo, four speakers through three capture pipelines, at 30 Hz and decimated to 15 Hz --


@pytest.fixture(scope="module")
def demo_rates(demo_recordings: Path, tmp_path_factory: pytest.TempPathFactory) -> dict[int, Any]:
    tmp = tmp_path_factory.mktemp("validity")
    hi = convert(
        [demo_recordings / n for n in SPEAKERS], tmp / "hz30",
        ConvertOptions(fps=30.0, rate_hz=30.0, unit_length=8, stride=8),
    )  # fmt: skip
    assert not hi.failures
    ds30 = read_dataset(tmp / "hz30")
    speakers = {r["name"]: r["speaker"] for r in ds30.manifest["sources"]}
    recs = []
    for name, t in ds30.trajectories().items():
        recs.append(
            DatasetRecording(
                name=name,
                speaker=speakers[name],
                trajectory=JointTrajectory(
                    times=t.times[::2], q=t.q[::2], joints=t.joints, robot=t.robot,
                    segments=t.segment_ids()[::2], clipped=t.clipped[::2],
                    provenance=t.provenance,
                ),
            )
        )  # fmt: skip
    write_dataset(tmp / "hz15", recs, unit_length=4, stride=4, params={"rate_hz": 15.0})
    return {30: ds30, 15: read_dataset(tmp / "hz15")}


def _battery_per_fold(ds: Any, spaces: tuple[str, ...]) -> list[tuple[dict[str, Any], Any]]:
    rate = float(ds.units.rate_hz)
    ref, _ = load_reference_trajectories("builtin", rate_hz=rate, joints=ds.units.joints, seed=0)
    out = []
    for fold in make_folds(ds, SplitSpec(method="leave-one-speaker-out")):
        systems = {"human": continuous_system("human", "train part", fold.train, fold.train_units)}
        protocol = Protocol(spaces=spaces, default_space=spaces[0], fits=1, n_boot=200)
        out.append((fold.description, evaluate_systems(fold, systems, ref, protocol)))
    return out


@pytest.fixture(scope="module")
def battery15(demo_rates: dict[int, Any]) -> list[tuple[dict[str, Any], Any]]:
    return _battery_per_fold(demo_rates[15], ("kinematic", "posvel", *TOYS))


@pytest.mark.slow
def test_every_speaker_is_held_out_once_and_no_pipeline_is_confounded(battery15: Any) -> None:
    held = [d["test_speakers"] for d, _ in battery15]
    assert sorted(h[0] for h in held) == sorted(Path(n).stem for n in SPEAKERS)
    assert all(len(h) == 1 for h in held)
    # every test speaker shares its capture pipeline (mcap/bag depth-lifted, OpenPose 2-D) with
    # a train speaker of its fold
    pipeline = {"speaker_a": "depth", "speaker_b": "depth", "speaker_c_openpose": "openpose",
                "speaker_d_openpose": "openpose"}  # fmt: skip
    for desc, _ in battery15:
        mine = pipeline[desc["test_speakers"][0]]
        assert any(pipeline[s] == mine for s in desc["train_speakers"]), desc


@pytest.mark.slow
def test_toy_one_number_spaces_fail_the_battery_in_every_fold(battery15: Any) -> None:
    for desc, res in battery15:
        for toy in TOYS:
            s = res.sanity[toy]
            assert not s["passed"], (desc["test_speakers"], toy)
            assert s["failed"], (desc["test_speakers"], toy)
            # a failing space never ranks
            assert toy not in res.pairwise_spaces


@pytest.mark.slow
def test_default_space_ranks_people_above_a_statue_in_every_fold(battery15: Any) -> None:
    # the first finding: in posvel a frozen pose and the mean pose score closer to the
    # test speaker than real motion of other people. In the default space they are far worse
    # than people in every fold, as are a sine wave and uniform random values
    posvel_statue_wins = 0
    for desc, res in battery15:
        k = res.sanity["kinematic"]
        for deg in ("frozen_first_pose", "mean_pose", "sine", "uniform_random"):
            assert k["worse_than_human_train"][deg], (desc["test_speakers"], deg, k)
        # still motion is far: a log scale puts zero motion many steps from any person
        for deg in ("frozen_first_pose", "mean_pose"):
            assert k[deg] > 5.0 * k["human_train"], (desc["test_speakers"], deg)
        assert k["monotonic_in_noise"]
        worse = res.sanity["posvel"]["worse_than_human_train"]
        posvel_statue_wins += not all(worse[d] for d in ("frozen_first_pose", "mean_pose", "sine"))
    # posvel is still the space the issue describes: somewhere a frozen pose, the mean pose or a
    # sine wave scores closer to the test speaker than other people (with the depth-camera
    # speakers mended, the frozen pose and the sine in the OpenPose folds)
    assert posvel_statue_wins >= 1


@pytest.mark.slow
def test_per_fold_entries_and_pooled_document(battery15: Any) -> None:
    doc = cross_validated_document(battery15, default_space="kinematic", alpha=0.05)
    assert doc["protocol"]["n_folds"] == 4 == len(doc["folds"])
    for fold, (desc, res) in zip(doc["folds"], battery15, strict=True):
        assert fold["test_speakers"] == desc["test_speakers"]
        assert set(fold["systems"]["human"]["fgd"]) == {"kinematic", "posvel", *TOYS}
        assert fold["systems"]["human"]["fgd"]["kinematic"] == pytest.approx(
            res.systems["human"]["fgd_spaces"]["kinematic"]["mean"]
        )
        assert set(fold["sanity"]) == {"kinematic", "posvel", *TOYS}
    human = doc["systems"]["human"]["fgd"]
    values = [f["systems"]["human"]["fgd"]["kinematic"] for f in doc["folds"]]
    assert human["mean"] == pytest.approx(np.mean(values))
    ci = stats.t.interval(0.95, len(values) - 1, loc=np.mean(values), scale=stats.sem(values))
    np.testing.assert_allclose(human["ci95"], ci, rtol=1e-12)
    # the pooled battery fails a space that fails in any fold, naming the fold
    for toy in TOYS:
        assert not doc["sanity"][toy]["passed"]
        assert any(d["test_speakers"][0] in r for d, _ in battery15
                   for r in doc["sanity"][toy]["failed"])  # fmt: skip


@pytest.mark.slow
def test_battery_ratios_do_not_depend_on_the_frame_rate(demo_rates: dict[int, Any]) -> None:
    # the same recordings at 30 Hz and decimated to 15 Hz: the kinematic space's battery, as
    # multiples of its noise floor, agrees within 20 % (posvel's 0.01 rad noise went from 2x to
    # 32x the floor)
    by_rate = {r: _battery_per_fold(demo_rates[r], ("kinematic",)) for r in (15, 30)}
    for (d15, r15), (d30, r30) in zip(by_rate[15], by_rate[30], strict=True):
        assert d15["test_speakers"] == d30["test_speakers"]
        s15, s30 = r15.sanity["kinematic"], r30.sanity["kinematic"]
        for deg in ("noise_0.01", "noise_0.05", "lr_swapped", "shuffled_poses", "human_train"):
            a, b = s15[deg] / s15["noise_floor"], s30[deg] / s30["noise_floor"]
            assert a == pytest.approx(b, rel=0.2), (d15["test_speakers"], deg, a, b)


# --- the block bootstrap under the null ---------------------------------------------------------


def _ar1(rng: np.random.Generator, n: int, d: int, phi: float) -> np.ndarray:
    """A stationary AR(1) process (n, d): neighbouring items strongly dependent, as overlapping
    windows of one person's talk are (with ``phi`` 0.9 and items every 0.27 s, as windows are
    at 15 Hz, the correlation time is 2.5 s, shorter than the protocol's 6-s blocks)."""
    x = np.empty((n, d))
    x[0] = rng.standard_normal(d)
    e = rng.standard_normal((n, d)) * np.sqrt(1.0 - phi**2)
    for i in range(1, n):
        x[i] = phi * x[i - 1] + e[i]
    return x


class _Identity:
    """Items are already features (the null simulation scores them as they are)."""

    deterministic = True

    def describe(self) -> dict[str, Any]:
        return {"kind": "identity"}

    def fit(self, reference: np.ndarray, rng: np.random.Generator) -> _Identity:
        return self

    def transform(self, x: np.ndarray) -> np.ndarray:
        return x


def _null_rejections(block: int, reps: int, seed: int) -> float:
    """Fraction of repetitions in which the library's pairwise table declares two stretches of
    one process different from a third stretch (the test part): the null holds by construction."""
    rng = np.random.default_rng(seed)
    n, d, b = 240, 2, 200
    rejected = 0
    for r in range(reps):
        x = _ar1(rng, 3 * n, d, phi=0.9)
        test, sa, sb = x[:n], x[n : 2 * n], x[2 * n :]
        blocks = time_blocks(n, block)
        task = SpaceTask(
            space_name="identity", recipe=_Identity(), fit_index=0, fit_seed=0,
            reference=test, test=test, train=test, systems={"a": sa, "b": sb},
            test_blocks=blocks, system_blocks={"a": blocks, "b": blocks}, n_boot=b,
            boot_seed=r, battery=False, item_shape=(1, d), lower=np.full(d, -9.0),
            upper=np.full(d, 9.0), sanity_seed=0,
        )  # fmt: skip
        out = run_space_task(task)
        assert out.error is None, out.error
        (row,) = pairwise_table(out.boot, out.point, alpha=0.05)
        rejected += row["distinguishable"]
    return rejected / reps


@pytest.mark.slow  # several seconds: the fuller target (make test-slow, CI)
def test_block_bootstrap_keeps_its_level_under_the_null() -> None:
    # stretches of 24 dependent items (6.4 s of windows) resampled whole: at most 7 % rejections
    # at alpha = 0.05 (0.04 measured)
    assert _null_rejections(block=24, reps=200, seed=1) <= 0.07
    # the item-wise bootstrap (blocks of one item) on the same data calls noise a difference
    assert _null_rejections(block=1, reps=60, seed=1) > 0.25


def test_bootstrap_p_is_k_plus_one_over_b_plus_one() -> None:
    b = 199
    boot = {"x": np.linspace(1.0, 2.0, b), "y": np.zeros(b)}
    (row,) = pairwise_table(boot, {"x": 1.5, "y": 0.0})
    # every draw says x > y: k = 0, the two-sided p is 2 (0 + 1) / (B + 1), never 0
    assert row["p_bootstrap"] == pytest.approx(2.0 / (b + 1))
    # 9 draws at or below 0 of 199: p = 2 (9 + 1) / 200
    d = np.concatenate([np.full(9, -1.0), np.full(190, 1.0)])
    d = d - d.mean() + 0.5
    (row,) = pairwise_table({"x": d, "y": np.zeros(b)}, {"x": 0.5, "y": 0.0})
    assert row["p_bootstrap"] == pytest.approx(2.0 * (np.sum(d <= 0) + 1) / (b + 1))


def test_kendall_tau_b_and_t_interval_match_scipy() -> None:
    rng = np.random.default_rng(3)
    for _ in range(50):
        n = int(rng.integers(3, 9))
        x = rng.integers(0, 4, n).astype(float)  # ties on purpose
        y = rng.integers(0, 4, n).astype(float)
        ref = stats.kendalltau(x, y).statistic
        got = kendall_tau_b(x, y)
        if np.isnan(ref):
            assert np.isnan(got)
        else:
            assert got == pytest.approx(ref, abs=1e-12)
    v = rng.normal(size=5)
    ci = stats.t.interval(0.95, 4, loc=v.mean(), scale=stats.sem(v))
    np.testing.assert_allclose(t_interval(v), ci, rtol=1e-12)


# --- the shuffled control and the memorisation flag ---------------------------------------------


@pytest.mark.slow
def test_shuffled_control_has_the_humans_within_unit_jerk(
    demo_rates: dict[int, Any], tmp_path: Path
) -> None:
    ds = demo_rates[15]
    split = split_dataset(ds, SplitSpec(method="by-speaker", test_speakers=("speaker_a",)))
    config = ReportConfig(
        source=None, recordings=(), fps=None, robot="pepper", rate_hz=15.0, unit_length=4,
        stride=4, robot_recording=None, reference="builtin", generators=(), seconds=60.0, seed=0,
    )  # fmt: skip
    shuffled = run_motion_task(control_rows(config, split, tmp_path)[SHUFFLED])
    human = run_motion_task(continuous_system("human", "train", split.train, split.train_units))
    for eff, vals in human["effectors"].items():
        assert shuffled["effectors"][eff]["jerk_within"] == pytest.approx(
            vals["jerk_within"], rel=0.01
        ), eff


@pytest.mark.slow
def test_memorisation_spares_new_motion_of_seen_speakers_and_flags_copies(
    demo_rates: dict[int, Any],
) -> None:
    ds = demo_rates[15]
    # by time: the test part is the last 30 % of every recording, new motion of the speakers the
    # train part holds; calibrated on a time-blocked hold-out inside the train part
    split = split_dataset(ds, SplitSpec(method="by-time"))
    train = split.train_units.flat().astype(np.float64)
    early, late = holdout_units(split, 4)
    calibration = nearest_distances(late, early)
    new = memorisation(split.test_units.flat().astype(np.float64), train, calibration)
    assert not new["flagged"], new
    rng = np.random.default_rng(0)
    copy = train[rng.permutation(train.shape[0])[:400]]
    assert memorisation(copy, train, calibration)["flagged"]
    noisy = copy + rng.normal(0.0, 0.01, copy.shape)
    assert memorisation(noisy, train, calibration)["flagged"]
    # other people are not copies either
    other = split_dataset(ds, SplitSpec(method="by-speaker", test_speakers=("speaker_c_openpose",)))
    early_o, late_o = holdout_units(other, 4)
    people = memorisation(
        other.test_units.flat().astype(np.float64),
        other.train_units.flat().astype(np.float64),
        nearest_distances(late_o, early_o),
    )
    assert not people["flagged"], people


# --- the CLI: evaluate --split leave-one-speaker-out --------------------------------------------


@pytest.mark.slow
def test_evaluate_cli_runs_one_fold_per_speaker(
    demo_rates: dict[int, Any], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import json

    from gesturedata.cli import main

    ds = demo_rates[15]
    parts = tmp_path / "parts" / "{test_speaker}"
    played = write_units_dataset(
        tmp_path / "played", ds.units.units[:400], name="played", rate_hz=15.0,
        joints=tuple(ds.units.joints), robot="pepper", params={"control": "test"},
    )  # fmt: skip
    out = tmp_path / "metrics.json"
    args = [
        "evaluate", "--reference", "builtin", "--real", str(ds.path), "--split",
        "leave-one-speaker-out", "--write-train-part", str(parts),
        # each fold's "system" is that fold's own train part, read back by its {test_speaker}
        # path: a copy of the train speakers, which the memorisation check must flag
        "--system", f"copy={parts}", "--space", "kinematic", "--repeats", "1", "-o", str(out),
        "-q", "--system", f"played={played}",
    ]  # fmt: skip
    try:
        main(args)
    except SystemExit as stop:
        assert not stop.code, capsys.readouterr().err
    printed, err = capsys.readouterr()
    # one generated dataset for every fold: said, since its generator may have seen each speaker
    assert "warning: system 'played' is one generated dataset" in err
    assert "'copy'" not in err
    doc = json.loads(out.read_text())
    assert doc["protocol"]["n_folds"] == 4 and "4 folds" in printed
    held = sorted(f["test_speakers"][0] for f in doc["folds"])
    assert held == sorted(p.name for p in (tmp_path / "parts").iterdir())
    for fold in doc["folds"]:
        copy, human = fold["systems"]["copy"]["fgd"], fold["systems"]["human"]["fgd"]
        assert copy["kinematic"] == pytest.approx(human["kinematic"], rel=0.05)
    assert doc["systems"]["copy"]["memorisation"]["flagged"]
    assert doc["systems"]["copy"]["fgd"]["n_folds"] == 4
    # without {test_speaker}, four train parts cannot be written to one folder
    with pytest.raises(SystemExit) as stop:
        main([*args[:7], "--write-train-part", str(tmp_path / "one"), "--system",
              f"copy={parts}", "-o", str(tmp_path / "m2.json"), "-q"])  # fmt: skip
    assert stop.value.code == 2 and "{test_speaker}" in capsys.readouterr().err
