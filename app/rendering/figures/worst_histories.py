"""The worst-case histories of the nonlinear models (``worst-histories-<out>``): the output over
time for the car at its widest cut's upper bound and the one at its lower bound, each with the
time its bump stop, rebound stop and lift-off act shaded (one legend entry per state, the total
time per state in the subtitle). A half or full car's states are per corner
(``front_left_airborne``, ...): each corner shades its own horizontal lane of the plot (top to
bottom front left, front right, rear left, rear right; the half car's front, rear), in the
state's colour, one legend entry per corner and state (``front left: on the bump stop``), the
subtitle the states that occur. Only results with ``worst_histories`` have it (the linear models
have none)."""

from __future__ import annotations

from typing import Any

import numpy as np

from app.contract.results import AnalysisResult, WorstCaseHistory
from app.rendering.figures._figure import Figure, scatter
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

__all__ = [
    "CORNERS",
    "STATE_COLORS",
    "fig_worst_histories",
    "has_worst_histories",
    "split_state",
    "state_label",
]

STATE_COLORS: dict[str, str] = {
    "airborne": "#e7298a",
    "bump_stop": "#d95f02",
    "rebound_stop": "#1b9e77",
}
"""The shade of each element's state."""

_SIDE_WORDS = {"upper": "car at the upper bound (its maximum)", "lower": "car at the lower bound"}


#: The corners of the ride models in their lanes' order, top to bottom.
CORNERS: tuple[str, ...] = ("front", "front_left", "front_right", "rear", "rear_left", "rear_right")


def split_state(key: str) -> tuple[str, str]:
    """``(corner, state)`` of an ``active`` key: ``("", "airborne")`` for the quarter car's
    ``airborne``, ``("front_left", "bump_stop")`` for ``front_left_bump_stop``."""
    for state in STATE_COLORS:
        if key == state:
            return "", state
        if key.endswith(f"_{state}"):
            return key[: -len(state) - 1], state
    raise ValueError(f"not an element state: {key!r}")


def state_label(state: str, result: AnalysisResult, corner: str = "") -> str:
    """``lift-off``, ``on the bump stop``, ``on the rebound stop`` (with the linear tire the
    lift-off is the negative contact force the linear model gives instead); a ride model's
    ``corner`` (``front_left``, ...) prefixed (``front left: lift-off``), its axle's tire."""
    if state == "airborne":
        model = result.spec.get("model")
        section = model if isinstance(model, dict) else {}
        if corner:
            axle = section.get("front" if corner.startswith("front") else "rear")
            section = axle if isinstance(axle, dict) else {}
        tire = section.get("tire")
        words = "lift-off" if tire == "unilateral" else "contact force < 0 (linear tire)"
    else:
        words = {"bump_stop": "on the bump stop", "rebound_stop": "on the rebound stop"}[state]
    return f"{corner.replace('_', ' ')}: {words}" if corner else words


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


def _abbreviation(corner: str) -> str:
    """``FL`` for ``front_left``, ``F`` for the half car's ``front``."""
    return "".join(w[0].upper() for w in corner.split("_"))


def _totals(result: AnalysisResult, w: WorstCaseHistory) -> str:
    """The time in each state; a ride model's per state, the corners it occurs at by their
    abbreviations (``lift-off FL 0.091 s, RR 0.29 s``)."""
    per: dict[str, list[str]] = {}
    parts: list[str] = []
    for key, t in w.active_time.items():
        corner, state = split_state(key)
        if not corner:
            parts.append(f"{state_label(state, result)} {t:.3g} s")
        elif t > 0.0:
            words = state_label(state, result, corner).split(": ", 1)[1].removeprefix("on the ")
            per.setdefault(words, []).append(f"{_abbreviation(corner)} {t:.2g} s")
    if per:  # a ride model's: its states apart
        return "; ".join(f"{words} {', '.join(times)}" for words, times in per.items())
    return ", ".join(parts) if parts else "no element state"


def _lanes(keys: list[str], lo: float, hi: float) -> dict[str, tuple[float, float]]:
    """The vertical extent of each corner's bands: the quarter car's the whole ``[lo, hi]``, a
    ride model's corners one lane each of equal height, in :data:`CORNERS` order top down, the
    bands within its middle nine tenths."""
    corners = [c for c in CORNERS if any(split_state(k)[0] == c for k in keys)]
    if not corners:
        return {"": (lo, hi)}
    h = (hi - lo) / len(corners)
    # a gap of a tenth of a lane between neighbours (the same state's colour apart)
    return {c: (hi - (i + 1) * h + 0.05 * h, hi - i * h - 0.05 * h) for i, c in enumerate(corners)}


def fig_worst_histories(result: AnalysisResult, output: str | None) -> Figure:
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
        lanes = _lanes(list(w.active), lo, hi)
        for key, iv in w.active.items():
            if not iv:
                continue
            corner, state = split_state(key)
            xs, ys = _bands(iv, *lanes[corner])
            color = STATE_COLORS[state]
            fig.add_trace(
                scatter(
                    x=xs,
                    y=ys,
                    mode="lines",
                    line={"width": 0, "color": color},
                    fill="toself",
                    fillcolor=rgba_color(color, 0.25),
                    name=state_label(state, result, corner),
                    legendgroup=key,
                    showlegend=key not in shown,
                    hoverinfo="name",
                ),
                **where,
            )
            shown.add(key)
        for corner, (y0, y1) in lanes.items():
            if corner:  # a ride model's lane named at its right end
                axis = "" if r == 1 else str(r)
                fig.add_annotation(
                    x=1.0,
                    xref=f"x{axis} domain",
                    y=0.5 * (y0 + y1),
                    yref=f"y{axis}",
                    text=_abbreviation(corner),
                    xanchor="left",
                    showarrow=False,
                    font={"size": 10},
                )
        color = COLORS[w.side]
        fig.add_trace(
            scatter(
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
    corners = [c for c in _lanes([k for w in rows for k in w.active], 0.0, 1.0) if c]
    sides = [f"{w.side} bound's car: {_totals(result, w)}" for w in rows]
    if corners:  # a ride model's: the lanes named, the sides as sentences
        names = ", ".join(f"{_abbreviation(c)} {c.replace('_', ' ')}" for c in corners)
        sub = f"shaded: the time each element acts, each corner in its lane (top down {names}). "
        sub += ". ".join(capitalized(t) for t in sides)
    else:
        sub = "shaded: the time each element acts; " + "; ".join(sides)
    return finish_figure(
        fig,
        f"{capitalized(label)}: worst-case histories and the elements' activity [{unit}]",
        sub,
        rows=len(rows),
    )
