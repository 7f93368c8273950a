"""The ISO 2631-1 weighted RMS of the nonlinear quarter car (app.engine.nonlinear._weighted):
against the linear kernel's exact route in the linear limit (the first-order hold of the
acceleration samples is off by a derived O(dt²) amount), against scipy.signal.lsim of W_k on a
nonlinear history, chunking invariance, and through the spec and an analysis."""

from __future__ import annotations

import copy
import itertools
from typing import Any

import numpy as np
import pytest
import scipy.signal as ss
from numpy.typing import NDArray

from app.analysis.problem import build_problem
from app.analysis.run import run_analysis
from app.contract.presets import load_preset
from app.contract.spec import parse_spec
from app.engine.iso2631 import wk_state_space
from app.engine.nonlinear import Damper, Elements, Stop, _weighted, simulate_nonlinear
from app.engine.nonlinear._weighted import WkFilter
from app.engine.quarter_car import QuarterCarParams
from app.engine.road import unit_iso8608_height
from app.engine.simulate import simulate

M2, K1, C1 = 28.0, 21000.0, 3000.0


def paper_road(dt: float, duration: float = 10.0, g0: float = 256e-6) -> NDArray[np.float64]:
    """The paper's ISO 8608 road (class B-C, 20 m/s, seed 1) sampled at ``dt``."""
    unit = unit_iso8608_height(2.0, (0.011, 2.83), 2000, 1, 20.0, dt, duration)
    return np.asarray(unit * np.sqrt(g0 * 0.1**2))


def two_cars() -> QuarterCarParams:
    return QuarterCarParams.from_values(
        m1=np.array([290.0, 330.0]), m2=M2, k1=K1, c1=C1, k2=np.array([1.4e5, 1.6e5])
    )


def lsim_wk(acc: NDArray[np.float64], dt: float) -> NDArray[np.float64]:
    """The W_k-weighted acceleration at the samples by scipy.signal.lsim (linear interpolation
    of the input between samples, from rest)."""
    A, B, C, D = wk_state_space()
    t = np.arange(acc.size) * dt
    _, y, _ = ss.lsim((A, B[:, None], C[None, :], np.array([[D]])), acc, t)
    return np.asarray(y)


@pytest.mark.parametrize("dt", [1e-3, 5e-4])
def test_linear_limit_matches_the_exact_weighted_rms_within_the_derived_hold_error(
    dt: float,
) -> None:
    """Stops far away, equal damping, the linear tire, on the paper's road: the nonlinear
    simulator's weighted RMS (W_k on the first-order hold of the acceleration samples) against
    the linear kernel's exact one (W_k in the augmented system, the road's first-order hold).
    The hold's chord is off by (t - t_k)(t_k+1 - t)·a''/2, so the RMS is low by the relative
    (dt²/12)·<a_w'²>/<a_w²> (module docstring of _weighted), computed here from lsim's weighted
    history: the measured difference is that within 5 % (it is within 0.5 %), and O(dt²)."""
    road = paper_road(dt)
    p = two_cars()
    far = Stop(10.0)
    el = Elements(damper=Damper.bilinear(C1, C1), bump_stop=far, rebound_stop=far)
    nl = simulate_nonlinear(p, road, dt, el, outputs=["acceleration"], histories=True,
                            weighted_rms=True)  # fmt: skip
    exact = simulate(p, road, dt, weighted_rms=True)
    assert nl.weighted_rms is not None and exact.weighted_rms is not None
    rel = nl.weighted_rms["acceleration"] / exact.weighted_rms["acceleration"] - 1.0
    assert nl.histories is not None
    for b in range(2):
        aw = lsim_wk(nl.histories["acceleration"][b], dt)
        predicted = -(dt**2 / 12.0) * np.mean(np.gradient(aw, dt) ** 2) / np.mean(aw**2)
        assert abs(rel[b] - predicted) <= 0.05 * abs(predicted), (rel[b], predicted)
        assert abs(rel[b]) <= 3e-4 * (dt / 1e-3) ** 2


def rough(n: int, dt: float, seed: int = 4) -> NDArray[np.float64]:
    """Sines of 5-20 mm between 1 and 14 Hz from 0: the wheel lifts off and both stops are hit."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * dt
    amp, freq, phase = rng.uniform(0.005, 0.02, 8), rng.uniform(1.0, 14.0, 8), rng.uniform(0, 6, 8)
    road = np.sum(amp[:, None] * np.sin(2 * np.pi * freq[:, None] * t + phase[:, None]), axis=0)
    return np.asarray(road - road[0])


ALL = Elements(
    tire="unilateral",
    damper=Damper.bilinear(1500.0, 4500.0),
    bump_stop=Stop(0.02),
    rebound_stop=Stop(0.01),
)


def test_weighted_rms_equals_lsim_of_the_nonlinear_acceleration_history() -> None:
    """Every element engaged (lift-off and both stops): the weighted RMS equals that of lsim's
    W_k response to the simulator's own acceleration history to 1e-10 (the same hold, two
    discretizations)."""
    dt, n = 1e-3, 4000
    p = QuarterCarParams.from_values(m1=[290.0, 311.5, 340.0], m2=M2, k1=K1, c1=1.0, k2=1.5e5)
    res = simulate_nonlinear(p, rough(n, dt), dt, ALL, histories=True, weighted_rms=True)
    assert res.fractions is not None and res.weighted_rms is not None and res.histories
    assert np.all(res.fractions["airborne"] > 0.0)
    assert np.all(res.fractions["bump_stop"] > 0.0) and np.all(res.fractions["rebound_stop"] > 0.0)
    for b in range(3):
        aw = lsim_wk(res.histories["acceleration"][b], dt)
        want = float(np.sqrt(np.mean(aw**2)))
        assert res.weighted_rms["acceleration"][b] == pytest.approx(want, rel=1e-10)


def test_chunks_of_variants_and_of_samples_change_nothing(monkeypatch: pytest.MonkeyPatch) -> None:
    """A batch run in chunks of 32 variants (a tiny CHUNK_BYTES) gives bitwise the result of one
    call, envelopes included; the filter fed in pieces equals the filter fed at once."""
    dt, n, B = 1e-3, 600, 70
    rng = np.random.default_rng(3)
    p = QuarterCarParams.from_values(
        m1=rng.uniform(280.0, 342.0, B), m2=M2, k1=K1, c1=1.0, k2=rng.uniform(1.35e5, 1.65e5, B)
    )
    el = Elements(
        tire="unilateral",
        damper=Damper.bilinear(rng.uniform(1000, 2000, B), 4500.0),
        bump_stop=Stop(rng.uniform(0.015, 0.025, B)),
        rebound_stop=Stop(0.03),
    )
    road = rough(n, dt)
    whole = simulate_nonlinear(p, road, dt, el, envelope=True, weighted_rms=True)
    monkeypatch.setattr(_weighted, "CHUNK_BYTES", 32 * 8 * n)
    assert _weighted.chunk_variants(n) == 32
    parts = simulate_nonlinear(p, road, dt, el, envelope=True, weighted_rms=True)
    assert whole.weighted_rms is not None and parts.weighted_rms is not None
    np.testing.assert_array_equal(
        parts.weighted_rms["acceleration"], whole.weighted_rms["acceleration"]
    )
    for name in whole.outputs:
        np.testing.assert_array_equal(parts.maximum[name], whole.maximum[name])
        np.testing.assert_array_equal(parts.envelope_max[name], whole.envelope_max[name])  # type: ignore[index]
        np.testing.assert_array_equal(parts.envelope_argmin[name], whole.envelope_argmin[name])  # type: ignore[index]
    acc = rng.standard_normal((5, 1000))
    once, pieces = WkFilter(5, dt), WkFilter(5, dt)
    once.update(acc)
    for a, b in ((0, 1), (1, 400), (400, 401), (401, 1000)):
        pieces.update(acc[:, a:b])
    np.testing.assert_array_equal(pieces.sum_of_squares, once.sum_of_squares)


def nonlinear_spec(**analysis: Any) -> dict[str, Any]:
    data = copy.deepcopy(load_preset("paper-nonlinear"))
    data["road"]["duration"] = 1.0
    data["outputs"] = ["acceleration", "contact_force"]
    data["analysis"] = {"modes": ["history"], "statistics": ["extremes", "weighted_rms"]}
    data["analysis"].update(analysis)
    data["optimizer"].update({"points": 6, "max_iterations": 3})
    data["monte_carlo"]["samples"] = 10
    return data


def test_a_spec_with_elements_bounds_the_weighted_rms() -> None:
    """The paper-nonlinear car asking weighted_rms, with a comfort limit on it: accepted, the
    analysis bounds it at every α (nested, the α = 1 point is the peak car's own value), the
    limit's possibility is read off those bounds and the figure of the statistic exists."""
    data = nonlinear_spec()
    data["limits"] = [
        {"name": "comfort", "output": "acceleration", "statistic": "weighted_rms", "upper": 2.5}
    ]
    spec = parse_spec(data)
    assert "acceleration.weighted_rms" in spec.history_targets()
    peak = build_problem(spec).simulate({}, weighted_rms=True)
    assert peak.weighted_rms is not None
    result = run_analysis(spec)
    bounds = sorted(result.outputs["acceleration"].weighted_rms, key=lambda b: b.alpha)
    assert [b.alpha for b in bounds] == [0.0, 0.5, 1.0]
    for wide, narrow in itertools.pairwise(bounds):
        assert wide.lower <= narrow.lower <= narrow.upper <= wide.upper
    assert bounds[-1].lower == pytest.approx(peak.weighted_rms["acceleration"][0], rel=1e-12)
    assert bounds[0].lower < bounds[0].upper
    from app.rendering.figures.registry import figure_names

    assert "weighted-rms-acceleration" in figure_names(result)
    (lim,) = result.limits
    assert lim.statistic == "weighted_rms"
    # Π of exceeding 2.5: at least every α whose cut reaches past it, at most every α whose does not
    for b in bounds:
        if b.upper > 2.5:
            assert lim.possibility >= b.alpha
        else:
            assert lim.possibility <= b.alpha


def test_vibration_total_with_elements_is_the_quarter_cars_none() -> None:
    """vibration_total is no longer refused with elements: as for the linear quarter car (one
    vertical axis, no vibration total value beyond its weighted RMS) it bounds nothing."""
    spec = parse_spec(nonlinear_spec(statistics=["extremes", "weighted_rms", "vibration_total"]))
    linear = copy.deepcopy(load_preset("paper"))
    linear["analysis"]["statistics"] = ["extremes", "weighted_rms", "vibration_total"]
    targets = spec.history_targets()
    assert "acceleration.weighted_rms" in targets
    assert not [t for t in targets if "vibration_total" in t]
    assert not [t for t in parse_spec(linear).history_targets() if "vibration_total" in t]


def test_a_linear_car_counting_lift_off_keeps_the_exact_weighted_rms() -> None:
    """The linear car simulated by the nonlinear simulator for airborne_fraction: its weighted
    RMS is the linear kernel's exact one (bitwise the value without the count)."""
    data = copy.deepcopy(load_preset("paper"))
    data["road"]["duration"] = 2.0
    data["outputs"] = ["acceleration", "contact_force"]
    data["analysis"]["statistics"] = ["extremes", "weighted_rms"]
    plain = build_problem(parse_spec(data)).simulate({}, weighted_rms=True)
    data["analysis"]["statistics"].append("airborne_fraction")
    counted = build_problem(parse_spec(data)).simulate({}, weighted_rms=True)
    assert counted.fractions is not None and plain.weighted_rms and counted.weighted_rms
    np.testing.assert_array_equal(
        counted.weighted_rms["acceleration"], plain.weighted_rms["acceleration"]
    )
