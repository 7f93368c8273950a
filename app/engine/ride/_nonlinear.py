"""The nonlinear elements of the ride models (per axle: tire, damper, bump and rebound stops) and
their batched time-domain simulator.

Each axle of the half or the full car may have the quarter car's elements
(:mod:`app.engine.nonlinear`): a unilateral tire, a bilinear, degressive or table damper
replacing ``model.<axle>.c1``, bump and rebound stops whose clearances are measured from the
static equilibrium of the corner. The full car's two corners of an axle share the axle's
elements (and their parameter values). The force laws are those of
:mod:`app.engine.nonlinear._elements` (hinge forms, the degressive law); the kernel is
:mod:`._nlkernel`. Sign conventions: :mod:`app.engine.ride` (working space positive in
rebound, the damper's velocity ``v = δ'`` positive in rebound, a tire force compressive
positive).

:class:`RideNonlinearSetup` names the elements' parameters per axle as the spec does
(``model.front.damper.compression``, ``model.rear.bump_stop.clearance``, ...);
:func:`simulate_ride_nonlinear` runs a batch and returns a
:class:`~app.engine.simulate.SimulationResult` with the outputs of the linear ride model (the
tire and contact forces clipped by a unilateral tire, every element force in the
accelerations) and the ``fractions`` ``<corner>_airborne``, ``<corner>_bump_stop``,
``<corner>_rebound_stop``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Final

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray

from app.engine.nonlinear import (
    ELEMENT_FORCES,
    ELEMENT_PARAMETERS,
    Elements,
    NonlinearSetup,
    activity_gaps,
    element_forces_at,
    hinge_form,
    per_variant,
    stop_knot_rows,
)
from app.engine.ride._elements import RideModel
from app.engine.ride._nlkernel import (
    K_ACC,
    K_CONTACT,
    K_RATE,
    K_RH,
    K_TIRE,
    K_WS,
    L_AD,
    L_CC,
    L_CR,
    L_CRB,
    L_DA,
    L_DC,
    L_DR,
    L_DS0,
    L_G0,
    L_G1,
    L_IMS,
    L_K2,
    L_KR,
    L_LAM,
    L_LIN,
    L_MINV,
    L_SIZE,
    L_TLO,
    L_UNI,
    L_W,
    L_WS,
    L_X0,
    ride_nonlinear_kernel,
)
from app.engine.ride._simulate import reduced_result
from app.engine.ride._statespace import discretize, state_space
from app.engine.simulate import LANES, SimulationResult, check_threads

__all__ = [
    "AXLES",
    "RIDE_FRACTIONS",
    "RIDE_THETA",
    "RideNonlinearSetup",
    "ride_activity_gaps",
    "ride_element_force_names",
    "ride_element_parameters",
    "simulate_ride_nonlinear",
]

FloatArray = NDArray[np.float64]

#: The axles that carry elements.
AXLES: Final[tuple[str, ...]] = ("front", "rear")
#: The states whose share of the samples each corner reports (``<corner>_<state>``).
RIDE_FRACTIONS: Final[tuple[str, ...]] = ("airborne", "bump_stop", "rebound_stop")
#: RK4 substep control ``dt/n·λ <= θ`` (:mod:`._nlkernel`); the error it gives is measured
#: against ``solve_ivp`` in tests/test_ride_nonlinear.py: at most 2.4e-7 of an output's range
#: on a road keeping a wheel airborne or on a stop 20-34 % of the time (7e-7 at θ = 0.1, the
#: quarter car's; 1.7e-8, the reference's own floor, at θ = 0.02).
RIDE_THETA: Final[float] = 0.05
_ACCELERATIONS: Final[dict[str, str]] = {
    "acceleration": "heave",
    "pitch_acceleration": "pitch",
    "roll_acceleration": "roll",
    "seat_acceleration": "seat",
}
_KINDS: Final[dict[str, int]] = {
    "tire_force": K_TIRE,
    "working_space": K_WS,
    "road_holding": K_RH,
    "contact_force": K_CONTACT,
}


def ride_element_parameters() -> tuple[str, ...]:
    """Every dotted path an axle's elements may read (``model.front.damper.compression``, ...,
    ``model.rear.rebound_stop.clearance``), front axle first."""
    return tuple(f"model.{a}.{p.split('.', 1)[1]}" for a in AXLES for p in ELEMENT_PARAMETERS)


def ride_element_force_names(corners: Sequence[str]) -> tuple[str, ...]:
    """The element forces' history names of :func:`simulate_ride_nonlinear` with
    ``element_forces=True``: per corner (in ``corners``' order) the quarter car's
    :data:`~app.engine.nonlinear.ELEMENT_FORCES` prefixed by it (``front_left_damper_force``,
    ``front_left_bump_stop_force``, ``front_left_rebound_stop_force``, ...)."""
    return tuple(f"{c}_{name}" for c in corners for name in ELEMENT_FORCES)


def _axle(corner: str) -> str:
    return "front" if corner.startswith("front") else "rear"


def ride_activity_gaps(
    model: RideModel,
    elements: Mapping[str, Elements],
    histories: Mapping[str, ArrayLike],
    g: ArrayLike = 9.81,
) -> dict[str, FloatArray]:
    """The switching functions ``(B, N)`` of every corner's element states, keyed
    ``<corner>_<state>`` as :func:`simulate_ride_nonlinear`'s ``fractions``: per corner the
    quarter car's (:func:`app.engine.nonlinear.activity_gaps`) with its axle's ``elements``,
    ``airborne`` always, each stop its axle has. Positive exactly at the samples the kernel
    counts in the state: ``airborne`` where ``k2·(z_wheel − ξ) − W > 0`` (the contact force
    before the tire's clip negative; ``W`` the corner's static load from ``model``'s
    equilibrium under ``g``, ``k2`` its tire's rate), ``bump_stop`` where
    ``−δ − clearance > 0``, ``rebound_stop`` where ``δ − clearance > 0`` (``δ`` the corner's
    working space, the clearance its axle's stop's).

    ``model`` is the ride model the batch was simulated with (its damping does not enter);
    ``histories`` holds ``<corner>_working_space`` and ``<corner>_road_holding`` ``(B, N)``
    [m] of every corner (:func:`simulate_ride_nonlinear` with ``histories=True``)."""
    B = len(model)
    grav = per_variant("g", g, B)
    out: dict[str, FloatArray] = {}
    for c in model.inputs:
        gaps = activity_gaps(
            elements[_axle(c)],
            {
                "working_space": histories[f"{c}_working_space"],
                "road_holding": histories[f"{c}_road_holding"],
            },
            model.static_force(f"tire_{c}", grav),
            model.stiffness[f"tire_{c}"],
        )
        out |= {f"{c}_{state}": gap for state, gap in gaps.items()}
    return out


@dataclass(frozen=True)
class RideNonlinearSetup:
    """The crisp description of a ride model's elements: per axle (``front``, ``rear``) the
    quarter car's :class:`~app.engine.nonlinear.NonlinearSetup` (an axle not given has none:
    its linear tire and ``model.<axle>.c1``)."""

    axles: Mapping[str, NonlinearSetup] = field(default_factory=dict)

    def __post_init__(self) -> None:
        bad = [a for a in self.axles if a not in AXLES]
        if bad:
            raise ValueError(f"axles must be among {AXLES}, got {bad}")

    def of(self, axle: str) -> NonlinearSetup:
        """The setup of ``axle`` (the linear one if not given)."""
        return self.axles.get(axle, NonlinearSetup())

    @property
    def parameters(self) -> tuple[str, ...]:
        """The dotted paths of the elements' values (``model.<axle>.damper.compression``,
        ...), front axle first."""
        return tuple(
            f"model.{axle}.{p.split('.', 1)[1]}" for axle in AXLES for p in self.of(axle).parameters
        )

    @property
    def replaced(self) -> tuple[str, ...]:
        """The ``model.<axle>.c1`` paths a damper replaces."""
        return tuple(f"model.{a}.c1" for a in AXLES if not self.of(a).uses_c1)

    @property
    def names(self) -> tuple[str, ...]:
        """The nonlinear elements as spec fields (``model.front.tire``, ...)."""
        return tuple(
            f"model.{axle}.{n.split('.', 1)[1]}" for axle in AXLES for n in self.of(axle).names
        )

    def elements(self, values: Mapping[str, ArrayLike]) -> dict[str, Elements]:
        """Each axle's :class:`~app.engine.nonlinear.Elements` from the per-variant values
        keyed by :attr:`parameters`."""
        out = {}
        for axle in AXLES:
            setup = self.of(axle)
            local = {p: values[f"model.{axle}.{p.split('.', 1)[1]}"] for p in setup.parameters}
            out[axle] = setup.elements(local)
        return out


@dataclass
class _Corner:
    """One corner's packed damper, stop and tire data."""

    da: FloatArray
    ds0: FloatArray
    cc: FloatArray
    dc: FloatArray
    crb: FloatArray
    dr: FloatArray
    degressive: bool
    c_lin: FloatArray
    c_max: FloatArray
    linear: FloatArray
    rows: list[tuple[list[FloatArray], list[FloatArray]]]
    unilateral: bool


def _corner(elements: Elements, c1: FloatArray | None, B: int) -> _Corner:
    """The damper of ``elements`` (or the linear ``c1``) and its stops, as the quarter car's
    :func:`app.engine.nonlinear.pack_nonlinear` packs them."""
    z = np.zeros(B)
    damper = elements.damper
    d_e: list[FloatArray] = []
    d_ds: list[FloatArray] = []
    da, ds0, cc, dc, crb, dr = z, z, z, z, z, z
    degressive = False
    if damper is None:
        if c1 is None:
            raise ValueError("a corner without a damper needs its linear c1")
        ds0 = c_lin = c_max = per_variant("c1", c1, B)
        linear = np.ones(B)
    elif damper.kind == "table":
        x, y = np.array(damper.points).T
        _, s0, e, ds = hinge_form(x, y)
        # the constant so that F(0) = 0 exactly (the table passes through (0, 0) to 1e-9)
        da = np.full(B, -float(np.sum(ds * np.maximum(0.0, -e))))
        ds0 = np.full(B, s0)
        d_e = [np.full(B, v) for v in e]
        d_ds = [np.full(B, v) for v in ds]
        c_lin, c_max, linear = np.full(B, s0), damper.max_slope * np.ones(B), z
    elif damper.kind == "degressive":
        degressive = not damper.is_linear
        cc = per_variant("damper compression", damper.compression, B)
        crb = per_variant("damper rebound", damper.rebound, B)
        dc = per_variant("damper compression_degressivity", damper.d_compression, B)
        dr = per_variant("damper rebound_degressivity", damper.d_rebound, B)
        ds0 = cc
        c_lin, c_max = cc, np.maximum(cc, crb)
        linear = np.full(B, 1.0 if damper.is_linear else 0.0)
    else:
        cc_ = per_variant("damper compression", damper.compression, B)
        cr_ = per_variant("damper rebound", damper.rebound, B)
        ds0 = cc_
        if not damper.is_linear:
            d_e, d_ds = [np.zeros(B)], [cr_ - cc_]
        c_lin, c_max = cc_, np.maximum(cc_, cr_)
        linear = np.full(B, 1.0 if damper.is_linear else 0.0)
    rows = [(d_e, d_ds), *stop_knot_rows(elements, B)]
    return _Corner(
        da, ds0, cc, dc, crb, dr, degressive, c_lin, c_max, linear, rows,
        elements.tire == "unilateral",
    )  # fmt: skip


def _spectral_radius(M_inv: FloatArray, X: FloatArray) -> FloatArray:
    """``ρ(M⁻¹X)`` per variant for a diagonal ``M`` (``M_inv`` (B, n)) and a symmetric ``X``
    (B, n, n): the largest eigenvalue of ``M^-1/2 X M^-1/2``."""
    r = np.sqrt(M_inv)
    sym = r[:, :, None] * X * r[:, None, :]
    return np.asarray(np.max(np.abs(np.linalg.eigvalsh(sym)), axis=1))


def _pack(
    model: RideModel,
    elements: Sequence[Elements],
    c1: Sequence[FloatArray | None],
    static: FloatArray,
    dt: float,
) -> tuple[FloatArray, NDArray[np.intp], FloatArray, NDArray[np.int64], NDArray[np.int64],
           NDArray[np.intp], NDArray[np.int64]]:  # fmt: skip
    """The kernel's packed rows ``P``, layout ``lay``, knots ``kn``, knot counts, degressive
    flags, wheel degrees of freedom and structure ``sp`` (:mod:`._nlkernel`)."""
    B, n, nc = len(model), model.n_dofs, model.n_inputs
    n2 = 2 * n
    diag = np.diagonal(model.M, axis1=1, axis2=2)
    if np.any(np.abs(model.M - diag[:, :, None] * np.eye(n)) > 0.0):
        raise ValueError("the nonlinear ride simulator needs a diagonal mass matrix")
    m_inv = 1.0 / diag
    corners = model.inputs
    tires = [f"tire_{c}" for c in corners]
    # every spring but the tires (the kernel adds each tire's force itself)
    KR = np.zeros((B, n, n))
    for name, (w, _) in model.coordinates.items():
        if name not in tires:
            KR += model.stiffness[name][:, None, None] * w[:, :, None] * w[:, None, :]
    WS = np.stack([model.coordinates[f"suspension_{c}"][0] for c in corners], axis=1)  # (B,nc,n)
    wd = np.array([int(np.argmax(model.coordinates[t][0][0])) for t in tires], dtype=np.intp)
    k2 = np.stack([model.stiffness[t] for t in tires], axis=1)
    packed = [_corner(e, c, B) for e, c in zip(elements, c1, strict=True)]
    sizes = {
        L_MINV: n, L_KR: n * n, L_CR: n * n, L_WS: nc * n, L_K2: nc, L_W: nc, L_TLO: nc,
        L_UNI: nc, L_DA: nc, L_DS0: nc, L_CC: nc, L_DC: nc, L_CRB: nc, L_DR: nc, L_IMS: nc,
        L_LAM: 1, L_LIN: 1, L_AD: n2 * n2, L_G0: n2 * nc, L_G1: n2 * nc, L_X0: n * nc,
    }  # fmt: skip
    lay = np.zeros(L_SIZE + 1, dtype=np.intp)
    pos = 0
    for slot in range(L_SIZE):
        lay[slot] = pos
        pos += sizes[slot]
    lay[L_SIZE] = pos
    P = np.zeros((B, pos))

    def put(slot: int, value: FloatArray) -> None:
        P[:, lay[slot] : lay[slot] + sizes[slot]] = value.reshape(B, -1)

    put(L_MINV, m_inv)
    put(L_KR, KR)
    put(L_CR, model.C)
    put(L_WS, WS)
    put(L_K2, k2)
    put(L_W, static)
    uni = np.array([p.unilateral for p in packed])
    put(L_TLO, np.where(uni[None, :], -static, -1.0e300))
    put(L_UNI, np.broadcast_to(uni.astype(np.float64), (B, nc)).copy())
    for slot, attr in ((L_DA, "da"), (L_DS0, "ds0"), (L_CC, "cc"), (L_DC, "dc"),
                       (L_CRB, "crb"), (L_DR, "dr")):  # fmt: skip
        put(slot, np.stack([getattr(p, attr) for p in packed], axis=1))
    put(L_IMS, np.einsum("bcn,bn->bc", WS * WS, m_inv))
    lin = np.all(np.stack([p.linear for p in packed], axis=1) != 0.0, axis=1)
    put(L_LIN, lin.astype(np.float64))
    # the linear model: tires linear, each damper at its linear rate (the lanes whose dampers
    # are not linear never take its exact step)
    c_lin = np.stack([p.c_lin for p in packed], axis=1)
    c_max = np.stack([p.c_max for p in packed], axis=1)
    C_lin = model.C + np.einsum("bc,bci,bcj->bij", c_lin, WS, WS)
    C_max = model.C + np.einsum("bc,bci,bcj->bij", c_max, WS, WS)
    lam = np.sqrt(_spectral_radius(m_inv, model.K)) + _spectral_radius(m_inv, C_max)
    put(L_LAM, lam)
    linear_model = RideModel(
        dofs=model.dofs, inputs=model.inputs, M=model.M, C=C_lin, K=model.K, F=model.F,
        weight=model.weight, coordinates=model.coordinates, stiffness=model.stiffness,
    )  # fmt: skip
    disc = discretize(state_space(linear_model, ()), dt)
    put(L_AD, disc.Ad)
    put(L_G0, disc.G0)
    put(L_G1, disc.G1)
    put(L_X0, model.equilibrium_map())
    K = max(1, *(len(r[0]) for p in packed for r in p.rows))
    kn = np.zeros((B, nc, 6, K))
    kn[:, :, 0::2, :] = 1.0e30
    nk = np.zeros((nc, 3), dtype=np.int64)
    for c, p in enumerate(packed):
        for r, (es, dss) in enumerate(p.rows):
            nk[c, r] = len(es)
            for i, (e_i, ds_i) in enumerate(zip(es, dss, strict=True)):
                kn[:, c, 2 * r, i] = e_i
                kn[:, c, 2 * r + 1, i] = ds_i
    deg = np.array([1 if p.degressive else 0 for p in packed], dtype=np.int64)
    # the structure: the non-zero entries of K_r, C_r and each w_c over the batch (the kernel
    # skips the others: exact, a zero entry adds nothing)
    sp: list[int] = []
    for mat in (KR, model.C):
        pairs = np.argwhere(np.any(mat != 0.0, axis=0))
        sp += [len(pairs), *(int(v) for v in pairs.ravel())]
    for c in range(nc):
        cols = np.flatnonzero(np.any(WS[:, c, :] != 0.0, axis=0))
        sp += [len(cols), *(int(v) for v in cols), *([0] * (n - len(cols)))]
    return P, lay, kn, nk, deg, wd, np.asarray(sp, dtype=np.int64)


def simulate_ride_nonlinear(
    model: RideModel,
    elements: Mapping[str, Elements],
    outputs: Sequence[str],
    road: ArrayLike,
    dt: float,
    *,
    c1: Mapping[str, ArrayLike] | None = None,
    g: ArrayLike = 9.81,
    road_index: ArrayLike | None = None,
    road_scale: ArrayLike | None = None,
    envelope: bool = False,
    histories: bool = False,
    threads: int | None = None,
    theta: float = RIDE_THETA,
    element_forces: bool = False,
) -> SimulationResult:
    """Simulate ``B`` ride-model variants with nonlinear corner elements on sampled roads.

    The contract of :func:`app.engine.ride.simulate_ride` (each input ``m`` is
    ``road_scale[b, m]·road[road_index[b, m]]``, linear between the samples; start at rest in
    the linear model's equilibrium on the inputs at ``t = 0``; extremes at the samples; optional
    envelopes and histories; ``rms`` of a contact force about its static load), with every
    corner's suspension and tire forces given by its axle's elements.

    Parameters
    ----------
    model : RideModel
        The assembled model **without suspension damping** (``model.<axle>.c1 = 0``: every
        suspension damper is an element here), with the outputs named in ``outputs``; its mass
        matrix diagonal (the half and the full car of :mod:`app.engine.ride`).
    elements : mapping axle → Elements
        ``front`` and ``rear`` (:class:`~app.engine.nonlinear.Elements`): the tire, the damper
        (None: the linear ``c1[axle]``), the stops, their values scalars or ``(B,)``; both
        corners of a full-car axle take its elements. The stops' clearances are measured from
        the static equilibrium of the corner.
    outputs : the outputs to reduce (names of ``model.outputs``).
    road, dt, road_index, road_scale, envelope, histories, threads : as
        :func:`~app.engine.ride.simulate_ride` (``threads``: numba threads; results bitwise
        independent of it).
    c1 : mapping axle → damping rate [N s/m], scalars or ``(B,)``; for the axles whose
        ``Elements.damper`` is None.
    g : gravity [m/s²], scalar or ``(B,)``: the static corner loads a unilateral tire clips at.
    theta : the RK4 substep control (:data:`RIDE_THETA`; smaller is more accurate).
    element_forces : add to the histories (with or without ``histories``) per corner, at the
        samples, its suspension velocity ``<corner>_suspension_velocity`` ``v = w_c·q'``
        [m/s] (rebound positive; an extra output of the kernel, which changes no other
        result) and its element forces [N] (:func:`ride_element_force_names`), the force laws
        of :func:`app.engine.nonlinear.element_forces_at` at that velocity and the working
        space: the damper's ``F_d(v)`` (``c1·v`` where the axle has no damper), each stop's
        (>= 0, zero without the stop) at its penetration beyond its clearance.

    Returns
    -------
    SimulationResult
        Over ``outputs``, with ``fractions`` ``<corner>_airborne`` (the share of the samples
        with ``static load + k2·(ξ − z_wheel) < 0``: the wheel off the road with a unilateral
        tire, pulling with a linear one), ``<corner>_bump_stop``, ``<corner>_rebound_stop``
        (the stop engaged).
    """
    dt = float(dt)
    if not (np.isfinite(dt) and dt > 0.0):
        raise ValueError(f"dt must be a positive number of seconds, got {dt!r}")
    if not (np.isfinite(theta) and 0.0 < theta <= 1.0):
        raise ValueError(f"theta must be in (0, 1], got {theta!r}")
    names = tuple(outputs)
    unknown = [o for o in names if o not in model.outputs]
    if unknown or not names or len(set(names)) != len(names):
        raise ValueError(
            f"outputs must be distinct outputs of the model {list(model.outputs)}, got {names}"
        )
    missing = [a for a in AXLES if a not in elements]
    if missing:
        raise ValueError(f"elements missing for the axles {missing}")
    corners = model.inputs
    B, nc = len(model), model.n_inputs
    table = np.asarray(road, dtype=np.float64)
    if table.ndim == 1:
        table = table[None, :]
    if table.ndim != 2 or table.size == 0 or not np.all(np.isfinite(table)):
        raise ValueError("road must be a finite array of shape (N,) or (R, N)")
    table = np.ascontiguousarray(table)
    R, N = table.shape
    index = (
        np.zeros((B, nc), dtype=np.intp)
        if road_index is None
        else np.ascontiguousarray(np.broadcast_to(np.asarray(road_index), (B, nc)), dtype=np.intp)
    )
    if index.min() < 0 or index.max() >= R:
        raise ValueError(f"road_index values must lie in [0, {R - 1}]")
    scale = np.ones((B, nc)) if road_scale is None else np.asarray(road_scale, dtype=np.float64)
    if scale.ndim == 1:
        scale = np.repeat(scale[:, None], nc, axis=1)
    scale = np.ascontiguousarray(np.broadcast_to(scale, (B, nc)), dtype=np.float64)
    if not np.all(np.isfinite(scale)):
        raise ValueError("road_scale must be finite")
    grav = per_variant("g", g, B)
    if not np.all(np.isfinite(grav)) or np.any(grav <= 0.0):
        raise ValueError("g must be positive and finite")
    n_threads = check_threads(threads)
    static = np.stack([model.static_force(f"tire_{c}", grav) for c in corners], axis=1)
    rates = dict(c1 or {})
    per_corner = [elements[_axle(c)] for c in corners]
    c1s = [
        None if rates.get(_axle(c)) is None else per_variant("c1", rates[_axle(c)], B)
        for c in corners
    ]
    P, lay, kn, nk, deg, wd, sp = _pack(model, per_corner, c1s, static, dt)
    # the kernel's outputs: the requested ones, then for the element forces each corner's
    # suspension rate and (if not requested) working space, kept as histories only
    hidden: list[tuple[int, int]] = []
    if element_forces:
        for m, c in enumerate(corners):
            hidden.append((K_RATE, m))
            if not (histories and f"{c}_working_space" in names):
                hidden.append((K_WS, m))
    kind = np.empty(len(names) + len(hidden), dtype=np.int64)
    idx = np.empty(len(names) + len(hidden), dtype=np.int64)
    for q, (k_, m_) in enumerate(hidden):
        kind[len(names) + q], idx[len(names) + q] = k_, m_
    for q, name in enumerate(names):
        if name in _ACCELERATIONS:
            kind[q], idx[q] = K_ACC, model.dofs.index(_ACCELERATIONS[name])
            continue
        corner = next(c for c in corners if name.startswith(f"{c}_") and
                      name[len(c) + 1:] in _KINDS)  # fmt: skip
        kind[q], idx[q] = _KINDS[name[len(corner) + 1 :]], corners.index(corner)
    n_chunks = (B + LANES - 1) // LANES
    n_parts = max(1, min(n_threads, n_chunks))
    ny = len(names) + len(hidden)
    hist_slot = np.full(ny, -1, dtype=np.intp)
    n_hist = 0
    if histories:
        hist_slot[: len(names)] = np.arange(len(names))
        n_hist = len(names)
    for q in range(len(names), ny):
        hist_slot[q] = n_hist
        n_hist += 1
    hist = np.empty((n_hist, B, N)) if n_hist else np.empty((0, 0, 0))
    red_f = np.empty((B, 3 * ny))
    red_i = np.empty((B, 2 * ny), dtype=np.int64)
    counts = np.empty((B, 3 * nc), dtype=np.int64)
    n_env = N if envelope else 0
    env_f = np.empty((n_parts, 2 * ny, n_env))
    env_i = np.empty((n_parts, 2 * ny, n_env), dtype=np.int64)
    dims = np.array([model.n_dofs, nc], dtype=np.int64)
    previous = numba.get_num_threads()
    if n_threads != previous:
        numba.set_num_threads(n_threads)
    try:
        ride_nonlinear_kernel(
            P, lay, kn, nk, deg, wd, sp, dims, kind, idx, index, scale, table, dt, float(theta),
            n_parts, bool(envelope), n_hist > 0, hist_slot, red_f, red_i, counts, env_f,
            env_i, hist,
        )  # fmt: skip
    finally:
        if n_threads != previous:
            numba.set_num_threads(previous)
    o = {name: i for i, name in enumerate(names)}
    hists: dict[str, FloatArray] | None = (
        {n: hist[i] for n, i in o.items()} if histories else ({} if element_forces else None)
    )
    if element_forces and hists is not None:
        # each corner's history rows (a hidden working space after a requested one)
        slot = {(int(kind[q]), int(idx[q])): int(hist_slot[q]) for q in range(ny)}
        for m, c in enumerate(corners):
            rate = c1s[m]
            forces = element_forces_at(
                per_corner[m], np.zeros(B) if rate is None else rate,
                hist[slot[K_WS, m]], hist[slot[K_RATE, m]],
            )  # fmt: skip
            hists |= {f"{c}_{name}": forces[name] for name in ELEMENT_FORCES}
            hists[f"{c}_suspension_velocity"] = hist[slot[K_RATE, m]]
    fractions = {
        f"{c}_{state}": counts[:, s * nc + m] / N
        for s, state in enumerate(RIDE_FRACTIONS)
        for m, c in enumerate(corners)
    }
    return reduced_result(
        names, N, dt, red_f, red_i,
        env_f[0] if envelope else None, env_i[0] if envelope else None,
        hists, fractions=fractions,
    )  # fmt: skip
