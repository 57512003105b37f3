"""``gesturedata recognize segment`` on real recordings against hand-made labels.

The labels (``labels/*.csv``, made as ``labels/README.md`` says) are gesture units: from leaving
rest to being back at rest, holds included. Scores: frame accuracy on a 100 Hz grid over the
recording, and gesture-unit F1 where a detection hits a labelled unit when their overlap is at
least half of both. The baseline is a fixed threshold on the fastest wrist's speed, written out
here: the project's previous keypoint defaults (0.15 m/s, 1.5 s rest) and the issue's tuned
fixed values (0.5 m/s, 1.0 s rest).
"""

from __future__ import annotations

import csv
import json
import subprocess
import sys
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from gesturedata import layouts
from gesturedata.cli import _group as main
from gesturedata.errors import NormalizeError, RecognitionError
from gesturedata.recognition.recording import segment_recording
from gesturedata.types import Recording

pytestmark = pytest.mark.filterwarnings("ignore::gesturedata.errors.GestureDataWarning")

LABELS = Path(__file__).parent / "labels"
Interval = tuple[float, float]


def _labels(name: str) -> dict[str, list[Interval]]:
    out: dict[str, list[Interval]] = {}
    with (LABELS / name).open(newline="") as f:
        for r in csv.DictReader(f):
            out.setdefault(r["recording"], []).append((float(r["start_s"]), float(r["stop_s"])))
    return out


def _frame_accuracy(truth: list[Interval], found: list[Interval], duration: float) -> float:
    grid = np.arange(0.0, duration, 0.01)
    t = np.zeros(grid.size, bool)
    d = np.zeros(grid.size, bool)
    for a, b in truth:
        t |= (grid >= a) & (grid < b)
    for a, b in found:
        d |= (grid >= a) & (grid < b)
    return float((t == d).mean())


def _hit(x: Interval, y: Interval) -> bool:
    ov = min(x[1], y[1]) - max(x[0], y[0])
    return ov >= 0.5 * (x[1] - x[0]) and ov >= 0.5 * (y[1] - y[0])


def _scores(
    truth: dict[str, list[Interval]], found: dict[str, list[Interval]], dur: dict[str, float]
) -> tuple[float, float]:
    """(gesture-unit F1, mean frame accuracy) over recordings."""
    n_t = n_f = hit_t = hit_f = 0
    acc = []
    for rec, units in truth.items():
        det = found[rec]
        n_t += len(units)
        n_f += len(det)
        hit_t += sum(any(_hit(u, g) for g in det) for u in units)
        hit_f += sum(any(_hit(u, g) for u in units) for g in det)
        acc.append(_frame_accuracy(units, det, dur[rec]))
    precision = hit_f / n_f if n_f else 0.0
    recall = hit_t / n_t
    f1 = 0.0 if precision + recall == 0 else 2 * precision * recall / (precision + recall)
    return f1, float(np.mean(acc))


def _fixed_threshold(rec: Recording, threshold: float, min_rest: float) -> list[Interval]:
    """Baseline: fastest wrist speed above a fixed threshold, split at still times >= min_rest,
    on the same normalised wrists (30 Hz body frame), gestures under 0.2 s dropped."""
    from gesturedata.normalize import NormalizeParams, normalize

    seq = normalize(rec, NormalizeParams(core=("LWrist", "RWrist")), rate_hz=30.0)
    idx = [layouts.index(seq.layout, n) for n in ("LWrist", "RWrist")]
    v = np.linalg.norm(np.gradient(seq.points[:, idx].astype(float), seq.times, axis=0), axis=2)
    moving = np.flatnonzero(np.nanmax(v, axis=1) > threshold)
    out: list[Interval] = []
    if moving.size == 0:
        return out
    first = last = int(moving[0])
    for i in [*moving[1:].tolist(), None]:
        if i is None or seq.times[i] - seq.times[last] > min_rest:
            a, b = float(seq.times[first]), float(seq.times[last]) + 1 / 30
            if b - a >= 0.2:
                out.append((a, b))
            if i is not None:
                first = i
        if i is not None:
            last = i
    return out


def _evaluate(
    folder: Path, labels: dict[str, list[Interval]]
) -> tuple[tuple[float, float], dict[str, tuple[float, float]]]:
    """``recognize segment --json`` on every labelled recording: (F1, accuracy) of ours and of
    the fixed-threshold baselines."""
    runner = CliRunner()
    from gesturedata.ingest import read

    found: dict[str, list[Interval]] = {}
    dur: dict[str, float] = {}
    base: dict[str, dict[str, list[Interval]]] = {"0.15/1.5": {}, "0.5/1.0": {}}
    for rec in labels:
        r = runner.invoke(main, ["recognize", "segment", str(folder / rec), "--json"])
        assert r.exit_code == 0, r.output
        doc = json.loads(r.stdout)
        found[rec] = [(s["start_s"], s["stop_s"]) for s in doc["segments"]]
        assert all(s["peak_speed"] > doc["levels_m_s"]["enter"] for s in doc["segments"])
        dur[rec] = doc["duration_s"] + 1 / doc["rate_hz"]
        raw = read(folder / rec)
        base["0.15/1.5"][rec] = _fixed_threshold(raw, 0.15, 1.5)
        base["0.5/1.0"][rec] = _fixed_threshold(raw, 0.5, 1.0)
    ours = _scores(labels, found, dur)
    fixed = {k: _scores(labels, v, dur) for k, v in base.items()}
    print(f"F1, frame accuracy: ours {ours}, fixed thresholds {fixed}")
    print("detected:", {k.split("_p0_")[-1][:12]: v for k, v in found.items()})
    return ours, fixed


def test_flesh_trials_match_the_labels_above_the_floors(shared_data: Path) -> None:
    labels = _labels("mediapipe_flesh.csv")
    assert len(labels) == 7
    (f1, acc), fixed = _evaluate(shared_data / "keypoints/mediapipe_flesh", labels)
    # measured: F1 1.00 (7 of 7 units, nothing extra), frame accuracy 0.933 (0.963 with the
    # defaults before they were set on the expert-labelled UCI recording: enter 5, leave 2.5, rest
    # 1.0 s); fixed thresholds 0.15 m/s, 1.5 s: F1 0.86, accuracy 0.80; 0.5 m/s, 1.0 s: F1 0.32,
    # accuracy 0.76
    assert f1 >= 0.9 and acc >= 0.93
    for name, (bf1, bacc) in fixed.items():
        assert f1 > bf1 and acc > bacc, name


def test_cmu_bvh_clips_match_the_labels_above_the_floors(shared_data: Path) -> None:
    labels = _labels("cmu_bvh.csv")
    (f1, acc), fixed = _evaluate(shared_data / "bvh", labels)
    # measured: F1 1.0, frame accuracy 0.99 (0.96 before); these clips move nearly
    # all the time, so the fixed thresholds do as well here: not worse is what is asked
    assert f1 >= 0.9 and acc >= 0.9
    for name, (bf1, bacc) in fixed.items():
        assert f1 >= bf1 and acc >= bacc - 0.01, name


def _flesh(shared_data: Path, word: str) -> Recording:
    from gesturedata.ingest import read

    (path,) = (shared_data / "keypoints/mediapipe_flesh").glob(f"*_{word}_*_body_world.csv")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return read(path)


def _spans(rec: Recording) -> list[Interval]:
    return [(g.start_s, g.stop_s) for g in segment_recording(rec).segments]


@pytest.mark.parametrize(("word", "holes"), [("bang", (1.5, 4.2)), ("lopen", (2.0, 3.5))])
def test_injected_gaps_inside_a_gesture_change_nothing(
    shared_data: Path, word: str, holes: tuple[float, ...]
) -> None:
    rec = _flesh(shared_data, word)
    assert rec.people is not None
    t = rec.people.times
    keep = np.ones(t.size, bool)
    for a in holes:  # 0.3 s without frames, inside the labelled gesture unit
        keep &= ~((t > a) & (t < a + 0.3))
    p = rec.people
    gappy = replace(
        rec,
        people=replace(p, times=t[keep], points=p.points[keep], confidence=p.confidence[keep]),
    )
    full, cut = _spans(rec), _spans(gappy)
    assert len(full) == len(cut), (full, cut)
    np.testing.assert_allclose(np.array(cut), np.array(full), atol=2 / 30)


def _without(rec: Recording, names: tuple[str, ...]) -> Recording:
    assert rec.people is not None
    pts = rec.people.points.copy()
    for n in names:
        pts[..., layouts.index(rec.people.layout, n), :] = np.nan
    return replace(rec, people=replace(rec.people, points=pts))


def test_hands_alone_are_enough_and_nothing_at_all_is_a_clear_error(shared_data: Path) -> None:
    from gesturedata.normalize import normalize

    rec = _flesh(shared_data, "stil")
    full = segment_recording(rec)
    arms = ("LElbow", "RElbow", "LShoulder", "RShoulder")
    bare = _without(rec, arms)
    with pytest.raises(NormalizeError, match=r"core points|torso"):
        normalize(bare)  # retargeting still needs the arms
    hands = segment_recording(bare)
    assert hands.frame != "body" and hands.points == ("LWrist", "RWrist")
    assert len(hands.segments) == len(full.segments) == 1
    assert abs(hands.segments[0].start_s - full.segments[0].start_s) < 0.1
    assert abs(hands.segments[0].stop_s - full.segments[0].stop_s) < 0.1
    one = segment_recording(_without(rec, ("LWrist",)))
    assert one.points == ("RWrist",)
    with pytest.raises(RecognitionError, match=r"LWrist, RWrist, LHand\.Wrist, RHand\.Wrist"):
        segment_recording(_without(rec, ("LWrist", "RWrist")))


def test_cli_segment_prints_intervals_and_rejects_bad_options(shared_data: Path) -> None:
    (path,) = (shared_data / "keypoints/mediapipe_flesh").glob("*_stil_*_body_world.csv")
    runner = CliRunner()
    r = runner.invoke(main, ["recognize", "segment", str(path)])
    assert r.exit_code == 0, r.output
    assert "1 gestures" in r.stdout and "peak" in r.stdout and "rest level" in r.stdout
    bad = subprocess.run(
        [sys.executable, "-m", "gesturedata", "recognize", "segment", str(path), "--leave", "12"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert bad.returncode == 1 and bad.stdout == ""
    assert "error: segmentation parameter leave = 12.0" in bad.stderr
    assert "Traceback" not in bad.stderr
