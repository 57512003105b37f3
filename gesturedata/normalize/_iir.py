"""Butterworth low-pass design and IIR filtering in numpy, as matrix products over blocks.

Why not ``scipy.signal``: importing it takes 1.2-1.5 s here (it imports ``scipy.stats`` and
rewrites hundreds of docstrings), paid once by every ``gesturedata convert`` before any file is
read; that start-up was the serial part which kept two processes from halving a batch's time.
The design below is the textbook one (analog Butterworth poles, frequency pre-warping, the
bilinear transform); tests/normalize compares it, the initial state and the filter with
``scipy.signal.butter``, ``sosfilt_zi`` and ``sosfilt``.

The filter runs a cascade of second-order sections as one linear state-space system
``x[t+1] = A x[t] + B u[t]``, ``y[t] = C x[t] + D u[t]`` (the sections' own transposed
direct-form II states, stacked) over blocks of :data:`BLOCK` samples: within a block the output is
the block's inputs times the lower-triangular Toeplitz matrix of the impulse response plus the
block's start state times ``C A^k``; the start states of the blocks of a group of
:data:`GROUP` blocks are one more product, and only the groups' start states are carried in a
loop. Every step is a BLAS product over all columns of a block at once (about 100 floating-point
operations per value, at BLAS speed, instead of a sequential loop per column): as fast as
``scipy.signal.sosfilt`` on a segment of 2,000 frames of 201 values, and within 25 % of it on
long narrow ones.

Rounding: against a recursion in 80-bit floats the relative error is 1e-14 for 4 Hz at 30 to
240 Hz (scipy's: 1e-14) and 2e-12 at 1,000 Hz (1e-13); it grows as poles near the unit circle
(2e-10 for 0.2 Hz at 240 Hz, 1e-12). The points are float32, whose step is 6e-8 of a value.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gesturedata.types import F64

__all__ = ["BLOCK", "GROUP", "BlockIIR", "butter_lowpass_sos", "step_state"]


BLOCK = 32
"""Samples per block: the impulse response inside a block is a dense (32, 32) product."""

GROUP = 16
"""Blocks per group: the start states of a group's blocks are one (16 P, 16 P) product."""


_NEGLIGIBLE = 1e-150
"""Matrix entries below this are set to 0: against entries of order 1e-6 to 1 they change no
sum by a bit of float64, and the powers of ``A`` would otherwise reach subnormal numbers, which
slow the products by an order of magnitude."""


def butter_lowpass_sos(order: int, cutoff_hz: float, rate_hz: float) -> F64:
    """Digital Butterworth low-pass filter as second-order sections.

    The ``order`` analog Butterworth poles at the pre-warped cutoff ``2 fs tan(pi fc / fs)``
    (rad/s) are mapped by the bilinear transform; every zero lies at z = -1. A conjugate pole pair
    makes one section, the real pole of an odd order a first-order section (``b2 = a2 = 0``)
    that comes first; the pairs follow from the pole farthest from the unit circle to the
    nearest. Each section has unit gain at 0 Hz, so the cascade does too.

    Parameters
    ----------
    order
        Filter order, >= 1.
    cutoff_hz
        -3 dB cutoff, Hz, in (0, rate_hz / 2).
    rate_hz
        Sampling rate, Hz.

    Returns
    -------
    numpy.ndarray
        (ceil(order / 2), 6) float64 sections ``[b0, b1, b2, 1, a1, a2]``, the layout of
        ``scipy.signal.butter(..., output="sos")``.
    """
    warped = 2.0 * rate_hz * np.tan(np.pi * cutoff_hz / rate_hz)  # rad/s
    m = np.arange(-order + 1, order, 2)
    analog = -np.exp(1j * np.pi * m / (2 * order)) * warped
    poles = (2 * rate_hz + analog) / (2 * rate_hz - analog)  # bilinear transform, z-plane
    sections: list[list[float]] = []
    if order % 2:
        r = float(poles[order // 2].real)  # m == 0: the real pole
        g = (1.0 - r) / 2.0
        sections.append([g, g, 0.0, 1.0, -r, 0.0])
    upper = sorted(poles[m < 0], key=lambda p: 1.0 - abs(p), reverse=True)  # Im p > 0
    for p in upper:
        a1, a2 = -2.0 * p.real, abs(p) ** 2
        g = (1.0 + a1 + a2) / 4.0
        sections.append([g, 2.0 * g, g, 1.0, a1, a2])
    return np.array(sections, dtype=np.float64)


def step_state(sos: F64) -> F64:
    """Each section's state in the steady response to a unit step: ``scipy.signal.sosfilt_zi``.

    Parameters
    ----------
    sos
        (S, 6) second-order sections.

    Returns
    -------
    numpy.ndarray
        (S, 2): the transposed direct-form II states ``z1, z2`` of every section when the input
        has been 1 forever; scale by the first sample to start a filter without a transient.
    """
    zi = np.empty((sos.shape[0], 2))
    level = 1.0  # the input of this section: the gains of those before it
    for s, (b0, b1, b2, _, a1, a2) in enumerate(sos):
        gain = (b0 + b1 + b2) / (1.0 + a1 + a2)
        zi[s] = level * (gain - b0), level * (b2 - a2 * gain)
        level *= gain
    return zi


def _state_space(sos: F64) -> tuple[F64, F64, F64, float]:
    """The cascade as one system: A (P, P), B (P,), C (P,), D with P = 2 S states."""
    a = np.zeros((0, 0))
    b = np.zeros(0)
    c = np.zeros(0)
    d = 1.0
    for b0, b1, b2, _, a1, a2 in sos:
        a_s = np.array([[-a1, 1.0], [-a2, 0.0]])
        b_s = np.array([b1 - a1 * b0, b2 - a2 * b0])
        p = b.size
        grown = np.zeros((p + 2, p + 2))
        grown[:p, :p] = a
        grown[p:, :p] = np.outer(b_s, c)  # this section's input is the cascade's output so far
        grown[p:, p:] = a_s
        a, b = grown, np.concatenate([b, b_s * d])
        c, d = np.concatenate([b0 * c, [1.0, 0.0]]), b0 * d
    return a, b, c, d


@dataclass(frozen=True)
class BlockIIR:
    """The matrices that run one cascade over blocks (see the module text).

    Attributes
    ----------
    impulse
        (BLOCK, BLOCK): ``impulse[k, j]`` is the impulse response at lag ``k - j`` (0 above the
        diagonal).
    observe
        (BLOCK, P): ``C A^k``, the output at offset ``k`` of a block per unit of start state.
    gather
        (P, BLOCK): ``A^(BLOCK-1-j) B``, a block's end state per unit of input ``j`` (zero start).
    within
        (GROUP P, GROUP P): block ``(j, i)`` is ``A^(BLOCK (j-1-i))`` for ``i < j``, else 0: the
        start state of block ``j`` of a group from the blocks' gathered states.
    jumps
        (GROUP + 1, P, P): ``A^(BLOCK j)``, the state carried over ``j`` blocks.
    """

    impulse: F64
    observe: F64
    gather: F64
    within: F64
    jumps: F64

    @classmethod
    def from_sos(cls, sos: F64) -> BlockIIR:
        """Precompute the block matrices of the sections ``sos`` (S, 6)."""
        a, b, c, d = _state_space(sos)
        p = b.size
        powers = [np.eye(p)]
        for _ in range(BLOCK):
            powers.append(a @ powers[-1])
        lags = np.empty(BLOCK)
        lags[0] = d
        lags[1:] = [c @ powers[k - 1] @ b for k in range(1, BLOCK)]
        k = np.arange(BLOCK)
        lag = k[:, None] - k[None, :]
        impulse = np.where(lag >= 0, lags[np.maximum(lag, 0)], 0.0)
        observe = np.stack([c @ powers[i] for i in range(BLOCK)])
        gather = np.stack([powers[BLOCK - 1 - j] @ b for j in range(BLOCK)], axis=1)
        step = [np.eye(p)]
        for _ in range(GROUP):
            step.append(powers[BLOCK] @ step[-1])
        within = np.zeros((GROUP * p, GROUP * p))
        for j in range(1, GROUP):
            for i in range(j):
                within[j * p : (j + 1) * p, i * p : (i + 1) * p] = step[j - 1 - i]
        mats = [impulse, observe, gather, within, np.stack(step)]
        for mat in mats:  # A^k decays: keep subnormal numbers (slow in BLAS) out of the products
            mat[np.abs(mat) < _NEGLIGIBLE] = 0.0
        return cls(*mats)

    @property
    def states(self) -> int:
        """P, the number of states (2 per section)."""
        return int(self.observe.shape[1])

    @staticmethod
    def padded_length(n: int) -> int:
        """The length (>= n) that :meth:`run` needs: whole blocks, and whole groups of blocks
        when there are more than :data:`GROUP` blocks."""
        blocks = max(1, -(-n // BLOCK))
        per_group = min(GROUP, blocks)
        return -(-blocks // per_group) * per_group * BLOCK

    def run(self, u: F64, start: F64) -> F64:
        """Filter every column of ``u`` from the initial states ``start``.

        Parameters
        ----------
        u
            (N, c) C-contiguous float64 inputs, time along axis 0, ``N`` a
            :meth:`padded_length` (the values past the real end do not change the output
            before it).
        start
            (P, c) initial states, the sections' ``z1, z2`` in order (``step_state(sos)``
            flattened and scaled).

        Returns
        -------
        numpy.ndarray
            (N, c) outputs.
        """
        n, cols = u.shape
        p = self.states
        blocks = n // BLOCK
        per_group = min(GROUP, blocks)
        groups = blocks // per_group
        gp = per_group * p
        u_blocks = u.reshape(blocks, BLOCK, cols)  # each block a (BLOCK, c) matrix
        gathered = np.matmul(self.gather, u_blocks).reshape(groups, gp, cols)
        starts = np.matmul(self.within[:gp, :gp], gathered)  # from the group's blocks alone
        # each group's end state from a zero start: its last block's start state carried over
        # that block, plus the block's own gathered state
        ends = np.matmul(self.jumps[1], starts[:, gp - p :]) + gathered[:, gp - p :]
        jump = self.jumps[per_group]
        firsts = np.empty((groups, p, cols))
        x = start
        for g in range(groups):  # the only sequential step: blocks / GROUP iterations
            firsts[g] = x
            x = jump @ x + ends[g]
        starts += np.matmul(self.jumps[:per_group].reshape(gp, p), firsts)
        y = np.matmul(self.impulse, u_blocks)
        y += np.matmul(self.observe, starts.reshape(blocks, p, cols))
        out: F64 = y.reshape(n, cols)
        return out
