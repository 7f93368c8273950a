"""ISO 2631-1 ``W_k``-weighted RMS of the nonlinear quarter car's sprung-mass acceleration.

The linear quarter car filters its road through the augmented vehicle + ``W_k`` system, exact
for the first-order-hold road (:func:`app.engine.simulate.pack_weighted_coefficients`). The
nonlinear car has no such linear system, so here the filter is driven by the acceleration
*samples* ``a_k = z1''(t_k)`` that the simulator computes, held linearly between samples (a
first-order hold of the acceleration), and discretized exactly for that input: with the 8-state
realization ``q' = A q + B a``, ``a_w = C q`` of :func:`app.engine.iso2631.wk_state_space`, the
``10 x 10`` matrix exponential of ``[[A dt, B dt, 0], [0, 0, 1], [0, 0, 0]]`` gives::

    q[k+1] = Φ q[k] + γ0 a[k] + γ1 a[k+1],        a_w[k] = C q[k],  q[0] = 0

so ``a_w`` at the samples is the analog filter's response to the piecewise-linear acceleration,
to rounding (``scipy.signal.lsim`` of the same state space with ``interp=True`` computes the
same thing). The filter starts at rest at ``t = 0``, where the car is at rest in static
equilibrium (``a_0 = 0``), as the linear route's does.

Error against the exact weighted acceleration of the continuous response (what the linear
route computes): the hold replaces ``a(t)`` by its chord, off by
``+(t - t_k)(t_k+1 - t)·a''/2`` (mean ``+dt²·a''/12``), so ``a_w`` is off by
``+(dt²/12)·a_w''`` and the mean square by ``2·(dt²/12)·<a_w·a_w''> = -(dt²/6)·<a_w'²>``: the
RMS is low by the relative amount ``(dt²/12)·<a_w'²>/<a_w²>`` (``O(dt²)``; ``<a_w'²>/<a_w²>``
is the weighted response's mean square frequency). On the paper's car and road that is 2.5e-4
at ``dt = 1e-3`` and 6.2e-5 at ``5e-4`` (measured against the linear kernel in the linear limit,
tests/test_nonlinear_weighted.py).

:class:`WkFilter` is the filter as a small state per variant (``(B, 8)`` plus the last sample)
fed in chunks of samples, so a caller can bound its memory; :func:`weighted_in_chunks` runs a
simulator over a large batch in chunks of variants, so that the acceleration histories it needs
are never held for the whole batch at once.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import replace
from typing import Any, Final

import numba
import numpy as np
from numba import njit, prange
from numpy.typing import ArrayLike, NDArray

from app.engine.iso2631 import wk_state_space
from app.engine.linalg import expm_batched
from app.engine.nonlinear._elements import Damper, Elements, Stop
from app.engine.quarter_car import QuarterCarParams
from app.engine.simulate import SimulationResult, merge_results
from app.engine.threads import single_blas_thread

__all__ = ["CHUNK_BYTES", "WkFilter", "weighted_in_chunks", "wk_foh"]

FloatArray = NDArray[np.float64]

#: The most bytes of acceleration history one chunk of variants holds (``chunk x N x 8``).
CHUNK_BYTES: Final[int] = 32 * 2**20
_W: Final[int] = 8  # variants per SIMD block of the filter kernel


@functools.lru_cache(maxsize=16)
def wk_foh(dt: float) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, NDArray[np.int64]]:
    """The exact FOH discretization of ``W_k`` at step ``dt`` [s] (module docstring):
    ``Φ`` (8, 8), ``γ0`` (8,), ``γ1`` (8,), ``C`` (8,) and, per row of ``Φ``, the number of its
    leading columns that can be nonzero (``Φ`` is block lower triangular, as ``A``: the four
    cascaded sections). Read-only arrays (cached per ``dt``)."""
    A, B, C, D = wk_state_space()
    if D != 0.0:
        raise AssertionError("W_k must be strictly proper")
    M = np.zeros((1, 10, 10))
    M[0, :8, :8] = A * dt
    M[0, :8, 8] = B * dt
    M[0, 8, 9] = 1.0
    with single_blas_thread():
        E = expm_batched(M)[0]
    phi = np.ascontiguousarray(E[:8, :8])
    g1 = E[:8, 9].copy()
    g0 = E[:8, 8] - g1
    # the sparsity of A's block structure (every block below the diagonal may fill in)
    blocks = np.array([2 * (r // 2) + 2 for r in range(8)], dtype=np.int64)
    if np.any([np.any(phi[r, blocks[r] :] != 0.0) for r in range(8)]):
        raise AssertionError("W_k's realization is not block lower triangular")
    out = (phi, g0, g1, np.ascontiguousarray(C, dtype=np.float64), blocks)
    for a in out:
        a.flags.writeable = False
    return out


@njit(cache=True, nogil=True, parallel=True, fastmath={"contract"})
def _wk_update(acc, phi, g0, g1, cw, ncol, q, last, started, out):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """Feed the samples ``acc`` (B, n) into the filters of state ``q`` (B, 8) whose previous
    sample is ``last`` (B,) (``started``: whether one was fed; else the state is at rest at the
    first sample), adding each sample's ``a_w²`` into ``out`` (B,)."""
    B, n = acc.shape
    W = _W
    n_blocks = (B + W - 1) // W
    for blk in prange(n_blocks):
        b0 = blk * W
        nv = min(W, B - b0)
        Q = np.zeros((8, W))
        QN = np.empty((8, W))
        AP = np.zeros(W)
        A = np.zeros(W)
        S = np.zeros(W)
        for j in range(nv):
            for r in range(8):
                Q[r, j] = q[b0 + j, r]
            AP[j] = last[b0 + j]
            S[j] = out[b0 + j]  # one running sum: the same order however the record is cut
        for k in range(n):
            for j in range(nv):
                A[j] = acc[b0 + j, k]
            if started or k > 0:
                for r in range(8):
                    for j in range(W):
                        QN[r, j] = g0[r] * AP[j] + g1[r] * A[j]
                    for c in range(ncol[r]):
                        p = phi[r, c]
                        for j in range(W):
                            QN[r, j] += p * Q[c, j]
                for r in range(8):
                    for j in range(W):
                        Q[r, j] = QN[r, j]
            for j in range(W):
                y = 0.0
                for r in range(8):
                    y += cw[r] * Q[r, j]
                S[j] += y * y
                AP[j] = A[j]
        for j in range(nv):
            for r in range(8):
                q[b0 + j, r] = Q[r, j]
            last[b0 + j] = AP[j]
            out[b0 + j] = S[j]


class WkFilter:
    """The ``W_k`` filters of ``B`` acceleration records sampled at ``dt`` [s], at rest before
    the first sample; feed them the records in consecutive chunks of samples with
    :meth:`update` (``(B, n)`` each), read the sum of squares of the weighted samples so far
    (:attr:`sum_of_squares`, (B,) [m²/s⁴]) or their RMS (:meth:`rms`). The result does not
    depend on how the record is cut into chunks, nor on the thread count (bitwise)."""

    def __init__(self, n_variants: int, dt: float) -> None:
        self.phi, self.g0, self.g1, self.cw, self.ncol = wk_foh(float(dt))
        self.state = np.zeros((n_variants, 8))
        self.last = np.zeros(n_variants)
        self.sum_of_squares = np.zeros(n_variants)
        self.samples = 0

    def update(self, acc: ArrayLike, threads: int | None = None) -> None:
        """Feed the next samples ``acc`` (B, n) [m/s²], on ``threads`` numba threads (None:
        numba's current count)."""
        a = np.ascontiguousarray(acc, dtype=np.float64)
        if a.ndim != 2 or a.shape[0] != self.state.shape[0]:
            raise ValueError(f"acc must have shape ({self.state.shape[0]}, n), got {a.shape}")
        if a.shape[1] == 0:
            return
        previous = numba.get_num_threads()
        n = previous if threads is None else threads
        if n != previous:
            numba.set_num_threads(n)
        try:
            _wk_update(
                a, self.phi, self.g0, self.g1, self.cw, self.ncol, self.state, self.last,
                self.samples > 0, self.sum_of_squares,
            )  # fmt: skip
        finally:
            if n != previous:
                numba.set_num_threads(previous)
        self.samples += a.shape[1]

    def rms(self) -> FloatArray:
        """The RMS of the weighted acceleration over the samples fed so far [m/s²]."""
        return np.sqrt(self.sum_of_squares / max(self.samples, 1))


def weighted_rms_of(acc: ArrayLike, dt: float) -> FloatArray:
    """The ``W_k``-weighted RMS [m/s²] (B,) of the acceleration records ``acc`` (B, N) sampled
    at ``dt`` [s] from rest (module docstring)."""
    a = np.atleast_2d(np.asarray(acc, dtype=np.float64))
    f = WkFilter(a.shape[0], dt)
    f.update(a)
    return f.rms()


def chunk_variants(n_steps: int) -> int:
    """Variants per chunk so that one chunk's acceleration history stays within
    :data:`CHUNK_BYTES` (at least 32: one lane block of the simulators)."""
    return max(32, CHUNK_BYTES // (8 * max(1, n_steps)) // 32 * 32)


def _take(a: ArrayLike, sl: slice, B: int) -> ArrayLike:
    arr = np.asarray(a)
    return arr[sl] if arr.ndim == 1 and arr.shape[0] == B else a


def weighted_in_chunks(
    simulate: Callable[..., SimulationResult],
    params: QuarterCarParams,
    road: ArrayLike,
    dt: float,
    elements: Elements,
    chunk: int,
    **kw: Any,
) -> SimulationResult:
    """``simulate(params, road, dt, elements, **kw)`` over the batch in chunks of ``chunk``
    variants, merged (:func:`~app.engine.simulate.merge_results`: as one call, since every
    variant's result depends on its own data only): the per-variant values (the parameters, the
    elements' rates and clearances, ``g``, ``road_index``, ``road_scale``) are sliced."""
    B = len(params)
    parts = []
    for i in range(0, B, chunk):
        sl = slice(i, min(B, i + chunk))
        p = QuarterCarParams(*(getattr(params, f)[sl] for f in ("m1", "m2", "k1", "c1", "k2")))
        el = _slice_elements(elements, sl, B)
        args = {
            k: (_take(v, sl, B) if k in ("g", "road_index", "road_scale") and v is not None else v)
            for k, v in kw.items()
        }
        parts.append(simulate(p, road, dt, el, **args))
    return merge_results(parts)


def _slice_elements(elements: Elements, sl: slice, B: int) -> Elements:
    """The elements of variants ``sl`` of a batch of ``B`` (per-variant arrays sliced)."""
    damper: Damper | None = elements.damper
    if damper is not None:

        def cut(a: FloatArray) -> FloatArray:
            return np.asarray(_take(a, sl, B), dtype=np.float64)

        damper = replace(
            damper,
            compression=cut(damper.compression),
            rebound=cut(damper.rebound),
            d_compression=cut(damper.d_compression),
            d_rebound=cut(damper.d_rebound),
        )

    def stop(s: Stop | None) -> Stop | None:
        return None if s is None else Stop(np.asarray(_take(s.clearance, sl, B)), s.table)

    return Elements(
        tire=elements.tire,
        damper=damper,
        bump_stop=stop(elements.bump_stop),
        rebound_stop=stop(elements.rebound_stop),
    )
