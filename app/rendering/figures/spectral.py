"""The frequency-domain figures: FRF envelopes (``frf-<out>``), response-PSD envelopes
(``psd-<out>``) and the membership functions of the spectral statistics
(``spectral-<statistic>-<out>``; the weighted RMS with the ISO 2631-1 Annex C comfort scale)."""

from __future__ import annotations

import math
from collections.abc import Callable

from app.contract.results import AnalysisResult, SpectralEnvelope
from app.engine.iso2631 import COMFORT_SCALE
from app.rendering.figures._figure import Figure, scatter
from app.rendering.figures.bounds import fig_bounds_of
from app.rendering.figures.series import bound_series
from app.rendering.figures.style import (
    COLORS,
    add_band,
    alpha_color,
    alpha_text,
    capitalized,
    finish_figure,
    json_list,
    output_label,
    pretty_unit,
    rgba_color,
)

__all__ = [
    "COMFORT_COLORS",
    "fig_frf",
    "fig_psd",
    "fig_spectral_statistic",
    "spectral_statistic_builder",
]

COMFORT_COLORS: tuple[str, ...] = ("#1a9850", "#91cf60", "#d9ef8b", "#fee08b", "#fc8d59", "#d73027")
"""Band colours of the ISO 2631-1 Annex C classes, from "not uncomfortable" to "extremely"."""


def fig_spectral_statistic(result: AnalysisResult, output: str, statistic: str) -> Figure:
    """The fuzzy spectral statistic as α against its α-cut bounds (with the cross-check hulls,
    like the history bound figures); ``weighted_rms`` carries the comfort scale's bands."""
    series = bound_series(result, output, statistic, "spectral")
    fig = fig_bounds_of(result, series)
    bounds = series.bounds
    if statistic == "weighted_rms" and bounds:
        _add_comfort_scale(fig, min(b.lower for b in bounds), max(b.upper for b in bounds))
    return fig


def _add_comfort_scale(fig: Figure, lo: float, hi: float) -> None:
    """ISO 2631-1 Annex C classes as labelled vertical bands over ``[lo, hi]`` (and a margin).
    The standard's ranges overlap; each band is drawn over its whole range, so an overlap is
    darker and a value there belongs to two classes."""
    span = max(hi - lo, 1e-12)
    x0, x1 = max(0.0, lo - 0.15 * span), hi + 0.15 * span
    rows = 0
    for cls, color in zip(COMFORT_SCALE, COMFORT_COLORS, strict=True):
        c_hi = cls.upper if math.isfinite(cls.upper) else max(x1, cls.lower * 1.5)
        if c_hi < x0 or cls.lower > x1:
            continue
        fig.add_vrect(
            x0=max(cls.lower, x0),
            x1=min(c_hi, x1),
            fillcolor=color,
            opacity=0.22,
            line_width=0,
            layer="below",
        )
        fig.add_annotation(
            x=(max(cls.lower, x0) + min(c_hi, x1)) / 2,
            y=1.0 - 0.07 * (rows % 3),
            yref="paper",
            text=cls.label,
            showarrow=False,
            font={"size": 10, "color": "#333333"},
            bgcolor="rgba(255,255,255,0.6)",
        )
        rows += 1
    fig.update_xaxes(range=[x0, x1])
    fig.add_trace(  # a legend entry that says what the bands are
        scatter(
            x=[None],
            y=[None],
            mode="markers",
            marker={"symbol": "square", "size": 12, "color": rgba_color(COMFORT_COLORS[2], 0.6)},
            name="ISO 2631-1 Annex C comfort scale [m/s²]",
        )
    )


def spectral_statistic_builder(statistic: str) -> Callable[[AnalysisResult, str | None], Figure]:
    """The registry builder of ``spectral-<statistic>``."""

    def build(result: AnalysisResult, output: str | None) -> Figure:
        assert output is not None
        return fig_spectral_statistic(result, output, statistic)

    return build


def _fig_envelope(
    result: AnalysisResult, output: str, env: SpectralEnvelope, what: str, psd: bool
) -> Figure:
    fig = Figure()
    unit = pretty_unit(env.unit)
    f = env.frequency_hz
    if psd and len(env.band_hz) == 2:
        fig.add_vrect(
            x0=env.band_hz[0],
            x1=env.band_hz[1],
            fillcolor="#9ecae1",
            opacity=0.12,
            line_width=0,
            layer="below",
        )
        fig.add_trace(
            scatter(
                x=[None],
                y=[None],
                mode="markers",
                marker={"symbol": "square", "size": 12, "color": "rgba(158,202,225,0.5)"},
                name=(
                    f"ISO 8608 road band at the peak speed: {env.band_hz[0]:.3g}-"
                    f"{env.band_hz[1]:.3g} Hz"
                ),
            )
        )
    for lv in sorted(env.levels, key=lambda lv: lv.alpha):
        color = alpha_color(lv.alpha)
        # keep only positive values on a log axis (a PSD is 0 outside the band)
        lower = [v if v > 0 else math.nan for v in lv.lower]
        upper = [v if v > 0 else math.nan for v in lv.upper]
        add_band(
            fig,
            {
                "x": json_list(f),
                "y": json_list(upper),
                "hovertemplate": f"α = {alpha_text(lv.alpha)} upper: %{{y:.4g}} {unit} "
                "at %{x:.3g} Hz<extra></extra>",
            },
            {
                "x": json_list(f),
                "y": json_list(lower),
                "name": f"α = {alpha_text(lv.alpha)} envelope ({lv.pool_size} points, pool "
                f"doubling moved it {100 * lv.doubling_change:.2g} %)",
                "hovertemplate": f"α = {alpha_text(lv.alpha)} lower: %{{y:.4g}} {unit} "
                "at %{x:.3g} Hz<extra></extra>",
            },
            color=color,
            fillcolor=rgba_color(color, 0.55),
            group=f"a{lv.alpha}",
        )
    if env.nominal:
        fig.add_trace(
            scatter(
                x=json_list(f),
                y=json_list([v if v > 0 else math.nan for v in env.nominal]),
                mode="lines",
                line={"color": COLORS["upper"], "width": 2},
                name="nominal (peak values)",
            )
        )
    for name, fm in env.modes_hz.items():
        label = "body mode" if name == "body" else "wheel-hop mode"
        fig.add_vline(x=fm, line={"color": "#555555", "dash": "dash", "width": 1})
        fig.add_annotation(
            x=math.log10(fm),
            y=1.0,
            yref="paper",
            text=f"{label} {fm:.3g} Hz",
            showarrow=False,
            xanchor="left",
            font={"size": 10},
        )
    fig.update_xaxes(type="log", title_text="frequency [Hz]")
    fig.update_yaxes(type="log", title_text=f"{what} [{unit}]")
    label = capitalized(output_label(output))
    sub = (
        "per-frequency extremes over each α-box (pool, vertices and searched points); "
        "darker = higher α; dashed: uncoupled modes at the peak values"
    )
    return finish_figure(fig, f"{label}: {what} envelopes", sub, per_row=360)


def fig_frf(result: AnalysisResult, output: str | None) -> Figure:
    """FRF magnitude envelopes ``|H(f)|`` of ``output`` (log-log)."""
    assert output is not None
    env = result.outputs[output].frf
    assert env is not None
    return _fig_envelope(result, output, env, "|H(f)|", psd=False)


def fig_psd(result: AnalysisResult, output: str | None) -> Figure:
    """Response PSD envelopes ``S(f)`` of ``output`` (log-log) with the road's band marked."""
    assert output is not None
    env = result.outputs[output].psd
    assert env is not None
    return _fig_envelope(result, output, env, "PSD S(f)", psd=True)
