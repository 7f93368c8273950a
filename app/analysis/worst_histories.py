"""The worst-case histories of the nonlinear models: for every output's extremes, the cars at its
widest cut's bounds (the input point whose minimum is the lower bound, the one whose maximum is
the upper bound) re-simulated, with the intervals their bump stops, rebound stops and lift-off
act in: the quarter car's states (:func:`app.engine.nonlinear.activity_gaps`), a half or full
car's per corner (``front_left_airborne``, ...: :func:`app.engine.ride.ride_activity_gaps`),
both as :func:`~app.engine.nonlinear.active_intervals`. A step of the merge; the linear models
get none (their results are unchanged)."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from numpy.typing import NDArray

from app.analysis.context import PartContext
from app.contract.results import OutputResult, PackedArray, WorstCaseHistory
from app.engine.nonlinear import active_intervals, activity_gaps
from app.engine.ride import RideProblem
from app.engine.simulate import SimulationResult
from app.engine.vehicle import OUTPUTS, QuarterCarProblem

__all__ = ["add_worst_histories"]

FloatArray = NDArray[np.float64]

#: Every corner's outputs a ride model's switching functions read.
_RIDE_GAP_OUTPUTS = ("working_space", "road_holding")


def _quarter_car(
    problem: QuarterCarProblem, batch: Mapping[str, FloatArray]
) -> tuple[SimulationResult, dict[str, FloatArray]]:
    """The quarter car's histories of every output and its states' switching functions."""
    setup = problem.nonlinear
    assert setup is not None
    full = QuarterCarProblem(problem.base, problem.road, problem.dt, OUTPUTS, setup)
    res = full.simulate(batch, histories=True)
    assert res.histories is not None
    values = full.values(batch)
    gaps = activity_gaps(
        setup.elements(values),
        res.histories,
        (values["model.m1"] + values["model.m2"]) * values["model.g"],
        values["model.k2"],
    )
    return res, gaps


def _ride(
    problem: RideProblem, batch: Mapping[str, FloatArray]
) -> tuple[SimulationResult, dict[str, FloatArray]]:
    """A ride model's histories of its outputs and of every corner's working space and road
    holding, and its corners' switching functions (keyed as the kernel's ``fractions``)."""
    extra = [f"{c}_{o}" for c in problem.corners for o in _RIDE_GAP_OUTPUTS]
    outputs = [*problem.outputs, *(o for o in extra if o not in problem.outputs)]
    full = RideProblem(
        problem.model, problem.base, problem.road, problem.dt, outputs, problem.nonlinear
    )
    res = full.simulate(batch, histories=True)
    assert res.histories is not None
    return res, full.activity_gaps(batch, res.histories)


def add_worst_histories(ctx: PartContext, out_results: Mapping[str, OutputResult]) -> None:
    """Set ``worst_histories`` of every output with extremes bounds, when the spec's model (the
    quarter car, a half or full car) has nonlinear elements (else nothing): per output, the
    lowest α's lower and upper bound's car (:class:`~app.contract.results.WorstCaseHistory`),
    all simulated in one batch with every output's history."""
    problem = ctx.problem
    setup = problem.nonlinear
    if setup is None or not setup.names:
        return
    cases: list[tuple[str, float, str, dict[str, float]]] = []
    for name, out in out_results.items():
        if not out.history:
            continue
        b = min(out.history, key=lambda r: r.alpha)
        cases += [(name, b.alpha, "lower", b.argmin), (name, b.alpha, "upper", b.argmax)]
    if not cases:
        return
    names = ctx.names or ["model.m1"]  # without uncertain inputs: the peak car, len(cases) times
    batch = {p: np.array([point.get(p, problem.base[p]) for *_, point in cases]) for p in names}
    if isinstance(problem, QuarterCarProblem):
        res, gaps = _quarter_car(problem, batch)
    else:
        res, gaps = _ride(problem, batch)
    assert res.histories is not None
    dt = problem.dt
    for i, (name, alpha, side, _) in enumerate(cases):
        active = {s: active_intervals(g[i], dt) for s, g in gaps.items()}
        out_results[name].worst_histories.append(
            WorstCaseHistory.model_validate(
                {
                    "alpha": alpha,
                    "side": side,
                    "point": {p: float(batch[p][i]) for p in ctx.names},
                    "values": PackedArray.of(np.asarray(res.histories[name][i], dtype=np.float64)),
                    "active": active,
                    "active_time": {s: sum(t1 - t0 for t0, t1 in iv) for s, iv in active.items()},
                }
            )
        )
