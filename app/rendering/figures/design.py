"""Robust design figures (a result's ``design`` section).

* ``design``: the (first) objective over the design space: for one variable a curve of the
  evaluated designs (the feasible ones joined in order of the variable); for two or more a scatter
  of the first two variables colored by the objective. Infeasible designs are gray crosses (their
  constraints' possibility of exceeding is above ``max_possibility``), the best design a star.
* ``design-pareto``: with two objectives, the worst cases of every feasible evaluated design in
  the objectives' plane, the Pareto front joined and the best design starred.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

from app.contract import catalog
from app.contract.results import AnalysisResult
from app.rendering.figures._figure import Figure, scatter
from app.rendering.figures.style import (
    axis_title,
    finish_figure,
    input_label,
    new_figure,
    output_label,
    pretty_unit,
)

__all__ = ["fig_design", "fig_design_pareto", "objective_label", "objective_unit"]

_EXTREME_STATISTICS = ("max", "min", "abs_max")
"""Statistics of a design objective that are an extreme of the output itself (its unit)."""


def objective_unit(objective: Mapping[str, Any]) -> str:
    """The unit of an objective's value (``{"output", "statistic", "domain"?}``): the output's
    for an extreme over the history, else the statistic's by the catalog's unit rule."""
    stat, out = str(objective["statistic"]), str(objective["output"])
    if stat in _EXTREME_STATISTICS:
        return catalog.unit_of(out)
    return catalog.statistic_unit(stat, out, objective.get("domain"))


def _variable_axis(path: str) -> str:
    """``suspension damping c1 [N·s/m]``: a design variable's catalog label and unit."""
    return axis_title(input_label(path), catalog.PARAMETER_UNITS.get(path, "-"))


_INFEASIBLE = {"symbol": "x-thin-open", "size": 9, "color": "#888888", "line": {"width": 2}}
_BEST = {"symbol": "star", "size": 16, "color": "#d6604d", "line": {"width": 1, "color": "black"}}


def objective_label(obj: dict[str, Any]) -> str:
    """``worst case (upper, α = 0) of rms of acceleration``."""
    side = "upper" if obj.get("side", "upper") == "upper" else "lower"
    alpha = float(obj.get("alpha", 0.0))
    return (
        f"{side} bound (α = {alpha:g}) of {obj.get('statistic')} of "
        f"{output_label(str(obj.get('output')))}"
    )


def _section(result: AnalysisResult) -> dict[str, Any]:
    """The result's design section as JSON data (the figures read its designs as records)."""
    if result.design is None:
        raise KeyError("the result has no design section")
    section: dict[str, Any] = result.design.model_dump(mode="json")
    return section


def _hover(doc: dict[str, Any], units: Sequence[str] = ()) -> str:
    """A design's variables, objectives (in ``units``, one per objective) and constraints."""
    parts = [
        f"{k} = {v:.5g} {pretty_unit(catalog.PARAMETER_UNITS.get(k, '-'))}"
        for k, v in doc["variables"].items()
    ]
    parts += [
        f"f{j + 1} = {v:.5g} {pretty_unit(units[j]) if j < len(units) else ''}".rstrip()
        for j, v in enumerate(doc["objectives"])
    ]
    parts += [f"Π({k}) = {v:.3g}" for k, v in doc["constraints"].items()]
    return "<br>".join(parts)


Design = dict[str, Any]
"""An evaluated design of the section: ``variables``, ``objectives``, ``constraints``, ..."""


def _designs(
    docs: Sequence[Design],
    x: Callable[[Design], Any],
    y: Callable[[Design], Any],
    name: str,
    units: Sequence[str] = (),
    **style: Any,
) -> dict[str, Any]:
    """The designs ``docs`` at ``(x(e), y(e))``, hovering their variables, objectives (in
    ``units``) and constraints; ``style``: the trace's mode, line and marker."""
    return scatter(
        x=[x(e) for e in docs],
        y=[y(e) for e in docs],
        name=name,
        text=[_hover(e, units) for e in docs],
        hoverinfo="text",
        **style,
    )


def _at(group: str, key: str | int) -> Callable[[Design], Any]:
    """A design's ``e[group][key]``: a variable by name or an objective by index."""
    return lambda e: e[group][key]


def fig_design(result: AnalysisResult, _: str | None = None) -> Figure:
    """The first objective over the design space (module docstring)."""
    d = _section(result)
    names = list(d["variable_ranges"])
    evaluated: list[Design] = d["evaluated"]
    best = evaluated[int(d["best_index"])]
    label = objective_label(d["objective_specs"][0])
    units = [objective_unit(o) for o in d["objective_specs"]]
    feas = [e for e in evaluated if e["feasible"]]
    infeas = [e for e in evaluated if not e["feasible"]]
    fig = new_figure()
    feasible: dict[str, Any]
    if len(names) == 1:
        n = names[0]
        feas = sorted(feas, key=lambda e: e["variables"][n])
        x, y = _at("variables", n), _at("objectives", 0)
        feasible = {"mode": "lines+markers", "line": {"color": "#2166ac"}, "marker": {"size": 5}}
        fig.update_xaxes(title_text=_variable_axis(n), range=list(d["variable_ranges"][n]))
        fig.update_yaxes(title_text=axis_title(label, units[0]))
    else:
        a, b = names[0], names[1]
        x, y = _at("variables", a), _at("variables", b)
        feasible = {
            "mode": "markers",
            "marker": {
                "size": 9,
                "color": [e["objectives"][0] for e in feas],
                "colorscale": "Viridis",
                "colorbar": {"title": {"text": f"objective [{pretty_unit(units[0])}]"}},
            },
        }
        fig.update_xaxes(title_text=_variable_axis(a), range=list(d["variable_ranges"][a]))
        fig.update_yaxes(title_text=_variable_axis(b), range=list(d["variable_ranges"][b]))
    fig.add_trace(_designs(feas, x, y, "feasible designs", units, **feasible))
    fig.add_trace(
        _designs(infeas, x, y, "infeasible designs", units, mode="markers", marker=_INFEASIBLE)
    )
    fig.add_trace(_designs([best], x, y, "best design", units, mode="markers", marker=_BEST))
    sub = (
        f"{d['designs']} designs by {d['method']}; color/curve: {label}; "
        f"crosses: a constraint's possibility of exceeding above {d['max_possibility']:g}"
    )
    return finish_figure(fig, "Robust design: the objective over the design space", sub)


def fig_design_pareto(result: AnalysisResult, _: str | None = None) -> Figure:
    """The feasible designs' worst cases of the two objectives and their Pareto front."""
    d = _section(result)
    specs = d["objective_specs"]
    if len(specs) != 2:
        raise KeyError("the Pareto figure needs two objectives")
    evaluated: list[Design] = d["evaluated"]
    best = evaluated[int(d["best_index"])]
    feas = [e for e in evaluated if e["feasible"]]
    front = sorted(d["pareto"], key=lambda e: e["objectives"][0])
    f1, f2 = _at("objectives", 0), _at("objectives", 1)
    units = [objective_unit(o) for o in specs]
    fig = new_figure()
    fig.add_trace(
        _designs(
            feas,
            f1,
            f2,
            "feasible designs",
            units,
            mode="markers",
            marker={"size": 5, "color": "#92c5de"},
        )
    )
    fig.add_trace(
        _designs(
            front,
            f1,
            f2,
            "Pareto front",
            units,
            mode="lines+markers",
            line={"color": "#2166ac", "shape": "hv"},
            marker={"size": 7},
        )
    )
    fig.add_trace(_designs([best], f1, f2, "best design", units, mode="markers", marker=_BEST))
    fig.update_xaxes(title_text=axis_title(objective_label(specs[0]), units[0]))
    fig.update_yaxes(title_text=axis_title(objective_label(specs[1]), units[1]))
    sub = f"{len(front)} non-dominated of {len(feas)} feasible designs ({d['designs']} evaluated)"
    return finish_figure(fig, "Robust design: Pareto front of the worst cases", sub)
