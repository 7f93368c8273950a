"""The merge: the parts' results joined into the result document.

A bound that a cross-check hull or an envelope point beats is a proven miss and takes the better
value (flagged); intervals are re-nested across α (both with the engine's
:mod:`app.engine.propagate.checks`); envelopes are min/max-merged over all parts and nested across
α (a narrower box's points lie in every wider box). Then ``max over t of upper(t)`` equals the
history upper bound and likewise the lower, which is checked and reported.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from app import __version__
from app.analysis.context import PartContext
from app.analysis.envelopes import LevelEnvelope
from app.analysis.part_results import (
    BoundDoc,
    HistoryPartResult,
    HullDoc,
    InfluencePartResult,
    LevelPartResult,
    SpectralPartResult,
    TraceDoc,
    as_part_result,
)
from app.analysis.spectral_merge import merge_spectral, spectral_evaluations
from app.analysis.summaries import input_summaries, road_summary, stationary_road_summary
from app.analysis.worst_histories import add_worst_histories
from app.contract.catalog import OUTPUT_UNITS
from app.contract.plausibility import with_run_warnings
from app.contract.results import (
    HISTORY_FIELDS,
    AnalysisResult,
    Bound,
    BoundPointTable,
    ConvergenceTrace,
    EnvelopeLevel,
    Hull,
    InfluenceEntry,
    OutputResult,
    PackedArray,
    runs_of,
)
from app.contract.spec import Spec
from app.engine.fuzzy import FuzzyNumber
from app.engine.possibility import driving_ends, influence_shares
from app.engine.propagate import apply_cross_check, renest

__all__ = ["merge_parts"]


def merge_parts(
    spec: Spec,
    part_results: Sequence[
        HistoryPartResult
        | LevelPartResult
        | InfluencePartResult
        | SpectralPartResult
        | Mapping[str, Any]
    ],
    *,
    elapsed_s: float,
) -> AnalysisResult:
    """Join the parts' results (in :func:`~app.analysis.plan_parts` order) into the result
    document. A mapping is validated as a part result first."""
    ctx = PartContext.build(spec)
    problem = ctx.problem
    outputs: list[str] = list(spec.outputs)
    alphas = sorted(spec.alpha_levels)
    warnings: list[str] = []
    evaluations = 0
    clamp_count = 0
    out_results: dict[str, OutputResult] = {
        name: OutputResult(unit=OUTPUT_UNITS[name]) for name in outputs
    }
    bounds: dict[str, list[Bound]] = {}
    traces: list[ConvergenceTrace] = []
    full: dict[float, LevelEnvelope] = {}
    half: dict[float, LevelEnvelope] = {}
    hulls: dict[float, dict[str, HullDoc]] = {}
    fixed_bounds: dict[str, dict[str, dict[str, list[BoundDoc]]]] = {"history": {}, "spectral": {}}
    spectral_docs: list[SpectralPartResult] = []
    for doc in map(as_part_result, part_results):
        if isinstance(doc, InfluencePartResult):
            evaluations += doc.propagation.evaluations
            fixed_bounds[doc.domain][doc.fixed] = doc.propagation.bounds
        elif isinstance(doc, SpectralPartResult):
            spectral_docs.append(doc)
            clamp_count += doc.propagation.clamp_count
        elif isinstance(doc, HistoryPartResult):
            prop = doc.propagation
            evaluations += prop.evaluations
            clamp_count += prop.clamp_count
            for target, docs in prop.bounds.items():
                bounds[target] = [row.bound() for row in docs]
            for tr in prop.traces:
                traces.append(_trace(tr))
            live: dict[float, LevelEnvelope] = (
                doc.live_envelopes
                if doc.live_envelopes is not None
                else {k: LevelEnvelope.from_doc(v) for k, v in doc.envelopes.items()}
            )
            for key, env in live.items():
                for store in (full, half):
                    if key in store:
                        store[key].merge(env)
                    else:
                        store[key] = env.copy()
        else:
            key = doc.alpha
            evaluations += doc.evaluations
            hulls[key] = {"vertex": doc.vertex, "monte_carlo": doc.monte_carlo}
            pairs: tuple[tuple[dict[float, LevelEnvelope], LevelEnvelope], ...] = ()
            if doc.live_full is not None and doc.live_half is not None:
                pairs = ((full, doc.live_full), (half, doc.live_half))
            elif doc.full is not None and doc.half is not None:
                pairs = (
                    (full, LevelEnvelope.from_doc(doc.full)),
                    (half, LevelEnvelope.from_doc(doc.half)),
                )
            for store, env in pairs:
                if key in store:
                    store[key].merge(env)
                else:
                    store[key] = env
    envelope_levels: dict[float, tuple[LevelEnvelope, LevelEnvelope]] = {}
    if "envelope" in spec.analysis.modes:
        inner_full: LevelEnvelope | None = None
        inner_half: LevelEnvelope | None = None
        for a in sorted(alphas, reverse=True):
            f, h = full[a], half[a]
            if inner_full is not None and inner_half is not None:
                f.merge(inner_full)
                h.merge(inner_half)
            inner_full, inner_half = f, h
            envelope_levels[a] = (f, h)
    # Bounds that a cross-check hull or an envelope point beats are proven misses; re-nest after.
    for target, rows in bounds.items():
        name, _, stat = target.partition(".")
        i = list(outputs).index(name)
        for b in rows:
            for check, hd in hulls.get(b.alpha, {}).items():
                if target not in hd.lower:
                    continue
                b.cross_checks[check] = Hull(lower=hd.lower[target], upper=hd.upper[target])
                apply_cross_check(
                    b,
                    check,
                    hd.lower[target],
                    _point(ctx.names, hd.argmin[target]),
                    hd.upper[target],
                    _point(ctx.names, hd.argmax[target]),
                )
            if stat or b.alpha not in envelope_levels:
                continue
            f, _ = envelope_levels[b.alpha]
            t_lo, t_hi = int(np.argmin(f.lower[i])), int(np.argmax(f.upper[i]))
            apply_cross_check(
                b,
                "envelope_pool",
                float(f.lower[i, t_lo]),
                _point(ctx.names, f.points("lower", i)[t_lo]),
                float(f.upper[i, t_hi]),
                _point(ctx.names, f.points("upper", i)[t_hi]),
            )
        clamp_count += renest(rows)
    for name in outputs:
        out_results[name].history = (
            bounds.get(name, []) if "extremes" in spec.analysis.statistics else []
        )
        out_results[name].rms = bounds.get(f"{name}.rms", [])
        out_results[name].weighted_rms = bounds.get(f"{name}.weighted_rms", [])
        out_results[name].vibration_total = bounds.get(f"{name}.vibration_total", [])
        out_results[name].airborne_fraction = bounds.get(f"{name}.airborne_fraction", [])
    add_worst_histories(ctx, out_results)  # the nonlinear quarter car's only
    if spectral_docs:
        evaluations += spectral_evaluations(spec, spectral_docs)
        clamp_count += merge_spectral(spec, spectral_docs, out_results)
    if fixed_bounds["history"] or fixed_bounds["spectral"]:
        for name in outputs:
            out_results[name].influence = _influence(
                name, out_results[name], fixed_bounds, ctx.inputs
            )
    for i, name in enumerate(outputs):
        levels: list[EnvelopeLevel] = []
        for a in alphas:
            if a not in envelope_levels:
                continue
            f, h = envelope_levels[a]
            levels.append(_envelope_level(ctx.names, i, a, f, h, out_results[name].history))
        out_results[name].envelope = levels
    proven = sum(
        1
        for o in out_results.values()
        for b in o.every_bound()
        for v in b.proven_miss.values()
        if v is not None
    )
    if proven:
        warnings.append(
            f"{proven} bound(s) were beaten by a cross-check or an envelope point (proven misses); "
            "the better value was taken. More search effort (points, iterations) or the hybrid "
            "method would tighten the search."
        )
    truncated = sorted(
        {
            f"{name} α {b.alpha:g}"
            for name, o in out_results.items()
            for b in o.every_bound()
            if b.truncated
        }
    )
    if truncated:
        warnings.append(
            f"the job reached its evaluation budget (max_evaluations) before its searches ended: "
            f"{len(truncated)} bound(s) ({', '.join(truncated[:6])}"
            + (", …" if len(truncated) > 6 else "")
            + ") are the best found by then and may be narrower than the true interval (marked "
            "truncated); raise the budget (FUZZYRIDE_LIMITS, --max-evaluations) or reduce the "
            "searches to bound them fully"
        )
    for o, res in out_results.items():
        for lvl in res.envelope:
            if lvl.history_consistency and lvl.history_consistency.get("mismatch", 0.0) > 1e-9:
                warnings.append(
                    f"{o}: envelope and history bounds disagree at alpha {lvl.alpha:g} by "
                    f"{lvl.history_consistency['mismatch']:.3g} (relative)"
                )
    peak = spec.peak_values()
    timed = spec.analysis.time_domain
    loads = {c: float(v[0]) for c, v in ctx.model.static_loads(peak).items()}
    result = AnalysisResult(
        fuzzyride_version=__version__,
        spec=spec.model_dump(mode="json"),
        static_wheel_load=next(iter(loads.values())),
        static_loads=loads if ctx.model.ride is not None else {},
        time=problem.time.tolist() if timed else [],
        inputs=input_summaries(ctx.inputs, alphas),
        road=road_summary(spec, problem, peak) if timed else stationary_road_summary(spec, peak),
        outputs=out_results,
        convergence=traces,
        evaluations=evaluations,
        elapsed_s=float(elapsed_s),
        clamp_count=clamp_count,
        proven_misses=proven,
        method=spec.optimizer.method,
        modes=list(spec.analysis.modes),
        statistics=list(spec.analysis.statistics),
        monte_carlo_samples=spec.monte_carlo.samples,
        warnings=warnings,
    )
    return with_run_warnings(result)  # plausibility of the spec, the tire's lift-off


def _influence(
    name: str,
    res: OutputResult,
    fixed_by_domain: Mapping[str, Mapping[str, Mapping[str, Sequence[BoundDoc]]]],
    inputs: Mapping[str, FuzzyNumber],
) -> list[InfluenceEntry]:
    """The inputs' width shares of each bound of ``name`` per α (the history ones: extremes,
    RMS, weighted RMS, vibration total; the spectral statistics), from the influence parts'
    bounds with one input fixed at its peak (``influence_shares``), and the cut end of every
    input at each bound (``driving_ends``)."""
    entries: list[InfluenceEntry] = []
    stats: list[tuple[str, str, Sequence[Bound], str]] = [
        ("history", st, res.history_bounds(st), name if st == "extremes" else f"{name}.{st}")
        for st in HISTORY_FIELDS
    ]
    for st in dict.fromkeys(b.statistic for b in res.spectral):
        of_st: list[Bound] = [b for b in res.spectral if b.statistic == st]
        stats.append(("spectral", st, of_st, f"{name}.{st}"))
    for domain, stat, rows, target in stats:
        fixed_bounds = fixed_by_domain.get(domain, {})
        if not fixed_bounds:
            continue
        for b in rows:
            fixed: dict[str, tuple[float, float]] = {}
            for p, docs in fixed_bounds.items():
                match = [r for r in docs.get(target, []) if r.alpha == b.alpha]
                if match:
                    fixed[p] = (match[0].lower, match[0].upper)
            if len(fixed) != len(fixed_bounds) or not fixed:
                continue
            box = {p: fz.cut(b.alpha) for p, fz in inputs.items()}
            drivers = {
                side: driving_ends(point, box)
                for side, point in (("lower", b.argmin), ("upper", b.argmax))
                if all(p in point for p in box)
            }
            entries.append(
                InfluenceEntry(
                    statistic=stat,
                    domain=domain,
                    alpha=b.alpha,
                    width=b.upper - b.lower,
                    shares=influence_shares((b.lower, b.upper), fixed),
                    widths={p: hi - lo for p, (lo, hi) in fixed.items()},
                    drivers=drivers,
                )
            )
    return entries


def _point(names: Sequence[str], values: NDArray[np.float64] | Sequence[float]) -> dict[str, float]:
    return {n: float(v) for n, v in zip(names, values, strict=True)}


def _trace(tr: TraceDoc) -> ConvergenceTrace:
    name, _, stat = tr.output.partition(".")
    return ConvergenceTrace(
        output=name,
        statistic=stat or "extremes",
        side=tr.side,
        alpha=tr.alpha,
        best=list(tr.best),
        evaluations=list(tr.evaluations),
    )


def _distinct_points(env: LevelEnvelope, i: int) -> tuple[NDArray[np.float64], NDArray[np.intp]]:
    """``np.unique(pts, axis=0, return_inverse=True)`` of the points attaining output ``i``'s
    lower then upper envelope (``2N`` rows), found through their row indices: the distinct
    indices first (an integer sort), then the distinct rows among those few. The same table and
    inverse as the unique of the ``2N`` rows (it depends only on the rows' values), without its
    sort of ``2N`` structured rows, which took ~0.05 s per output and level."""
    idx = np.concatenate([env.lower_idx[i], env.upper_idx[i]])
    rows, inv_idx = np.unique(idx, return_inverse=True)
    uniq, inv_rows = np.unique(env.table()[rows], axis=0, return_inverse=True)
    return uniq, np.asarray(inv_rows.reshape(-1)[inv_idx.reshape(-1)], dtype=np.intp)


def _envelope_level(
    names: Sequence[str],
    i: int,
    alpha: float,
    full: LevelEnvelope,
    half: LevelEnvelope,
    history: Sequence[Bound],
) -> EnvelopeLevel:
    lower, upper = full.lower[i], full.upper[i]
    span = float(np.max(upper) - np.min(lower))
    change = float(
        max(
            np.max(np.abs(full.lower[i] - half.lower[i])),
            np.max(np.abs(full.upper[i] - half.upper[i])),
        )
    )
    uniq, inverse = _distinct_points(full, i)
    n = lower.size
    consistency = None
    hist = [b for b in history if b.alpha == alpha]
    if hist:
        b = hist[0]
        scale = max(abs(b.upper), abs(b.lower), 1e-300)
        mismatch = max(abs(float(np.max(upper)) - b.upper), abs(float(np.min(lower)) - b.lower))
        consistency = {
            "envelope_max": float(np.max(upper)),
            "history_upper": b.upper,
            "envelope_min": float(np.min(lower)),
            "history_lower": b.lower,
            "mismatch": mismatch / scale,
        }
    return EnvelopeLevel(
        alpha=alpha,
        lower=PackedArray.of(np.asarray(lower, dtype=np.float64)),
        upper=PackedArray.of(np.asarray(upper, dtype=np.float64)),
        pool_size=full.count,
        doubling_change=change / span if span > 0 else 0.0,
        bound_points=BoundPointTable(
            names=list(names),
            values=PackedArray.of(
                np.asarray(uniq, dtype=np.float64).reshape(len(uniq), len(names))
            ),
        ),
        argmin_point=runs_of(inverse[:n]),
        argmax_point=runs_of(inverse[n:]),
        history_consistency=consistency,
    )
