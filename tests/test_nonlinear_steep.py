"""The piecewise-linear kernel's event steps in a regime too stiff for the quintic interpolant
(``h·ρ_r`` above :data:`app.engine.nonlinear._regime.HR_QUINTIC`: the ADAMS stop table's last,
steep segment) against ``solve_ivp`` (the reference of tests/test_nonlinear.py)."""

from __future__ import annotations

import numpy as np
import pytest

from app.engine.nonlinear import OUTPUTS, simulate_nonlinear
from tests.test_nonlinear import (
    C1,
    CASES,
    DT,
    K2,
    M1,
    assert_extremes,
    params,
    reference,
    rough_road,
)


@pytest.mark.slow
def test_deep_into_the_stop_tables_steep_segment_against_solve_ivp() -> None:
    """Every element, on a road that drives the wheel past the bump stop table's 50 mm knee
    (the stop 20 mm away): the extremes within 1e-8 of each output's range, the histories
    within 1e-5."""
    elements, kw = CASES["all"]
    road = 3.0 * rough_road(600, seed=3)
    ref = reference(M1, K2, road, **{"unilateral": False, "damper": lambda v: C1 * v, **kw})  # type: ignore[arg-type]
    assert np.sum(ref[:, 2] < -(0.02 + 0.05)) >= 5  # samples on the steep segment
    res = simulate_nonlinear(params(), road, DT, elements, histories=True)
    assert_extremes(res, ref, tol=1e-8)
    for i, name in enumerate(OUTPUTS):
        span = float(np.ptp(ref[:, i]))
        assert np.max(np.abs(res.histories[name][0] - ref[:, i])) <= 1e-5 * span, name
