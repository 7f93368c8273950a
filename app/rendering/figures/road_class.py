"""The ``road classify`` figure: what class is this road.

Built from the classification's JSON (what ``fuzzyride road classify`` prints and
``POST /api/v1/roads/{id}/classify`` answers, :func:`app.analysis.roads.classify_road`), so that the
CLI, the API and the dashboard draw the same thing:

* top: the profile's PSD in octave bands (the band means, markers) against the ISO 8608 class
  limits (``w = 2`` lines through each limit's ``G0`` at ``n0``, the classes' letters between
  them), and the fitted ``G0·(n/n0)^(−w)`` over the bands fitted, ``G0`` marked at ``n0``;
* bottom: each segment's ``G0`` (at the whole profile's ``w``) along the road, coloured by its
  class, against the same class limits, and the fuzzy ``G0``'s lower, peak and upper.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from app.engine.road import ISO8608_CLASSES
from app.rendering.figures._figure import Figure, scatter
from app.rendering.figures.style import COLORS, finish_figure, new_figure, rgba_color

__all__ = ["CLASS_COLORS", "fig_road_class", "road_class_figure"]

#: One colour per class, smooth to rough (a light green to a dark red), and beyond H.
CLASS_COLORS: dict[str, str] = {
    "A": "#1a9850",
    "B": "#66bd63",
    "C": "#a6d96a",
    "D": "#fee08b",
    "E": "#fdae61",
    "F": "#f46d43",
    "G": "#d73027",
    "H": "#a50026",
    "beyond H": "#67001f",
}


def _limits() -> list[float]:
    """The class limits of ``G0`` [m³], A's lower to H's upper (neighbours share a limit)."""
    classes = list(ISO8608_CLASSES.values())
    return [classes[0].lower, *(c.upper for c in classes)]


def fig_road_class(doc: Mapping[str, Any]) -> Figure:
    """The figure of a classification ``doc`` (the JSON of :func:`classify_road`). Raises
    KeyError/TypeError/ValueError on a document that is not one."""
    n0 = float(doc["n0"])
    G0, w = float(doc["G0"]), float(doc["w"])
    psd = doc["psd"]
    centres = [float(x) for x in psd["centres"]]
    values = [float(x) for x in psd["values"]]
    lo, hi = (float(x) for x in psd["standard_band"])
    fit_lo, fit_hi = (float(x) for x in psd["band"])
    segments = list(doc["segments"])
    fig = new_figure(
        2, ["PSD in octave bands against the ISO 8608 classes", "segments along the road"]
    )

    # -- the PSD: class limits, band means, the fit
    n_lo, n_hi = min(lo, fit_lo), max(hi, fit_hi)
    limits = _limits()
    for i, g in enumerate(limits):
        fig.add_trace(
            scatter(
                x=[n_lo, n_hi],
                y=[g * (n_lo / n0) ** -2.0, g * (n_hi / n0) ** -2.0],
                mode="lines",
                line={"color": "#999999", "width": 0.8, "dash": "dot"},
                name="ISO 8608 class limits (w = 2)",
                legendgroup="limits",
                showlegend=i == 0,
                hovertemplate=f"class limit G0 = {g:.3g} m³<extra></extra>",
            ),
            row=1,
            col=1,
        )
    for name, c in ISO8608_CLASSES.items():
        # the letter between its limits, at the left end of the standard band
        fig.add_annotation(
            x=math.log10(n_lo * 1.15),
            y=math.log10(c.mean * (n_lo * 1.15 / n0) ** -2.0),
            text=name,
            showarrow=False,
            font={"size": 11, "color": CLASS_COLORS[name]},
            row=1,
            col=1,
        )
    fig.add_trace(
        scatter(
            x=centres,
            y=values,
            mode="markers",
            marker={"color": COLORS["lower"], "size": 8},
            name="octave band means of the profile",
            hovertemplate="n = %{x:.4g} cycle/m<br>G = %{y:.4g} m³<extra>band mean</extra>",
        ),
        row=1,
        col=1,
    )
    steps = 40
    n_fit = [fit_lo * (fit_hi / fit_lo) ** (k / steps) for k in range(steps + 1)]
    fig.add_trace(
        scatter(
            x=n_fit,
            y=[G0 * (n / n0) ** -w for n in n_fit],
            mode="lines",
            line={"color": COLORS["target"], "width": 2},
            name=f"fit: G0 = {G0:.3g} m³, w = {w:.3g} (class {doc['class']})",
            hovertemplate="n = %{x:.4g} cycle/m<br>G = %{y:.4g} m³<extra>fit</extra>",
        ),
        row=1,
        col=1,
    )
    fig.add_trace(
        scatter(
            x=[n0],
            y=[G0],
            mode="markers",
            marker={"color": COLORS["target"], "size": 10, "symbol": "x"},
            name=f"G0 at n0 = {n0:g} cycle/m",
            hovertemplate="G0 = %{y:.4g} m³<extra></extra>",
        ),
        row=1,
        col=1,
    )
    fig.update_xaxes(
        title_text="spatial frequency n [cycle/m]", type="log", range=_log(n_lo, n_hi), row=1
    )
    y_all = [v for v in values if v > 0] + [G0 * (n / n0) ** -w for n in (fit_lo, fit_hi)]
    fig.update_yaxes(
        title_text="G(n) [m³]", type="log", range=_log(min(y_all), max(y_all), 1.0), row=1
    )

    # -- the segments: G0 per segment, coloured by class, against the class limits
    x0 = min((float(s["start"]) for s in segments), default=0.0)
    x1 = max((float(s["end"]) for s in segments), default=1.0)
    shown: set[str] = set()
    for s in segments:
        a, b, g, cls = float(s["start"]), float(s["end"]), float(s["G0"]), str(s["class"])
        iri = s.get("iri")
        iri_text = f"<br>IRI = {iri:.3g} m/km" if isinstance(iri, int | float) else ""
        fig.add_trace(
            scatter(
                x=[a, b],
                y=[g, g],
                mode="lines",
                line={"color": CLASS_COLORS.get(cls, COLORS["shape"]), "width": 6},
                name=f"class {cls}",
                legendgroup=f"class-{cls}",
                showlegend=cls not in shown,
                hovertemplate=f"{a:g}–{b:g} m<br>G0 = {g:.4g} m³ (class {cls}){iri_text}"
                "<extra></extra>",
            ),
            row=2,
            col=1,
        )
        shown.add(cls)
    fuzzy = doc.get("fuzzy_G0") or {}
    for key, dash in (("lower", "dash"), ("peak", "solid"), ("upper", "dash")):
        if isinstance(fuzzy.get(key), int | float):
            fig.add_trace(
                scatter(
                    x=[x0, x1],
                    y=[float(fuzzy[key])] * 2,
                    mode="lines",
                    line={"color": COLORS["upper"], "width": 1.2, "dash": dash},
                    name="fuzzy G0 (lower, peak, upper)",
                    legendgroup="fuzzy",
                    showlegend=key == "lower",
                    hovertemplate=f"fuzzy G0 {key} = %{{y:.4g}} m³<extra></extra>",
                ),
                row=2,
                col=1,
            )
    seg_g = [float(s["G0"]) for s in segments] or [G0]
    g_lo, g_hi = min(seg_g) / 2.5, max(seg_g) * 2.5
    for g in limits:
        if g_lo <= g <= g_hi:
            fig.add_trace(
                scatter(
                    x=[x0, x1],
                    y=[g, g],
                    mode="lines",
                    line={"color": rgba_color("#999999", 0.8), "width": 0.8, "dash": "dot"},
                    name="ISO 8608 class limits (w = 2)",
                    legendgroup="limits",
                    showlegend=False,
                    hovertemplate=f"class limit G0 = {g:.3g} m³<extra></extra>",
                ),
                row=2,
                col=1,
            )
    fig.update_xaxes(title_text="distance along the road [m]", row=2, col=1)
    fig.update_yaxes(title_text="segment G0 [m³]", type="log", range=_log(g_lo, g_hi), row=2)
    source = doc.get("source") or {}
    where = source.get("name") or source.get("file") or "the profile"
    if source.get("type") == "crg":
        where = f"{where}, track at v = {source.get('offset', 0.0):g} m"
    title = f"Road class: ISO 8608 class {doc['class']}, G0 = {G0:.3g} m³, w = {w:.3g}"
    iri_all = doc.get("iri")
    sub = f"{where}; {len(segments)} segments of {float(doc['segment']):g} m"
    if isinstance(iri_all, int | float):
        sub += f"; IRI {iri_all:.3g} m/km"
    return finish_figure(fig, title, sub, rows=2, per_row=300)


def _log(a: float, b: float, margin: float = 0.1) -> list[float]:
    """A log axis range [decades] holding ``a``..``b`` with ``margin`` decades each side."""
    return [math.log10(a) - margin, math.log10(b) + margin]


def road_class_figure(doc: Mapping[str, Any]) -> dict[str, Any]:
    """:func:`fig_road_class` as Plotly JSON (``{"data", "layout"}``, builtin types only)."""
    from app.rendering.figures.registry import figure_doc

    return figure_doc(fig_road_class(doc))
