"""The quarter car's nonlinear elements in the spec: ``model.damper`` (bilinear, degressive or a
measured force-velocity table, replacing ``model.c1``), ``model.bump_stop`` and
``model.rebound_stop`` (a clearance from static equilibrium and a progressive force table). The
tire (``model.tire``) is a plain field of the quarter car. Rates N·s/m, degressivities s/m,
clearances and penetrations m, forces N; the rates, degressivities and clearances may be fuzzy.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import Discriminator, Field, Tag, ValidationInfo, field_validator

from app.contract.fuzzy_spec import Param, SpecModel, catalog_description, support_of
from app.contract.physical import refuse_absurd
from app.engine.nonlinear import ADAMS_STOP_TABLE

__all__ = [
    "BilinearDamperSpec",
    "DamperSpec",
    "DegressiveDamperSpec",
    "StopSpec",
    "TableDamperSpec",
]

Pair = tuple[float, float]


def _positive(cls: Any, value: Any, info: ValidationInfo) -> Any:
    lo, _ = support_of(value)
    if lo <= 0.0:
        raise ValueError(f"{info.field_name} must be positive over its whole range, got {lo}")
    return value


def _nonnegative(cls: Any, value: Any, info: ValidationInfo) -> Any:
    lo, _ = support_of(value)
    if lo < 0.0:
        raise ValueError(
            f"{info.field_name} must be >= 0 over its whole range (a negative degressivity gives "
            f"a damper of negative slope), got {lo}"
        )
    return value


def _check_table(points: list[Pair], what: str) -> list[Pair]:
    """At least two points, the first column strictly increasing, the force never decreasing
    (a negative slope is refused)."""
    if len(points) < 2:
        raise ValueError(f"{what} needs at least two [x, y] points")
    for i in range(1, len(points)):
        if not points[i][0] > points[i - 1][0]:
            raise ValueError(
                f"{what}[{i}]: the first column must be strictly increasing "
                f"({points[i][0]:g} after {points[i - 1][0]:g})"
            )
        if points[i][1] < points[i - 1][1]:
            raise ValueError(
                f"{what}[{i}]: the force decreases ({points[i][1]:g} after "
                f"{points[i - 1][1]:g}): a negative slope is refused"
            )
    return points


class BilinearDamperSpec(SpecModel):
    """A damper with one rate in compression (the suspension shortening) and one in rebound."""

    type: Literal["bilinear"] = "bilinear"
    compression: Param = Field(description=catalog_description("model.damper.compression"))
    rebound: Param = Field(description=catalog_description("model.damper.rebound"))

    check_positive = field_validator("compression", "rebound")(_positive)
    check_physical = field_validator("compression", "rebound")(refuse_absurd("model.damper"))


class DegressiveDamperSpec(SpecModel):
    """``F = c·v/(1 + d·|v|)`` with each direction's ``c`` and ``d`` (Chrono's
    DegressiveDamperForce): c = 1000 N·s/m, d = 1 s/m at 1 m/s gives 500 N."""

    type: Literal["degressive"]
    compression: Param = Field(description=catalog_description("model.damper.compression"))
    rebound: Param = Field(description=catalog_description("model.damper.rebound"))
    compression_degressivity: Param = Field(
        0.0, description=catalog_description("model.damper.compression_degressivity")
    )
    rebound_degressivity: Param = Field(
        0.0, description=catalog_description("model.damper.rebound_degressivity")
    )

    check_positive = field_validator("compression", "rebound")(_positive)
    check_degressivity = field_validator("compression_degressivity", "rebound_degressivity")(
        _nonnegative
    )
    check_physical = field_validator("compression", "rebound")(refuse_absurd("model.damper"))


class TableDamperSpec(SpecModel):
    """A measured force-velocity curve ``[[v m/s, F N], ...]``, piecewise linear through the
    points, extrapolated with the end slopes; it must pass through (0, 0)."""

    type: Literal["table"]
    points: Annotated[list[Pair], Field(min_length=2, max_length=64)] = Field(
        description="[[v, F], ...]: velocity (rebound positive) [m/s], force [N]; v strictly "
        "increasing, F never decreasing, through (0, 0)"
    )

    @field_validator("points")
    @classmethod
    def _table(cls, v: list[Pair]) -> list[Pair]:
        _check_table(v, "points")
        xs = [p[0] for p in v]
        if not xs[0] <= 0.0 <= xs[-1]:
            raise ValueError("points must span v = 0 (compression and rebound)")
        i = next(i for i in range(1, len(v)) if xs[i] >= 0.0)
        (x0, y0), (x1, y1) = v[i - 1], v[i]
        f0 = y0 + (y1 - y0) * (0.0 - x0) / (x1 - x0)
        if abs(f0) > 1e-9 * max(1.0, max(abs(p[1]) for p in v)):
            raise ValueError(f"points must give zero force at v = 0, got {f0:g} N")
        if not (v[1][1] > v[0][1] and v[-1][1] > v[-2][1]):
            raise ValueError("points: the end slopes must be positive (they are extrapolated)")
        return v


def _damper_kind(value: Any) -> str:
    """The damper's kind: its ``type``, ``bilinear`` when not given."""
    if isinstance(value, dict):
        return str(value.get("type", "bilinear"))
    return str(getattr(value, "type", "bilinear"))


DamperSpec = Annotated[
    Annotated[BilinearDamperSpec, Tag("bilinear")]
    | Annotated[DegressiveDamperSpec, Tag("degressive")]
    | Annotated[TableDamperSpec, Tag("table")],
    Discriminator(_damper_kind),
]
"""``model.damper``: ``{"compression", "rebound"}`` (bilinear), ``{"type": "degressive", ...}``
or ``{"type": "table", "points": [...]}``."""


class StopSpec(SpecModel):
    """A progressive stop: engages ``clearance`` from static equilibrium, then the force of
    ``table`` at the penetration (piecewise linear, extrapolated with the last slope)."""

    clearance: Param = Field(description="clearance from static equilibrium [m], > 0")
    table: Annotated[list[Pair], Field(min_length=2, max_length=64)] = Field(
        default_factory=lambda: list(ADAMS_STOP_TABLE),
        description="[[penetration m, force N], ...] from [0, 0], both strictly increasing; "
        "default: the ADAMS/Car example stop that Project Chrono uses (100 kN/m up to 10 mm, "
        "progressively stiffer to 12.5 kN at 50 mm, then 11.25 MN/m)",
        # the factory's value in the JSON schema too, so that the dashboard offers the engine's
        # table and keeps no copy of it (GET /api/v1/schema, $defs.StopSpec.table.default)
        json_schema_extra={"default": [list(p) for p in ADAMS_STOP_TABLE]},
    )

    @field_validator("clearance")
    @classmethod
    def _clearance(cls, value: Any) -> Any:
        lo, _ = support_of(value)
        if lo <= 0.0:
            raise ValueError(f"clearance must be > 0 over its whole range, got {lo}")
        return value

    @field_validator("table")
    @classmethod
    def _table(cls, v: list[Pair]) -> list[Pair]:
        _check_table(v, "table")
        if tuple(v[0]) != (0.0, 0.0):
            raise ValueError("table must start at [0, 0] (no force at contact)")
        for i in range(1, len(v)):
            if not v[i][1] > v[i - 1][1]:
                raise ValueError(f"table[{i}]: the force must increase with the penetration")
        return v
