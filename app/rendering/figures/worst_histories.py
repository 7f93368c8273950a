"""The worst-case histories of the nonlinear quarter car (``worst-histories-<out>``): the output
over time for the car at its widest cut's upper bound and the one at its lower bound, each with
the time its bump stop, rebound stop and lift-off act shaded (one legend entry per state, the
total time per state in the subtitle). Only results with ``worst_histories`` have it (the linear
models have none)."""

from __future__ import annotations

from typing import Any

import numpy as np
import plotly.graph_objects as go

from app.contract.results import AnalysisResult, WorstCaseHistory
from app.rendering.figures.style import (
    COLORS,
    alpha_text,
    axis_title,
    capitalized,
    decimate_indices,
    finish_figure,
    float_series,
    new_figure,
    output_label,
    pretty_unit,
    rgba_color,
    time_axis,
)

__all__ = ["STATE_COLORS", "fig_worst_histories", "has_worst_histories", "state_label"]

STATE_COLORS: dict[str, str] = {
    "airborne": "#e7298a",
    "bump_stop": "#d95f02",
    "rebound_stop": "#1b9e77",
}
"""The shade of each element's state."""

_SIDE_WORDS = {"upper": "car at the upper bound (its maximum)", "lower": "car at the lower bound"}


def state_label(state: str, result: AnalysisResult) -> str:
    """``lift-off``, ``on the bump stop``, ``on the rebound stop`` (with the linear tire the
    lift-off is the negative contact force the linear model gives instead)."""
    if state == "airborne":
        model = result.spec.get("model")
        tire = model.get("tire") if isinstance(model, dict) else None
        return "lift-off" if tire == "unilateral" else "contact force < 0 (linear tire)"
    return {"bump_stop": "on the bump stop", "rebound_stop": "on the rebound stop"}[state]


def has_worst_histories(result: AnalysisResult, output: str | None) -> bool:
    return bool(result.outputs[output or ""].worst_histories)


def _bands(
    intervals: list[tuple[float, float]], lo: float, hi: float
) -> tuple[list[float | None], list[float | None]]:
    """The closed polygons of the intervals from ``lo`` to ``hi``, separated by gaps (one
    trace fills each polygon of ``fill="toself"``)."""
    xs: list[float | None] = []
    ys: list[float | None] = []
    for t0, t1 in intervals:
        xs += [t0, t0, t1, t1, t0, None]
        ys += [lo, hi, hi, lo, lo, None]
    return xs, ys


def _totals(result: AnalysisResult, w: WorstCaseHistory) -> str:
    parts = [f"{state_label(s, result)} {t:.3g} s" for s, t in w.active_time.items()]
    return ", ".join(parts) if parts else "no element state"


def fig_worst_histories(result: AnalysisResult, output: str | None) -> go.Figure:
    assert output is not None
    out = result.outputs[output]
    unit = pretty_unit(out.unit)
    label = output_label(output)
    rows = sorted(out.worst_histories, key=lambda w: w.side != "upper")  # upper first
    titles = [
        f"{_SIDE_WORDS[w.side]}, α = {alpha_text(w.alpha)}"
        if w.side == "upper"
        else f"{_SIDE_WORDS[w.side]} (its minimum), α = {alpha_text(w.alpha)}"
        for w in rows
    ]
    fig = new_figure(len(rows), titles)
    shown: set[str] = set()
    for r, w in enumerate(rows, start=1):
        v = w.values_array()
        t = time_axis(result, v.size)
        idx = decimate_indices(v, keep="both")
        lo, hi = float(np.min(v)), float(np.max(v))
        pad = 0.05 * (hi - lo) if hi > lo else max(abs(hi), 1.0) * 0.05
        lo, hi = lo - pad, hi + pad
        where: dict[str, Any] = {} if len(rows) == 1 else {"row": r, "col": 1}
        for state, iv in w.active.items():
            if not iv:
                continue
            xs, ys = _bands(iv, lo, hi)
            color = STATE_COLORS[state]
            fig.add_trace(
                go.Scatter(
                    x=xs,
                    y=ys,
                    mode="lines",
                    line={"width": 0, "color": color},
                    fill="toself",
                    fillcolor=rgba_color(color, 0.25),
                    name=state_label(state, result),
                    legendgroup=state,
                    showlegend=state not in shown,
                    hoverinfo="name",
                ),
                **where,
            )
            shown.add(state)
        color = COLORS[w.side]
        fig.add_trace(
            go.Scatter(
                x=float_series(t[idx]),
                y=float_series(v[idx]),
                mode="lines",
                line={"color": color, "width": 1},
                name=f"{label}, {_SIDE_WORDS[w.side].split(' (')[0]}",
                hovertemplate=f"t = %{{x:.4g}} s<br>%{{y:.5g}} {unit}<extra></extra>",
            ),
            **where,
        )
        fig.update_yaxes(range=[lo, hi], title_text=axis_title(label, out.unit), **where)
        fig.update_xaxes(title_text="time [s]", **where)
    sub = "; ".join(f"{w.side} bound's car: {_totals(result, w)}" for w in rows)
    return finish_figure(
        fig,
        f"{capitalized(label)}: worst-case histories and the elements' activity [{unit}]",
        "shaded: the time each element acts; " + sub,
        rows=len(rows),
    )
