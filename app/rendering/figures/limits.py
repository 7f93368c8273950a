"""Design limits (``limits``: the possibility of exceedance per limit) and the inputs' influence
(``influence-<out>``: a tornado chart of the width shares)."""

from __future__ import annotations

from app.contract import catalog
from app.contract.results import AnalysisResult, LimitResult
from app.rendering.figures._figure import Figure, bar, scatter
from app.rendering.figures.style import (
    add_caption,
    finish_figure,
    input_label,
    new_figure,
    output_label,
    pretty_unit,
)

__all__ = ["fig_influence", "fig_limits", "scenario_text"]

#: The membership function's branches as drawn: the cut bound, the legend name, the colour.
_BRANCHES = (("upper", "Π(Y ≥ y)", "#762a83"), ("lower", "Π(Y ≤ y)", "#2166ac"))


def scenario_text(lim: LimitResult, inputs: list[str]) -> str:
    """``m1 = 284 kg, k2 = 1.63e+05 N/m`` for the uncertain inputs of the scenario."""
    if not lim.scenario:
        return "never exceeded"
    parts = []
    for name in inputs:
        if name in lim.scenario:
            sym = name.split(".", 1)[1]
            unit = pretty_unit(catalog.PARAMETER_UNITS.get(name, "-"))
            value = f"{lim.scenario[name]:.4g}"
            parts.append(f"{sym} = {value}" if unit == "-" else f"{sym} = {value} {unit}")
    return ", ".join(parts)


def fig_limits(result: AnalysisResult, _: str | None = None) -> Figure:
    """Per limit, the statistic's membership function read as Π(Y ≥ y) (its upper branch) and
    Π(Y ≤ y) (its lower branch), the limit as a vertical line, α* and the scenario."""
    lims = result.limits
    fig = new_figure(
        len(lims), [f"{lim.name}: {lim.statistic} of {output_label(lim.output)}" for lim in lims]
    )
    for k, lim in enumerate(lims, start=1):
        pairs = sorted(zip(lim.cut_alphas, lim.cuts, strict=True), key=lambda p: p[0])
        alphas = [a for a, _ in pairs]
        row = {"row": k, "col": 1} if len(lims) > 1 else {}
        for branch, name, color in _BRANCHES:
            fig.add_trace(
                scatter(
                    x=[getattr(c, branch) for _, c in pairs],
                    y=alphas,
                    mode="lines+markers",
                    name=name,
                    line={"color": color},
                    showlegend=k == 1,
                ),
                **row,
            )
        for value in (lim.lower, lim.upper):
            if value is not None:
                fig.add_vline(x=value, line={"color": "#e41a1c", "dash": "dash"}, **row)
        if lim.alpha_star is not None:
            fig.add_hline(y=lim.alpha_star, line={"color": "#999", "dash": "dot"}, **row)
        text = (
            f"Π = {lim.possibility:.3f}, N = {lim.necessity:.3f}; "
            f"scenario: {scenario_text(lim, list(result.inputs))}"
        )
        add_caption(fig, text, k)
        unit = pretty_unit(lim.unit)
        fig.update_xaxes(title_text=f"{lim.statistic} [{unit}]", **row)
        fig.update_yaxes(title_text="α (possibility)", range=[0, 1.05], **row)
    return finish_figure(fig, "Possibility of exceeding the design limits", rows=len(lims))


def fig_influence(result: AnalysisResult, output: str | None) -> Figure:
    """A tornado chart: each input's share of the interval width, per statistic, at the lowest
    α (the widest cut), largest first."""
    assert output is not None
    entries = result.outputs[output].influence
    fig = Figure()
    stats = sorted({e.statistic for e in entries})
    for stat in stats:
        rows = [e for e in entries if e.statistic == stat]
        e = min(rows, key=lambda r: r.alpha)
        order = sorted(e.shares, key=lambda p: e.shares[p])
        fig.add_trace(
            bar(
                x=[e.shares[p] for p in order],
                y=[input_label(p) for p in order],
                orientation="h",
                name=f"{stat} (α = {e.alpha:g})",
            )
        )
    fig.update_layout(barmode="group")
    fig.update_xaxes(title_text="share of the interval width", range=[0, 1])
    return finish_figure(fig, f"Influence of the inputs on the {output_label(output)}")
