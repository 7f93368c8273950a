"""The envelopes over time (``envelope-<out>``, Fig. 4 right) and the inputs attaining them
(Fig. 4 left), in two figures a person can read: where in its cut each input of the worst-case
point sits, as shares of time (``envelope-inputs-<out>``), and the few longest stretches of time
in which an input stays at one end of its cut (``envelope-runs-<out>``). The paper's time series
of the attaining inputs switches ends hundreds of times in ten seconds: drawn, it is a wall of
vertical lines, so it is not drawn."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Literal, NamedTuple

import numpy as np
from numpy.typing import NDArray

from app.contract.results import AnalysisResult, EnvelopeLevel
from app.rendering.figures._figure import Figure, bar, scatter
from app.rendering.figures.style import (
    COLORS,
    MAX_POINTS,
    add_band,
    alpha_color,
    alpha_text,
    axis_title,
    capitalized,
    decimate_indices,
    finish_figure,
    float_series,
    format_value,
    input_cut,
    input_label,
    json_list,
    new_figure,
    output_label,
    pretty_unit,
    short_name,
    show_alpha_legend,
    time_axis,
)


def fig_envelope(result: AnalysisResult, output: str | None) -> Figure:
    assert output is not None
    out = result.outputs[output]
    unit = pretty_unit(out.unit)
    label = output_label(output)
    levels = sorted(out.envelope, key=lambda lv: lv.alpha)
    fig = Figure()
    decimated = False
    for i, lvl in enumerate(levels):
        lo = lvl.lower_array()
        hi = lvl.upper_array()
        t_lo, t_hi = time_axis(result, lo.size), time_axis(result, hi.size)
        ilo = decimate_indices(lo, keep="min")
        ihi = decimate_indices(hi, keep="max")
        decimated = decimated or ilo.size < lo.size or ihi.size < hi.size
        color = alpha_color(lvl.alpha)
        info = f"pool {lvl.pool_size}, doubling change {lvl.doubling_change:.2%}"
        add_band(
            fig,
            {
                "x": float_series(t_hi[ihi]),
                "y": float_series(hi[ihi]),
                "name": f"α = {alpha_text(lvl.alpha)} upper(t)",
                "hovertemplate": (
                    f"t = %{{x:.4g}} s<br>upper = %{{y:.5g}} {unit}"
                    f"<extra>α = {alpha_text(lvl.alpha)}</extra>"
                ),
            },
            {
                "x": float_series(t_lo[ilo]),
                "y": float_series(lo[ilo]),
                "name": f"α = {alpha_text(lvl.alpha)}",
                "showlegend": show_alpha_legend(i, len(levels)),
                "hovertemplate": (
                    f"t = %{{x:.4g}} s<br>lower = %{{y:.5g}} {unit}<br>{info}"
                    f"<extra>α = {alpha_text(lvl.alpha)}</extra>"
                ),
            },
            color=color,
            fillcolor=color,
            group=f"alpha-{alpha_text(lvl.alpha)}",
        )
    if levels:
        base = levels[0]
        lo = base.lower_array()
        hi = base.upper_array()
        if lo.size and hi.size and np.isfinite(lo).any() and np.isfinite(hi).any():
            imin, imax = int(np.nanargmin(lo)), int(np.nanargmax(hi))
            tmin, tmax = time_axis(result, lo.size)[imin], time_axis(result, hi.size)[imax]
            fig.add_trace(
                scatter(
                    x=[tmin, tmax],
                    y=[float(lo[imin]), float(hi[imax])],
                    mode="markers",
                    marker={
                        "symbol": ["triangle-down", "triangle-up"],
                        "size": 11,
                        "color": [COLORS["lower"], COLORS["upper"]],
                    },
                    name=f"extremes of the α = {alpha_text(base.alpha)} envelope",
                    hovertext=[
                        f"min lower(t) = {format_value(float(lo[imin]), out.unit)} "
                        f"at t = {tmin:.4g} s",
                        f"max upper(t) = {format_value(float(hi[imax]), out.unit)} "
                        f"at t = {tmax:.4g} s",
                    ],
                    hoverinfo="text",
                )
            )
        hist = [b for b in out.history if abs(b.alpha - base.alpha) < 1e-9]
        t = time_axis(result, lo.size)
        if hist and t.size:
            b = hist[0]
            t0, t1 = float(t[0]), float(t[-1])
            fig.add_trace(
                scatter(
                    x=[t0, t1, None, t0, t1],
                    y=json_list([b.lower, b.lower, np.nan, b.upper, b.upper]),
                    mode="lines",
                    line={"color": COLORS["shape"], "width": 1, "dash": "dash"},
                    name=f"history-mode bounds, α = {alpha_text(b.alpha)}",
                    hovertext=[f"history lower = {format_value(b.lower, out.unit)}"] * 3
                    + [f"history upper = {format_value(b.upper, out.unit)}"] * 2,
                    hoverinfo="text",
                )
            )
    fig.update_xaxes(title_text="time [s]")
    fig.update_yaxes(title_text=axis_title(label, out.unit))
    sub = "band [lower(t), upper(t)] per α-level, darker = higher α"
    if decimated:
        sub += f"; display decimated to ≤ {MAX_POINTS} points per trace, extremes kept"
    cap = capitalized(label)
    return finish_figure(fig, f"{cap}: envelopes over time [{unit}]", sub, per_row=340)


def envelope_level_with_points(levels: Sequence[EnvelopeLevel]) -> EnvelopeLevel | None:
    for lvl in sorted(levels, key=lambda lv: lv.alpha):
        if lvl.has_points():
            return lvl
    return None


_END_STYLE: tuple[tuple[str, str, str], ...] = (
    # (key, legend name, colour)
    ("low", "at the low end of its cut", "#4393c3"),
    ("inside", "inside its cut", "#d9d9d9"),
    ("high", "at the high end of its cut", "#d6604d"),
)
_END_TOL = 1e-6
"""An input value within this fraction of its cut's width of an end counts as at that end."""


def end_shares(
    values: Sequence[float] | NDArray[Any], cut: tuple[float, float]
) -> dict[str, float]:
    """Shares (0–1) of ``values`` at the low end, inside and at the high end of ``cut``.

    A value within ``1e-6`` of the cut's width of an end (or beyond it) is at that end. An empty
    ``values`` gives all zeros; a zero-width cut counts every value as inside.
    """
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return {"low": 0.0, "inside": 0.0, "high": 0.0}
    lo, hi = cut
    width = hi - lo
    if not width > 0:
        return {"low": 0.0, "inside": 1.0, "high": 0.0}
    tol = _END_TOL * width
    low = float(np.count_nonzero(v <= lo + tol)) / v.size
    high = float(np.count_nonzero(v >= hi - tol)) / v.size
    return {"low": low, "inside": max(1.0 - low - high, 0.0), "high": high}


def share_levels(result: AnalysisResult, output: str) -> list[EnvelopeLevel]:
    """The envelope levels of ``output`` that have bound points and at least one input with a cut
    of positive width (α = 1 of triangular inputs is a point: nothing to show), by α."""
    out = result.outputs.get(output)
    if out is None:
        return []
    levels = []
    for lvl in sorted(out.envelope, key=lambda lv: lv.alpha):
        if not lvl.has_points():
            continue
        cuts = [input_cut(inp, lvl.alpha) for inp in result.inputs.values()]
        if any(c is not None and c[1] > c[0] for c in cuts):
            levels.append(lvl)
    return levels


def _attaining_values(lvl: EnvelopeLevel, name: str, which: NDArray[np.int64]) -> NDArray[Any]:
    """The value of input ``name`` of the bound point attaining the envelope at each time step
    (steps whose point is out of range or lacks ``name`` left out)."""
    vals = _values_per_step(lvl, name, which)
    return vals[~np.isnan(vals)]


def fig_envelope_input_shares(result: AnalysisResult, output: str | None) -> Figure:
    """Per α-level (a subplot each) and input, stacked horizontal bars: the share of time steps at
    which the input of the point attaining lower(t) (and upper(t)) is at the low end, inside or
    at the high end of its α-cut (the longest stretches at one end are
    :func:`fig_envelope_runs`)."""
    assert output is not None
    levels = share_levels(result, output)
    label = output_label(output)
    fig = new_figure(len(levels), [f"α = {alpha_text(lvl.alpha)}" for lvl in levels], gap_px=120)
    steps = 0
    for r, lvl in enumerate(levels, start=1):
        cats: list[str] = []
        shares: dict[str, list[float]] = {k: [] for k, _, _ in _END_STYLE}
        hover: list[str] = []
        for name, inp in result.inputs.items():
            cut = input_cut(inp, lvl.alpha)
            if cut is None or not cut[1] > cut[0]:
                continue
            for side, which in (("lower", lvl.argmin_indices()), ("upper", lvl.argmax_indices())):
                vals = _attaining_values(lvl, name, which)
                steps = max(steps, len(vals))
                s = end_shares(vals, cut)
                cats.append(f"{short_name(name)} at {side}(t)")
                for k in shares:
                    shares[k].append(100.0 * s[k])
                hover.append(
                    f"{input_label(name)} of the point attaining {side}(t), "
                    f"α = {alpha_text(lvl.alpha)}<br>cut [{format_value(cut[0])}, "
                    f"{format_value(cut[1])}] {pretty_unit(inp.unit)}"
                )
        for key, legend, color in _END_STYLE:
            fig.add_trace(
                bar(
                    y=cats,
                    x=json_list(shares[key]),
                    orientation="h",
                    name=legend,
                    legendgroup=key,
                    showlegend=r == 1,
                    marker={"color": color, "line": {"color": "#ffffff", "width": 0.5}},
                    text=[f"{v:.0f} %" if v >= 4.0 else "" for v in shares[key]],
                    textposition="inside",
                    insidetextanchor="middle",
                    customdata=hover,
                    hovertemplate=f"%{{customdata}}<br>{legend}: %{{x:.1f}} % of the time"
                    "<extra></extra>",
                ),
                row=r,
                col=1,
            )
        fig.update_xaxes(title_text="share of time [%]", range=[0, 100], row=r, col=1)
        fig.update_yaxes(title_text="input [-]", autorange="reversed", row=r, col=1)
    fig.update_layout(barmode="stack", bargap=0.25)
    cap = capitalized(label)
    return finish_figure(
        fig,
        f"{cap}: where the inputs attaining the envelope sit in their α-cuts",
        f"share of the {steps:,} time steps at which the input of the worst-case point sits at "
        "the low end, inside or at the high end of its cut; the longest stretches at one end "
        "are in the next figure",
        rows=len(levels),
        per_row=max(140, 34 * 2 * len(result.inputs)),
    )


# --------------------------------------------------------------------------- longest stretches

RUNS_SHOWN = 5
"""Stretches drawn per input and side in ``envelope-runs-<out>``: the longest ones."""


class EndRun(NamedTuple):
    """A stretch of consecutive time steps ``start`` … ``stop - 1`` in which an input of the
    point attaining the envelope stays at one ``end`` (``"low"``/``"high"``) of its α-cut."""

    end: Literal["low", "high"]
    start: int
    stop: int

    @property
    def steps(self) -> int:
        return self.stop - self.start


def end_runs(values: Sequence[float] | NDArray[Any], cut: tuple[float, float]) -> list[EndRun]:
    """Every stretch of consecutive ``values`` at one end of ``cut`` (as :func:`end_shares`
    counts an end: within 1e-6 of the cut's width, or beyond), longest first (ties: the earlier
    first). A value inside the cut, or NaN (no point at that step), ends a stretch; a cut of zero
    width has no ends, so no stretches."""
    v = np.asarray(values, dtype=float).ravel()
    lo, hi = cut
    width = hi - lo
    if v.size == 0 or not width > 0:
        return []
    tol = _END_TOL * width
    state = np.zeros(v.size, dtype=np.int8)
    state[v <= lo + tol] = -1  # NaN compares false: it stays 0 (no end)
    state[v >= hi - tol] = 1
    change = np.flatnonzero(np.diff(state)) + 1
    starts = np.concatenate([[0], change])
    stops = np.concatenate([change, [v.size]])
    keep = state[starts] != 0
    runs = [
        EndRun("low" if state[a] < 0 else "high", int(a), int(b))
        for a, b in zip(starts[keep], stops[keep], strict=True)
    ]
    return sorted(runs, key=lambda r: (-r.steps, r.start))


def _values_per_step(lvl: EnvelopeLevel, name: str, which: NDArray[np.int64]) -> NDArray[Any]:
    """Per time step, the value of input ``name`` of the point attaining the envelope (NaN at a
    step whose point is out of range; empty when the points lack ``name``)."""
    names = lvl.point_names()
    if name not in names:
        return np.zeros(0)
    column = lvl.point_table()[:, names.index(name)]
    idx = np.asarray(which, dtype=np.intp)
    ok = (idx >= 0) & (idx < column.size)
    out = np.full(idx.size, np.nan)
    out[ok] = column[idx[ok]]
    return out


def runs_level(result: AnalysisResult, output: str) -> EnvelopeLevel | None:
    """The envelope level ``envelope-runs-<out>`` shows: the lowest α with bound points and an
    input whose cut has positive width (the widest box, where the corners differ most)."""
    levels = share_levels(result, output)
    return levels[0] if levels else None


def fig_envelope_runs(result: AnalysisResult, output: str | None) -> Figure:
    """Per input and side, the :data:`RUNS_SHOWN` longest stretches of time in which the input of
    the point attaining lower(t) (or upper(t)) stays at one end of its cut at the lowest α: bars
    on the time axis (a Gantt chart), blue at the low end, red at the high end. The row's label
    says how many stretches there are in all and how long the longest lasts; a bar's hover its
    value, start and length."""
    assert output is not None
    lvl = runs_level(result, output)
    assert lvl is not None
    label = output_label(output)
    n_steps = lvl.lower_array().size
    t = time_axis(result, n_steps)
    dt = float(t[1] - t[0]) if t.size > 1 else 0.0
    colours = {key: color for key, _, color in _END_STYLE}
    words = {key: legend for key, legend, _ in _END_STYLE}
    rows: list[str] = []
    bars: dict[str, dict[str, list[Any]]] = {
        end: {"y": [], "base": [], "x": [], "hover": []} for end in ("low", "high")
    }
    for name, inp in result.inputs.items():
        cut = input_cut(inp, lvl.alpha)
        if cut is None or not cut[1] > cut[0]:
            continue
        unit = pretty_unit(inp.unit)
        for side, which in (("lower", lvl.argmin_indices()), ("upper", lvl.argmax_indices())):
            runs = end_runs(_values_per_step(lvl, name, which), cut)
            longest = f", longest {runs[0].steps * dt:.3g} s" if runs else ""
            row = f"{short_name(name)} at {side}(t): {len(runs):,} stretches{longest}"
            rows.append(row)
            for run in runs[:RUNS_SHOWN]:
                t0 = float(t[run.start])
                length = run.steps * dt
                value = cut[0] if run.end == "low" else cut[1]
                b = bars[run.end]
                b["y"].append(row)
                b["base"].append(t0)
                b["x"].append(length)
                b["hover"].append(
                    f"{input_label(name)} {words[run.end]} ({format_value(value)} {unit}) in "
                    f"the point attaining {side}(t)<br>from t = {t0:.4g} s for {length:.3g} s "
                    f"({run.steps:,} steps)"
                )
    fig = Figure()
    for end in ("low", "high"):
        b = bars[end]
        fig.add_trace(
            bar(
                y=b["y"],
                base=json_list(b["base"]),
                x=json_list(b["x"]),
                orientation="h",
                name=words[end],
                marker={"color": colours[end], "line": {"color": "#ffffff", "width": 0.5}},
                customdata=b["hover"],
                hovertemplate="%{customdata}<extra></extra>",
            )
        )
    t_end = float(t[-1]) + dt if t.size else 1.0
    fig.update_xaxes(title_text="time [s]", range=[float(t[0]) if t.size else 0.0, t_end])
    fig.update_yaxes(
        title_text="input [-]",
        categoryorder="array",
        categoryarray=rows,
        autorange="reversed",
    )
    fig.update_layout(barmode="overlay", bargap=0.35)
    cap = capitalized(label)
    return finish_figure(
        fig,
        f"{cap}: longest stretches with an input at one end of its cut, "
        f"α = {alpha_text(lvl.alpha)}",
        f"the {RUNS_SHOWN} longest stretches of time in which the input of the worst-case point "
        "stays at the low (blue) or high (red) end of its cut; each row says how many such "
        "stretches there are in all (the input changes end between them) and how long the "
        "longest lasts",
        per_row=max(160, 30 * len(rows)),
    )
