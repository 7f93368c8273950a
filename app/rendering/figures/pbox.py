"""The p-box figure (``pbox``): per limit and α-level the lower and upper distribution of the
limit's statistic, the limit as a line and the probability interval of exceeding read off it.

:func:`pbox_figure` draws any p-boxes given as arrays (:class:`PBoxPanel`: levels and, per α,
the lower and upper CDF, or the lower and upper probability of exceeding with
``exceedance=True``), whichever domain computed them; :func:`fig_pbox` is the registry's
builder, from the ``distribution`` of the result's limits (the spectral peak limits: the
Rice/Poisson laws at the inputs of the smallest and largest probability of exceeding).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from app.contract.results import AnalysisResult, LimitResult
from app.rendering.figures._figure import Figure, scatter
from app.rendering.figures.style import (
    add_caption,
    alpha_color,
    alpha_text,
    finish_figure,
    float_series,
    new_figure,
    output_label,
    pretty_unit,
    rgba_color,
)

__all__ = ["PBoxCut", "PBoxPanel", "fig_pbox", "panel_of_limit", "pbox_figure", "percent"]


@dataclass(frozen=True)
class PBoxCut:
    """One α-level of a p-box: the ``lower`` and ``upper`` CDF ``(L,)`` on ``levels`` (None: the
    panel's) or, with the panel's ``exceedance``, the lower and upper probability of exceeding."""

    alpha: float
    lower: ArrayLike
    upper: ArrayLike
    levels: ArrayLike | None = None


@dataclass(frozen=True)
class PBoxPanel:
    """One subplot: ``levels`` ``(L,)`` ascending in ``unit``, the ``cuts`` (any α order), the
    ``limit`` drawn as a vertical line (None: none) and the ``probability`` of exceeding at the
    lowest α as ``(lower, upper)`` for the annotation (None: read off the curves at the limit);
    ``exceedance``: the cuts hold probabilities of exceeding, not CDFs."""

    title: str
    levels: ArrayLike
    cuts: Sequence[PBoxCut]
    unit: str = "-"
    limit: float | None = None
    probability: tuple[float, float] | None = None
    exceedance: bool = False
    statistic: str = "peak"


def percent(p: float) -> str:
    """A probability in per cent with the digits that matter: ``4.1 %``, ``0.0021 %``,
    ``< 1e-10 %``."""
    q = 100.0 * p
    if q == 0.0 or q < 1e-10:
        return "< 1e-10 %" if q > 0.0 else "0 %"
    if q >= 1.0:
        return f"{q:.3g} %"
    return f"{q:.2g} %"


def _read_off(panel: PBoxPanel, cut: PBoxCut) -> tuple[float, float] | None:
    """The probability interval of exceeding the limit from a cut's curves (interpolated)."""
    if panel.limit is None:
        return None
    x = float_series(panel.levels if cut.levels is None else cut.levels)
    lo = np.interp(panel.limit, x, float_series(cut.lower))
    hi = np.interp(panel.limit, x, float_series(cut.upper))
    if panel.exceedance:
        return float(lo), float(hi)
    return float(1.0 - hi), float(1.0 - lo)


def pbox_figure(panels: Sequence[PBoxPanel], title: str, subtitle: str = "") -> Figure:
    """One subplot per panel: per α the band between the lower and the upper curve (grey of the
    α-level, α = 0 lightest), the limit as a dashed red line, and the probability interval of
    exceeding at the lowest α in the panel's annotation."""
    fig = new_figure(len(panels), [p.title for p in panels])
    for k, panel in enumerate(panels, start=1):
        row = {"row": k, "col": 1} if len(panels) > 1 else {}
        for cut in sorted(panel.cuts, key=lambda c: c.alpha):
            x = float_series(panel.levels if cut.levels is None else cut.levels)
            color = alpha_color(cut.alpha)
            name = f"α = {alpha_text(cut.alpha)}"
            fig.add_trace(
                scatter(
                    x=x,
                    y=float_series(cut.lower),
                    mode="lines",
                    line={"color": color, "width": 1},
                    name=name,
                    legendgroup=name,
                    showlegend=False,
                    hoverinfo="skip",
                ),
                **row,
            )
            fig.add_trace(
                scatter(
                    x=x,
                    y=float_series(cut.upper),
                    mode="lines",
                    line={"color": color, "width": 1},
                    fill="tonexty",
                    fillcolor=rgba_color(color, 0.35),
                    name=name,
                    legendgroup=name,
                    showlegend=k == 1,
                ),
                **row,
            )
        if panel.limit is not None:
            fig.add_vline(x=panel.limit, line={"color": "#e41a1c", "dash": "dash"}, **row)
        low = min(panel.cuts, key=lambda c: c.alpha) if panel.cuts else None
        interval = panel.probability or (_read_off(panel, low) if low is not None else None)
        if interval is not None and low is not None:
            text = (
                f"P(exceed) ∈ [{percent(interval[0])}, {percent(interval[1])}] "
                f"at α = {alpha_text(low.alpha)}"
            )
            add_caption(fig, text, k)
        unit = pretty_unit(panel.unit)
        fig.update_xaxes(title_text=f"{panel.statistic} [{unit}]", **row)
        ylabel = "P(exceeding the level) [-]" if panel.exceedance else "P(at or below) [-]"
        fig.update_yaxes(title_text=ylabel, range=[0, 1.02], **row)
    return finish_figure(fig, title, subtitle, rows=len(panels))


def panel_of_limit(lim: LimitResult) -> PBoxPanel | None:
    """The p-box panel of a limit with a ``distribution`` (None without one)."""
    if not lim.distribution:
        return None
    level = lim.upper if lim.upper is not None else lim.lower
    low = min(lim.probability or [], key=lambda c: c.alpha, default=None)
    first = lim.distribution[0]
    return PBoxPanel(
        title=f"{lim.name}: {lim.statistic} of {output_label(lim.output)} ({lim.domain})",
        levels=first.levels,
        cuts=[PBoxCut(d.alpha, d.lower, d.upper) for d in lim.distribution],
        unit=lim.unit,
        limit=level,
        probability=(low.lower, low.upper) if low is not None else None,
        statistic=lim.statistic,
    )


def fig_pbox(result: AnalysisResult, _: str | None = None) -> Figure:
    """The p-boxes of the result's limits that carry a distribution (registry builder)."""
    panels = [p for p in (panel_of_limit(lim) for lim in result.limits) if p is not None]
    road = result.spec.get("road") if result.spec else None
    duration = road.get("duration") if isinstance(road, dict) else None
    within = f" within {duration:g} s" if isinstance(duration, int | float) else ""
    return pbox_figure(
        panels,
        f"Probability of exceeding the limits{within}: p-boxes per α",
        "Per α the band between the least and the most probable distribution of the peak over "
        "the α-cut of the inputs; the red line is the limit.",
    )
