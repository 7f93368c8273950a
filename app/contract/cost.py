"""The cost of a job: the evaluations it makes and its wall time, estimated before it runs.

:func:`estimate_cost` predicts what a job runs, part by part as :mod:`app.analysis.plan` plans
it: per α-level the bound searches of every target (the rows each method is expected to evaluate,
from its record in :data:`app.engine.propagate.METHOD_TABLE`), the level's cross-checks and
envelope pool, the influence parts, the design limits' extra levels, and for a robust design its
designs' inner analyses. :attr:`Cost.evaluations` is that expectation (the size guard compares it
with ``max_evaluations``); :attr:`Cost.ceiling` is what the job would evaluate if every search
spent its whole budget (a running job never evaluates more than ``max_evaluations``: it stops at
the budget, see :mod:`app.analysis.budget`). :meth:`Cost.seconds` turns the evaluations into a
wall time on a number of cores. ``docs/cost-estimate.md`` tables the estimate against what every
preset and a design job actually ran.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from app.contract.road_spec import Iso8608RoadSpec
from app.engine.propagate import level_rows
from app.engine.road_table import TablePlan, plan_iso8608_table

if TYPE_CHECKING:
    from app.contract.spec import Spec

__all__ = [
    "DESIGN_BOUNDARY_SHARE",
    "DESIGN_REFINEMENTS",
    "MAX_TABLE_ERROR",
    "Cost",
    "CostItem",
    "SearchRows",
    "design_inner_evaluations",
    "estimate_cost",
    "free_dimensions",
    "history_targets",
    "limit_refinements",
    "road_table_plan",
]

MAX_TABLE_ERROR = 1e-6
"""Largest accepted a-priori error of the road table, relative to the road RMS."""

SPECTRAL_PARTS = 2
"""The spectral searches of a job run in at most this many parts (:mod:`app.analysis.plan`)."""


@dataclass(frozen=True)
class CostItem:
    """One piece of a job's cost: what it is, the spec field that drives it, its expected
    evaluations, whether they are spectral (microseconds each) and the most it may take."""

    what: str
    field: str
    evaluations: int
    spectral: bool = False
    ceiling: int = 0
    sequential: bool = False
    """runs after the parts, in one thread (the limits' bisection)"""


@dataclass(frozen=True)
class Cost:
    """The expected work of a job (see the module docstring)."""

    evaluations: int
    """every model evaluation expected: time-domain simulations and spectral evaluations"""
    time_steps: int
    """time steps of one simulation (0 when no time-domain mode runs)"""
    spectral_evaluations: int = 0
    """the part of ``evaluations`` that are spectral evaluations (microseconds each)"""
    ceiling: int = 0
    """the evaluations if every search spent its whole budget"""
    items: tuple[CostItem, ...] = field(default=())
    """the pieces of ``evaluations``, largest first"""
    time_domain_parallel: int = 1
    """parts the time-domain work is spread over (history groups, levels, influence)"""
    step_cost: float = 1.0
    """the cost of one simulated step relative to the quarter car's (the model's, with its
    weighted accelerations when a weighted statistic is bounded over the history)"""
    spectral_cost: float = 1.0
    """the cost of one spectral evaluation relative to the quarter car's"""

    @property
    def time_domain_evaluations(self) -> int:
        return self.evaluations - self.spectral_evaluations

    @property
    def step_evaluations(self) -> int:
        """time-domain evaluations × time steps (the spectral ones have no time steps)"""
        return self.time_domain_evaluations * self.time_steps

    def driver(self) -> CostItem | None:
        """The piece that costs the most (None for an empty job)."""
        return self.items[0] if self.items else None

    @property
    def step_seconds(self) -> float:
        """Core-seconds of one simulated time step in a run: the quarter car's rate, its kernel
        share scaled by the model's ``step_cost``."""
        share = KERNEL_SHARE_OF_STEP
        return (1.0 - share + share * self.step_cost) / SIMULATED_STEPS_PER_CORE_S

    @property
    def spectral_seconds(self) -> float:
        """Core-seconds of one spectral evaluation in a run (as :attr:`step_seconds`)."""
        share = KERNEL_SHARE_OF_SPECTRAL
        return (1.0 - share + share * self.spectral_cost) / SPECTRAL_PER_CORE_S

    def seconds(self, workers: int) -> tuple[float, str]:
        """The wall time [s] of ``fuzzyride run`` on ``workers`` cores, and its basis in words.

        Rates measured on the presets (``docs/cost-estimate.md``): a time-domain evaluation costs
        ``time_steps`` / :data:`SIMULATED_STEPS_PER_CORE_S` core-seconds for the quarter car
        (the simulation, its envelope and the search's bookkeeping), the simulation's share
        (:data:`KERNEL_SHARE_OF_STEP`) scaled by the model's relative ``step_cost``
        (:class:`app.engine.models.VehicleModel`); a spectral one
        1 / :data:`SPECTRAL_PER_CORE_S`, scaled alike by ``spectral_cost``;
        the time-domain parts share ``min(workers, parts)`` cores, the spectral searches
        ``min(workers, 2)``, the limits' bisection after the parts runs on one; plus the start-up
        and the report.
        """
        td_cores = max(1, min(workers, self.time_domain_parallel))
        sp_cores = max(1, min(workers, SPECTRAL_PARTS))
        compute = 0.0
        for it in self.items:
            if it.spectral:
                t = it.evaluations * self.spectral_seconds
                compute += t if it.sequential else t / sp_cores
            else:
                t = it.evaluations * self.time_steps * self.step_seconds
                compute += t if it.sequential else t / td_cores
        report = REPORT_S + REPORT_S_PER_STEP * self.time_steps
        total = STARTUP_S + compute + report
        parts = []
        if self.time_domain_evaluations:
            rate = 1.0 / self.step_seconds / max(1, self.time_steps)
            parts.append(
                f"{self.time_domain_evaluations:,} simulations of {self.time_steps:,} steps at "
                f"~{float(f'{rate:.2g}'):,.0f}/s per core on {td_cores} core"
                + ("s" if td_cores > 1 else "")
            )
        if self.spectral_evaluations:
            srate = float(f"{1.0 / self.spectral_seconds:.2g}")
            parts.append(
                f"{self.spectral_evaluations:,} spectral evaluations at "
                f"~{srate:,.0f}/s per core on {sp_cores} core" + ("s" if sp_cores > 1 else "")
            )
        basis = "; ".join(parts) or "nothing to search"
        basis += f", plus ~{STARTUP_S:g} s start-up and ~{report:.1f} s for the report"
        return total, basis


SIMULATED_STEPS_PER_CORE_S: float = 6.0e7
"""Time-domain work of ``run``: simulated time steps per second per core, the search's bookkeeping,
the envelopes and the bound points included (the paper case: 51,699 simulations of 10,001 steps,
~8.6 core-seconds; the bare kernel is about 2.5 times faster)."""
KERNEL_SHARE_OF_STEP: float = 0.55
"""The simulation's share of a quarter-car time-domain evaluation in a run (the bare kernel's
1.1e8 steps/s per core against the run's 6e7): the part a model's ``step_cost`` scales."""
NONLINEAR_STEP_COST: float = 12.0
"""The quarter car's kernel cost with nonlinear elements engaged, relative to the linear kernel:
the paper-nonlinear preset against the paper preset in one session (7.1 times the run time per
simulation, 20.8 s for 26,488 simulations against 5.9 s for 53,092, at a load average of 2.9;
``1 - KERNEL_SHARE_OF_STEP + KERNEL_SHARE_OF_STEP·12`` = 7.1). The bare kernels differ by
about 6 on the class-E road of benchmarks/bench_nonlinear.py (exact steps per regime, ~5 % of
the intervals event steps); the rest is the elements' extra outputs and counts."""
RIDE_NONLINEAR_STEP_FACTOR: float = 150.0
"""A ride model's kernel cost with nonlinear elements, relative to its own linear kernel (RK4
substeps on 4 to 8 degrees of freedom against the exact linear step; a nonlinear damper takes
them at every sample): about 100 times for the full car on a road that engages the stops 5 % of
the time, 190 (full car) to 280 (half car) on the class-E road of
benchmarks/bench_ride_nonlinear.py that keeps them engaged a quarter of the time."""
NONLINEAR_WEIGHTED_STEP_COST: float = NONLINEAR_STEP_COST + 2.0
"""The same with the ISO 2631-1 weighted acceleration: the W_k filter of the simulated
acceleration samples (app.engine.nonlinear._weighted) costs about two linear quarter-car steps
(67e6 filtered samples/s against the linear kernel's 1.4e8 steps/s, one thread, 256 variants of
10,001 steps; the linear car's own weighted pass costs 4.5)."""
KERNEL_SHARE_OF_SPECTRAL: float = 0.65
"""The same for a spectral evaluation (the bare statistics' 6.1e4 per second against the run's
4e4)."""
SPECTRAL_PER_CORE_S: float = 4.0e4
"""Spectral evaluations per second per core, the searches' Python bookkeeping included (the
paper-spectral preset: 88,239 evaluations in ~1.1 s of its two search threads)."""
STARTUP_S: float = 1.5
"""Start-up of a run: the imports, the compiled simulator's load, the road synthesis."""
REPORT_S: float = 0.4
"""Writing ``report.html`` without time histories."""
REPORT_S_PER_STEP: float = 1.5 / 10_001
"""Writing ``report.html``: its per-step figures (about 1.5 s for the paper case's 10,001
steps)."""


def road_table_plan(spec: Spec) -> TablePlan | None:
    """The road resampling table an uncertain ``road.w`` / ``road.velocity`` needs, else None.

    Its :attr:`~app.engine.road_table.TablePlan.synthesis_work` is the one-off construction cost;
    each evaluation then costs ``nodes × time steps`` multiply-adds (see
    :mod:`app.engine.road_table`). A crisp shape (or a profile road) needs no table.
    """
    if not isinstance(spec.road, Iso8608RoadSpec):
        return None
    uncertain = spec.uncertain_parameters()
    if "road.w" not in uncertain and "road.velocity" not in uncertain:
        return None
    params = spec.parameters()
    return plan_iso8608_table(
        params["road.w"].support,
        params["road.velocity"].support,
        (spec.road.band[0], spec.road.band[1]),
        spec.road.harmonics,
        spec.simulation.dt,
        spec.road.duration,
    )


def free_dimensions(spec: Spec, exclude: str | None = None) -> list[int]:
    """Per α-level of the spec, the uncertain inputs whose cut is not a point (without
    ``exclude``, an input fixed at its peak)."""
    inputs = {k: v for k, v in spec.uncertain_parameters().items() if k != exclude}
    return [
        sum(1 for fz in inputs.values() if fz.cut(a)[0] < fz.cut(a)[1]) for a in spec.alpha_levels
    ]


def history_targets(spec: Spec, outputs: Sequence[str]) -> int:
    """The history targets of ``outputs``: one per (output, statistic that applies)
    (:meth:`app.contract.spec.Spec.history_targets`)."""
    return len(spec.history_targets(outputs))


class SearchRows:
    """The rows of propagations as the spec's optimizer runs them, expected and at most (for the
    estimate, and for the analysis's split of a job's evaluation budget between its parts)."""

    def __init__(self, spec: Spec) -> None:
        self.method = spec.optimizer.method
        self.options: dict[str, Any] = spec.optimizer.propagate_options()
        self.mc = spec.monte_carlo.samples

    def levels(
        self, dims: Sequence[int], targets: int, *, cross_checks: bool = False
    ) -> tuple[int, int]:
        """(expected, most) rows of one propagation of ``targets`` over levels with ``dims``
        free dimensions each."""
        if targets == 0:
            return 0, 0
        expected = most = 0
        for d in dims:
            for flag, acc in ((True, "e"), (False, "m")):
                n = level_rows(
                    self.method,
                    self.options,
                    d,
                    targets,
                    cross_checks=cross_checks,
                    monte_carlo_samples=self.mc,
                    expected=flag,
                )
                if acc == "e":
                    expected += n
                else:
                    most += n
        return expected, most

    def limit_levels(self, spec: Spec) -> tuple[int, int]:
        """(expected, most) extra levels of one limit's α* bisection."""
        return _halvings(spec) + _missing_ends(spec), limit_refinements(spec)


def limit_refinements(spec: Spec, tolerance: float = 1e-3) -> int:
    """An upper bound on the extra α-levels one limit's bisections compute: two suprema (Π and
    N), each halving a bracket between known levels (at most the widest gap between the spec's
    α-levels and the ends 0, 1) down to ``tolerance``, plus the ends 0 and 1 when not given."""
    return 2 * _halvings(spec, tolerance) + _missing_ends(spec)


def _halvings(spec: Spec, tolerance: float = 1e-3) -> int:
    levels = sorted({0.0, 1.0, *spec.alpha_levels})
    gap = max(b - a for a, b in itertools.pairwise(levels))
    return max(0, math.ceil(math.log2(gap / tolerance)))


def _missing_ends(spec: Spec) -> int:
    return sum(1 for a in (0.0, 1.0) if a not in spec.alpha_levels)


DESIGN_REFINEMENTS = 3
"""Extra α-levels a constraint's possibility is expected to cost when the design's α = 0 cut
crosses the limit: the boundary α found by interpolation between known levels (the halving
fallback is rare), to 1e-3 in α (``app.design.inner``; measured 2.6 on average over the design
benchmark's infeasible designs)."""
DESIGN_BOUNDARY_SHARE = 0.3
"""The share of a design search's designs whose α = 0 cut crosses a constraint's limit (those cost
the possibility's bisection): 0.125 for the paper-design preset (whose constraint does not bind
at the optimum), more when the search presses against a binding constraint."""


def design_inner_evaluations(spec: Spec) -> tuple[int, int, bool]:
    """(expected, most, spectral) evaluations of one design's inner analysis
    (:mod:`app.design.inner`): the objectives' cuts and the constraints' α = 0 cuts in one
    propagation per distinct α; for a design whose cut crosses a constraint's limit
    (:data:`DESIGN_BOUNDARY_SHARE` of them) the α = 1 cut and :data:`DESIGN_REFINEMENTS` more
    levels. ``spectral``: whether the objectives are spectral statistics."""
    design = spec.design
    if design is None:
        return 0, 0, False
    rows = SearchRows(spec)
    modes = list(spec.analysis.modes)
    inputs = spec.uncertain_parameters()
    d_at = {
        float(a): sum(1 for fz in inputs.values() if fz.cut(a)[0] < fz.cut(a)[1])
        for a in {0.0, 1.0, *(o.alpha for o in design.objectives)}
    }
    firsts: dict[float, int] = {}
    for o in design.objectives:
        firsts[float(o.alpha)] = firsts.get(float(o.alpha), 0) + 1
    if design.constraints:
        firsts[0.0] = firsts.get(0.0, 0) + len(design.constraints)
    expected = most = 0
    for a, targets in firsts.items():
        e, m = rows.levels([d_at[a]], targets)
        expected, most = expected + e, most + m
    one_e, one_m = rows.levels([d_at[0.0]], 1)
    top_e, top_m = rows.levels([d_at[1.0]], 1)
    per_constraint_e = DESIGN_BOUNDARY_SHARE * (top_e + DESIGN_REFINEMENTS * one_e)
    per_constraint_m = top_m + 10 * one_m
    expected += round(len(design.constraints) * per_constraint_e)
    most += len(design.constraints) * per_constraint_m
    spectral = all(o.resolved_domain(modes) == "spectral" for o in design.objectives)
    return int(expected), int(most), spectral


def estimate_cost(spec: Spec) -> Cost:
    """The expected evaluations of a job, part by part (module docstring); see :class:`Cost`."""
    rows = SearchRows(spec)
    dims = free_dimensions(spec)
    wide = [d for d in dims if d > 0]
    points = len(dims) - len(wide)
    items: list[CostItem] = []
    td_parts = 0
    modes = spec.analysis.modes

    def add(
        what: str, path: str, pair: tuple[int, int], spectral: bool = False, seq: bool = False
    ) -> None:
        e, m = pair
        if e or m:
            items.append(CostItem(what, path, int(e), spectral, int(m), seq))

    if spec.analysis.time_domain:
        if "history" in modes:
            groups = min(spec.analysis.history_parts, len(spec.outputs))
            td_parts += groups
            e = m = 0
            for g in range(groups):
                t = history_targets(spec, spec.outputs[g::groups])
                ge, gm = rows.levels(dims, t)
                e, m = e + ge, m + gm
            add("history bound searches", "optimizer", (e, m))
        td_parts += len(dims)
        n_vertices = sum(2 ** min(d, 62) for d in wide)
        add("vertex cross-checks", "alpha_levels", (n_vertices, n_vertices))
        mc = spec.monte_carlo.samples * len(wide)
        add("Monte Carlo cross-checks", "monte_carlo.samples", (mc, mc))
        if "envelope" in modes:
            pool = 2 * spec.analysis.envelope_pool * len(wide)
            add("envelope pools", "analysis.envelope_pool", (pool, pool))
        add("point levels", "alpha_levels", (points, points))  # the level part's one row
        if spec.realizations > 1 and "history" in modes:
            # every row of the realizations' shared searches is simulated on each road
            n = spec.realizations
            e, m = rows.levels(dims, len(spec.realization_targets()))
            add("road realizations", "road.realizations", (e * n, m * n))
        if spec.analysis.influence and "history" in modes and wide:
            e = m = 0
            inputs = spec.uncertain_parameters()
            t = history_targets(spec, spec.outputs)
            for name in inputs:
                fixed = [
                    d for d, full in zip(free_dimensions(spec, name), dims, strict=True) if full
                ]
                ie, im = rows.levels(fixed, t)
                e, m = e + ie, m + im
            td_parts += len(inputs)
            add("influence of each input", "analysis.influence", (e, m))
    spectral_targets = sum(len(v) for v in spec.spectral_targets().values())
    if spectral_targets:
        e, m = rows.levels(wide, spectral_targets)
        shared = sum(2 ** min(d, 62) + spec.monte_carlo.samples for d in wide) + points
        add("spectral bound searches", "optimizer", (e + shared, m + shared), True)
        pool = 2 * spec.analysis.envelope_pool * len(wide)
        add("FRF/PSD envelope pools", "analysis.envelope_pool", (pool, pool), True)
        if spec.analysis.influence and wide:
            e = m = 0
            for name in spec.uncertain_parameters():
                free = zip(free_dimensions(spec, name), dims, strict=True)
                ie, im = rows.levels([d for d, full in free if full], spectral_targets)
                e, m = e + ie, m + im
            add("spectral influence of each input", "analysis.influence", (e, m), True)
    if spec.limits and spec.uncertain_parameters():
        d0 = max([*dims, 0])
        one = rows.levels([d0], 1)
        expected_levels, most_levels = rows.limit_levels(spec)
        for i, lim in enumerate(spec.limits):
            spectral = lim.resolved_domain(list(modes)) == "spectral"
            add(
                f"limit {lim.name!r}: α* bisection",
                f"limits[{i}]",
                (expected_levels * one[0], most_levels * one[1]),
                spectral,
                seq=True,
            )
            if lim.spectral_peak:  # the probability and expected peak at every α, checked
                e, m = rows.levels(dims, 2, cross_checks=True)
                add(f"limit {lim.name!r}: probability of exceeding", f"limits[{i}]", (e, m), True)
            if lim.spectral_peak and lim.max_probability is not None:
                add(
                    f"limit {lim.name!r}: bisection of the possibility above max_probability",
                    f"limits[{i}].max_probability",
                    (expected_levels * one[0], most_levels * one[1]),
                    True,
                    seq=True,
                )
    if spec.design is not None:
        de, dm, spectral = design_inner_evaluations(spec)
        n = spec.design.budget.designs
        add(f"{n} designs' inner analyses", "design.budget.designs", (n * de, n * dm), spectral)
    items.sort(key=lambda it: -it.evaluations)
    total = sum(it.evaluations for it in items)
    model = spec.vehicle_model()
    weighted = "history" in modes and any(
        t.endswith((".weighted_rms", ".vibration_total")) for t in spec.history_targets()
    )
    spectral_total = sum(it.evaluations for it in items if it.spectral)
    return Cost(
        evaluations=int(total),
        time_steps=spec.time_steps if spec.analysis.time_domain else 0,
        spectral_evaluations=int(spectral_total),
        ceiling=int(sum(max(it.ceiling, it.evaluations) for it in items)),
        items=tuple(items),
        time_domain_parallel=max(1, td_parts),
        step_cost=(
            (
                (NONLINEAR_WEIGHTED_STEP_COST if weighted else NONLINEAR_STEP_COST)
                if spec.model.type == "quarter_car"
                else RIDE_NONLINEAR_STEP_FACTOR * model.step_cost
            )
            if getattr(spec.model, "nonlinear_elements", ())
            else model.weighted_step_cost
            if weighted
            else model.step_cost
        ),
        spectral_cost=model.spectral_cost,
    )
