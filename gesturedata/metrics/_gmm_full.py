"""Fused EM iteration of a ``full``-covariance Gaussian mixture over cache-sized row blocks.

One pass over the samples per EM iteration: for every block of ``m`` samples the E-step at the
current parameters (log densities, log-sum-exp, responsibilities) and the M-step sums that the
next parameters need are computed while the block is in cache, so no (N, K) or (N, K, D) array
is built and nothing of size N is allocated per iteration.

The samples are held centred with a column of ones appended, ``X1 = [X, 1]`` (N, D + 1), built
once per fit. Per block:

- the whitened residuals of all K components are one matrix product, ``Y = X1_b @ S`` with ``S``
  (D + 1, K*D) stacking ``[[U_1 ... U_K], [-mu_1 U_1 ... -mu_K U_K]]``; the squared Mahalanobis
  distances are the sums of squares of each component's D columns of ``Y`` (the quadratic form as
  one product on whitened data, as scikit-learn computes it one component at a time);
- every sufficient statistic of the M-step is one more product, ``X1_b^T @ (r ⊗ X1_b)`` of shape
  (D + 1, K*(D + 1)), whose K (D + 1) x (D + 1) blocks are ``[[sum r x x^T, sum r x],
  [sum r x^T, sum r]]``: second moments, first moments and masses together.

Threads: the rows are cut into chunks of ``_CHUNK`` samples (a fixed size, so the sums do not
depend on the thread count); ``n_threads`` Python threads take chunks, each calling BLAS single
threaded (the caller limits BLAS with ``threadpoolctl``) on its own buffers. Many small BLAS calls
that each fork and join a BLAS thread team are slow on a loaded machine; one team member per
chunk is not. The per-chunk sums are added in chunk order.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor
from typing import Final

import numpy as np
from numpy.typing import NDArray

__all__ = ["FullEM", "parameters_from_moments"]

F64 = NDArray[np.float64]

_BLOCK: Final = 256
"""Samples per block: residuals (m, K*D) and weighted samples (m, K*(D+1)) of K = 16, D = 56
stay within ~2 MB (fastest of 128-2048 on a Skylake-X core)."""
_CHUNK: Final = 16 * _BLOCK
"""Samples per unit of work of a thread (and per partial sum)."""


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
    """Per-thread work arrays for blocks of ``m`` rows."""

    def __init__(self, m: int, k: int, d: int) -> None:
        self.y = np.empty((m, k * d))
        self.log_prob = np.empty((m, k))
        self.weighted = np.empty((m, k, d + 1))
        self.part = np.empty((d + 1, k * (d + 1)))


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
            buf = _Buffers(min(_BLOCK, self.n_samples), self.n_components, self.n_features)
            self._local.buf = buf
        return buf

    def _map(self, work: Callable[[tuple[int, int]], tuple[float, F64]]) -> tuple[float, F64]:
        results: Iterator[tuple[float, F64]] = (
            map(work, self._chunks) if self._pool is None else self._pool.map(work, self._chunks)
        )
        total, moments = 0.0, None
        for part_total, part in results:  # chunk order: independent of the thread count
            total += part_total
            moments = part if moments is None else moments.__iadd__(part)
        assert moments is not None
        k, d = self.n_components, self.n_features
        return total, moments.reshape(d + 1, k, d + 1).transpose(1, 0, 2)

    def _accumulate(self, buf: _Buffers, resp: F64, xb: F64, out: F64 | None) -> F64:
        m, k = resp.shape
        w = buf.weighted[:m]
        np.multiply(resp[:, :, None], xb[:, None, :], out=w)
        if out is None:
            out = xb.T @ w.reshape(m, k * (self.n_features + 1))
            return out
        np.matmul(xb.T, w.reshape(m, -1), out=buf.part)
        out += buf.part
        return out

    def moments(self, resp: F64) -> F64:
        """M-step sums (K, D + 1, D + 1) from responsibilities ``resp`` (N, K); see the module."""

        def work(span: tuple[int, int]) -> tuple[float, F64]:
            buf = self._buffers()
            out = None
            for start in range(span[0], span[1], _BLOCK):
                stop = min(start + _BLOCK, span[1])
                out = self._accumulate(buf, resp[start:stop], self.x1[start:stop], out)
            assert out is not None
            return 0.0, out

        return self._map(work)[1]

    def e_step_moments(
        self, weights: F64, means: F64, prec_chol: F64, log_det: F64
    ) -> tuple[float, F64]:
        """E-step at the given parameters fused with the M-step sums of its responsibilities.

        Parameters
        ----------
        weights : (K,)
        means : (K, D), in the centred frame
        prec_chol : (K, D, D), upper factors ``U_k`` of the precisions
        log_det : (K,), ``log det U_k``

        Returns
        -------
        total_log_likelihood : float
            ``sum_n log p(x_n)`` (nats) at the given parameters.
        moments : ndarray (K, D + 1, D + 1)
            ``[[sum r x x^T, sum r x], [sum r x^T, sum r]]`` of every component.
        """
        k, d = self.n_components, self.n_features
        stacked = np.empty((d + 1, k * d))
        stacked[:d] = prec_chol.transpose(1, 0, 2).reshape(d, k * d)
        stacked[d] = -np.matmul(means[:, None, :], prec_chol).reshape(k * d)
        const = np.log(weights) + log_det - 0.5 * d * math.log(2.0 * math.pi)

        def work(span: tuple[int, int]) -> tuple[float, F64]:
            buf = self._buffers()
            total, out = 0.0, None
            for start in range(span[0], span[1], _BLOCK):
                stop = min(start + _BLOCK, span[1])
                m = stop - start
                xb = self.x1[start:stop]
                y = buf.y[:m]
                np.matmul(xb, stacked, out=y)
                y3 = y.reshape(m, k, d)
                log_prob = buf.log_prob[:m]
                np.einsum("nkd,nkd->nk", y3, y3, out=log_prob)
                log_prob *= -0.5
                log_prob += const
                top = log_prob.max(axis=1, keepdims=True)
                log_prob -= top
                np.exp(log_prob, out=log_prob)
                norm = log_prob.sum(axis=1, keepdims=True)
                log_prob /= norm
                total += float(np.log(norm).sum() + top.sum())
                out = self._accumulate(buf, log_prob, xb, out)
            assert out is not None
            return total, out

        return self._map(work)


def parameters_from_moments(moments: F64, reg_covar: float) -> tuple[F64, F64, F64]:
    """``nk`` (K,), means (K, D) and covariances (K, D, D) from :class:`FullEM` moments.

    ``nk`` has ``10 * eps`` added (as scikit-learn); covariances are ``sum r x x^T / nk - mu mu^T``
    symmetrised, with ``reg_covar`` on the diagonal.
    """
    d = moments.shape[1] - 1
    nk = moments[:, d, d] + 10.0 * np.finfo(np.float64).eps
    means = moments[:, d, :d] / nk[:, None]
    second = moments[:, :d, :d]
    cov = second + second.transpose(0, 2, 1)
    cov *= 0.5 / nk[:, None, None]
    cov -= means[:, :, None] * means[:, None, :]
    cov[:, np.arange(d), np.arange(d)] += reg_covar
    return nk, means, cov
