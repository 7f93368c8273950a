"""The ``road`` figure: the road height over time and its PSD (for an ISO 8608 road against the
target G(n), with the synthesis band shaded and the PSD axis clipped to it)."""

from __future__ import annotations

import math

import numpy as np

from app.contract.results import AnalysisResult
from app.engine.road import class_wording
from app.rendering.figures._figure import Figure, scatter
from app.rendering.figures.style import (
    COLORS,
    decimate_indices,
    finish_figure,
    float_series,
    json_list,
    new_figure,
    rgba_color,
    time_axis,
)

_MARGIN_DECADES = 0.5
"""Room above and below the PSD values inside the band on the log axis [decades]."""
_PROFILE_DECADES = 8.0
"""Without a band (a measured profile), the PSD axis spans at most this many decades below the
largest estimate."""


def road_band(result: AnalysisResult) -> tuple[float, float] | None:
    """The synthesis band ``[n_lo, n_hi]`` [cycle/m] of an ISO 8608 road (from the spec), or None
    (a measured profile, or no valid band in the spec)."""
    if result.road.kind != "iso8608":
        return None
    road = result.spec.get("road")
    band = road.get("band") if isinstance(road, dict) else None
    if not isinstance(band, list | tuple) or len(band) != 2:
        return None
    try:
        lo, hi = float(band[0]), float(band[1])
    except (TypeError, ValueError):
        return None
    if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo < hi):
        return None
    return lo, hi


def psd_range(
    n: np.ndarray, curves: list[np.ndarray], band: tuple[float, float] | None
) -> tuple[float, float] | None:
    """The log10 y-range of the PSD plot: the positive values of ``curves`` at ``n`` inside
    ``band`` (all ``n`` without a band, floored at 8 decades below the top) with half a decade of
    margin; None if there is no positive value."""
    values = []
    for y in curves:
        m = min(y.size, n.size)
        x, v = n[:m], y[:m]
        keep = (x > 0) & (v > 0) & np.isfinite(v)
        if band is not None:
            keep &= (x >= band[0]) & (x <= band[1])
        values.append(v[keep])
    vals = np.concatenate(values) if values else np.array([])
    if vals.size == 0:
        return None
    top = math.log10(float(vals.max()))
    bottom = math.log10(float(vals.min()))
    if band is None:
        bottom = max(bottom, top - _PROFILE_DECADES)
    return bottom - _MARGIN_DECADES, top + _MARGIN_DECADES


def fig_road(result: AnalysisResult, _output: str | None) -> Figure:
    road = result.road
    h = np.asarray(road.height, dtype=float)
    n_psd = min(len(road.psd_n), max(len(road.psd_estimate), len(road.psd_target)))
    rows = 2 if n_psd else 1
    fig = new_figure(rows, ["road height over time", "PSD of the road"][:rows])
    t = time_axis(result, h.size)
    idx = decimate_indices(h, keep="both")
    fig.add_trace(
        scatter(
            x=float_series(t[idx]),
            y=float_series(h[idx]),
            mode="lines",
            line={"color": COLORS["shape"], "width": 1},
            name="road height",
            hovertemplate="t = %{x:.4g} s<br>height = %{y:.4g} m<extra></extra>",
        ),
        row=1,
        col=1,
    )
    fig.update_xaxes(title_text="time [s]", row=1, col=1)
    fig.update_yaxes(title_text="height [m]", row=1, col=1)
    band = road_band(result)
    iso = road.kind == "iso8608"
    if rows == 2:
        nn = np.asarray(road.psd_n, dtype=float)
        curves = [
            np.asarray(v, dtype=float) for v in (road.psd_estimate, road.psd_target) if len(v)
        ]
        yr = psd_range(nn, curves, band)
        if band is not None and yr is not None:
            y0, y1 = 10.0 ** yr[0], 10.0 ** yr[1]
            fig.add_trace(
                scatter(
                    x=[band[0], band[1], band[1], band[0], band[0]],
                    y=[y0, y0, y1, y1, y0],
                    mode="lines",
                    fill="toself",
                    fillcolor=rgba_color(COLORS["shape"], 0.07),
                    line={"width": 0},
                    name=f"synthesis band {band[0]:g}–{band[1]:g} cycle/m",
                    hoverinfo="skip",
                ),
                row=2,
                col=1,
            )
        target_name = "ISO 8608 target G(n)" if iso else "reference G(n)"
        for key, values, style in (
            ("Welch estimate", road.psd_estimate, {"color": COLORS["lower"], "width": 1.5}),
            (target_name, road.psd_target, {"color": COLORS["target"], "width": 2, "dash": "dash"}),
        ):
            m = min(len(values), nn.size)
            if not m:
                continue
            x, y = nn[:m], np.asarray(values[:m], dtype=float)
            ok = (x > 0) & (y > 0)
            fig.add_trace(
                scatter(
                    x=json_list(np.where(ok, x, np.nan)),
                    y=json_list(np.where(ok, y, np.nan)),
                    mode="lines",
                    line=style,
                    name=key,
                    hovertemplate="n = %{x:.4g} cycle/m<br>G = %{y:.4g} m³<extra>"
                    + key
                    + "</extra>",
                ),
                row=2,
                col=1,
            )
        fig.update_xaxes(title_text="spatial frequency n [cycle/m]", type="log", row=2, col=1)
        fig.update_yaxes(title_text="G(n) [m³]", type="log", row=2, col=1)
        if yr is not None:
            fig.update_yaxes(range=list(yr), row=2, col=1)
    if iso:
        cls = (
            f" ({class_wording(road.iso_class).removeprefix('ISO 8608 ')})"
            if road.iso_class
            else ""
        )
        what = "against the ISO 8608 target" if rows == 2 else ""
        title = f"Road profile: ISO 8608 random road{cls}" + (f", PSD {what}" if what else "")
    elif road.kind == "profile":
        title = "Road profile: measured profile" + (" and its PSD" if rows == 2 else "")
    else:
        title = f"Road profile ({road.kind})"
    sub = "at the peak values of the fuzzy parameters"
    if band is not None:
        sub += "; shaded: the synthesis band, outside it the road has no content"
    return finish_figure(fig, title, sub, rows=rows, per_row=260)
