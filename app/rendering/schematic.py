"""The schematic of a vehicle model: which parameter sits where, as one self-contained SVG.

:func:`model_schematic` draws the quarter car (one corner), the half car (a side view: the body
on its front and rear axle, each a spring and a damper over the unsprung mass on its tire) or the
full car (the side view and a plan view: the four corners, the track, the anti-roll bars), each
with the optional seat. Every element is labelled with its parameter's symbol and, when given,
its value and unit; its tooltip (``<title>``) is the catalog's label and dotted path. The report
embeds it (:mod:`app.rendering.report`) and the API serves it
(``GET /api/v1/models/{type}/schematic.svg``) for the dashboard's model picker: one drawing for
both.

The geometry follows the model's sign conventions (:mod:`app.engine.ride`): the car travels to
the right, so the front axle is on the right (where the road arrives first), ``a`` is the CG to
the front axle and ``b`` to the rear, the seat sits ``x`` ahead of the CG and (plan view) ``y``
left of the centre line, the plan view seen from above with the car's left at the top.
"""

from __future__ import annotations

import html
import math
from collections.abc import Mapping

from app.contract import catalog
from app.contract.unit_slips import pretty
from app.engine.nonlinear import ELEMENT_PARAMETERS

__all__ = ["model_schematic", "schematic_values"]

_W, _H = 640, 330
_ROAD_Y = 290
_BODY_TOP, _BODY_BOTTOM = 92, 128
_WHEEL_TOP, _WHEEL_BOTTOM = 178, 206
_STROKE = "#1f2937"
_MUTED = "#6b7280"
_FILL = "#e5e7eb"
_FUZZY = "#fde68a"


def _e(text: object) -> str:
    return html.escape(str(text), quote=True)


class _Canvas:
    """SVG primitives with the catalog's labels: every parameter drawn once, with its tooltip."""

    def __init__(self, model: str, values: Mapping[str, str], fuzzy: frozenset[str]) -> None:
        self.parts: list[str] = []
        self.model = model
        self.values = values
        self.fuzzy = fuzzy
        self.entries = {p.path: p for p in catalog.model_parameters(model)}

    def add(self, svg: str) -> None:
        self.parts.append(svg)

    def label(
        self, x: float, y: float, path: str, anchor: str = "start", inline: bool = False
    ) -> None:
        """The symbol of ``path`` at (x, y), its value below it (beside it: ``inline``), its
        catalog label as tooltip."""
        p = self.entries.get(path)
        symbol = p.symbol.rsplit(".", 1)[-1] if p is not None else path.rsplit(".", 1)[-1]
        tip = f"{p.label} ({path})" if p is not None else path
        value = self.values.get(path)
        mark = " class='fuzzy-param'" if path in self.fuzzy else ""
        text = (
            f"<text x='{x:.1f}' y='{y:.1f}' text-anchor='{anchor}' font-size='13' "
            f"font-style='italic' fill='{_STROKE}'{mark}>{_e(symbol)}</text>"
        )
        if value and inline:
            text = (
                f"<text x='{x:.1f}' y='{y:.1f}' text-anchor='{anchor}' font-size='13' "
                f"fill='{_STROKE}'{mark}><tspan font-style='italic'>{_e(symbol)}</tspan>"
                f"<tspan font-size='10.5' fill='{_MUTED}'> {_e(value)}</tspan></text>"
            )
        elif value:
            text += (
                f"<text x='{x:.1f}' y='{y + 13:.1f}' text-anchor='{anchor}' font-size='10.5' "
                f"fill='{_MUTED}'>{_e(value)}</text>"
            )
        self.add(f"<g data-param='{_e(path)}'><title>{_e(tip)}</title>{text}</g>")

    def caption(self, x: float, y: float, text: str, anchor: str = "middle") -> None:
        self.add(
            f"<text x='{x:.1f}' y='{y:.1f}' text-anchor='{anchor}' font-size='11' "
            f"fill='{_MUTED}'>{_e(text)}</text>"
        )

    def box(self, x0: float, y0: float, x1: float, y1: float, path: str | None = None) -> None:
        fill = _FUZZY if path in self.fuzzy else _FILL
        self.add(
            f"<rect x='{x0:.1f}' y='{y0:.1f}' width='{x1 - x0:.1f}' height='{y1 - y0:.1f}' "
            f"rx='3' fill='{fill}' stroke='{_STROKE}' stroke-width='1.4'/>"
        )

    def line(self, x0: float, y0: float, x1: float, y1: float, dash: bool = False) -> None:
        extra = " stroke-dasharray='4 3'" if dash else ""
        self.add(
            f"<line x1='{x0:.1f}' y1='{y0:.1f}' x2='{x1:.1f}' y2='{y1:.1f}' "
            f"stroke='{_STROKE}' stroke-width='1.3'{extra}/>"
        )

    def spring(self, x: float, y0: float, y1: float, path: str | None = None) -> None:
        """A coil between heights y0 (top) and y1 (bottom) at x."""
        n, amp = 6, 7.0
        lead = (y1 - y0) * 0.15
        pts = [(x, y0), (x, y0 + lead)]
        step = (y1 - y0 - 2 * lead) / (2 * n)
        for i in range(2 * n):
            pts.append((x + (amp if i % 2 == 0 else -amp), y0 + lead + step * (i + 0.5)))
        pts += [(x, y1 - lead), (x, y1)]
        d = " ".join(f"{px:.1f},{py:.1f}" for px, py in pts)
        color = "#b45309" if path in self.fuzzy else _STROKE
        self.add(f"<polyline points='{d}' fill='none' stroke='{color}' stroke-width='1.4'/>")

    def damper(self, x: float, y0: float, y1: float, path: str | None = None) -> None:
        """A dashpot between heights y0 (top) and y1 (bottom) at x."""
        mid = (y0 + y1) / 2
        color = "#b45309" if path in self.fuzzy else _STROKE
        self.add(
            f"<g stroke='{color}' stroke-width='1.4' fill='none'>"
            f"<line x1='{x:.1f}' y1='{y0:.1f}' x2='{x:.1f}' y2='{mid - 4:.1f}'/>"
            f"<line x1='{x - 8:.1f}' y1='{mid - 4:.1f}' x2='{x + 8:.1f}' y2='{mid - 4:.1f}'/>"
            f"<polyline points='{x - 10:.1f},{mid - 12:.1f} {x - 10:.1f},{mid + 8:.1f} "
            f"{x + 10:.1f},{mid + 8:.1f} {x + 10:.1f},{mid - 12:.1f}'/>"
            f"<line x1='{x:.1f}' y1='{mid + 8:.1f}' x2='{x:.1f}' y2='{y1:.1f}'/></g>"
        )

    def arrow(self, x0: float, x1: float, y: float, path: str) -> None:
        """A dimension line from x0 to x1 at height y, labelled with ``path`` at its middle."""
        self.add(
            f"<g stroke='{_MUTED}' stroke-width='1'>"
            f"<line x1='{x0:.1f}' y1='{y:.1f}' x2='{x1:.1f}' y2='{y:.1f}'/>"
            f"<line x1='{x0:.1f}' y1='{y - 4:.1f}' x2='{x0:.1f}' y2='{y + 4:.1f}'/>"
            f"<line x1='{x1:.1f}' y1='{y - 4:.1f}' x2='{x1:.1f}' y2='{y + 4:.1f}'/></g>"
        )
        self.label((x0 + x1) / 2, y - 5, path, "middle", inline=True)

    def road(self, x0: float, x1: float) -> None:
        self.line(x0, _ROAD_Y, x1, _ROAD_Y)
        for x in range(int(x0) + 6, int(x1), 14):
            self.line(x, _ROAD_Y, x - 7, _ROAD_Y + 7)

    def svg(self, width: int, title: str) -> str:
        return (
            f"<svg xmlns='http://www.w3.org/2000/svg' class='model-schematic' "
            f"viewBox='0 0 {width} {_H}' width='{width}' height='{_H}' role='img' "
            f"aria-label='{_e(title)}' font-family='system-ui, sans-serif'>"
            f"<title>{_e(title)}</title>{''.join(self.parts)}</svg>"
        )


def _corner(c: _Canvas, x: float, prefix: str, name: str) -> None:
    """One corner under the body at x: spring and damper, the unsprung mass, the tire."""
    c.spring(x - 16, _BODY_BOTTOM, _WHEEL_TOP, f"{prefix}k1")
    c.label(x - 30, (_BODY_BOTTOM + _WHEEL_TOP) / 2 + 4, f"{prefix}k1", "end")
    c.damper(x + 16, _BODY_BOTTOM, _WHEEL_TOP, f"{prefix}c1")
    c.label(x + 30, (_BODY_BOTTOM + _WHEEL_TOP) / 2 + 4, f"{prefix}c1")
    c.box(x - 42, _WHEEL_TOP, x + 42, _WHEEL_BOTTOM, f"{prefix}m2")
    c.label(x, _WHEEL_BOTTOM - 10, f"{prefix}m2", "middle", inline=True)
    c.spring(x, _WHEEL_BOTTOM, _ROAD_Y, f"{prefix}k2")
    c.label(x + 14, (_WHEEL_BOTTOM + _ROAD_Y) / 2 + 4, f"{prefix}k2")
    if name:
        c.caption(x, _ROAD_Y + 20, name)


def _seat(c: _Canvas, x: float) -> None:
    """The seat-and-driver mass on its spring and damper, on top of the body at x."""
    top = 24
    c.box(x - 38, top, x + 38, top + 22, "model.seat.m")
    c.label(x, top + 15, "model.seat.m", "middle", inline=True)
    c.spring(x - 12, top + 22, _BODY_TOP, "model.seat.k")
    c.label(x - 24, top + 36, "model.seat.k", "end")
    c.damper(x + 12, top + 22, _BODY_TOP, "model.seat.c")
    c.label(x + 26, top + 36, "model.seat.c")


def _quarter(values: Mapping[str, str], fuzzy: frozenset[str]) -> str:
    c = _Canvas("quarter_car", values, fuzzy)
    x = 200.0
    c.road(80, 320)
    c.box(130, _BODY_TOP, 270, _BODY_BOTTOM, "model.m1")
    c.label(x, _BODY_TOP + 22, "model.m1", "middle", inline=True)
    _corner(c, x, "model.", "")
    c.caption(x, _BODY_TOP - 12, "one corner of the car (the paper's Eq. 8)")
    # the optional nonlinear elements' parameters (app.contract.element_spec), in a column
    # (drawn for every quarter car: the dashboard's model picker shows what can be added)
    c.caption(330, _BODY_TOP - 12, "optional nonlinear elements", "start")
    for i, path in enumerate(ELEMENT_PARAMETERS):
        c.label(330, _BODY_TOP + 8 + 28 * i, path)
    return c.svg(
        500,
        "quarter-car model: body mass m1 on spring k1 and damper c1 over the "
        "wheel mass m2 on its tire k2",
    )


def _side(c: _Canvas, seat: bool, geometry: Mapping[str, float]) -> None:
    """The side view: the rear axle on the left, the front on the right (travel to the right)."""
    a, b = geometry["a"], geometry["b"]
    rear_x, front_x = 140.0, 500.0
    per_m = (front_x - rear_x) / (a + b)
    cg = rear_x + per_m * b
    c.road(70, 590)
    c.box(90, _BODY_TOP, 550, _BODY_BOTTOM, "model.m1")
    c.add(
        f"<g data-param='model.m1'><circle cx='{cg:.1f}' cy='{(_BODY_TOP + _BODY_BOTTOM) / 2:.1f}'"
        f" r='6' fill='white' stroke='{_STROKE}' stroke-width='1.4'/>"
        f"<path d='M{cg:.1f},{(_BODY_TOP + _BODY_BOTTOM) / 2 - 6:.1f} a6,6 0 0,1 6,6 h-6 z "
        f"M{cg:.1f},{(_BODY_TOP + _BODY_BOTTOM) / 2 + 6:.1f} a6,6 0 0,1 -6,-6 h6 z' "
        f"fill='{_STROKE}'/></g>"
    )
    mid = (_BODY_TOP + _BODY_BOTTOM) / 2
    c.label(cg + 12, mid - 2, "model.m1")
    c.label(cg - 12, mid - 2, "model.Iy", "end")
    _corner(c, rear_x, "model.rear.", "rear")
    _corner(c, front_x, "model.front.", "front")
    c.arrow(rear_x, cg, _ROAD_Y + 36, "model.b")
    c.arrow(cg, front_x, _ROAD_Y + 36, "model.a")
    c.add(
        f"<text x='582' y='{_BODY_TOP - 8}' text-anchor='end' font-size='11' fill='{_MUTED}'>"
        "travel →</text>"
    )
    if seat:
        sx = min(max(cg + per_m * geometry.get("x", 0.0), 130.0), 510.0)
        _seat(c, sx)
        y = _BODY_TOP - 6
        if abs(sx - cg) > 1.0:
            c.line(cg, y, sx, y, dash=True)
            c.line(cg, y, cg, _BODY_TOP, dash=True)
        left = min(cg, sx) - 44 if sx < cg else max(cg, sx) + 44
        c.label(left, y + 4, "model.seat.x", "end" if sx < cg else "start", inline=True)


def _plan(c: _Canvas, x0: float, seat: bool, geometry: Mapping[str, float]) -> None:
    """The plan view from above (travel to the right, the car's left at the top)."""
    a, b, track = geometry["a"], geometry["b"], geometry.get("track", 1.522)
    top, bottom = 70.0, 250.0
    rear_x, front_x = x0 + 40, x0 + 220
    per_m = (front_x - rear_x) / (a + b)
    cg_x = rear_x + per_m * b
    mid = (top + bottom) / 2
    c.add(
        f"<rect x='{x0 + 20}' y='{top + 12}' width='220' height='{bottom - top - 24}' rx='10' "
        f"fill='none' stroke='{_MUTED}' stroke-width='1.2'/>"
    )
    for x, axle in ((rear_x, "rear"), (front_x, "front")):
        for y, side in ((top, "left"), (bottom, "right")):
            c.box(x - 18, y - 9, x + 18, y + 9)
            c.caption(x, y + (-14 if side == "left" else 24), f"{axle} {side}")
        c.line(x, top + 9, x, bottom - 9, dash=True)
        c.label(x + 5, top + 36, f"model.{axle}.k_arb")
    c.add(f"<circle cx='{cg_x:.1f}' cy='{mid:.1f}' r='5' fill='{_STROKE}'/>")
    c.label(cg_x + 8, mid + 18, "model.Ix")
    c.add(
        f"<g stroke='{_MUTED}' stroke-width='1'><line x1='{x0 + 262}' y1='{top}' "
        f"x2='{x0 + 262}' y2='{bottom}'/><line x1='{x0 + 258}' y1='{top}' x2='{x0 + 266}' "
        f"y2='{top}'/><line x1='{x0 + 258}' y1='{bottom}' x2='{x0 + 266}' y2='{bottom}'/></g>"
    )
    c.label(x0 + 268, mid + 4, "model.track")
    if seat:
        sx = cg_x + per_m * geometry.get("x", 0.0)
        sy = mid - (bottom - top) / track * geometry.get("y", 0.0)
        c.add(
            f"<rect x='{sx - 9:.1f}' y='{sy - 9:.1f}' width='18' height='18' rx='3' "
            f"fill='{_FILL}' stroke='{_STROKE}'/>"
        )
        c.line(sx, mid, sx, sy, dash=True)
        c.label(sx - 4, (mid + sy) / 2 + 4, "model.seat.y", "end", inline=True)
    c.caption(x0 + 130, top - 36, "plan view (from above)")


_GEOMETRY = {"a": 1.011, "b": 1.803, "track": 1.522, "x": -0.35, "y": 0.37}
"""Where the drawing puts the CG and the seat without a spec: the ride presets' mid-size car."""


def model_schematic(
    model: str,
    seat: bool = False,
    values: Mapping[str, str] | None = None,
    fuzzy: frozenset[str] | set[str] = frozenset(),
    geometry: Mapping[str, float] | None = None,
) -> str:
    """The SVG of ``model`` (``quarter_car``, ``half_car``, ``full_car``; ``seat`` for the ride
    models): every parameter's symbol at its element, ``values`` (path → text, e.g. from
    :func:`schematic_values`) printed beside it, the ``fuzzy`` paths' elements shaded;
    ``geometry`` {``a``, ``b``, ``track``, ``x``, ``y``} [m] places the CG and the seat to scale
    (default: the ride presets' mid-size car). KeyError for an unknown model."""
    if model not in catalog.MODEL_TYPES:
        raise KeyError(f"unknown model {model!r}; known: {', '.join(catalog.MODEL_TYPES)}")
    vals = dict(values or {})
    marks = frozenset(fuzzy)
    if model == "quarter_car":
        return _quarter(vals, marks)
    geo = {**_GEOMETRY, **(geometry or {})}
    c = _Canvas(model, vals, marks)
    _side(c, seat, geo)
    width = 630
    if model == "full_car":
        _plan(c, 620.0, seat, geo)
        width = 950
    # the axles' optional nonlinear elements' parameters (app.contract.model_spec), a column
    # per axle
    c.caption(width + 10, _BODY_TOP - 40, "optional nonlinear elements", "start")
    for k, axle in enumerate(("front", "rear")):
        x = width + 10 + 120 * k
        c.caption(x, _BODY_TOP - 20, axle, "start")
        paths = [p for p in c.entries if p.startswith(f"model.{axle}.") and p.count(".") == 3]
        for i, path in enumerate(paths):
            c.label(x, _BODY_TOP + 8 + 28 * i, path)
    width += 250
    c.caption(320, 14, f"{model.replace('_', ' ')}{' with a seat' if seat else ''}: side view")
    return c.svg(width, f"{model.replace('_', ' ')} model{' with a seat' if seat else ''}")


_GEOMETRY_RANGE = {
    "model.a": (0.05, 10.0),
    "model.b": (0.05, 10.0),
    "model.track": (0.2, 5.0),
    "model.seat.x": (-5.0, 5.0),
    "model.seat.y": (-2.5, 2.5),
}
"""Geometry the drawing places to scale [m]; a value outside (a draft being typed, an absurd
entry the spec's validation refuses) falls back to the default drawing instead of breaking it."""


def _finite(x: object) -> float | None:
    """``x`` as a float when it is a finite real number (not a bool), else None."""
    if isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x):
        return float(x)
    return None


def _quantity(x: float, unit: str) -> str:
    """``19960 N/m`` → ``19.96 kN/m``: a force unit with a k prefix from 10⁴ on."""
    if unit.startswith("N") and abs(x) >= 1e4:
        return f"{x / 1e3:.4g} k{unit}"
    return f"{x:.4g} {unit}".strip()


def _quantity_range(lo: float, hi: float, unit: str) -> str:
    """``14875``, ``20125`` N/m → ``14.88–20.12 kN/m``: both ends in the upper end's prefix."""
    if unit.startswith("N") and max(abs(lo), abs(hi)) >= 1e4:
        return f"{lo / 1e3:.4g}–{hi / 1e3:.4g} k{unit}"
    return f"{lo:.4g}–{hi:.4g} {unit}".strip()


def schematic_values(
    spec: Mapping[str, object],
) -> tuple[dict[str, str], set[str], dict[str, float]]:
    """From a spec document: each model parameter's value as text with its unit (a fuzzy one as
    ``lower–upper``), the fuzzy parameters' paths, and the geometry for :func:`model_schematic`
    (``a``, ``b``, ``track``, the seat's ``x``, ``y``; a fuzzy one at its peak)."""
    model = spec.get("model")
    geometry: dict[str, float] = {}
    if not isinstance(model, dict):
        return {}, set(), geometry
    kind = str(model.get("type", "quarter_car"))
    units = {p.path: p.unit for p in catalog.model_parameters(kind)}
    out: dict[str, str] = {}
    fuzzy: set[str] = set()

    def walk(doc: Mapping[str, object], prefix: str) -> None:
        for key, value in doc.items():
            path = f"{prefix}{key}"
            if path not in units:
                if isinstance(value, dict) and "type" not in value:
                    walk(value, f"{path}.")
                continue
            unit = "" if units[path] == "-" else pretty(units[path])
            peak: float | None = None
            number = _finite(value)
            if number is not None:
                peak = number
                out[path] = _quantity(number, unit)
            elif isinstance(value, dict):
                lo, hi = _finite(value.get("lower")), _finite(value.get("upper"))
                if lo is None or hi is None:
                    continue
                out[path] = _quantity_range(lo, hi, unit)
                fuzzy.add(path)
                core = value.get("peak", value.get("core"))
                peak = _finite(core[0] if isinstance(core, list) and core else core)
                peak = lo if peak is None else peak
            leaf = path.rsplit(".", 1)[-1]
            low, high = _GEOMETRY_RANGE.get(path, (math.inf, -math.inf))
            if peak is not None and low <= peak <= high:
                geometry[leaf] = peak

    walk(model, "model.")
    return out, fuzzy, geometry
