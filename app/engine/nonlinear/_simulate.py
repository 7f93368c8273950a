"""Driver of the nonlinear quarter-car kernel: packing, validation, results."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import Final

import numpy as np
from numpy.typing import ArrayLike, NDArray

from app.engine.nonlinear._elements import (
    Damper,
    Elements,
    hinge_form,
    per_variant,
    stop_knot_rows,
    table_force,
)
from app.engine.nonlinear._kernel import (
    C_CC,
    C_CR,
    C_DA,
    C_DC,
    C_DR,
    C_DS0,
    C_FOH,
    C_INV_M1,
    C_INV_M2,
    C_K1,
    C_K2,
    C_LAM,
    C_LIN,
    C_TIRE_LO,
    C_W,
    N_COEF,
    N_OUT,
    nonlinear_kernel,
)
from app.engine.nonlinear._regime import regime_kernel
from app.engine.nonlinear._weighted import WkFilter, chunk_variants, weighted_in_chunks
from app.engine.quarter_car import QuarterCarParams, check_dt
from app.engine.simulate import LANES, SimulationResult, check_threads, pack_coefficients

__all__ = [
    "DEFAULT_THETA",
    "ELEMENT_FORCES",
    "FRACTIONS",
    "OUTPUTS",
    "NonlinearResult",
    "element_forces_at",
    "pack_nonlinear",
    "pack_regimes",
    "simulate_nonlinear",
]

#: The outputs, in the kernel's order: the linear kernel's four, then the contact force.
OUTPUTS: Final[tuple[str, ...]] = (
    "acceleration",
    "tire_force",
    "working_space",
    "road_holding",
    "contact_force",
)
#: The share of the samples with (names of :attr:`NonlinearResult.fractions`): the contact force
#: below zero before the tire's clip (``airborne``: with the unilateral tire the wheel is off the
#: road; with the linear tire it pulls), the bump and the rebound stop engaged.
FRACTIONS: Final[tuple[str, ...]] = ("airborne", "bump_stop", "rebound_stop")
#: The element forces' histories of ``simulate_nonlinear(..., element_forces=True)`` [N].
ELEMENT_FORCES: Final[tuple[str, ...]] = ("damper_force", "bump_stop_force", "rebound_stop_force")
#: RK4 substep control of the degressive damper's kernel: ``dt/n·λ <= θ`` (see :mod:`._kernel`).
#: The error this gives is measured against ``solve_ivp`` in tests/test_nonlinear.py (below 1e-6
#: of every output's range). The other elements are piecewise linear: :mod:`._regime` steps them
#: exactly per regime and does not read θ.
DEFAULT_THETA: Final[float] = 0.1
#: Slope changes of a table below this fraction of its largest are collinear points (no kink):
#: the regime kernel drops them (the force changes by at most that fraction of a slope times
#: the penetration).
_COLLINEAR: Final[float] = 1.0e-9


NonlinearResult = SimulationResult
"""The nonlinear simulator's result: a :class:`~app.engine.simulate.SimulationResult` whose
``fractions`` hold, per name of :data:`FRACTIONS`, the share ``(B,)`` of the ``N`` samples in
that state."""


def pack_nonlinear(
    params: QuarterCarParams, g: ArrayLike, elements: Elements, dt: float
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int64], bool]:
    """Per-variant coefficients ``coef`` (B, N_COEF), knots ``kn`` (B, 6, K), knot counts and
    whether the damper is degressive (module docstring of :mod:`._kernel`)."""
    B = len(params)
    grav = per_variant("g", np.asarray(g, dtype=np.float64), B)
    if not np.all(np.isfinite(grav)) or np.any(grav <= 0.0):
        raise ValueError("g must be positive and finite")
    damper = elements.damper
    degressive = damper is not None and damper.kind == "degressive"
    # the linear step's damping rate: c1, or the linear damper's rate (any positive value for a
    # nonlinear damper, whose lanes never take the linear step)
    if damper is None:
        c_lin = params.c1
        lin = np.ones(B)
    else:
        c_lin = per_variant("damper compression", damper.compression, B)
        lin = np.full(B, 1.0 if damper.is_linear else 0.0)
    base = QuarterCarParams(params.m1, params.m2, params.k1, c_lin, params.k2)
    foh = pack_coefficients(base, dt)
    coef = np.zeros((B, N_COEF))
    coef[:, C_INV_M1] = 1.0 / params.m1
    coef[:, C_INV_M2] = 1.0 / params.m2
    coef[:, C_K1] = params.k1
    coef[:, C_K2] = params.k2
    coef[:, C_W] = (params.m1 + params.m2) * grav
    coef[:, C_TIRE_LO] = 0.0 if elements.tire == "unilateral" else -np.inf
    coef[:, C_LIN] = lin
    coef[:, C_FOH : C_FOH + 24] = foh[:, :24]
    d_e: list[NDArray[np.float64]] = []
    d_ds: list[NDArray[np.float64]] = []
    if damper is None:
        coef[:, C_DS0] = params.c1
        c_max = params.c1
    elif damper.kind == "table":
        x, y = np.array(damper.points).T
        a, s0, e, ds = hinge_form(x, y)
        # the constant so that F(0) = 0 exactly (the table passes through (0, 0) to 1e-9)
        a = -float(np.sum(ds * np.maximum(0.0, -e)))
        coef[:, C_DA] = a
        coef[:, C_DS0] = s0
        d_e = [np.full(B, v) for v in e]
        d_ds = [np.full(B, v) for v in ds]
        c_max = damper.max_slope
    elif degressive:
        coef[:, C_CC] = per_variant("damper compression", damper.compression, B)
        coef[:, C_CR] = per_variant("damper rebound", damper.rebound, B)
        coef[:, C_DC] = per_variant("damper compression_degressivity", damper.d_compression, B)
        coef[:, C_DR] = per_variant("damper rebound_degressivity", damper.d_rebound, B)
        c_max = np.maximum(coef[:, C_CC], coef[:, C_CR])
    else:
        cc = per_variant("damper compression", damper.compression, B)
        cr = per_variant("damper rebound", damper.rebound, B)
        coef[:, C_DS0] = cc
        if damper.kind == "bilinear" and not damper.is_linear:
            d_e = [np.zeros(B)]
            d_ds = [cr - cc]
        c_max = np.maximum(cc, cr)
    inv = 1.0 / params.m1 + 1.0 / params.m2
    coef[:, C_LAM] = np.sqrt((params.k1 + params.k2) * inv) + per_variant("c", c_max, B) * inv
    rows = [(d_e, d_ds), *stop_knot_rows(elements, B)]
    K = max(1, *(len(r[0]) for r in rows))
    kn = np.zeros((B, 6, K))
    kn[:, 0::2, :] = 1.0e30
    for r, (es, dss) in enumerate(rows):
        for i, (e_i, ds_i) in enumerate(zip(es, dss, strict=True)):
            kn[:, 2 * r, i] = e_i
            kn[:, 2 * r + 1, i] = ds_i
    nk = np.array([len(r[0]) for r in rows], dtype=np.int64)
    return coef, kn, nk, degressive


RegimePack = tuple[
    NDArray[np.float64],
    NDArray[np.float64],
    NDArray[np.float64],
    NDArray[np.float64],
    NDArray[np.float64],
    NDArray[np.float64],
    NDArray[np.float64],
]


def _kinks(e: NDArray[np.float64], ds: NDArray[np.float64]) -> NDArray[np.bool_]:
    """The knots of a hinge form that are kinks (slope change above :data:`_COLLINEAR` of the
    largest)."""
    return np.asarray(np.abs(ds) > _COLLINEAR * max(float(np.max(np.abs(ds), initial=0.0)), 1e-300))


def _piecewise(damper: Damper) -> bool:
    """Whether the damper's force is piecewise linear (every kind but the degressive with a
    nonzero degressivity: with zero it is the bilinear damper)."""
    return damper.kind != "degressive" or bool(
        np.all(damper.d_compression == 0.0) and np.all(damper.d_rebound == 0.0)
    )


def pack_regimes(params: QuarterCarParams, g: ArrayLike, elements: Elements) -> RegimePack:
    """The piecewise-linear elements as segments for :func:`._regime.regime_kernel`:
    ``var`` (B, 7), the stops' knots on the working space ``sk`` (B, nS - 1) with each
    segment's slope ``sK`` and constant ``sF`` (B, nS), the damper's knots on the relative
    velocity ``dk`` (B, nD - 1) with ``dC``, ``dF`` (B, nD). Not for a degressive damper with a
    nonzero degressivity (ValueError)."""
    B = len(params)
    grav = per_variant("g", np.asarray(g, dtype=np.float64), B)
    if not np.all(np.isfinite(grav)) or np.any(grav <= 0.0):
        raise ValueError("g must be positive and finite")
    var = np.empty((B, 7))
    var[:, 0] = 1.0 / params.m1
    var[:, 1] = 1.0 / params.m2
    var[:, 2] = params.k1
    var[:, 3] = params.k2
    var[:, 4] = (params.m1 + params.m2) * grav
    var[:, 5] = -np.inf
    var[:, 6] = np.inf
    # the stops on s: bump knots at s = -(clearance + e) (active below), rebound knots at
    # s = clearance + e (active above), each adding ds·s - ds·knot to F where active
    knots: list[NDArray[np.float64]] = []
    slopes: list[NDArray[np.float64]] = []
    below: list[bool] = []
    for stop, sign, col in ((elements.bump_stop, -1.0, 5), (elements.rebound_stop, 1.0, 6)):
        if stop is None:
            continue
        clearance = per_variant("stop clearance", stop.clearance, B)
        var[:, col] = sign * clearance
        e, ds = stop.knots()
        keep = _kinks(e, ds)
        for e_i, ds_i in zip(e[keep], ds[keep], strict=True):
            knots.append(sign * (clearance + e_i))
            slopes.append(np.full(B, ds_i))
            below.append(sign < 0.0)
    if knots:
        sk = np.stack(knots, axis=1)
        order = np.argsort(sk[0])
        sk = np.ascontiguousarray(sk[:, order])
        if np.any(np.diff(sk, axis=1) <= 0.0):
            raise ValueError("stop knots must be distinct")  # pragma: no cover - clearances > 0
        dsk = np.stack(slopes, axis=1)[:, order]
        blw = np.array(below)[order]
    else:
        sk = np.zeros((B, 0))
        dsk = np.zeros((B, 0))
        blw = np.zeros(0, dtype=bool)
    nS = sk.shape[1] + 1
    sK = np.zeros((B, nS))
    sF = np.zeros((B, nS))
    for i in range(sk.shape[1]):
        seg = slice(0, i + 1) if blw[i] else slice(i + 1, nS)
        sK[:, seg] += dsk[:, i : i + 1]
        sF[:, seg] -= (dsk[:, i] * sk[:, i])[:, None]
    damper = elements.damper
    if damper is None or damper.is_linear:
        c = (
            params.c1
            if damper is None
            else per_variant("damper compression", damper.compression, B)
        )
        dk = np.zeros((B, 0))
        dC = np.asarray(c, dtype=np.float64).reshape(B, 1).copy()
        dF = np.zeros((B, 1))
    elif damper.kind == "table":
        x, y = np.array(damper.points).T
        _, s0, e, ds = hinge_form(x, y)
        a = -float(np.sum(ds * np.maximum(0.0, -e)))
        keep = _kinks(e, ds)
        e, ds = e[keep], ds[keep]
        dk = np.tile(e, (B, 1))
        dC = np.tile(s0 + np.concatenate([[0.0], np.cumsum(ds)]), (B, 1))
        dF = np.tile(a - np.concatenate([[0.0], np.cumsum(ds * e)]), (B, 1))
    elif damper.kind == "bilinear" or (damper.kind == "degressive" and _piecewise(damper)):
        dk = np.zeros((B, 1))
        dC = np.stack(
            [
                per_variant("damper compression", damper.compression, B),
                per_variant("damper rebound", damper.rebound, B),
            ],
            axis=1,
        )
        dF = np.zeros((B, 2))
    else:
        raise ValueError("a degressive damper with a nonzero degressivity is not piecewise linear")
    return (
        var,
        np.ascontiguousarray(sk),
        sK,
        sF,
        np.ascontiguousarray(dk),
        np.ascontiguousarray(dC),
        dF,
    )


def _in_parts(run: Callable[[int], object], n_parts: int) -> None:
    """``run(p)`` for every part ``p < n_parts``, in threads if more than one (the kernels
    release the GIL)."""
    if n_parts == 1:
        run(0)
    else:
        with ThreadPoolExecutor(n_parts) as pool:
            list(pool.map(run, range(n_parts)))


def _merge_envelopes(env_f: NDArray[np.float64], env_i: NDArray[np.int64]) -> None:
    """The parts' envelopes ``(n_parts, 10, N)`` merged into part 0 in batch order (a later
    part wins only where strictly beyond: the lowest variant attaining each extreme)."""
    for p in range(1, env_f.shape[0]):
        up = env_f[p, :N_OUT] > env_f[0, :N_OUT]
        lo = env_f[p, N_OUT:] < env_f[0, N_OUT:]
        env_f[0, :N_OUT][up] = env_f[p, :N_OUT][up]
        env_i[0, :N_OUT][up] = env_i[p, :N_OUT][up]
        env_f[0, N_OUT:][lo] = env_f[p, N_OUT:][lo]
        env_i[0, N_OUT:][lo] = env_i[p, N_OUT:][lo]


def element_forces_at(
    elements: Elements,
    c1: ArrayLike,
    ws: NDArray[np.float64],
    v: NDArray[np.float64],
) -> dict[str, NDArray[np.float64]]:
    """The element forces (:data:`ELEMENT_FORCES`) ``(B, N)`` [N] from the working space and
    the relative velocity histories ``(B, N)`` (rebound positive): the force laws of
    :mod:`._elements` evaluated per variant; the damper's force ``F_d(v)`` (``c1·v`` with
    ``c1`` (B,) [N s/m] the linear rate where ``elements.damper`` is None), each stop's force
    (>= 0) at its penetration beyond its clearance (zero without the stop)."""
    B = ws.shape[0]
    damper = elements.damper
    if damper is None:
        fd = per_variant("c1", np.asarray(c1, dtype=np.float64), B)[:, None] * v
    elif damper.kind == "table":
        fd = table_force(damper.points, v)
    else:
        cc, cr, dc, dr = (
            per_variant(n, a, B)[:, None]
            for n, a in (
                ("damper compression", damper.compression),
                ("damper rebound", damper.rebound),
                ("damper compression_degressivity", damper.d_compression),
                ("damper rebound_degressivity", damper.d_rebound),
            )
        )
        fd = np.where(v < 0.0, cc * v / (1.0 + dc * np.abs(v)), cr * v / (1.0 + dr * np.abs(v)))
    out = {"damper_force": fd}
    for name, stop, pen in (
        ("bump_stop_force", elements.bump_stop, -ws),
        ("rebound_stop_force", elements.rebound_stop, ws),
    ):
        if stop is None:
            out[name] = np.zeros_like(ws)
        else:
            gap = per_variant("stop clearance", stop.clearance, B)[:, None]
            out[name] = stop.force(pen - gap)
    return out


def simulate_nonlinear(
    params: QuarterCarParams,
    road: ArrayLike,
    dt: float,
    elements: Elements,
    *,
    g: ArrayLike = 9.81,
    road_index: ArrayLike | None = None,
    road_scale: ArrayLike | None = None,
    outputs: Sequence[str] = OUTPUTS,
    histories: bool = False,
    envelope: bool = False,
    threads: int | None = None,
    theta: float = DEFAULT_THETA,
    element_forces: bool = False,
    weighted_rms: bool = False,
    stats: dict[str, NDArray[np.float64]] | None = None,
) -> NonlinearResult:
    """Simulate ``B`` quarter cars with nonlinear elements on sampled roads (fused reductions).

    The contract of :func:`app.engine.simulate.simulate` (road rows, scales, start at rest in
    static equilibrium on the road at ``t = 0``, the road linear between samples, extremes at the
    samples, optional histories and envelopes), for the outputs :data:`OUTPUTS`:

    * ``acceleration`` ``z1''`` [m/s²] with every element force,
    * ``tire_force`` the contact force minus the static load ``W = (m1 + m2)·g`` [N] (with the
      unilateral tire ``>= -W``),
    * ``working_space`` ``z1 - z2``, ``road_holding`` ``z2 - ξ`` [m],
    * ``contact_force`` ``W + tire_force`` [N] (its ``rms`` is that of its dynamic part, the tire
      force's, as for the linear model).

    ``elements`` (:class:`Elements`): the tire, damper (None: the linear ``params.c1``) and
    stops, their rates and clearances per variant. ``g`` [m/s²]: scalar or ``(B,)``. ``theta``:
    the RK4 substep control (:data:`DEFAULT_THETA`; smaller is more accurate). The result's
    ``fractions`` are the shares of :data:`FRACTIONS`. ``element_forces=True`` (implies
    ``histories``) adds the histories :data:`ELEMENT_FORCES` [N] at the samples: the damper's
    force ``F_d(v)`` (rebound positive) and each stop's force (>= 0, zero without the stop).
    ``weighted_rms=True`` adds the ISO 2631-1 ``W_k``-weighted RMS of the acceleration
    (``result.weighted_rms["acceleration"]``, (B,) [m/s²], over all ``N`` samples): the
    kernel's acceleration samples filtered exactly for their first-order hold
    (:mod:`._weighted`, ``O(dt²)`` from the continuous response's); without histories a batch
    whose acceleration history would exceed :data:`._weighted.CHUNK_BYTES` runs in chunks of
    variants. Results do not depend on ``threads`` (bitwise) nor on the other variants of the
    batch.
    ``stats``, if given, receives ``event_fraction`` ``(B,)``: the share of the sample intervals
    that were not one exact step of a regime (:mod:`._regime`; 1 for a degressive damper with a
    nonzero degressivity, whose every interval is RK4-substepped by :mod:`._kernel`).
    """
    if not isinstance(params, QuarterCarParams):
        raise ValueError(f"params must be a QuarterCarParams, got {type(params).__name__}")
    if not isinstance(elements, Elements):
        raise ValueError(f"elements must be an Elements, got {type(elements).__name__}")
    dt = check_dt(dt)
    if not (np.isfinite(theta) and 0.0 < theta <= 1.0):
        raise ValueError(f"theta must be in (0, 1], got {theta!r}")
    names = tuple(outputs)
    bad = [n for n in names if n not in OUTPUTS] or (
        ["duplicates"] if len(set(names)) != len(names) else []
    )
    if bad or not names:
        raise ValueError(f"outputs must be distinct names of {OUTPUTS}, got {names}")
    road_arr = np.asarray(road, dtype=np.float64)
    if road_arr.ndim == 1:
        road_arr = road_arr[None, :]
    if road_arr.ndim != 2 or road_arr.size == 0 or not np.all(np.isfinite(road_arr)):
        raise ValueError("road must be a finite array of shape (N,) or (R, N)")
    road_arr = np.ascontiguousarray(road_arr)
    B = len(params)
    R, N = road_arr.shape
    row = np.zeros(B, dtype=np.intp) if road_index is None else np.asarray(road_index)
    row = np.ascontiguousarray(np.broadcast_to(row, (B,)), dtype=np.intp)
    if np.any(row < 0) or np.any(row >= R):
        raise ValueError(f"road_index values must lie in [0, {R - 1}]")
    scale = np.ones(B) if road_scale is None else np.asarray(road_scale, dtype=np.float64)
    scale = np.ascontiguousarray(np.broadcast_to(scale, (B,)), dtype=np.float64)
    if not np.all(np.isfinite(scale)):
        raise ValueError("road_scale must be finite")
    n_threads = check_threads(threads)
    if (
        weighted_rms
        and stats is None
        and not (histories or element_forces)
        and chunk_variants(N) < B
    ):
        return weighted_in_chunks(
            simulate_nonlinear, params, road_arr, dt, elements, chunk_variants(N), g=g,
            road_index=row, road_scale=scale, outputs=names, envelope=envelope,
            threads=threads, theta=theta, weighted_rms=True,
        )  # fmt: skip
    degressive = elements.damper is not None and not _piecewise(elements.damper)
    n_chunks = (B + LANES - 1) // LANES
    n_parts = max(1, min(n_threads, n_chunks))
    histories = histories or element_forces
    # history rows: the requested outputs; with the element forces the relative velocity (the
    # kernel's extra slot N_OUT) and, if not requested, the working space
    hist_slot = np.full(N_OUT + 1, -1, dtype=np.intp)
    n_hist = 0
    if histories:
        for s, name in enumerate(names):
            hist_slot[OUTPUTS.index(name)] = s
        n_hist = len(names)
        if element_forces:
            hist_slot[N_OUT] = n_hist
            n_hist += 1
            if "working_space" not in names:
                hist_slot[OUTPUTS.index("working_space")] = n_hist
                n_hist += 1
    if weighted_rms and hist_slot[0] < 0:  # the acceleration's history, for the W_k filter
        hist_slot[0] = n_hist
        n_hist += 1
    hist = np.empty((n_hist, B, N)) if n_hist else np.empty((0, 0, 0))
    red_f = np.empty((B, 3 * N_OUT))
    red_i = np.empty((B, 2 * N_OUT), dtype=np.int64)
    # the regime kernel's fourth count: its event steps (``stats["event_fraction"]``)
    counts = np.zeros((B, 3 if degressive else 4), dtype=np.int64)
    n_env = N if envelope else 0
    env_f = np.empty((n_parts, 2 * N_OUT, n_env))
    env_i = np.empty((n_parts, 2 * N_OUT, n_env), dtype=np.int64)
    if degressive:
        coef, kn, nk, _ = pack_nonlinear(params, g, elements, dt)

        def part(p: int) -> None:
            nonlinear_kernel(
                coef, kn, nk, degressive, row, scale, road_arr, dt, float(theta), n_parts, p,
                p + 1, bool(envelope), n_hist > 0, hist_slot, red_f, red_i, counts, env_f,
                env_i, hist,
            )  # fmt: skip

    else:
        pack = pack_regimes(params, g, elements)
        unilateral = elements.tire == "unilateral"
        bounds = [(p * n_chunks) // n_parts for p in range(n_parts + 1)]

        def part(p: int) -> None:
            regime_kernel(
                bounds[p], bounds[p + 1], *pack, unilateral, row, scale, road_arr, dt,
                bool(envelope), n_hist > 0, hist_slot, red_f, red_i, counts, env_f[p],
                env_i[p], hist,
            )  # fmt: skip

    _in_parts(part, n_parts)
    if envelope:
        _merge_envelopes(env_f, env_i)
    if stats is not None:
        stats["event_fraction"] = (
            counts[:, 3] / max(N - 1, 1) if counts.shape[1] > 3 else np.ones(B)
        )
    at = {name: OUTPUTS.index(name) for name in names}
    hists = {n: hist[s] for s, n in enumerate(names)} if histories else None
    if element_forces and hists is not None:
        hists.update(
            element_forces_at(
                elements,
                params.c1,
                hist[hist_slot[OUTPUTS.index("working_space")]],
                hist[hist_slot[N_OUT]],
            )
        )
    weighted = None
    if weighted_rms:
        wk = WkFilter(B, dt)
        wk.update(hist[hist_slot[0]], n_threads)
        weighted = {"acceleration": wk.rms()}
    rms_row = {n: (1 if n == "contact_force" else o) for n, o in at.items()}
    ef, ei = env_f[0], env_i[0].astype(np.intp)
    return NonlinearResult(
        outputs=names,
        n_variants=B,
        n_steps=N,
        dt=dt,
        maximum={n: red_f[:, o].copy() for n, o in at.items()},
        minimum={n: red_f[:, N_OUT + o].copy() for n, o in at.items()},
        rms={n: np.sqrt(red_f[:, 2 * N_OUT + rms_row[n]] / N) for n in at},
        argmax_time={n: red_i[:, o].astype(np.intp) for n, o in at.items()},
        argmin_time={n: red_i[:, N_OUT + o].astype(np.intp) for n, o in at.items()},
        histories=hists,
        envelope_max={n: ef[o].copy() for n, o in at.items()} if envelope else None,
        envelope_min={n: ef[N_OUT + o].copy() for n, o in at.items()} if envelope else None,
        envelope_argmax={n: ei[o].copy() for n, o in at.items()} if envelope else None,
        envelope_argmin={n: ei[N_OUT + o].copy() for n, o in at.items()} if envelope else None,
        output_units={
            "acceleration": "m/s^2",
            "tire_force": "N",
            "working_space": "m",
            "road_holding": "m",
            "contact_force": "N",
        },
        fractions={f: counts[:, i] / N for i, f in enumerate(FRACTIONS)},
        weighted_rms=weighted,
    )
