"""Tests of the nonlinear quarter car (app.engine.nonlinear) against independent references:
``scipy.integrate.solve_ivp`` (DOP853, rtol 1e-10, restarted at every road sample with the road
linear in between), the linear simulator with every element out of reach, closed forms."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest
from numpy.typing import NDArray
from scipy.integrate import solve_ivp

from app.engine.nonlinear import (
    ADAMS_STOP_TABLE,
    OUTPUTS,
    Damper,
    Elements,
    Stop,
    degressive_force,
    simulate_nonlinear,
)
from app.engine.quarter_car import QuarterCarParams
from app.engine.simulate import simulate

DT = 1.0e-3
M1, M2, K1, C1, K2, G = 311.5, 28.0, 21000.0, 3000.0, 150000.0, 9.81
Fn = Callable[[float], float]


def rough_road(n: int, seed: int = 1) -> NDArray[np.float64]:
    """Eight sines of 5-20 mm between 1 and 14 Hz, starting at 0: rough enough that the paper's
    wheel lifts off and a stop 20 mm away is hit."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * DT
    amp, freq, phase = rng.uniform(0.005, 0.02, 8), rng.uniform(1.0, 14.0, 8), rng.uniform(0, 6, 8)
    road = np.sum(amp[:, None] * np.sin(2 * np.pi * freq[:, None] * t + phase[:, None]), axis=0)
    return np.asarray(road - road[0])


def table_fn(points: tuple[tuple[float, float], ...]) -> Fn:
    """The piecewise-linear function through ``points``, end slopes extrapolated (written out
    here with a search, independently of the engine's hinge form)."""
    xs = [p[0] for p in points]
    ys = [p[1] for p in points]

    def f(x: float) -> float:
        i = 0
        while i < len(xs) - 2 and x > xs[i + 1]:
            i += 1
        return ys[i] + (ys[i + 1] - ys[i]) / (xs[i + 1] - xs[i]) * (x - xs[i])

    return f


def stop_fn(clearance: float, points: tuple[tuple[float, float], ...]) -> Fn:
    tab = table_fn(points)
    return lambda d: tab(d - clearance) if d > clearance else 0.0


def reference(
    m1: float,
    k2: float,
    road: NDArray[np.float64],
    *,
    unilateral: bool,
    damper: Fn,
    bump: Fn | None = None,
    rebound: Fn | None = None,
) -> NDArray[np.float64]:
    """(N, 6) outputs of :data:`OUTPUTS` at the samples by solve_ivp, then the relative velocity
    ``z1' - z2'``: a plain transcription of the equations of motion."""
    W = (m1 + M2) * G

    def forces(x: NDArray[np.float64], u: float) -> tuple[float, float]:
        s, v = x[0] - x[1], x[2] - x[3]
        f = K1 * s + damper(v)
        if bump is not None:
            f -= bump(-s)
        if rebound is not None:
            f += rebound(s)
        tf = k2 * (u - x[1])
        return f, (max(tf, -W) if unilateral else tf)

    x = np.array([road[0], road[0], 0.0, 0.0])
    out = np.empty((len(road), 6))
    for k in range(len(road)):
        f, tf = forces(x, road[k])
        out[k] = (-f / m1, tf, x[0] - x[1], x[1] - road[k], W + tf, x[2] - x[3])
        if k == len(road) - 1:
            break
        u0, u1 = road[k], road[k + 1]

        def rhs(t: float, y: NDArray[np.float64], u0: float = u0, u1: float = u1) -> list[float]:
            f, tf = forces(y, u0 + (u1 - u0) * t / DT)
            return [y[2], y[3], -f / m1, (f + tf) / M2]

        sol = solve_ivp(rhs, (0.0, DT), x, method="DOP853", rtol=1e-10, atol=1e-13)
        x = sol.y[:, -1]
    return out


def params(m1: float = M1, k2: float = K2, c1: float = C1) -> QuarterCarParams:
    return QuarterCarParams.from_values(m1=m1, m2=M2, k1=K1, c1=c1, k2=k2)


def assert_extremes(res: object, ref: NDArray[np.float64], b: int = 0, tol: float = 1e-6) -> None:
    """Maximum and minimum of every output within ``tol`` of the reference's range."""
    for i, name in enumerate(OUTPUTS):
        span = float(np.ptp(ref[:, i]))
        assert abs(res.maximum[name][b] - ref[:, i].max()) <= tol * span, name  # type: ignore[attr-defined]
        assert abs(res.minimum[name][b] - ref[:, i].min()) <= tol * span, name  # type: ignore[attr-defined]


N_REF = 1000
BUMP = Stop(0.02)
REBOUND = Stop(0.03)
TABLE = ((-2.0, -2400.0), (-0.3, -900.0), (0.0, 0.0), (0.2, 1000.0), (1.5, 3000.0))
CASES: dict[str, tuple[Elements, dict[str, object]]] = {
    "tire": (Elements(tire="unilateral"), {"unilateral": True}),
    "bilinear": (
        Elements(damper=Damper.bilinear(1500.0, 4000.0)),
        {"damper": lambda v: (1500.0 if v < 0 else 4000.0) * v},
    ),
    "degressive": (
        Elements(damper=Damper.degressive(2500.0, 6000.0, 2.0, 4.0)),
        {"damper": lambda v: v * (2500.0 / (1 + 2 * -v) if v < 0 else 6000.0 / (1 + 4 * v))},
    ),
    "table": (Elements(damper=Damper.table(TABLE)), {"damper": table_fn(TABLE)}),
    "bump": (
        Elements(bump_stop=BUMP),
        {"bump": stop_fn(0.02, ADAMS_STOP_TABLE)},
    ),
    "rebound": (
        Elements(rebound_stop=REBOUND),
        {"rebound": stop_fn(0.03, ADAMS_STOP_TABLE)},
    ),
    "all": (
        Elements(
            tire="unilateral",
            damper=Damper.bilinear(1500.0, 4000.0),
            bump_stop=BUMP,
            rebound_stop=REBOUND,
        ),
        {
            "unilateral": True,
            "damper": lambda v: (1500.0 if v < 0 else 4000.0) * v,
            "bump": stop_fn(0.02, ADAMS_STOP_TABLE),
            "rebound": stop_fn(0.03, ADAMS_STOP_TABLE),
        },
    ),
}


@pytest.mark.slow
@pytest.mark.parametrize("case", list(CASES))
def test_against_solve_ivp(case: str) -> None:
    """Each element alone and all together, on a road where the wheel lifts off and both stops
    are hit: the extremes within 1e-6 of each output's range of solve_ivp's."""
    elements, kw = CASES[case]
    road = rough_road(N_REF)
    kw = {"unilateral": False, "damper": lambda v: C1 * v, **kw}
    ref = reference(M1, K2, road, **kw)  # type: ignore[arg-type]
    s = ref[:, 2]
    # the road engages the elements (the reference says so)
    assert np.mean(ref[:, 4] <= 0.0) > 0.02
    assert np.mean(-s > 0.02) > 0.02 and np.mean(s > 0.03) > 0.005
    res = simulate_nonlinear(params(), road, DT, elements, histories=True)
    assert_extremes(res, ref)
    if case != "degressive":
        # piecewise-linear elements: exact steps per regime, events located (measured 1e-9)
        assert_extremes(res, ref, tol=1e-8)
    for i, name in enumerate(OUTPUTS):
        # the whole history, looser: 1e-5 of the range
        span = float(np.ptp(ref[:, i]))
        assert np.max(np.abs(res.histories[name][0] - ref[:, i])) <= 1e-5 * span, name
    if case in ("tire", "all"):
        assert res.fractions is not None
        airborne = np.mean(ref[:, 4] <= 0.0)
        assert res.fractions["airborne"][0] == pytest.approx(airborne, abs=2.0 / N_REF)
        assert res.minimum["contact_force"][0] == 0.0
    if case == "all":
        # the element forces' histories, from the reference's states and the force laws here
        forces = simulate_nonlinear(params(), road, DT, elements, element_forces=True).histories
        assert forces is not None
        ws, v = ref[:, 2], ref[:, 5]
        for name, want in (
            ("damper_force", [kw["damper"](x) for x in v]),  # type: ignore[operator]
            ("bump_stop_force", [kw["bump"](-x) for x in ws]),  # type: ignore[operator]
            ("rebound_stop_force", [kw["rebound"](x) for x in ws]),  # type: ignore[operator]
        ):
            span = float(np.ptp(want))
            assert span > 0.0, name
            assert np.max(np.abs(forces[name][0] - np.array(want))) <= 1e-5 * span, name


@pytest.mark.slow
def test_batch_per_variant_against_solve_ivp() -> None:
    """Variants with their own mass, tire rate, rates and clearances in one batch (lanes of
    different substep counts): each against its own reference."""
    road = rough_road(600, seed=4)
    m1 = np.array([280.0, 340.0, 311.5])
    k2 = np.array([1.35e5, 1.65e5, 1.5e5])
    cc, cr = np.array([1000.0, 2000.0, 3000.0]), np.array([5000.0, 3000.0, 3000.0])
    cb, crb = np.array([0.015, 0.025, 0.5]), np.array([0.02, 0.035, 0.5])
    el = Elements(
        tire="unilateral",
        damper=Damper.bilinear(cc, cr),
        bump_stop=Stop(cb),
        rebound_stop=Stop(crb),
    )
    p = QuarterCarParams.from_values(m1=m1, m2=M2, k1=K1, c1=C1, k2=k2)
    res = simulate_nonlinear(p, road, DT, el)
    for b in range(3):
        ref = reference(
            float(m1[b]),
            float(k2[b]),
            road,
            unilateral=True,
            damper=lambda v, b=b: (cc[b] if v < 0 else cr[b]) * v,
            bump=stop_fn(float(cb[b]), ADAMS_STOP_TABLE),
            rebound=stop_fn(float(crb[b]), ADAMS_STOP_TABLE),
        )
        assert_extremes(res, ref, b)


def paper_batch(B: int, seed: int = 0) -> QuarterCarParams:
    rng = np.random.default_rng(seed)
    return QuarterCarParams.from_values(
        m1=rng.uniform(280.35, 342.65, B), m2=M2, k1=K1, c1=C1, k2=rng.uniform(1.35e5, 1.65e5, B)
    )


def test_linear_limit_equals_linear_simulation() -> None:
    """Stops far away, equal bump and rebound damping, a linear tire: the linear simulation's
    results to 1e-9 of each output's range (and the unilateral tire on a road that never lifts
    the wheel, likewise)."""
    B, N = 70, 3000
    p = paper_batch(B)
    road = 0.2 * rough_road(N, seed=2)
    lin = simulate(p, road, DT, histories=True, envelope=True)
    far = Stop(10.0)
    for tire in ("linear", "unilateral"):
        el = Elements(tire=tire, damper=Damper.bilinear(C1, C1), bump_stop=far, rebound_stop=far)  # type: ignore[arg-type]
        res = simulate_nonlinear(p, road, DT, el, histories=True, envelope=True)
        assert res.fractions is not None
        assert np.all(res.fractions["airborne"] == 0.0)
        for name in lin.outputs:
            span = float(np.ptp(lin.histories[name]))  # type: ignore[index]
            for got, want in (
                (res.maximum, lin.maximum),
                (res.minimum, lin.minimum),
                (res.rms, lin.rms),
                (res.envelope_max, lin.envelope_max),
                (res.envelope_min, lin.envelope_min),
            ):
                assert np.max(np.abs(got[name] - want[name])) <= 1e-9 * span, name  # type: ignore[index]
            np.testing.assert_array_equal(res.argmax_time[name], lin.argmax_time[name])


def test_degressive_closed_form() -> None:
    """c = 1000 N·s/m, d = 1 s/m at 1 m/s gives 500 N (and -500 N at -1 m/s); d = 0 is linear."""
    assert degressive_force(1.0, 1000.0, 1000.0, 1.0, 1.0) == pytest.approx(500.0, rel=1e-15)
    assert degressive_force(-1.0, 1000.0, 1000.0, 1.0, 1.0) == pytest.approx(-500.0, rel=1e-15)
    assert degressive_force(-1.0, 1000.0, 3000.0, 1.0, 2.0) == pytest.approx(-500.0)
    assert degressive_force(2.0, 1000.0, 3000.0, 1.0, 2.0) == pytest.approx(1200.0)
    assert Damper.degressive(1000.0, 1000.0, 1.0, 1.0).force(1.0) == pytest.approx(500.0)


def test_rebound_heavier_damping_lowers_the_body() -> None:
    """Rebound damping larger than compression damping pulls the body down on a rough road
    ("jacking down"): the mean sprung-mass position lies below that of the reverse split."""
    N = 6000
    road = 0.6 * rough_road(N, seed=5)
    p = params()
    means = []
    for cc, cr in ((1000.0, 5000.0), (5000.0, 1000.0)):
        res = simulate_nonlinear(
            p, road, DT, Elements(damper=Damper.bilinear(cc, cr)), histories=True
        )
        h = res.histories
        assert h is not None
        z1 = h["working_space"][0] + h["road_holding"][0] + road
        means.append(float(np.mean(z1[N // 4 :])))
    assert means[0] < means[1] - 1e-4


def test_batch_independence_and_envelope() -> None:
    """A variant's result does not depend on its batch nor on the thread count; the envelope
    is the per-sample extreme of the histories, with the lowest variant attaining it."""
    B, N = 45, 1500
    p = paper_batch(B, seed=3)
    road = rough_road(N, seed=6)
    el = Elements(
        tire="unilateral",
        damper=Damper.degressive(1500.0, 4000.0, 0.5, 1.0),
        bump_stop=Stop(np.linspace(0.015, 0.04, B)),
        rebound_stop=Stop(0.03),
    )
    full = simulate_nonlinear(p, road, DT, el, histories=True, envelope=True, threads=1)
    two = simulate_nonlinear(p, road, DT, el, histories=True, envelope=True, threads=2)
    for name in OUTPUTS:
        np.testing.assert_array_equal(full.histories[name], two.histories[name])  # type: ignore[index]
        h = full.histories[name]  # type: ignore[index]
        np.testing.assert_array_equal(full.envelope_max[name], h.max(axis=0))  # type: ignore[index]
        np.testing.assert_array_equal(full.envelope_min[name], h.min(axis=0))  # type: ignore[index]
        np.testing.assert_array_equal(full.envelope_argmax[name], h.argmax(axis=0))  # type: ignore[index]
        np.testing.assert_array_equal(full.maximum[name], h.max(axis=1))
        np.testing.assert_array_equal(full.argmin_time[name], h.argmin(axis=1))
    b = 37
    one = simulate_nonlinear(
        QuarterCarParams.from_values(
            m1=p.m1[b : b + 1], m2=p.m2[b : b + 1], k1=p.k1[b : b + 1], c1=C1, k2=p.k2[b : b + 1]
        ),
        road,
        DT,
        Elements(
            tire="unilateral",
            damper=el.damper,
            bump_stop=Stop(el.bump_stop.clearance[b : b + 1]),  # type: ignore[union-attr]
            rebound_stop=Stop(0.03),
        ),
        histories=True,
    )
    for name in OUTPUTS:
        np.testing.assert_array_equal(one.histories[name][0], full.histories[name][b])  # type: ignore[index]


def test_piecewise_linear_batch_independence_and_envelope() -> None:
    """The piecewise-linear elements' kernel (exact steps per regime, lanes in chunks of
    LANES): a variant's result does not depend on its batch, its lane nor the thread count;
    the envelope is the per-sample extreme of the histories, with the lowest variant attaining
    it; the counts are those of the histories."""
    B, N = 45, 1500
    p = paper_batch(B, seed=7)
    road = rough_road(N, seed=8)
    cb = np.linspace(0.012, 0.04, B)
    el = Elements(
        tire="unilateral",
        damper=Damper.bilinear(np.linspace(1000.0, 3000.0, B), 4000.0),
        bump_stop=Stop(cb),
        rebound_stop=Stop(0.025),
    )
    full = simulate_nonlinear(p, road, DT, el, histories=True, envelope=True, threads=1)
    two = simulate_nonlinear(p, road, DT, el, histories=True, envelope=True, threads=2)
    assert full.fractions is not None and two.fractions is not None
    for name in OUTPUTS:
        np.testing.assert_array_equal(full.histories[name], two.histories[name])  # type: ignore[index]
        np.testing.assert_array_equal(full.envelope_max[name], two.envelope_max[name])  # type: ignore[index]
        np.testing.assert_array_equal(full.envelope_argmin[name], two.envelope_argmin[name])  # type: ignore[index]
        h = full.histories[name]  # type: ignore[index]
        np.testing.assert_array_equal(full.envelope_max[name], h.max(axis=0))  # type: ignore[index]
        np.testing.assert_array_equal(full.envelope_min[name], h.min(axis=0))  # type: ignore[index]
        np.testing.assert_array_equal(full.envelope_argmax[name], h.argmax(axis=0))  # type: ignore[index]
        np.testing.assert_array_equal(full.envelope_argmin[name], h.argmin(axis=0))  # type: ignore[index]
        np.testing.assert_array_equal(full.maximum[name], h.max(axis=1))
        np.testing.assert_array_equal(full.argmax_time[name], h.argmax(axis=1))
        np.testing.assert_array_equal(full.argmin_time[name], h.argmin(axis=1))
        dyn = full.histories["tire_force"] if name == "contact_force" else h  # type: ignore[index]
        np.testing.assert_allclose(full.rms[name], np.sqrt(np.mean(dyn**2, axis=1)), rtol=1e-12)
    ws = full.histories["working_space"]  # type: ignore[index]
    np.testing.assert_array_equal(full.fractions["bump_stop"], np.mean(-ws > cb[:, None], axis=1))
    np.testing.assert_array_equal(full.fractions["rebound_stop"], np.mean(ws > 0.025, axis=1))
    for f in full.fractions:
        np.testing.assert_array_equal(full.fractions[f], two.fractions[f])
    for b in (0, 31, 32, 44):
        one = simulate_nonlinear(
            QuarterCarParams.from_values(
                m1=p.m1[b : b + 1], m2=M2, k1=K1, c1=C1, k2=p.k2[b : b + 1]
            ),
            road,
            DT,
            Elements(
                tire="unilateral",
                damper=Damper.bilinear(el.damper.compression[b : b + 1], 4000.0),  # type: ignore[union-attr]
                bump_stop=Stop(cb[b : b + 1]),
                rebound_stop=Stop(0.025),
            ),
            histories=True,
        )
        for name in OUTPUTS:
            np.testing.assert_array_equal(one.histories[name][0], full.histories[name][b])  # type: ignore[index]


def test_event_fraction() -> None:
    """``stats['event_fraction']``: the share of the intervals not taken as one exact step of a
    regime: none with every element out of reach, a few percent on a road that lifts the wheel
    and hits the stops (each a crossing of a boundary), every one for the degressive damper."""
    road = rough_road(N_REF)
    stats: dict[str, NDArray[np.float64]] = {}
    far = Stop(10.0)
    quiet = Elements(
        tire="unilateral", damper=Damper.bilinear(C1, C1), bump_stop=far, rebound_stop=far
    )
    simulate_nonlinear(params(), 0.2 * road, DT, quiet, stats=stats)
    assert stats["event_fraction"][0] == 0.0
    res = simulate_nonlinear(params(), road, DT, CASES["all"][0], stats=stats, histories=True)
    share = float(stats["event_fraction"][0])
    # at least one event per change of regime seen at the samples, and not many more
    h = res.histories
    assert h is not None
    ws, cf = h["working_space"][0], h["contact_force"][0]
    regime = np.stack([ws < -0.02, ws > 0.03, cf <= 0.0], axis=1)
    changes = float(np.mean(np.any(regime[1:] != regime[:-1], axis=1)))
    assert changes > 0.005
    assert changes <= share <= 0.2
    simulate_nonlinear(params(), road, DT, CASES["degressive"][0], stats=stats)
    assert stats["event_fraction"][0] == 1.0


@pytest.mark.parametrize(
    "build, field",
    [
        (lambda: Damper.bilinear(-1.0, 1000.0), "damper compression"),
        (lambda: Damper.table(((-1.0, 100.0), (0.0, 0.0), (1.0, 500.0))), "negative slope"),
        (lambda: Damper.table(((-1.0, -100.0), (1.0, 500.0), (0.5, 600.0))), "increasing"),
        (lambda: Stop(0.0), "stop clearance"),
        (lambda: Stop(0.01, ((0.0, 0.0), (0.01, 500.0), (0.02, 400.0))), "negative slope"),
        (lambda: Elements(tire="sticky"), "tire"),  # type: ignore[arg-type]
    ],
)
def test_bad_elements_refused(build: Callable[[], object], field: str) -> None:
    with pytest.raises(ValueError, match=field):
        build()


@pytest.mark.slow
def test_bump_stop_impact_on_a_single_bump_against_hand_integration() -> None:
    """A 70 mm cosine bump of 1 m at 10 m/s on a measured-profile spec with a bump stop 30 mm
    away (through the spec, the problem and the nonlinear simulator) against a fixed-step RK4
    written here with 400 steps per sample (the road linear between samples): the extremes
    within 1e-6 of each output's range, and the stop is hit hard (past the table's 50 mm
    knee is not needed, past 10 mm of penetration is)."""
    from app.analysis.problem import build_problem
    from app.contract.presets import load_preset
    from app.contract.spec import parse_spec

    x = np.linspace(0.0, 15.0, 1501)
    h = np.where((x > 2.0) & (x < 3.0), 0.035 * (1.0 - np.cos(2 * np.pi * (x - 2.0))), 0.0)
    data = load_preset("paper")
    data["model"].update({"m1": M1, "k2": K2, "bump_stop": {"clearance": 0.03}})
    data["road"] = {
        "type": "profile",
        "distance": x.tolist(),
        "height": h.tolist(),
        "velocity": 10.0,
        "duration": 0.8,
    }
    data["outputs"] = list(OUTPUTS)
    problem = build_problem(parse_spec(data))
    res = problem.simulate({}, histories=True)
    road = problem.road_height()
    W = (M1 + M2) * G
    bump = stop_fn(0.03, ADAMS_STOP_TABLE)

    def rhs(y: NDArray[np.float64], u: float) -> NDArray[np.float64]:
        s, v = y[0] - y[1], y[2] - y[3]
        f = K1 * s + C1 * v - bump(-s)
        tf = K2 * (u - y[1])
        return np.array([y[2], y[3], -f / M1, (f + tf) / M2])

    n_sub = 400
    hh = DT / n_sub
    y = np.array([road[0], road[0], 0.0, 0.0])
    ref = np.empty((len(road), 5))
    for k in range(len(road)):
        s = y[0] - y[1]
        f = K1 * s + C1 * (y[2] - y[3]) - bump(-s)
        tf = K2 * (road[k] - y[1])
        ref[k] = (-f / M1, tf, s, y[1] - road[k], W + tf)
        if k == len(road) - 1:
            break
        u0, du = road[k], (road[k + 1] - road[k]) / n_sub
        for i in range(n_sub):
            a, b = u0 + i * du, u0 + (i + 0.5) * du
            k1 = rhs(y, a)
            k2 = rhs(y + 0.5 * hh * k1, b)
            k3 = rhs(y + 0.5 * hh * k2, b)
            k4 = rhs(y + hh * k3, a + du)
            y = y + (hh / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
    assert -ref[:, 2].min() > 0.03 + 0.01  # the impact: over 10 mm into the stop
    assert_extremes(res, ref)
