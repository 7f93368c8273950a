"""The ``elements`` figure: the force laws of the nonlinear elements as the spec gives them, at
the peak values of their fuzzy rates and clearances: the damper's force over the relative
velocity, the stops' forces over the working space (the bump stop's in compression, drawn
negative: it pushes the masses apart). The quarter car's one set (``model``), or a half or full
car's per axle (``model.front``, ``model.rear``: the front's solid, the rear's dashed and named
by their axle; a full car's left and right corner share their axle's)."""

from __future__ import annotations

from typing import Any

import numpy as np

from app.contract.results import AnalysisResult
from app.engine.nonlinear import ADAMS_STOP_TABLE, degressive_force, table_force
from app.rendering.figures._figure import Figure, scatter
from app.rendering.figures.style import COLORS, finish_figure, float_series, new_figure

__all__ = ["fig_elements", "has_elements"]


def _peak(value: Any) -> float | None:
    """A spec number's peak: the number, a triangular's ``peak``, a trapezoidal's core midpoint,
    the α = 1 cut's midpoint of ``cuts``; None for anything else."""
    if isinstance(value, int | float) and not isinstance(value, bool):
        return float(value)
    if not isinstance(value, dict):
        return None
    if "peak" in value:
        return float(value["peak"])
    if "core" in value:
        a, b = value["core"]
        return 0.5 * (float(a) + float(b))
    cuts = value.get("cuts")
    if isinstance(cuts, list) and cuts:
        top = max(cuts, key=lambda c: float(c.get("alpha", 0.0)))
        return 0.5 * (float(top["lower"]) + float(top["upper"]))
    return None


def _model(result: AnalysisResult) -> dict[str, Any]:
    model = result.spec.get("model")
    return model if isinstance(model, dict) else {}


_ELEMENT_KEYS = ("damper", "bump_stop", "rebound_stop")
#: The axles of a ride model and each one's line dash.
_AXLE_DASH = {"front": "solid", "rear": "dash"}


def _sections(result: AnalysisResult) -> list[tuple[str, dict[str, Any]]]:
    """The model sections whose elements the figure draws, ``(axle, section)``: the quarter
    car's ``("", model)``, a ride model's ``("front", model.front)`` and
    ``("rear", model.rear)`` (those with a damper or a stop)."""
    m = _model(result)
    sections = [("", m)] + [(a, m[a]) for a in _AXLE_DASH if isinstance(m.get(a), dict)]
    return [(a, s) for a, s in sections if any(isinstance(s.get(k), dict) for k in _ELEMENT_KEYS)]


def has_elements(result: AnalysisResult, _: str | None = None) -> bool:
    """Whether the spec's model has a nonlinear damper or a stop (the quarter car's, or one at
    an axle of a half or full car)."""
    return bool(_sections(result))


def _damper_curve(damper: dict[str, Any], v: np.ndarray) -> np.ndarray | None:
    kind = damper.get("type", "bilinear")
    if kind == "table":
        return table_force([tuple(p) for p in damper["points"]], v)
    cc, cr = _peak(damper.get("compression")), _peak(damper.get("rebound"))
    if cc is None or cr is None:
        return None
    dc = _peak(damper.get("compression_degressivity", 0.0)) or 0.0
    dr = _peak(damper.get("rebound_degressivity", 0.0)) or 0.0
    return degressive_force(v, cc, cr, dc, dr)


def fig_elements(result: AnalysisResult, _: str | None = None) -> Figure:
    """Damper force over the relative velocity (rebound positive) and stop forces over the
    working space, at the peak values; a ride model's per axle (front solid, rear dashed)."""
    fig = new_figure(
        2, ["damper force over the relative velocity", "stop forces over the working space"]
    )
    for axle, section in _sections(result):
        where = f"{axle} " if axle else ""
        dash = _AXLE_DASH.get(axle, "solid")
        damper = section.get("damper")
        if isinstance(damper, dict):
            v = np.linspace(-1.5, 1.5, 301)
            f = _damper_curve(damper, v)
            if f is not None:
                fig.add_trace(
                    scatter(
                        x=float_series(v),
                        y=float_series(f),
                        mode="lines",
                        name=f"{where}{damper.get('type', 'bilinear')} damper",
                        legendgroup=axle or None,
                        line={"color": COLORS["shape"], "dash": dash},
                    ),
                    row=1,
                    col=1,
                )
        for key, sign, color in (("bump_stop", -1.0, "lower"), ("rebound_stop", 1.0, "upper")):
            stop = section.get(key)
            gap = _peak(stop.get("clearance")) if isinstance(stop, dict) else None
            if not isinstance(stop, dict) or gap is None:
                continue
            table = [tuple(p) for p in stop.get("table", ADAMS_STOP_TABLE)]
            depth = np.linspace(0.0, float(table[-1][0]), 200)
            force = table_force(table, depth)
            fig.add_trace(
                scatter(
                    x=float_series(sign * (gap + depth)),
                    y=float_series(sign * force),
                    mode="lines",
                    name=f"{where}{key.replace('_', ' ')} (clearance {1000 * gap:.3g} mm)",
                    legendgroup=axle or None,
                    line={"color": COLORS[color], "dash": dash},
                ),
                row=2,
                col=1,
            )
    kind = _model(result).get("type")
    per = {"full_car": "each corner's (left and right alike)", "half_car": "each axle's"}
    fig.update_xaxes(title_text="relative velocity z1' − z2' [m/s] (rebound +)", row=1, col=1)
    fig.update_yaxes(title_text="force [N]", row=1, col=1)
    fig.update_xaxes(title_text="working space z1 − z2 [m] (extension +)", row=2, col=1)
    fig.update_yaxes(title_text="force on the suspension [N]", row=2, col=1)
    return finish_figure(
        fig,
        "The nonlinear elements' force laws",
        "at the peak values of their fuzzy rates and clearances"
        + (f"; front solid, rear dashed, {per[kind]}" if kind in per else ""),
        rows=2,
    )
