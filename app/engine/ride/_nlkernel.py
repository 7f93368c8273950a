"""The numba kernel of the nonlinear ride models (half and full car; variants in lanes, fused
reductions).

The model, positions from static equilibrium (``q`` the ``n`` degrees of freedom, ``M``
diagonal)::

    M q'' = −K_r q − C_r q' − Σ_c F_c·w_c + Σ_c T_c·e_wheel(c)

``K_r``/``C_r``: every spring and damper but the tires and the suspension dampers (the
suspension springs, the anti-roll bars, the seat); per corner ``c`` the suspension coordinate
``δ_c = w_c·q`` (working space, rebound positive) and its rate ``v_c = w_c·q'``, the suspension
element force ``F_c = F_d(v_c) − F_bump(−δ_c − gap_b) + F_rebound(δ_c − gap_r)`` (the damper in
the hinge form of :mod:`app.engine.nonlinear._elements` or the degressive law, the stops as
knot sums), and the dynamic tire force ``T_c = max(k2·(ξ_c − z_wheel), lo_c)`` with
``lo_c = −W_c`` (the static corner load) for a unilateral tire, ``−∞`` for a linear one.

Integration per road sample interval and lane, as the quarter car's kernel
(:mod:`app.engine.nonlinear._kernel`): the exact first-order-hold step of the linear model
when the lane's dampers are linear and no stop or lift-off can be reached within the interval
(a margin ``dt·(2|rate| + dt·(2|accel| + 100))`` on every gap). With bilinear dampers (a
single knot at ``v = 0``) and nothing else in reach, the exact step of the *regime* of the
dampers' velocity signs at the start (:func:`regime_coef`: per lane and regime, computed on
the regime's first use in a chunk), kept if at the end every tire is on the road, every stop
off, and every bilinear damper's velocity ``v_c`` kept its sign: the cubic Hermite interpolant
of ``v_c`` from its values and accelerations at both ends has its Bézier control points on the
start's side by the margin ``h·(|v_c'(0)| + |v_c'(h)|)·(h·λ)³/24`` (the test of
:mod:`app.engine.nonlinear._regime`: an estimate of the interpolant's error, not a proof).
Otherwise (and for the degressive and table dampers) ``n = ceil(dt·λ/θ)`` classical RK4
substeps from the start. A substep is up to three RK4 steps, each ending at the first predicted
kink over all corners in what remains of the substep (a damper knot, a degressive damper's
``v = 0``, lift-off or touch-down, a stop knot; the first zero of the switching function's
quadratic extrapolation from its value, rate and acceleration at the step's start, linear for
the damper knots): without a kink the substep is taken in halves, after a kink the next kink
is sought in the rest, the third step takes what is left. So RK4 rarely steps over a kink of
its right-hand side (one per corner and substep where several corners switch at once).
``λ`` is the linear model's largest rate (``sqrt(ρ(M⁻¹K)) + ρ(M⁻¹C_max)``, per variant) plus
``sqrt(k_stop·w_c·M⁻¹·w_c)`` of the stops in reach. Every lane is computed from its own data
only (lanes with fewer substeps take zero-length steps), so results do not depend on the batch
or the thread count.
"""

from __future__ import annotations

import math
from typing import Final

import numpy as np
from numba import njit, prange

from app.engine.simulate import LANES

#: Substep limit per sample interval.
MAX_SUBSTEPS: Final[int] = 256
#: Output kinds (``out_kind``): an acceleration of degree of freedom ``idx``; a corner's tire
#: force, working space, road holding, contact force, suspension rate ``v_c = w_c·q'`` (the
#: damper's velocity, rebound positive).
K_ACC, K_TIRE, K_WS, K_RH, K_CONTACT, K_RATE = 0, 1, 2, 3, 4, 5
#: Layout slots (``lay``): offsets of the packed per-variant rows.
(
    L_MINV,
    L_KR,
    L_CR,
    L_WS,
    L_K2,
    L_W,
    L_TLO,
    L_UNI,
    L_DA,
    L_DS0,
    L_CC,
    L_DC,
    L_CRB,
    L_DR,
    L_IMS,
    L_LAM,
    L_LIN,
    L_AD,
    L_G0,
    L_G1,
    L_X0,
    L_SIZE,
) = range(22)
_FASTMATH = {"contract"}
_FAR = 1.0e30


@njit(inline="always")
def _deriv(cf, lay, KN, nk, deg, wd, sp, n, nc, stops_on, X, U0, U1, T, inv_dt, D, S, V, TF, F, G):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """Right-hand side at states ``X`` (2n, W) and lane times ``T`` into ``D`` (2n, W); per
    corner the working space ``S``, its rate ``V``, the dynamic tire force ``TF`` and the
    suspension element force ``F`` (nc, W); ``G`` (n, W) scratch."""
    W = LANES
    oKR, oCR, oWS = lay[L_KR], lay[L_CR], lay[L_WS]
    for i in range(n):
        for j in range(W):
            G[i, j] = 0.0
    # the non-zero entries of K_r and C_r, then each corner's of w_c (``sp``: the kernel's
    # ``structure``)
    nkr = sp[0]
    for p in range(nkr):
        i = sp[1 + 2 * p]
        m = sp[2 + 2 * p]
        for j in range(W):
            G[i, j] -= cf[oKR + i * n + m, j] * X[m, j]
    ocr = 1 + 2 * nkr
    for p in range(sp[ocr]):
        i = sp[ocr + 1 + 2 * p]
        m = sp[ocr + 2 + 2 * p]
        for j in range(W):
            G[i, j] -= cf[oCR + i * n + m, j] * X[n + m, j]
    ows = ocr + 1 + 2 * sp[ocr]
    for c in range(nc):
        # lanes innermost everywhere (the loops vectorize across the lanes)
        for j in range(W):
            S[c, j] = 0.0
            V[c, j] = 0.0
        for tq in range(sp[ows + c * (n + 1)]):
            m = sp[ows + c * (n + 1) + 1 + tq]
            for j in range(W):
                w = cf[oWS + c * n + m, j]
                S[c, j] += w * X[m, j]
                V[c, j] += w * X[n + m, j]
        if deg[c] != 0:
            oc, ocr_, odc, odr = lay[L_CC] + c, lay[L_CRB] + c, lay[L_DC] + c, lay[L_DR] + c
            for j in range(W):
                v = V[c, j]
                neg = v < 0.0
                cc = cf[oc, j] if neg else cf[ocr_, j]
                dd = cf[odc, j] if neg else cf[odr, j]
                F[c, j] = cc * v / (1.0 + dd * abs(v))
        else:
            oda, ods = lay[L_DA] + c, lay[L_DS0] + c
            for j in range(W):
                F[c, j] = cf[oda, j] + cf[ods, j] * V[c, j]
        ok2, otl, zw = lay[L_K2] + c, lay[L_TLO] + c, wd[c]
        for j in range(W):
            u = U0[c, j] + (U1[c, j] - U0[c, j]) * (T[j] * inv_dt)
            tf = cf[ok2, j] * (u - X[zw, j])
            TF[c, j] = max(tf, cf[otl, j])
        for i in range(nk[c, 0]):
            for j in range(W):
                F[c, j] += KN[c, 1, i, j] * max(0.0, V[c, j] - KN[c, 0, i, j])
        if stops_on:
            for i in range(nk[c, 1]):
                for j in range(W):
                    F[c, j] -= KN[c, 3, i, j] * max(0.0, -S[c, j] - KN[c, 2, i, j])
            for i in range(nk[c, 2]):
                for j in range(W):
                    F[c, j] += KN[c, 5, i, j] * max(0.0, S[c, j] - KN[c, 4, i, j])
        for tq in range(sp[ows + c * (n + 1)]):
            m = sp[ows + c * (n + 1) + 1 + tq]
            for j in range(W):
                G[m, j] -= F[c, j] * cf[oWS + c * n + m, j]
        for j in range(W):
            G[zw, j] += TF[c, j]
    om = lay[L_MINV]
    for i in range(n):
        for j in range(W):
            D[i, j] = X[n + i, j]
            D[n + i, j] = G[i, j] * cf[om + i, j]


@njit(inline="always")
def _axpy(XS, X, H, c, D, n2):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """``XS = X + c·H·D`` lane-wise (H per lane)."""
    for q in range(n2):
        for j in range(LANES):
            XS[q, j] = X[q, j] + (c * H[j]) * D[q, j]


@njit(inline="always")
def _crossing(TAU, g, g1, j):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """Fold the predicted zero ``-g/g1`` of a switching function into ``TAU[j]``."""
    t = -g / g1 if g * g1 < 0.0 else _FAR
    TAU[j] = min(TAU[j], t)


@njit(inline="always")
def _crossing2(TAU, g, g1, g2, j):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """Fold the first positive zero of the quadratic extrapolation ``g + g1·t + g2·t²/2`` of a
    switching function into ``TAU[j]`` (the linear one's where ``g2 = 0``)."""
    if g2 == 0.0:
        _crossing(TAU, g, g1, j)
        return
    disc = g1 * g1 - 2.0 * g2 * g
    if disc < 0.0:
        return
    q = -0.5 * (g1 + (np.sqrt(disc) if g1 >= 0.0 else -np.sqrt(disc)))
    t = _FAR
    r1 = q / (0.5 * g2)
    if r1 > 0.0:
        t = r1
    if q != 0.0:
        r2 = g / q
        if r2 > 0.0 and r2 < t:
            t = r2
    TAU[j] = min(TAU[j], t)


#: ``_THR[n]``: the largest ``x`` with ``x^n/n! <= 1.1e-16`` (a Taylor series of a matrix of
#: norm ``x`` needs the first ``n`` with ``x <= _THR[n]`` terms).
_THR = np.array(
    [0.0] + [math.exp((math.log(1.1e-16) + math.lgamma(n + 1)) / n) for n in range(1, 41)]
)


@njit(cache=True, nogil=True, fastmath=_FASTMATH)
def regime_coef(cf, lay, KN, nk, wd, n, nc, j, r, h, out, A, E, T, E2):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """The exact first-order-hold step over ``h`` of lane ``j``'s model in the damper regime
    ``r`` into ``out`` (n2² + 2·n2·nc + n·(n2 + nc): ``Φ`` row-major, then ``Γ0``, ``Γ1``
    (n2, nc) row-major, then the accelerations' rows of ``A`` over ``[x, u]`` (n, n2 + nc)):
    every tire on the road, no stop engaged, corner ``c``'s damper at the slope
    ``ds0 + ds1`` if bit ``c`` of ``r`` is set (its velocity above its single knot at 0), else
    ``ds0``. ``E = exp(h·A)`` of the augmented system ``[x, u, u']`` (``u`` the road inputs,
    ``u'`` their constant rates) by its Taylor series at ``h/2^s`` (``‖h·A‖∞/2^s <= 1/2``, to
    the term bound 1.1e-16), squared ``s`` times; ``A``, ``E``, ``T``, ``E2`` (na, na) scratch,
    ``na = 2n + 2nc``."""
    n2 = 2 * n
    na = n2 + 2 * nc
    oKR, oCR, oWS, oM, oK2, oDS = (
        lay[L_KR], lay[L_CR], lay[L_WS], lay[L_MINV], lay[L_K2], lay[L_DS0],
    )  # fmt: skip
    for a in range(na):
        for b in range(na):
            A[a, b] = 0.0
    for i in range(n):
        A[i, n + i] = 1.0
        for m in range(n):
            A[n + i, m] = -cf[oKR + i * n + m, j]
            A[n + i, n + m] = -cf[oCR + i * n + m, j]
    for c in range(nc):
        slope = cf[oDS + c, j]
        if nk[c, 0] > 0 and (r >> c) & 1:
            slope += KN[c, 1, 0, j]
        for i in range(n):
            wi = cf[oWS + c * n + i, j]
            for m in range(n):
                A[n + i, n + m] -= slope * wi * cf[oWS + c * n + m, j]
        zw = wd[c]
        A[n + zw, zw] -= cf[oK2 + c, j]
        A[n + zw, n2 + c] += cf[oK2 + c, j]
        A[n2 + c, n2 + nc + c] = 1.0
    for i in range(n):
        mi = cf[oM + i, j]
        for b in range(na):
            A[n + i, b] *= mi
    # the accelerations' rows of A over [x, u] (the end's accelerations in the regime)
    oa = n2 * n2 + 2 * n2 * nc
    for i in range(n):
        for b in range(n2 + nc):
            out[oa + i * (n2 + nc) + b] = A[n + i, b]
    nrm = 0.0
    for a in range(na):
        rs = 0.0
        for b in range(na):
            rs += abs(A[a, b])
        nrm = max(nrm, rs)
    s = 0
    while h * nrm > 0.5 * 2.0**s and s < 60:
        s += 1
    hs = h / 2.0**s
    hr = hs * nrm
    n_terms = 1
    while hr > _THR[n_terms] and n_terms < 40:
        n_terms += 1
    # E = Σ (hs·A)^k/k! (T the current term)
    for a in range(na):
        for b in range(na):
            E[a, b] = 1.0 if a == b else 0.0
            T[a, b] = E[a, b]
    for k in range(1, n_terms + 1):
        ck = hs / k
        for a in range(na):
            for b in range(na):
                E2[a, b] = 0.0
            for q in range(na):
                t = T[a, q] * ck
                if t != 0.0:
                    for b in range(na):
                        E2[a, b] += t * A[q, b]
        for a in range(na):
            for b in range(na):
                T[a, b] = E2[a, b]
                E[a, b] += E2[a, b]
    for _ in range(s):
        for a in range(na):
            for b in range(na):
                E2[a, b] = 0.0
            for q in range(na):
                t = E[a, q]
                for b in range(na):
                    E2[a, b] += t * E[q, b]
        for a in range(na):
            for b in range(na):
                E[a, b] = E2[a, b]
    inv_h = 1.0 / h
    o0 = n2 * n2
    o1 = o0 + n2 * nc
    for a in range(n2):
        for b in range(n2):
            out[a * n2 + b] = E[a, b]
        for c in range(nc):
            out[o0 + a * nc + c] = E[a, n2 + c] - E[a, n2 + nc + c] * inv_h
            out[o1 + a * nc + c] = E[a, n2 + nc + c] * inv_h


@njit(cache=True, nogil=True, parallel=True, fastmath=_FASTMATH)
def ride_nonlinear_kernel(  # type: ignore[no-untyped-def]
    P,
    lay,
    kn,
    nk,
    deg,
    wd,
    sp,
    dims,
    out_kind,
    out_idx,
    rows,
    scale,
    road,
    dt,
    theta,
    n_parts,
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
    """Run the batch: packed rows ``P`` (B, lay[L_SIZE]) (:mod:`._nonlinear` packs them), knots
    ``kn`` (B, nc, 6, K) with counts ``nk`` (nc, 3) = (damper, bump, rebound), ``deg`` (nc,)
    degressive dampers, ``wd`` (nc,) each corner's wheel degree of freedom, ``sp`` the
    structure (``[n_K, (i, m)..., n_C, (i, m)..., then per corner n_w, m... (n slots)]``: the
    non-zero entries of ``K_r``, ``C_r`` and each ``w_c``), ``dims`` = (n, nc);
    the outputs ``out_kind``/``out_idx`` (ny,); each corner's road row ``rows`` (B, nc) of
    ``road`` (R, N) times ``scale`` (B, nc). Results: ``red_f`` (B, 3·ny) = max, min, sum of
    squares (a contact force's of its dynamic part), ``red_i`` (B, 2·ny) first indices,
    ``counts`` (B, 3·nc) the samples airborne / on the bump stop / on the rebound stop per
    corner, envelopes ``env_f``/``env_i`` (n_parts, 2·ny, N) reduced into part 0, histories
    ``hist`` (n_hist, B, N) at ``hist_slot`` (ny,) (-1: none)."""
    for p in prange(n_parts):
        _ride_part(
            p, P, lay, kn, nk, deg, wd, sp, dims, out_kind, out_idx, rows, scale, road, dt,
            theta, n_parts, do_env, do_hist, hist_slot, red_f, red_i, counts, env_f, env_i,
            hist,
        )  # fmt: skip
    ny = out_kind.shape[0]
    N = road.shape[1]
    if do_env:
        for p in range(1, n_parts):
            for q in range(ny):
                for k in range(N):
                    if env_f[p, q, k] > env_f[0, q, k]:
                        env_f[0, q, k] = env_f[p, q, k]
                        env_i[0, q, k] = env_i[p, q, k]
                    if env_f[p, ny + q, k] < env_f[0, ny + q, k]:
                        env_f[0, ny + q, k] = env_f[p, ny + q, k]
                        env_i[0, ny + q, k] = env_i[p, ny + q, k]


@njit(cache=True, nogil=True, fastmath=_FASTMATH)
def _ride_part(  # type: ignore[no-untyped-def]
    p,
    P,
    lay,
    kn,
    nk,
    deg,
    wd,
    sp,
    dims,
    out_kind,
    out_idx,
    rows,
    scale,
    road,
    dt,
    theta,
    n_parts,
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
    """Part ``p`` of ``n_parts`` of :func:`ride_nonlinear_kernel`'s batch: its chunks of lanes
    and its envelopes ``env_f[p]`` / ``env_i[p]``. A function of its own, called from the
    kernel's parallel loop, so that numba's parallel passes see one call rather than this
    body (their copy propagation over it took most of the compile)."""
    W = LANES
    n, nc = dims[0], dims[1]
    n2 = 2 * n
    ny = out_kind.shape[0]
    B = P.shape[0]
    NP = P.shape[1]
    N = road.shape[1]
    K = kn.shape[3]
    inv_dt = 1.0 / dt
    n_chunks = (B + W - 1) // W
    oAD, oG0, oG1, oX0 = lay[L_AD], lay[L_G0], lay[L_G1], lay[L_X0]
    ows = 1 + 2 * sp[0]
    ows += 1 + 2 * sp[ows]
    oWS, oK2, oW, oUNI, _oIMS = lay[L_WS], lay[L_K2], lay[L_W], lay[L_UNI], lay[L_IMS]
    na = n2 + 2 * nc
    NR = 1 << nc
    NCOEF = n2 * n2 + 2 * n2 * nc + n * (n2 + nc)
    o_g0 = n2 * n2
    o_g1 = o_g0 + n2 * nc
    o_a = o_g1 + n2 * nc
    any_nl_damper = False
    for c in range(nc):
        any_nl_damper = any_nl_damper or nk[c, 0] > 0 or deg[c] != 0
    c_lo = (p * n_chunks) // n_parts
    c_hi = ((p + 1) * n_chunks) // n_parts
    if do_env:
        for q in range(ny):
            for k in range(N):
                env_f[p, q, k] = -np.inf
                env_f[p, ny + q, k] = np.inf
                env_i[p, q, k] = -1
                env_i[p, ny + q, k] = -1
    cf = np.empty((NP, W))
    KN = np.empty((nc, 6, K, W))
    rw = np.empty((nc, W), dtype=np.intp)
    sc = np.empty((nc, W))
    U0 = np.empty((nc, W))
    U1 = np.empty((nc, W))
    X = np.empty((n2, W))
    X0 = np.empty((n2, W))
    XS = np.empty((n2, W))
    D1 = np.empty((n2, W))
    D2 = np.empty((n2, W))
    D3 = np.empty((n2, W))
    D4 = np.empty((n2, W))
    S = np.empty((nc, W))
    V = np.empty((nc, W))
    TF = np.empty((nc, W))
    F = np.empty((nc, W))
    G = np.empty((n, W))
    T = np.zeros(W)
    TS = np.empty(W)
    H = np.empty(W)
    HH = np.empty(W)
    REM = np.empty(W)
    TAU = np.empty(W)
    NS = np.empty(W, dtype=np.int64)
    Y = np.empty((ny, W))
    R = np.empty((3 * ny, W))
    I = np.empty((2 * ny, W), dtype=np.int64)  # noqa: E741
    CNT = np.empty((3 * nc, W), dtype=np.int64)
    # the regime steps: per lane and regime the exact step's coefficients (computed on
    # the regime's first use in the chunk), the lanes' modes, regimes, start values
    RC = np.empty((W, NR, NCOEF))
    DONE = np.zeros((W, NR), dtype=np.int64)
    AA = np.empty((na, na))
    AE = np.empty((na, na))
    AT = np.empty((na, na))
    AE2 = np.empty((na, na))
    MODE = np.zeros(W, dtype=np.int64)
    RG = np.zeros(W, dtype=np.int64)
    EL = np.zeros(W, dtype=np.int64)
    RGOK = np.zeros(W, dtype=np.int64)
    V0 = np.empty((nc, W))
    QD = np.empty(n)
    A0 = np.empty((nc, W))
    for ch in range(c_lo, c_hi):
        b0 = ch * W
        nv = min(W, B - b0)
        for j in range(W):
            b = b0 + min(j, nv - 1)
            for q in range(NP):
                cf[q, j] = P[b, q]
            for c in range(nc):
                for r in range(6):
                    for i in range(K):
                        KN[c, r, i, j] = kn[b, c, r, i]
                rw[c, j] = rows[b, c]
                sc[c, j] = scale[b, c]
                U0[c, j] = sc[c, j] * road[rw[c, j], 0]
            # at rest in the linear model's equilibrium on the inputs at t = 0
            for i in range(n):
                x = 0.0
                for c in range(nc):
                    x += cf[oX0 + i * nc + c, j] * U0[c, j]
                X[i, j] = x
                X[n + i, j] = 0.0
            for q in range(ny):
                R[q, j] = -np.inf
                R[ny + q, j] = np.inf
                R[2 * ny + q, j] = 0.0
            for q in range(2 * ny):
                I[q, j] = 0
            for q in range(3 * nc):
                CNT[q, j] = 0
            for r in range(NR):
                DONE[j, r] = 0
            # whether the lane's dampers are linear on either side of v = 0 (linear or
            # bilinear: a regime step applies)
            okl = 1
            for c in range(nc):
                knot0 = nk[c, 0] == 0 or KN[c, 0, 0, j] == 0.0
                if deg[c] != 0 or nk[c, 0] > 1 or cf[lay[L_DA] + c, j] != 0.0 or not knot0:
                    okl = 0
            RGOK[j] = okl
        for k in range(N):
            kn1 = min(k + 1, N - 1)
            for c in range(nc):
                for j in range(W):
                    U1[c, j] = sc[c, j] * road[rw[c, j], kn1]
            for j in range(W):
                T[j] = 0.0
            # whether any lane may touch a stop within the interval (with a margin)
            any_stop = False
            for c in range(nc):
                for j in range(W):
                    s = 0.0
                    v = 0.0
                    for tq in range(sp[ows + c * (n + 1)]):
                        m = sp[ows + c * (n + 1) + 1 + tq]
                        w = cf[oWS + c * n + m, j]
                        s += w * X[m, j]
                        v += w * X[n + m, j]
                    mg = dt * (2.0 * abs(v) + dt * 1.0e3)
                    nb = nk[c, 1] > 0 and -s - KN[c, 2, 0, j] + mg > 0.0
                    nr = nk[c, 2] > 0 and s - KN[c, 4, 0, j] + mg > 0.0
                    any_stop = any_stop or nb or nr
            _deriv(
                cf, lay, KN, nk, deg, wd, sp, n, nc, any_stop, X, U0, U1, T, inv_dt, D1, S, V,
                TF, F, G,
            )  # fmt: skip
            k64 = np.int64(k)
            for q in range(ny):
                kind = out_kind[q]
                ix = out_idx[q]
                for j in range(W):
                    if kind == K_ACC:
                        y = D1[n + ix, j]
                    elif kind == K_TIRE:
                        y = TF[ix, j]
                    elif kind == K_WS:
                        y = S[ix, j]
                    elif kind == K_RH:
                        y = X[wd[ix], j] - U0[ix, j]
                    elif kind == K_RATE:
                        y = V[ix, j]
                    else:
                        y = cf[oW + ix, j] + TF[ix, j]
                    Y[q, j] = y
                    m = R[q, j]
                    I[q, j] = k64 if y > m else I[q, j]
                    R[q, j] = max(m, y)
                    m = R[ny + q, j]
                    I[ny + q, j] = k64 if y < m else I[ny + q, j]
                    R[ny + q, j] = min(m, y)
                    yd = TF[ix, j] if kind == K_CONTACT else y
                    R[2 * ny + q, j] += yd * yd
            for c in range(nc):
                for j in range(W):
                    raw = cf[oW + c, j] + cf[oK2 + c, j] * (U0[c, j] - X[wd[c], j])
                    CNT[c, j] += 1 if raw < 0.0 else 0
                    CNT[nc + c, j] += 1 if (nk[c, 1] > 0 and -S[c, j] > KN[c, 2, 0, j]) else 0
                    CNT[2 * nc + c, j] += 1 if (nk[c, 2] > 0 and S[c, j] > KN[c, 4, 0, j]) else 0
            if do_hist:
                for q in range(ny):
                    sl = hist_slot[q]
                    if sl >= 0:
                        for j in range(nv):
                            hist[sl, b0 + j, k] = Y[q, j]
            if do_env:
                for q in range(ny):
                    for j in range(nv):
                        y = Y[q, j]
                        if y > env_f[p, q, k]:
                            env_f[p, q, k] = y
                            env_i[p, q, k] = b0 + j
                        if y < env_f[p, ny + q, k]:
                            env_f[p, ny + q, k] = y
                            env_i[p, ny + q, k] = b0 + j
            if k == N - 1:
                break
            # substep counts: 0 = the exact linear step
            n_max = 0
            for j in range(W):
                kst_max = 0.0
                near = False
                lift = False
                for c in range(nc):
                    s = S[c, j]
                    v = V[c, j]
                    arel = 0.0
                    for tq in range(sp[ows + c * (n + 1)]):
                        m = sp[ows + c * (n + 1) + 1 + tq]
                        arel += cf[oWS + c * n + m, j] * D1[n + m, j]
                    mg = dt * (2.0 * abs(v) + dt * (2.0 * abs(arel) + 100.0))
                    kst = 0.0
                    if any_stop:
                        for i in range(nk[c, 1]):
                            hit = -s - KN[c, 2, i, j] + mg > 0.0
                            kst += KN[c, 3, i, j] if hit else 0.0
                            near = near or hit
                        for i in range(nk[c, 2]):
                            hit = s - KN[c, 4, i, j] + mg > 0.0
                            kst += KN[c, 5, i, j] if hit else 0.0
                            near = near or hit
                    kst_max = max(kst_max, kst * cf[lay[L_IMS] + c, j])
                    # the tire's gap to lift-off and its rate
                    zw = wd[c]
                    du = (U1[c, j] - U0[c, j]) * inv_dt
                    raw = cf[oW + c, j] + cf[oK2 + c, j] * (U0[c, j] - X[zw, j])
                    rate = abs(du - X[n + zw, j])
                    mt = (
                        cf[oK2 + c, j] * dt * (2.0 * rate + dt * (2.0 * abs(D1[n + zw, j]) + 100.0))
                    )
                    lift = lift or (cf[oUNI + c, j] != 0.0 and raw - mt <= 0.0)
                linear = cf[lay[L_LIN], j] != 0.0 and not near and not lift
                EL[j] = 1 if (not near and not lift) else 0
                lam = cf[lay[L_LAM], j] + np.sqrt(kst_max)
                ns = min(MAX_SUBSTEPS, max(1, int(np.ceil(dt * lam / theta))))
                ns = 0 if linear else ns
                NS[j] = ns
                n_max = max(n_max, ns)
                for q in range(n2):
                    X0[q, j] = X[q, j]
            # the regime step: the lanes with a bilinear damper, no stop or lift-off in
            # reach, take the exact step of the regime of their dampers' velocities' signs
            # at the start; kept if every such velocity's cubic Hermite interpolant keeps
            # its sign (the Bézier test of :mod:`app.engine.nonlinear._regime`), the end
            # off the stops and on the road; else the RK4 substeps
            n_reg = 0
            for j in range(W):
                m_ = 1 if (NS[j] > 0 and EL[j] != 0 and RGOK[j] != 0) else 0
                MODE[j] = m_
                n_reg += m_
            if n_reg > 0:
                for c in range(nc):
                    for j in range(W):
                        a = 0.0
                        for tq in range(sp[ows + c * (n + 1)]):
                            m = sp[ows + c * (n + 1) + 1 + tq]
                            a += cf[oWS + c * n + m, j] * D1[n + m, j]
                        V0[c, j] = V[c, j]
                        A0[c, j] = a
                for j in range(W):
                    if MODE[j] != 0:
                        rr = 0
                        for c in range(nc):
                            if nk[c, 0] > 0 and V0[c, j] > 0.0:
                                rr += 1 << c
                        RG[j] = rr
                        if DONE[j, rr] == 0:
                            regime_coef(
                                cf, lay, KN, nk, wd, n, nc, j, rr, dt, RC[j, rr], AA, AE, AT,
                                AE2,
                            )  # fmt: skip
                            DONE[j, rr] = 1
                        for q in range(n2):
                            x = 0.0
                            for m in range(n2):
                                x += RC[j, rr, q * n2 + m] * X0[m, j]
                            for c in range(nc):
                                x += (
                                    RC[j, rr, o_g0 + q * nc + c] * U0[c, j]
                                    + RC[j, rr, o_g1 + q * nc + c] * U1[c, j]
                                )
                            X[q, j] = x
                h3 = dt / 3.0
                for j in range(W):
                    if MODE[j] != 0:
                        # the end's accelerations in the regime (its rows of A)
                        rr = RG[j]
                        for i2 in range(n):
                            x = 0.0
                            for m in range(n2):
                                x += RC[j, rr, o_a + i2 * (n2 + nc) + m] * X[m, j]
                            for c in range(nc):
                                x += RC[j, rr, o_a + i2 * (n2 + nc) + n2 + c] * U1[c, j]
                            QD[i2] = x
                        hr = dt * cf[lay[L_LAM], j]
                        mu = dt * hr * hr * hr / 24.0
                        ok = True
                        for c in range(nc):
                            s1 = 0.0
                            v1 = 0.0
                            a1 = 0.0
                            for tq in range(sp[ows + c * (n + 1)]):
                                m = sp[ows + c * (n + 1) + 1 + tq]
                                w = cf[oWS + c * n + m, j]
                                s1 += w * X[m, j]
                                v1 += w * X[n + m, j]
                                a1 += w * QD[m]
                            # on the road and off the stops at the end
                            raw = cf[oW + c, j] + cf[oK2 + c, j] * (U1[c, j] - X[wd[c], j])
                            ok = ok and (cf[oUNI + c, j] == 0.0 or raw > 0.0)
                            if nk[c, 1] > 0:
                                ok = ok and -s1 < KN[c, 2, 0, j]
                            if nk[c, 2] > 0:
                                ok = ok and s1 < KN[c, 4, 0, j]
                            if nk[c, 0] > 0:
                                sg = 1.0 if V0[c, j] > 0.0 else -1.0
                                v0 = sg * V0[c, j]
                                v1 = sg * v1
                                a0 = sg * A0[c, j]
                                a1 = sg * a1
                                ma = mu * (abs(a0) + abs(a1))
                                ok = (
                                    ok and v0 > 0.0 and v1 > 0.0
                                    and v0 + h3 * a0 > ma and v1 - h3 * a1 > ma
                                )  # fmt: skip
                        if ok:
                            NS[j] = 0
                        else:
                            MODE[j] = 0
                            for q in range(n2):
                                X[q, j] = X0[q, j]
                n_max = 0
                for j in range(W):
                    n_max = max(n_max, NS[j])
            for i in range(n_max):
                for j in range(W):
                    ns = NS[j]
                    H[j] = dt / ns if i < ns else 0.0
                # up to three RK4 steps per substep, each ending at the first predicted
                # kink in what remains of it (the quadratic or linear extrapolation of each
                # switching function, :func:`_crossing2`): without a kink in the first
                # search, halves; the third step takes what is left
                for j in range(W):
                    REM[j] = H[j]
                for split in range(3):
                    # the slope at the split's start; the first split of the first substep
                    # starts at the sample, whose slope D1 was computed for its outputs
                    if split > 0 or i > 0:
                        _deriv(
                            cf, lay, KN, nk, deg, wd, sp, n, nc, any_stop, X, U0, U1, T, inv_dt,
                            D1, S, V, TF, F, G,
                        )  # fmt: skip
                    for j in range(W):
                        TAU[j] = _FAR
                    if any_nl_damper:
                        for c in range(nc):
                            for j in range(W):
                                g1 = 0.0
                                for tq in range(sp[ows + c * (n + 1)]):
                                    m = sp[ows + c * (n + 1) + 1 + tq]
                                    g1 += cf[oWS + c * n + m, j] * D1[n + m, j]
                                for i2 in range(nk[c, 0]):
                                    _crossing(TAU, V[c, j] - KN[c, 0, i2, j], g1, j)
                                if deg[c] != 0:
                                    _crossing(TAU, V[c, j], g1, j)
                    for c in range(nc):
                        zw = wd[c]
                        for j in range(W):
                            if cf[oUNI + c, j] != 0.0:
                                u = U0[c, j] + (U1[c, j] - U0[c, j]) * (T[j] * inv_dt)
                                g = cf[oW + c, j] + cf[oK2 + c, j] * (u - X[zw, j])
                                g1 = cf[oK2 + c, j] * (
                                    (U1[c, j] - U0[c, j]) * inv_dt - X[n + zw, j]
                                )
                                g2 = -cf[oK2 + c, j] * D1[n + zw, j]
                                _crossing2(TAU, g, g1, g2, j)
                    if any_stop:
                        for c in range(nc):
                            for j in range(W):
                                a = 0.0
                                for tq in range(sp[ows + c * (n + 1)]):
                                    m = sp[ows + c * (n + 1) + 1 + tq]
                                    a += cf[oWS + c * n + m, j] * D1[n + m, j]
                                TS[j] = a  # the working space's acceleration (scratch)
                            for i2 in range(nk[c, 1]):
                                for j in range(W):
                                    g = -S[c, j] - KN[c, 2, i2, j]
                                    _crossing2(TAU, g, -V[c, j], -TS[j], j)
                            for i2 in range(nk[c, 2]):
                                for j in range(W):
                                    _crossing2(TAU, S[c, j] - KN[c, 4, i2, j], V[c, j], TS[j], j)
                    need = False
                    for j in range(W):
                        r = REM[j]
                        t = TAU[j]
                        # a kink at the very start is the one just reached (split 0) or
                        # the rest of one reached short (a refinement, later splits)
                        kink = t > (0.02 if split == 0 else 0.001) * r and t < 0.98 * r
                        if split == 0:
                            step = t if kink else 0.5 * r
                        elif split == 1:
                            step = t if kink else r
                        else:
                            step = r
                        HH[j] = step
                        REM[j] = r - step
                        need = need or step > 0.0
                    if not need:
                        break
                    # the stages' slopes D2, D3, D4 at the midpoint (twice) and the end, in one
                    # loop: one inlined copy of _deriv instead of three (numba's compile)
                    for stage in range(3):
                        Dp = D1 if stage == 0 else (D2 if stage == 1 else D3)
                        Dn = D2 if stage == 0 else (D3 if stage == 1 else D4)
                        _axpy(XS, X, HH, 1.0 if stage == 2 else 0.5, Dp, n2)
                        if stage == 0:
                            for j in range(W):
                                TS[j] = T[j] + 0.5 * HH[j]
                        elif stage == 2:
                            for j in range(W):
                                TS[j] = T[j] + HH[j]
                        _deriv(
                            cf, lay, KN, nk, deg, wd, sp, n, nc, any_stop, XS, U0, U1, TS,
                            inv_dt, Dn, S, V, TF, F, G,
                        )  # fmt: skip
                    for q in range(n2):
                        for j in range(W):
                            X[q, j] += (HH[j] / 6.0) * (
                                (D1[q, j] + D4[q, j]) + 2.0 * (D2[q, j] + D3[q, j])
                            )
                    more = False
                    for j in range(W):
                        T[j] = TS[j]
                        more = more or REM[j] > 0.0
                    if not more:
                        break
            # the exact linear step for the lanes that took no substep
            for j in range(W):
                if NS[j] == 0 and MODE[j] == 0:
                    for q in range(n2):
                        x = 0.0
                        for m in range(n2):
                            x += cf[oAD + q * n2 + m, j] * X0[m, j]
                        for c in range(nc):
                            x += (
                                cf[oG0 + q * nc + c, j] * U0[c, j]
                                + cf[oG1 + q * nc + c, j] * U1[c, j]
                            )
                        X[q, j] = x
            for c in range(nc):
                for j in range(W):
                    U0[c, j] = U1[c, j]
        for j in range(nv):
            b = b0 + j
            for q in range(3 * ny):
                red_f[b, q] = R[q, j]
            for q in range(2 * ny):
                red_i[b, q] = I[q, j]
            for q in range(3 * nc):
                counts[b, q] = CNT[q, j]
