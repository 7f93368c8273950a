"""The p-box of each history limit's statistic over the road realizations
(``realizations-pbox``): per α the empirical lower and upper CDF of the statistic from the
focal intervals (mass 1/N each), drawn by :func:`~app.rendering.figures.pbox.pbox_figure` as
every other p-box, the limit as a line and the probability interval read off."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from app.contract.limit_spec import LIMIT_HISTORY_STATISTICS
from app.contract.results import AnalysisResult, Hull, LimitResult
from app.rendering.figures._figure import Figure
from app.rendering.figures.pbox import PBoxCut, PBoxPanel, pbox_figure
from app.rendering.figures.style import output_label

__all__ = ["empirical_pbox", "fig_realizations_pbox", "pbox_limits", "realization_target"]


def realization_target(lim: LimitResult) -> str:
    """The realizations' target of a history limit: ``output.max``/``.min``/``.abs_max`` for
    the extremes' statistics, else ``output.<statistic>``."""
    stat = LIMIT_HISTORY_STATISTICS.get(lim.statistic, lim.statistic)
    return f"{lim.output}.{lim.statistic if stat == 'extremes' else stat}"


def pbox_limits(result: AnalysisResult) -> list[LimitResult]:
    """The limits whose statistic the road realizations bound (history limits with a
    probability), in the spec's order."""
    real = result.realizations
    if real is None:
        return []
    return [
        lim
        for lim in result.limits
        if lim.domain == "history" and lim.probability and realization_target(lim) in real.targets
    ]


def empirical_pbox(alpha: float, focal: Sequence[Hull]) -> PBoxCut:
    """The p-box of N focal intervals (mass 1/N each) as step curves: at every interval end
    ``x`` twice, the left limit and the value of the lower CDF (the share of intervals whose
    upper end is ≤ x: the belief of Y ≤ x) and of the upper CDF (whose lower end is ≤ x: its
    plausibility)."""
    lows = np.sort(np.asarray([f.lower for f in focal], dtype=np.float64))
    highs = np.sort(np.asarray([f.upper for f in focal], dtype=np.float64))
    ends = np.unique(np.concatenate([lows, highs]))
    x = np.repeat(ends, 2)
    n = float(len(focal))

    def steps(v: np.ndarray) -> np.ndarray:
        before = np.searchsorted(v, ends, side="left") / n
        at = np.searchsorted(v, ends, side="right") / n
        return np.column_stack([before, at]).ravel()

    return PBoxCut(alpha, lower=steps(highs), upper=steps(lows), levels=x)


def fig_realizations_pbox(result: AnalysisResult, _: str | None = None) -> Figure:
    """Per limit on the realizations' statistic and per α the band between the lower CDF
    (the share of roads whose whole interval lies at or below y) and the upper CDF (the share
    whose interval reaches y), the limit as a dashed line, and the belief and plausibility of
    exceeding at the lowest α above the plot."""
    real = result.realizations
    assert real is not None
    panels = []
    for lim in pbox_limits(result):
        cuts = [empirical_pbox(c.alpha, c.focal) for c in real.targets[realization_target(lim)]]
        low = min(lim.probability or [], key=lambda p: p.alpha)
        panels.append(
            PBoxPanel(
                title=f"{lim.name}: {lim.statistic} of {output_label(lim.output)}",
                levels=[],  # each cut has its own levels (the step curves' ends)
                cuts=cuts,
                unit=lim.unit,
                limit=lim.upper if lim.upper is not None else lim.lower,
                probability=(low.lower, low.upper),
                statistic=lim.statistic,
            )
        )
    return pbox_figure(
        panels,
        f"Probability over {real.count} road realizations: p-box of each limit's statistic",
        "per α the band between the lower CDF (roads whose whole interval is at or below the "
        "value) and the upper CDF (roads whose interval reaches it); the probability of "
        "exceeding is read at the limit",
    )
