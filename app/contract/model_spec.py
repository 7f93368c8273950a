"""The spec's vehicle models (``model``): the quarter car, the half car and the full car (masses
kg, inertias kg·m², lengths m, stiffness N/m, damping N·s/m), told apart by ``model.type``."""

from __future__ import annotations

import functools
from collections.abc import Mapping
from typing import TYPE_CHECKING, Annotated, Any, ClassVar, Literal

from pydantic import (
    Discriminator,
    Field,
    SerializerFunctionWrapHandler,
    Tag,
    ValidationInfo,
    create_model,
    field_validator,
    model_serializer,
    model_validator,
)

from app.contract.catalog import VEHICLE_CLASSES
from app.contract.element_spec import DamperSpec, StopSpec
from app.contract.fuzzy_spec import (
    Param,
    SpecModel,
    catalog_description,
    is_param_value,
    positive_over_support,
    support_of,
    to_fuzzy,
)
from app.contract.physical import refuse_absurd, ride_absurd_message

if TYPE_CHECKING:
    VehicleClassName = str
else:  # the enum of the spec's JSON schema, from the catalog
    VehicleClassName = Literal[tuple(c.name for c in VEHICLE_CLASSES)]

__all__ = ["FullCarSpec", "HalfCarSpec", "ModelSpec", "QuarterCarSpec", "model_seat"]


def _check_one_damper(section: Any, where: str) -> None:
    """A corner's ``c1`` or its ``damper``, exactly one (``where``: the section's path with its
    dot, ``model.`` or ``model.front.``)."""
    c1 = getattr(section, "c1", None)
    if c1 is not None and section.damper is not None:
        raise ValueError(
            f"{where}c1 and {where}damper are both given: {where}damper replaces c1, give one"
        )
    if c1 is None and section.damper is None:
        raise ValueError(f"{where}c1: field required (or a {where}damper in its place)")


def _elements_given(section: Any, where: str) -> tuple[str, ...]:
    """The nonlinear elements a corner's section gives, as spec fields (``where`` + name)."""
    return tuple(
        f"{where}{name}"
        for name, on in (
            ("tire", section.tire == "unilateral"),
            ("damper", section.damper is not None),
            ("bump_stop", section.bump_stop is not None),
            ("rebound_stop", section.rebound_stop is not None),
        )
        if on
    )


def _omit_unset_elements(data: dict[str, Any]) -> dict[str, Any]:
    """A corner's dump without the elements and ``c1`` not given, nor a linear tire: sections
    without elements dump as before they existed."""
    for name in ("c1", "damper", "bump_stop", "rebound_stop"):
        if name in data and data[name] is None:
            del data[name]
    if data.get("tire") == "linear":
        del data["tire"]
    return data


class QuarterCarSpec(SpecModel):
    """The 2-DOF quarter-car of the paper's Eq. 8 (masses kg, stiffness N/m, damping N·s/m), with
    optional nonlinear elements (:mod:`app.contract.element_spec`): a unilateral tire, a
    damper replacing ``c1``, bump and rebound stops."""

    type: Literal["quarter_car"] = "quarter_car"
    m1: Param = Field(description=catalog_description("model.m1"))
    m2: Param = Field(description=catalog_description("model.m2"))
    k1: Param = Field(description=catalog_description("model.k1"))
    c1: Param | None = Field(
        default=None,
        description=catalog_description("model.c1") + " (give c1 or model.damper, not both)",
    )
    k2: Param = Field(description=catalog_description("model.k2"))
    g: Param = Field(9.81, description=catalog_description("model.g"))
    tire: Literal["linear", "unilateral"] = Field(
        default="linear",
        description="'linear': the tire force k2·(ξ − z2) can pull the wheel to the road; "
        "'unilateral': the contact force max(0, static load + k2·(ξ − z2)), the wheel flies "
        "while it is zero",
    )
    damper: DamperSpec | None = Field(
        default=None,
        description="a nonlinear damper replacing c1: {compression, rebound} (bilinear), "
        "{type: degressive, ...} or {type: table, points}",
    )
    bump_stop: StopSpec | None = Field(
        default=None, description="a progressive stop in compression (default: none)"
    )
    rebound_stop: StopSpec | None = Field(
        default=None, description="a progressive stop in extension (default: none)"
    )
    vehicle_class: VehicleClassName | None = Field(
        default=None,
        description="the kind of vehicle whose typical values the plausibility warnings compare "
        "with: " + ", ".join(c.name for c in VEHICLE_CLASSES) + " (default: inferred from the "
        "masses and the tire stiffness)",
    )

    check_positive = field_validator("m1", "m2", "k1", "c1", "k2", "g")(positive_over_support)
    check_physical = field_validator("m1", "m2", "k1", "c1", "k2", "g")(refuse_absurd("model"))

    @model_validator(mode="after")
    def _one_damper(self) -> QuarterCarSpec:
        _check_one_damper(self, "model.")
        return self

    @property
    def nonlinear_elements(self) -> tuple[str, ...]:
        """The nonlinear elements given (``model.tire``, ``model.damper``, ``model.bump_stop``,
        ``model.rebound_stop``): empty for the linear quarter car."""
        return _elements_given(self, "model.")

    @model_serializer(mode="wrap")
    def _omit_unset_class(self, handler: SerializerFunctionWrapHandler) -> dict[str, Any]:
        """``vehicle_class``, the elements and ``c1`` are left out when not given (the tire
        when linear), so specs without them dump as before."""
        data: dict[str, Any] = _omit_unset_elements(handler(self))
        if data.get("vehicle_class", 0) is None:
            del data["vehicle_class"]
        return data


def _ride_description(model: str, path: str) -> str:
    from app.contract.catalog import model_parameters

    p = next(p for p in model_parameters(model) if p.path == path)
    return f"{p.label} [{p.unit}]: {p.description}; typically {p.typical[0]:g} to {p.typical[1]:g}"


_NONNEGATIVE = frozenset({"c1", "k_arb", "c"})
"""Rates that may be 0 (no damper, no anti-roll bar); the seat's position may have any sign."""
_FINITE = frozenset({"x", "y"})


class _RideSection(SpecModel):
    """A part of a ride model: every parameter positive over its support, a damping rate or an
    anti-roll bar non-negative, a position any finite value (the field's path in the message),
    and none physically absurd (:func:`app.contract.physical.ride_absurd_message`)."""

    _model: ClassVar[str] = ""
    _prefix: ClassVar[str] = "model."

    @field_validator("*")
    @classmethod
    def _domain(cls, value: Any, info: ValidationInfo) -> Any:
        name = str(info.field_name)
        if not is_param_value(value) or name in _FINITE:
            return value
        lo, hi = support_of(value)
        if name in _NONNEGATIVE and lo < 0.0:
            raise ValueError(f"{name} must be >= 0 over its whole range, got {lo}")
        if name not in _NONNEGATIVE and lo <= 0.0:
            raise ValueError(f"{name} must be positive over its whole range, got {lo}")
        if cls._model:
            fz = to_fuzzy(value)
            ends = [(fz.peak, "")] if fz.is_crisp else [(fz.peak, " (peak)"), (lo, " (lower end)")]
            ends += [] if fz.is_crisp else [(hi, " (upper end)")]
            for x, what in ends:
                message = ride_absurd_message(cls._model, f"{cls._prefix}{name}", float(x), what)
                if message is not None:
                    raise ValueError(message)
        return value


class _AxleSection(_RideSection):
    """An axle of a ride model, with the quarter car's optional nonlinear elements
    (:mod:`app.contract.element_spec`): ``tire`` (``linear``/``unilateral``), a ``damper``
    replacing ``c1``, ``bump_stop`` and ``rebound_stop`` (clearances from the static
    equilibrium of the axle's corners). On the full car both corners of the axle take them."""

    tire: Literal["linear", "unilateral"] = Field(
        default="linear",
        description="'linear': the tire force k2·(ξ − z_wheel) can pull the wheel to the road; "
        "'unilateral': the contact force max(0, static corner load + k2·(ξ − z_wheel)), the "
        "wheel flies while it is zero",
    )
    damper: DamperSpec | None = Field(
        default=None,
        description="a nonlinear damper replacing the axle's c1: {compression, rebound} "
        "(bilinear), {type: degressive, ...} or {type: table, points}",
    )
    bump_stop: StopSpec | None = Field(
        default=None, description="a progressive stop in compression (default: none)"
    )
    rebound_stop: StopSpec | None = Field(
        default=None, description="a progressive stop in extension (default: none)"
    )

    @model_validator(mode="after")
    def _one_damper(self) -> _AxleSection:
        _check_one_damper(self, self._prefix)
        return self

    @property
    def nonlinear_elements(self) -> tuple[str, ...]:
        """The axle's nonlinear elements given, as spec fields (``model.front.tire``, ...)."""
        return _elements_given(self, self._prefix)

    @model_serializer(mode="wrap")
    def _omit_unset_elements(self, handler: SerializerFunctionWrapHandler) -> dict[str, Any]:
        """The elements and ``c1`` are left out when not given (the tire when linear), so axles
        without them dump as before."""
        return _omit_unset_elements(handler(self))


def _axle(model: str, axle: str, arb: bool) -> type[_AxleSection]:
    """The spec section of one axle of ``model`` (``front``/``rear``): its unsprung mass,
    suspension spring and damper (or a nonlinear ``damper``), tire, optional stops, and on the
    full car its anti-roll bar."""
    d = functools.partial(_ride_description, model)
    fields: dict[str, Any] = {
        "m2": (Param, Field(description=d(f"model.{axle}.m2"))),
        "k1": (Param, Field(description=d(f"model.{axle}.k1"))),
        "c1": (
            Param | None,
            Field(
                default=None,
                description=d(f"model.{axle}.c1") + f" (give c1 or model.{axle}.damper, not both)",
            ),
        ),
        "k2": (Param, Field(description=d(f"model.{axle}.k2"))),
    }
    if arb:
        fields["k_arb"] = (Param, Field(0.0, description=d(f"model.{axle}.k_arb")))
    name = f"{''.join(w.title() for w in model.split('_'))}{axle.title()}AxleSpec"
    section = create_model(name, __base__=_AxleSection, **fields)
    section._model, section._prefix = model, f"model.{axle}."
    return section


def _seat(model: str, lateral: bool) -> type[_RideSection]:
    """The seat-and-driver mass on a spring and damper, mounted on the body at ``x`` ahead of
    the CG (and ``y`` left of the centre line on the full car)."""
    d = functools.partial(_ride_description, model)
    fields: dict[str, Any] = {
        "m": (Param, Field(description=d("model.seat.m"))),
        "k": (Param, Field(description=d("model.seat.k"))),
        "c": (Param, Field(description=d("model.seat.c"))),
        "x": (Param, Field(0.0, description=d("model.seat.x"))),
    }
    if lateral:
        fields["y"] = (Param, Field(0.0, description=d("model.seat.y")))
    name = f"{''.join(w.title() for w in model.split('_'))}SeatSpec"
    section = create_model(name, __base__=_RideSection, **fields)
    section._model, section._prefix = model, "model.seat."
    return section


HalfCarFrontAxleSpec = _axle("half_car", "front", False)
HalfCarRearAxleSpec = _axle("half_car", "rear", False)
HalfCarSeatSpec = _seat("half_car", False)
FullCarFrontAxleSpec = _axle("full_car", "front", True)
FullCarRearAxleSpec = _axle("full_car", "rear", True)
FullCarSeatSpec = _seat("full_car", True)


class _Omits(SpecModel):
    """A model section whose optional ``seat`` is left out of its dump when not given, with the
    nonlinear elements of its axles."""

    @property
    def nonlinear_elements(self) -> tuple[str, ...]:
        """The nonlinear elements given on the axles (``model.front.tire``,
        ``model.rear.bump_stop``, ...): empty for the linear ride model."""
        return tuple(
            e for axle in ("front", "rear") for e in getattr(self, axle).nonlinear_elements
        )

    @model_serializer(mode="wrap")
    def _omit_unset(self, handler: SerializerFunctionWrapHandler) -> dict[str, Any]:
        data: dict[str, Any] = handler(self)
        if data.get("seat", 0) is None:
            del data["seat"]
        return data


class HalfCarSpec(_RideSection, _Omits):
    """The half car (pitch plane): the body's heave and pitch on a front and a rear axle, each
    axle's values the whole axle's (both wheels); optionally a seat. Sign conventions:
    :mod:`app.engine.ride`."""

    _model: ClassVar[str] = "half_car"

    type: Literal["half_car"]
    m1: Param = Field(description=_ride_description("half_car", "model.m1"))
    Iy: Param = Field(description=_ride_description("half_car", "model.Iy"))
    a: Param = Field(description=_ride_description("half_car", "model.a"))
    b: Param = Field(description=_ride_description("half_car", "model.b"))
    front: HalfCarFrontAxleSpec  # type: ignore[valid-type]
    rear: HalfCarRearAxleSpec  # type: ignore[valid-type]
    seat: HalfCarSeatSpec | None = None  # type: ignore[valid-type]
    g: Param = Field(9.81, description=_ride_description("half_car", "model.g"))


class FullCarSpec(_RideSection, _Omits):
    """The full car: the body's heave, pitch and roll on four corners (each axle's values per
    corner, left and right alike) with an anti-roll bar per axle; optionally a seat. Sign
    conventions: :mod:`app.engine.ride`."""

    _model: ClassVar[str] = "full_car"

    type: Literal["full_car"]
    m1: Param = Field(description=_ride_description("full_car", "model.m1"))
    Iy: Param = Field(description=_ride_description("full_car", "model.Iy"))
    Ix: Param = Field(description=_ride_description("full_car", "model.Ix"))
    a: Param = Field(description=_ride_description("full_car", "model.a"))
    b: Param = Field(description=_ride_description("full_car", "model.b"))
    track: Param = Field(description=_ride_description("full_car", "model.track"))
    front: FullCarFrontAxleSpec  # type: ignore[valid-type]
    rear: FullCarRearAxleSpec  # type: ignore[valid-type]
    seat: FullCarSeatSpec | None = None  # type: ignore[valid-type]
    g: Param = Field(9.81, description=_ride_description("full_car", "model.g"))


def _model_kind(v: Any) -> str:
    """The model's type tag (a model without one is the quarter car, as before the tag)."""
    if isinstance(v, Mapping):
        t = v.get("type", "quarter_car")
        return t if isinstance(t, str) else "missing"
    return str(getattr(v, "type", "quarter_car"))


ModelSpec = Annotated[
    Annotated[QuarterCarSpec, Tag("quarter_car")]
    | Annotated[HalfCarSpec, Tag("half_car")]
    | Annotated[FullCarSpec, Tag("full_car")],
    Discriminator(
        _model_kind,
        custom_error_type="invalid_model",
        custom_error_message="model.type must be 'quarter_car', 'half_car' or 'full_car'",
    ),
]
"""The spec's ``model``: the quarter car, the half car or the full car, by ``type``."""


def model_seat(model: Any) -> bool:
    """Whether a model section has a seat."""
    return getattr(model, "seat", None) is not None
