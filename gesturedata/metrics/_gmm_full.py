"""Blocked, threaded EM kernels of a ``full``-covariance Gaussian mixture.

The samples are held centred with a column of ones appended, ``X1 = [X, 1]`` (N, D + 1), built
once per fit, with the responsibilities (N, K): nothing else of size N is allocated per
iteration, and no (N, K, D) array is ever built. Rows are processed in blocks of ``_BLOCK``
while they are in cache:

- E-step: the whitened residuals of all K components are one matrix product per block,
  ``Y = X1_b @ S`` with ``S`` (D + 1, K*D) stacking ``[[U_1 ... U_K], [-mu_1 U_1 ... -mu_K U_K]]``;
  the squared Mahalanobis distances are the sums of squares of each component's D columns of ``Y``
  (the quadratic form as one product on whitened data, as scikit-learn computes it one component
  at a time), then log-sum-exp and the responsibilities, written in place. Responsibilities below
  ``exp(_LOG_TINY)`` of a row's largest are stored as 0: subnormal numbers make every later
  product slow, and they change no sum by a representable amount.
- M-step: a component whose responsibilities are sparse sums ``r x x^T`` over its active rows;
  the others, per chunk of rows, scale ``X1`` by ``sqrt(r)`` and take ``B^T B``, whose blocks are
  ``[[sum r x x^T, sum r x], [.., sum r]]``. Both are symmetric rank-k updates (numpy routes
  ``B.T @ B`` to BLAS ``syrk``): half the operations of a general product, ~1.5x faster on the
  whole dense M-step than one (D + 1, K*(D + 1)) product of ``X1_b^T`` and ``r ⊗ X1_b`` per block.

Threads: the rows are cut into chunks of ``_CHUNK`` samples (a fixed size, so the sums do not
depend on the thread count); ``n_threads`` Python threads take chunks, each calling BLAS single
threaded (the caller limits BLAS with ``threadpoolctl``) on its own buffers. Many small BLAS calls
that each wake a BLAS thread team are slow on a loaded machine; one team member per chunk is not.
The per-chunk sums are added in chunk order. The caller centres the samples first (see
:mod:`gesturedata.metrics._gmm_numerics`), so second moments about the origin lose no precision.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor
from typing import Final

import numpy as np

from gesturedata.metrics._gmm_numerics import full_covariances, masses_and_means
from gesturedata.types import F64

__all__ = ["FullEM"]


_BLOCK: Final = 256
"""Samples per block: residuals (m, K*D) and weighted samples (m, K*(D+1)) of K = 16, D = 56
stay within ~2 MB (fastest of 128-2048 on a Skylake-X core)."""
_CHUNK: Final = 16 * _BLOCK
"""Samples per unit of work of a thread (and per partial sum)."""
_LOG_TINY: Final = -690.0
"""Responsibilities below ``exp(-690)`` (~1e-300) of a row's largest are set to 0."""


def _per_thread_blas_limit() -> Callable[[], None] | None:
    """A thread initialiser limiting BLAS to one thread where the limit is per thread.

    OpenBLAS built with the OpenMP threading layer keeps one thread team per calling thread, so
    the caller's ``threadpool_limits`` does not reach the workers; with the pthreads layer (the
    numpy and scipy wheels) the caller's process-wide limit already applies.
    """
    from threadpoolctl import threadpool_info, threadpool_limits

    if not any(p.get("threading_layer") == "openmp" for p in threadpool_info()):
        return None

    def limit() -> None:
        threadpool_limits(1, user_api="blas")

    return limit


class _Buffers:
    """Per-thread work arrays: residuals of a block of ``m`` rows, scaled rows of a chunk of
    ``c`` rows."""

    def __init__(self, m: int, c: int, k: int, d: int) -> None:
        self.y = np.empty((m, k * d))
        self.scaled = np.empty((c, d + 1))


class FullEM:
    """Centred samples with a ones column, and the threads, of one ``full``-covariance fit.

    Parameters
    ----------
    X
        Samples (N, D), float64, any units.
    center
        (D,) subtracted from every row (the sample mean).
    n_components
        ``K``.
    n_threads
        Worker threads (each runs BLAS single threaded); use as a context manager so the threads
        are released.
    """

    def __init__(self, X: F64, center: F64, n_components: int, n_threads: int = 1) -> None:
        n, d = X.shape
        self.n_samples, self.n_features, self.n_components = n, d, int(n_components)
        self.x1 = np.empty((n, d + 1))
        np.subtract(X, center, out=self.x1[:, :d])
        self.x1[:, d] = 1.0
        self._chunks = [(s, min(s + _CHUNK, n)) for s in range(0, n, _CHUNK)]
        self.n_threads = max(1, min(int(n_threads), len(self._chunks)))
        self._pool = (
            ThreadPoolExecutor(self.n_threads, initializer=_per_thread_blas_limit())
            if self.n_threads > 1
            else None
        )
        self._local = threading.local()
        self.resp = np.empty((n, self.n_components))
        """Responsibilities (N, K) of the last E-step."""

    @property
    def centred(self) -> F64:
        """The centred samples (N, D), a view."""
        return self.x1[:, : self.n_features]

    def close(self) -> None:
        """Stop the worker threads."""
        if self._pool is not None:
            self._pool.shutdown(wait=True)
            self._pool = None

    def __enter__(self) -> FullEM:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _buffers(self) -> _Buffers:
        buf: _Buffers | None = getattr(self._local, "buf", None)
        if buf is None:
            n = self.n_samples
            buf = _Buffers(min(_BLOCK, n), min(_CHUNK, n), self.n_components, self.n_features)
            self._local.buf = buf
        return buf

    def _map(
        self, work: Callable[[tuple[int, int]], tuple[float, F64 | None]]
    ) -> tuple[float, F64]:
        results: Iterator[tuple[float, F64 | None]] = (
            map(work, self._chunks) if self._pool is None else self._pool.map(work, self._chunks)
        )
        total, moments = 0.0, np.zeros(0)
        for i, (part_total, part) in enumerate(results):  # chunk order: thread-count independent
            total += part_total
            if part is not None:
                moments = part if i == 0 else moments.__iadd__(part)
        return total, moments

    def moments(self, resp: F64) -> F64:
        """M-step sums (K', D + 1, D + 1) from responsibilities ``resp`` (N, K'), K' <= K."""
        d, kk = self.n_features, resp.shape[1]

        def work(span: tuple[int, int]) -> tuple[float, F64 | None]:
            lo, hi = span
            rows = self.x1[lo:hi]
            root = np.sqrt(resp[lo:hi])
            b = self._buffers().scaled[: hi - lo]
            out = np.empty((kk, d + 1, d + 1))
            for j in range(kk):
                np.multiply(rows, root[:, j : j + 1], out=b)
                out[j] = b.T @ b  # syrk: symmetric, both triangles filled
            return 0.0, out

        return self._map(work)[1]

    def e_step(self, weights: F64, means: F64, prec_chol: F64, log_det: F64, resp: F64) -> float:
        """E-step at the given parameters: responsibilities into ``resp`` (N, K), in place.

        Parameters
        ----------
        weights : (K,)
        means : (K, D), in the centred frame
        prec_chol : (K, D, D), upper factors ``U_k`` of the precisions
        log_det : (K,), ``log det U_k``
        resp : (N, K), overwritten; responsibilities below ``exp(_LOG_TINY)`` of a row's largest
            are stored as exactly 0 (subnormal numbers would slow every later product).

        Returns
        -------
        float
            ``sum_n log p(x_n)`` (nats) at the given parameters.
        """
        k, d = self.n_components, self.n_features
        stacked = np.empty((d + 1, k * d))
        stacked[:d] = prec_chol.transpose(1, 0, 2).reshape(d, k * d)
        stacked[d] = -np.matmul(means[:, None, :], prec_chol).reshape(k * d)
        const = np.log(weights) + log_det - 0.5 * d * math.log(2.0 * math.pi)

        def work(span: tuple[int, int]) -> tuple[float, F64 | None]:
            buf = self._buffers()
            total = 0.0
            for start in range(span[0], span[1], _BLOCK):
                stop = min(start + _BLOCK, span[1])
                m = stop - start
                y = buf.y[:m]
                np.matmul(self.x1[start:stop], stacked, out=y)
                y3 = y.reshape(m, k, d)
                log_prob = resp[start:stop]
                np.einsum("nkd,nkd->nk", y3, y3, out=log_prob)
                log_prob *= -0.5
                log_prob += const
                top = log_prob.max(axis=1, keepdims=True)
                log_prob -= top
                np.copyto(log_prob, -np.inf, where=log_prob < _LOG_TINY)
                np.exp(log_prob, out=log_prob)
                norm = log_prob.sum(axis=1, keepdims=True)
                log_prob /= norm
                total += float(np.log(norm).sum() + top.sum())
            return total, None

        return self._map(work)[0]

    def m_step(self, resp: F64, reg_covar: float) -> tuple[F64, F64, F64]:
        """``nk`` (K,), means (K, D), covariances (K, D, D) from responsibilities (N, K).

        The M-step of :func:`gesturedata.metrics._gmm_numerics.estimate_parameters`
        (:func:`~gesturedata.metrics._gmm_numerics.full_covariances`: a component whose
        responsibilities are sparse sums over its active rows only), but the other components
        take the blocked moments of all rows, in threads.
        """
        X = self.centred
        d = X.shape[1]
        nk, means = masses_and_means(X, resp)

        def dense_scatter(r: F64) -> F64:
            out: F64 = self.moments(np.ascontiguousarray(r))[:, :d, :d]
            return out

        return nk, means, full_covariances(X, resp, nk, means, reg_covar, dense_scatter)
