"""Plotly figures of an :class:`~app.contract.results.AnalysisResult`: the one package the CLI
report, the
REST API and the dashboard all draw with.

Every figure is a pure, deterministic function of the result (same result, same figure JSON).
Figures are named; :func:`figure_names` lists those that apply to a result, in report order:

``inputs``
    membership function μ(x) of every uncertain input with its α-cuts.
``road``
    the road height over time and its PSD estimate (for an ISO 8608 road against the target G(n),
    the synthesis band shaded and the axis clipped to it).
``output-<out>`` / ``rms-<out>``
    the output fuzzy number: α against [lower, upper] of the history extremes (or of the RMS),
    with the Monte Carlo (red) and vertex (cyan) cross-check hulls of the paper (Figs. 5–8),
    proven misses and α-nesting clamps flagged.
``bound-inputs-<out>`` / ``bound-inputs-rms-<out>``
    the input values at the lower and the upper bound for every α, over the input's α-cuts
    (Figs. 5–8, left): coinciding marks are a degenerate input interval.
``envelope-<out>``
    ``[lower(t), upper(t)]`` bands per α (Fig. 4, right), min/max-preserving decimation.
``envelope-inputs-<out>``
    per α-level and input, the share of time steps at which the input attaining lower(t) and
    upper(t) sits at the low end, inside, or at the high end of its α-cut (stacked bars).
``envelope-runs-<out>``
    per input and side at the lowest α, the five longest stretches of time in which the input
    attaining lower(t) or upper(t) stays at one end of its cut (a Gantt chart on the time axis;
    the paper's Fig. 4 left, the attaining inputs over time, switches ends hundreds of times and
    is not drawn).
``convergence``
    best-so-far of every bound search against cumulative model evaluations.

Colour scheme, the same in every figure: fuzzy lower bound (and what attains it) blue, upper bound
purple, α-levels in grey (light α = 0 to dark α = 1), cross-checks Monte Carlo red and vertex cyan
(open markers: they are checks, not the result), flags (proven miss, clamped) black-edged markers.

Layout: :mod:`._figure` (a figure as plain data: plotly's ``Figure``, ``Scatter``, ``Bar`` and
``make_subplots`` as the families use them, giving plotly's documents about ten times faster than
plotly's validated objects), :mod:`.style` (template, colours, labels, axis helpers,
decimation), one module per figure family (:mod:`.inputs`, :mod:`.road`, :mod:`.bounds`,
:mod:`.envelopes`, :mod:`.convergence`...) and :mod:`.registry` (the table of kinds, lookup and
building). A new family is one module and one registry entry.
"""

from app.rendering.figures.bounds import is_degenerate
from app.rendering.figures.registry import (
    FIGURES,
    FigureKind,
    build_all,
    build_figure,
    figure_doc,
    figure_json,
    figure_names,
    figure_title,
)
from app.rendering.figures.style import (
    COLORS,
    MAX_POINTS,
    alpha_color,
    capitalized,
    decimate_indices,
    input_label,
    output_label,
    pretty_unit,
)

__all__ = [
    "COLORS",
    "FIGURES",
    "MAX_POINTS",
    "FigureKind",
    "alpha_color",
    "build_all",
    "build_figure",
    "capitalized",
    "decimate_indices",
    "figure_doc",
    "figure_json",
    "figure_names",
    "figure_title",
    "input_label",
    "is_degenerate",
    "output_label",
    "pretty_unit",
]
