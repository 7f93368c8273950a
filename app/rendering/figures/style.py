"""The figures' shared style: colours, the layout template, axis and label helpers, decimation.

Every figure family builds on these, so all figures look alike: fuzzy lower bound (and what attains
it) blue, upper bound purple, α-levels in grey (light α = 0 to dark α = 1), cross-checks Monte
Carlo red and vertex cyan, flags black-edged markers. Labels and units come from
:mod:`app.contract.catalog`.
"""

from __future__ import annotations

import math
import textwrap
from collections.abc import Callable, Sequence
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from app.contract import catalog
from app.contract.results import AnalysisResult, InputSummary
from app.rendering.figures._figure import Figure, make_subplots, scatter

MAX_POINTS = 4000
"""Most points of one time-series trace after decimation."""

COLORS: dict[str, str] = {
    "lower": "#2166ac",  # the fuzzy lower bound and the inputs attaining it
    "upper": "#762a83",  # the fuzzy upper bound and the inputs attaining it
    "shape": "#1b2a49",  # membership functions, computed curves
    "monte_carlo": "#e41a1c",  # the paper's red marks
    "vertex": "#00b4c8",  # the paper's cyan marks
    "other_check": "#ff7f00",
    "miss": "#ffc20a",
    "clamp": "#000000",
    "target": "#000000",
}

_ALPHA_LIGHT = (204, 204, 204)  # α = 0
_ALPHA_DARK = (64, 64, 64)  # α = 1
CHECK_STYLE: dict[str, tuple[str, str, str]] = {
    # cross-check key -> (legend name, colour, marker symbol)
    "monte_carlo": ("Monte Carlo hull (cross-check)", COLORS["monte_carlo"], "circle-open"),
    "vertex": ("vertex hull (cross-check)", COLORS["vertex"], "diamond-open"),
}


Side = Literal["lower", "upper"]


# --------------------------------------------------------------------------- labels and helpers


def pretty_unit(unit: str) -> str:
    """``"m/s^2"`` → ``"m/s²"``, ``"N s/m"`` → ``"N·s/m"``; an empty unit is ``"-"``
    (dimensionless)."""
    u = unit.strip()
    if not u:
        return "-"
    for a, b in (("^-1", "⁻¹"), ("^2", "²"), ("^3", "³"), ("*", "·"), ("N s/m", "N·s/m")):
        u = u.replace(a, b)
    return u


def input_label(name: str) -> str:
    """``"model.m1"`` → ``"sprung mass m1"`` (the catalog's label); unknown parameters keep their
    name."""
    return catalog.parameter_label(name)


def short_name(name: str) -> str:
    """``model.m1`` → ``m1``, ``model.rear.k1`` → ``rear.k1``: the field within its section."""
    return name.split(".", 1)[-1]


def output_label(name: str) -> str:
    """``"tire_force"`` → ``"tire force"`` (the catalog's label)."""
    return catalog.output_label(name)


def capitalized(label: str) -> str:
    """The label with its first letter upper-case (a title's start)."""
    return label[0].upper() + label[1:]


def axis_title(label: str, unit: str) -> str:
    return f"{label} [{pretty_unit(unit)}]"


def format_value(v: float | None, unit: str = "") -> str:
    if v is None or not math.isfinite(v):
        return "n/a"
    s = f"{v:.6g}"
    return f"{s} {pretty_unit(unit)}" if unit else s


def alpha_text(alpha: float) -> str:
    return f"{alpha:g}"


def _hex(rgb: Sequence[float]) -> str:
    return "#" + "".join(f"{round(c):02x}" for c in rgb)


def mix_colors(c0: str, c1: str, t: float) -> str:
    a = [int(c0[i : i + 2], 16) for i in (1, 3, 5)]
    b = [int(c1[i : i + 2], 16) for i in (1, 3, 5)]
    t = min(max(t, 0.0), 1.0)
    return _hex([x + (y - x) * t for x, y in zip(a, b, strict=True)])


def alpha_color(alpha: float) -> str:
    """Grey of an α-level: light for α = 0, dark for α = 1 (the paper's grayscale)."""
    return mix_colors(_hex(_ALPHA_LIGHT), _hex(_ALPHA_DARK), alpha)


def rgba_color(color: str, opacity: float) -> str:
    r, g, b = (int(color[i : i + 2], 16) for i in (1, 3, 5))
    return f"rgba({r},{g},{b},{opacity:g})"


def float_series(values: ArrayLike) -> NDArray[np.float64]:
    """A long numeric series (a time axis, an envelope) as a float64 array: plotly validates an
    array in one copy (a list element by element) and writes it as a typed array (base64), not
    as decimal text. Non-finite values stay NaN (a gap in a line)."""
    return np.ascontiguousarray(values, dtype=np.float64).ravel()


def json_list(values: ArrayLike) -> list[float | None]:
    """Plain floats for JSON (no numpy types, no typed-array encoding); non-finite → None."""
    out: list[float | None] = []
    for v in np.asarray(values, dtype=float).ravel().tolist():
        out.append(v if math.isfinite(v) else None)
    return out


def add_cut_segments(
    fig: Figure,
    inp: InputSummary,
    name: str,
    unit: str,
    alphas: list[float],
    row: int,
    *,
    line: Callable[[float], str],
    width: int,
    size: int,
    label: str,
) -> None:
    """One horizontal segment per α-cut of an input, in the α-level's colour."""
    for alpha, cut in zip(inp.alphas, inp.cuts, strict=False):
        i = alphas.index(alpha)
        fig.add_trace(
            scatter(
                x=[cut.lower, cut.upper],
                y=[alpha, alpha],
                mode="lines+markers",
                line={"color": line(alpha), "width": width},
                marker={"color": alpha_color(alpha), "size": size, "symbol": "line-ns-open"},
                name=f"α = {alpha_text(alpha)} {label}",
                legendgroup=f"alpha-{alpha_text(alpha)}",
                showlegend=row == 1 and show_alpha_legend(i, len(alphas)),
                hovertemplate=(
                    f"α = {alpha_text(alpha)} {label}: [{format_value(cut.lower)}, "
                    f"{format_value(cut.upper)}] {unit}<extra>{name}</extra>"
                ),
            ),
            row=row,
            col=1,
        )


def add_band(
    fig: Figure,
    upper: dict[str, Any],
    lower: dict[str, Any],
    *,
    color: str,
    fillcolor: str,
    group: str,
) -> None:
    """One α-level's band of an envelope: the ``upper`` curve (out of the legend), then the
    ``lower`` one filled up to it, both thin lines of ``color`` in legend group ``group``.
    ``upper``/``lower`` hold each trace's own properties (``x``, ``y``, ``hovertemplate``,
    ``name``, ``showlegend``...)."""
    line = {"color": color, "width": 1}
    fig.add_trace(scatter(mode="lines", line=line, legendgroup=group, showlegend=False, **upper))
    fig.add_trace(
        scatter(
            mode="lines", line=line, fill="tonexty", fillcolor=fillcolor, legendgroup=group, **lower
        )
    )


def show_alpha_legend(i: int, n: int) -> bool:
    """A legend entry per α for up to 12 levels; beyond, about ten of them."""
    return n <= 12 or i == n - 1 or i % math.ceil(n / 10) == 0


def decimate_indices(
    values: ArrayLike, max_points: int = MAX_POINTS, keep: Literal["min", "max", "both"] = "both"
) -> NDArray[np.intp]:
    """Indices of a min/max-preserving decimation of a time series, increasing.

    The series is cut into equal buckets; per bucket the index of the minimum (``keep="min"``,
    for a lower envelope), of the maximum (``"max"``, an upper envelope) or both (``"both"``, a
    signal) is kept, so the global extremes always survive. At most ``max_points`` indices;
    a series that already fits is returned whole. NaN never wins a bucket.
    """
    v = np.asarray(values, dtype=float).ravel()
    n = v.size
    if max_points < 2:
        raise ValueError("max_points must be at least 2")
    if n <= max_points:
        return np.arange(n, dtype=np.intp)
    buckets = max_points // 2 if keep == "both" else max_points
    per = math.ceil(n / buckets)
    nb = math.ceil(n / per)
    offsets = np.arange(nb, dtype=np.intp) * per

    def pick(sign: float) -> NDArray[np.intp]:
        # minimise sign * v: NaN and the padding of the last bucket never win
        w = np.where(np.isnan(v), np.inf, sign * v)
        w = np.concatenate([w, np.full(nb * per - n, np.inf)]).reshape(nb, per)
        return np.asarray(np.argmin(w, axis=1), dtype=np.intp) + offsets

    if keep == "min":
        return pick(1.0)
    if keep == "max":
        return pick(-1.0)
    both = np.concatenate([pick(1.0), pick(-1.0)])
    return np.unique(both).astype(np.intp)


def time_axis(result: AnalysisResult, n: int) -> NDArray[np.float64]:
    t = np.asarray(result.time, dtype=float)
    if t.size == n:
        return t
    if t.size >= 2:  # a contract violation; keep the time span
        return np.linspace(t[0], t[-1], n)
    return np.arange(n, dtype=float)


def input_cut(inp: InputSummary, alpha: float) -> tuple[float, float] | None:
    if not inp.cuts or len(inp.cuts) != len(inp.alphas):
        return None
    i = int(np.argmin(np.abs(np.asarray(inp.alphas, dtype=float) - alpha)))
    if abs(inp.alphas[i] - alpha) > 1e-9:
        return None
    return inp.cuts[i].lower, inp.cuts[i].upper


_AXIS_STYLE: dict[str, Any] = {
    "showline": True,
    "linecolor": "#888888",
    "gridcolor": "#e8e8e8",
    "zeroline": False,
    "ticks": "outside",
    "automargin": True,
    "exponentformat": "e",
    "title": {"standoff": 8},
}
"""The style of both axes of every figure."""

_TEMPLATE: dict[str, Any] = {
    "layout": {
        "font": {
            "family": "system-ui, -apple-system, 'Segoe UI', Roboto, Helvetica, Arial, sans-serif",
            "size": 12,
            "color": "#222222",
        },
        "paper_bgcolor": "#ffffff",
        "plot_bgcolor": "#ffffff",
        "hovermode": "closest",
        "hoverlabel": {"align": "left"},
        "colorway": [COLORS["shape"], COLORS["lower"], COLORS["upper"], "#4d4d4d"],
        "xaxis": _AXIS_STYLE,
        "yaxis": _AXIS_STYLE,
    }
}
"""The layout template of every figure (plotly's ``layout.template``)."""


def new_figure(rows: int = 1, titles: Sequence[str] | None = None, gap_px: float = 90.0) -> Figure:
    if rows == 1 and not titles:
        return Figure()
    height = _height(rows)
    spacing = min(gap_px / height, 1.0 / max(rows - 1, 1) - 1e-6)
    return make_subplots(
        rows=rows, cols=1, subplot_titles=list(titles or []), vertical_spacing=spacing
    )


def _height(rows: int, per_row: int = 260) -> int:
    return 170 + per_row * rows


def _wrap(text: str, width: int) -> list[str]:
    return textwrap.wrap(text, width=width, break_long_words=False) or [""]


def add_caption(fig: Figure, text: str, row: int) -> None:
    """A one-line note above subplot ``row`` (1-based) of a one-column figure, at its left."""
    fig.add_annotation(
        text=text,
        xref="paper",
        yref="y domain" if row == 1 else f"y{row} domain",
        x=0.0,
        y=1.08,
        showarrow=False,
        font={"size": 11},
        xanchor="left",
    )


def finish_figure(
    fig: Figure, title: str, subtitle: str = "", rows: int = 1, per_row: int = 260
) -> Figure:
    """Shared layout: compact template, wrapped title and subtitle (they stay readable in a
    narrow window), legend below the plot."""
    tl = _wrap(title, 50)
    sl = _wrap(subtitle, 76) if subtitle else []
    has_subplot_titles = bool(fig.layout.annotations)
    top = 30 + 19 * len(tl) + 14 * len(sl) + (32 if has_subplot_titles else 10)
    fig.update_layout(
        template=_TEMPLATE,
        title={
            "text": "<br>".join(tl),
            "x": 0.0,
            "xanchor": "left",
            "xref": "paper",
            "y": 1.0,
            "yref": "container",
            "yanchor": "top",
            "pad": {"t": 30},
            "font": {"size": 15},
            "subtitle": {"text": "<br>".join(sl), "font": {"size": 11, "color": "#555555"}},
        },
        height=_height(rows, per_row) + top - 80,
        autosize=True,
        margin={"l": 60, "r": 20, "t": top, "b": 20},
        legend={
            "orientation": "h",
            "x": 0.0,
            "xanchor": "left",
            "y": -0.02,
            "yref": "container",
            "yanchor": "bottom",
            "font": {"size": 11},
            "tracegroupgap": 4,
        },
        showlegend=True,
    )
    fig.update_annotations(font={"size": 12})  # the subplot titles
    return fig


def side_of(key: str) -> Side | None:
    k = key.lower()
    if k in ("lower", "min", "low"):
        return "lower"
    if k in ("upper", "max", "high"):
        return "upper"
    return None


def point_text(point: dict[str, float], result: AnalysisResult) -> str:
    parts = []
    for name, value in point.items():
        unit = result.inputs[name].unit if name in result.inputs else ""
        parts.append(f"{short_name(name)} = {format_value(value, unit)}")
    return "<br>".join(parts)
