"""The time a half or full car's nonlinear elements act, per corner: the switching functions'
samples against the ride kernel's own ``fractions`` counts (exactly) and against switching
functions written here from the spec's numbers (the static corner loads in closed form), the
analysis' re-simulated worst cases, the ``elements`` and ``worst-histories`` figures per axle
and corner, and the report's words for the elements modelled."""

from __future__ import annotations

import copy
from typing import Any, get_args

import numpy as np
import pytest
from numpy.typing import NDArray

from app.analysis.problem import build_problem
from app.analysis.run import run_analysis
from app.contract.presets import load_preset
from app.contract.results import AnalysisResult, CornerActiveState
from app.contract.spec import parse_spec
from app.engine.nonlinear import ADAMS_STOP_TABLE, active_intervals
from app.engine.ride import RIDE_FRACTIONS
from app.rendering.figures.registry import build_figure, figure_names
from app.rendering.report import render_report

# the ride kernel compiled once per run of the suite (tests/conftest.py)
pytestmark = pytest.mark.usefixtures("ride_kernel_compiled")

KINDS = ("half_car", "full_car")
CORNERS = {
    "half_car": ("front", "rear"),
    "full_car": ("front_left", "front_right", "rear_left", "rear_right"),
}
#: Per axle (bump clearance, rebound clearance) [m]: different, so each axle's curve is its own.
CLEARANCE = {"front": (0.05, 0.035), "rear": (0.045, 0.03)}
STATES = ("airborne", "bump_stop", "rebound_stop")


def by_hand(g: NDArray[np.float64], dt: float) -> list[tuple[float, float]]:
    """Walk the samples: a state starts at the first sample with g > 0 (the zero of the chord
    from the sample before), ends at the last (the zero of the chord to the sample after)."""
    out: list[tuple[float, float]] = []
    start = None
    n = len(g)
    for k in range(n):
        if g[k] > 0 and start is None:
            start = 0.0 if k == 0 else (k - 1) * dt + dt * g[k - 1] / (g[k - 1] - g[k])
        if start is not None and (k == n - 1 or g[k + 1] <= 0):
            end = k * dt if k == n - 1 else k * dt + dt * g[k] / (g[k] - g[k + 1])
            out.append((start, end))
            start = None
    return out


def ride_spec(kind: str) -> dict[str, Any]:
    """The mid-size car of the ride presets without its seat (so the static corner loads have a
    closed form), per axle a unilateral tire, a bilinear damper (the preset's c1 split 0.6/1.6)
    and both stops (:data:`CLEARANCE`), on a rough class-E road for 1 s; a tiny search."""
    data = copy.deepcopy(load_preset(kind.replace("_", "-")))
    model = data["model"]
    del model["seat"]
    for axle in ("front", "rear"):
        section = model[axle]
        c1 = section.pop("c1")
        bump, rebound = CLEARANCE[axle]
        section["tire"] = "unilateral"
        section["damper"] = {"compression": round(0.6 * c1), "rebound": round(1.6 * c1)}
        section["bump_stop"] = {"clearance": bump}
        section["rebound_stop"] = {"clearance": rebound}
    data["road"] = {**data["road"], "duration": 1.0}
    data["road"]["G0"] = {"type": "triangular", "lower": 2048e-6, "peak": 4096e-6, "upper": 8192e-6}
    first, second = CORNERS[kind][0], CORNERS[kind][-1]
    data["outputs"] = ["acceleration", f"{first}_working_space", f"{second}_contact_force"]
    data["alpha_levels"] = [0.0, 1.0]
    data["analysis"] = {"modes": ["history"], "statistics": ["extremes"]}
    data["optimizer"].update({"points": 4, "max_iterations": 2})
    data["monte_carlo"]["samples"] = 4
    return data


def static_loads(kind: str, v: dict[str, float], corner: str) -> float:
    """The corner's static load [N], closed form: the body's weight shared by the lever rule
    (front ``b/(a + b)``), halved between a full car's left and right (no seat: symmetric),
    plus the wheel's own."""
    axle = "front" if corner.startswith("front") else "rear"
    a, b = v["model.a"], v["model.b"]
    share = (b if axle == "front" else a) / (a + b)
    per = 0.5 if kind == "full_car" else 1.0
    return (v["model.m1"] * share * per + v[f"model.{axle}.m2"]) * v["model.g"]


def physical(kind: str, v: dict[str, float], corner: str, h: dict[str, NDArray[np.float64]]):  # type: ignore[no-untyped-def]
    """The corner's switching functions from the spec's numbers: the contact force before the
    clip negative (``W − k2·(z_wheel − ξ) < 0``), the working space past each clearance."""
    axle = "front" if corner.startswith("front") else "rear"
    ws, rh = h[f"{corner}_working_space"], h[f"{corner}_road_holding"]
    bump, rebound = CLEARANCE[axle]
    return {
        f"{corner}_airborne": v[f"model.{axle}.k2"] * rh - static_loads(kind, v, corner),
        f"{corner}_bump_stop": -ws - bump,
        f"{corner}_rebound_stop": ws - rebound,
    }


def gap_outputs(kind: str) -> list[str]:
    return [f"{c}_{o}" for c in CORNERS[kind] for o in ("working_space", "road_holding",
                                                        "contact_force")]  # fmt: skip


def test_the_contract_names_every_corner_state() -> None:
    """The result's per-corner keys are the ride kernel's ``fractions`` names of both models."""
    want = {f"{c}_{s}" for k in KINDS for c in CORNERS[k] for s in RIDE_FRACTIONS}
    assert set(get_args(CornerActiveState)) == want


@pytest.mark.parametrize("kind", KINDS)
def test_switching_functions_count_as_the_kernel(kind: str) -> None:
    """Three cars on the rough road: every corner's switching functions are positive at exactly
    the samples the kernel counts in each state (its ``fractions``, bit for bit), equal the
    ones written here from the spec's numbers, give the by-hand intervals, and (the unilateral
    tire) the airborne samples are those of zero contact force."""
    data = ride_spec(kind)
    data["outputs"] = gap_outputs(kind)
    spec = parse_spec(data)
    problem = build_problem(spec)
    dt = spec.simulation.dt
    batch = {
        "model.m1": np.array([1400.0, 1460.0, 1700.0]),
        "road.G0": np.array([8192e-6, 4096e-6, 8192e-6]),
    }
    res = problem.simulate(batch, histories=True)
    assert res.histories is not None and res.fractions is not None
    h = {k: np.asarray(a) for k, a in res.histories.items()}
    gaps = problem.activity_gaps(batch, h)
    assert set(gaps) == set(res.fractions) == {f"{c}_{s}" for c in CORNERS[kind] for s in STATES}
    n = problem.n_steps
    for key, g in gaps.items():
        counts = np.sum(g > 0.0, axis=1)
        np.testing.assert_array_equal(counts / n, res.fractions[key], err_msg=key)
    seen = set()
    peak = spec.peak_values()
    for b in range(3):
        v = {**peak, **{p: float(x[b]) for p, x in batch.items()}}
        loads = problem.static_wheel_load({p: x[b : b + 1] for p, x in batch.items()})
        for corner in CORNERS[kind]:
            assert loads[corner][0] == pytest.approx(static_loads(kind, v, corner), rel=1e-12)
            hand = physical(kind, v, corner, {k: a[b] for k, a in h.items()})
            for key, g in hand.items():
                np.testing.assert_array_equal(g > 0.0, gaps[key][b] > 0.0, err_msg=key)
                want = by_hand(g, dt)
                got = active_intervals(gaps[key][b], dt)
                assert len(got) == len(want), key
                if want:
                    np.testing.assert_allclose(got, want, rtol=0, atol=1e-9)
                    seen.add(key.removeprefix(f"{corner}_"))
            np.testing.assert_array_equal(
                gaps[f"{corner}_airborne"][b] > 0.0, h[f"{corner}_contact_force"][b] == 0.0
            )
    assert seen == set(STATES)


@pytest.fixture(scope="module", params=KINDS)
def ride_result(request: pytest.FixtureRequest) -> tuple[str, AnalysisResult, dict[str, Any]]:
    kind = request.param
    data = ride_spec(kind)
    return kind, run_analysis(parse_spec(data)), data


def test_the_analysis_marks_every_corner(
    ride_result: tuple[str, AnalysisResult, dict[str, Any]],
) -> None:
    """Every output's worst cases at α = 0: the stored history is the bound's car's (its
    extreme is the bound), and each corner's intervals are the by-hand ones of the switching
    functions written here for that car, simulated again from the stored point."""
    kind, result, data = ride_result
    probe = copy.deepcopy(data)
    probe["outputs"] = [
        *data["outputs"],
        *(o for o in gap_outputs(kind) if o not in data["outputs"]),
    ]
    spec = parse_spec(probe)
    problem = build_problem(spec)
    peak = spec.peak_values()
    dt = spec.simulation.dt
    keys = {f"{c}_{s}" for c in CORNERS[kind] for s in STATES}
    hit = set()
    for name, out in result.outputs.items():
        assert [w.side for w in out.worst_histories] == ["lower", "upper"]
        (b0,) = [b for b in out.history if b.alpha == 0.0]
        for w in out.worst_histories:
            assert w.alpha == 0.0 and w.point == (b0.argmin if w.side == "lower" else b0.argmax)
            values = w.values_array()
            if w.side == "lower":
                assert float(values.min()) == b0.lower
            else:
                assert float(values.max()) == b0.upper
            assert set(w.active) == set(w.active_time) == keys
            v = {**peak, **w.point}
            res = problem.simulate({p: [x] for p, x in w.point.items()}, histories=True)
            assert res.histories is not None
            h = {k: np.asarray(a[0]) for k, a in res.histories.items()}
            np.testing.assert_array_equal(values, h[name])
            for corner in CORNERS[kind]:
                for key, g in physical(kind, v, corner, h).items():
                    want = by_hand(g, dt)
                    assert len(w.active[key]) == len(want), key
                    if want:
                        np.testing.assert_allclose(w.active[key], want, rtol=0, atol=1e-9)
                        hit.add(key.removeprefix(f"{corner}_"))
                    total = sum(t1 - t0 for t0, t1 in want)
                    assert w.active_time[key] == pytest.approx(total, abs=1e-9)
    assert {"airborne", "bump_stop"} <= hit


def test_the_elements_figure_draws_each_axle(
    ride_result: tuple[str, AnalysisResult, dict[str, Any]],
) -> None:
    """One damper curve and two stop curves per axle, the rear's dashed: the bilinear damper's
    force ``c·v`` with its compression and rebound rate, each stop's curve starting at its
    axle's clearance and ending at the table's last force."""
    _, result, data = ride_result
    assert "elements" in figure_names(result)
    fig = build_figure(result, "elements")
    traces = {t.name: t for t in fig.data}
    for axle, dash in (("front", "solid"), ("rear", "dash")):
        section = data["model"][axle]
        damper = traces[f"{axle} bilinear damper"]
        assert damper.line.dash == dash
        x, y = np.asarray(damper.x), np.asarray(damper.y)
        cc, cr = section["damper"]["compression"], section["damper"]["rebound"]
        np.testing.assert_allclose(np.interp([-1.0, 0.0, 0.7], x, y), [-cc, 0.0, 0.7 * cr])
        for key, sign, gap in zip(
            ("bump_stop", "rebound_stop"), (-1, 1), CLEARANCE[axle], strict=True
        ):
            name = f"{axle} {key.replace('_', ' ')} (clearance {1000 * gap:.3g} mm)"
            t = traces[name]
            assert t.line.dash == dash
            assert t.x[0] == pytest.approx(sign * gap) and t.y[0] == 0.0
            depth, force = ADAMS_STOP_TABLE[-1]
            assert t.x[-1] == pytest.approx(sign * (gap + depth))
            assert t.y[-1] == pytest.approx(sign * force)
    assert len(fig.data) == 6


def test_the_worst_histories_figure_shades_each_corner_in_its_lane(
    ride_result: tuple[str, AnalysisResult, dict[str, Any]],
) -> None:
    """Per corner and state one legend entry named by both; each corner's bands span its own
    lane of the plot (top down in the corners' order); the upper car's bands start at its
    intervals' starts."""
    kind, result, _ = ride_result
    corners = CORNERS[kind]
    for output, out in result.outputs.items():
        fig = build_figure(result, f"worst-histories-{output}")
        bands = [t for t in fig.data if t.fill == "toself"]
        groups = {t.legendgroup for t in bands}
        for group in groups:
            assert sum(bool(t.showlegend) for t in bands if t.legendgroup == group) == 1
        upper = next(w for w in out.worst_histories if w.side == "upper")
        lo, hi = fig.layout.yaxis.range  # the upper car's row, first
        lane = (hi - lo) / len(corners)
        for key, iv in upper.active.items():
            if not iv:
                continue
            corner = next(c for c in corners if key.startswith(f"{c}_"))
            state = key.removeprefix(f"{corner}_")
            band = next(t for t in bands if t.legendgroup == key and t.xaxis == "x")
            i = corners.index(corner)
            ys = {y for y in band.y if y is not None}
            assert hi - (i + 1) * lane < min(ys) < max(ys) < hi - i * lane
            starts = [x for x in band.x if x is not None][0::5]
            assert starts == [t0 for t0, _ in iv]
            words = {"airborne": "lift-off", "bump_stop": "on the bump stop",
                     "rebound_stop": "on the rebound stop"}[state]  # fmt: skip
            assert band.name == f"{corner.replace('_', ' ')}: {words}"
        assert groups <= set(upper.active)


def test_the_report_names_each_axle_s_elements(
    ride_result: tuple[str, AnalysisResult, dict[str, Any]],
) -> None:
    _, result, _ = ride_result
    html = render_report(result)
    for axle in ("front", "rear"):
        for words in ("a unilateral tire", "a bilinear damper", "a bump stop", "a rebound stop"):
            assert f"{words} at the {axle}" in html
