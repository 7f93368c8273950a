"""The time the nonlinear elements act, marked on the worst-case histories: the intervals against
a by-hand recomputation from simulate_nonlinear's histories, the kernel's own counts, the
analysis' re-simulated cars, the figure's bands, and the linear models without any of it."""

from __future__ import annotations

import copy
import json
from typing import Any

import numpy as np
import pytest
from numpy.typing import NDArray

from app.analysis.problem import build_problem
from app.analysis.run import run_analysis
from app.contract.presets import load_preset
from app.contract.results import AnalysisResult
from app.contract.spec import parse_spec
from app.engine.nonlinear import (
    Damper,
    Elements,
    Stop,
    active_intervals,
    activity_gaps,
    simulate_nonlinear,
)
from app.engine.quarter_car import QuarterCarParams
from app.rendering.figures.registry import build_figure, figure_names

DT = 1e-3
M2, K1, G = 28.0, 21000.0, 9.81


def rough(n: int, seed: int = 4) -> NDArray[np.float64]:
    """Sines of 5-20 mm between 1 and 14 Hz from 0: lift-off and both stops."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * DT
    amp, freq, phase = rng.uniform(0.005, 0.02, 8), rng.uniform(1.0, 14.0, 8), rng.uniform(0, 6, 8)
    road = np.sum(amp[:, None] * np.sin(2 * np.pi * freq[:, None] * t + phase[:, None]), axis=0)
    return np.asarray(road - road[0])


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


@pytest.mark.parametrize("tire", ["unilateral", "linear"])
def test_intervals_equal_the_hand_recomputation_and_the_kernel_counts(tire: str) -> None:
    """On a road that lifts the wheel and hits both stops: the intervals of every state equal
    the by-hand walk over the physical switching functions (the contact force before the clip,
    the stops' penetrations), their samples are the kernel's counts, and the unilateral tire's
    airborne samples are those of zero contact force."""
    n = 4000
    m1 = np.array([290.0, 340.0])
    k2 = np.array([1.4e5, 1.6e5])
    p = QuarterCarParams.from_values(m1=m1, m2=M2, k1=K1, c1=1.0, k2=k2)
    bump, rebound = np.array([0.02, 0.025]), 0.006
    el = Elements(
        tire=tire,  # type: ignore[arg-type]
        damper=Damper.bilinear(1500.0, 4500.0),
        bump_stop=Stop(bump),
        rebound_stop=Stop(rebound),
    )
    res = simulate_nonlinear(p, rough(n), DT, el, histories=True)
    h = res.histories
    assert h is not None and res.fractions is not None
    W = (m1 + M2) * G
    gaps = activity_gaps(el, h, W, k2)
    assert set(gaps) == {"airborne", "bump_stop", "rebound_stop"}
    for b in range(2):
        contact = W[b] + k2[b] * (-h["road_holding"][b])  # before the tire's clip
        physical = {
            "airborne": -contact,
            "bump_stop": -h["working_space"][b] - bump[b],
            "rebound_stop": h["working_space"][b] - rebound,
        }
        for state, g in physical.items():
            got = active_intervals(gaps[state][b], DT)
            want = by_hand(g, DT)
            assert len(got) == len(want) > 0, state
            np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
            assert int(np.sum(gaps[state][b] > 0)) == round(res.fractions[state][b] * n), state
            total = sum(t1 - t0 for t0, t1 in got)
            assert abs(total - res.fractions[state][b] * n * DT) <= 2 * len(got) * DT
        if tire == "unilateral":
            np.testing.assert_array_equal(gaps["airborne"][b] > 0, h["contact_force"][b] == 0.0)


def nonlinear_spec() -> dict[str, Any]:
    data = copy.deepcopy(load_preset("paper-nonlinear"))
    data["road"]["duration"] = 2.0
    data["analysis"] = {"modes": ["history"], "statistics": ["extremes"]}
    data["optimizer"].update({"points": 6, "max_iterations": 3})
    data["monte_carlo"]["samples"] = 10
    return data


@pytest.fixture(scope="module")
def nonlinear_result() -> tuple[AnalysisResult, dict[str, Any]]:
    data = nonlinear_spec()
    return run_analysis(parse_spec(data)), data


def test_the_analysis_marks_the_re_simulated_worst_cases(
    nonlinear_result: tuple[AnalysisResult, dict[str, Any]],
) -> None:
    """Every output's worst cases at α = 0: the stored history is the bound's car's (its
    extreme is the bound), and its intervals are the by-hand ones of that car simulated here
    from the spec's values and the stored point."""
    result, data = nonlinear_result
    spec = parse_spec(data)
    peak = spec.peak_values()
    problem = build_problem(spec)
    model = data["model"]
    hit = set()
    for name, out in result.outputs.items():
        assert [w.side for w in out.worst_histories] == ["lower", "upper"]
        (b0,) = [b for b in out.history if b.alpha == 0.0]
        for w in out.worst_histories:
            v = {**peak, **w.point}
            assert w.alpha == 0.0 and w.point == (b0.argmin if w.side == "lower" else b0.argmax)
            values = w.values_array()
            if w.side == "lower":
                assert float(values.min()) == b0.lower
            else:
                assert float(values.max()) == b0.upper
            p = QuarterCarParams.from_values(
                m1=v["model.m1"], m2=v["model.m2"], k1=v["model.k1"], c1=1.0, k2=v["model.k2"]
            )
            el = Elements(
                tire="unilateral",
                damper=Damper.bilinear(1500.0, 4500.0),
                bump_stop=Stop(model["bump_stop"]["clearance"]),
                rebound_stop=Stop(model["rebound_stop"]["clearance"]),
            )
            road = problem.road_height({"road.G0": v["road.G0"]})  # exact synthesis
            h = simulate_nonlinear(p, road, spec.simulation.dt, el, histories=True)
            assert h.histories is not None
            np.testing.assert_allclose(values, h.histories[name][0], rtol=1e-12, atol=1e-12)
            ws, rh = h.histories["working_space"][0], h.histories["road_holding"][0]
            W = (v["model.m1"] + v["model.m2"]) * v["model.g"]
            physical = {
                "airborne": v["model.k2"] * rh - W,
                "bump_stop": -ws - model["bump_stop"]["clearance"],
                "rebound_stop": ws - model["rebound_stop"]["clearance"],
            }
            assert set(w.active) == set(physical)
            for state, g in physical.items():
                want = by_hand(g, spec.simulation.dt)
                assert len(w.active[state]) == len(want)
                if want:
                    np.testing.assert_allclose(w.active[state], want, rtol=0, atol=1e-9)
                    hit.add(state)
                total = sum(t1 - t0 for t0, t1 in want)
                assert w.active_time[state] == pytest.approx(total, abs=1e-9)
    assert {"airborne", "bump_stop"} <= hit


def test_the_figure_shades_each_state_with_one_legend_entry(
    nonlinear_result: tuple[AnalysisResult, dict[str, Any]],
) -> None:
    result, _ = nonlinear_result
    names = figure_names(result)
    for output in result.outputs:
        assert f"worst-histories-{output}" in names
    fig = build_figure(result, "worst-histories-acceleration")
    bands = [t for t in fig.data if t.fill == "toself"]
    assert {t.legendgroup for t in bands} >= {"airborne", "bump_stop"}
    for group in {t.legendgroup for t in bands}:
        assert sum(bool(t.showlegend) for t in bands if t.legendgroup == group) == 1
    upper = next(w for w in result.outputs["acceleration"].worst_histories if w.side == "upper")
    band = next(t for t in bands if t.legendgroup == "bump_stop")
    xs = [x for x in band.x if x is not None]
    # each interval is drawn as a closed rectangle [t0, t0, t1, t1, t0]
    starts = xs[0::5]
    assert starts[: len(upper.active["bump_stop"])] == [t0 for t0, _ in upper.active["bump_stop"]]
    sub = fig.layout.title.subtitle.text.replace("<br>", " ")
    assert "on the bump stop" in sub and "lift-off" in sub
    assert f"{upper.active_time['bump_stop']:.3g} s" in sub


def test_linear_models_have_no_marks() -> None:
    """The paper's linear car: no worst_histories key in the result, no figure of them."""
    data = copy.deepcopy(load_preset("paper"))
    data["road"]["duration"] = 1.0
    data["analysis"] = {"modes": ["history"], "statistics": ["extremes"]}
    data["optimizer"].update({"points": 6, "max_iterations": 3})
    data["monte_carlo"]["samples"] = 10
    result = run_analysis(parse_spec(data))
    doc = json.loads(result.model_dump_json())
    assert all("worst_histories" not in out for out in doc["outputs"].values())
    assert not [n for n in figure_names(result) if n.startswith("worst-histories")]
