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
def wk_foh(dt: float) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """The exact FOH discretization of ``W_k`` at step ``dt`` [s] (module docstring):
    ``Φ`` (8, 8), ``γ0`` (8,), ``γ1`` (8,), ``C`` (8,). ``Φ`` is block lower triangular, as
    ``A`` (the four cascaded sections), which the filter kernel's code relies on: checked here.
    Read-only arrays (cached per ``dt``)."""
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
    if any(np.any(phi[r, 2 * (r // 2) + 2 :] != 0.0) for r in range(8)):
        raise AssertionError("W_k's realization is not block lower triangular")
    out = (phi, g0, g1, np.ascontiguousarray(C, dtype=np.float64))
    for a in out:
        a.flags.writeable = False
    return out


@njit(cache=True, nogil=True, parallel=True, fastmath={"contract"})
def _wk_update(acc, phi, g0, g1, cw, q, last, started, out):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """Feed the samples ``acc`` (B, n) into the filters of state ``q`` (B, 8) whose previous
    sample is ``last`` (B,) (``started``: whether one was fed; else the state is at rest at the
    first sample), adding each sample's ``a_w²`` to the running sums ``out`` (B,).

    Straight-line code over blocks of ``_W`` variants (the inner loop over a block's lanes is
    vectorized): ``Φ``'s block lower triangular pattern (:func:`wk_foh` checks it) is written
    out, ``p<r><c> = Φ[r, c]``, ``a<r> = γ0[r]``, ``h<r> = γ1[r]``, ``c<r> = C[r]``."""
    B, n = acc.shape
    W = _W
    p00 = phi[0, 0]
    p01 = phi[0, 1]
    a0 = g0[0]
    h0 = g1[0]
    c0 = cw[0]
    p10 = phi[1, 0]
    p11 = phi[1, 1]
    a1 = g0[1]
    h1 = g1[1]
    c1 = cw[1]
    p20 = phi[2, 0]
    p21 = phi[2, 1]
    p22 = phi[2, 2]
    p23 = phi[2, 3]
    a2 = g0[2]
    h2 = g1[2]
    c2 = cw[2]
    p30 = phi[3, 0]
    p31 = phi[3, 1]
    p32 = phi[3, 2]
    p33 = phi[3, 3]
    a3 = g0[3]
    h3 = g1[3]
    c3 = cw[3]
    p40 = phi[4, 0]
    p41 = phi[4, 1]
    p42 = phi[4, 2]
    p43 = phi[4, 3]
    p44 = phi[4, 4]
    p45 = phi[4, 5]
    a4 = g0[4]
    h4 = g1[4]
    c4 = cw[4]
    p50 = phi[5, 0]
    p51 = phi[5, 1]
    p52 = phi[5, 2]
    p53 = phi[5, 3]
    p54 = phi[5, 4]
    p55 = phi[5, 5]
    a5 = g0[5]
    h5 = g1[5]
    c5 = cw[5]
    p60 = phi[6, 0]
    p61 = phi[6, 1]
    p62 = phi[6, 2]
    p63 = phi[6, 3]
    p64 = phi[6, 4]
    p65 = phi[6, 5]
    p66 = phi[6, 6]
    p67 = phi[6, 7]
    a6 = g0[6]
    h6 = g1[6]
    c6 = cw[6]
    p70 = phi[7, 0]
    p71 = phi[7, 1]
    p72 = phi[7, 2]
    p73 = phi[7, 3]
    p74 = phi[7, 4]
    p75 = phi[7, 5]
    p76 = phi[7, 6]
    p77 = phi[7, 7]
    a7 = g0[7]
    h7 = g1[7]
    c7 = cw[7]
    n_blocks = (B + W - 1) // W
    for blk in prange(n_blocks):
        b0 = blk * W
        nv = min(W, B - b0)
        Q = np.zeros((8, W))
        AP = np.zeros(W)
        S = np.zeros(W)
        A = np.zeros(W)
        for j in range(nv):
            for r in range(8):
                Q[r, j] = q[b0 + j, r]
            AP[j] = last[b0 + j]
            S[j] = out[b0 + j]
        for k in range(n):
            for j in range(nv):
                A[j] = acc[b0 + j, k]
            step = started or k > 0
            for j in range(W):
                u0 = AP[j]
                u1 = A[j]
                x0 = Q[0, j]
                x1 = Q[1, j]
                x2 = Q[2, j]
                x3 = Q[3, j]
                x4 = Q[4, j]
                x5 = Q[5, j]
                x6 = Q[6, j]
                x7 = Q[7, j]
                if step:
                    y0 = (a0 * u0 + h0 * u1) + (p00 * x0 + p01 * x1)
                    y1 = (a1 * u0 + h1 * u1) + (p10 * x0 + p11 * x1)
                    y2 = (a2 * u0 + h2 * u1) + (p20 * x0 + p21 * x1 + p22 * x2 + p23 * x3)
                    y3 = (a3 * u0 + h3 * u1) + (p30 * x0 + p31 * x1 + p32 * x2 + p33 * x3)
                    y4 = (a4 * u0 + h4 * u1) + (
                        p40 * x0 + p41 * x1 + p42 * x2 + p43 * x3 + p44 * x4 + p45 * x5
                    )
                    y5 = (a5 * u0 + h5 * u1) + (
                        p50 * x0 + p51 * x1 + p52 * x2 + p53 * x3 + p54 * x4 + p55 * x5
                    )
                    y6 = (a6 * u0 + h6 * u1) + (
                        p60 * x0
                        + p61 * x1
                        + p62 * x2
                        + p63 * x3
                        + p64 * x4
                        + p65 * x5
                        + p66 * x6
                        + p67 * x7
                    )
                    y7 = (a7 * u0 + h7 * u1) + (
                        p70 * x0
                        + p71 * x1
                        + p72 * x2
                        + p73 * x3
                        + p74 * x4
                        + p75 * x5
                        + p76 * x6
                        + p77 * x7
                    )
                    x0 = y0
                    Q[0, j] = y0
                    x1 = y1
                    Q[1, j] = y1
                    x2 = y2
                    Q[2, j] = y2
                    x3 = y3
                    Q[3, j] = y3
                    x4 = y4
                    Q[4, j] = y4
                    x5 = y5
                    Q[5, j] = y5
                    x6 = y6
                    Q[6, j] = y6
                    x7 = y7
                    Q[7, j] = y7
                w = c0 * x0 + c1 * x1 + c2 * x2 + c3 * x3 + c4 * x4 + c5 * x5 + c6 * x6 + c7 * x7
                S[j] += w * w
                AP[j] = u1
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
        self.phi, self.g0, self.g1, self.cw = wk_foh(float(dt))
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
                a, self.phi, self.g0, self.g1, self.cw, self.state, self.last,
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
