"""The numba kernel of the piecewise-linear quarter car: exact steps per regime, events located.

With a unilateral tire, a bilinear or table damper (or a degressive one with zero degressivity)
and stops, the suspension force is piecewise linear in the state: the working space ``s`` and
the relative velocity ``v`` each lie in a *segment* between consecutive knots of the stops' and
the damper's hinge forms (collinear table points are no knots), and the tire is on or off the
road. Within such a *regime* ``r`` the quarter car is a linear system: the suspension force
``F = K_r·s + C_r·v + F0_r`` (``K_r = k1`` + the stops' slope on the segment, ``C_r`` the
damper's, ``F0_r`` their hinge constants), the tire force ``k2·(ξ - z2)`` (on) or ``-W`` (off).
Its exact first-order-hold step over a sample interval, ``x+ = Φ_r x + γ0_r ξ_k + γ1_r ξ_k+1 +
δ_r``, is computed once per variant and regime, on its first use (Taylor series on the columns of
the 7-state augmented system ``[x, ξ, ξ', 1]`` at ``h/2^s`` with ``h·ρ_r/2^s <= 1/2``, to the
term bound 2^-53, squared ``s`` times; ``ρ_r = sqrt((K_r + k2)·(1/m1 + 1/m2)) + C_r·(1/m1 +
1/m2)`` bounds the regime's rates).

Per sample interval, for every lane of a chunk of LANES variants:

* **the exact step** of the lane's regime is taken (a vector loop over the lanes, each with its
  regime's coefficients); it is kept when the end state lies in the same regime and no
  *switching function* of the regime's boundaries (the distance ``d`` to each knot of ``s`` and
  ``v`` bounding its segments, ``±`` the contact force before the clip) can have left it in
  between: the cubic Hermite interpolant of ``d`` from its exact values and slopes at both
  ends has its Bézier control points ``d0 + h·d0'/3`` and ``d1 - h·d1'/3`` above the margin
  ``h·(|d0'| + |d1'|)·(h·ρ_r)³/24`` (the convex hull property: the interpolant then stays above
  it). The interpolant's error is ``h⁴/384·max|d⁗|`` and ``|d⁗| <~ ρ_r³·|d'|``: the margin
  is eight times that estimate (an estimate, not a proof; what a shallower graze would miss is
  a force of a slope change times a depth below the margin for less than a step).
* **an event step** otherwise, for that lane alone: the interval in pieces, each in its
  regime, cut at the first root of a boundary's cubic Hermite interpolant in the piece (on
  its monotone pieces by Newton's method from the regula falsi point, kept in the bracket, to
  1e-14 of its scale; the interval is one monotone piece, without the derivative's roots
  computed, when the derivative has one sign at both ends and its vertex outside); the regime
  is switched across that boundary and the rest of the interval taken alike. The root's error
  (``O(h⁴)``) enters the state only at second order, since every element force is continuous
  at its knots. A piece's states lie on its regime's own trajectory: from the piece's start
  ``p`` at ``t_p`` that is the solution of a linear ODE with a linear road (the augmented
  system), smooth, and on ``[t_p, t_p + h]`` it is the quintic Hermite interpolant of ``p``
  and the *anchor* ``q`` (the regime's exact step over a whole ``h`` from ``p``, the road
  continued at its slope past the interval's end; for the first piece the exact step already
  taken) with their first and second derivatives from the regime's dynamics, to
  ``h⁶/46080·max|x⁽⁶⁾|``. The piece's end at ``h`` (the first piece's: the anchor itself) and
  its cut are points of that interpolant: a 4×4 step and a few dozen independent operations
  in place of a latency-bound Taylor series. In a regime with ``h·ρ_r`` above
  :data:`HR_QUINTIC` (the stop table's last, steep segment) they are Taylor series instead
  (terms to the bound 2^-53, substeps of ``h·ρ_r <= 1/2``).

The error is rounding, grazes shallower than the margin and the quintic interpolant's error
at the event steps' cuts and ends: ``h⁶/46080·max|x⁽⁶⁾|``, about ``(h·ρ_r)⁶/46080`` of the
state's variation scale ``|x'|/ρ_r`` since ``|x⁽⁶⁾| <~ ρ_r⁵·|x'|`` (the paper car's regimes,
``h·ρ_r`` 0.09-0.34: 1e-11 to 3.4e-8; measured against ``expm`` on random states 1e-12 to 1e-8
of ``max|x'|/ρ_r``, the error itself 0.9-1.15 times the ``max|x⁽⁶⁾|`` bound), where Taylor
series are exact to rounding. Against the Taylor series on every piece, on the class-E road of
``benchmarks/bench_nonlinear.py`` (64 variants, 10^4 samples): the histories within 2.3e-10 of
each output's range, the extremes within 8e-11. tests/test_nonlinear.py measures the error
against ``solve_ivp`` (DOP853, rtol 1e-10, restarted at every sample) on lift-off roads that
hit both stops: every output's extremes within 1e-8 of its range (measured 4e-12 to 9e-10,
as with Taylor series: the reference's own error), the histories within 1e-5 (measured 1.4e-8
at most). With every element out of reach the regime never changes and the step is the linear
quarter car's exact FOH step to rounding (2e-13 of the range against
:func:`app.engine.simulate.simulate`). On the class-E road about 5 % of the intervals are
event steps, nearly all with one boundary crossed.

Every lane is computed by the same code from its own data only (a vector loop computes each
lane as the scalar code would), so a variant's result does not depend on the batch it is in,
its lane nor the thread count (the driver runs disjoint chunk ranges in threads and merges the
envelopes in batch order).

Around the steps, per sample: the lanes' outputs are stored into a *time block* of
:data:`BLOCK_T` samples, folded into the reductions when it is full (:func:`_fold_block`: per
group of lanes one loop over the block's samples with the running maxima, minima and sums of
squares in vector registers, the first sample of an extreme looked up only in the blocks that
raised it; the same element operations in the same order as a fold at every sample, so the
same bits) and into the envelopes (:func:`_envelope_block`: four samples at a time, the lanes
in order); the event lanes are the set bits of one vector comparison of the lanes' ``_OK``
row (:func:`_event_lanes`), none scanned when there are none; the road height is one load
when every lane of the chunk is on the same road row at the same scale (one road for the
batch), a gather otherwise.

:func:`regime_kernel` allocates the work arrays and runs the loops in :func:`_run_chunks`; that
and every helper are compiled without numba's reference counting (:data:`_NO_NRT`: they
allocate nothing), so that a helper's array arguments cost no atomic increment and decrement
per call (on the event path ~30 of them per event, about half its time); the re-entry into a
regime is inlined and starts its knot searches from the lane's last segments. On the
benchmark's class-E road a call of B = 256 variants over 10^4 samples takes 50-58 ms (median
of 31) on one core at a load average of 3-4 (the reductions, the dispatch and the road at every
sample: 56-65 ms; the two alternating in one process, paired median 1.12-1.14 times faster,
three runs; of that the block fold 2-5 %, the event lane mask 5-6 %, the road's single load
1-5 %); ~22 ms of it are the event steps (~0.17 µs each; ~7 ms of that the root search) and ~4
ms the re-entry into the new regime (the docstring of ``benchmarks/bench_nonlinear.py`` has the
profile). With the envelopes the call takes ~5 ms more (~15 ms with a lane-by-lane fold at
every sample); with the histories ~17 ms more, the writing of the (5, B, N) array (a
block-wise write of each lane's samples gains nothing).
"""

from __future__ import annotations

import math
from typing import Any, Final

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic

from app.engine.simulate import LANES

#: Coefficients of one regime: ``Φ`` (16, row-major), ``γ0`` (4), ``γ1`` (4), ``δ`` (4).
N_RC: Final[int] = 28
#: Further per-regime values (:func:`_regime_info`).
N_INFO: Final[int] = 13
#: Outputs, in the order of :data:`app.engine.nonlinear._simulate.OUTPUTS`.
N_OUT: Final[int] = 5
#: Rows of the lane outputs ``Y``: acceleration, tire force, working space, road holding,
#: contact force, relative velocity, suspension force, relative acceleration, the raw contact
#: force (before the tire's clip).
NY: Final[int] = 9
#: Most pieces of one event step (beyond, the rest of the interval is one piece).
MAX_PIECES: Final[int] = 64
#: An event step's pieces in a regime with ``h·ρ_r`` up to this lie on the quintic Hermite
#: interpolant (error estimate ``(h·ρ_r)^6/46080`` of ``|x'|/ρ_r``: 3.4e-7 at 1/2), beyond on
#: the Taylor series: the stop table's last segment, ``h·ρ_r`` 0.7-0.85 for the paper car, where
#: the quintic misses tests/test_nonlinear_steep.py's extremes by 1.6e-5 of the range.
HR_QUINTIC: Final[float] = 0.5
_FASTMATH = {"contract"}
#: numba's option for code that allocates no array: no reference counting, so passing an array
#: to a helper costs no atomic increment and decrement (every function here but
#: :func:`regime_kernel`, which allocates the work arrays).
_NO_NRT: Final[dict[str, Any]] = {"_nrt": False}
_FAR = 1.0e30
#: ``1/n`` (a constant of the compiled code: no division in the Taylor loops).
_INV = np.array([0.0] + [1.0 / n for n in range(1, 41)])
#: ``_THR[n]``: the largest ``x`` with ``x^n/n! <= 1.1e-16`` (the Taylor series of a step
#: ``x = σ·ρ`` needs the first ``n`` with ``x <= _THR[n]`` terms).
_THR = np.array(
    [0.0] + [math.exp((math.log(1.1e-16) + math.lgamma(n + 1)) / n) for n in range(1, 41)]
)


@njit(cache=True, nogil=True, fastmath=_FASTMATH, inline="always", **_NO_NRT)
def _rates(K, C, F0, k2t, T0, im1, im2, x0, x1, x2, x3, u, du):  # type: ignore[no-untyped-def]  # pragma: no cover
    """The accelerations ``a1, a2`` of the body and the wheel at state ``x`` and road height
    ``u`` in a regime, and their rates ``j1, j2`` (road rate ``du``): ``x' = (x2, x3, a1, a2)``,
    ``x'' = (a1, a2, j1, j2)``."""
    f = K * (x0 - x1) + C * (x2 - x3) + F0
    tf = k2t * (u - x1) + T0
    a1 = -f * im1
    a2 = (f + tf) * im2
    fp = K * (x2 - x3) + C * (a1 - a2)
    j1 = -fp * im1
    j2 = (fp + k2t * (du - x3)) * im2
    return a1, a2, j1, j2


@njit(cache=True, nogil=True, fastmath=_FASTMATH, inline="always", **_NO_NRT)
def _quintic(p, dp, ddp, q, dq, ddq, h, t):  # type: ignore[no-untyped-def]  # pragma: no cover
    """The quintic Hermite interpolant on ``[0, h]`` of value ``p``, slope ``dp`` and second
    derivative ``ddp`` at 0 and ``q``, ``dq``, ``ddq`` at ``h``, at the fraction ``t`` of
    ``h`` (written from ``p`` and ``q - p``: its rounding is that of the change)."""
    t3 = t * t * t
    b5 = t3 * (10.0 + t * (-15.0 + 6.0 * t))
    b1 = t + t3 * (-6.0 + t * (8.0 - 3.0 * t))
    b4 = t3 * (-4.0 + t * (7.0 - 3.0 * t))
    b2 = 0.5 * t * t + t3 * (-1.5 + t * (1.5 - 0.5 * t))
    b3 = t3 * (0.5 + t * (-1.0 + 0.5 * t))
    return p + (q - p) * b5 + h * (dp * b1 + dq * b4) + (h * h) * (ddp * b2 + ddq * b3)


@njit(cache=True, nogil=True, fastmath=_FASTMATH, inline="always", **_NO_NRT)
def _taylor(K, C, F0, k2t, T0, im1, im2, rho, z, sigma):  # type: ignore[no-untyped-def]  # pragma: no cover
    """Advance the augmented state ``z`` (7,) by ``sigma`` in place: the regime's Taylor series
    in ``m`` substeps of ``sigma·rho/m <= 1/2``, each to the first term ``n`` whose bound
    ``(sigma·rho/m)^n/n!`` is below 1.1e-16 (:data:`_THR`; 15 terms at 1/2): the event step's
    pieces in the regimes too stiff for the quintic interpolant (:data:`HR_QUINTIC`)."""
    m = max(1, int(np.ceil(sigma * rho * 2.0)))
    hs = sigma / m
    hr = hs * rho
    n_terms = 1
    while hr > _THR[n_terms] and n_terms < 40:
        n_terms += 1
    y0, y1, y2, y3, u, du, one = z[0], z[1], z[2], z[3], z[4], z[5], z[6]
    for _ in range(m):
        # the first two terms carry the road and the constants; the others only the state
        f = K * (y0 - y1) + C * (y2 - y3) + F0 * one
        t0 = hs * y2
        t1 = hs * y3
        t2 = hs * (-f * im1)
        t3 = hs * ((f + k2t * (u - y1) + T0 * one) * im2)
        tu = hs * du
        s0, s1, s2, s3 = y0 + t0, y1 + t1, y2 + t2, y3 + t3
        for n in range(2, n_terms + 1):
            c = hs * _INV[n]
            f = K * (t0 - t1) + C * (t2 - t3)
            a3 = (f + k2t * (tu - t1)) * (c * im2)
            tu = 0.0
            t0, t1, t2, t3 = c * t2, c * t3, f * (-c * im1), a3
            s0 += t0
            s1 += t1
            s2 += t2
            s3 += t3
        y0, y1, y2, y3 = s0, s1, s2, s3
        u += hs * du
    z[0], z[1], z[2], z[3], z[4] = y0, y1, y2, y3, u


@njit(cache=True, nogil=True, fastmath=_FASTMATH, **_NO_NRT)
def _regime_coef(K, C, F0, k2t, T0, im1, im2, rho, h, out, E, E2, z, T, D):  # type: ignore[no-untyped-def]  # pragma: no cover
    """The regime's exact FOH step over ``h`` into ``out`` (N_RC,): ``E = exp(M h)`` by Taylor
    series on the columns at ``h/2^s`` (``h·ρ/2^s <= 1/2``; the columns side by side), squared
    ``s`` times."""
    s = 0
    while h * rho > 0.5 * 2.0**s and s < 60:
        s += 1
    hs = h / 2.0**s
    hr = hs * rho
    n_terms = 1
    while hr > _THR[n_terms] and n_terms < 40:
        n_terms += 1
    # the 7 columns' series together (independent chains): E2[:4] the terms' state rows, E's
    # state rows their sums; column 4 starts at ξ = 1, 5 at ξ' = 1, 6 at 1 (the constants)
    for i in range(7):
        for j in range(7):
            E[i, j] = 1.0 if i == j else 0.0
    for j in range(7):
        u = 1.0 if j == 4 else 0.0
        du = 1.0 if j == 5 else 0.0
        one = 1.0 if j == 6 else 0.0
        y0, y1, y2, y3 = E[0, j], E[1, j], E[2, j], E[3, j]
        f = K * (y0 - y1) + C * (y2 - y3) + F0 * one
        E2[0, j] = hs * y2
        E2[1, j] = hs * y3
        E2[2, j] = hs * (-f * im1)
        E2[3, j] = hs * ((f + k2t * (u - y1) + T0 * one) * im2)
        E2[4, j] = hs * du
        E[4, j] += hs * du
    for q in range(4):
        for j in range(7):
            E[q, j] += E2[q, j]
    for n in range(2, n_terms + 1):
        c = hs * _INV[n]
        for j in range(7):
            t0, t1, t2, t3, tu = E2[0, j], E2[1, j], E2[2, j], E2[3, j], E2[4, j]
            f = K * (t0 - t1) + C * (t2 - t3)
            a3 = (f + k2t * (tu - t1)) * (c * im2)
            E2[0, j] = c * t2
            E2[1, j] = c * t3
            E2[2, j] = f * (-c * im1)
            E2[3, j] = a3
            E2[4, j] = 0.0
            E[0, j] += c * t2
            E[1, j] += c * t3
            E[2, j] += f * (-c * im1)
            E[3, j] += a3
    for _ in range(s):
        for i in range(7):
            for j in range(7):
                acc = 0.0
                for q in range(7):
                    acc += E[i, q] * E[q, j]
                E2[i, j] = acc
        for i in range(7):
            for j in range(7):
                E[i, j] = E2[i, j]
    inv_h = 1.0 / h
    for i in range(4):
        for j in range(4):
            out[4 * i + j] = E[i, j]
        out[16 + i] = E[i, 4] - E[i, 5] * inv_h
        out[20 + i] = E[i, 5] * inv_h
        out[24 + i] = E[i, 6]


@njit(cache=True, nogil=True, fastmath=_FASTMATH, inline="always", **_NO_NRT)
def _segment(knots, n, x, i):  # type: ignore[no-untyped-def]  # pragma: no cover
    """The number of the ``n`` ascending ``knots`` below ``x`` (the segment of ``x``), searched
    from segment ``i`` (any of ``0..n``; the lane's last one is usually it or a neighbour)."""
    while i > 0 and x <= knots[i - 1]:
        i -= 1
    while i < n and x > knots[i]:
        i += 1
    return i


@njit(cache=True, nogil=True, fastmath=_FASTMATH, inline="always", **_NO_NRT)
def _dist(lo_s, hi_s, lo_v, hi_v, ts, s, v, raw, vp, ap, rawp, Dv, Dp):  # type: ignore[no-untyped-def]  # pragma: no cover
    """The distances ``Dv`` (5,) of a state to its regime's boundaries (the knots ``lo_s``,
    ``hi_s`` of ``s`` and ``lo_v``, ``hi_v`` of ``v`` bounding its segments, ``∓_FAR`` if
    none; the tire's contact on side ``ts``: +1 on, -1 off, 0 linear), positive inside, and
    their rates ``Dp``; ``vp``, ``ap``, ``rawp``: the rates of ``s``, ``v`` and the raw
    contact force ``raw``. Absent boundaries are ``_FAR`` away at rate 0."""
    Dv[0] = s - lo_s
    Dp[0] = vp if lo_s > -_FAR else 0.0
    Dv[1] = hi_s - s
    Dp[1] = -vp if hi_s < _FAR else 0.0
    Dv[2] = v - lo_v
    Dp[2] = ap if lo_v > -_FAR else 0.0
    Dv[3] = hi_v - v
    Dp[3] = -ap if hi_v < _FAR else 0.0
    Dv[4] = ts * raw if ts != 0.0 else _FAR
    Dp[4] = ts * rawp


@njit(cache=True, nogil=True, fastmath=_FASTMATH, inline="always", **_NO_NRT)
def _first_root(d0, p0, d1, p1, h):  # type: ignore[no-untyped-def]  # pragma: no cover
    """The first ``t`` in ``[0, 1]`` (fraction of ``h``) where the cubic Hermite interpolant of
    values ``d0 >= 0, d1`` and slopes ``p0, p1`` reaches 0, 2.0 if it stays above: its monotone
    pieces between the roots of its derivative, the first that ends at or below 0 searched by
    Newton's method from the regula falsi point, kept in the bracket (bisection where a step
    leaves it), to 1e-14 of its scale (a root's error enters the result at second order: the
    element forces are continuous)."""
    c3 = 2.0 * (d0 - d1) + h * (p0 + p1)
    c2 = 3.0 * (d1 - d0) - h * (2.0 * p0 + p1)
    c1 = h * p0
    if d0 <= 0.0:
        # on the boundary: leaving at once if the first nonzero derivative points outside
        lead = c1 if c1 != 0.0 else (c2 if c2 != 0.0 else c3)
        if lead <= 0.0:
            return 0.0
    # the critical points in (0, 1): 3 c3 t^2 + 2 c2 t + c1 = 0
    e1 = 2.0
    e2 = 2.0
    qa = 3.0 * c3
    g1 = qa + 2.0 * c2 + c1  # the derivative at 1
    if c1 * g1 > 0.0 and (c2 * c3 >= 0.0 or abs(c2) >= abs(qa)):
        # the derivative keeps its sign at both ends and has its vertex outside (0, 1): no
        # critical point inside
        pass
    elif qa != 0.0:
        disc = c2 * c2 - qa * c1
        if disc >= 0.0:
            sq = np.sqrt(disc)
            r1 = (-c2 - sq) / qa
            r2 = (-c2 + sq) / qa
            e1, e2 = min(r1, r2), max(r1, r2)
    elif c2 != 0.0:
        e1 = -c1 / (2.0 * c2)
    lo = 0.0
    glo = d0
    for j in range(3):
        hi = e1 if j == 0 else (e2 if j == 1 else 1.0)
        if hi <= lo or hi > 1.0:
            continue
        ghi = ((c3 * hi + c2) * hi + c1) * hi + d0
        if ghi <= 0.0:
            a, fa, bb, fb = lo, glo, hi, ghi
            tol = 1.0e-14 * (abs(d0) + abs(d1) + h * (abs(p0) + abs(p1)))
            t = (a * fb - bb * fa) / (fb - fa)
            for _ in range(60):
                if bb - a <= 1.0e-13 or fa - fb <= tol:
                    break
                if not (t > a and t < bb):
                    t = 0.5 * (a + bb)
                ft = ((c3 * t + c2) * t + c1) * t + d0
                if abs(ft) <= tol:
                    return t
                if ft <= 0.0:
                    bb, fb = t, ft
                else:
                    a, fa = t, ft
                t = t - ft / ((3.0 * c3 * t + 2.0 * c2) * t + c1)
            return bb
        lo = hi
        glo = ghi
    return 2.0


@njit(cache=True, nogil=True, fastmath=_FASTMATH, **_NO_NRT)
def _regime_info(r, b, nT, nD, var, sk, sK, sF, dk, dC, dF, unilateral, h, out, E, E2, z, T, D):  # type: ignore[no-untyped-def]  # pragma: no cover
    """Regime ``r`` of variant ``b`` into ``out`` (N_RC + N_INFO,): its exact step
    (:func:`_regime_coef`), then ``K, C, F0, k2t, T0``, the margin factor ``h·(h·ρ)³/24``, the
    knots bounding its segments ``s_lo, s_hi, v_lo, v_hi`` (``∓_FAR`` if none), the tire's side
    ``ts`` (+1 on, -1 off, 0 linear) with ``tfar`` (``_FAR`` for the linear tire) and ``ρ``."""
    iT = r % nT
    iD = (r // nT) % nD
    iS = r // (nT * nD)
    nsk = sk.shape[1]
    ndk = dk.shape[1]
    im1, im2, k2, W = var[b, 0], var[b, 1], var[b, 3], var[b, 4]
    K = var[b, 2] + sK[b, iS]
    C = dC[b, iD]
    F0 = sF[b, iS] + dF[b, iD]
    k2t = 0.0 if iT == 1 else k2
    T0 = -W if iT == 1 else 0.0
    rho = np.sqrt((K + k2t) * (im1 + im2)) + C * (im1 + im2)
    _regime_coef(K, C, F0, k2t, T0, im1, im2, rho, h, out, E, E2, z, T, D)
    hr = h * rho
    out[N_RC + 0] = K
    out[N_RC + 1] = C
    out[N_RC + 2] = F0
    out[N_RC + 3] = k2t
    out[N_RC + 4] = T0
    out[N_RC + 5] = h * hr * hr * hr / 24.0
    out[N_RC + 6] = sk[b, iS - 1] if iS > 0 else -_FAR
    out[N_RC + 7] = sk[b, iS] if iS < nsk else _FAR
    out[N_RC + 8] = dk[b, iD - 1] if iD > 0 else -_FAR
    out[N_RC + 9] = dk[b, iD] if iD < ndk else _FAR
    out[N_RC + 10] = (-1.0 if iT == 1 else 1.0) if unilateral else 0.0
    out[N_RC + 11] = 0.0 if unilateral else _FAR
    out[N_RC + 12] = rho


@njit(cache=True, nogil=True, fastmath=_FASTMATH, **_NO_NRT)
def _regime_of(b, nT, nD, var, sk, dk, unilateral, x0, x1, x2, x3, u, iS, iD):  # type: ignore[no-untyped-def]  # pragma: no cover
    """The regime of a state of variant ``b`` at road height ``u`` and its segments of ``s`` and
    ``v`` (searched from ``iS``, ``iD``)."""
    iS = _segment(sk[b], sk.shape[1], x0 - x1, iS)
    iD = _segment(dk[b], dk.shape[1], x2 - x3, iD)
    iT = 1 if (unilateral and var[b, 4] + var[b, 3] * (u - x1) <= 0.0) else 0
    return (iS * nD + iD) * nT + iT, iS, iD


# The lane buffer ``L``: one flat array of rows of LANES values (row ``r`` of lane ``j`` at
# ``r * LANES + j``), so that LLVM sees the rows' constant distances, proves the lane loops
# free of aliasing and vectorizes them. Its rows:
_X = 0  # the state (4)
_XN = 4  # the exact step's end state (4)
_Y = 8  # the outputs at the sample (NY)
_OK = 8 + NY  # 1.0 where the step stayed in its regime
_U0 = _OK + 1  # the road height at the sample
_U1 = _OK + 2  # the road height at the next sample
_V = _OK + 3  # var (7)
_CUR = _V + 7  # the lane's regime: its RC row (N_RC + N_INFO)
_R = _CUR + N_RC + N_INFO  # max, min, sum of squares of the outputs (3 N_OUT)
_I = _R + 3 * N_OUT  # first sample of the max and min (2 N_OUT), as floats
_CNT = _I + 2 * N_OUT  # airborne, bump, rebound, event counts (4), as floats
_SEG = _CNT + 4  # the regime's segments of s and v (2), as floats
#: Samples of a time block: the outputs of that many samples are stored (:data:`_BLK`) and
#: then folded into the reductions.
BLOCK_T: Final[int] = 32
_NB = N_OUT + 1  # the quantities stored per sample: the outputs and the raw contact force
_BLK = _SEG + 2  # the time block: quantity q of the block's sample t in row _BLK + q·BLOCK_T + t
N_ROWS: Final[int] = _BLK + _NB * BLOCK_T
#: Lanes of one vector of the block fold's extremes (:func:`_fold_block`): ``<8 x double>``, two
#: AVX2 registers, so that the four running values of an output stay in registers.
_FOLD_W = 8
#: The outputs folded in one loop over the block's samples (three running values each).
_FOLD_PASSES: Final[tuple[tuple[int, ...], ...]] = ((0, 1), (2, 3), (4,))


def _lane_vectors(context: Any, builder: ir.IRBuilder, aty: Any, arr: Any, width: int) -> Any:
    """The address of ``width`` lanes of the lane buffer ``arr`` (flat, C-contiguous float64):
    ``at(row, lane0, t=None)`` of row ``row`` (plus the run-time ``t``) from lane ``lane0`` (a
    constant or a run-time value), as a ``<width x double>`` pointer."""
    i64 = ir.IntType(64)
    vty = ir.VectorType(ir.DoubleType(), width)
    data = context.make_array(aty)(context, builder, arr).data

    def at(row: int, lane0: Any, t: Any = None) -> Any:
        idx: Any = ir.Constant(i64, row * LANES)
        idx = builder.add(idx, lane0 if isinstance(lane0, ir.Value) else ir.Constant(i64, lane0))
        if t is not None:
            idx = builder.add(idx, builder.mul(t, ir.Constant(i64, LANES)))
        return builder.bitcast(builder.gep(data, [idx]), vty.as_pointer())

    return at


def _store_block_typer(typingctx: Any, L: Any, t: Any) -> Any:  # pragma: no cover
    """``_store_block(L, t)``: the lanes' outputs and raw contact force (``_Y`` rows 0-4 and 8)
    into sample ``t`` of the time block of the lane buffer ``L``, row by row as
    ``<LANES x double>`` loads and stores."""
    sig = types.void(L, t)

    def codegen(context: Any, builder: ir.IRBuilder, signature: Any, args: Any) -> Any:
        at = _lane_vectors(context, builder, signature.args[0], args[0], LANES)
        tt = context.cast(builder, args[1], signature.args[1], types.intp)
        for q, src in enumerate((*range(N_OUT), 8)):
            v = builder.load(at(_Y + src, 0), align=8)
            builder.store(v, at(_BLK + q * BLOCK_T, 0, tt), align=8)
        return context.get_dummy_value()

    return sig, codegen


#: ``_store_block(L, t)`` in compiled code (:func:`_store_block_typer`).
_store_block: Any = intrinsic(_store_block_typer)


def _envelope_block_typer(  # pragma: no cover - compile time
    typingctx: Any, L: Any, nt: Any, k0: Any, b0: Any, nv: Any, env_f: Any, env_i: Any
) -> Any:
    """``_envelope_block(L, nt, k0, b0, nv, env_f, env_i)``: the samples ``0 .. 4·(nt // 4) - 1``
    of the time block of the lane buffer ``L`` (sample numbers ``k0 + t``) into the envelopes
    ``env_f`` / ``env_i`` (2·N_OUT, N; C-contiguous) of lanes ``0 .. nv - 1`` (variants
    ``b0 + j``). Per output and four samples at a time: the four samples' envelope values in
    registers, the block's rows of four lanes transposed into each lane's four samples, and the
    lanes folded one after the other as at every sample (``if y > e: e = y; i = b0 + j``, the
    minimum alike): bitwise the results of that fold. The lanes of the last group of four past
    ``nv`` repeat lane ``nv - 1``'s values and change nothing."""
    sig = types.void(L, nt, k0, b0, nv, env_f, env_i)

    def codegen(context: Any, builder: ir.IRBuilder, signature: Any, args: Any) -> Any:
        assert signature.args[5].layout == "C" and signature.args[6].layout == "C"
        i64 = ir.IntType(64)
        i32 = ir.IntType(32)
        vty = ir.VectorType(ir.DoubleType(), 4)
        ity = ir.VectorType(i64, 4)
        at = _lane_vectors(context, builder, signature.args[0], args[0], 4)
        n_t = context.cast(builder, args[1], signature.args[1], types.intp)
        k0 = context.cast(builder, args[2], signature.args[2], types.intp)
        b0 = context.cast(builder, args[3], signature.args[3], types.int64)
        nv = context.cast(builder, args[4], signature.args[4], types.intp)
        envs = [
            (signature.args[q], context.make_array(signature.args[q])(context, builder, args[q]))
            for q in (5, 6)
        ]
        four = ir.Constant(i64, 4)

        def env_at(q: int, row: int, k: Any) -> Any:
            aty, arr = envs[q]
            ptr = cgutils.get_item_pointer(
                context, builder, aty, arr, [ir.Constant(i64, row), k], wraparound=False
            )
            return builder.bitcast(ptr, (vty if q == 0 else ity).as_pointer())

        def var(init: Any) -> Any:
            v = cgutils.alloca_once(builder, init.type)
            builder.store(init, v)
            return v

        def shuf(a: Any, b: Any, mask: list[int]) -> Any:
            return builder.shuffle_vector(a, b, ir.Constant(ir.VectorType(i32, 4), mask))

        n_g = builder.udiv(n_t, four)
        n_lg = builder.udiv(builder.add(nv, ir.Constant(i64, 3)), four)
        for o in range(N_OUT):
            with cgutils.for_range(builder, n_g) as tg:
                t0 = builder.mul(tg.index, four)
                k = builder.add(k0, t0)
                ptrs = [env_at(q, r, k) for r in (o, N_OUT + o) for q in (0, 1)]
                mx_p, ix_p, mn_p, in_p = (var(builder.load(p, align=8)) for p in ptrs)
                with cgutils.for_range(builder, n_lg) as lg:
                    j0 = builder.mul(lg.index, four)
                    rows = [
                        builder.load(at(_BLK + o * BLOCK_T + i, j0, t0), align=8) for i in range(4)
                    ]
                    # the 4x4 transpose: cols[j] holds lane j0 + j at the four samples
                    a = shuf(rows[0], rows[1], [0, 4, 2, 6])
                    b = shuf(rows[0], rows[1], [1, 5, 3, 7])
                    c = shuf(rows[2], rows[3], [0, 4, 2, 6])
                    d = shuf(rows[2], rows[3], [1, 5, 3, 7])
                    cols = [shuf(a, c, [0, 1, 4, 5]), shuf(b, d, [0, 1, 4, 5]),
                            shuf(a, c, [2, 3, 6, 7]), shuf(b, d, [2, 3, 6, 7])]  # fmt: skip
                    for jj in range(4):
                        y = cols[jj]
                        lane = builder.add(b0, builder.add(j0, ir.Constant(i64, jj)))
                        one = builder.insert_element(
                            ir.Constant(ity, ir.Undefined), lane, ir.Constant(i32, 0)
                        )
                        lv = builder.shuffle_vector(
                            one, one, ir.Constant(ir.VectorType(i32, 4), [0] * 4)
                        )
                        mx = builder.load(mx_p)
                        up = builder.fcmp_ordered(">", y, mx)
                        builder.store(builder.select(up, lv, builder.load(ix_p)), ix_p)
                        builder.store(builder.select(up, y, mx), mx_p)
                        mn = builder.load(mn_p)
                        dn = builder.fcmp_ordered("<", y, mn)
                        builder.store(builder.select(dn, lv, builder.load(in_p)), in_p)
                        builder.store(builder.select(dn, y, mn), mn_p)
                for p, v in zip(ptrs, (mx_p, ix_p, mn_p, in_p), strict=True):
                    builder.store(builder.load(v), p, align=8)
        return context.get_dummy_value()

    return sig, codegen


#: ``_envelope_block(L, nt, k0, b0, nv, env_f, env_i)`` in compiled code
#: (:func:`_envelope_block_typer`).
_envelope_block: Any = intrinsic(_envelope_block_typer)


def _event_lanes_typer(typingctx: Any, L: Any) -> Any:  # pragma: no cover - compile time
    """``_event_lanes(L) -> mask``: bit ``j`` set where lane ``j``'s exact step left its regime
    (its ``_OK`` row is 0.0), from the row as one ``<LANES x double>`` comparison."""
    sig = types.int64(L)

    def codegen(context: Any, builder: ir.IRBuilder, signature: Any, args: Any) -> Any:
        at = _lane_vectors(context, builder, signature.args[0], args[0], LANES)
        ok = builder.load(at(_OK, 0), align=8)
        zero = ir.Constant(ok.type, [0.0] * LANES)
        bits = builder.bitcast(builder.fcmp_ordered("==", ok, zero), ir.IntType(LANES))
        return builder.zext(bits, ir.IntType(64))

    return sig, codegen


#: ``_event_lanes(L)`` in compiled code (:func:`_event_lanes_typer`).
_event_lanes: Any = intrinsic(_event_lanes_typer)


def _lowest_bit_typer(typingctx: Any, m: Any) -> Any:  # pragma: no cover - compile time
    """``_lowest_bit(m)``: the number of the lowest set bit of the nonzero int64 ``m``."""
    sig = types.int64(m)

    def codegen(context: Any, builder: ir.IRBuilder, signature: Any, args: Any) -> Any:
        return builder.cttz(args[0], ir.Constant(ir.IntType(1), 1))

    return sig, codegen


#: ``_lowest_bit(m)`` in compiled code (:func:`_lowest_bit_typer`).
_lowest_bit: Any = intrinsic(_lowest_bit_typer)


def _fold_block_typer(typingctx: Any, L: Any, nt: Any, k0: Any) -> Any:  # pragma: no cover
    """``_fold_block(L, nt, k0)``: fold the samples ``0 .. nt-1`` of the time block of the
    lane buffer ``L`` (sample numbers ``k0 + t``) into every lane's reductions, per group of
    :data:`_FOLD_W` lanes in loops over the samples with the running values in registers: the
    maxima, minima and sums of squares of the outputs of each of :data:`_FOLD_PASSES`, then the
    counts (airborne, in the bump stop, in the rebound stop).

    The maximum's first sample is found only where the block raised the maximum (rarely, after
    the first blocks): the first sample of the block equal to its new maximum. That is the
    sample a fold at every sample keeps (``kf if y > m``, ``m = max(m, y)``: the value first
    attaining the final maximum; the maximum itself is ``select(y > m, y, m)`` in the same
    order, so a NaN is skipped and of two zeros the first is kept alike); the minimum alike.
    The sums of squares are ``fma(y, y, s)`` sample by sample: the results are bitwise those of
    a fold at every sample."""
    sig = types.void(L, nt, k0)

    def codegen(context: Any, builder: ir.IRBuilder, signature: Any, args: Any) -> Any:
        f64 = ir.DoubleType()
        i32 = ir.IntType(32)
        vty = ir.VectorType(f64, _FOLD_W)
        ity = ir.VectorType(ir.IntType(64), _FOLD_W)
        at = _lane_vectors(context, builder, signature.args[0], args[0], _FOLD_W)
        n_t = context.cast(builder, args[1], signature.args[1], types.intp)
        kf0 = context.cast(builder, args[2], signature.args[2], types.float64)
        zeros = ir.Constant(ir.VectorType(i32, _FOLD_W), [0] * _FOLD_W)
        fma = cgutils.get_or_insert_function(
            builder.module, ir.FunctionType(vty, [vty] * 3), f"llvm.fma.v{_FOLD_W}f64"
        )

        def splat(x: Any) -> Any:
            one = builder.insert_element(ir.Constant(vty, ir.Undefined), x, ir.Constant(i32, 0))
            return builder.shuffle_vector(one, one, zeros)

        def var(init: Any) -> Any:
            v = cgutils.alloca_once(builder, init.type)
            builder.store(init, v)
            return v

        def first_sample(row: int, lane0: int, old: Any, new: Any, op: str) -> None:
            # where ``new`` passed ``old``: the first sample of the block equal to ``new``
            moved = builder.fcmp_ordered(op, new, old)
            any_moved = builder.icmp_unsigned(
                "!=",
                builder.bitcast(moved, ir.IntType(_FOLD_W)),
                ir.Constant(ir.IntType(_FOLD_W), 0),
            )
            with builder.if_then(any_moved, likely=False):
                idx_p = var(builder.load(at(_I + (row - _R), lane0), align=8))
                open_p = var(moved)
                with cgutils.for_range(builder, n_t) as loop:
                    t = loop.index
                    y = builder.load(at(_BLK + (row - _R) % N_OUT * BLOCK_T, lane0, t), align=8)
                    still = builder.load(open_p)
                    hit = builder.and_(builder.fcmp_ordered("==", y, new), still)
                    kv = splat(builder.fadd(kf0, builder.sitofp(t, f64)))
                    builder.store(builder.select(hit, kv, builder.load(idx_p)), idx_p)
                    builder.store(builder.xor(still, hit), open_p)
                builder.store(builder.load(idx_p), at(_I + (row - _R), lane0), align=8)

        for lane0 in range(0, LANES, _FOLD_W):
            for outs in _FOLD_PASSES:
                old = {}
                acc = {}
                for q in outs:
                    for row in (_R + q, _R + N_OUT + q, _R + 2 * N_OUT + q):
                        old[row] = builder.load(at(row, lane0), align=8)
                        acc[row] = var(old[row])
                with cgutils.for_range(builder, n_t) as loop:
                    t = loop.index
                    for q in outs:
                        y = builder.load(at(_BLK + q * BLOCK_T, lane0, t), align=8)
                        mx_p, mn_p, sq_p = acc[_R + q], acc[_R + N_OUT + q], acc[_R + 2 * N_OUT + q]
                        mx = builder.load(mx_p)
                        builder.store(builder.select(builder.fcmp_ordered(">", y, mx), y, mx), mx_p)
                        mn = builder.load(mn_p)
                        builder.store(builder.select(builder.fcmp_ordered("<", y, mn), y, mn), mn_p)
                        builder.store(builder.call(fma, [y, y, builder.load(sq_p)]), sq_p)
                for row, p_ in acc.items():
                    builder.store(builder.load(p_), at(row, lane0), align=8)
                for q in outs:
                    first_sample(_R + q, lane0, old[_R + q], builder.load(acc[_R + q]), ">")
                    first_sample(
                        _R + N_OUT + q, lane0, old[_R + N_OUT + q],
                        builder.load(acc[_R + N_OUT + q]), "<",
                    )  # fmt: skip
            # the counts: the raw contact force below 0, the working space beyond each stop
            c_p = [var(ir.Constant(ity, [0] * _FOLD_W)) for _ in range(3)]
            bump = builder.load(at(_V + 5, lane0), align=8)
            rebound = builder.load(at(_V + 6, lane0), align=8)
            zero = ir.Constant(vty, [0.0] * _FOLD_W)
            with cgutils.for_range(builder, n_t) as loop:
                t = loop.index
                raw = builder.load(at(_BLK + N_OUT * BLOCK_T, lane0, t), align=8)
                ws = builder.load(at(_BLK + 2 * BLOCK_T, lane0, t), align=8)
                hits = (
                    builder.fcmp_ordered("<", raw, zero),
                    builder.fcmp_ordered("<", ws, bump),
                    builder.fcmp_ordered(">", ws, rebound),
                )
                for c, hit in zip(c_p, hits, strict=True):
                    builder.store(builder.sub(builder.load(c), builder.sext(hit, ity)), c)
            for q in range(3):
                row = at(_CNT + q, lane0)
                n = builder.sitofp(builder.load(c_p[q]), vty)
                builder.store(builder.fadd(builder.load(row, align=8), n), row, align=8)
        return context.get_dummy_value()

    return sig, codegen


#: ``_fold_block(L, nt, k0)`` in compiled code (:func:`_fold_block_typer`).
_fold_block: Any = intrinsic(_fold_block_typer)


@njit(cache=True, nogil=True, fastmath=_FASTMATH, inline="always", **_NO_NRT)
def _enter(  # type: ignore[no-untyped-def]
    j,
    b,
    x0,
    x1,
    x2,
    x3,
    u,
    nT,
    nD,
    var,
    sk,
    sK,
    sF,
    dk,
    dC,
    dF,
    unilateral,
    h,
    RC,
    have,
    L,
    E,
    E2,
    z,
    T,
    D,
):  # pragma: no cover - compiled
    """Lane ``j`` (variant ``b``) at a state found otherwise than by its regime's exact step:
    the state, its regime (searched from the segments in its ``_SEG`` rows, the found ones
    written back; coefficients computed on first use into ``RC[j]``) copied into the lane's
    ``_CUR`` rows, its outputs at the sample into its ``_Y`` rows (:data:`NY`)."""
    W = LANES
    r, iS, iD = _regime_of(
        b, nT, nD, var, sk, dk, unilateral, x0, x1, x2, x3, u, int(L[_SEG * W + j]),
        int(L[(_SEG + 1) * W + j]),
    )  # fmt: skip
    L[_SEG * W + j] = float(iS)
    L[(_SEG + 1) * W + j] = float(iD)
    if not have[j, r]:
        _regime_info(r, b, nT, nD, var, sk, sK, sF, dk, dC, dF, unilateral, h, RC[j, r],
                     E, E2, z, T, D)  # fmt: skip
        have[j, r] = True
    for q in range(N_RC + N_INFO):
        L[(_CUR + q) * W + j] = RC[j, r, q]
    s = x0 - x1
    v = x2 - x3
    f = RC[j, r, N_RC] * s + RC[j, r, N_RC + 1] * v + RC[j, r, N_RC + 2]
    tf = RC[j, r, N_RC + 3] * (u - x1) + RC[j, r, N_RC + 4]
    a1 = -f * var[b, 0]
    L[(_X + 0) * W + j] = x0
    L[(_X + 1) * W + j] = x1
    L[(_X + 2) * W + j] = x2
    L[(_X + 3) * W + j] = x3
    L[(_Y + 0) * W + j] = a1
    L[(_Y + 1) * W + j] = tf
    L[(_Y + 2) * W + j] = s
    L[(_Y + 3) * W + j] = x1 - u
    L[(_Y + 4) * W + j] = var[b, 4] + tf
    L[(_Y + 5) * W + j] = v
    L[(_Y + 6) * W + j] = f
    L[(_Y + 7) * W + j] = a1 - (f + tf) * var[b, 1]
    L[(_Y + 8) * W + j] = var[b, 4] + var[b, 3] * (u - x1)


@njit(cache=True, nogil=True, fastmath=_FASTMATH, **_NO_NRT)
def _lane_step(L, nw, inv_h, h3):  # type: ignore[no-untyped-def]  # pragma: no cover
    """Every lane's exact step in its regime (its end in ``_XN``), the end's outputs (in place of
    the start's: an event lane's are rewritten by :func:`_enter`), and whether the step stayed
    in the regime (``_OK``): the end inside, every boundary's Bézier control points above the
    margin (module docstring); the state advanced to the end where it did, kept at the start
    (for the event step) where not. One loop over ``nw`` (= LANES, a run-time value so that
    LLVM vectorizes it rather than unrolls)."""
    W = LANES
    for j in range(nw):
        x0, x1 = L[_X * W + j], L[(_X + 1) * W + j]
        x2, x3 = L[(_X + 2) * W + j], L[(_X + 3) * W + j]
        u0, u1 = L[_U0 * W + j], L[_U1 * W + j]
        c = _CUR * W + j
        # the rows of Φ (CUR rows 0-15), γ0 (16-19), γ1 (20-23), δ (24-27)
        n0 = (L[c] * x0 + L[c + W] * x1) + (L[c + 2 * W] * x2 + L[c + 3 * W] * x3)
        n1 = (L[c + 4 * W] * x0 + L[c + 5 * W] * x1) + (L[c + 6 * W] * x2 + L[c + 7 * W] * x3)
        n2 = (L[c + 8 * W] * x0 + L[c + 9 * W] * x1) + (L[c + 10 * W] * x2 + L[c + 11 * W] * x3)
        n3 = (L[c + 12 * W] * x0 + L[c + 13 * W] * x1) + (L[c + 14 * W] * x2 + L[c + 15 * W] * x3)
        n0 += L[c + 16 * W] * u0 + L[c + 20 * W] * u1 + L[c + 24 * W]
        n1 += L[c + 17 * W] * u0 + L[c + 21 * W] * u1 + L[c + 25 * W]
        n2 += L[c + 18 * W] * u0 + L[c + 22 * W] * u1 + L[c + 26 * W]
        n3 += L[c + 19 * W] * u0 + L[c + 23 * W] * u1 + L[c + 27 * W]
        L[_XN * W + j] = n0
        L[(_XN + 1) * W + j] = n1
        L[(_XN + 2) * W + j] = n2
        L[(_XN + 3) * W + j] = n3
        im1, im2 = L[_V * W + j], L[(_V + 1) * W + j]
        k2, Wt = L[(_V + 3) * W + j], L[(_V + 4) * W + j]
        ci = (_CUR + N_RC) * W + j
        s1 = n0 - n1
        v1 = n2 - n3
        f1 = L[ci] * s1 + L[ci + W] * v1 + L[ci + 2 * W]
        tf1 = L[ci + 3 * W] * (u1 - n1) + L[ci + 4 * W]
        a11 = -f1 * im1
        raw1 = Wt + k2 * (u1 - n1)
        du = (u1 - u0) * inv_h
        ar1 = a11 - (f1 + tf1) * im2
        y = _Y * W + j
        s, v, raw, ar0 = L[y + 2 * W], L[y + 5 * W], L[y + 8 * W], L[y + 7 * W]
        L[y] = a11
        L[y + W] = tf1
        L[y + 2 * W] = s1
        L[y + 3 * W] = n1 - u1
        L[y + 4 * W] = Wt + tf1
        L[y + 5 * W] = v1
        L[y + 6 * W] = f1
        L[y + 7 * W] = ar1
        L[y + 8 * W] = raw1
        # the boundaries: stop knots (rate v), damper knots (rate ar), the tire (rate gr)
        gr0 = k2 * (du - x3)
        gr1 = k2 * (du - n3)
        mu = L[ci + 5 * W]
        s_lo, s_hi = L[ci + 6 * W], L[ci + 7 * W]
        v_lo, v_hi = L[ci + 8 * W], L[ci + 9 * W]
        ts, tfar = L[ci + 10 * W], L[ci + 11 * W]
        ms = mu * (abs(v) + abs(v1))
        ma = mu * (abs(ar0) + abs(ar1))
        g0 = ts * raw + tfar
        g1 = ts * raw1 + tfar
        gp0 = ts * gr0
        gp1 = ts * gr1
        mt = mu * (abs(gp0) + abs(gp1))
        ok = (
            (s1 > s_lo) & (s1 < s_hi) & (v1 > v_lo) & (v1 < v_hi) & (g1 > 0.0)
            & (s - s_lo + h3 * v > ms) & (s1 - s_lo - h3 * v1 > ms)
            & (s_hi - s - h3 * v > ms) & (s_hi - s1 + h3 * v1 > ms)
            & (v - v_lo + h3 * ar0 > ma) & (v1 - v_lo - h3 * ar1 > ma)
            & (v_hi - v - h3 * ar0 > ma) & (v_hi - v1 + h3 * ar1 > ma)
            & (g0 + h3 * gp0 > mt) & (g1 - h3 * gp1 > mt)
        )  # fmt: skip
        L[_OK * W + j] = 1.0 if ok else 0.0
        L[_X * W + j] = n0 if ok else x0
        L[(_X + 1) * W + j] = n1 if ok else x1
        L[(_X + 2) * W + j] = n2 if ok else x2
        L[(_X + 3) * W + j] = n3 if ok else x3


@njit(cache=True, nogil=True, fastmath=_FASTMATH)
def regime_kernel(  # type: ignore[no-untyped-def]
    c_lo,
    c_hi,
    var,
    sk,
    sK,
    sF,
    dk,
    dC,
    dF,
    unilateral,
    row,
    scale,
    road,
    dt,
    do_env,
    do_hist,
    hist_slot,
    red_f,
    red_i,
    counts,
    env_f,
    env_i,
    hist,
):  # pragma: no cover - compiled
    """Run the lane chunks ``c_lo <= c < c_hi`` (variants ``c·LANES`` on). Per variant ``var``
    (B, 7) = ``1/m1, 1/m2, k1, k2, W``, ``-`` the bump stop's clearance and the rebound
    stop's (``∓inf`` without); the stops' segments on ``s``: ascending knots ``sk``
    (B, nS - 1), slopes ``sK`` and hinge constants ``sF`` (B, nS) (their part of ``F`` is
    ``sK·s + sF``); the damper's on ``v``: ``dk`` (B, nD - 1), ``dC``, ``dF`` (B, nD);
    ``unilateral`` the tire. Results as :func:`app.engine.nonlinear._kernel.nonlinear_kernel`'s
    (``red_f``, ``red_i``, ``counts`` with a fourth column, if there, of the event steps; the
    histories ``hist`` with slots ``hist_slot``), the envelopes ``env_f`` / ``env_i`` (10, N) of
    these variants only (the first variant attaining each).

    The exact steps of all lanes are vector loops (:func:`_lane_step`); the lanes whose step
    left its regime then take their event step one by one (a lane past the batch's end repeats
    the last variant, its results unused)."""
    W = LANES
    nD = dk.shape[1] + 1
    nT = 2 if unilateral else 1
    n_reg = (sk.shape[1] + 1) * nD * nT
    RC = np.empty((W, n_reg, N_RC + N_INFO))
    have = np.zeros((W, n_reg), dtype=np.bool_)
    L = np.zeros(N_ROWS * W)
    bs = np.empty(W, dtype=np.int64)
    E = np.empty((7, 7))
    E2 = np.empty((7, 7))
    z = np.empty(7)
    T = np.empty(7)
    Dd = np.empty(7)
    D0 = np.empty(5)
    P0 = np.empty(5)
    D1 = np.empty(5)
    P1 = np.empty(5)
    _run_chunks(
        c_lo, c_hi, var, sk, sK, sF, dk, dC, dF, unilateral, row, scale, road, dt, do_env,
        do_hist, hist_slot, red_f, red_i, counts, env_f, env_i, hist, RC, have, L, bs, E, E2, z,
        T, Dd, D0, P0, D1, P1,
    )  # fmt: skip


@njit(cache=True, nogil=True, fastmath=_FASTMATH, **_NO_NRT)
def _run_chunks(  # type: ignore[no-untyped-def]
    c_lo,
    c_hi,
    var,
    sk,
    sK,
    sF,
    dk,
    dC,
    dF,
    unilateral,
    row,
    scale,
    road,
    dt,
    do_env,
    do_hist,
    hist_slot,
    red_f,
    red_i,
    counts,
    env_f,
    env_i,
    hist,
    RC,
    have,
    L,
    bs,
    E,
    E2,
    z,
    T,
    Dd,
    D0,
    P0,
    D1,
    P1,
):  # pragma: no cover - compiled
    """The loops of :func:`regime_kernel` on its work arrays, compiled without reference
    counting (no array is allocated here: the helpers' array arguments cost no atomic
    increments and decrements)."""
    W = LANES
    nw = min(LANES, road.shape[0] * LANES)  # = LANES, as a run-time value
    B = var.shape[0]
    N = road.shape[1]
    nD = dk.shape[1] + 1
    nT = 2 if unilateral else 1
    n_reg = (sk.shape[1] + 1) * nD * nT
    h = dt
    inv_h = 1.0 / dt
    h3 = dt / 3.0
    if do_env:
        for q in range(N_OUT):
            for k in range(N):
                env_f[q, k] = -np.inf
                env_f[N_OUT + q, k] = np.inf
                env_i[q, k] = -1
                env_i[N_OUT + q, k] = -1
    for c in range(c_lo, c_hi):
        b0 = c * W
        nv = min(W, B - b0)
        for j in range(W):
            b = b0 + min(j, nv - 1)
            bs[j] = b
            for q in range(7):
                L[(_V + q) * W + j] = var[b, q]
            for r in range(n_reg):
                have[j, r] = False
            u0 = scale[b] * road[row[b], 0]
            L[_U0 * W + j] = u0
            for q in range(N_OUT):
                L[(_R + q) * W + j] = -np.inf
                L[(_R + N_OUT + q) * W + j] = np.inf
                L[(_R + 2 * N_OUT + q) * W + j] = 0.0
            for q in range(2 * N_OUT):
                L[(_I + q) * W + j] = 0.0
            for q in range(4):
                L[(_CNT + q) * W + j] = 0.0
            L[_SEG * W + j] = 0.0
            L[(_SEG + 1) * W + j] = 0.0
            _enter(j, b, u0, u0, 0.0, 0.0, u0, nT, nD, var, sk, sK, sF, dk, dC, dF, unilateral,
                   h, RC, have, L, E, E2, z, T, Dd)  # fmt: skip
        # the lanes on one road row at one scale (one road for all variants): one load per sample
        one_road = True
        for j in range(W):
            sj = scale[bs[j]]
            one_road &= row[bs[j]] == row[b0] and sj == scale[b0]
            one_road &= math.copysign(1.0, sj) == math.copysign(1.0, scale[b0])
        k0 = 0
        for k in range(N):
            # the sample's outputs into the time block, folded when it is full or the last
            t = k - k0
            _store_block(L, t)
            if t == BLOCK_T - 1 or k == N - 1:
                _fold_block(L, t + 1, k0)
                if do_env:
                    # four samples at a time, the rest (of the last block) sample by sample
                    _envelope_block(L, t + 1, k0, b0, nv, env_f, env_i)
                    for tt in range((t + 1) // 4 * 4, t + 1):
                        for o in range(N_OUT):
                            for j in range(nv):
                                y = L[(_BLK + o * BLOCK_T + tt) * W + j]
                                if y > env_f[o, k0 + tt]:
                                    env_f[o, k0 + tt] = y
                                    env_i[o, k0 + tt] = b0 + j
                                if y < env_f[N_OUT + o, k0 + tt]:
                                    env_f[N_OUT + o, k0 + tt] = y
                                    env_i[N_OUT + o, k0 + tt] = b0 + j
                k0 = k + 1
            if do_hist:
                for o in range(N_OUT + 1):
                    sl = hist_slot[o]
                    if sl >= 0:
                        for j in range(nv):
                            hist[sl, b0 + j, k] = L[(_Y + o) * W + j]
            if k == N - 1:
                break
            if one_road:
                u1 = scale[b0] * road[row[b0], k + 1]
                for j in range(W):
                    L[_U1 * W + j] = u1
            else:
                for j in range(W):
                    L[_U1 * W + j] = scale[bs[j]] * road[row[bs[j]], k + 1]
            _lane_step(L, nw, inv_h, h3)
            ev = _event_lanes(L)
            while ev != 0:
                j = _lowest_bit(ev)
                ev &= ev - 1
                b = bs[j]
                L[(_CNT + 3) * W + j] += 1.0
                x0, x1, x2, x3, iS, iD = _event_step(
                    j, b, L, h, nT, nD, var, sk, sK, sF, dk, dC, dF, unilateral, RC, have,
                    E, E2, z, T, Dd, D0, P0, D1, P1,
                )  # fmt: skip
                L[_SEG * W + j] = float(iS)
                L[(_SEG + 1) * W + j] = float(iD)
                _enter(j, b, x0, x1, x2, x3, L[_U1 * W + j], nT, nD, var, sk, sK, sF, dk,
                       dC, dF, unilateral, h, RC, have, L, E, E2, z, T, Dd)  # fmt: skip
            for j in range(W):
                L[_U0 * W + j] = L[_U1 * W + j]
        for j in range(nv):
            b = b0 + j
            for q in range(3 * N_OUT):
                red_f[b, q] = L[(_R + q) * W + j]
            for q in range(2 * N_OUT):
                red_i[b, q] = int(L[(_I + q) * W + j])
            for q in range(counts.shape[1]):
                counts[b, q] = int(L[(_CNT + q) * W + j])


@njit(cache=True, nogil=True, fastmath=_FASTMATH, inline="always", **_NO_NRT)
def _event_step(  # type: ignore[no-untyped-def]
    j,
    b,
    L,
    h,
    nT,
    nD,
    var,
    sk,
    sK,
    sF,
    dk,
    dC,
    dF,
    unilateral,
    RC,
    have,
    E,
    E2,
    z,
    T,
    Dd,
    D0,
    P0,
    D1,
    P1,
):  # pragma: no cover - compiled
    """The interval ``[0, h]`` of lane ``j`` (variant ``b``) in pieces: each piece in its
    regime on the quintic Hermite interpolant between its start and the regime's exact step
    over ``h`` from there, cut at the first boundary its cubic Hermite interpolant reaches
    (module docstring). From the lane's rows: the start state (``_X``), the exact step in the
    start regime (``_XN``: the first piece's anchor and end), the road heights, the start
    regime's segments (or neighbours: the search's start). Regime coefficients are computed
    into ``RC[j]`` on first use. Returns the state at ``h`` and the segments of the last
    piece's regime. (The lane's rows rather than their values as arguments: a call of more
    than 30 arguments compiles to one with ``*args``, which numba cannot inline.)"""
    Wl = LANES
    x0, x1 = L[_X * Wl + j], L[(_X + 1) * Wl + j]
    x2, x3 = L[(_X + 2) * Wl + j], L[(_X + 3) * Wl + j]
    q0, q1 = L[_XN * Wl + j], L[(_XN + 1) * Wl + j]
    q2, q3 = L[(_XN + 2) * Wl + j], L[(_XN + 3) * Wl + j]
    u0, u1 = L[_U0 * Wl + j], L[_U1 * Wl + j]
    iS, iD = int(L[_SEG * Wl + j]), int(L[(_SEG + 1) * Wl + j])
    im1, im2, k2, W = var[b, 0], var[b, 1], var[b, 3], var[b, 4]
    nsk = sk.shape[1]
    ndk = dk.shape[1]
    du = (u1 - u0) / h
    inv_h = 1.0 / h
    t = 0.0
    iS = _segment(sk[b], nsk, x0 - x1, iS)
    iD = _segment(dk[b], ndk, x2 - x3, iD)
    iT = 1 if (unilateral and W + k2 * (u0 - x1) <= 0.0) else 0
    y0, y1, y2, y3 = x0, x1, x2, x3
    for piece in range(MAX_PIECES):
        sigma = h - t
        if sigma <= 0.0:
            break
        r = (iS * nD + iD) * nT + iT
        if not have[j, r]:
            _regime_info(r, b, nT, nD, var, sk, sK, sF, dk, dC, dF, unilateral, h, RC[j, r],
                         E, E2, z, T, Dd)  # fmt: skip
            have[j, r] = True
        c = RC[j, r]
        K, Cr, F0, k2t, T0 = c[N_RC], c[N_RC + 1], c[N_RC + 2], c[N_RC + 3], c[N_RC + 4]
        lo_s, hi_s, lo_v, hi_v = c[N_RC + 6], c[N_RC + 7], c[N_RC + 8], c[N_RC + 9]
        ts = c[N_RC + 10]
        ut = u0 + du * t
        uq = ut + du * h if piece > 0 else u1
        rho = c[N_RC + 12]
        quintic = rho * h <= HR_QUINTIC
        if piece > 0 and quintic:
            # the anchor: the regime's exact step over h from the piece's start, the road
            # continued at its slope
            q0 = (c[0] * y0 + c[1] * y1) + (c[2] * y2 + c[3] * y3)
            q1 = (c[4] * y0 + c[5] * y1) + (c[6] * y2 + c[7] * y3)
            q2 = (c[8] * y0 + c[9] * y1) + (c[10] * y2 + c[11] * y3)
            q3 = (c[12] * y0 + c[13] * y1) + (c[14] * y2 + c[15] * y3)
            q0 += c[16] * ut + c[20] * uq + c[24]
            q1 += c[17] * ut + c[21] * uq + c[25]
            q2 += c[18] * ut + c[22] * uq + c[26]
            q3 += c[19] * ut + c[23] * uq + c[27]
        # the piece's start: distances (clipped at 0: the state is in this regime)
        a1, a2, j1, j2 = _rates(K, Cr, F0, k2t, T0, im1, im2, y0, y1, y2, y3, ut, du)
        v = y2 - y3
        _dist(lo_s, hi_s, lo_v, hi_v, ts, y0 - y1, v, W + k2 * (ut - y1), v, a1 - a2,
              k2 * (du - y3), D0, P0)  # fmt: skip
        for qq in range(5):
            D0[qq] = max(D0[qq], 0.0)
        # the anchor's rates (unused by a Taylor piece after the first)
        b1, b2, g1, g2 = _rates(K, Cr, F0, k2t, T0, im1, im2, q0, q1, q2, q3, uq, du)
        # the piece's end in the same regime: the exact step itself for the first piece
        if piece == 0:
            n0, n1, n2, n3 = q0, q1, q2, q3
            n_a1, n_a2 = b1, b2
        else:
            if quintic:
                tf = sigma * inv_h
                n0 = _quintic(y0, y2, a1, q0, q2, b1, h, tf)
                n1 = _quintic(y1, y3, a2, q1, q3, b2, h, tf)
                n2 = _quintic(y2, a1, j1, q2, b1, g1, h, tf)
                n3 = _quintic(y3, a2, j2, q3, b2, g2, h, tf)
            else:
                z[0], z[1], z[2], z[3], z[4], z[5], z[6] = y0, y1, y2, y3, ut, du, 1.0
                _taylor(K, Cr, F0, k2t, T0, im1, im2, rho, z, sigma)
                n0, n1, n2, n3 = z[0], z[1], z[2], z[3]
            n_a1, n_a2, _, _ = _rates(K, Cr, F0, k2t, T0, im1, im2, n0, n1, n2, n3, u1, du)
        v1 = n2 - n3
        _dist(lo_s, hi_s, lo_v, hi_v, ts, n0 - n1, v1, W + k2 * (u1 - n1), v1, n_a1 - n_a2,
              k2 * (du - n3), D1, P1)  # fmt: skip
        # the first boundary reached in the piece
        t_hit = 2.0
        q_hit = -1
        for qq in range(5):
            if D0[qq] >= _FAR:
                continue
            if (
                D1[qq] > 0.0
                and D0[qq] + sigma * P0[qq] / 3.0 > 0.0
                and D1[qq] - sigma * P1[qq] / 3.0 > 0.0
            ):
                continue
            tq = _first_root(D0[qq], P0[qq], D1[qq], P1[qq], sigma)
            if tq > 1.0 and D1[qq] <= 0.0:
                tq = 1.0  # the end is outside but the interpolant says not: cut at the end
            if tq < t_hit:
                t_hit = tq
                q_hit = qq
        if q_hit < 0 or piece == MAX_PIECES - 1:
            y0, y1, y2, y3 = n0, n1, n2, n3
            break
        tau = t_hit * sigma
        if t_hit >= 1.0:
            y0, y1, y2, y3 = n0, n1, n2, n3
            t = h
        elif tau > 1.0e-12 * h:
            if quintic:
                tf = tau * inv_h
                r0 = _quintic(y0, y2, a1, q0, q2, b1, h, tf)
                r1 = _quintic(y1, y3, a2, q1, q3, b2, h, tf)
                r2 = _quintic(y2, a1, j1, q2, b1, g1, h, tf)
                r3 = _quintic(y3, a2, j2, q3, b2, g2, h, tf)
                y0, y1, y2, y3 = r0, r1, r2, r3
            else:
                z[0], z[1], z[2], z[3], z[4], z[5], z[6] = y0, y1, y2, y3, ut, du, 1.0
                _taylor(K, Cr, F0, k2t, T0, im1, im2, rho, z, tau)
                y0, y1, y2, y3 = z[0], z[1], z[2], z[3]
            t = t + tau
        # across the boundary reached
        if q_hit == 0:
            iS -= 1
        elif q_hit == 1:
            iS += 1
        elif q_hit == 2:
            iD -= 1
        elif q_hit == 3:
            iD += 1
        else:
            iT = 1 - iT
    return y0, y1, y2, y3, iS, iD
