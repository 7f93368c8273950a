"""The output fuzzy numbers (``output-<out>``, ``rms-<out>``: α against the bounds with the
cross-check hulls, Figs. 5–8) and the inputs at the bounds (``bound-inputs-<out>``,
``bound-inputs-rms-<out>``)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

from app.contract.results import AnalysisResult, Bound
from app.rendering.figures._figure import Figure, scatter
from app.rendering.figures.series import BoundSeries, bound_series
from app.rendering.figures.style import (
    CHECK_STYLE,
    COLORS,
    add_cut_segments,
    alpha_color,
    alpha_text,
    axis_title,
    capitalized,
    finish_figure,
    format_value,
    input_cut,
    input_label,
    json_list,
    new_figure,
    output_label,
    point_text,
    pretty_unit,
    rgba_color,
    short_name,
    side_of,
)

_FLAG_MARKERS: dict[str, dict[str, Any]] = {
    "miss": {
        "symbol": "star",
        "size": 17,
        "color": COLORS["miss"],
        "line": {"color": "#000000", "width": 1},
    },
    "clamp": {
        "symbol": "square-open",
        "size": 16,
        "color": COLORS["clamp"],
        "line": {"width": 1.5},
    },
}
_FLAG_NAMES = {"miss": "proven miss: cross-check value taken", "clamp": "clamped by α-nesting"}
"""The marks and legend names of the flagged bounds: proven misses and α-nesting clamps."""
_AT_BOUND_MARKERS: dict[str, dict[str, Any]] = {
    "lower": {"symbol": "circle", "size": 9, "color": COLORS["lower"]},
    "upper": {
        "symbol": "circle-open",
        "size": 16,
        "color": COLORS["upper"],
        "line": {"width": 2.5},
    },
}
"""The marks of the inputs at the lower bound (a dot) and the upper one (a ring around it)."""


def _marks(
    xs: Sequence[float | None], ys: Sequence[float | None], texts: Sequence[str], **style: Any
) -> dict[str, Any]:
    """Marks at ``(xs, ys)``, each hovering its text; ``style``: marker, name, legend..."""
    return scatter(x=xs, y=ys, mode="markers", hovertext=texts, hoverinfo="text", **style)


def fig_bounds_of(result: AnalysisResult, series: BoundSeries) -> Figure:
    """The α-cut membership figure of one bounded statistic (history or spectral): α against
    the bounds, with the cross-check hulls and the flags."""
    out_unit = series.unit
    unit = pretty_unit(out_unit)
    bounds = series.bounds
    alphas = [b.alpha for b in bounds]
    lows = [b.lower for b in bounds]
    ups = [b.upper for b in bounds]
    fig = Figure()
    fig.add_trace(  # the fuzzy number's shape, for the eye
        scatter(
            x=json_list(lows + ups[::-1]),
            y=json_list(alphas + alphas[::-1]),
            fill="toself",
            fillcolor=rgba_color(COLORS["shape"], 0.07),
            line={"width": 0},
            mode="lines",
            hoverinfo="skip",
            showlegend=False,
        )
    )
    for side, values in (("lower", lows), ("upper", ups)):
        texts = []
        for b in bounds:
            point = b.argmin if side == "lower" else b.argmax
            v = b.lower if side == "lower" else b.upper
            texts.append(
                f"<b>{side} bound, α = {alpha_text(b.alpha)}</b>: {format_value(v, out_unit)}<br>"
                f"evaluations: {b.evaluations}<br>inputs:<br>{point_text(point, result)}"
            )
        fig.add_trace(
            scatter(
                x=json_list(values),
                y=json_list(alphas),
                mode="lines+markers",
                line={"color": COLORS[side], "width": 2.5},
                marker={"color": COLORS[side], "size": 8, "symbol": "circle"},
                name=f"fuzzy {side} bound ({result.method})",
                hovertext=texts,
                hoverinfo="text",
            )
        )
    # cross-check hulls: the paper's red and cyan marks
    keys = series.check_keys
    ordered = [k for k in CHECK_STYLE if k in keys] + sorted(
        k for k in keys if k not in CHECK_STYLE
    )
    for key in ordered:
        name, color, symbol = CHECK_STYLE.get(
            key, (f"{key} hull (cross-check)", COLORS["other_check"], "square-open")
        )
        xs: list[float | None] = []
        ys: list[float | None] = []
        texts = []
        for b in bounds:
            hull = b.cross_checks.get(key)
            if hull is None:
                continue
            for side, hv, bv in (("lower", hull.lower, b.lower), ("upper", hull.upper, b.upper)):
                xs += json_list([hv])
                ys.append(b.alpha)
                gap = (hv - bv) if side == "lower" else (bv - hv)
                verdict = (
                    "does not reach the bound"
                    if gap > 0
                    else "reaches the bound"
                    if gap == 0
                    else "beyond the search's bound"
                )
                texts.append(
                    f"<b>{name}, α = {alpha_text(b.alpha)}</b><br>"
                    f"{side}: {format_value(hv, out_unit)}<br>"
                    f"fuzzy bound: {format_value(bv, out_unit)}<br>"
                    f"gap: {format_value(gap, out_unit)} ({verdict})"
                )
        fig.add_trace(
            _marks(
                xs,
                ys,
                texts,
                marker={"color": color, "size": 11, "symbol": symbol, "line": {"width": 2}},
                name=name,
            )
        )
    # flags: proven misses (the search was beaten, the check's value taken) and α-clamps
    for flag in ("miss", "clamp"):
        xs, ys, texts = [], [], []
        for b in bounds:
            entries = b.proven_miss.items() if flag == "miss" else b.clamped.items()
            for key, val in entries:
                which = side_of(key)
                if which is None or not val:
                    continue
                xs += json_list([b.lower if which == "lower" else b.upper])
                ys.append(b.alpha)
                if flag == "miss":
                    texts.append(
                        f"<b>proven miss</b>: {which} bound at α = {alpha_text(b.alpha)}<br>"
                        f"the {val} cross-check beat the search; its value was taken"
                    )
                else:
                    texts.append(
                        f"<b>clamped</b>: {which} bound at α = {alpha_text(b.alpha)}<br>"
                        "nesting across α-levels changed the value"
                    )
        if not xs:
            continue
        fig.add_trace(
            _marks(
                xs,
                ys,
                texts,
                marker=_FLAG_MARKERS[flag],
                name=_FLAG_NAMES[flag],
            )
        )
    fig.update_xaxes(title_text=axis_title(series.label, out_unit))
    fig.update_yaxes(title_text="α [-]", range=[-0.05, 1.08])
    return finish_figure(
        fig,
        f"{capitalized(output_label(series.output))}: fuzzy {series.what} [{unit}]",
        f"α-cut intervals by {result.method}; red/cyan marks: Monte Carlo/vertex cross-checks "
        "(inside = they miss the bound)",
        per_row=330,
    )


def is_degenerate(result: AnalysisResult, bound: Bound, names: Sequence[str] | None = None) -> bool:
    """Whether one input point attains both bounds (argmin = argmax, the paper's "degenerate
    input intervals") where the α-box is more than a point (the crisp peak does not count)."""
    names = list(result.inputs) if names is None else list(names)
    if not names:
        return False
    for n in names:
        lo, hi = bound.argmin.get(n), bound.argmax.get(n)
        if lo is None or hi is None or abs(lo - hi) > 1e-9 * max(abs(lo), abs(hi), 1e-300):
            return False
    cuts = [input_cut(result.inputs[n], bound.alpha) for n in names if n in result.inputs]
    return any(c is not None and c[1] > c[0] for c in cuts)


def _bound_inputs(result: AnalysisResult, output: str, statistic: str) -> Figure:
    series = bound_series(result, output, statistic)
    bounds = series.bounds
    names = [n for n in result.inputs if any(n in b.argmin or n in b.argmax for b in bounds)]
    names = names or list(result.inputs)
    fig = new_figure(len(names), [f"{input_label(n)} ({n})" for n in names])
    alphas = sorted({a for n in names for a in result.inputs[n].alphas})
    degenerate = [b.alpha for b in bounds if is_degenerate(result, b, names)]
    label = series.label
    for r, name in enumerate(names, start=1):
        inp = result.inputs[name]
        unit = pretty_unit(inp.unit)
        add_cut_segments(
            fig,
            inp,
            name,
            unit,
            alphas,
            r,
            line=lambda a: rgba_color(alpha_color(a), 0.8),
            width=9,
            size=12,
            label="cut of the input",
        )
        for side in ("lower", "upper"):
            xs: list[float | None] = []
            ys: list[float | None] = []
            texts = []
            for b in bounds:
                point = b.argmin if side == "lower" else b.argmax
                if name not in point:
                    continue
                xs += json_list([point[name]])
                ys.append(b.alpha)
                v = b.lower if side == "lower" else b.upper
                tag = " (degenerate: same at both bounds)" if b.alpha in degenerate else ""
                texts.append(
                    f"<b>{short_name(name)} = {format_value(point[name], inp.unit)}</b><br>"
                    f"at the {side} bound of {label} at α = {alpha_text(b.alpha)}: "
                    f"{format_value(v, series.unit)}{tag}"
                )
            fig.add_trace(
                _marks(
                    xs,
                    ys,
                    texts,
                    marker=_AT_BOUND_MARKERS[side],
                    name=f"input at the {side} bound (argm{'in' if side == 'lower' else 'ax'})",
                    legendgroup=f"at-{side}",
                    showlegend=r == 1,
                ),
                row=r,
                col=1,
            )
        fig.update_xaxes(title_text=axis_title(short_name(name), inp.unit), row=r, col=1)
        fig.update_yaxes(title_text="α [-]", range=[-0.08, 1.1], row=r, col=1)
    if degenerate:
        note = "degenerate input intervals (argmin = argmax) at α = " + ", ".join(
            alpha_text(a) for a in degenerate
        )
    else:
        note = "ring around dot = degenerate (same input value at both bounds)"
    return finish_figure(
        fig, f"{capitalized(label)}: input values at the bounds", note, rows=len(names)
    )


def _of_statistic(
    draw: Callable[[AnalysisResult, str, str], Figure], statistic: str
) -> Callable[[AnalysisResult, str | None], Figure]:
    """A per-output registry builder that draws ``statistic``'s bounds."""

    def build(result: AnalysisResult, output: str | None) -> Figure:
        assert output is not None
        return draw(result, output, statistic)

    return build


def _fig_history_bounds(result: AnalysisResult, output: str, statistic: str) -> Figure:
    return fig_bounds_of(result, bound_series(result, output, statistic))


fig_output = _of_statistic(_fig_history_bounds, "extremes")
fig_rms = _of_statistic(_fig_history_bounds, "rms")
fig_bound_inputs = _of_statistic(_bound_inputs, "extremes")
fig_bound_inputs_rms = _of_statistic(_bound_inputs, "rms")
