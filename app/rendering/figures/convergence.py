"""The ``convergence`` figure: best-so-far of every bound search against model evaluations."""

from __future__ import annotations

from app.contract.results import AnalysisResult
from app.rendering.figures._figure import Figure, scatter
from app.rendering.figures.style import (
    COLORS,
    alpha_text,
    finish_figure,
    json_list,
    mix_colors,
    new_figure,
    output_label,
    pretty_unit,
)


def fig_convergence(result: AnalysisResult, _output: str | None) -> Figure:
    outs = [o for o in result.outputs if any(c.output == o for c in result.convergence)]
    outs += sorted({c.output for c in result.convergence} - set(outs))
    fig = new_figure(len(outs), [output_label(o) for o in outs])
    seen: set[str] = set()
    light = {"lower": "#92c5de", "upper": "#c2a5cf"}
    for c in sorted(
        result.convergence, key=lambda c: (outs.index(c.output), c.statistic, c.side, c.alpha)
    ):
        r = outs.index(c.output) + 1
        n = min(len(c.best), len(c.evaluations))
        group = f"{c.side}-{c.statistic}-{alpha_text(c.alpha)}"
        unit = result.outputs[c.output].unit if c.output in result.outputs else ""
        stat = " RMS" if c.statistic == "rms" else ""
        fig.add_trace(
            scatter(
                x=list(c.evaluations[:n]),
                y=json_list(c.best[:n]),
                mode="lines",
                line={
                    "color": mix_colors(light[c.side], COLORS[c.side], 0.35 + 0.65 * c.alpha),
                    "width": 1.8,
                    "shape": "hv",
                    "dash": "dot" if c.statistic == "rms" else "solid",
                },
                name=f"{c.side}{stat}, α = {alpha_text(c.alpha)}",
                legendgroup=group,
                showlegend=group not in seen,
                hovertemplate=(
                    f"evaluations %{{x}}<br>best %{{y:.6g}} {pretty_unit(unit)}"
                    f"<extra>{c.output} {c.side}{stat} α = {alpha_text(c.alpha)}</extra>"
                ),
            ),
            row=r,
            col=1,
        )
        seen.add(group)
    for r, o in enumerate(outs, start=1):
        unit = result.outputs[o].unit if o in result.outputs else ""
        fig.update_xaxes(title_text="model evaluations, cumulative [-]", row=r, col=1)
        fig.update_yaxes(title_text=f"best so far [{pretty_unit(unit)}]", row=r, col=1)
    return finish_figure(
        fig,
        "Bound search convergence",
        "best-so-far per generation; blue: lower bounds, purple: upper, darker = higher α",
        rows=len(outs),
        per_row=240,
    )
