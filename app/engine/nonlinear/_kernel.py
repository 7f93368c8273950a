"""The numba kernel of the nonlinear quarter car with a degressive damper (variants in lanes,
fused reductions); every other element is piecewise linear and stepped exactly per regime by
:mod:`._regime`.

Integration, per road sample interval ``[t_k, t_k+1]`` (road linear in between, as the linear
kernel's first-order hold) and per lane:

* **linear steps**: when the lane's damper is linear and, with a margin, no stop can be reached
  and the tire cannot lift off within the interval (margin ``dt·(2|ṗ| + dt·(2|p̈| + 100 m/s²))``
  on each gap ``p``), the exact FOH step of the linear quarter car
  (:func:`app.engine.simulate.pack_coefficients`) is taken: with every element out of reach the
  result is the linear simulation's to rounding.
* **nonlinear steps**: ``n`` classical RK4 substeps of ``dt/n``, with ``n = ceil(dt·λ/θ)`` from
  the lane's stiffness at the sample (``λ = sqrt(K·(1/m1 + 1/m2)) + C·(1/m1 + 1/m2)``,
  ``K = k1 + k2 +`` the slope of a stop in reach, ``C`` the largest damper slope). Each substep is
  split in two RK4 steps at the first predicted kink of an element force (a table knot, the
  damper's ``v = 0``, lift-off or touch-down, a stop knot), located by the switching function's
  linear extrapolation, so that RK4 never steps over a kink of its right-hand side to first
  order; without a kink in the substep it is split in halves.

Every lane is computed by the same code from its own data only (lanes that need fewer substeps
than their chunk-mates take zero-length steps, which leave the state unchanged), so a variant's
result does not depend on the batch it is in nor on the thread count. Not parallel itself (the
driver runs its parts in threads): numba's parfor passes made most of a compile of about 57 s
idle, without them 17-24 s at a load average of 1.5-1.9.
"""

from __future__ import annotations

from typing import Final

import numpy as np
from numba import njit

from app.engine.simulate import LANES

#: Packed per-variant coefficients (columns of ``coef``).
C_INV_M1, C_INV_M2, C_K1, C_K2, C_W, C_TIRE_LO = 0, 1, 2, 3, 4, 5
C_DA, C_DS0, C_CC, C_DC, C_CR, C_DR, C_LAM, C_LIN = 6, 7, 8, 9, 10, 11, 12, 13
C_FOH = 16  # ad (16, row-major), g_now (4), g_next (4)
N_COEF: Final[int] = 40
#: Rows of the knot array ``kn`` (B, 6, K): damper e/ds, bump e/ds, rebound e/ds.
N_OUT: Final[int] = 5
#: Substep limit per sample interval.
MAX_SUBSTEPS: Final[int] = 256
_FASTMATH = {"contract"}
_FAR = 1.0e30


@njit(inline="always")
def _deriv(cf, KN, nkd, nkb, nkr, degressive, stops_on, X, U0, U1, T, inv_dt, D, S, V, F, TF):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """Right-hand side at states ``X`` (4, W) and lane times ``T`` (since the sample) into
    ``D`` (4, W); also the working space ``S``, relative velocity ``V``, suspension force ``F``
    and dynamic tire force ``TF`` (contact force minus static load) of every lane."""
    W = LANES
    for j in range(W):
        u = U0[j] + (U1[j] - U0[j]) * (T[j] * inv_dt)
        s = X[0, j] - X[1, j]
        v = X[2, j] - X[3, j]
        S[j] = s
        V[j] = v
        if degressive:
            neg = v < 0.0
            c = cf[C_CC, j] if neg else cf[C_CR, j]
            d = cf[C_DC, j] if neg else cf[C_DR, j]
            fd = c * v / (1.0 + d * abs(v))
        else:
            fd = cf[C_DA, j] + cf[C_DS0, j] * v
        F[j] = cf[C_K1, j] * s + fd
        tf = cf[C_K2, j] * (u - X[1, j])
        TF[j] = max(tf, cf[C_TIRE_LO, j] - cf[C_W, j])
    for i in range(nkd):
        for j in range(W):
            F[j] += KN[1, i, j] * max(0.0, V[j] - KN[0, i, j])
    if stops_on:
        for i in range(nkb):
            for j in range(W):
                F[j] -= KN[3, i, j] * max(0.0, -S[j] - KN[2, i, j])
        for i in range(nkr):
            for j in range(W):
                F[j] += KN[5, i, j] * max(0.0, S[j] - KN[4, i, j])
    for j in range(W):
        D[0, j] = X[2, j]
        D[1, j] = X[3, j]
        D[2, j] = -F[j] * cf[C_INV_M1, j]
        D[3, j] = (F[j] + TF[j]) * cf[C_INV_M2, j]


@njit(inline="always")
def _axpy(XS, X, H, c, D):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """``XS = X + c·H·D`` lane-wise (H per lane)."""
    for q in range(4):
        for j in range(LANES):
            XS[q, j] = X[q, j] + (c * H[j]) * D[q, j]


@njit(inline="always")
def _reduce(R, I, q, j, v, k):  # type: ignore[no-untyped-def]  # noqa: E741  # pragma: no cover
    """Fold output ``q``'s value ``v`` at sample ``k`` into lane ``j``'s max/min (first index)
    and sum of squares."""
    m = R[q, j]
    I[q, j] = k if v > m else I[q, j]
    R[q, j] = max(m, v)
    m = R[N_OUT + q, j]
    I[N_OUT + q, j] = k if v < m else I[N_OUT + q, j]
    R[N_OUT + q, j] = min(m, v)
    R[2 * N_OUT + q, j] += v * v


@njit(cache=True, nogil=True, fastmath=_FASTMATH)
def nonlinear_kernel(  # type: ignore[no-untyped-def]
    coef,
    kn,
    nk,
    degressive,
    row,
    scale,
    road,
    dt,
    theta,
    n_parts,
    p_lo,
    p_hi,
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
    """Run the parts ``p_lo <= p < p_hi`` of ``n_parts`` (contiguous lane chunks; the driver
    runs the parts in threads, this function releases the GIL) of the batch: ``coef``
    (B, N_COEF), knots ``kn`` (B, 6, K) with ``nk`` = (damper, bump, rebound) knot counts, road
    rows ``row``/``scale`` (B,) of ``road`` (R, N). Results:
    ``red_f`` (B, 15) = max, min, sum of squares of the 5 outputs (acceleration, tire force,
    working space, road holding, contact force), ``red_i`` (B, 10) their first sample indices,
    ``counts`` (B, 3) samples airborne / on the bump stop / on the rebound stop; per-part
    envelopes ``env_f``/``env_i`` (n_parts, 10, N) (the driver merges them in batch order);
    ``hist`` (n_hist, B, N)
    with ``hist_slot`` (N_OUT + 1,) the row of each output's history (-1: none), the last the
    relative velocity ``z1' - z2'`` [m/s] (for the element forces).
    """
    W = LANES
    B = coef.shape[0]
    N = road.shape[1]
    K = kn.shape[2]
    nkd, nkb, nkr = nk[0], nk[1], nk[2]
    inv_dt = 1.0 / dt
    n_chunks = (B + W - 1) // W
    for p in range(p_lo, p_hi):
        c_lo = (p * n_chunks) // n_parts
        c_hi = ((p + 1) * n_chunks) // n_parts
        if do_env:
            for q in range(N_OUT):
                for k in range(N):
                    env_f[p, q, k] = -np.inf
                    env_f[p, N_OUT + q, k] = np.inf
                    env_i[p, q, k] = -1
                    env_i[p, N_OUT + q, k] = -1
        cf = np.empty((N_COEF, W))
        KN = np.empty((6, K, W))
        rw = np.empty(W, dtype=np.intp)
        sc = np.empty(W)
        U0 = np.empty(W)
        U1 = np.empty(W)
        X = np.empty((4, W))
        X0 = np.empty((4, W))
        XS = np.empty((4, W))
        D1 = np.empty((4, W))
        D2 = np.empty((4, W))
        D3 = np.empty((4, W))
        D4 = np.empty((4, W))
        S = np.empty(W)
        V = np.empty(W)
        F = np.empty(W)
        TF = np.empty(W)
        T = np.zeros(W)
        TS = np.empty(W)
        H = np.empty(W)
        H2 = np.empty(W)
        TAU = np.empty(W)
        NS = np.empty(W, dtype=np.int64)
        Y = np.empty((N_OUT + 1, W))
        R = np.empty((3 * N_OUT, W))
        I = np.empty((2 * N_OUT, W), dtype=np.int64)  # noqa: E741
        CNT = np.empty((3, W), dtype=np.int64)
        for c in range(c_lo, c_hi):
            b0 = c * W
            nv = min(W, B - b0)
            for j in range(W):
                b = b0 + min(j, nv - 1)
                for q in range(N_COEF):
                    cf[q, j] = coef[b, q]
                for r in range(6):
                    for i in range(K):
                        KN[r, i, j] = kn[b, r, i]
                rw[j] = row[b]
                sc[j] = scale[b]
                u0 = sc[j] * road[rw[j], 0]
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
                for q in range(3):
                    CNT[q, j] = 0
            for k in range(N):
                kn1 = min(k + 1, N - 1)
                for j in range(W):
                    U1[j] = sc[j] * road[rw[j], kn1]
                    T[j] = 0.0
                # which lanes may touch a stop within the interval (with a margin)
                any_stop = False
                for j in range(W):
                    s = X[0, j] - X[1, j]
                    v = X[2, j] - X[3, j]
                    mg = dt * (2.0 * abs(v) + dt * 1.0e3)
                    nb = nkb > 0 and -s - KN[2, 0, j] + mg > 0.0
                    nr = nkr > 0 and s - KN[4, 0, j] + mg > 0.0
                    any_stop = any_stop or nb or nr
                _deriv(
                    cf, KN, nkd, nkb, nkr, degressive, any_stop, X, U0, U1, T, inv_dt, D1, S, V,
                    F, TF,
                )  # fmt: skip
                k64 = np.int64(k)
                for j in range(W):
                    acc = D1[2, j]
                    tf = TF[j]
                    ws = S[j]
                    rh = X[1, j] - U0[j]
                    cfo = cf[C_W, j] + tf
                    _reduce(R, I, 0, j, acc, k64)
                    _reduce(R, I, 1, j, tf, k64)
                    _reduce(R, I, 2, j, ws, k64)
                    _reduce(R, I, 3, j, rh, k64)
                    _reduce(R, I, 4, j, cfo, k64)
                    Y[0, j] = acc
                    Y[1, j] = tf
                    Y[2, j] = ws
                    Y[3, j] = rh
                    Y[4, j] = cfo
                    Y[N_OUT, j] = V[j]
                    raw = cf[C_W, j] + cf[C_K2, j] * (U0[j] - X[1, j])
                    CNT[0, j] += 1 if raw < 0.0 else 0
                    CNT[1, j] += 1 if (nkb > 0 and -ws > KN[2, 0, j]) else 0
                    CNT[2, j] += 1 if (nkr > 0 and ws > KN[4, 0, j]) else 0
                if do_hist:
                    for o in range(N_OUT + 1):
                        sl = hist_slot[o]
                        if sl >= 0:
                            for j in range(nv):
                                hist[sl, b0 + j, k] = Y[o, j]
                if do_env:
                    for o in range(N_OUT):
                        for j in range(nv):
                            y = Y[o, j]
                            if y > env_f[p, o, k]:
                                env_f[p, o, k] = y
                                env_i[p, o, k] = b0 + j
                            if y < env_f[p, N_OUT + o, k]:
                                env_f[p, N_OUT + o, k] = y
                                env_i[p, N_OUT + o, k] = b0 + j
                if k == N - 1:
                    break
                # substep counts: 0 = the exact linear step
                n_max = 0
                for j in range(W):
                    s = S[j]
                    v = V[j]
                    arel = abs(D1[2, j] - D1[3, j])
                    mg = dt * (2.0 * abs(v) + dt * (2.0 * arel + 100.0))
                    kst = 0.0
                    near = False
                    if any_stop:
                        for i in range(nkb):
                            hit = -s - KN[2, i, j] + mg > 0.0
                            kst += KN[3, i, j] if hit else 0.0
                            near = near or hit
                        for i in range(nkr):
                            hit = s - KN[4, i, j] + mg > 0.0
                            kst += KN[5, i, j] if hit else 0.0
                            near = near or hit
                    # the tire's gap to lift-off and its rate
                    du = (U1[j] - U0[j]) * inv_dt
                    raw = cf[C_W, j] + cf[C_K2, j] * (U0[j] - X[1, j])
                    rate = abs(du - X[3, j])
                    mt = cf[C_K2, j] * dt * (2.0 * rate + dt * (2.0 * abs(D1[3, j]) + 100.0))
                    lift = cf[C_TIRE_LO, j] == 0.0 and raw - mt <= 0.0
                    linear = cf[C_LIN, j] != 0.0 and not near and not lift
                    lam = cf[C_LAM, j] + np.sqrt(kst * (cf[C_INV_M1, j] + cf[C_INV_M2, j]))
                    n = min(MAX_SUBSTEPS, max(1, int(np.ceil(dt * lam / theta))))
                    n = 0 if linear else n
                    NS[j] = n
                    n_max = max(n_max, n)
                    for q in range(4):
                        X0[q, j] = X[q, j]
                for i in range(n_max):
                    for j in range(W):
                        n = NS[j]
                        H[j] = dt / n if i < n else 0.0
                    if i > 0:
                        _deriv(
                            cf, KN, nkd, nkb, nkr, degressive, any_stop, X, U0, U1, T, inv_dt,
                            D1, S, V, F, TF,
                        )  # fmt: skip
                    # the first predicted kink in (0, H): linear extrapolation of each
                    # switching function g (a crossing where g·g' < 0 at -g/g')
                    for j in range(W):
                        TAU[j] = _FAR
                    for i2 in range(nkd):
                        for j in range(W):
                            g = V[j] - KN[0, i2, j]
                            g1 = D1[2, j] - D1[3, j]
                            t = -g / g1 if g * g1 < 0.0 else _FAR
                            TAU[j] = min(TAU[j], t)
                    if degressive:
                        for j in range(W):
                            g = V[j]
                            g1 = D1[2, j] - D1[3, j]
                            t = -g / g1 if g * g1 < 0.0 else _FAR
                            TAU[j] = min(TAU[j], t)
                    for j in range(W):
                        if cf[C_TIRE_LO, j] == 0.0:
                            u = U0[j] + (U1[j] - U0[j]) * (T[j] * inv_dt)
                            g = cf[C_W, j] + cf[C_K2, j] * (u - X[1, j])
                            g1 = cf[C_K2, j] * ((U1[j] - U0[j]) * inv_dt - X[3, j])
                            t = -g / g1 if g * g1 < 0.0 else _FAR
                            TAU[j] = min(TAU[j], t)
                    if any_stop:
                        for i2 in range(nkb):
                            for j in range(W):
                                g = -S[j] - KN[2, i2, j]
                                g1 = -V[j]
                                t = -g / g1 if g * g1 < 0.0 else _FAR
                                TAU[j] = min(TAU[j], t)
                        for i2 in range(nkr):
                            for j in range(W):
                                g = S[j] - KN[4, i2, j]
                                g1 = V[j]
                                t = -g / g1 if g * g1 < 0.0 else _FAR
                                TAU[j] = min(TAU[j], t)
                    for j in range(W):
                        h = H[j]
                        t = TAU[j]
                        tau = t if (t > 0.02 * h and t < 0.98 * h) else 0.5 * h
                        TAU[j] = tau
                        H2[j] = h - tau
                    # two RK4 steps: TAU, then H - TAU
                    for half in range(2):
                        HH = TAU if half == 0 else H2
                        if half == 1:
                            _deriv(
                                cf, KN, nkd, nkb, nkr, degressive, any_stop, X, U0, U1, T,
                                inv_dt, D1, S, V, F, TF,
                            )  # fmt: skip
                        _axpy(XS, X, HH, 0.5, D1)
                        for j in range(W):
                            TS[j] = T[j] + 0.5 * HH[j]
                        _deriv(
                            cf, KN, nkd, nkb, nkr, degressive, any_stop, XS, U0, U1, TS, inv_dt,
                            D2, S, V, F, TF,
                        )  # fmt: skip
                        _axpy(XS, X, HH, 0.5, D2)
                        _deriv(
                            cf, KN, nkd, nkb, nkr, degressive, any_stop, XS, U0, U1, TS, inv_dt,
                            D3, S, V, F, TF,
                        )  # fmt: skip
                        _axpy(XS, X, HH, 1.0, D3)
                        for j in range(W):
                            TS[j] = T[j] + HH[j]
                        _deriv(
                            cf, KN, nkd, nkb, nkr, degressive, any_stop, XS, U0, U1, TS, inv_dt,
                            D4, S, V, F, TF,
                        )  # fmt: skip
                        for q in range(4):
                            for j in range(W):
                                X[q, j] += (HH[j] / 6.0) * (
                                    (D1[q, j] + D4[q, j]) + 2.0 * (D2[q, j] + D3[q, j])
                                )
                        for j in range(W):
                            T[j] = TS[j]
                # the exact linear step for the lanes that took no substep
                for j in range(W):
                    if NS[j] == 0:
                        x0, x1, x2, x3 = X0[0, j], X0[1, j], X0[2, j], X0[3, j]
                        u, un = U0[j], U1[j]
                        for q in range(4):
                            a = C_FOH + 4 * q
                            X[q, j] = (
                                cf[a, j] * x0
                                + (cf[a + 1, j] * x1 + (cf[C_FOH + 16 + q, j] * u
                                                        + cf[C_FOH + 20 + q, j] * un))
                            ) + (cf[a + 2, j] * x2 + cf[a + 3, j] * x3)  # fmt: skip
                    U0[j] = U1[j]
            for j in range(nv):
                b = b0 + j
                for q in range(3 * N_OUT):
                    red_f[b, q] = R[q, j]
                for q in range(2 * N_OUT):
                    red_i[b, q] = I[q, j]
                for q in range(3):
                    counts[b, q] = CNT[q, j]
