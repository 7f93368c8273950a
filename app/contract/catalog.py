"""The catalog: the one table of parameter, output and statistic names, units and labels.

Everything outside the engine that names a quantity reads it here: spec validation (the output and
statistic names, the parameter fields), the figures and the report (labels, units), the CLI's CSV
headers, the analysis result's input units and the API (``GET /api/v1/catalog``, which the
dashboard builds its editor from). The engine keeps only what its numerics need (names, order);
``tests/test_catalog.py`` checks that the catalog covers exactly the engine's names.

Units are SI, written as plain strings (``"m/s^2"``, ``"N s/m"``, ``"m^3"``; ``"-"`` for a
dimensionless quantity); :func:`app.rendering.figures.pretty_unit` typesets them.

Adding an output: the engine computes it, one :class:`Output` entry in :data:`OUTPUTS`, tests.
Adding a statistic: the engine computes it, one :class:`Statistic` entry in :data:`STATISTICS`,
tests (spec validation, figures and the API pick it up from here).

The typical ranges of :data:`PARAMETERS` are those of a passenger car (one corner for the
quarter-car): the editor's hints. The plausibility warnings (:mod:`app.contract.plausibility`) use
the ranges of the spec's vehicle class (:data:`VEHICLE_CLASSES`: given as ``model.vehicle_class``
or inferred from the masses, :func:`infer_vehicle_class`); only values far outside every class
(:mod:`app.contract.physical`) are refused.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Final, Literal

from app.engine.road import ISO8608_CLASSES

__all__ = [
    "ALL_OUTPUTS",
    "ALL_OUTPUT_NAMES",
    "HISTORY_STATISTICS",
    "MODEL_TYPES",
    "OUTPUTS",
    "OUTPUT_NAMES",
    "OUTPUT_UNITS",
    "PARAMETERS",
    "PARAMETER_UNITS",
    "SPECTRAL_STATISTICS",
    "STATISTICS",
    "VEHICLE_CLASSES",
    "HistoryStatisticName",
    "Output",
    "OutputName",
    "Parameter",
    "SpectralStatisticName",
    "Statistic",
    "UnitRule",
    "VehicleClass",
    "catalog_document",
    "infer_vehicle_class",
    "label_of",
    "model_outputs",
    "model_parameters",
    "output",
    "output_label",
    "parameter",
    "parameter_label",
    "spectral_statistics_of",
    "statistic",
    "statistic_names",
    "statistic_unit",
    "unit_of",
    "vehicle_class",
]

Section = Literal["model", "road"]
UnitRule = Literal["output", "dimensionless", "per_second"]
"""How a statistic's unit follows from its output's: the same unit, ``"-"``, or ``"1/s"``."""
Domain = Literal["history", "spectral"]
"""What a statistic is computed from: ``"history"``, one value per simulated time history;
``"spectral"``, the exact stationary-response statistic from the output's PSD
(:mod:`app.engine.spectral`). A name may exist in both domains (``rms``, ``weighted_rms``)."""


@dataclass(frozen=True)
class Parameter:
    """A model or road parameter, named by its dotted spec path (``model.m1``, ``road.G0``)."""

    path: str
    symbol: str
    """short symbol for equations and editor fields (``m1``, ``v``)"""
    unit: str
    label: str
    """the one wording used everywhere (figures, report, dashboard)"""
    typical: tuple[float, float]
    """(min, max) for a passenger car, in ``unit``; a hint, not a validation bound"""
    description: str

    @property
    def section(self) -> Section:
        """``"model"`` or ``"road"``: the spec section the parameter lives in."""
        section = self.path.split(".", 1)[0]
        assert section in ("model", "road")
        return section  # type: ignore[return-value]

    @property
    def field(self) -> str:
        """The field name inside its section (``m1``, ``G0``)."""
        return self.path.split(".", 1)[1]


@dataclass(frozen=True)
class Output:
    """A response quantity of the quarter-car, one value per time step."""

    name: str
    unit: str
    label: str
    sign: str
    """what a positive value means (all outputs are measured from the static equilibrium)"""
    weighting: str | None = None
    """the ISO 2631-1 frequency weighting of an acceleration its ``weighted_rms`` uses (``W_k``
    vertical, ``W_e`` rotational), ``None`` for an output it does not weight"""


@dataclass(frozen=True)
class Statistic:
    """A scalar reduction of an output that the analysis bounds per α-level."""

    name: str
    label: str
    domain: Domain
    outputs: tuple[str, ...] | None
    """the outputs it applies to; ``None`` for every output"""
    unit_rule: UnitRule
    models: tuple[str, ...] | None = None
    """the model types it applies to; ``None`` for every model"""

    def applies_to(self, output_name: str, model: str | None = None) -> bool:
        """Whether it applies to the output (of ``model``, if given)."""
        if model is not None and self.models is not None and model not in self.models:
            return False
        return self.outputs is None or output_name in self.outputs


_CLASS_A, _CLASS_H = ISO8608_CLASSES["A"], ISO8608_CLASSES["H"]
_FULL_CORNERS: Final[tuple[str, ...]] = ("front_left", "front_right", "rear_left", "rear_right")

PARAMETERS: Final[tuple[Parameter, ...]] = (
    Parameter(
        "model.m1",
        "m1",
        "kg",
        "sprung mass",
        (150.0, 700.0),
        "quarter body and passengers, one corner (a small car's rear to a loaded SUV's front)",
    ),
    Parameter(
        "model.m2",
        "m2",
        "kg",
        "unsprung mass",
        (20.0, 80.0),
        "wheel, axle, suspension",
    ),
    Parameter(
        "model.k1",
        "k1",
        "N/m",
        "suspension stiffness",
        (1.0e4, 8.0e4),
        "spring rate at the wheel (10-80 kN/m; body frequency about 1-1.8 Hz)",
    ),
    Parameter(
        "model.c1",
        "c1",
        "N s/m",
        "suspension damping",
        (500.0, 8000.0),
        "damper coefficient at the wheel (damping ratio about 0.2-0.5)",
    ),
    Parameter(
        "model.damper.compression",
        "c_c",
        "N s/m",
        "compression damping",
        (300.0, 6000.0),
        "damper rate in compression (the suspension shortening), replacing c1 with model.damper",
    ),
    Parameter(
        "model.damper.rebound",
        "c_r",
        "N s/m",
        "rebound damping",
        (500.0, 12000.0),
        "damper rate in rebound (extension); usually 2-4 times the compression rate",
    ),
    Parameter(
        "model.damper.compression_degressivity",
        "d_c",
        "s/m",
        "compression degressivity",
        (0.1, 10.0),
        "F = c·v/(1 + d·|v|) in compression: the force at |v| = 1/d is half the linear one",
    ),
    Parameter(
        "model.damper.rebound_degressivity",
        "d_r",
        "s/m",
        "rebound degressivity",
        (0.1, 10.0),
        "F = c·v/(1 + d·|v|) in rebound",
    ),
    Parameter(
        "model.bump_stop.clearance",
        "gap_b",
        "m",
        "bump-stop clearance",
        (0.01, 0.15),
        "compression from static equilibrium at which the bump stop engages",
    ),
    Parameter(
        "model.rebound_stop.clearance",
        "gap_r",
        "m",
        "rebound-stop clearance",
        (0.01, 0.15),
        "extension from static equilibrium at which the rebound stop engages",
    ),
    Parameter(
        "model.k2",
        "k2",
        "N/m",
        "tire stiffness",
        (1.0e5, 4.0e5),
        "radial tire stiffness (100-400 kN/m; wheel-hop frequency about 10-15 Hz)",
    ),
    Parameter(
        "model.g",
        "g",
        "m/s^2",
        "gravity",
        (9.78, 9.84),
        "for the static wheel load (9.78 at the equator to 9.83 at the poles)",
    ),
    Parameter(
        "road.G0",
        "G0",
        "m^3",
        "road roughness",
        (_CLASS_A.lower, _CLASS_H.upper),
        "displacement PSD at n0 (m³ = m²/(cycle/m)); from ISO 8608 class A's lower limit to "
        "class H's upper limit, class C is 256e-6",
    ),
    Parameter(
        "road.n0",
        "n0",
        "cycle/m",
        "reference spatial frequency",
        (0.1, 0.16),
        "ISO 8608 uses 0.1 cycle/m; 1/(2π) cycle/m (1 rad/m) in older literature",
    ),
    Parameter(
        "road.w",
        "w",
        "-",
        "waviness",
        (1.5, 3.0),
        "G(n) = G0·(n/n0)^(−w); ISO 8608 uses 2, measured roads 1.5-3",
    ),
    Parameter(
        "road.velocity",
        "v",
        "m/s",
        "vehicle speed",
        (1.0, 60.0),
        "constant forward speed (3.6-216 km/h)",
    ),
    Parameter(
        "road.scale",
        "scale",
        "-",
        "profile height scale",
        (0.5, 2.0),
        "factor on the heights of a measured profile",
    ),
)
"""Every model and road parameter, model first, in spec order."""

OUTPUTS: Final[tuple[Output, ...]] = (
    Output(
        "acceleration",
        "m/s^2",
        "sprung-mass acceleration",
        "z1'': positive upward",
        "W_k",
    ),
    Output(
        "tire_force",
        "N",
        "tire force",
        "k2·(ξ − z2), the dynamic tire load: positive when the tire is compressed beyond its "
        "static deflection",
    ),
    Output(
        "working_space",
        "m",
        "suspension working space",
        "z1 − z2: positive when the suspension extends (rebound), negative in compression",
    ),
    Output(
        "road_holding",
        "m",
        "road holding",
        "z2 − ξ: positive when the tire's deflection is below its static value (towards lift-off)",
    ),
    Output(
        "contact_force",
        "N",
        "tire contact force",
        "(m1 + m2)·g + tire_force, compressive positive: the static wheel load plus the dynamic "
        "tire load; below zero the tire has left the road (the linear model no longer holds "
        "there). Its RMS is that of the dynamic part about the static load (the tire force's)",
    ),
)
"""Every output, in the engine's order."""

MODEL_TYPES: Final[tuple[str, ...]] = ("quarter_car", "half_car", "full_car")
"""The vehicle models, the spec's ``model.type``: the paper's quarter car (one corner), the half car
(pitch plane: heave, pitch, two wheels) and the full car (heave, pitch, roll, four wheels); the
half and full car with an optional seat."""

_AXLE_TYPICAL: Final[dict[str, tuple[float, float]]] = {
    "m2": (20.0, 80.0),
    "k1": (1.0e4, 8.0e4),
    "c1": (500.0, 8000.0),
    "k2": (1.0e5, 4.0e5),
    "k_arb": (0.0, 8.0e4),
}
"""A passenger car's corner (the half car's axle values are twice these: both wheels)."""
_BODY_TYPICAL: Final[dict[str, tuple[float, float]]] = {
    "model.m1": (700.0, 2800.0),
    "model.Iy": (800.0, 5000.0),
    "model.Ix": (250.0, 1200.0),
    "model.a": (0.8, 2.0),
    "model.b": (0.8, 2.0),
    "model.track": (1.3, 1.8),
    "model.seat.m": (40.0, 160.0),
    "model.seat.k": (1.0e4, 1.5e5),
    "model.seat.c": (200.0, 3000.0),
    "model.seat.x": (-2.0, 2.0),
    "model.seat.y": (-1.0, 1.0),
    "model.g": (9.78, 9.84),
}
"""A mid-size passenger car's body (mass without the seat, inertias, CG position, track) and a
seat with its occupant (the body modes of 0.8-1.8 Hz, a seat mode of 3-5 Hz)."""


def _ride_parameter(model: str, info: Any) -> Parameter:
    path = str(info.path)
    field = path.split(".", 1)[1]
    if path in _BODY_TYPICAL:
        typical = _BODY_TYPICAL[path]
    else:
        lo, hi = _AXLE_TYPICAL[field.split(".")[-1]]
        factor = 2.0 if model == "half_car" else 1.0
        typical = (lo * factor, hi * factor)
    return Parameter(path, field, str(info.unit), str(info.label), typical, str(info.meaning))


_ELEMENT_RATES: Final[frozenset[str]] = frozenset({"damper.compression", "damper.rebound"})
"""The element parameters that are rates (the half car's axle takes both wheels': twice a
corner's); the degressivities and the clearances are the same per axle as per corner."""


def _axle_element_parameters(model: str, axle: str) -> tuple[Parameter, ...]:
    """The nonlinear elements' parameters of an axle of a ride model
    (``model.<axle>.damper.compression``, ..., ``model.<axle>.rebound_stop.clearance``): the
    quarter car's entries, per axle (both corners of a full-car axle take them)."""
    whose = "the whole axle's (both wheels)" if model == "half_car" else "each corner of the axle"
    out = []
    for p in PARAMETERS:
        field = p.path.split(".", 1)[1]
        if not field.startswith(("damper.", "bump_stop.", "rebound_stop.")):
            continue
        factor = 2.0 if model == "half_car" and field in _ELEMENT_RATES else 1.0
        out.append(
            Parameter(
                f"model.{axle}.{field}",
                f"{axle}.{p.symbol}",
                p.unit,
                f"{axle} {p.label}",
                (p.typical[0] * factor, p.typical[1] * factor),
                f"{p.description.replace(' with model.damper', f' with model.{axle}.damper')}; "
                f"{whose}",
            )
        )
    return tuple(out)


def _with_axle_elements(model: str, params: tuple[Parameter, ...]) -> tuple[Parameter, ...]:
    """``params`` with each axle's element parameters after its last own parameter."""
    out: list[Parameter] = []
    for i, p in enumerate(params):
        out.append(p)
        for axle in ("front", "rear"):
            prefix = f"model.{axle}."
            last = p.path.startswith(prefix) and not (
                i + 1 < len(params) and params[i + 1].path.startswith(prefix)
            )
            if last:
                out += _axle_element_parameters(model, axle)
    return tuple(out)


def _model_tables() -> tuple[
    dict[str, tuple[Parameter, ...]], dict[tuple[str, bool], tuple[Output, ...]]
]:
    from app.engine.models import vehicle_model

    road = tuple(p for p in PARAMETERS if p.section == "road")
    quarter_outputs = OUTPUTS
    params: dict[str, tuple[Parameter, ...]] = {
        "quarter_car": PARAMETERS,
    }
    outputs: dict[tuple[str, bool], tuple[Output, ...]] = {("quarter_car", False): quarter_outputs}
    for name in ("half_car", "full_car"):
        full = vehicle_model(name, seat=True)
        own = tuple(_ride_parameter(name, i) for i in full.parameters)
        params[name] = (*_with_axle_elements(name, own), *road)
        for seat in (False, True):
            m = vehicle_model(name, seat)
            outputs[(name, seat)] = tuple(
                Output(o.name, o.unit, o.label, o.meaning, o.weighting) for o in m.outputs
            )
    return params, outputs


_MODEL_PARAMETERS, _MODEL_OUTPUTS = _model_tables()


def model_parameters(model: str = "quarter_car") -> tuple[Parameter, ...]:
    """Every parameter of a model type (a ride model's seat parameters included: they apply with
    a seat) and the road's, in spec order."""
    try:
        return _MODEL_PARAMETERS[model]
    except KeyError:
        raise KeyError(f"unknown model {model!r}; known: {', '.join(MODEL_TYPES)}") from None


def model_outputs(model: str = "quarter_car", seat: bool = False) -> tuple[Output, ...]:
    """Every output of a model type (with a seat), in the engine's order."""
    try:
        return _MODEL_OUTPUTS[(model, bool(seat) and model != "quarter_car")]
    except KeyError:
        raise KeyError(f"unknown model {model!r}; known: {', '.join(MODEL_TYPES)}") from None


def _first_of_each(entries: Any, key: Any) -> tuple[Any, ...]:
    """The entries, the first of each key kept (the quarter car's come first)."""
    seen: dict[Any, Any] = {}
    for e in entries:
        seen.setdefault(key(e), e)
    return tuple(seen.values())


ALL_OUTPUTS: Final[tuple[Output, ...]] = _first_of_each(
    (o for outs in _MODEL_OUTPUTS.values() for o in outs), lambda o: o.name
)
"""Every output of every model (one entry per name; the quarter car's where names coincide)."""

_WEIGHTED: Final[tuple[str, ...]] = (
    "acceleration",
    "pitch_acceleration",
    "roll_acceleration",
    "seat_acceleration",
)
"""The accelerations ISO 2631-1 weights: vertical with W_k, pitch and roll with W_e."""
_TIRES: Final[tuple[str, ...]] = (
    "tire_force",
    *(f"{c}_tire_force" for c in ("front", "rear", *_FULL_CORNERS)),
)
_CONTACTS: Final[tuple[str, ...]] = (
    "contact_force",
    *(f"{c}_contact_force" for c in ("front", "rear", *_FULL_CORNERS)),
)
"""The contact forces: the quarter car's and every corner's of the ride models."""
_COMFORT_POINTS: Final[tuple[str, ...]] = ("acceleration", "seat_acceleration")
_RIDE_MODELS: Final[tuple[str, ...]] = ("half_car", "full_car")
"""The models with a comfort point of several axes (the quarter car's one vertical axis has no
vibration total value beyond its weighted RMS)."""

STATISTICS: Final[tuple[Statistic, ...]] = (
    Statistic("extremes", "extreme values over the time history", "history", None, "output"),
    Statistic("rms", "RMS over time", "history", None, "output"),
    Statistic(
        "weighted_rms",
        "ISO 2631-1 weighted RMS over time",
        "history",
        _WEIGHTED,
        "output",
    ),
    Statistic(
        "vibration_total",
        "ISO 2631-1 point vibration total value over time",
        "history",
        _COMFORT_POINTS,
        "output",
        _RIDE_MODELS,
    ),
    Statistic(
        "airborne_fraction",
        "share of the duration with zero contact force (lift-off)",
        "history",
        _CONTACTS,
        "dimensionless",
    ),
    Statistic("rms", "stationary RMS (spectral)", "spectral", None, "output"),
    Statistic(
        "weighted_rms",
        "ISO 2631-1 weighted stationary RMS (spectral)",
        "spectral",
        _WEIGHTED,
        "output",
    ),
    Statistic(
        "vibration_total",
        "ISO 2631-1 point vibration total value, stationary (spectral)",
        "spectral",
        _COMFORT_POINTS,
        "output",
        _RIDE_MODELS,
    ),
    Statistic(
        "expected_peak",
        "expected largest |value| over the duration (Davenport)",
        "spectral",
        None,
        "output",
    ),
    Statistic(
        "dlc",
        "dynamic load coefficient sigma_F / static wheel load",
        "spectral",
        _TIRES,
        "dimensionless",
    ),
    Statistic(
        "lift_off_rate",
        "rate of wheel lift-off (Rice)",
        "spectral",
        _TIRES,
        "per_second",
    ),
)
"""Every statistic the analysis bounds. ``extremes`` gives the interval [min, max] of the output
over the time history (the lower bound of its minimum, the upper bound of its maximum); ``rms`` the
interval of the root mean square over all time steps. The envelope mode is not a statistic: it
bounds the output at every time step. ``weighted_rms`` is the RMS of an acceleration filtered by
its ISO 2631-1 weighting (the output's ``weighting``: W_k vertical, W_e pitch and roll);
``vibration_total`` the point vibration total value ``√Σ (k·a_w)²`` of a comfort point (the seat,
or the body's centre of gravity without one) over its weighted axes. The ``spectral`` statistics
are those of :mod:`app.engine.spectral` (``analysis.spectral.statistics``); each is bounded for
the outputs it applies to."""


@dataclass(frozen=True)
class VehicleClass:
    """A kind of road vehicle and the typical range of each quarter-car parameter for one of its
    corners (``model.m1`` the sprung mass the corner carries, ``model.m2`` its unsprung mass, the
    spring and damper rates at the wheel, the tire's radial stiffness). The ranges are the body
    modes of 0.8-2.5 Hz and wheel-hop modes of 8-16 Hz that road vehicles are built to, at the
    masses of each kind (a scooter's rear to a sport bike's; a small car's rear to a loaded SUV's
    front; a van; a city bus's corner; a tractor's or a loaded trailer's axle end): for the
    plausibility warnings, never a validation bound."""

    name: str
    label: str
    typical: dict[str, tuple[float, float]]


VEHICLE_CLASSES: Final[tuple[VehicleClass, ...]] = (
    VehicleClass(
        "motorcycle",
        "motorcycle",
        {
            "model.m1": (60.0, 250.0),
            "model.m2": (8.0, 30.0),
            "model.k1": (5.0e3, 6.0e4),
            "model.c1": (300.0, 4000.0),
            "model.k2": (1.0e5, 3.0e5),
        },
    ),
    VehicleClass(
        "passenger_car",
        "passenger car",
        {
            "model.m1": (150.0, 700.0),
            "model.m2": (20.0, 80.0),
            "model.k1": (1.0e4, 8.0e4),
            "model.c1": (500.0, 8000.0),
            "model.k2": (1.0e5, 4.0e5),
        },
    ),
    VehicleClass(
        "suv_van",
        "SUV or van",
        {
            "model.m1": (350.0, 1100.0),
            "model.m2": (35.0, 120.0),
            "model.k1": (2.0e4, 1.5e5),
            "model.c1": (1000.0, 12000.0),
            "model.k2": (1.5e5, 6.0e5),
        },
    ),
    VehicleClass(
        "bus",
        "bus",
        {
            "model.m1": (1200.0, 4500.0),
            "model.m2": (250.0, 700.0),
            "model.k1": (8.0e4, 6.0e5),
            "model.c1": (5.0e3, 4.0e4),
            "model.k2": (6.0e5, 2.5e6),
        },
    ),
    VehicleClass(
        "truck",
        "truck",
        {
            "model.m1": (800.0, 9000.0),
            "model.m2": (200.0, 800.0),
            "model.k1": (1.0e5, 1.5e6),
            "model.c1": (5.0e3, 6.0e4),
            "model.k2": (6.0e5, 4.0e6),
        },
    ),
)
"""The vehicle classes a spec's ``model.vehicle_class`` names, lightest first."""

_VEHICLE_CLASSES = {c.name: c for c in VEHICLE_CLASSES}


def vehicle_class(name: str) -> VehicleClass:
    """The vehicle class ``name`` (KeyError naming the known ones if there is none)."""
    try:
        return _VEHICLE_CLASSES[name]
    except KeyError:
        known = ", ".join(_VEHICLE_CLASSES)
        raise KeyError(f"unknown vehicle class {name!r}; known: {known}") from None


def infer_vehicle_class(values: Mapping[str, float]) -> VehicleClass:
    """The vehicle class whose typical corner best matches ``values`` (dotted paths to values;
    the masses and the tire stiffness are used, whichever are given): the least squared
    log-distance to each range's geometric mean, over ``model.m1``, ``model.m2`` and
    ``model.k2``."""
    import math

    def distance(c: VehicleClass) -> float:
        total = 0.0
        for path in ("model.m1", "model.m2", "model.k2"):
            x = values.get(path)
            if x is None or not x > 0.0:
                continue
            lo, hi = c.typical[path]
            total += math.log(x / math.sqrt(lo * hi)) ** 2
        return total

    return min(VEHICLE_CLASSES, key=distance)


_PARAMETERS = {
    p.path: p
    for p in _first_of_each((p for ps in _MODEL_PARAMETERS.values() for p in ps), lambda p: p.path)
}
_OUTPUTS = {o.name: o for o in ALL_OUTPUTS}
_STATISTICS: dict[str, Statistic] = {}
for _s in STATISTICS:  # by name, the first domain (history) wins; by (domain, name) below
    _STATISTICS.setdefault(_s.name, _s)
_BY_DOMAIN = {(s.domain, s.name): s for s in STATISTICS}

OUTPUT_NAMES: Final[tuple[str, ...]] = tuple(o.name for o in OUTPUTS)
"""The quarter car's outputs (the spec's default for it)."""
ALL_OUTPUT_NAMES: Final[tuple[str, ...]] = tuple(_OUTPUTS)
"""Every output name of every model (the enum of the spec's ``outputs``)."""
HISTORY_STATISTICS: Final[tuple[str, ...]] = tuple(
    s.name for s in STATISTICS if s.domain == "history"
)
SPECTRAL_STATISTICS: Final[tuple[str, ...]] = tuple(
    s.name for s in STATISTICS if s.domain == "spectral"
)
if TYPE_CHECKING:
    OutputName = str
    HistoryStatisticName = str
    SpectralStatisticName = str
else:  # enums of the spec's and the result's JSON schemas, straight from the tables above
    OutputName = Literal[ALL_OUTPUT_NAMES]
    HistoryStatisticName = Literal[HISTORY_STATISTICS]
    SpectralStatisticName = Literal[SPECTRAL_STATISTICS]

PARAMETER_UNITS: Final[dict[str, str]] = {p.path: p.unit for p in _PARAMETERS.values()}
"""SI unit by parameter path."""
OUTPUT_UNITS: Final[dict[str, str]] = {o.name: o.unit for o in ALL_OUTPUTS}
"""SI unit by output name."""


def parameter(path: str) -> Parameter:
    """The parameter at a dotted path (KeyError naming the known paths if there is none)."""
    try:
        return _PARAMETERS[path]
    except KeyError:
        raise KeyError(f"unknown parameter {path!r}; known: {', '.join(_PARAMETERS)}") from None


def output(name: str) -> Output:
    """The output ``name`` (KeyError naming the known outputs if there is none)."""
    try:
        return _OUTPUTS[name]
    except KeyError:
        raise KeyError(f"unknown output {name!r}; known: {', '.join(_OUTPUTS)}") from None


def statistic(name: str, domain: Domain | None = None) -> Statistic:
    """The statistic ``name`` of ``domain`` (default: the history one if there is one, else the
    spectral one); KeyError naming the known statistics if there is none."""
    try:
        return _STATISTICS[name] if domain is None else _BY_DOMAIN[(domain, name)]
    except KeyError:
        known = ", ".join(n for (d, n) in _BY_DOMAIN if domain is None or d == domain)
        raise KeyError(f"unknown statistic {name!r}; known: {known}") from None


def spectral_statistics_of(output_name: str) -> tuple[str, ...]:
    """The spectral statistics that apply to ``output_name``, in catalog order."""
    return tuple(s.name for s in STATISTICS if s.domain == "spectral" and s.applies_to(output_name))


def statistic_names(domain: Domain | None = None) -> tuple[str, ...]:
    """The statistic names, of one domain or of all."""
    return tuple(s.name for s in STATISTICS if domain is None or s.domain == domain)


def _entry(path: str) -> Parameter | Output:
    if path in _PARAMETERS:
        return _PARAMETERS[path]
    if path in _OUTPUTS:
        return _OUTPUTS[path]
    raise KeyError(
        f"{path!r} is neither a parameter ({', '.join(_PARAMETERS)}) nor an output "
        f"({', '.join(_OUTPUTS)})"
    )


def unit_of(path: str) -> str:
    """The SI unit of a parameter path (``model.k1`` → ``N/m``) or an output name."""
    return _entry(path).unit


def label_of(path: str) -> str:
    """The label of a parameter path (``road.velocity`` → ``vehicle speed``) or an output."""
    return _entry(path).label


def statistic_unit(name: str, output_name: str, domain: Domain | None = None) -> str:
    """The unit of statistic ``name`` of output ``output_name``, by the statistic's unit rule."""
    rule = statistic(name, domain).unit_rule
    if rule == "output":
        return output(output_name).unit
    return "-" if rule == "dimensionless" else "1/s"


def parameter_label(path: str) -> str:
    """``model.m1`` → ``sprung mass m1``: the label and the field name, for axes and tables.

    A path the catalog does not know keeps its name.
    """
    p = _PARAMETERS.get(path)
    return f"{p.label} {p.field}" if p else path


def output_label(name: str) -> str:
    """``tire_force`` → ``tire force``; an unknown name with its underscores as spaces."""
    o = _OUTPUTS.get(name)
    return o.label if o else name.replace("_", " ")


def _parameter_doc(p: Parameter) -> dict[str, Any]:
    return {
        "path": p.path,
        "section": p.section,
        "symbol": p.symbol,
        "unit": p.unit,
        "label": p.label,
        "description": p.description,
        "typical": [p.typical[0], p.typical[1]],
    }


def _output_doc(o: Output) -> dict[str, Any]:
    return {
        "name": o.name,
        "unit": o.unit,
        "label": o.label,
        "sign": o.sign,
        "weighting": o.weighting,
    }


def catalog_document() -> dict[str, Any]:
    """The whole catalog as JSON-ready builtins (the body of ``GET /api/v1/catalog``):
    ``parameters`` and ``outputs`` of the quarter car, ``models`` (each model type's parameters
    and its outputs without and with a seat), the vehicle classes and the statistics."""
    return {
        "parameters": [_parameter_doc(p) for p in PARAMETERS],
        "outputs": [_output_doc(o) for o in OUTPUTS],
        "models": [
            {
                "type": m,
                "parameters": [_parameter_doc(p) for p in model_parameters(m)],
                "outputs": [_output_doc(o) for o in model_outputs(m, False)],
                "seat_outputs": [_output_doc(o) for o in model_outputs(m, True)]
                if m != "quarter_car"
                else [],
            }
            for m in MODEL_TYPES
        ],
        "vehicle_classes": [
            {
                "name": c.name,
                "label": c.label,
                "typical": {k: list(v) for k, v in c.typical.items()},
            }
            for c in VEHICLE_CLASSES
        ],
        "statistics": [
            {
                "name": s.name,
                "label": s.label,
                "domain": s.domain,
                "outputs": list(ALL_OUTPUT_NAMES if s.outputs is None else s.outputs),
                "unit_rule": s.unit_rule,
                "models": list(MODEL_TYPES if s.models is None else s.models),
            }
            for s in STATISTICS
        ],
    }
