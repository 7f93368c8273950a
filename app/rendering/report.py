"""The self-contained HTML report of an :class:`~app.contract.results.AnalysisResult`.

One file that opens offline: plotly.js is embedded once in the head from the installed plotly
package, every figure of :func:`app.rendering.figures.figure_names` is a ``<div>`` with its inline
script, and a Content-Security-Policy forbids loading anything from elsewhere. Every string that
comes from the user or the result (the spec name, warnings, input names) is HTML-escaped.

The document is a list of sections, :data:`SECTIONS` (summary, how to read the results, bounds,
figures, specification): each a :class:`ReportSection` with a key (its anchor), a heading, a
renderer and a predicate saying whether it applies to the result. A new kind of result (spectral
figures, design limits) adds its section with :func:`register_section`; nothing else changes.

Tables fit the page: the inputs at a bound are stacked in one cell, headers and notes wrap, and
print CSS keeps every table, figure and card whole on a page (``break-inside: avoid``).
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import pickle
import re
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import plotly.offline

from app.contract.results import AnalysisResult, Bound, LimitResult, OutputResult
from app.engine.iso2631 import COMFORT_SCALE
from app.engine.road import class_wording
from app.rendering._text import esc as _e
from app.rendering._text import num as _num
from app.rendering.figures import (
    build_figure,
    capitalized,
    figure_names,
    is_degenerate,
    output_label,
    pretty_unit,
)
from app.rendering.figures._figure import Figure
from app.rendering.figures.pbox import percent
from app.rendering.figures.series import HISTORY_STATISTICS, BoundSeries, bound_series
from app.rendering.glossary import glossary_html
from app.rendering.schematic import model_schematic, schematic_values
from app.rendering.summary import (
    bound_series_of,
    design_line,
    limit_bound,
    parameters_html,
    scenario_with_units,
    shown_spec,
    verdict_html,
    worst_case_html,
)

__all__ = [
    "SECTIONS",
    "FigureCard",
    "ReportContext",
    "ReportSection",
    "register_section",
    "render_figure_cards",
    "render_report",
    "report_sections",
    "write_report",
]

# nothing may be fetched: inline scripts and styles only, images as data: / blob: (plotly's
# "download as png" button)
_CSP = (
    "default-src 'none'; script-src 'unsafe-inline'; style-src 'unsafe-inline'; "
    "img-src data: blob:; font-src data:; connect-src 'none'; base-uri 'none'; form-action 'none'"
)

_PLOTLY_CONFIG = {
    "displaylogo": False,
    "responsive": True,
    "showSendToCloud": False,
    "toImageButtonOptions": {"format": "png", "scale": 2},
}

_CSS = """
:root { color-scheme: light; }
* { box-sizing: border-box; }
body { margin: 0; font: 15px/1.45 system-ui, -apple-system, "Segoe UI", Roboto, Helvetica, Arial,
       sans-serif; color: #222; background: #f6f7f9; }
main { max-width: 1100px; margin: 0 auto; padding: 16px; }
h1 { font-size: 1.5em; margin: 0.3em 0 0.1em; overflow-wrap: anywhere; }
h2 { font-size: 1.2em; margin: 1.6em 0 0.5em; border-bottom: 1px solid #d0d4da; }
h3 { font-size: 1.05em; margin: 0 0 0.4em; }
.muted { color: #666; }
section.card, figure { background: #fff; border: 1px solid #dde1e6; border-radius: 6px;
       padding: 12px; margin: 0 0 14px; }
figure { margin: 0 0 16px; }
figcaption { font-size: 13px; margin: 0 0 6px; }
dl.summary { display: grid; grid-template-columns: max-content 1fr; gap: 4px 16px; margin: 0; }
dl.summary dt { font-weight: 600; }
dl.summary dd { margin: 0; overflow-wrap: anywhere; }
dl.glossary { margin: 0; }
dl.glossary dt { font-weight: 600; margin-top: 8px; }
dl.glossary dd { margin: 2px 0 0 1.2em; }
@media (max-width: 560px) { dl.summary { grid-template-columns: 1fr; }
       dl.summary dd { margin-bottom: 6px; } main { padding: 8px; } }
.table-wrap { overflow-x: auto; }
.schematic { overflow-x: auto; } .schematic svg { max-width: 100%; height: auto; }
table { border-collapse: collapse; font-size: 13px; width: 100%; }
caption { text-align: left; font-weight: 600; padding: 0 0 4px; }
th, td { border: 1px solid #dde1e6; padding: 3px 5px; text-align: right; vertical-align: top; }
th { background: #eef1f5; text-align: center; font-weight: 600; }
td.n { white-space: nowrap; font-variant-numeric: tabular-nums; }
td.pt { text-align: left; white-space: nowrap; font-size: 12px; }
td.l, th.l { text-align: left; }
td.flag { color: #8a5300; text-align: left; min-width: 9em; }
td.miss { background: #fff4cc; }
td.trunc { background: #fde2e1; }
.trunc-note { color: #a3231f; font-weight: 600; }
table.verdict tr.verdict-bad td:first-child { border-left: 4px solid #c0392b; }
table.verdict tr.verdict-warn td:first-child { border-left: 4px solid #d68910; }
table.verdict tr.verdict-ok td:first-child { border-left: 4px solid #1e8449; }
p.worst { margin: 8px 0 12px; }
table.parameters tr.fuzzy td { background: #f2f6fc; }
td.c { text-align: center; }
.answer { border-left: 4px solid #1b2a49; }
.answer h3 { margin-top: 0; }
.answer .table-wrap + .table-wrap { margin-top: 12px; }
ul.warnings li { color: #8a5300; }
.swatch { display: inline-block; width: 0.9em; height: 0.9em; vertical-align: -0.1em;
       border-radius: 2px; }
nav ol { columns: 2 240px; margin: 0; padding-left: 1.4em; }
details pre { max-height: 480px; overflow: auto; background: #f3f4f6; padding: 8px;
       font-size: 12px; }
.plot { width: 100%; }
footer { font-size: 12px; color: #777; margin: 24px 0 8px; }
@page { size: A4; margin: 12mm; }
@media print {
  body { background: #fff; font-size: 11px; }
  main { max-width: none; padding: 0; }
  section.card, figure { border-color: #bbb; break-inside: avoid; page-break-inside: avoid; }
  table, tr, dl.glossary dd { break-inside: avoid; page-break-inside: avoid; }
  h2, h3, caption { break-after: avoid; page-break-after: avoid; }
  .table-wrap { overflow: visible; }
  table { font-size: 9px; }
  td.pt { font-size: 8.5px; }
  th, td { padding: 2px 3px; }
  .modebar-container { display: none !important; }
  nav.toc { display: none; }
}
"""


def _duration(seconds: float) -> str:
    if not math.isfinite(seconds):
        return "–"
    if seconds < 60:
        return f"{seconds:.3g} s"
    m, s = divmod(seconds, 60.0)
    if m < 60:
        return f"{int(m)} min {s:.0f} s"
    h, m = divmod(m, 60.0)
    return f"{int(h)} h {int(m)} min"


def _slug(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_-]", "_", name)


def _model_words(result: AnalysisResult) -> str:
    """``quarter car``, ``half car``, ``full car``: the spec's model type in words."""
    model = result.spec.get("model")
    kind = model.get("type") if isinstance(model, dict) else None
    words = str(kind or "quarter_car").replace("_", " ")
    return words + _elements_words(model if isinstance(model, dict) else {})


def _element_parts(section: dict[str, object], where: str = "") -> list[str]:
    """The nonlinear elements of a model section (the quarter car, a ride model's axle)."""
    parts = []
    if section.get("tire") == "unilateral":
        parts.append(f"a unilateral tire{where} (lift-off)")
    damper = section.get("damper")
    if isinstance(damper, dict):
        parts.append(f"a {damper.get('type', 'bilinear')} damper{where}")
    for key, what in (("bump_stop", "a bump stop"), ("rebound_stop", "a rebound stop")):
        if isinstance(section.get(key), dict):
            parts.append(what + where)
    return parts


def _elements_words(model: dict[str, object]) -> str:
    """The nonlinear elements in words (``""`` for a linear model): which were modelled, as
    the spec gives them (a ride model's per axle)."""
    parts = _element_parts(model)
    for axle in ("front", "rear"):
        section = model.get(axle)
        if isinstance(section, dict):
            parts += _element_parts(section, f" at the {axle}")
    if not parts:
        return ""
    return " with " + ", ".join(parts[:-1]) + (" and " if len(parts) > 1 else "") + parts[-1]


def _spec_name(result: AnalysisResult) -> str:
    name = result.spec.get("name")
    return str(name) if name not in (None, "") else "analysis"


# --------------------------------------------------------------------------- the section registry


class FigureCard(NamedTuple):
    """One figure of the report, rendered: its title and subtitle (printed as HTML, taken out of
    the plot) and the plot's ``<div>`` with its inline script."""

    title: str
    subtitle: str
    div: str


@dataclass
class ReportContext:
    """What the section renderers share: the result and its rendered figures (built once, on
    first use, in ``workers`` processes: see :func:`render_figure_cards`)."""

    result: AnalysisResult
    workers: int = 1
    figures: Mapping[str, Figure] | None = field(default=None, repr=False)
    """the result's figures already built (by name), if the caller has them"""
    _names: list[str] | None = field(default=None, repr=False)
    _cards: dict[str, FigureCard] | None = field(default=None, repr=False)

    @property
    def figure_names(self) -> list[str]:
        """Every figure that applies to the result, by name, in report order."""
        if self._names is None:
            self._names = figure_names(self.result)
        return self._names

    @property
    def cards(self) -> dict[str, FigureCard]:
        """Every figure of :attr:`figure_names`, rendered, by name."""
        if self._cards is None:
            if self.figures is not None:
                figs = self.figures
                self._cards = {n: _card(figs[n], n) for n in self.figure_names}
            else:
                self._cards = render_figure_cards(self.result, self.figure_names, self.workers)
        return self._cards


class ReportSection(NamedTuple):
    """A section of the report: ``<h2 id=key>title</h2>`` followed by ``render(context)``."""

    key: str
    """the anchor (``id``) of the section, unique"""
    title: str
    render: Callable[[ReportContext], str]
    """the section's HTML (everything from the result escaped)"""
    applies: Callable[[ReportContext], bool] = lambda _ctx: True
    """whether the section is shown for this result"""


# --------------------------------------------------------------------------- summary


def _alpha_levels(result: AnalysisResult) -> list[float]:
    alphas: set[float] = set()
    for out in result.outputs.values():
        alphas.update(b.alpha for b in out.history)
        alphas.update(b.alpha for b in out.rms)
        alphas.update(lv.alpha for lv in out.envelope)
    return sorted(alphas)


def _flag_list(result: AnalysisResult) -> tuple[list[str], list[str], list[str]]:
    """The proven misses, the clamped sides and the truncated bounds, as text."""
    misses, clamps, truncated = [], [], []
    for series in bound_series_of(result):
        what = f"{series.output} {'' if series.statistic == 'extremes' else series.statistic + ' '}"
        if series.domain == "spectral":
            what += "(spectral) "
        for b in series.bounds:
            for side, check in sorted(b.proven_miss.items()):
                if check:
                    misses.append(f"{what}{side} bound at α = {b.alpha:g} (from {check})")
            for side, flag in sorted(b.clamped.items()):
                if flag:
                    clamps.append(f"{what}{side} bound at α = {b.alpha:g}")
            if b.truncated:
                truncated.append(f"{what}bounds at α = {b.alpha:g}")
    return misses, clamps, truncated


def _road_text(result: AnalysisResult) -> str:
    road = result.road
    if road.kind == "iso8608":
        cls = f", {class_wording(road.iso_class)}" if road.iso_class else ""
        return f"ISO 8608 random road{cls}"
    if road.kind == "profile":
        return "measured profile"
    return road.kind


def _answer(result: AnalysisResult) -> str:
    """The answer up front: the limits' verdict (Π, N, α*, the worst scenario), then the widest
    interval of every output."""
    parts = [p for p in (design_line(result), verdict_html(result), worst_case_html(result)) if p]
    if not parts:
        return ""
    return f"<section class='card answer' id='answer'><h3>The answer</h3>{''.join(parts)}</section>"


def _summary(ctx: ReportContext) -> str:
    result = ctx.result
    rows: list[tuple[str, str]] = []
    if result.inputs:
        names = ", ".join(
            f"{_e(n.split('.', 1)[-1])} [{_e(pretty_unit(inp.unit))}]"
            for n, inp in result.inputs.items()
        )
        rows.append(("Uncertain inputs", f"{names} (every value is in the parameter table)"))
    else:
        rows.append(("Uncertain inputs", "none (a crisp analysis)"))
    outs = ", ".join(
        f"{_e(output_label(n))} [{_e(pretty_unit(o.unit))}]" for n, o in result.outputs.items()
    )
    rows.append(("Outputs", outs or "none"))
    modes = []
    if any(o.history for o in result.outputs.values()):
        modes.append("history extremes")
    if any(o.rms for o in result.outputs.values()):
        modes.append("RMS")
    if any(o.envelope for o in result.outputs.values()):
        modes.append("envelopes over time")
    if any(o.spectral for o in result.outputs.values()):
        modes.append("spectral statistics")
    rows.append(("Analyses", _e(", ".join(modes) or "none")))
    alphas = _alpha_levels(result)
    rows.append(("α-levels", _e(", ".join(f"{a:g}" for a in alphas) or "–")))
    rows.append(("Method", f"<code>{_e(result.method)}</code>"))
    rows.append(("Model evaluations", f"{result.evaluations:,}"))
    rows.append(("Elapsed time", _e(_duration(result.elapsed_s))))
    if result.time:
        n = len(result.time)
        span = result.time[-1] - result.time[0]
        dt = span / (n - 1) if n > 1 else float("nan")
        rows.append(("Time grid", f"{n:,} steps over {_num(span, 4)} s (dt = {_e(_num(dt, 4))} s)"))
    rows.append(("Static wheel load", f"{_num(result.static_wheel_load)} N"))
    rows.append(("Road", _e(_road_text(result))))
    misses, clamps, truncated = _flag_list(result)
    miss_text = f"{result.proven_misses}"
    if misses:
        miss_text += " — " + "; ".join(_e(m) for m in misses)
    rows.append(("Proven misses (cross-check value taken)", miss_text))
    clamp_text = f"{result.clamp_count}"
    if clamps:
        clamp_text += " — " + "; ".join(_e(c) for c in clamps)
    rows.append(("Clamped by α-nesting", clamp_text))
    if truncated:
        rows.append(
            (
                "Truncated by the evaluation budget",
                f"<span class='trunc-note'>{len(truncated)}</span> — the job's evaluation budget "
                "(max_evaluations) ran out before these searches ended; their intervals are the "
                "best found by then and may be narrower than the true ones: "
                + "; ".join(_e(t) for t in truncated),
            )
        )
    if result.warnings:
        warn = "<ul class='warnings'>" + "".join(f"<li>{_e(w)}</li>" for w in result.warnings)
        rows.append(("Warnings", warn + "</ul>"))
    else:
        rows.append(("Warnings", "none"))
    rows.append(("Versions", _e(f"fuzzyride {result.fuzzyride_version}, result v{result.version}")))
    body = "".join(f"<dt>{_e(k)}</dt><dd>{v}</dd>" for k, v in rows)
    params = parameters_html(result)
    return (
        _answer(result)
        + f"<section class='card' id='summary-card'><dl class='summary'>{body}</dl></section>"
        + _schematic_card(result)
        + (f"<section class='card' id='parameters'>{params}</section>" if params else "")
    )


def _schematic_card(result: AnalysisResult) -> str:
    """The model's schematic with the spec's values at its elements (the fuzzy ones shaded)."""
    model = result.spec.get("model")
    if not isinstance(model, dict):
        return ""
    values, fuzzy, geometry = schematic_values(result.spec)
    kind = str(model.get("type", "quarter_car"))
    svg = model_schematic(kind, bool(model.get("seat")), values, fuzzy, geometry)
    return (
        "<section class='card' id='model-schematic'><h3>The model</h3>"
        f"<div class='schematic'>{svg}</div><p class='note'>Every parameter at its element "
        "(hover for its name and path); the uncertain ones shaded. The car travels to the "
        "right: the front axle meets the road first. Sign conventions: docs/ride-models.md."
        "</p></section>"
    )


def _legend(_ctx: ReportContext) -> str:
    colours = (
        "Colours in the figures: <span class='swatch' style='background:#2166ac'></span> fuzzy "
        "lower bound, <span class='swatch' style='background:#762a83'></span> fuzzy upper bound, "
        "<span class='swatch' style='background:#e41a1c'></span> Monte Carlo and "
        "<span class='swatch' style='background:#00b4c8'></span> vertex cross-checks "
        "(open marks), grey: α-levels (light α = 0 … dark α = 1). In the tables, a shaded value "
        "was taken from a cross-check (a proven miss); the notes column says which."
    )
    return (
        f"<section class='card' id='legend'>{glossary_html()}"
        f"<p class='muted'>{colours}</p></section>"
    )


# --------------------------------------------------------------------------- bound tables


def _point_cell(point: dict[str, float], names: list[str]) -> str:
    """The inputs of a bound point stacked in one cell, ``m1 = 280.35`` (units in the header)."""
    lines = [f"{_e(n.split('.', 1)[-1])} = {_e(_num(point[n]))}" for n in names if n in point]
    return "<br>".join(lines) or "–"


def _input_units(result: AnalysisResult, names: list[str]) -> str:
    return ", ".join(
        f"{n.split('.', 1)[-1]} "
        f"[{pretty_unit(result.inputs[n].unit) if n in result.inputs else '-'}]"
        for n in names
    )


def _bound_table(
    result: AnalysisResult,
    series: BoundSeries,
    *,
    note: Callable[[Bound], list[str]] | None = None,
) -> str:
    """The α-cut table of one bounded statistic (history or spectral); ``note`` adds notes."""
    bounds = series.bounds
    unit = _e(pretty_unit(series.unit))
    names = list(result.inputs)
    for b in bounds:
        names += [k for k in (*b.argmin, *b.argmax) if k not in names]
    checks = series.check_keys
    units = f"<br><span class='muted'>{_e(_input_units(result, names))}</span>" if names else ""
    head = (
        "<tr><th>α</th>"
        f"<th>lower [{unit}]</th><th>upper [{unit}]</th>"
        f"<th>argmin: inputs at the lower bound{units}</th>"
        f"<th>argmax: inputs at the upper bound{units}</th>"
        + "".join(f"<th>{_e(c.replace('_', ' '))} hull [{unit}] lower / upper</th>" for c in checks)
        + "<th>evaluations</th><th class='l'>notes</th></tr>"
    )
    body = []
    for b in bounds:
        miss = {s for s, c in b.proven_miss.items() if c}
        cells = [f"<td class='n'>{_e(f'{b.alpha:g}')}</td>"]
        for side, v in (("lower", b.lower), ("upper", b.upper)):
            cls = "n miss" if side in miss else "n trunc" if b.truncated else "n"
            cells.append(f"<td class='{cls}'>{_e(_num(v))}</td>")
        cells.append(f"<td class='pt'>{_point_cell(b.argmin, names)}</td>")
        cells.append(f"<td class='pt'>{_point_cell(b.argmax, names)}</td>")
        for c in checks:
            hull = b.cross_checks.get(c)
            text = f"{_e(_num(hull.lower))}<br>{_e(_num(hull.upper))}" if hull else "–"
            cells.append(f"<td class='n'>{text}</td>")
        cells.append(f"<td class='n'>{b.evaluations:,}</td>")
        notes = [f"{s} from {c} (proven miss)" for s, c in sorted(b.proven_miss.items()) if c]
        notes += [f"{s} clamped" for s, f in sorted(b.clamped.items()) if f]
        if b.truncated:
            notes.append("truncated: the evaluation budget ran out (the best found by then)")
        if is_degenerate(result, b, [n for n in names if n in result.inputs]):
            notes.append("degenerate (argmin = argmax)")
        if note is not None:
            notes += note(b)
        cells.append(f"<td class='flag'>{_e('; '.join(notes)) or '–'}</td>")
        body.append(f"<tr>{''.join(cells)}</tr>")
    caption = capitalized(f"{output_label(series.output)}: {series.what}")
    return (
        f"<div class='table-wrap'><table class='bounds'><caption>{_e(caption)}</caption>"
        f"<thead>{head}</thead><tbody>{''.join(body)}</tbody></table></div>"
    )


def _consistency_text(cons: dict[str, float] | None) -> str:
    if not cons:
        return "–"
    if {"mismatch", "envelope_min", "envelope_max", "history_lower", "history_upper"} <= set(cons):
        return (
            f"mismatch {_num(cons['mismatch'], 3)}: envelope [{_num(cons['envelope_min'])}, "
            f"{_num(cons['envelope_max'])}], history [{_num(cons['history_lower'])}, "
            f"{_num(cons['history_upper'])}]"
        )
    return ", ".join(f"{k} {_num(v, 4)}" for k, v in sorted(cons.items()))


def _envelope_table(oname: str, out: OutputResult) -> str:
    unit = _e(pretty_unit(out.unit))
    rows = []
    for lv in sorted(out.envelope, key=lambda lv: lv.alpha):
        cells = [
            f"{lv.alpha:g}",
            _num(lv.lower_min) if lv.lower_min is not None else "–",
            _num(lv.upper_max) if lv.upper_max is not None else "–",
            f"{lv.pool_size:,}",
            f"{lv.doubling_change:.3%}",
            f"{len(lv.bound_points):,}",
        ]
        row = "".join(f"<td class='n'>{_e(c)}</td>" for c in cells)
        cons = _consistency_text(lv.history_consistency)
        rows.append(f"<tr>{row}<td class='l'>{_e(cons)}</td></tr>")
    head = (
        f"<tr><th>α</th><th>min lower(t) [{unit}]</th><th>max upper(t) [{unit}]</th>"
        "<th>pool size</th><th>doubling change</th><th>bound points</th>"
        f"<th class='l'>history consistency [{unit}]</th></tr>"
    )
    cap = capitalized(f"{output_label(oname)}: envelopes over time")
    return (
        f"<div class='table-wrap'><table class='envelopes'><caption>{_e(cap)}</caption>"
        f"<thead>{head}</thead><tbody>{''.join(rows)}</tbody></table></div>"
    )


def _bounds_section(ctx: ReportContext) -> str:
    result = ctx.result
    parts = []
    for oname, out in result.outputs.items():
        for statistic in HISTORY_STATISTICS:
            series = bound_series(result, oname, statistic)
            if series.bounds:
                parts.append(_bound_table(result, series, note=_comfort_of(series)))
        if out.envelope:
            parts.append(_envelope_table(oname, out))
    if not parts:
        if _has_spectral(ctx):
            return (
                "<p class='muted'>No bounds over the time history in this result: its bounds are "
                "those of the stationary response, in the frequency-domain section.</p>"
            )
        return "<p class='muted'>No bounds in this result.</p>"
    return "".join(f"<section class='card'>{p}</section>" for p in parts)


# --------------------------------------------------------------------------- figures


def _plain(text: str | None) -> str:
    """A Plotly title's text as plain text (its ``<br>`` wraps become blanks)."""
    return re.sub(r"\s*<br\s*/?>\s*", " ", text or "").strip()


def _take_title(fig: Figure) -> tuple[str, str]:
    """Remove the figure's own title and subtitle (the report prints them as HTML once) and shrink
    the top margin and height by the room they took; returns (title, subtitle)."""
    title = _plain(fig.layout.title.text)
    subtitle = _plain(fig.layout.title.subtitle.text) if fig.layout.title.subtitle else ""
    top = fig.layout.margin.t
    new_top = 42 if fig.layout.annotations else 16
    fig.update_layout(title={"text": "", "subtitle": {"text": ""}})
    if top is not None and top > new_top:
        fig.update_layout(margin={"t": new_top})
        if fig.layout.height is not None:
            fig.update_layout(height=fig.layout.height - (top - new_top))
    return title, subtitle


_SPECTRAL_KINDS = ("spectral-", "frf-", "psd-")
"""Figure-name prefixes shown in the frequency-domain section rather than under Figures."""


def _figures_section(ctx: ReportContext) -> str:
    return _figure_cards(ctx, [f for f in ctx.figure_names if not f.startswith(_SPECTRAL_KINDS)])


def _render_card(result: AnalysisResult, name: str) -> FigureCard:
    """The figure ``name`` of ``result`` built and rendered (title and subtitle taken out)."""
    return _card(build_figure(result, name), name)


def _card(fig: Figure, name: str) -> FigureCard:
    """The built figure ``name`` rendered as a card; its title and subtitle are taken out of
    ``fig`` (which is changed)."""
    title, subtitle = _take_title(fig)
    div = fig.to_html(
        full_html=False,
        include_plotlyjs=False,
        div_id=f"fig-{_slug(name)}",
        config=_PLOTLY_CONFIG,
        default_width="100%",
    )
    return FigureCard(title, subtitle, div)


def render_figure_cards(
    result: AnalysisResult, names: Sequence[str], workers: int = 1
) -> dict[str, FigureCard]:
    """Every figure of ``names`` rendered (:func:`_render_card`), by name in the order given.

    Building Plotly figures is pure Python (the GIL: threads would not help) and most of the
    report's time, so with ``workers > 1`` (and ``os.fork``, i.e. POSIX) up to ``workers - 1``
    forked children share the figures with this process: each takes the next figure index from
    one pipe written before the fork (reads of 2 bytes from a pipe are atomic), and sends its
    cards back pickled. A fork inherits the result and every imported module, so a child costs
    milliseconds. The cards do not depend on who rendered them (every figure is a pure function
    of the result), so the report is byte for byte the serial one. A child that fails or dies
    only loses its figures: this process renders whatever did not come back, and an exception
    raised by a figure surfaces from here as in the serial path.
    """
    order = list(names)
    children = min(max(workers, 1), len(order)) - 1
    if children < 1 or not hasattr(os, "fork") or len(order) >= 1 << 16:
        return {n: _render_card(result, n) for n in order}
    tasks_r, tasks_w = os.pipe()
    os.write(tasks_w, b"".join(k.to_bytes(2, "little") for k in range(len(order))))
    os.close(tasks_w)
    os.set_blocking(tasks_r, False)

    def take() -> int | None:
        try:
            data = os.read(tasks_r, 2)
        except BlockingIOError:
            return None
        return int.from_bytes(data, "little") if len(data) == 2 else None

    cards: dict[int, FigureCard] = {}
    kids: list[tuple[int, int]] = []
    try:
        for _ in range(children):
            out_r, out_w = os.pipe()
            pid = os.fork()
            if pid == 0:  # the child: render, send, leave without any clean-up of the parent's
                os.close(out_r)
                code = 1
                try:
                    warnings.simplefilter("ignore")  # stderr's lock may be held by a thread
                    mine: dict[int, FigureCard] = {}
                    while (k := take()) is not None:
                        mine[k] = _render_card(result, order[k])
                    with os.fdopen(out_w, "wb") as sink:
                        pickle.dump(mine, sink, protocol=pickle.HIGHEST_PROTOCOL)
                    code = 0
                finally:
                    os._exit(code)
            os.close(out_w)
            kids.append((pid, out_r))
        while (k := take()) is not None:
            cards[k] = _render_card(result, order[k])
    finally:
        os.close(tasks_r)
        for pid, out_r in kids:
            with os.fdopen(out_r, "rb") as source:
                data = source.read()
            os.waitpid(pid, 0)
            with contextlib.suppress(Exception):  # a failed child: its figures are rendered below
                cards.update(pickle.loads(data))
    return {n: cards[k] if k in cards else _render_card(result, n) for k, n in enumerate(order)}


def _figure_cards(ctx: ReportContext, names: Sequence[str]) -> str:
    """The figure cards of ``names`` (in order) with a table of contents."""
    parts, toc = [], []
    for fname in names:
        title, subtitle, div = ctx.cards[fname]
        slug = _slug(fname)
        caption = f"<figcaption class='muted'>{_e(subtitle)}</figcaption>" if subtitle else ""
        card = (
            f"<figure id='sec-{slug}'><h3>{_e(title)}</h3>{caption}"
            f"<div class='plot'>{div}</div></figure>"
        )
        toc.append(f"<li><a href='#sec-{slug}'>{_e(title)}</a></li>")
        parts.append(card)
    nav = f"<nav class='card toc'><ol>{''.join(toc)}</ol></nav>" if toc else ""
    return nav + "".join(parts)


def _comfort_note(b: Bound) -> list[str]:
    """The ISO 2631-1 Annex C classes a weighted RMS interval reaches."""
    labels = [c.label for c in COMFORT_SCALE if b.lower < c.upper and b.upper >= c.lower]
    return [f"comfort: {' / '.join(labels)}"] if labels else []


def _comfort_of(series: BoundSeries) -> Callable[[Bound], list[str]] | None:
    """The comfort note for a series it applies to: ISO 2631-1's Annex C reactions are of a
    translational weighted acceleration [m/s²] (the vertical weighted RMS, or the point vibration
    total value a_v), not of a rotational one [rad/s²]."""
    if series.statistic in ("weighted_rms", "vibration_total") and series.unit == "m/s^2":
        return _comfort_note
    return None


def _has_spectral(ctx: ReportContext) -> bool:
    return any(out.spectral for out in ctx.result.outputs.values())


def _spectral_section(ctx: ReportContext) -> str:
    """The frequency-domain section: per output and spectral statistic the α-cut table, then
    the spectral figures (FRF and PSD envelopes, statistic memberships)."""
    result = ctx.result
    parts = []
    for oname, out in result.outputs.items():
        for stat in dict.fromkeys(sb.statistic for sb in out.spectral):
            parts.append(
                _bound_table(
                    result,
                    bound_series(result, oname, stat, "spectral"),
                    note=_comfort_of(bound_series(result, oname, stat, "spectral")),
                )
            )
    intro = (
        "<p class='muted'>Exact statistics of the stationary response to the ISO 8608 road "
        "(spectral moments of |H(f)|² G(f)), no seed: rms, ISO 2631-1 weighted rms, Davenport's "
        "expected peak over the duration, the dynamic load coefficient and Rice's lift-off "
        "rate; bounded over each α-box by the same search and cross-checks as the history.</p>"
    )
    tables = "".join(f"<section class='card'>{p}</section>" for p in parts)
    spectral_figs = [f for f in ctx.figure_names if f.startswith(_SPECTRAL_KINDS)]
    return intro + tables + _figure_cards(ctx, spectral_figs)


def _limits_section(ctx: ReportContext) -> str:
    """The design limits: Π, N, α* with its bracket, the scenario and the cost of the
    bisection."""
    result = ctx.result
    inputs = list(result.inputs)
    with_probability = any(lim.probability for lim in result.limits)
    targets = _probability_targets(result)
    rows = []
    for lim in result.limits:
        n = _num(lim.necessity, 4) + ("" if lim.necessity_exact else " (upper estimate)")
        star = _num(lim.alpha_star, 4) if lim.alpha_star is not None else "never exceeded"
        if lim.alpha_bracket:
            star += f" (in [{', '.join(_num(a, 4) for a in lim.alpha_bracket)}])"
        cost = f"{lim.evaluations:,} ({lim.refinements} levels)"
        if lim.truncated:
            cost += " — truncated: the evaluation budget ran out"
        stat = f"{lim.statistic} of {output_label(lim.output)} ({lim.domain})"
        prob = _probability_cells(lim, targets.get(lim.name), inputs) if with_probability else ""
        rows.append(
            f"<tr><td class='l'>{_e(lim.name)}</td><td class='l'>{_e(stat)}</td>"
            f"<td class='l'>{_e(limit_bound(lim))}</td>"
            f"<td class='n'>{_num(lim.possibility, 4)}</td><td class='n'>{_e(n)}</td>"
            f"<td class='n'>{_e(star)}</td>"
            f"<td class='pt'>{_e(scenario_with_units(lim.scenario, inputs))}</td>{prob}"
            f"<td class='{'n trunc' if lim.truncated else 'n'}'>{_e(cost)}</td></tr>"
        )
    note = ""
    if any(lim.output == "contact_force" for lim in result.limits):
        note = (
            "<p class='muted'>Contact force = (m1 + m2)·g + tire force (compressive positive). "
            "Below zero the tire has left the road: the linear model (a tire that pulls) no "
            "longer holds there, so values below zero only say that lift-off is possible.</p>"
        )
    head_p = ""
    if with_probability:
        head_p = "<th>P(exceed), lowest α</th><th>P(exceed), α = 1</th><th>Π(P &gt; target)</th>"
        note += (
            "<p class='muted'>P(exceed): the probability interval of exceeding the limit "
            f"within the record ({_duration_text(result)}), the least and the most probable "
            "over the α-cut of the inputs (spectral peaks: Rice's up-crossings of the "
            "stationary Gaussian response, Poisson or Vanmarcke); Π(P &gt; target): the "
            "possibility that it is above the limit's max_probability (the largest α whose "
            "upper probability is above it, bisected like α*).</p>"
        )
    return (
        "<section class='card'><p class='muted'>Π: possibility of exceeding (the largest α whose "
        "cut reaches beyond); α*: Π bisected to 1e-3 with extra propagation levels, with the "
        "bracket it lies in; N: necessity of exceeding; scenario: the inputs at α*.</p>"
        "<div class='table-wrap'><table class='bounds limits'>"
        "<thead><tr><th>limit</th><th>statistic</th><th>bound</th><th>Π</th><th>N</th>"
        f"<th>α*</th><th>scenario</th>{head_p}<th>evaluations</th></tr></thead>"
        f"<tbody>{''.join(rows)}</tbody></table></div>{note}</section>"
    )


def _duration_text(result: AnalysisResult) -> str:
    road = result.spec.get("road") if result.spec else None
    duration = road.get("duration") if isinstance(road, dict) else None
    return f"{duration:g} s" if isinstance(duration, int | float) else "road.duration"


def _probability_targets(result: AnalysisResult) -> dict[str, float]:
    """The spec's ``max_probability`` of each limit that has one, by limit name."""
    limits = result.spec.get("limits") if result.spec else None
    out: dict[str, float] = {}
    for lim in limits if isinstance(limits, list) else []:
        if isinstance(lim, dict) and isinstance(lim.get("max_probability"), int | float):
            out[str(lim.get("name"))] = float(lim["max_probability"])
    return out


def _probability_cells(lim: LimitResult, spec_target: float | None, inputs: list[str]) -> str:
    """The probability columns of a limit's row: ``[lower, upper]`` at the lowest α (with the
    inputs of the upper end where known) and at α = 1, and Π(P > max_probability) with the
    target (empty cells without them)."""
    cuts = sorted(lim.probability or [], key=lambda c: c.alpha)
    if not cuts:
        return "<td class='n'></td><td class='n'></td><td class='n'></td>"
    low = cuts[0]
    core = cuts[-1] if cuts[-1].alpha == 1.0 else None
    at_low = f"[{percent(low.lower)}, {percent(low.upper)}] at α = {low.alpha:g}"
    if low.argmax and low.upper > low.lower:
        at_low += f"; the upper at {scenario_with_units(low.argmax, inputs)}"
    at_core = "" if core is None else f"[{percent(core.lower)}, {percent(core.upper)}]"
    target = ""
    if lim.possibility_of_probability is not None:
        target = f"{_num(lim.possibility_of_probability, 4)}"
        if spec_target is not None:
            target += f" (target {percent(spec_target)})"
    return (
        f"<td class='n'>{_e(at_low)}</td><td class='n'>{_e(at_core)}</td>"
        f"<td class='n'>{_e(target)}</td>"
    )


def _influence_rows(result: AnalysisResult) -> list[str]:
    rows = []
    for oname, out in result.outputs.items():
        for stat in sorted({e.statistic for e in out.influence}):
            e = min((x for x in out.influence if x.statistic == stat), key=lambda x: x.alpha)
            shares = ", ".join(
                f"{k.split('.', 1)[1]} {v:.2f}"
                for k, v in sorted(e.shares.items(), key=lambda kv: -kv[1])
            )
            rows.append(
                f"<tr><td>{_e(oname)}</td><td>{_e(stat)}</td><td class='n'>{e.alpha:g}</td>"
                f"<td>{_e(shares)}</td></tr>"
            )
    return rows


def _influence_section(ctx: ReportContext) -> str:
    """The inputs' width shares per output and statistic at the lowest α."""
    return (
        "<section class='card'><p class='muted'>Share of the interval width removed when one "
        "input is fixed at its peak value (the others uncertain), normalised over the inputs "
        "(Hanss's influence measures are the anchor: they coincide for a model linear in the "
        "inputs).</p><div class='table-wrap'><table class='bounds'><thead><tr><th>output</th>"
        "<th>statistic</th><th>α</th><th>shares</th></tr></thead>"
        f"<tbody>{''.join(_influence_rows(ctx.result))}</tbody></table></div></section>"
    )


def _spec_section(ctx: ReportContext) -> str:
    spec_json = json.dumps(shown_spec(ctx.result.spec), indent=2, ensure_ascii=False, default=str)
    return (
        "<details><summary>the spec as JSON</summary>"
        f"<pre><code>{_e(spec_json)}</code></pre></details>"
    )


SECTIONS: list[ReportSection] = [
    ReportSection("summary", "Summary", _summary),
    ReportSection("how-to-read", "How to read the results", _legend),
    ReportSection("limits", "Design limits", _limits_section, lambda ctx: bool(ctx.result.limits)),
    ReportSection("bounds", "Bounds per output and α-level", _bounds_section),
    ReportSection(
        "influence",
        "Influence of the inputs",
        _influence_section,
        lambda ctx: bool(_influence_rows(ctx.result)),
    ),
    ReportSection("spectral", "Frequency domain", _spectral_section, _has_spectral),
    ReportSection("figures", "Figures", _figures_section, lambda ctx: bool(ctx.figure_names)),
    ReportSection("specification", "Specification", _spec_section),
]
"""The report's sections, in order. Extend with :func:`register_section`."""


def register_section(section: ReportSection, *, before: str | None = None) -> None:
    """Add ``section`` to :data:`SECTIONS`, before the section keyed ``before`` (default: before
    the specification, which stays last). A key already present is replaced in place.

    Raises KeyError if ``before`` names no section.
    """
    keys = [s.key for s in SECTIONS]
    if section.key in keys:
        SECTIONS[keys.index(section.key)] = section
        return
    anchor = "specification" if before is None else before
    if anchor not in keys:
        raise KeyError(f"no report section {anchor!r}; sections: {', '.join(keys)}")
    SECTIONS.insert(keys.index(anchor), section)


def report_sections(result: AnalysisResult) -> list[str]:
    """The keys of the sections the report of ``result`` has, in order."""
    ctx = ReportContext(result)
    return [s.key for s in SECTIONS if s.applies(ctx)]


# --------------------------------------------------------------------------- the document


def render_report(
    result: AnalysisResult,
    *,
    workers: int = 1,
    figures: Mapping[str, Figure] | None = None,
) -> str:
    """The report as one self-contained HTML document (plotly.js inline, nothing external);
    its figures rendered in ``workers`` processes (:func:`render_figure_cards`; the document
    does not depend on ``workers``), or from ``figures``, every figure of the result already
    built by name (:func:`~app.rendering.figures.build_all`; their titles are taken out, so
    they are changed): the same document."""
    name = _spec_name(result)
    ctx = ReportContext(result, workers, figures)
    shown = [s for s in SECTIONS if s.applies(ctx)]
    body = [f"<h2 id='{_e(s.key)}'>{_e(s.title)}</h2>\n{s.render(ctx)}" for s in shown]
    contents = " · ".join(f"<a href='#{_e(s.key)}'>{_e(s.title)}</a>" for s in shown)
    plotly_js = plotly.offline.get_plotlyjs()
    return "\n".join(
        [
            "<!DOCTYPE html>",
            "<html lang='en'>",
            "<head>",
            "<meta charset='utf-8'>",
            f"<meta http-equiv='Content-Security-Policy' content=\"{_CSP}\">",
            "<meta name='viewport' content='width=device-width, initial-scale=1'>",
            "<meta name='referrer' content='no-referrer'>",
            f"<title>fuzzyride report: {_e(name)}</title>",
            f"<style>{_CSS}</style>",
            f"<script type='text/javascript'>{plotly_js}</script>",
            "</head>",
            "<body><main>",
            f"<h1>fuzzyride report: {_e(name)}</h1>",
            f"<p class='muted'>Fuzzy interval analysis of a {_e(_model_words(result))} on a road "
            "(α-cuts of the outputs found by a bound search, checked by Monte Carlo and vertex "
            "sampling).</p>",
            f"<p class='muted'>{contents}</p>",
            *body,
            f"<footer>fuzzyride {_e(result.fuzzyride_version)} · result version "
            f"{result.version}</footer>",
            "</main></body>",
            "</html>",
        ]
    )


def write_report(result: AnalysisResult, path: str | Path, *, workers: int = 1) -> Path:
    """Write :func:`render_report` (with ``workers``) to ``path`` (UTF-8); returns the path."""
    out = Path(path)
    out.write_text(render_report(result, workers=workers), encoding="utf-8")
    return out
