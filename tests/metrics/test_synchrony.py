"""Speech–gesture synchrony: the beat alignment score against hand-computed values, synthetic
motion with beats at known speech onsets (high) and shifted by half a beat period (low), and a
known lag."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gesturedata.errors import MetricsError
from gesturedata.metrics.synchrony import (
    beat_alignment,
    envelope_onsets,
    kinematic_beats,
    speech_lag,
)

RATE = 60.0
PERIOD = 0.6  # s between beats


def _strokes(n_beats: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Hand speed that stops at t = k * PERIOD (a stroke between stops), with tracker noise."""
    t = np.arange(int(n_beats * PERIOD * RATE) + 1) / RATE
    speed = np.abs(np.sin(np.pi * t / PERIOD)) * rng.uniform(0.6, 1.0) + rng.normal(0, 0.01, t.size)
    return t, np.abs(speed)


def test_hand_computed_value() -> None:
    # distances to the nearest speech beat: 0, 0.1, 0.05 s
    got = beat_alignment([0.0, 1.0, 2.05], [2.0, 0.0, 1.1], sigma_s=0.1)
    want = (1.0 + math.exp(-0.5) + math.exp(-0.125)) / 3.0
    assert got == pytest.approx(want, rel=1e-12)
    assert beat_alignment([5.0], [0.0]) == pytest.approx(math.exp(-25.0 / 0.02), abs=1e-300)
    assert math.isnan(beat_alignment([], [1.0]))


def test_beats_on_speech_onsets_score_high_and_half_a_period_off_low() -> None:
    rng = np.random.default_rng(0)
    _t, speed = _strokes(20, rng)
    beats = kinematic_beats(speed, RATE)
    stops = np.arange(1, 20) * PERIOD
    # every stop found, within a frame, and nothing else
    assert beats.size == stops.size
    np.testing.assert_allclose(beats, stops, atol=1.5 / RATE)
    onsets = np.arange(0, 21) * PERIOD
    aligned = beat_alignment(beats, onsets)
    shifted = beat_alignment(beats, onsets + PERIOD / 2)
    assert aligned > 0.95
    assert shifted < 0.05
    # half a period off is exp(-(0.3)^2 / (2 * 0.1^2)) = 0.011 for every beat
    assert shifted == pytest.approx(math.exp(-(0.3**2) / 0.02), rel=0.3)


def test_envelope_onsets_and_the_lag_of_the_hands() -> None:
    rng = np.random.default_rng(1)
    t = np.arange(int(12 * RATE)) / RATE
    starts = np.array([0.5, 1.7, 2.9, 4.4, 5.2, 6.8, 8.1, 9.5, 10.6])
    env = np.zeros_like(t)
    for s in starts:  # a syllable: a sharp rise, a slower decay
        env += np.where(t >= s, np.exp(-(t - s) / 0.15), 0.0)
    env += rng.normal(0, 0.005, t.size)
    onsets = envelope_onsets(env, RATE)
    assert onsets.size == starts.size
    np.testing.assert_allclose(onsets, starts, atol=1.0 / RATE)
    # the hands move 0.25 s after the voice
    shift = int(0.25 * RATE)
    speed = np.concatenate([np.zeros(shift), env[:-shift]]) + rng.normal(0, 0.005, t.size)
    lag, peak = speech_lag(speed, env, RATE)
    assert lag == pytest.approx(0.25, abs=1.0 / RATE) and peak > 0.9
    lag_back, _ = speech_lag(env, speed, RATE)
    assert lag_back == pytest.approx(-0.25, abs=1.0 / RATE)


def test_bad_input_names_what_is_wrong() -> None:
    with pytest.raises(MetricsError, match="no speech beats"):
        beat_alignment([1.0], [])
    with pytest.raises(MetricsError, match="sigma must be positive"):
        beat_alignment([1.0], [1.0], sigma_s=0.0)
    with pytest.raises(MetricsError, match="same frames"):
        speech_lag(np.ones(10) + np.arange(10), np.arange(12.0), RATE)
    with pytest.raises(MetricsError, match="1-D array of at least 3 finite"):
        kinematic_beats([0.0, np.nan, 1.0], RATE)
    with pytest.raises(MetricsError, match="constant signal"):
        speech_lag(np.ones(50), np.arange(50.0), RATE)
