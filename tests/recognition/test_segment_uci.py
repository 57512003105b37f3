"""Segmentation against labels made by someone else: the UCI Gesture Phase Segmentation recording
a1, labelled frame by frame by the dataset's authors (Rest, Preparation, Stroke, Hold, Retraction).

A gesture unit is a maximal run of non-Rest frames. Scores, computed here independently of the
package: gesture-unit F1 with one-to-one matching of a detection to a labelled unit when their
intersection over union is at least 0.5 (greedy, best IoU first); frame accuracy over the labelled
frames (a frame is "in a gesture" when a detection covers its time); median start / end error of
the matched pairs. The defaults were chosen on the first 60 % of a1 in time (before 39.3 s, five
units); the last 40 % (four units) is held out. The baseline is a plain threshold on the smoothed
fastest-wrist speed, its threshold and rest time tuned here on the same part.
"""

from __future__ import annotations

import csv
import json
import warnings
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from gesturedata import layouts
from gesturedata.cli import _group as main
from gesturedata.ingest import read
from gesturedata.recognition.motion import motion_intervals
from gesturedata.recognition.recording import segment_recording
from gesturedata.recognition.segment import DEFAULT_KEYPOINT_PARAMS
from gesturedata.types import Recording

pytestmark = pytest.mark.filterwarnings("ignore::gesturedata.errors.GestureDataWarning")

SPLIT_S = 43.6  # between the 5th and 6th labelled unit: tuned before, held out after
Interval = tuple[float, float]


@pytest.fixture(scope="module")
def a1(shared_data: Path) -> tuple[Recording, np.ndarray, np.ndarray]:
    folder = shared_data / "labelled" / "uci_gesture_phase"
    if not (folder / "a1.mcap").is_file():
        pytest.skip(f"no UCI recording at {folder}")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        rec = read(folder / "a1.mcap")
    with (folder / "a1_phases.csv").open(newline="") as f:
        rows = list(csv.DictReader(f))
    t = np.array([float(r["time_s"]) for r in rows])
    phase = np.array([r["phase"] for r in rows])
    return rec, t, phase


def _units(t: np.ndarray, moving: np.ndarray) -> list[Interval]:
    """Maximal runs of True as [first time, next frame's time)."""
    out = []
    edges = np.flatnonzero(np.diff(np.concatenate([[0], moving.astype(int), [0]])))
    step = float(np.median(np.diff(t)))
    for a, b in zip(edges[::2], edges[1::2], strict=True):
        out.append((float(t[a]), float(t[b]) if b < t.size else float(t[-1]) + step))
    return out


def _iou(x: Interval, y: Interval) -> float:
    inter = max(0.0, min(x[1], y[1]) - max(x[0], y[0]))
    return inter / (max(x[1], y[1]) - min(x[0], y[0]))


def _scores(
    truth: list[Interval],
    found: list[Interval],
    t: np.ndarray,
    moving: np.ndarray,
    lo: float,
    hi: float,
) -> dict[str, float]:
    det = np.zeros(t.size, bool)
    for a, b in found:
        det |= (t >= a) & (t < b)
    truth = [u for u in truth if lo <= u[0] < hi]
    found = [g for g in found if lo <= g[0] < hi]
    pairs = sorted(
        ((_iou(u, g), i, j) for i, u in enumerate(truth) for j, g in enumerate(found)), reverse=True
    )
    used_t: set[int] = set()
    used_f: set[int] = set()
    matched = []
    for v, i, j in pairs:
        if v >= 0.5 and i not in used_t and j not in used_f:
            used_t.add(i)
            used_f.add(j)
            matched.append((truth[i], found[j]))
    p = len(matched) / len(found) if found else 0.0
    r = len(matched) / len(truth)
    sel = (t >= lo) & (t < hi)
    return {
        "f1": 0.0 if p + r == 0 else 2 * p * r / (p + r),
        "frame_accuracy": float((det == moving)[sel].mean()),
        "start_error_s": float(np.median([abs(u[0] - g[0]) for u, g in matched]))
        if matched
        else np.inf,
        "end_error_s": float(np.median([abs(u[1] - g[1]) for u, g in matched]))
        if matched
        else np.inf,
    }


def _baseline_speed(rec: Recording) -> tuple[np.ndarray, np.ndarray]:
    """Fastest wrist speed (m/s) of the normalised wrists, np.gradient, 0.1 s moving average."""
    from gesturedata.normalize import NormalizeParams, normalize

    seq = normalize(rec, NormalizeParams(core=("LWrist", "RWrist")), rate_hz=30.0)
    idx = [layouts.index(seq.layout, n) for n in ("LWrist", "RWrist")]
    v = np.linalg.norm(np.gradient(seq.points[:, idx].astype(float), seq.times, axis=0), axis=2)
    s = np.nan_to_num(np.nanmax(v, axis=1))
    return seq.times, np.convolve(s, np.ones(3) / 3, mode="same")


def _threshold_units(
    times: np.ndarray, s: np.ndarray, thr: float, min_rest: float
) -> list[Interval]:
    """Plain threshold: frames above ``thr``, joined across still times under ``min_rest``,
    units under 0.5 s dropped."""
    out: list[list[float]] = []
    for a, b in _units(times, s > thr):
        if out and a - out[-1][1] < min_rest:
            out[-1][1] = b
        else:
            out.append([a, b])
    return [(a, b) for a, b in out if b - a >= 0.5]


def _ours(rec: Recording) -> list[Interval]:
    return [(g.start_s, g.stop_s) for g in segment_recording(rec).segments]


def _tuned_baseline(
    rec: Recording, truth: list[Interval], t: np.ndarray, moving: np.ndarray, lo: float, hi: float
) -> tuple[float, float]:
    times, s = _baseline_speed(rec)
    best = max(
        ((sc["f1"], sc["frame_accuracy"]), thr, rest)
        for thr in np.arange(0.1, 1.21, 0.025)
        for rest in (0.2, 0.3, 0.5, 0.75, 1.0, 1.5)
        for sc in [_scores(truth, _threshold_units(times, s, thr, rest), t, moving, lo, hi)]
    )
    return best[1], best[2]


def test_defaults_on_the_held_out_part_beat_the_tuned_threshold(
    a1: tuple[Recording, np.ndarray, np.ndarray],
) -> None:
    rec, t, phase = a1
    moving = phase != "Rest"
    truth = _units(t, moving)
    assert len(truth) == 9
    found = _ours(rec)
    train = _scores(truth, found, t, moving, 0.0, SPLIT_S)
    held = _scores(truth, found, t, moving, SPLIT_S, np.inf)
    whole = _scores(truth, found, t, moving, 0.0, np.inf)
    print({"train": train, "held_out": held, "whole": whole})
    # measured: held out F1 1.00 (4 of 4), frame accuracy 0.967; whole a1 F1 1.00, accuracy 0.928,
    # median start error 0.07 s, end 0.21 s (the previous defaults: F1 0.40, accuracy 0.845);
    # the baseline tuned on the first part: held out F1 0.75, accuracy 0.853; tuned on all of a1:
    # F1 0.89, accuracy 0.894, start error 0.31 s
    assert held["f1"] >= 0.85 and held["frame_accuracy"] >= 0.93
    assert whole["f1"] >= 0.9 and whole["frame_accuracy"] >= 0.9
    assert whole["start_error_s"] <= 0.15 and whole["end_error_s"] <= 0.35
    thr, rest = _tuned_baseline(rec, truth, t, moving, 0.0, SPLIT_S)
    times, s = _baseline_speed(rec)
    base_held = _scores(truth, _threshold_units(times, s, thr, rest), t, moving, SPLIT_S, np.inf)
    print("baseline tuned on the first part:", thr, rest, base_held)
    assert held["f1"] >= base_held["f1"] + 0.15
    assert held["frame_accuracy"] >= base_held["frame_accuracy"] + 0.05
    # even tuned on the whole of a1 (its best case), the plain threshold does worse
    thr_all, rest_all = _tuned_baseline(rec, truth, t, moving, 0.0, np.inf)
    base_all = _scores(truth, _threshold_units(times, s, thr_all, rest_all), t, moving, 0.0, np.inf)
    print("baseline tuned on all of a1:", thr_all, rest_all, base_all)
    assert whole["f1"] > base_all["f1"] and whole["frame_accuracy"] > base_all["frame_accuracy"]


def test_phases_frame_accuracy_on_a1(a1: tuple[Recording, np.ndarray, np.ndarray]) -> None:
    rec, t, phase = a1
    res = segment_recording(rec, phases=True)
    pt, pl = res.extra["phase_times"], res.extra["phase_labels"]
    pred = pl[np.clip(np.searchsorted(pt, t, side="right") - 1, 0, pt.size - 1)]
    recall = {p: float((pred[phase == p] == p).mean()) for p in np.unique(phase)}
    held = t >= SPLIT_S
    acc, acc_held = float((pred == phase).mean()), float((pred == phase)[held].mean())
    print("phase accuracy", acc, "held out", acc_held, recall)
    # measured: 0.81 overall, 0.82 held out; Rest 0.93, Preparation 0.58, Stroke 0.88,
    # Hold 0.46, Retraction 0.39 (a constant "Stroke" or "Rest" would get 0.33 / 0.40)
    assert acc >= 0.78 and acc_held >= 0.78
    floors = {"Rest": 0.9, "Preparation": 0.5, "Stroke": 0.8, "Hold": 0.4, "Retraction": 0.33}
    for p, floor in floors.items():
        assert recall[p] >= floor, (p, recall[p])


def test_json_gives_confidence_and_phases(shared_data: Path) -> None:
    path = shared_data / "labelled" / "uci_gesture_phase" / "a1.mcap"
    if not path.is_file():
        pytest.skip(f"no UCI recording at {path}")
    r = CliRunner().invoke(main, ["recognize", "segment", str(path), "--json", "--phases"])
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)
    enter = doc["levels_m_s"]["enter"]
    for s in doc["segments"]:
        assert s["confidence"] == pytest.approx(1 - enter / s["peak_speed"])
        assert s["above_rest"] >= DEFAULT_KEYPOINT_PARAMS.enter
    names = {run["phase"] for run in doc["phases"]}
    assert names == {"Rest", "Preparation", "Stroke", "Hold", "Retraction"}
    starts = [run["start_s"] for run in doc["phases"]]
    assert starts == sorted(starts) and starts[0] == 0.0


def test_a_hold_away_from_rest_stays_inside_the_unit_a_pause_at_rest_splits() -> None:
    """A hand goes out, stays still 0.8 s, comes back: one unit when it stays out (a hold), two
    when the still time is back at the rest pose."""
    rate = 30.0
    t = np.arange(0, 12, 1 / rate)

    rng = np.random.default_rng(0)
    noise = rng.normal(0, 0.001, t.size)
    # out at 2-3 s, held out until 3.8 s, back by 4.8 s
    ramp_out = np.clip((t - 2) / 1.0, 0, 1)
    ramp_back = np.clip((t - 3.8) / 1.0, 0, 1)
    held = 0.4 * (np.sin(np.pi / 2 * ramp_out) ** 2 - np.sin(np.pi / 2 * ramp_back) ** 2) + noise
    # out and back by 3 s, still at rest until 3.8 s, out and back again by 4.8 s
    paused = (
        0.4 * np.abs(np.sin(np.pi * np.clip((t - 2.0), 0, 1)))
        + 0.4 * np.abs(np.sin(np.pi * np.clip((t - 3.8), 0, 1)))
        + noise
    )
    for x, n in ((held, 1), (paused, 2)):
        pos = np.stack([x, np.zeros_like(x), np.zeros_like(x)], axis=1)[:, None, :]
        speed = np.abs(np.gradient(x, t))
        found, _ = motion_intervals(t, speed, DEFAULT_KEYPOINT_PARAMS, positions=pos)
        assert len(found) == n, (n, found)
