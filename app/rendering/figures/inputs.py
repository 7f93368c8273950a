"""The ``inputs`` figure: membership function μ(x) of every uncertain input with its α-cuts."""

from __future__ import annotations

from app.contract.results import AnalysisResult
from app.rendering.figures._figure import Figure, scatter
from app.rendering.figures.style import (
    COLORS,
    add_cut_segments,
    alpha_color,
    axis_title,
    finish_figure,
    input_label,
    json_list,
    new_figure,
    pretty_unit,
    rgba_color,
    short_name,
)


def fig_inputs(result: AnalysisResult, _output: str | None) -> Figure:
    names = list(result.inputs)
    fig = new_figure(len(names), [f"{input_label(n)} ({n})" for n in names])
    alphas = sorted({a for inp in result.inputs.values() for a in inp.alphas})
    for r, name in enumerate(names, start=1):
        inp = result.inputs[name]
        unit = pretty_unit(inp.unit)
        fig.add_trace(
            scatter(
                x=json_list(inp.membership_x),
                y=json_list(inp.membership_mu),
                mode="lines",
                line={"color": COLORS["shape"], "width": 2},
                fill="tozeroy",
                fillcolor=rgba_color(COLORS["shape"], 0.06),
                name="membership μ(x)",
                legendgroup="mu",
                showlegend=r == 1,
                hovertemplate=f"x = %{{x:.6g}} {unit}<br>μ = %{{y:.3g}}<extra>{name}</extra>",
            ),
            row=r,
            col=1,
        )
        add_cut_segments(
            fig, inp, name, unit, alphas, r, line=alpha_color, width=4, size=8, label="cut"
        )
        fig.update_xaxes(title_text=axis_title(short_name(name), inp.unit), row=r, col=1)
        fig.update_yaxes(title_text="μ [-]", range=[-0.06, 1.08], row=r, col=1)
    kinds = ", ".join(sorted({inp.kind for inp in result.inputs.values()}))
    return finish_figure(
        fig,
        "Uncertain inputs: membership functions and α-cuts",
        f"{len(names)} fuzzy input(s) ({kinds}); horizontal segments: α-cuts, grey by α",
        rows=len(names),
    )
