"""The worst-case histories of the nonlinear quarter car: for every output's extremes, the cars
at its widest cut's bounds (the input point whose minimum is the lower bound, the one whose
maximum is the upper bound) re-simulated, with the intervals their bump stop, rebound stop and
lift-off act in (:func:`app.engine.nonlinear.activity_gaps`,
:func:`~app.engine.nonlinear.active_intervals`). A step of the merge; the linear models get
none (their results are unchanged)."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from app.analysis.context import PartContext
from app.contract.results import OutputResult, PackedArray, WorstCaseHistory
from app.engine.nonlinear import active_intervals, activity_gaps
from app.engine.vehicle import OUTPUTS, QuarterCarProblem

__all__ = ["add_worst_histories"]


def add_worst_histories(ctx: PartContext, out_results: Mapping[str, OutputResult]) -> None:
    """Set ``worst_histories`` of every output with extremes bounds, when the spec's model is a
    quarter car with nonlinear elements (else nothing): per output, the lowest α's lower and
    upper bound's car (:class:`~app.contract.results.WorstCaseHistory`), all simulated in one
    batch with every output's history."""
    problem = ctx.problem
    setup = getattr(problem, "nonlinear", None)
    if not isinstance(problem, QuarterCarProblem) or setup is None or not setup.names:
        return
    cases: list[tuple[str, float, str, dict[str, float]]] = []
    for name, out in out_results.items():
        if not out.history:
            continue
        b = min(out.history, key=lambda r: r.alpha)
        cases += [(name, b.alpha, "lower", b.argmin), (name, b.alpha, "upper", b.argmax)]
    if not cases:
        return
    full = QuarterCarProblem(problem.base, problem.road, problem.dt, OUTPUTS, setup)
    names = ctx.names or ["model.m1"]  # without uncertain inputs: the peak car, len(cases) times
    batch = {p: np.array([point.get(p, full.base[p]) for *_, point in cases]) for p in names}
    res = full.simulate(batch, histories=True)
    assert res.histories is not None
    values = full.values(batch)
    gaps = activity_gaps(
        setup.elements(values),
        res.histories,
        (values["model.m1"] + values["model.m2"]) * values["model.g"],
        values["model.k2"],
    )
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
