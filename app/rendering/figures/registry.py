"""The registry of figure kinds: name → title, builder and when it applies; lookup and building.

A figure family is one module with its builders plus one entry per kind in :data:`_FAMILIES`.
Kinds are in report order. A per-output kind ``k`` is built as ``k-<output>`` (title with
``{output}`` filled in), grouped by output at the place of the first per-output kind; the others
by name.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

from app.contract.catalog import SPECTRAL_STATISTICS
from app.contract.catalog import statistic as _statistic
from app.contract.results import AnalysisResult
from app.rendering.figures._figure import Figure
from app.rendering.figures.bounds import (
    fig_bound_inputs,
    fig_bound_inputs_rms,
    fig_output,
    fig_rms,
)
from app.rendering.figures.convergence import fig_convergence
from app.rendering.figures.design import fig_design, fig_design_pareto
from app.rendering.figures.elements import fig_elements, has_elements
from app.rendering.figures.envelopes import (
    fig_envelope,
    fig_envelope_input_shares,
    fig_envelope_runs,
    runs_level,
    share_levels,
)
from app.rendering.figures.inputs import fig_inputs
from app.rendering.figures.limits import fig_influence, fig_limits
from app.rendering.figures.pbox import fig_pbox
from app.rendering.figures.realizations_pbox import fig_realizations_pbox, pbox_limits
from app.rendering.figures.road import fig_road
from app.rendering.figures.spectral import fig_frf, fig_psd, spectral_statistic_builder
from app.rendering.figures.style import capitalized, output_label
from app.rendering.figures.worst_histories import fig_worst_histories, has_worst_histories

__all__ = [
    "FIGURES",
    "Builder",
    "FigureKind",
    "build_all",
    "build_figure",
    "figure_doc",
    "figure_json",
    "figure_names",
    "figure_title",
]

Builder = Callable[[AnalysisResult, "str | None"], Figure]


class FigureKind(NamedTuple):
    """A registry entry. Per-output kinds have ``{output}`` in their title."""

    title: str
    builder: Builder


class _Family(NamedTuple):
    title: str
    builder: Builder
    applies: Callable[[AnalysisResult, str | None], bool]
    """whether the kind applies to the result (for a per-output kind: to that output)"""
    per_output: bool


Applies = Callable[[AnalysisResult, "str | None"], bool]


def _kind(title: str, builder: Builder, applies: Applies) -> _Family:
    """A registry entry: per output exactly when ``title`` has ``{output}`` in it."""
    return _Family(title, builder, applies, per_output="{output}" in title)


def _result_has(section: str) -> Applies:
    """Applies where the result's ``section`` (a field of :class:`AnalysisResult`) is not empty."""
    return lambda r, _: bool(getattr(r, section))


def _output_has(section: str, *, and_inputs: bool = False) -> Applies:
    """Applies to the outputs whose ``section`` (a field of :class:`OutputResult`) is not empty
    (with ``and_inputs``: and the result has uncertain inputs)."""
    return lambda r, o: (
        bool(getattr(r.outputs[o or ""], section)) and (not and_inputs or bool(r.inputs))
    )


def _output_has_envelope(section: str) -> Applies:
    """Applies to the outputs whose spectral envelope ``section`` (``frf``, ``psd``) is set."""
    return lambda r, o: getattr(r.outputs[o or ""], section) is not None


def _output_has_spectral(statistic: str) -> Applies:
    def applies(result: AnalysisResult, output: str | None) -> bool:
        return any(b.statistic == statistic for b in result.outputs[output or ""].spectral)

    return applies


def _history_statistic_figure(statistic: str) -> Builder:
    """The α-cut figure of a history statistic of an output (its bounds per α)."""

    def build(result: AnalysisResult, output: str | None) -> Figure:
        from app.rendering.figures.bounds import fig_bounds_of
        from app.rendering.figures.series import bound_series

        assert output is not None
        return fig_bounds_of(result, bound_series(result, output, statistic))

    return build


def _two_objective_design(r: AnalysisResult, _: str | None) -> bool:
    return r.design is not None and len(r.design.objective_specs) == 2


_FAMILIES: dict[str, _Family] = {
    "inputs": _kind(
        "Uncertain inputs: membership functions and α-cuts", fig_inputs, _result_has("inputs")
    ),
    "road": _kind("Road profile and its PSD", fig_road, lambda r, _: bool(r.road.height)),
    "elements": _kind("The nonlinear elements' force laws", fig_elements, has_elements),
    "limits": _kind("Design limits: possibility of exceedance", fig_limits, _result_has("limits")),
    "pbox": _kind(
        "Design limits: probability of exceeding (p-boxes)",
        fig_pbox,
        lambda r, _: any(lim.distribution for lim in r.limits),
    ),
    "realizations-pbox": _kind(
        "Road realizations: probability of exceeding each limit (p-box)",
        fig_realizations_pbox,
        lambda r, _: bool(pbox_limits(r)),
    ),
    "design": _kind(
        "Robust design: the objective over the design space", fig_design, _result_has("design")
    ),
    "design-pareto": _kind(
        "Robust design: Pareto front of the worst cases", fig_design_pareto, _two_objective_design
    ),
    "output": _kind("{output}: fuzzy extreme values (α-cuts)", fig_output, _output_has("history")),
    "rms": _kind("{output}: fuzzy RMS (α-cuts)", fig_rms, _output_has("rms")),
    "bound-inputs": _kind(
        "{output}: input values at the bounds",
        fig_bound_inputs,
        _output_has("history", and_inputs=True),
    ),
    "bound-inputs-rms": _kind(
        "{output}: input values at the RMS bounds",
        fig_bound_inputs_rms,
        _output_has("rms", and_inputs=True),
    ),
    "influence": _kind(
        "{output}: influence of the inputs (width shares)", fig_influence, _output_has("influence")
    ),
    "envelope": _kind("{output}: envelopes over time", fig_envelope, _output_has("envelope")),
    "envelope-inputs": _kind(
        "{output}: where the inputs attaining the envelope sit in their cuts",
        fig_envelope_input_shares,
        lambda r, o: bool(share_levels(r, o or "")),
    ),
    "envelope-runs": _kind(
        "{output}: longest stretches with an input at one end of its cut",
        fig_envelope_runs,
        lambda r, o: runs_level(r, o or "") is not None,
    ),
    "worst-histories": _kind(
        "{output}: worst-case histories and the time the elements act",
        fig_worst_histories,
        has_worst_histories,
    ),
    "weighted-rms": _kind(
        "{output}: fuzzy ISO 2631-1 weighted RMS over time (α-cuts)",
        _history_statistic_figure("weighted_rms"),
        _output_has("weighted_rms"),
    ),
    "vibration-total": _kind(
        "{output}: fuzzy ISO 2631-1 point vibration total value over time (α-cuts)",
        _history_statistic_figure("vibration_total"),
        _output_has("vibration_total"),
    ),
    **{
        f"spectral-{s}": _kind(
            "{output}: fuzzy " + _statistic(s, "spectral").label + " (α-cuts)",
            spectral_statistic_builder(s),
            _output_has_spectral(s),
        )
        for s in SPECTRAL_STATISTICS
    },
    "frf": _kind("{output}: FRF envelopes |H(f)|", fig_frf, _output_has_envelope("frf")),
    "psd": _kind("{output}: response PSD envelopes S(f)", fig_psd, _output_has_envelope("psd")),
    "convergence": _kind("Bound search convergence", fig_convergence, _result_has("convergence")),
}


FIGURES: dict[str, FigureKind] = {k: FigureKind(f.title, f.builder) for k, f in _FAMILIES.items()}
"""Figure kinds in report order: name → (title, builder(result, output)). A per-output kind
``k`` is built as ``k-<output>`` (title with ``{output}`` filled in); the others by name."""


def _index(result: AnalysisResult) -> dict[str, tuple[str, str | None]]:
    """Figure name → (kind, output), in report order: the per-output kinds grouped by output."""
    out: dict[str, tuple[str, str | None]] = {}
    per_output_done = False
    for kind, family in _FAMILIES.items():
        if not family.per_output:
            if family.applies(result, None):
                out[kind] = (kind, None)
        elif not per_output_done:
            per_output_done = True
            for o in result.outputs:
                for k, f in _FAMILIES.items():
                    if f.per_output and f.applies(result, o):
                        out[f"{k}-{o}"] = (k, o)
    return out


def figure_names(result: AnalysisResult) -> list[str]:
    """Names of the figures that apply to ``result`` (e.g. no envelope if it did not run)."""
    return list(_index(result))


def _resolve(result: AnalysisResult, name: str) -> tuple[str, str | None]:
    index = _index(result)
    if name not in index:
        raise KeyError(
            f"unknown figure {name!r} for this result; available: {', '.join(index) or 'none'}"
        )
    return index[name]


def figure_title(result: AnalysisResult, name: str) -> str:
    """The registry title of a figure (KeyError for an unknown name)."""
    kind, output = _resolve(result, name)
    title = FIGURES[kind].title
    if output is None:
        return title
    return title.format(output=capitalized(output_label(output)))


def build_figure(result: AnalysisResult, name: str) -> Figure:
    """The figure ``name`` of ``result``; KeyError if it is unknown or does not apply."""
    kind, output = _resolve(result, name)
    return FIGURES[kind].builder(result, output)


def figure_json(result: AnalysisResult, name: str) -> dict[str, Any]:
    """The figure as a JSON-ready dict ``{"data": [...], "layout": {...}}``: builtin types only."""
    return figure_doc(build_figure(result, name))


def figure_doc(fig: Figure) -> dict[str, Any]:
    """A built figure as :func:`figure_json` gives it (the figure is not changed): builtin types
    only, every array a plain list (non-finite → None), no typed-array (``bdata``) encoding, so
    that any plotly.js reads it."""
    return fig.to_plain_json()


def build_all(result: AnalysisResult) -> dict[str, Figure]:
    """Every figure that applies, by name, in report order."""
    return {name: FIGURES[k].builder(result, o) for name, (k, o) in _index(result).items()}
