"""The numba kernel of the piecewise-linear quarter car: exact steps per regime, events located.

With a unilateral tire, a bilinear or table damper and stops (every element but the degressive
damper), the suspension force is piecewise linear in the state: the working space ``s`` and the
relative velocity ``v`` each lie in a *segment* between consecutive knots of the stops' and
the damper's hinge forms, and the tire is on or off the road. Within such a *regime* ``r`` the
quarter car is a linear system ``F = K_r·s + C_r·v + F0_r`` (``K_r = k1`` + the stops' slope of
the segment, ``C_r`` the damper's, ``F0_r`` their hinge constants), the tire force
``k2·(ξ - z2)`` (on) or ``-W`` (off). Its exact first-order-hold step over a sample interval,
``x+ = Φ_r x + γ0_r ξ_k + γ1_r ξ_k+1 + δ_r``, is computed once per variant and regime on its
first use (Taylor series of the 7-state augmented system ``[x, ξ, ξ', 1]``, scaled so that
``h·ρ <= 1/2`` and squared back, summed to 1e-17 of the first term).

Per sample interval and variant (every variant alone, time-inner):

* **the exact step**: the step of the regime at the sample is taken; it is kept when the end
  state lies in the same regime and no *switching function* of the regime's boundaries (each
  distance ``d`` to a knot of ``s`` or ``v``, or ``±`` the contact force before the clip) can
  have left it in between: the cubic Hermite interpolant of ``d`` from its exact values and
  slopes at both ends has Bézier control points ``d0, d0 + h·d0'/3, d1 - h·d1'/3, d1`` all
  above a margin ``h·(|d0'| + |d1'|)·(h·ρ_r)³/24`` (the interpolant then stays above it; its
  error is ``h⁴/384·max|d⁗|``, and ``|d⁗| <~ ρ³|d'|`` in a regime of spectral radius
  ``ρ_r``; the margin is eight times that estimate).
* **an event step** otherwise: from the sample, each piece in its regime is integrated by the
  regime's Taylor series (to 1e-17, substeps of ``h·ρ <= 1/2``) and cut at the first root of
  a boundary's cubic Hermite interpolant in the piece (bisected to rounding); the regime is then
  switched across that boundary and the rest of the interval integrated alike. The root's error
  (``O(h⁴)``) enters only at second order, since every element force is continuous at its
  knots.

The error is therefore rounding plus the missed grazes of a switching function shallower than
the margin; tests/test_nonlinear.py measures it against ``solve_ivp`` (below 1e-6 of every
output's range on lift-off roads hitting both stops). With every element out of reach the
regime never changes and the step is the linear quarter car's exact FOH step, computed here
to rounding.

Every variant is computed by the same code from its own data only, so its result does not
depend on the batch it is in nor on the thread count (the driver runs disjoint variant ranges
in threads and merges the envelopes in batch order).
"""

from __future__ import annotations

from typing import Final

import numpy as np
from numba import njit

from app.engine.simulate import LANES

#: Coefficients of one regime: ``Φ`` (16, row-major), ``γ0`` (4), ``γ1`` (4), ``δ`` (4).
N_RC: Final[int] = 28
#: Further per-regime values (:func:`_regime_info`).
N_INFO: Final[int] = 13
#: Outputs, in the order of :data:`app.engine.nonlinear._simulate.OUTPUTS`.
N_OUT: Final[int] = 5
#: Rows of the lane outputs ``Y``: acceleration, tire force, working space, road holding, raw
#: contact force, relative velocity, suspension force, relative acceleration (then, in ``YN``
#: only, the raw contact force's rate at the step's start and end).
NY: Final[int] = 10
#: Most pieces of one event step (beyond, the rest of the interval is one piece).
MAX_PIECES: Final[int] = 64
_FASTMATH = {"contract"}
_FAR = 1.0e30


@njit(cache=True, nogil=True, fastmath=_FASTMATH)
def _rhs(K, C, F0, k2t, T0, im1, im2, z, out):  # type: ignore[no-untyped-def]  # pragma: no cover
    """``out = M z`` for the augmented state ``z = [z1, z2, z1', z2', ξ, ξ', 1]`` of a
    regime (``ξ'' = 0``)."""
    f = K * (z[0] - z[1]) + C * (z[2] - z[3]) + F0 * z[6]
    out[0] = z[2]
    out[1] = z[3]
    out[2] = -f * im1
    out[3] = (f + k2t * (z[4] - z[1]) + T0 * z[6]) * im2
    out[4] = z[5]
    out[5] = 0.0
    out[6] = 0.0


@njit(cache=True, nogil=True, fastmath=_FASTMATH)
def _taylor(K, C, F0, k2t, T0, im1, im2, rho, z, sigma, T, D):  # type: ignore[no-untyped-def]  # pragma: no cover
    """Advance the augmented state ``z`` (7,) by ``sigma`` in place: the regime's Taylor series
    in ``m`` substeps of ``sigma·rho/m <= 1/2``, each to the first term whose bound
    ``(sigma·rho/m)^n/n!`` is below 2^-53 (at most 14 terms at 1/2, 11 at the paper car's
    ``h·ρ`` of 0.26). ``T``, ``D``: unused scratch (kept for the signature)."""
    m = max(1, int(np.ceil(sigma * rho * 2.0)))
    hs = sigma / m
    hr = hs * rho
    n_terms = 1
    bound = hr
    while bound > 1.1e-16 and n_terms < 40:
        n_terms += 1
        bound *= hr / n_terms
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
            c = hs / n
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


@njit(cache=True, nogil=True, fastmath=_FASTMATH)
def _regime_coef(K, C, F0, k2t, T0, im1, im2, rho, h, out, E, E2, z, T, D):  # type: ignore[no-untyped-def]  # pragma: no cover
    """The regime's exact FOH step over ``h`` into ``out`` (N_RC,): ``E = exp(M h)`` by Taylor
    series on the columns at ``h/2^s`` (``h·ρ/2^s <= 1/2``), squared ``s`` times."""
    s = 0
    while h * rho > 0.5 * 2.0**s and s < 60:
        s += 1
    hs = h / 2.0**s
    for j in range(7):
        for q in range(7):
            z[q] = 1.0 if q == j else 0.0
        # one substep only: hs·rho <= 1/2
        _taylor(K, C, F0, k2t, T0, im1, im2, rho, z, hs, T, D)
        for q in range(7):
            E[q, j] = z[q]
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


@njit(cache=True, nogil=True, fastmath=_FASTMATH)
def _segment(knots, n, x):  # type: ignore[no-untyped-def]  # pragma: no cover
    """The number of the ``n`` ascending ``knots`` below ``x`` (the segment of ``x``)."""
    i = 0
    while i < n and x > knots[i]:
        i += 1
    return i


@njit(cache=True, nogil=True, fastmath=_FASTMATH)
def _dist(sk, nsk, dk, ndk, iS, iD, iT, unilateral, s, v, raw, vp, ap, rawp, Dv, Dp):  # type: ignore[no-untyped-def]  # pragma: no cover
    """The distances ``Dv`` (5,) of a state to its regime's boundaries (stop segment below and
    above, damper segment below and above, the tire's contact), positive inside, and their
    rates ``Dp``; ``vp``, ``ap``, ``rawp``: the rates of ``s``, ``v`` and the raw contact
    force. Absent boundaries are ``_FAR`` away at rate 0."""
    Dv[0] = s - sk[iS - 1] if iS > 0 else _FAR
    Dp[0] = vp if iS > 0 else 0.0
    Dv[1] = sk[iS] - s if iS < nsk else _FAR
    Dp[1] = -vp if iS < nsk else 0.0
    Dv[2] = v - dk[iD - 1] if iD > 0 else _FAR
    Dp[2] = ap if iD > 0 else 0.0
    Dv[3] = dk[iD] - v if iD < ndk else _FAR
    Dp[3] = -ap if iD < ndk else 0.0
    if unilateral:
        Dv[4] = -raw if iT == 1 else raw
        Dp[4] = -rawp if iT == 1 else rawp
    else:
        Dv[4] = _FAR
        Dp[4] = 0.0


@njit(cache=True, nogil=True, fastmath=_FASTMATH)
def _first_root(d0, p0, d1, p1, h):  # type: ignore[no-untyped-def]  # pragma: no cover
    """The first ``t`` in ``[0, 1]`` (fraction of ``h``) where the cubic Hermite interpolant of
    values ``d0 >= 0, d1`` and slopes ``p0, p1`` reaches 0, 2.0 if it stays above: its monotone
    pieces between the roots of its derivative, the first that ends at or below 0 searched by
    regula falsi (Illinois) to 1e-14 of its scale (a root's error enters the result at second order: the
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
    if qa != 0.0:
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
            side = 0
            tol = 1.0e-14 * (abs(d0) + abs(d1) + h * (abs(p0) + abs(p1)))
            for _ in range(60):
                if bb - a <= 1.0e-13 or fa - fb <= tol:
                    break
                t = (a * fb - bb * fa) / (fb - fa)
                if not (t > a and t < bb):
                    t = 0.5 * (a + bb)
                ft = ((c3 * t + c2) * t + c1) * t + d0
                if abs(ft) <= tol:
                    return t
                if ft <= 0.0:
                    bb, fb = t, ft
                    if side == -1:
                        fa *= 0.5
                    side = -1
                else:
                    a, fa = t, ft
                    if side == 1:
                        fb *= 0.5
                    side = 1
            return bb
        lo = hi
        glo = ghi
    return 2.0


@njit(cache=True, nogil=True, fastmath=_FASTMATH)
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


@njit(cache=True, nogil=True, fastmath=_FASTMATH)
def _regime_of(b, nT, nD, var, sk, dk, unilateral, x0, x1, x2, x3, u):  # type: ignore[no-untyped-def]  # pragma: no cover
    """The regime of a state of variant ``b`` at road height ``u``."""
    iS = _segment(sk[b], sk.shape[1], x0 - x1)
    iD = _segment(dk[b], dk.shape[1], x2 - x3)
    iT = 1 if (unilateral and var[b, 4] + var[b, 3] * (u - x1) <= 0.0) else 0
    return (iS * nD + iD) * nT + iT


@njit(cache=True, nogil=True, fastmath=_FASTMATH)
def _enter(j, b, x0, x1, x2, x3, u, nT, nD, var, sk, sK, sF, dk, dC, dF, unilateral, h, RC, have, CUR, Y, E, E2, z, T, D):  # type: ignore[no-untyped-def]  # pragma: no cover
    """Lane ``j`` (variant ``b``) at a state found otherwise than by its regime's exact step:
    its regime (coefficients computed on first use into ``RC[j]``) copied into ``CUR[:, j]``,
    its outputs at the sample into ``Y[:, j]`` (acceleration, tire force, working space, road
    holding, the raw contact force, relative velocity, suspension force)."""
    r = _regime_of(b, nT, nD, var, sk, dk, unilateral, x0, x1, x2, x3, u)
    if not have[j, r]:
        _regime_info(r, b, nT, nD, var, sk, sK, sF, dk, dC, dF, unilateral, h, RC[j, r],
                     E, E2, z, T, D)  # fmt: skip
        have[j, r] = True
    for q in range(N_RC + N_INFO):
        CUR[q, j] = RC[j, r, q]
    s = x0 - x1
    v = x2 - x3
    f = CUR[N_RC, j] * s + CUR[N_RC + 1, j] * v + CUR[N_RC + 2, j]
    Y[0, j] = -f * var[b, 0]
    Y[1, j] = CUR[N_RC + 3, j] * (u - x1) + CUR[N_RC + 4, j]
    Y[2, j] = s
    Y[3, j] = x1 - u
    Y[4, j] = var[b, 4] + var[b, 3] * (u - x1)
    Y[5, j] = v
    Y[6, j] = f
    Y[7, j] = Y[0, j] - (f + Y[1, j]) * var[b, 1]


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

    The exact steps of all lanes are one vector loop (each lane's current regime coefficients
    in ``CUR``); the lanes whose step left its regime then take their event step one by one."""
    W = LANES
    nw = min(LANES, road.shape[0] * LANES)  # = LANES, as a run-time value (see below)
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
    NQ = N_RC + N_INFO
    RC = np.empty((W, n_reg, NQ))
    have = np.zeros((W, n_reg), dtype=np.bool_)
    CUR = np.empty((NQ, W))
    V = np.empty((7, W))
    X = np.empty((4, W))
    XN = np.empty((4, W))
    Y = np.empty((NY, W))
    YN = np.empty((NY, W))
    OK = np.empty(W)
    U0 = np.empty(W)
    U1 = np.empty(W)
    bs = np.empty(W, dtype=np.int64)
    R = np.empty((3 * N_OUT, W))
    I = np.empty((2 * N_OUT, W), dtype=np.int64)  # noqa: E741
    CNT = np.empty((4, W), dtype=np.int64)
    E = np.empty((7, 7))
    E2 = np.empty((7, 7))
    z = np.empty(7)
    T = np.empty(7)
    Dd = np.empty(7)
    D0 = np.empty(5)
    P0 = np.empty(5)
    D1 = np.empty(5)
    P1 = np.empty(5)
    for c in range(c_lo, c_hi):
        b0 = c * W
        nv = min(W, B - b0)
        for j in range(W):
            b = b0 + min(j, nv - 1)
            bs[j] = b
            for q in range(7):
                V[q, j] = var[b, q]
            for r in range(n_reg):
                have[j, r] = False
            u0 = scale[b] * road[row[b], 0]
            U0[j] = u0
            X[0, j] = u0
            X[1, j] = u0
            X[2, j] = 0.0
            X[3, j] = 0.0
            for q in range(N_OUT):
                R[q, j] = -np.inf
                R[N_OUT + q, j] = np.inf
                R[2 * N_OUT + q, j] = 0.0
            for q in range(2 * N_OUT):
                I[q, j] = 0
            for q in range(4):
                CNT[q, j] = 0
            _enter(j, b, u0, u0, 0.0, 0.0, u0, nT, nD, var, sk, sK, sF, dk, dC, dF, unilateral,
                   h, RC, have, CUR, Y, E, E2, z, T, Dd)  # fmt: skip
        for k in range(N):
            # the outputs at the sample
            for j in range(W):
                for q in range(N_OUT):
                    y = Y[q, j] if q != 4 else V[4, j] + Y[1, j]
                    m = R[q, j]
                    I[q, j] = k if y > m else I[q, j]
                    R[q, j] = max(m, y)
                    m = R[N_OUT + q, j]
                    I[N_OUT + q, j] = k if y < m else I[N_OUT + q, j]
                    R[N_OUT + q, j] = min(m, y)
                    R[2 * N_OUT + q, j] += y * y
                CNT[0, j] += 1 if Y[4, j] < 0.0 else 0
                CNT[1, j] += 1 if Y[2, j] < V[5, j] else 0
                CNT[2, j] += 1 if Y[2, j] > V[6, j] else 0
            if do_hist:
                for o in range(N_OUT + 1):
                    sl = hist_slot[o]
                    if sl >= 0:
                        for j in range(nv):
                            y = Y[o, j] if o != 4 else V[4, j] + Y[1, j]
                            hist[sl, b0 + j, k] = y
            if do_env:
                for o in range(N_OUT):
                    for j in range(nv):
                        y = Y[o, j] if o != 4 else V[4, j] + Y[1, j]
                        if y > env_f[o, k]:
                            env_f[o, k] = y
                            env_i[o, k] = b0 + j
                        if y < env_f[N_OUT + o, k]:
                            env_f[N_OUT + o, k] = y
                            env_i[N_OUT + o, k] = b0 + j
            if k == N - 1:
                break
            for j in range(W):
                U1[j] = scale[bs[j]] * road[row[bs[j]], k + 1]
            # every lane's exact step in its regime, the end's outputs, and whether the step
            # stayed in the regime: the end inside, every boundary's Bézier control points
            # above the margin
            # every lane's exact step in its regime (loops of few arrays and a run-time trip
            # count ``nw``, which LLVM vectorizes), the end's outputs, and whether the step
            # stayed in the regime: the end inside, every boundary's Bézier control points
            # above the margin
            for j in range(nw):
                x0, x1, x2, x3 = X[0, j], X[1, j], X[2, j], X[3, j]
                u0, u1 = U0[j], U1[j]
                XN[0, j] = (CUR[0, j] * x0 + CUR[1, j] * x1) + (CUR[2, j] * x2 + CUR[3, j] * x3) + (
                    CUR[16, j] * u0 + CUR[20, j] * u1 + CUR[24, j])  # fmt: skip
                XN[1, j] = (CUR[4, j] * x0 + CUR[5, j] * x1) + (CUR[6, j] * x2 + CUR[7, j] * x3) + (
                    CUR[17, j] * u0 + CUR[21, j] * u1 + CUR[25, j])  # fmt: skip
                XN[2, j] = (CUR[8, j] * x0 + CUR[9, j] * x1) + (CUR[10, j] * x2 + CUR[11, j] * x3) + (
                    CUR[18, j] * u0 + CUR[22, j] * u1 + CUR[26, j])  # fmt: skip
                XN[3, j] = (CUR[12, j] * x0 + CUR[13, j] * x1) + (CUR[14, j] * x2 + CUR[15, j] * x3) + (
                    CUR[19, j] * u0 + CUR[23, j] * u1 + CUR[27, j])  # fmt: skip
            for j in range(nw):
                n1, n3 = XN[1, j], XN[3, j]
                u1 = U1[j]
                s1 = XN[0, j] - n1
                v1 = XN[2, j] - n3
                f1 = CUR[N_RC, j] * s1 + CUR[N_RC + 1, j] * v1 + CUR[N_RC + 2, j]
                tf1 = CUR[N_RC + 3, j] * (u1 - n1) + CUR[N_RC + 4, j]
                YN[0, j] = -f1 * V[0, j]
                YN[1, j] = tf1
                YN[2, j] = s1
                YN[3, j] = n1 - u1
                YN[4, j] = V[4, j] + V[3, j] * (u1 - n1)
                YN[5, j] = v1
                YN[6, j] = f1
                YN[7, j] = -f1 * V[0, j] - (f1 + tf1) * V[1, j]
                # the raw contact force's rate at the step's start and end
                du = (u1 - U0[j]) * inv_h
                YN[8, j] = V[3, j] * (du - X[3, j])
                YN[9, j] = V[3, j] * (du - n3)
            for j in range(nw):
                s, v, raw = Y[2, j], Y[5, j], Y[4, j]
                ar0, gr0 = Y[7, j], YN[8, j]
                s1, v1, raw1 = YN[2, j], YN[5, j], YN[4, j]
                ar1, gr1 = YN[7, j], YN[9, j]
                mu = CUR[N_RC + 5, j]
                s_lo, s_hi = CUR[N_RC + 6, j], CUR[N_RC + 7, j]
                v_lo, v_hi = CUR[N_RC + 8, j], CUR[N_RC + 9, j]
                ts, tfar = CUR[N_RC + 10, j], CUR[N_RC + 11, j]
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
                OK[j] = 1.0 if ok else 0.0
            n_event = 0.0
            for j in range(nw):
                n_event += OK[j]
            for q in range(4):
                for j in range(nw):
                    X[q, j] = XN[q, j] if OK[j] != 0.0 else X[q, j]
            for q in range(8):
                for j in range(nw):
                    Y[q, j] = YN[q, j]
            if n_event < nw:
                for j in range(W):
                    if OK[j] == 0.0:
                        b = bs[j]
                        CNT[3, j] += 1
                        x0, x1, x2, x3 = _event_step(
                            b, X[0, j], X[1, j], X[2, j], X[3, j], XN[0, j], XN[1, j],
                            XN[2, j], XN[3, j], U0[j], U1[j], h, var, sk, sK, sF, dk, dC, dF,
                            unilateral, z, T, Dd, D0, P0, D1, P1,
                        )  # fmt: skip
                        X[0, j], X[1, j], X[2, j], X[3, j] = x0, x1, x2, x3
                        _enter(j, b, x0, x1, x2, x3, U1[j], nT, nD, var, sk, sK, sF, dk, dC,
                               dF, unilateral, h, RC, have, CUR, Y, E, E2, z, T, Dd)  # fmt: skip
            for j in range(W):
                U0[j] = U1[j]
        for j in range(nv):
            b = b0 + j
            for q in range(3 * N_OUT):
                red_f[b, q] = R[q, j]
            for q in range(2 * N_OUT):
                red_i[b, q] = I[q, j]
            for q in range(counts.shape[1]):
                counts[b, q] = CNT[q, j]


@njit(cache=True, nogil=True, fastmath=_FASTMATH)
def _event_step(  # type: ignore[no-untyped-def]
    b, x0, x1, x2, x3, e0, e1, e2, e3, u0, u1, h, var, sk, sK, sF, dk, dC, dF, unilateral, z, T,
    Dd, D0, P0, D1, P1,
):  # pragma: no cover - compiled
    """The interval ``[0, h]`` from state ``x`` in pieces: each piece in its regime by Taylor
    series, cut at the first boundary its cubic Hermite interpolant reaches (module docstring).
    ``e``: the end of the first piece, the exact step in the start regime. Returns the state at
    ``h``."""
    im1, im2, k1, k2, W = var[b, 0], var[b, 1], var[b, 2], var[b, 3], var[b, 4]
    skb = sk[b]
    dkb = dk[b]
    nsk = sk.shape[1]
    ndk = dk.shape[1]
    du = (u1 - u0) / h
    t = 0.0
    s = x0 - x1
    v = x2 - x3
    raw = W + k2 * (u0 - x1)
    iS = _segment(skb, nsk, s)
    iD = _segment(dkb, ndk, v)
    iT = 1 if (unilateral and raw <= 0.0) else 0
    y0, y1, y2, y3 = x0, x1, x2, x3
    piece = 0
    for piece in range(MAX_PIECES):
        sigma = h - t
        if sigma <= 0.0:
            break
        K = k1 + sK[b, iS]
        Cr = dC[b, iD]
        F0 = sF[b, iS] + dF[b, iD]
        k2t = 0.0 if iT == 1 else k2
        T0 = -W if iT == 1 else 0.0
        rho = np.sqrt((K + k2t) * (im1 + im2)) + Cr * (im1 + im2)
        ut = u0 + du * t
        # the piece's start: distances (clipped at 0: the state is in this regime)
        s = y0 - y1
        v = y2 - y3
        raw = W + k2 * (ut - y1)
        f = K * s + Cr * v + F0
        tf = k2t * (ut - y1) + T0
        ar = -f * im1 - (f + tf) * im2
        _dist(skb, nsk, dkb, ndk, iS, iD, iT, unilateral, s, v, raw, v, ar, k2 * (du - y3), D0, P0)
        for q in range(5):
            D0[q] = max(D0[q], 0.0)
        if piece == 0:
            z[0], z[1], z[2], z[3] = e0, e1, e2, e3
        else:
            z[0], z[1], z[2], z[3], z[4], z[5], z[6] = y0, y1, y2, y3, ut, du, 1.0
            _taylor(K, Cr, F0, k2t, T0, im1, im2, rho, z, sigma, T, Dd)
        # the piece's end in the same regime
        s1 = z[0] - z[1]
        v1 = z[2] - z[3]
        raw1 = W + k2 * (u1 - z[1])
        f1 = K * s1 + Cr * v1 + F0
        tf1 = k2t * (u1 - z[1]) + T0
        ar1 = -f1 * im1 - (f1 + tf1) * im2
        _dist(skb, nsk, dkb, ndk, iS, iD, iT, unilateral, s1, v1, raw1, v1, ar1,
              k2 * (du - z[3]), D1, P1)  # fmt: skip
        # the first boundary reached in the piece
        t_hit = 2.0
        q_hit = -1
        for q in range(5):
            if D0[q] >= _FAR:
                continue
            if D1[q] > 0.0 and D0[q] + sigma * P0[q] / 3.0 > 0.0 and D1[q] - sigma * P1[q] / 3.0 > 0.0:
                continue
            tq = _first_root(D0[q], P0[q], D1[q], P1[q], sigma)
            if tq > 1.0 and D1[q] <= 0.0:
                tq = 1.0  # the end is outside but the interpolant says not: cut at the end
            if tq < t_hit:
                t_hit = tq
                q_hit = q
        if q_hit < 0 or piece == MAX_PIECES - 1:
            y0, y1, y2, y3 = z[0], z[1], z[2], z[3]
            break
        tau = t_hit * sigma
        if tau > 1.0e-12 * h:
            z[0], z[1], z[2], z[3], z[4], z[5], z[6] = y0, y1, y2, y3, ut, du, 1.0
            _taylor(K, Cr, F0, k2t, T0, im1, im2, rho, z, tau, T, Dd)
            y0, y1, y2, y3 = z[0], z[1], z[2], z[3]
            t = t + tau if t_hit < 1.0 else h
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
    return y0, y1, y2, y3
