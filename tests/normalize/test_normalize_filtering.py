"""Zero-phase low-pass filter and resampling."""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np
import pytest
from normalize_synth import make_seq
from scipy import signal

from gesturedata.errors import NormalizeError
from gesturedata.normalize import lowpass, resample

FS = 30.0


def _band_noise(rng: np.random.Generator, n: int, lo_hz: float, hi_hz: float) -> np.ndarray:
    """White noise band-passed to [lo_hz, hi_hz] (known spectrum), unit variance."""
    sos = signal.butter(6, [lo_hz, hi_hz], btype="band", fs=FS, output="sos")
    e = signal.sosfiltfilt(sos, rng.standard_normal(n + 400))[200:-200]
    return e / e.std()


def _power_above(x: np.ndarray, f_hz: float) -> float:
    f, p = signal.periodogram(x - x.mean(), fs=FS)
    return float(p[f > f_hz].sum())


def _seq_from_columns(x: np.ndarray, times: np.ndarray):
    """A 67-point sequence whose first coordinate of every point is ``x`` (the rest 0)."""
    pts = np.zeros((x.size, 67, 3))
    pts[:, :, 0] = x[:, None]
    return make_seq(pts, times)


def test_lowpass_removes_jitter_without_delay() -> None:
    rng = np.random.default_rng(3)
    n = 900
    t = np.arange(n) / FS
    motion = 0.1 * np.sin(2 * np.pi * 0.7 * t) + 0.05 * np.sin(2 * np.pi * 1.9 * t + 1.0)
    jitter = 0.01 * _band_noise(rng, n, 6.0, 13.0)
    seq = _seq_from_columns(motion + jitter, t)
    out = lowpass(seq, cutoff_hz=4.0)
    y = out.points[:, 5, 0].astype(np.float64)
    before = _power_above(motion + jitter, 6.0)
    after = _power_above(y, 6.0)
    assert before / after > 1000.0
    # the motion itself passes (below 2 Hz): small error against the clean signal
    assert np.sqrt(np.mean((y - motion)[30:-30] ** 2)) < 0.002
    # zero phase: cross-correlation with the clean motion peaks at lag 0 ...
    lags = signal.correlation_lags(n, n)
    xc = signal.correlate(y - y.mean(), motion - motion.mean())
    assert lags[np.argmax(xc)] == 0
    # ... where a causal filter of the same design lags (so the check can tell them apart)
    sos = signal.butter(4, 4.0, fs=FS, output="sos")
    causal = signal.sosfilt(sos, motion + jitter)
    xc_causal = signal.correlate(causal - causal.mean(), motion - motion.mean())
    assert lags[np.argmax(xc_causal)] >= 2
    step = out.provenance.steps[-1]
    assert step["step"] == "lowpass" and step["cutoff_hz"] == 4.0
    assert step["sample_rate_hz"] == pytest.approx(FS)


def test_lowpass_is_per_segment_and_nan_safe() -> None:
    n = 200
    t = np.arange(n) / FS
    x = np.where(t < 3.0, 0.0, 1.0)  # a jump between two segments
    seq = _seq_from_columns(x, t)
    pts = seq.points.copy()
    pts[50:53, 3] = np.nan  # a hole inside segment 0
    pts[95:, 20] = np.nan  # a point missing in the whole second segment
    seg = np.where(t < 3.0, 0, 1).astype(np.int32)
    seq = replace(seq, points=pts, segments=seg)
    out = lowpass(seq, cutoff_hz=4.0)
    y = out.points[:, 0, 0]
    # no ringing across the segment boundary: each segment stays at its constant
    np.testing.assert_allclose(y[t < 3.0], 0.0, atol=1e-6)
    np.testing.assert_allclose(y[t >= 3.0], 1.0, atol=1e-6)
    assert np.isnan(out.points[50:53, 3]).all()
    assert np.isfinite(out.points[:50, 3]).all() and np.isfinite(out.points[53:, 3]).all()
    assert np.isnan(out.points[95:, 20]).all()


def test_lowpass_short_segments() -> None:
    t = np.r_[np.arange(3), 10 + np.arange(8)] / FS
    x = np.arange(t.size, dtype=float)
    seq = _seq_from_columns(x, t)
    seq = replace(seq, segments=np.r_[np.zeros(3), np.ones(8)].astype(np.int32))
    out = lowpass(seq, cutoff_hz=4.0)
    assert out.provenance.steps[-1]["unfiltered_segments"] == 1
    np.testing.assert_array_equal(out.points[:3, 0, 0], x[:3])  # too short: untouched
    assert np.isfinite(out.points).all()


def test_lowpass_cutoff_above_nyquist_is_an_error() -> None:
    t = np.arange(100) / FS
    seq = _seq_from_columns(np.zeros(100), t)
    with pytest.raises(NormalizeError, match="Nyquist"):
        lowpass(seq, cutoff_hz=20.0)
    with pytest.raises(NormalizeError, match="cutoff_hz"):
        lowpass(seq, cutoff_hz=-1.0)


def test_resample_onto_uniform_grid_per_segment() -> None:
    rng = np.random.default_rng(0)
    # irregular 30 Hz timestamps, two segments
    t = np.sort(np.r_[np.arange(90), 120 + np.arange(60)] / FS + rng.uniform(0, 0.005, 150))
    x = 2.0 * t + 1.0  # linear motion: interpolation is exact
    seq = _seq_from_columns(x, t)
    seg = np.r_[np.zeros(90), np.ones(60)].astype(np.int32)
    seq = replace(seq, segments=seg)
    out = resample(seq, rate_hz=15.0)
    for s in (0, 1):
        ts = out.times[out.segments == s]
        np.testing.assert_allclose(np.diff(ts), 1 / 15.0, atol=1e-12)
        src = t[seg == s]
        assert ts[0] == src[0] and ts[-1] <= src[-1]
        assert src[-1] - ts[-1] < 1 / 15.0
    np.testing.assert_allclose(out.points[:, 0, 0], 2.0 * out.times + 1.0, atol=1e-5)
    assert out.provenance.steps[-1] == {
        "step": "resample",
        "rate_hz": 15.0,
        "frames_in": 150,
        "frames_out": out.n_frames,
    }
    with pytest.raises(NormalizeError, match="rate_hz"):
        resample(seq, rate_hz=0.0)


@pytest.mark.parametrize("order", [1, 3, 4])
@pytest.mark.parametrize("n", [4, 10, 200, 5000])
def test_filtfilt_matches_scipy_sosfiltfilt(order: int, n: int) -> None:
    """The block filter run forwards and backwards is scipy's ``sosfiltfilt`` (scipy's own
    design), to float64 rounding: within 1e-13 of the signal's range."""
    from gesturedata.normalize._iir import BlockIIR, butter_lowpass_sos, step_state
    from gesturedata.normalize.filtering import _filtfilt

    rng = np.random.default_rng(n + order)
    x = rng.normal(size=(n, 7)).astype(np.float32)  # float32 points, filtered in float64
    sos = butter_lowpass_sos(order, 4.0, FS)
    pad = min(3 * (2 * len(sos) + 1), n - 1)
    ref_sos = signal.butter(order, 4.0, fs=FS, output="sos")
    ref = signal.sosfiltfilt(ref_sos, x.T.astype(np.float64), axis=-1, padlen=pad).T
    got = _filtfilt(BlockIIR.from_sos(sos), step_state(sos), x, pad)
    assert got.dtype == np.float64 and got.shape == x.shape
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-13 * np.abs(x).max())


def _noisy_seq(seed: int, n: int) -> tuple[Any, np.ndarray]:
    """A random sequence of ``n`` frames at FS and a noisy copy of its points to punch holes in."""
    rng = np.random.default_rng(seed)
    seq = _seq_from_columns(rng.normal(0, 1, n), np.arange(n) / FS)
    return seq, seq.points + rng.normal(0, 0.01, seq.points.shape).astype(np.float32)


def _one_and_two_threads(seq: Any, monkeypatch: pytest.MonkeyPatch) -> tuple[Any, Any]:
    """``lowpass(seq)`` on one thread and on two (any length threaded); same provenance."""
    from gesturedata.normalize import filtering

    monkeypatch.setattr(filtering, "_THREADED_VALUES", 0)
    monkeypatch.setattr(filtering, "stage_threads", lambda: 1)
    one = lowpass(seq, cutoff_hz=4.0)
    monkeypatch.setattr(filtering, "stage_threads", lambda: 2)
    two = lowpass(seq, cutoff_hz=4.0)
    assert one.provenance == two.provenance
    return one, two


def test_lowpass_in_threads_equals_one_thread_bit_for_bit(monkeypatch: pytest.MonkeyPatch) -> None:
    """Segments filtered by two threads give the one-thread result exactly (holes, a point
    missing in a whole segment, a too-short segment included)."""
    n = 3000
    seq, pts = _noisy_seq(12, n)
    pts[400:420, 3] = np.nan
    pts[1000:1500, 7] = np.nan
    seg = np.searchsorted([500, 1000, 1500, 1502, 2200], np.arange(n), side="right")
    seq = replace(seq, points=pts, segments=seg.astype(np.int32))
    one, two = _one_and_two_threads(seq, monkeypatch)
    assert one.provenance.steps[-1]["unfiltered_segments"] == 1
    np.testing.assert_array_equal(one.points.view(np.uint32), two.points.view(np.uint32))


def test_one_long_segment_in_groups_of_points_equals_one_thread(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """A segment of more than ``_TASK_VALUES`` values is filtered in groups of points on two
    threads: the same bits as one thread (holes in one group, a point missing throughout in
    another, a short second segment)."""
    from gesturedata.normalize import filtering

    n = 2000
    seq, pts = _noisy_seq(5, n)
    pts[300:310, 2] = np.nan
    pts[:1990, 9] = np.nan  # missing in the whole first segment
    seg = (np.arange(n) >= 1990).astype(np.int32)
    seq = replace(seq, points=pts, segments=seg)
    monkeypatch.setattr(filtering, "_TASK_VALUES", 3 * 2000 * 4)  # about four points a task
    assert filtering._points_per_task(1990, seq.points.shape[1], 3, 2) < seq.points.shape[1]
    one, two = _one_and_two_threads(seq, monkeypatch)
    np.testing.assert_array_equal(one.points.view(np.uint32), two.points.view(np.uint32))
    ref = signal.sosfiltfilt(
        signal.butter(4, 4.0, fs=FS, output="sos"),
        seq.points[:1990, 0].astype(np.float64),
        axis=0,
        padlen=15,
    )
    # scipy's filter to float64 rounding: float32 values equal or one float32 step apart
    np.testing.assert_allclose(two.points[:1990, 0], ref, rtol=2**-23, atol=0)
    assert np.isnan(two.points[:1990, 9]).all()


def test_stage_threads_is_one_in_a_pool_worker() -> None:
    import concurrent.futures as cf
    import multiprocessing

    from gesturedata.util.threads import stage_threads

    assert stage_threads() >= 1
    ctx = multiprocessing.get_context("fork")
    with cf.ProcessPoolExecutor(1, mp_context=ctx) as pool:
        assert pool.submit(stage_threads).result() == 1


def test_map_in_threads_runs_tasks_at_once_and_keeps_their_order() -> None:
    """Two threads: both tasks must be inside ``fn`` together to pass the barrier; one thread
    or one task: no thread at all. Results come back in task order."""
    import threading

    from gesturedata.util.threads import map_in_threads

    barrier = threading.Barrier(2, timeout=10)

    def meet(x: int) -> tuple[int, int]:
        barrier.wait()
        return x * 10, threading.get_ident()

    out = map_in_threads(meet, [1, 2], 2)
    assert [v for v, _ in out] == [10, 20]
    assert all(ident != threading.get_ident() for _, ident in out)
    here = threading.get_ident()
    assert map_in_threads(lambda x: (x, threading.get_ident()), [3, 4], 1) == [(3, here), (4, here)]
    assert map_in_threads(lambda x: (x, threading.get_ident()), [5], 2) == [(5, here)]
