"""The numpy Butterworth design and block IIR filter, against scipy.signal and a plain loop."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from gesturedata.normalize import _iir
from gesturedata.normalize._iir import BlockIIR, butter_lowpass_sos, step_state

CASES = [  # (order, cutoff Hz, rate Hz): the defaults, a low and a high cutoff ratio, odd orders
    (4, 4.0, 30.0),
    (4, 4.0, 15.0),
    (1, 2.0, 30.0),
    (3, 6.0, 15.0),
    (5, 0.5, 120.0),
    (10, 4.0, 30.0),
    (2, 14.0, 30.0),
    (6, 0.2, 240.0),
]


def _loop_sosfilt(sos: np.ndarray, x: np.ndarray, zi: np.ndarray) -> np.ndarray:
    """Transposed direct-form II, one sample at a time: the textbook recursion, in Python."""
    y = np.array(x, dtype=np.float64)
    for s, (b0, b1, b2, _, a1, a2) in enumerate(sos):
        z1, z2 = zi[s]
        out = np.empty_like(y)
        for t, u in enumerate(y):
            v = b0 * u + z1
            z1 = b1 * u - a1 * v + z2
            z2 = b2 * u - a2 * v
            out[t] = v
        y = out
    return y


@pytest.mark.filterwarnings("ignore::scipy.signal.BadCoefficients")  # scipy's sos2zpk, 6th order
@pytest.mark.parametrize(("order", "cutoff", "rate"), CASES)
def test_design_is_scipy_butter(order: int, cutoff: float, rate: float) -> None:
    """Same frequency response as ``scipy.signal.butter(..., output="sos")``, the same poles,
    every zero at -1, unit gain at 0 Hz and -3 dB at the cutoff."""
    sos = butter_lowpass_sos(order, cutoff, rate)
    ref = signal.butter(order, cutoff, fs=rate, output="sos")
    assert sos.shape == ref.shape
    w = np.linspace(0.0, np.pi, 2000)
    _, h = signal.sosfreqz(sos, w)
    _, h_ref = signal.sosfreqz(ref, w)
    np.testing.assert_allclose(h, h_ref, rtol=0, atol=1e-10)
    z, p, _ = signal.sos2zpk(sos)
    _, p_ref, _ = signal.sos2zpk(ref)
    np.testing.assert_allclose(np.sort_complex(p), np.sort_complex(p_ref), atol=1e-10)
    np.testing.assert_allclose(z[np.abs(z) > 0.5], -1.0, atol=1e-6)  # 0s pad 1st-order ones
    _, at = signal.sosfreqz(sos, [0.0, 2 * np.pi * cutoff / rate])
    np.testing.assert_allclose(np.abs(at), [1.0, np.sqrt(0.5)], rtol=1e-9)


@pytest.mark.parametrize(("order", "cutoff", "rate"), CASES)
def test_step_state_is_sosfilt_zi(order: int, cutoff: float, rate: float) -> None:
    sos = butter_lowpass_sos(order, cutoff, rate)
    np.testing.assert_allclose(step_state(sos), signal.sosfilt_zi(sos), rtol=1e-9, atol=1e-12)
    # and it is the steady state: a constant input from it stays constant
    y = _loop_sosfilt(sos, np.full(50, 2.5), 2.5 * step_state(sos))
    np.testing.assert_allclose(y, 2.5, rtol=1e-12)


@pytest.mark.parametrize("n", [1, 2, 31, 32, 33, 500, 511, 512, 513, 3000])
def test_block_run_is_the_plain_recursion(n: int) -> None:
    """Lengths around a block (32) and a group of blocks (512), several columns, non-zero
    initial states: the loop above, sample by sample, to float64 rounding."""
    rng = np.random.default_rng(n)
    sos = butter_lowpass_sos(4, 4.0, 30.0)
    iir = BlockIIR.from_sos(sos)
    x = rng.normal(size=(n, 3)).cumsum(axis=0) * 0.1 + 1.0
    zi = step_state(sos)
    start = zi.reshape(-1, 1) * x[:1]
    length = iir.padded_length(n)
    u = np.zeros((length, 3))
    u[:n] = x
    got = iir.run(u, start)[:n]
    for c in range(3):
        ref = _loop_sosfilt(sos, x[:, c], zi * x[0, c])
        np.testing.assert_allclose(got[:, c], ref, rtol=0, atol=1e-12 * np.abs(ref).max())


@pytest.mark.parametrize(("order", "cutoff", "rate"), CASES)
def test_block_run_is_scipy_sosfilt(order: int, cutoff: float, rate: float) -> None:
    """Every design above on 20,000 samples of 5 columns: scipy's ``sosfilt`` with the same
    sections and initial states, within 1e-9 of the output's range. That bound is for the
    poles nearest the unit circle here (0.2 Hz at 240 Hz: 2e-10, scipy's own error 1e-12
    against an 80-bit recursion); cutoffs of 4 Hz up to 240 Hz agree to 1e-14. Points are
    float32 (a step is 6e-8 of the value)."""
    rng = np.random.default_rng(order)
    sos = butter_lowpass_sos(order, cutoff, rate)
    iir = BlockIIR.from_sos(sos)
    n = 20_000
    x = rng.normal(size=(n, 5)).cumsum(axis=0) * 0.01
    zi = step_state(sos)
    u = np.zeros((iir.padded_length(n), 5))
    u[:n] = x
    got = iir.run(u, zi.reshape(-1, 1) * x[:1])[:n]
    ref, _ = signal.sosfilt(sos, x, axis=0, zi=zi[:, :, None] * x[0][None, None, :])
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-9 * np.abs(ref).max())


def test_padded_length_holds_whole_blocks_and_groups() -> None:
    for n in [1, 31, 32, 33, 100, 511, 512, 513, 10_000]:
        length = BlockIIR.padded_length(n)
        blocks = length // _iir.BLOCK
        assert length >= n and length % _iir.BLOCK == 0
        assert blocks % min(_iir.GROUP, blocks) == 0
        assert length - n < _iir.BLOCK * _iir.GROUP  # never more than one group of padding


def test_matrices_hold_no_subnormal_numbers() -> None:
    """A^k underflows for large k; such entries are 0, not subnormal (slow in BLAS)."""
    iir = BlockIIR.from_sos(butter_lowpass_sos(4, 4.0, 30.0))
    tiny = np.finfo(np.float64).tiny
    for mat in (iir.impulse, iir.observe, iir.gather, iir.within, iir.jumps):
        a = np.abs(mat)
        assert not ((a > 0) & (a < tiny)).any()
    assert (iir.jumps[-1] == 0).any()  # this design's far powers did underflow


def test_the_filter_imports_no_scipy() -> None:
    """The point of the module: ``gesturedata.normalize`` loads without scipy.signal (1.2-1.5 s
    of every ``convert``'s start-up)."""
    import subprocess
    import sys

    code = (
        "import sys, gesturedata.pipeline, gesturedata.dataset.conversion; "
        "print(sorted(m for m in sys.modules if m.startswith(('scipy.signal', 'scipy.stats', "
        "'scipy.optimize', 'scipy.interpolate'))))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
