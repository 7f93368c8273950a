"""Plotly figures as plain data: the part of ``plotly.graph_objects`` the figure families use,
on dicts and lists.

Plotly's figure objects validate and re-walk their property tree on every change: a report's
figures spent most of their time (a full-car spectral report 5-10 s, 60 cards) in
``update_layout``, ``add_vline`` and ``add_annotation`` rather than in anything of their own.
Here a figure is a list of trace dicts and a layout dict, changed in place, and
:meth:`Figure.to_plotly_json` gives exactly the document plotly's ``Figure.to_plotly_json`` gives
for the same calls (the same values; ``tests/test_plain_figure.py`` replays every method on
both and compares, and checks every figure of the presets against plotly's validators).

What it reproduces, as plotly does it:

* property names with magic underscores (``title_text=...`` is ``title={"text": ...}``), at
  every level, except the names that have an underscore of their own (``paper_bgcolor``...);
* values as plotly stores them: tuples and nested arrays as lists, numpy scalars as Python
  numbers, a numpy array directly under a property kept as an array (written as a typed array,
  ``{"dtype", "bdata"}``, by :meth:`Figure.to_plotly_json`, as plotly does);
* ``update_*`` as a deep merge (a dict under a property updates it, anything else replaces it,
  None unsets it);
* a one-column grid of subplots (:func:`make_subplots`): axis domains, anchors and title
  annotations; ``row=``/``col=`` on traces, axes and shapes;
* the axis-spanning shapes ``add_vline``, ``add_hline`` and ``add_vrect`` (a ``domain``
  reference on the spanned axis);
* plotly's default template when none is set.

It does not validate: a misspelt property reaches plotly.js, which ignores it. The figure
families are held to plotly's schema by the tests instead.
"""

from __future__ import annotations

import copy
import functools
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

_OWN_UNDERSCORE = frozenset(
    {"copy_ystyle", "copy_zstyle", "error_x", "error_y", "error_z", "paper_bgcolor", "plot_bgcolor"}
)
"""Every plotly property whose name has an underscore of its own (not a path); checked against
plotly's figure classes by the tests."""


def _key_path(key: str) -> list[str]:
    if "_" not in key or key in _OWN_UNDERSCORE:
        return [key]
    head, _, rest = key.partition("_")
    return [head, *_key_path(rest)]


def _value(v: Any, top: bool = True) -> Any:
    """``v`` as plotly stores it (module docstring)."""
    if isinstance(v, Mapping):
        out: dict[str, Any] = {}
        _merge(out, v)
        return out
    if isinstance(v, np.ndarray):
        if top and v.ndim > 0 and v.dtype.kind in "uifb":
            return v
        return v.item() if v.ndim == 0 else [_value(e, False) for e in v]
    if isinstance(v, list | tuple):
        return [_value(e, False) for e in v]
    if isinstance(v, np.generic):
        return v.item()
    return v


def _merge(target: dict[str, Any], patch: Mapping[str, Any]) -> None:
    """Deep-merge ``patch`` into ``target`` (magic underscores resolved)."""
    for key, val in patch.items():
        *parents, last = _key_path(key)
        node = target
        for p in parents:
            child = node.get(p)
            if not isinstance(child, dict):
                child = node[p] = {}
            node = child
        if val is None:  # plotly: a property set to None is not set
            node.pop(last, None)
        elif isinstance(val, Mapping) and isinstance(node.get(last), dict):
            _merge(node[last], val)
        else:
            node[last] = _value(val)


def _trace(kind: str, props: Mapping[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    _merge(out, props)
    out["type"] = kind
    return out


def scatter(**props: Any) -> dict[str, Any]:
    """A scatter trace (``plotly.graph_objects.Scatter(**props)``)."""
    return _trace("scatter", props)


def bar(**props: Any) -> dict[str, Any]:
    """A bar trace (``plotly.graph_objects.Bar(**props)``)."""
    return _trace("bar", props)


class View:
    """Read-only attribute access to a figure's dicts, as plotly's objects give it:
    ``fig.layout.title.text``, ``fig.data[0].x``; a property that is not set reads None."""

    __slots__ = ("_d",)

    def __init__(self, d: Mapping[str, Any]) -> None:
        self._d = d

    def __getattr__(self, name: str) -> Any:
        return _view(self._d.get(name))

    def __repr__(self) -> str:
        return f"View({self._d!r})"


def _view(v: Any) -> Any:
    if isinstance(v, dict):
        return View(v)
    if isinstance(v, list) and v and isinstance(v[0], dict):
        return tuple(View(e) for e in v)
    return v


def _plain(v: Any) -> Any:
    if isinstance(v, dict):
        return {k: _plain(e) for k, e in v.items()}
    if isinstance(v, list | tuple):
        return [_plain(e) for e in v]
    if isinstance(v, np.ndarray):
        return [x if math.isfinite(x) else None for x in v.astype(float).ravel().tolist()]
    if isinstance(v, float | np.floating) and not math.isfinite(v):
        return None
    if isinstance(v, np.generic):
        return v.item()
    return v


def _axis_suffix(row: int | None) -> str:
    return "" if row is None or row == 1 else str(row)


class Figure:
    """A plotly figure as data: ``data`` (traces) and ``layout`` (module docstring). The methods
    take plotly's arguments and return the figure, as plotly's do."""

    def __init__(self) -> None:
        self._traces: list[dict[str, Any]] = []
        self._layout: dict[str, Any] = {}
        self._rows = 0  # a grid of subplots (make_subplots) when > 0

    # ---- reading
    @property
    def data(self) -> tuple[View, ...]:
        return tuple(View(t) for t in self._traces)

    @property
    def layout(self) -> View:
        return View(self._layout)

    # ---- changing
    def add_trace(
        self, trace: Mapping[str, Any], row: int | None = None, col: int | None = None
    ) -> Figure:
        t = dict(trace)
        if row is not None:
            self._require_grid(row, col)
            t["xaxis"], t["yaxis"] = f"x{_axis_suffix(row)}", f"y{_axis_suffix(row)}"
        self._traces.append(t)
        return self

    def update_layout(self, dict1: Mapping[str, Any] | None = None, /, **kwargs: Any) -> Figure:
        _merge(self._layout, {**(dict1 or {}), **kwargs})
        return self

    def update_xaxes(
        self,
        patch: Mapping[str, Any] | None = None,
        /,
        row: int | None = None,
        col: int | None = None,
        **kwargs: Any,
    ) -> Figure:
        return self._update_axes("x", {**(patch or {}), **kwargs}, row, col)

    def update_yaxes(
        self,
        patch: Mapping[str, Any] | None = None,
        /,
        row: int | None = None,
        col: int | None = None,
        **kwargs: Any,
    ) -> Figure:
        return self._update_axes("y", {**(patch or {}), **kwargs}, row, col)

    def add_annotation(self, **props: Any) -> Figure:
        self._layout.setdefault("annotations", []).append(_value(props))
        return self

    def update_annotations(self, **props: Any) -> Figure:
        for annotation in self._layout.get("annotations", ()):
            _merge(annotation, props)
        return self

    def add_vline(
        self, x: float, row: int | None = None, col: int | None = None, **props: Any
    ) -> Figure:
        shape = {"type": "line", "x0": x, "x1": x, "y0": 0, "y1": 1}
        return self._add_spanning(shape, props, row, col, span="y")

    def add_hline(
        self, y: float, row: int | None = None, col: int | None = None, **props: Any
    ) -> Figure:
        shape = {"type": "line", "x0": 0, "x1": 1, "y0": y, "y1": y}
        return self._add_spanning(shape, props, row, col, span="x")

    def add_vrect(
        self, x0: float, x1: float, row: int | None = None, col: int | None = None, **props: Any
    ) -> Figure:
        shape = {"type": "rect", "x0": x0, "x1": x1, "y0": 0, "y1": 1}
        return self._add_spanning(shape, props, row, col, span="y")

    # ---- writing
    def to_plotly_json(self) -> dict[str, Any]:
        """``{"data": [...], "layout": {...}}`` as plotly's ``Figure.to_plotly_json`` gives it:
        a deep copy, numpy arrays as typed arrays, plotly's default template if none is set."""
        from _plotly_utils.utils import convert_to_base64

        doc = {"data": copy.deepcopy(self._traces), "layout": copy.deepcopy(self._templated())}
        convert_to_base64(doc)
        return doc

    def to_plain_json(self) -> dict[str, Any]:
        """The document of :meth:`to_plotly_json` as plain JSON values, for any plotly.js: every
        numpy array a list of floats, every non-finite number None (JSON's null, as plotly's
        JSON encoder writes it); a new structure (the figure is not changed)."""
        return {"data": _plain(self._traces), "layout": _plain(self._templated())}

    def _templated(self) -> dict[str, Any]:
        """The layout, with plotly's default template where none is set (not copied)."""
        if "template" in self._layout:
            return self._layout
        return {**self._layout, "template": _default_template()}

    def to_html(self, **kwargs: Any) -> str:
        """``plotly.io.to_html`` of this figure (its arguments)."""
        import plotly.io

        return str(plotly.io.to_html(self.to_plotly_json(), validate=False, **kwargs))

    def write_html(self, path: str | Path, **kwargs: Any) -> None:
        Path(path).write_text(self.to_html(**kwargs), encoding="utf-8")

    # ---- the grid
    def _require_grid(self, row: int | None, col: int | None) -> None:
        if not self._rows or row is None or not 1 <= row <= self._rows or col not in (None, 1):
            raise ValueError(
                f"row={row}, col={col} is not a subplot of this figure ({self._rows} rows, 1 "
                "column; make_subplots makes a grid)"
            )

    def _axis_names(self, letter: str) -> list[str]:
        if not self._rows:
            return [f"{letter}axis"]
        return [f"{letter}axis{_axis_suffix(r)}" for r in range(1, self._rows + 1)]

    def _update_axes(
        self, letter: str, patch: dict[str, Any], row: int | None, col: int | None
    ) -> Figure:
        if row is not None or col is not None:
            self._require_grid(row, col)
            names = [f"{letter}axis{_axis_suffix(row)}"]
        else:
            names = self._axis_names(letter)
        for name in names:
            _merge(self._layout.setdefault(name, {}), patch)
        return self

    def _add_spanning(
        self,
        shape: dict[str, Any],
        props: dict[str, Any],
        row: int | None,
        col: int | None,
        span: str,
    ) -> Figure:
        if row is None and self._rows > 1:
            raise ValueError("a spanning shape on a grid of several subplots needs its row")
        if row is not None and self._rows:
            self._require_grid(row, col)
        suffix = _axis_suffix(row if self._rows else None)
        out: dict[str, Any] = {}
        _merge(out, {**shape, **props})
        out.setdefault("xref", f"x{suffix}")
        out.setdefault("yref", f"y{suffix}")
        out[f"{span}ref"] += " domain"
        self._layout.setdefault("shapes", []).append(out)
        return self


def make_subplots(
    rows: int,
    cols: int = 1,
    subplot_titles: Sequence[str] | None = None,
    vertical_spacing: float = 0.3,
) -> Figure:
    """A one-column grid of ``rows`` subplots, top to bottom (plotly's ``make_subplots`` with
    ``cols=1``: the same domains, anchors and title annotations)."""
    if cols != 1 or rows < 1:
        raise ValueError("only a one-column grid of one or more rows is drawn here")
    fig = Figure()
    fig._rows = rows
    height = (1.0 - vertical_spacing * (rows - 1)) / rows
    heights = [height] * rows
    titles = list(subplot_titles or [])
    annotations = []
    for r in range(rows):  # r = 0 is the top row: plotly's grid read bottom-up
        g = rows - 1 - r
        # plotly's own sums (not g * (height + spacing)), so that the domains are its bits
        start = sum(heights[:g]) + g * vertical_spacing
        y_s = min(max(start, 0.0), 1.0)
        y_e = min(max(start + heights[-1 - r], 0.0), 1.0)
        s = _axis_suffix(r + 1)
        fig._layout[f"xaxis{s}"] = {"anchor": f"y{s}", "domain": [0.0, 1.0]}
        fig._layout[f"yaxis{s}"] = {"anchor": f"x{s}", "domain": [y_s, y_e]}
        if r < len(titles) and titles[r]:
            annotations.append(
                {
                    "font": {"size": 16},
                    "showarrow": False,
                    "text": titles[r],
                    "x": 0.5,
                    "xanchor": "center",
                    "xref": "paper",
                    "y": y_e,
                    "yanchor": "bottom",
                    "yref": "paper",
                }
            )
    if annotations:
        fig._layout["annotations"] = annotations
    return fig


@functools.cache
def _default_template() -> dict[str, Any]:
    import plotly.io

    template: dict[str, Any] = plotly.io.templates[plotly.io.templates.default].to_plotly_json()
    return template
