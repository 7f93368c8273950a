"""The ride models' nonlinear corner elements (app.engine.ride._nonlinear) against independent
references.

* ``solve_ivp`` (DOP853, rtol 1e-10, restarted at every road sample, the road linear in
  between) on equations of motion written here force by force (:func:`rhs`): a half car and a
  full car with a unilateral tire, a bilinear damper and both stops on every axle, on a rough
  road that lifts a wheel off and hits both stops; every output's extremes and RMS within 1e-6
  of its range.
* The linear limit: every element out of reach (stops far away, equal bump and rebound
  damping, a linear tire) gives :func:`app.engine.ride.simulate_ride`'s linear result to 1e-9
  of each output's range.
* Determinism (thread count, batch composition) and bad input.
"""

from __future__ import annotations

import copy
import itertools
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from numpy.typing import NDArray
from scipy.integrate import solve_ivp

from app.analysis import run_analysis
from app.analysis.problem import build_problem
from app.contract import catalog
from app.contract.presets import PRESETS, load_preset
from app.contract.spec import parse_spec
from app.engine.nonlinear import ADAMS_STOP_TABLE, Damper, Elements, NonlinearSetup, Stop
from app.engine.ride import (
    RideModelType,
    RideNonlinearSetup,
    RideProblem,
    full_car,
    half_car,
    simulate_ride,
    simulate_ride_nonlinear,
)
from tests.test_every_command import MODES, check_every_command, has_ride_elements
from tests.test_ride_models import FULL, HALF

# the ride kernel compiled once per run of the suite (tests/conftest.py)
pytestmark = pytest.mark.usefixtures("ride_kernel_compiled")

FloatArray = NDArray[np.float64]
DT = 1e-3
N = 1201
#: Per axle: compression and rebound damping [N s/m] (per corner: the full car's values; the
#: half car's axle takes twice), bump and rebound clearances [m].
ELEMENTS = {
    "front": (900.0, 2600.0, 0.030, 0.022),
    "rear": (1100.0, 3000.0, 0.028, 0.020),
}


def _stop_force(p: float) -> float:
    """The ADAMS stop table at penetration ``p`` (zero below contact, last slope beyond)."""
    if p <= 0.0:
        return 0.0
    xs, ys = np.array(ADAMS_STOP_TABLE).T
    if p <= xs[-1]:
        return float(np.interp(p, xs, ys))
    return float(ys[-1] + (ys[-1] - ys[-2]) / (xs[-1] - xs[-2]) * (p - xs[-1]))


def geometry(model: RideModelType, p: Mapping[str, float]) -> list[tuple[str, str, float, float]]:
    """``(corner, axle, x, y)`` of each wheel."""
    a, b = p["model.a"], p["model.b"]
    if model.name == "half_car":
        return [("front", "front", a, 0.0), ("rear", "rear", -b, 0.0)]
    h = 0.5 * p["model.track"]
    return [
        ("front_left", "front", a, h),
        ("front_right", "front", a, -h),
        ("rear_left", "rear", -b, h),
        ("rear_right", "rear", -b, -h),
    ]


def static_loads(model: RideModelType, p: Mapping[str, float]) -> dict[str, float]:
    """Each corner's static tire load [N]: the body's weight split by the levers (and equally
    left and right), plus the wheel's."""
    g, a, b = p["model.g"], p["model.a"], p["model.b"]
    share = {"front": b / (a + b), "rear": a / (a + b)}
    per_axle = 1.0 if model.name == "half_car" else 0.5
    return {
        c: p["model.m1"] * g * share[axle] * per_axle + p[f"model.{axle}.m2"] * g
        for c, axle, _, _ in geometry(model, p)
    }


def rhs(
    model: RideModelType,
    p: Mapping[str, float],
    elements: Mapping[str, tuple[float, float, float, float]],
    x: FloatArray,
    u: FloatArray,
    dampers: Mapping[str, Callable[[float], float]] | None = None,
) -> tuple[FloatArray, dict[str, float]]:
    """Newton's laws of the car with the elements, positions from static equilibrium: state
    ``x = [z, θ, (φ), wheels..., then their rates]``, road heights ``u`` per corner. Returns the
    state's rate and the outputs by name (accelerations, working spaces, road holdings, tire
    and contact forces). ``dampers``: an axle's damper force of ``v`` in place of the bilinear
    one of ``elements``."""
    full = model.name == "full_car"
    geo = geometry(model, p)
    nb = 3 if full else 2
    n = nb + len(geo)
    q, qd = x[:n], x[n:]
    z, th = q[0], q[1]
    phi = q[2] if full else 0.0
    zd, thd = qd[0], qd[1]
    phid = qd[2] if full else 0.0
    loads = static_loads(model, p)
    scale = 2.0 if model.name == "half_car" else 1.0
    acc = np.zeros(n)
    out: dict[str, float] = {}
    delta = {}
    fz = fth = fphi = 0.0
    for m, (c, axle, xc, yc) in enumerate(geo):
        cc, cr, gap_b, gap_r = elements[axle]
        d = z - xc * th + yc * phi - q[nb + m]
        v = zd - xc * thd + yc * phid - qd[nb + m]
        delta[c] = d
        if dampers is not None and axle in dampers:
            damper = dampers[axle](v)
        else:
            damper = (cc if v < 0.0 else cr) * scale * v
        f = p[f"model.{axle}.k1"] * d + damper - _stop_force(-d - gap_b) + _stop_force(d - gap_r)
        tire = max(p[f"model.{axle}.k2"] * (u[m] - q[nb + m]), -loads[c])
        fz -= f
        fth += xc * f
        fphi -= yc * f
        acc[nb + m] = f + tire
        out[f"{c}_working_space"] = d
        out[f"{c}_road_holding"] = q[nb + m] - u[m]
        out[f"{c}_tire_force"] = tire
        out[f"{c}_contact_force"] = loads[c] + tire
    if full:
        h = 0.5 * p["model.track"]
        for axle in ("front", "rear"):
            bar = p[f"model.{axle}.k_arb"] * (delta[f"{axle}_left"] - delta[f"{axle}_right"])
            fphi -= bar * 2.0 * h
            acc[nb + [c for c, *_ in geo].index(f"{axle}_left")] += bar
            acc[nb + [c for c, *_ in geo].index(f"{axle}_right")] -= bar
    acc[0] = fz / p["model.m1"]
    acc[1] = fth / p["model.Iy"]
    if full:
        acc[2] = fphi / p["model.Ix"]
    for m, (_, axle, _, _) in enumerate(geo):
        acc[nb + m] /= p[f"model.{axle}.m2"]
    out["acceleration"] = acc[0]
    out["pitch_acceleration"] = acc[1]
    if full:
        out["roll_acceleration"] = acc[2]
    return np.concatenate([qd, acc]), out


def reference(
    model: RideModelType,
    p: Mapping[str, float],
    elements: Mapping[str, tuple[float, float, float, float]],
    road: FloatArray,
    dampers: Mapping[str, Callable[[float], float]] | None = None,
) -> dict[str, FloatArray]:
    """Every output's samples: solve_ivp restarted at every sample, the road per corner
    ``road`` (n_corners, N) linear in between, from rest at static equilibrium (road 0)."""
    nc = road.shape[0]
    n = (3 if model.name == "full_car" else 2) + nc
    x = np.zeros(2 * n)
    hist: dict[str, list[float]] = {}
    for k in range(road.shape[1]):
        u0 = road[:, k]
        _, out = rhs(model, p, elements, x, u0, dampers)
        for name, val in out.items():
            hist.setdefault(name, []).append(val)
        if k == road.shape[1] - 1:
            break
        u1 = road[:, k + 1]
        sol = solve_ivp(
            lambda t, y, a, b: rhs(model, p, elements, y, a + (b - a) * (t / DT), dampers)[0],
            (0.0, DT),
            x,
            method="DOP853",
            rtol=1e-10,
            atol=1e-13,
            args=(u0, u1),
        )
        x = sol.y[:, -1]
    return {k: np.asarray(v) for k, v in hist.items()}


def rough_road(nc: int, seed: int) -> FloatArray:
    """Road heights per corner [m], from 0: a 30 mm bump and dip at 1.6 Hz on the axles out of
    phase (both stops), and 8-14 Hz waves of 8 mm (wheel hop to lift-off)."""
    rng = np.random.default_rng(seed)
    t = np.arange(N) * DT
    rows = []
    for m in range(nc):
        y = 0.03 * np.sin(2.0 * np.pi * 1.6 * t + (np.pi if m >= nc // 2 else 0.0) + 0.3 * m)
        for f in rng.uniform(8.0, 14.0, 3):
            y += 0.008 * np.sin(2.0 * np.pi * f * t + rng.uniform(0, 2 * np.pi))
        rows.append(y - y[0])
    return np.asarray(rows)


def _values(model: RideModelType, m1: FloatArray) -> dict[str, FloatArray]:
    base = FULL if model.name == "full_car" else HALF
    return {k: np.full(m1.shape, v) for k, v in base.items()} | {"model.m1": m1}


def _elements(model: RideModelType, clearances: bool = True) -> dict[str, Elements]:
    scale = 2.0 if model.name == "half_car" else 1.0
    out = {}
    for axle, (cc, cr, gb, gr) in ELEMENTS.items():
        out[axle] = Elements(
            tire="unilateral",
            damper=Damper.bilinear(cc * scale, cr * scale),
            bump_stop=Stop(np.array([gb])) if clearances else None,
            rebound_stop=Stop(np.array([gr])) if clearances else None,
        )
    return out


def _without_damping(model: RideModelType, values: Mapping[str, FloatArray]) -> object:
    return model.build({**values, "model.front.c1": 0.0 * values["model.front.c1"],
                        "model.rear.c1": 0.0 * values["model.rear.c1"]})  # fmt: skip


@pytest.mark.parametrize("model", [half_car(), full_car()], ids=lambda m: m.name)
def test_matches_solve_ivp_with_lift_off_and_both_stops(model: RideModelType) -> None:
    m1 = np.array([1380.0, 1520.0])
    values = _values(model, m1)
    nc = len(model.corners)
    road = rough_road(nc, seed=3)
    outs = model.output_names
    res = simulate_ride_nonlinear(
        _without_damping(model, values),  # type: ignore[arg-type]
        _elements(model),
        outs,
        road,
        DT,
        road_index=np.arange(nc)[None, :].repeat(m1.size, 0),
        histories=True,
    )
    fr = res.fractions
    assert fr is not None
    # the road engages every element: some wheel lifts off, both stops are hit
    for state in ("airborne", "bump_stop", "rebound_stop"):
        assert max(float(fr[f"{c}_{state}"].max()) for c in model.corners) > 0.005, state
    for b in range(m1.size):
        p = {k: float(v[b]) for k, v in values.items()}
        ref = reference(model, p, ELEMENTS, road)
        for o in outs:
            span = float(ref[o].max() - ref[o].min())
            assert span > 0.0
            tol = 1e-6 * span
            assert abs(res.maximum[o][b] - ref[o].max()) <= tol, (o, "max")
            assert abs(res.minimum[o][b] - ref[o].min()) <= tol, (o, "min")
            dyn = ref[o] - static_loads(model, p)[o[: -len("_contact_force")]] if (
                o.endswith("_contact_force")) else ref[o]  # fmt: skip
            assert abs(res.rms[o][b] - np.sqrt(np.mean(dyn**2))) <= tol, (o, "rms")
        # the shares of the samples airborne agree with the reference's contact force
        for c in model.corners:
            raw = ref[f"{c}_contact_force"] <= 1e-9 * span
            assert abs(fr[f"{c}_airborne"][b] - raw.mean()) <= 3.0 / N, c


def test_degressive_and_table_dampers_match_solve_ivp() -> None:
    """The half car with a degressive damper at the front (Chrono's law, written here) and a
    measured force-velocity table at the rear (interpolated here with its end slopes), a
    unilateral tire and both stops on each axle: every output's extremes within 1e-6 of its
    range."""
    model = half_car()
    values = _values(model, np.array([1450.0]))
    table = [[-1.0, -3500.0], [-0.1, -600.0], [0.0, 0.0], [0.15, 1400.0], [1.0, 5200.0]]
    tx, ty = np.array(table).T

    def table_law(v: float) -> float:
        if v < tx[0]:
            return float(ty[0] + (ty[1] - ty[0]) / (tx[1] - tx[0]) * (v - tx[0]))
        if v > tx[-1]:
            return float(ty[-1] + (ty[-1] - ty[-2]) / (tx[-1] - tx[-2]) * (v - tx[-1]))
        return float(np.interp(v, tx, ty))

    def degressive_law(v: float) -> float:
        c, d = (1800.0, 1.5) if v < 0.0 else (5200.0, 0.8)
        return c * v / (1.0 + d * abs(v))

    elements = _elements(model)
    elements["front"] = Elements(
        tire="unilateral",
        damper=Damper.degressive(1800.0, 5200.0, 1.5, 0.8),
        bump_stop=elements["front"].bump_stop,
        rebound_stop=elements["front"].rebound_stop,
    )
    elements["rear"] = Elements(
        tire="unilateral",
        damper=Damper.table(table),
        bump_stop=elements["rear"].bump_stop,
        rebound_stop=elements["rear"].rebound_stop,
    )
    road = rough_road(2, seed=4)
    res = simulate_ride_nonlinear(
        _without_damping(model, values),  # type: ignore[arg-type]
        elements,
        model.output_names,
        road,
        DT,
        road_index=np.array([[0, 1]]),
    )
    assert res.fractions is not None
    assert max(float(res.fractions[f"{c}_airborne"][0]) for c in model.corners) > 0.005
    p = {k: float(v[0]) for k, v in values.items()}
    ref = reference(model, p, ELEMENTS, road, {"front": degressive_law, "rear": table_law})
    for o in model.output_names:
        span = float(ref[o].max() - ref[o].min())
        assert abs(res.maximum[o][0] - ref[o].max()) <= 1e-6 * span, (o, "max")
        assert abs(res.minimum[o][0] - ref[o].min()) <= 1e-6 * span, (o, "min")


@pytest.mark.parametrize("model", [half_car(), full_car(seat=True)], ids=lambda m: m.name)
def test_linear_limit_is_the_linear_simulation(model: RideModelType) -> None:
    from tests.test_ride_models import base_values

    rng = np.random.default_rng(5)
    B = 37
    base = base_values(model)
    values = {k: np.full(B, v) for k, v in base.items() if k in model.parameter_names}
    values["model.m1"] = rng.uniform(1300.0, 1600.0, B)
    values["model.front.c1"] = rng.uniform(2000.0, 2800.0, B)
    nc = len(model.corners)
    road = rough_road(nc, seed=8) * 0.5
    index = np.arange(nc)[None, :].repeat(B, 0)
    outs = model.output_names
    ref = simulate_ride(model.build(values), outs, road, DT, road_index=index, envelope=True)
    far = Stop(np.array([1.0]))
    elements = {
        axle: Elements(
            tire="linear",
            damper=Damper.bilinear(values[f"model.{axle}.c1"], values[f"model.{axle}.c1"]),
            bump_stop=far,
            rebound_stop=far,
        )
        for axle in ("front", "rear")
    }
    res = simulate_ride_nonlinear(
        _without_damping(model, values), elements, outs, road, DT,  # type: ignore[arg-type]
        road_index=index, envelope=True,
    )  # fmt: skip
    for o in outs:
        span = float(ref.maximum[o].max() - ref.minimum[o].min())
        for got, want in (
            (res.maximum[o], ref.maximum[o]),
            (res.minimum[o], ref.minimum[o]),
            (res.rms[o], ref.rms[o]),
        ):
            np.testing.assert_allclose(got, want, rtol=0.0, atol=1e-9 * span, err_msg=o)
        assert res.envelope_max is not None and ref.envelope_max is not None
        np.testing.assert_allclose(
            res.envelope_max[o], ref.envelope_max[o], rtol=0.0, atol=1e-9 * span
        )
        np.testing.assert_array_equal(res.argmax_time[o], ref.argmax_time[o])


@pytest.mark.parametrize("model", [half_car(), full_car()], ids=lambda m: m.name)
def test_regime_coefficients_are_the_linear_models_exact_steps(model: RideModelType) -> None:
    """The kernel's regime steps (:func:`app.engine.ride._nlkernel.regime_coef`, a Taylor
    series squared): every bilinear damper in compression, then every one in rebound, is the
    exact FOH step of the linear model with those rates (scipy's expm in ``discretize``) and
    its accelerations' rows, to 1e-12 of each block's largest entry; one damper in rebound
    differs from both."""
    from app.engine.ride._nlkernel import regime_coef
    from app.engine.ride._nonlinear import _pack
    from app.engine.ride._statespace import discretize, state_space
    from app.engine.simulate import LANES

    values = _values(model, np.array([1450.0]))
    undamped = _without_damping(model, values)
    corners = undamped.inputs  # type: ignore[attr-defined]
    n, nc = undamped.n_dofs, undamped.n_inputs  # type: ignore[attr-defined]
    n2, na = 2 * n, 2 * n + 2 * nc
    els = _elements(model)
    per_corner = [els["front" if c.startswith("front") else "rear"] for c in corners]
    static = np.stack(
        [undamped.static_force(f"tire_{c}", np.full(1, 9.81)) for c in corners], axis=1
    )  # type: ignore[attr-defined]
    P, lay, kn, nk, _, wd, _ = _pack(undamped, per_corner, [None] * nc, static, DT)  # type: ignore[arg-type]
    cf = np.ascontiguousarray(np.repeat(P[0][:, None], LANES, axis=1))
    KN = np.ascontiguousarray(np.repeat(kn[0][..., None], LANES, axis=-1))
    scale = 2.0 if model.name == "half_car" else 1.0
    got = {}
    for r in (0, (1 << nc) - 1, 1):
        out = np.empty(n2 * n2 + 2 * n2 * nc + n * (n2 + nc))
        scratch = [np.empty((na, na)) for _ in range(4)]
        regime_coef(cf, lay, KN, nk, wd, n, nc, 5, r, DT, out, *scratch)
        got[r] = out
    for r, side in ((0, 0), ((1 << nc) - 1, 1)):
        rates = {f"model.{a}.c1": np.full(1, ELEMENTS[a][side] * scale) for a in ELEMENTS}
        ss = state_space(model.build({**values, **rates}), ())  # type: ignore[arg-type]
        disc = discretize(ss, DT)
        out = got[r]
        o0, o1, oa = n2 * n2, n2 * n2 + n2 * nc, n2 * n2 + 2 * n2 * nc
        for mine, want in (
            (out[:o0].reshape(n2, n2), disc.Ad[0]),
            (out[o0:o1].reshape(n2, nc), disc.G0[0]),
            (out[o1:oa].reshape(n2, nc), disc.G1[0]),
            (out[oa:].reshape(n, n2 + nc)[:, :n2], ss.A[0, n:, :]),
            (out[oa:].reshape(n, n2 + nc)[:, n2:], ss.Bu[0, n:, :]),
        ):
            np.testing.assert_allclose(mine, want, rtol=0.0, atol=1e-12 * np.abs(want).max())
    assert np.abs(got[1] - got[0]).max() > 1e-6 and np.abs(got[1] - got[(1 << nc) - 1]).max() > 1e-6


def test_results_do_not_depend_on_threads_or_batch() -> None:
    model = full_car()
    rng = np.random.default_rng(2)
    B = 70
    values = _values(model, rng.uniform(1300.0, 1600.0, B))
    road = rough_road(4, seed=3)
    index = np.arange(4)[None, :].repeat(B, 0)
    m0 = _without_damping(model, values)
    el = _elements(model)
    one = simulate_ride_nonlinear(m0, el, model.output_names, road, DT, road_index=index,  # type: ignore[arg-type]
                                  threads=1, envelope=True)  # fmt: skip
    two = simulate_ride_nonlinear(m0, el, model.output_names, road, DT, road_index=index,  # type: ignore[arg-type]
                                  threads=2, envelope=True)  # fmt: skip
    sub = {k: v[40:45] for k, v in values.items()}
    part = simulate_ride_nonlinear(
        _without_damping(model, sub), el, model.output_names, road, DT,  # type: ignore[arg-type]
        road_index=index[40:45],
    )  # fmt: skip
    for o in model.output_names:
        np.testing.assert_array_equal(one.maximum[o], two.maximum[o])
        np.testing.assert_array_equal(one.rms[o], two.rms[o])
        assert one.envelope_max is not None and two.envelope_max is not None
        np.testing.assert_array_equal(one.envelope_max[o], two.envelope_max[o])
        np.testing.assert_array_equal(one.maximum[o][40:45], part.maximum[o])
        np.testing.assert_array_equal(one.minimum[o][40:45], part.minimum[o])


def test_setup_names_the_axle_parameters() -> None:
    setup = RideNonlinearSetup(
        {
            "front": NonlinearSetup(
                tire="unilateral", damper="bilinear", bump_table=ADAMS_STOP_TABLE
            ),
            "rear": NonlinearSetup(damper="degressive", rebound_table=ADAMS_STOP_TABLE),
        }
    )
    assert setup.parameters == (
        "model.front.damper.compression",
        "model.front.damper.rebound",
        "model.front.bump_stop.clearance",
        "model.rear.damper.compression",
        "model.rear.damper.rebound",
        "model.rear.damper.compression_degressivity",
        "model.rear.damper.rebound_degressivity",
        "model.rear.rebound_stop.clearance",
    )
    assert setup.replaced == ("model.front.c1", "model.rear.c1")
    assert setup.names == (
        "model.front.tire",
        "model.front.damper",
        "model.front.bump_stop",
        "model.rear.damper",
        "model.rear.rebound_stop",
    )
    values = dict.fromkeys(setup.parameters, np.array([0.5, 0.6]))
    el = setup.elements(values)
    assert el["front"].tire == "unilateral" and el["rear"].tire == "linear"
    assert el["front"].bump_stop is not None and el["front"].rebound_stop is None
    np.testing.assert_array_equal(el["rear"].rebound_stop.clearance, [0.5, 0.6])  # type: ignore[union-attr]
    with pytest.raises(ValueError, match="axles"):
        RideNonlinearSetup({"middle": NonlinearSetup()})


def test_bad_input_is_refused() -> None:
    model = half_car()
    values = _values(model, np.array([1400.0]))
    m0 = _without_damping(model, values)
    road = np.zeros((2, 11))
    with pytest.raises(ValueError, match="outputs"):
        simulate_ride_nonlinear(m0, _elements(model), ["nope"], road, DT)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="axles"):
        simulate_ride_nonlinear(m0, {"front": Elements()}, ["acceleration"], road, DT)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="c1"):
        simulate_ride_nonlinear(  # type: ignore[arg-type]
            m0, {"front": Elements(), "rear": Elements()}, ["acceleration"], road, DT
        )
    with pytest.raises(ValueError, match="theta"):
        simulate_ride_nonlinear(m0, _elements(model), ["acceleration"], road, DT, theta=0.0)  # type: ignore[arg-type]


# ----------------------------------------------------------------------------- the spec


def _half_car_spec() -> dict[str, Any]:
    """The half-car preset with elements on both axles (a small budget, a 1 s road)."""
    data = copy.deepcopy(load_preset("half-car"))
    data["optimizer"].update(points=4, max_iterations=4)
    data["monte_carlo"]["samples"] = 8
    data["analysis"] = {
        "modes": ["history", "envelope"],
        "statistics": ["extremes", "airborne_fraction"],
        "envelope_pool": 8,
    }
    data["road"]["duration"] = 1.0
    data["road"]["G0"] = 4096e-6  # class E: the wheels lift off
    front, rear = data["model"]["front"], data["model"]["rear"]
    del front["c1"]
    front["tire"] = "unilateral"
    front["damper"] = {"compression": 1500.0, "rebound": _tri(4000.0, 4500.0, 5000.0)}
    rear["tire"] = "unilateral"
    rear["bump_stop"] = {"clearance": _tri(0.03, 0.04, 0.05)}
    rear["rebound_stop"] = {"clearance": 0.03}
    data["outputs"] = ["acceleration", "front_contact_force", "rear_working_space"]
    data["limits"] = [
        {
            "name": "front lift-off",
            "output": "front_contact_force",
            "statistic": "airborne_fraction",
            "upper": 0.0,
        }
    ]
    return data


def _tri(lo: float, peak: float, hi: float) -> dict[str, Any]:
    return {"type": "triangular", "lower": lo, "peak": peak, "upper": hi}


def test_axle_elements_parse_name_their_parameters_and_refuse_the_spectral_mode() -> None:
    spec = parse_spec(_half_car_spec())
    assert spec.model.nonlinear_elements == (
        "model.front.tire",
        "model.front.damper",
        "model.rear.tire",
        "model.rear.bump_stop",
        "model.rear.rebound_stop",
    )
    params = spec.parameters()
    assert "model.front.c1" not in params and params["model.rear.c1"].peak == 3240.0
    assert set(spec.uncertain_parameters()) >= {
        "model.front.damper.rebound",
        "model.rear.bump_stop.clearance",
    }
    for path in ("model.front.damper.rebound", "model.rear.bump_stop.clearance"):
        entry = catalog.parameter(path)
        assert entry.unit == ("N s/m" if "damper" in path else "m")
    assert "front_contact_force.airborne_fraction" in spec.history_targets()
    problem = build_problem(spec)
    assert isinstance(problem, RideProblem) and problem.nonlinear is not None
    assert "model.front.c1" not in problem.parameter_names
    assert "model.front.damper.rebound" in problem.parameter_names
    data = _half_car_spec()
    data["analysis"]["modes"] = ["spectral"]
    data["limits"] = []
    with pytest.raises(ValueError, match=r"spectral mode is linear.*model\.front\.tire"):
        parse_spec(data)


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda m: m["front"].update(c1=2000.0), "model.front.c1 and model.front.damper"),
        (lambda m: m["rear"].pop("c1"), r"model.rear.c1: field required"),
        (lambda m: m["rear"]["bump_stop"].update(clearance=0.0), "clearance must be > 0"),
        (
            lambda m: m["front"].update(damper={"compression": -1.0, "rebound": 10.0}),
            "compression must be positive",
        ),
        (lambda m: m["rear"].update(tire="sticky"), "tire"),
        (
            lambda m: m["rear"]["rebound_stop"].update(table=[[0.0, 0.0], [0.01, -5.0]]),
            "table",
        ),
    ],
)
def test_bad_axle_elements_are_refused_naming_the_field(edit: Any, message: str) -> None:
    data = _half_car_spec()
    edit(data["model"])
    with pytest.raises(ValueError, match=message):
        parse_spec(data)


def test_ride_specs_without_elements_dump_as_before() -> None:
    for name in ("half-car", "full-car"):
        data = load_preset(name)
        spec = parse_spec(data)
        assert spec.model.nonlinear_elements == ()
        dumped = spec.model_dump(mode="json")["model"]
        for axle in ("front", "rear"):
            assert set(dumped[axle]) == set(data["model"][axle]) | (
                {"k_arb"} if name == "full-car" else set()
            )
        assert build_problem(spec).nonlinear is None  # type: ignore[union-attr]


def test_a_half_car_with_elements_runs_end_to_end() -> None:
    """The analysis of the half car with elements (history, envelope, influence, a lift-off
    limit): the front contact force's minimum 0 while airborne (the unilateral tire), the
    airborne share bounded in [0, 1] and nested in α, the lift-off limit's possibility from
    it, every uncertain input's influence (the elements' among them), the upper bound's input
    point re-run through the problem."""
    data = _half_car_spec()
    data["analysis"]["influence"] = True
    spec = parse_spec(data)
    result = run_analysis(spec)
    outs = result.outputs
    contact = outs["front_contact_force"]
    assert all(b.lower >= -1e-9 for b in contact.history)
    assert min(b.lower for b in contact.history) == pytest.approx(0.0, abs=1e-9)
    shares = contact.airborne_fraction
    assert shares and all(0.0 <= b.lower <= b.upper <= 1.0 for b in shares)
    by_alpha = sorted(shares, key=lambda b: b.alpha)
    for lo, hi in itertools.pairwise(by_alpha):
        assert lo.lower <= hi.lower + 1e-12 and hi.upper <= lo.upper + 1e-12
    (lift,) = result.limits
    assert lift.possibility > 0.0
    assert outs["acceleration"].envelope
    # the influence of every uncertain input, the elements' among them
    (entry, *_) = outs["acceleration"].influence
    assert set(entry.shares) == set(spec.uncertain_parameters())
    assert {"model.front.damper.rebound", "model.rear.bump_stop.clearance"} <= set(entry.shares)
    assert sum(entry.shares.values()) == pytest.approx(1.0, abs=1e-9) or not any(
        entry.shares.values()
    )
    # the upper bound's input point, simulated again, gives the bound
    problem = build_problem(spec)
    top = max(outs["acceleration"].history, key=lambda b: b.upper)
    point = {k: [v] for k, v in top.argmax.items() if k in problem.parameter_names}
    res = problem.simulate(point)
    assert res.maximum["acceleration"][0] == pytest.approx(top.upper, rel=1e-9)


def test_a_robust_design_of_the_front_rebound_damping_under_the_lift_off_limit() -> None:
    """A design over an element's parameter (the half car's front rebound damping) with the
    front lift-off limit as its constraint: the best design lies in its range, and the full
    analysis of the spec with the best value set (its searches plus the envelope pool and the
    Monte Carlo cross-checks) bounds the design's objective from above, within 1e-3 (the
    design's inner search is the objective's own, a lower estimate of the worst case)."""
    from app.design.flow import run_design_analysis

    data = _half_car_spec()
    data["model"]["front"]["damper"]["rebound"] = 4500.0
    data["outputs"] = ["acceleration", "front_contact_force"]
    data["design"] = {
        "variables": {"model.front.damper.rebound": [3000.0, 6000.0]},
        "objectives": [
            {"output": "acceleration", "statistic": "max", "alpha": 0.0, "side": "upper",
             "sense": "min"}
        ],
        "constraints": ["front lift-off"],
        "method": "soa",
        "population": 2,
        "budget": {"designs": 4},
    }  # fmt: skip
    spec = parse_spec(data)
    result = run_design_analysis(spec, workers=1)
    design = result.design
    assert design is not None and design.designs == 4
    best = design.best["model.front.damper.rebound"]
    assert 3000.0 <= best <= 6000.0
    again = copy.deepcopy(data)
    del again["design"]
    again["model"]["front"]["damper"]["rebound"] = best
    rerun = run_analysis(parse_spec(again))
    top = max(b.upper for b in rerun.outputs["acceleration"].history if b.alpha == 0.0)
    (objective,) = design.objectives
    assert top * (1.0 - 1e-3) <= objective <= top * (1.0 + 1e-12)


def test_a_linear_ride_model_counts_its_lift_off_beside_the_weighted_rms() -> None:
    """The linear half car asked for ``airborne_fraction`` (and the weighted RMS): the shares
    are those of the samples of negative contact force in the linear histories, and every other
    result is the linear problem's bit for bit."""
    data = copy.deepcopy(load_preset("half-car"))
    data["road"]["duration"] = 2.0
    data["road"]["G0"] = 4096e-6
    data["analysis"]["statistics"] = ["extremes", "weighted_rms", "airborne_fraction"]
    counting = build_problem(parse_spec(data))
    assert isinstance(counting, RideProblem) and counting.nonlinear is not None
    data["analysis"]["statistics"] = ["extremes", "weighted_rms"]
    plain = build_problem(parse_spec(data))
    assert isinstance(plain, RideProblem) and plain.nonlinear is None
    batch = {"model.m1": np.array([1400.0, 1700.0])}
    got = counting.simulate(batch, weighted_rms=True)
    want = plain.simulate(batch, weighted_rms=True, histories=True)
    assert got.fractions is not None and want.histories is not None
    assert got.weighted_rms is not None and want.weighted_rms is not None
    for name in counting.outputs:
        np.testing.assert_array_equal(got.maximum[name], want.maximum[name])
    for name in want.weighted_rms:
        np.testing.assert_array_equal(got.weighted_rms[name], want.weighted_rms[name])
    lifted = False
    for corner in ("front", "rear"):
        h = want.histories[f"{corner}_contact_force"]
        share = np.mean(h < 0.0, axis=1)
        lifted = lifted or bool(np.any(share > 0.0))
        np.testing.assert_allclose(
            got.fractions[f"{corner}_airborne"], share, atol=2.0 / h.shape[1]
        )
    assert lifted


def test_weighted_statistics_with_ride_elements_are_refused_naming_them() -> None:
    for name in ("weighted_rms", "vibration_total"):
        data = _half_car_spec()
        data["analysis"]["statistics"] = ["extremes", name]
        data["outputs"] = ["acceleration", "seat_acceleration", "front_contact_force"]
        with pytest.raises(ValueError, match=rf"{name}.*nonlinear elements model\.front\.tire"):
            parse_spec(data)


RIDE_ELEMENT_PRESETS = [p for p in PRESETS if has_ride_elements(p)]


def test_the_ride_element_presets_are_the_whole_car_ones() -> None:
    """The presets whose every-command cases run here (not in tests/test_every_command.py)."""
    assert RIDE_ELEMENT_PRESETS == ["full-car-nonlinear"]


@pytest.mark.parametrize("modes", MODES, ids=["+".join(m) for m in MODES])
@pytest.mark.parametrize("preset", RIDE_ELEMENT_PRESETS)
def test_every_command_ends_cleanly_on_a_ride_element_preset(
    preset: str, modes: list[str], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    check_every_command(preset, modes, tmp_path, capsys)
