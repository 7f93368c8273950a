"""The figure families drawn on plotly's own graph objects, the library that
:mod:`app.rendering.figures._figure` replaces: within :func:`plotly_backed`, every figure module's
``Figure``, ``scatter``, ``bar`` and ``make_subplots`` are plotly's ``go.Figure``, ``go.Scatter``,
``go.Bar`` and ``plotly.subplots.make_subplots`` (and the layout template a plotly Template),
so that the same builders, called the same way,
build plotly figures (the reference of ``tests/test_plain_figure.py`` and the naive approach of
``benchmarks/bench_figures.py``)."""

from __future__ import annotations

import contextlib
import importlib
import pkgutil
from collections.abc import Iterator
from typing import Any

import plotly.graph_objects as go
import plotly.subplots

import app.rendering.figures as figures_package

_PLOTLY = {
    "Figure": go.Figure,
    "scatter": go.Scatter,
    "bar": go.Bar,
    "make_subplots": plotly.subplots.make_subplots,
}


@contextlib.contextmanager
def plotly_backed() -> Iterator[None]:
    """Within: the figure modules build plotly figures (module docstring)."""
    saved: list[tuple[Any, str, Any]] = []
    for info in pkgutil.iter_modules(figures_package.__path__):
        if info.name == "_figure":
            continue
        module = importlib.import_module(f"{figures_package.__name__}.{info.name}")
        for name, replacement in _PLOTLY.items():
            if name in vars(module):
                saved.append((module, name, vars(module)[name]))
                setattr(module, name, replacement)
        if isinstance(vars(module).get("_TEMPLATE"), dict):
            # a plotly figure starts with plotly's default template: a dict would be merged into
            # it, a Template object replaces it (as the plain figure's template dict does)
            saved.append((module, "_TEMPLATE", module._TEMPLATE))
            module._TEMPLATE = go.layout.Template(module._TEMPLATE)
    try:
        yield
    finally:
        for module, name, original in saved:
            setattr(module, name, original)
