"""The half car and the full car as lists of elements; their parameters and outputs.

:class:`RideModelType` describes one model (``half_car`` or ``full_car``, with or without a seat):
its parameters by dotted path (:attr:`~RideModelType.parameters`), its outputs
(:attr:`~RideModelType.outputs`), its wheels (corners, tracks, positions along the road) and
:meth:`~RideModelType.build`, which assembles the batched :class:`~app.engine.ride.RideModel` from
parameter values keyed by those paths. Sign conventions: :mod:`app.engine.ride`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from functools import cache
from typing import Final, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from app.engine.ride._elements import (
    AntiRollBar,
    Body,
    BodyPoint,
    Element,
    OutputRow,
    PointMass,
    RideModel,
    Seat,
    Suspension,
    Tire,
    assemble,
)

__all__ = [
    "MODEL_TYPES",
    "OutputInfo",
    "ParameterInfo",
    "RideModelType",
    "full_car",
    "half_car",
    "ride_model_type",
]

FloatArray = NDArray[np.float64]
ModelName = Literal["half_car", "full_car"]

#: The model types.
MODEL_TYPES: Final[tuple[str, ...]] = ("half_car", "full_car")


@dataclass(frozen=True)
class ParameterInfo:
    """A model parameter: dotted ``path``, SI ``unit``, short ``label``, ``meaning``, and whether
    it must be ``> 0`` (``positive``), ``>= 0`` (``nonnegative``) or only finite (``finite``)."""

    path: str
    unit: str
    label: str
    meaning: str
    domain: Literal["positive", "nonnegative", "finite"] = "positive"


@dataclass(frozen=True)
class OutputInfo:
    """A model output: ``name``, SI ``unit``, ``label``, ``meaning``, its ISO 2631-1
    ``weighting`` (``"W_k"``, ``"W_e"`` or ``None``), and the ``corner`` it belongs to (or
    ``None`` for the body and seat)."""

    name: str
    unit: str
    label: str
    meaning: str
    weighting: Literal["W_k", "W_e"] | None = None
    corner: str | None = None


_AXLE_TEXT = {
    "half_car": "the whole axle's (both wheels together)",
    "full_car": "one corner's (each wheel of the axle alike)",
}


def _axle_parameters(axle: str, model: ModelName) -> tuple[ParameterInfo, ...]:
    whose = _AXLE_TEXT[model]
    out = [
        ParameterInfo(
            f"model.{axle}.m2", "kg", f"{axle} unsprung mass", f"wheel, hub, brake; {whose}"
        ),
        ParameterInfo(
            f"model.{axle}.k1",
            "N/m",
            f"{axle} suspension stiffness",
            f"spring rate at the wheel; {whose}",
        ),
        ParameterInfo(
            f"model.{axle}.c1",
            "N s/m",
            f"{axle} suspension damping",
            f"damper rate at the wheel; {whose}",
            "nonnegative",
        ),
        ParameterInfo(
            f"model.{axle}.k2", "N/m", f"{axle} tire stiffness", f"radial tire rate; {whose}"
        ),
    ]
    if model == "full_car":
        out.append(
            ParameterInfo(
                f"model.{axle}.k_arb",
                "N/m",
                f"{axle} anti-roll bar",
                "rate of a spring on the difference of the left and right suspension "
                "deflections of the axle (roll stiffness k_arb·track² N·m/rad; 0: no bar)",
                "nonnegative",
            )
        )
    return tuple(out)


@cache
def _parameters(model: ModelName, seat: bool) -> tuple[ParameterInfo, ...]:
    out = [
        ParameterInfo("model.m1", "kg", "sprung mass", "body and load, without the seat's mass"),
        ParameterInfo("model.Iy", "kg m^2", "pitch inertia", "body's pitch inertia about the CG"),
    ]
    if model == "full_car":
        out.append(
            ParameterInfo("model.Ix", "kg m^2", "roll inertia", "body's roll inertia about the CG")
        )
    out += [
        ParameterInfo("model.a", "m", "CG to front axle", "distance from the CG forward"),
        ParameterInfo("model.b", "m", "CG to rear axle", "distance from the CG rearward"),
    ]
    if model == "full_car":
        out.append(ParameterInfo("model.track", "m", "track width", "both axles alike"))
    out += [*_axle_parameters("front", model), *_axle_parameters("rear", model)]
    if seat:
        out += [
            ParameterInfo(
                "model.seat.m", "kg", "seat mass", "seat cushion and occupant on the seat spring"
            ),
            ParameterInfo("model.seat.k", "N/m", "seat stiffness", "seat spring rate"),
            ParameterInfo(
                "model.seat.c", "N s/m", "seat damping", "seat damper rate", "nonnegative"
            ),
            ParameterInfo(
                "model.seat.x", "m", "seat position x", "mounting point ahead of the CG", "finite"
            ),
        ]
        if model == "full_car":
            out.append(
                ParameterInfo(
                    "model.seat.y",
                    "m",
                    "seat position y",
                    "mounting point left of the centre line",
                    "finite",
                )
            )
    out.append(ParameterInfo("model.g", "m/s^2", "gravity", "for the static corner loads"))
    return tuple(out)


_CORNERS: Final[dict[str, tuple[str, ...]]] = {
    "half_car": ("front", "rear"),
    "full_car": ("front_left", "front_right", "rear_left", "rear_right"),
}


@cache
def _outputs(model: ModelName, seat: bool) -> tuple[OutputInfo, ...]:
    """The outputs of a model (immutable records: built once per model)."""
    out = [
        OutputInfo(
            "acceleration", "m/s^2", "body acceleration", "vertical, at the CG", "W_k", None
        ),
        OutputInfo(
            "pitch_acceleration",
            "rad/s^2",
            "pitch acceleration",
            "body's angular acceleration, positive nose down",
            "W_e",
        ),
    ]
    if model == "full_car":
        out.append(
            OutputInfo(
                "roll_acceleration",
                "rad/s^2",
                "roll acceleration",
                "body's angular acceleration, positive left side up",
                "W_e",
            )
        )
    if seat:
        out.append(
            OutputInfo(
                "seat_acceleration",
                "m/s^2",
                "seat acceleration",
                "vertical, of the seat mass",
                "W_k",
            )
        )
    kinds = (
        ("tire_force", "N", "dynamic tire force", "k2·(ξ − z_wheel), compressive positive"),
        (
            "working_space",
            "m",
            "suspension working space",
            "z_body point − z_wheel, positive in rebound",
        ),
        ("road_holding", "m", "road holding", "z_wheel − ξ (tire deflection, negative compressed)"),
        (
            "contact_force",
            "N",
            "tire contact force",
            "static corner load + dynamic tire force (below 0 the wheel has lifted off)",
        ),
    )
    for kind, unit, label, meaning in kinds:
        for corner in _CORNERS[model]:
            words = corner.replace("_", " ")
            out.append(
                OutputInfo(f"{corner}_{kind}", unit, f"{words} {label}", meaning, None, corner)
            )
    return tuple(out)


class _Checked(dict[str, FloatArray]):
    """Parameter values :func:`_columns` has checked against ``params`` (checking them again
    against the same parameters returns them as they are)."""

    params: tuple[ParameterInfo, ...] = ()


@cache
def _output_names(model: ModelName, seat: bool) -> tuple[str, ...]:
    return tuple(o.name for o in _outputs(model, seat))


def _columns(
    values: Mapping[str, ArrayLike], params: tuple[ParameterInfo, ...]
) -> dict[str, FloatArray]:
    """Broadcast and check the parameter values (scalars or ``(B,)``); ``ValueError`` names the
    path of a missing or invalid one. Values this function returned for the same ``params``
    are returned as they are."""
    if isinstance(values, _Checked) and values.params is params:
        return values
    missing = [p.path for p in params if p.path not in values]
    if missing:
        raise ValueError(f"parameters missing: {missing}")
    arrays: dict[str, FloatArray] = {}
    for p in params:
        try:
            a = np.atleast_1d(np.asarray(values[p.path], dtype=np.float64))
        except (TypeError, ValueError):
            raise ValueError(f"{p.path} must be numeric, got {values[p.path]!r}") from None
        if a.ndim != 1:
            raise ValueError(f"{p.path} must be a scalar or of shape (B,), got shape {a.shape}")
        arrays[p.path] = a
    try:
        bc = np.broadcast_arrays(*arrays.values())
    except ValueError:
        shapes = {k: a.shape for k, a in arrays.items()}
        raise ValueError(f"parameter shapes do not broadcast: {shapes}") from None
    out = _Checked()
    out.params = params
    for p, a in zip(params, bc, strict=True):
        if not np.all(np.isfinite(a)):
            raise ValueError(f"{p.path} must be finite")
        if p.domain == "positive" and not np.all(a > 0.0):
            raise ValueError(f"{p.path} must be > 0 (min given {float(a.min())!r})")
        if p.domain == "nonnegative" and not np.all(a >= 0.0):
            raise ValueError(f"{p.path} must be >= 0 (min given {float(a.min())!r})")
        out[p.path] = np.ascontiguousarray(a)
    return out


@dataclass(frozen=True)
class RideModelType:
    """One ride model: ``name`` (``"half_car"`` or ``"full_car"``) and whether it has a ``seat``.

    The half car is the pitch plane (heave, pitch, a front and a rear wheel; per-axle values are
    the whole axle's); the full car adds roll and has four wheels (per-axle values are per
    corner, left and right alike, plus an anti-roll bar per axle). The seat is a mass on a
    spring and a damper mounted on the body at ``(model.seat.x, model.seat.y)``.
    """

    name: ModelName
    seat: bool = False

    def __post_init__(self) -> None:
        if self.name not in MODEL_TYPES:
            raise ValueError(f"unknown ride model {self.name!r}; choose from {MODEL_TYPES}")

    # ------------------------------------------------------------------ descriptions
    @property
    def parameters(self) -> tuple[ParameterInfo, ...]:
        """Every parameter, in a fixed order."""
        return _parameters(self.name, self.seat)

    @property
    def parameter_names(self) -> tuple[str, ...]:
        """Every parameter's dotted path."""
        return tuple(p.path for p in self.parameters)

    @property
    def outputs(self) -> tuple[OutputInfo, ...]:
        """Every output, in the order of the kernel's rows."""
        return _outputs(self.name, self.seat)

    @property
    def output_names(self) -> tuple[str, ...]:
        return _output_names(self.name, self.seat)

    @property
    def output_units(self) -> dict[str, str]:
        return {o.name: o.unit for o in self.outputs}

    @property
    def corners(self) -> tuple[str, ...]:
        """The wheels (and road inputs), in order: ``front``, ``rear`` or ``front_left``,
        ``front_right``, ``rear_left``, ``rear_right``."""
        return _CORNERS[self.name]

    @property
    def tracks(self) -> tuple[str, ...]:
        """The wheel track of each corner: ``"left"`` or ``"right"`` (the half car's one track is
        the left)."""
        return tuple("right" if c.endswith("_right") else "left" for c in self.corners)

    @property
    def weighted_outputs(self) -> dict[str, str]:
        """The accelerations ISO 2631-1 weights: output name → ``"W_k"`` (vertical) or
        ``"W_e"`` (rotational)."""
        return {o.name: o.weighting for o in self.outputs if o.weighting is not None}

    @property
    def vibration_point(self) -> str:
        """The output whose point vibration total value is reported: ``seat_acceleration`` with a
        seat, else ``acceleration`` (the CG)."""
        return "seat_acceleration" if self.seat else "acceleration"

    def check(self, values: Mapping[str, ArrayLike]) -> dict[str, FloatArray]:
        """The parameter values broadcast to ``(B,)`` float arrays (other keys are ignored);
        ``ValueError`` names the path of a missing or invalid one."""
        return _columns(values, self.parameters)

    # ------------------------------------------------------------------ geometry
    def input_offsets(self, values: Mapping[str, ArrayLike]) -> FloatArray:
        """Each wheel's position along the road ahead of the rear axle, ``(B, n_corners)`` [m]:
        ``a + b`` for the front wheels, 0 for the rear ones. The rear wheel on each track meets
        at time ``t`` the road the front wheel met at ``t − (a + b)/v``."""
        v = self.check(values)
        wheelbase = v["model.a"] + v["model.b"]
        return np.stack(
            [
                wheelbase if c.startswith("front") else np.zeros_like(wheelbase)
                for c in self.corners
            ],
            axis=1,
        )

    # ------------------------------------------------------------------ assembly
    def build(self, values: Mapping[str, ArrayLike]) -> RideModel:
        """The batched model of the parameter values (scalars or ``(B,)`` by dotted path), with
        every output of :attr:`outputs`.

        Raises
        ------
        ValueError
            On a missing, non-finite or out-of-domain parameter (the message names its path).
        """
        v = self.check(values)
        B = next(iter(v.values())).shape[0]
        zeros = np.zeros(B)
        half_track = 0.5 * v["model.track"] if self.name == "full_car" else zeros
        body = Body(
            m=v["model.m1"],
            Iy=v["model.Iy"],
            Ix=v["model.Ix"] if self.name == "full_car" else None,
        )
        masses = [PointMass(f"wheel_{c}", v[f"model.{_axle(c)}.m2"]) for c in self.corners]
        elements: list[Element] = []
        for c in self.corners:
            axle = _axle(c)
            x = v["model.a"] if axle == "front" else -v["model.b"]
            y = half_track if c.endswith("_left") else -half_track
            point = BodyPoint(x=x, y=y)
            elements.append(
                Suspension(
                    f"suspension_{c}",
                    point,
                    f"wheel_{c}",
                    v[f"model.{axle}.k1"],
                    v[f"model.{axle}.c1"],
                )
            )
        for c in self.corners:
            elements.append(Tire(f"tire_{c}", f"wheel_{c}", c, v[f"model.{_axle(c)}.k2"]))
        if self.name == "full_car":
            for axle in ("front", "rear"):
                elements.append(
                    AntiRollBar(
                        f"arb_{axle}",
                        f"suspension_{axle}_left",
                        f"suspension_{axle}_right",
                        v[f"model.{axle}.k_arb"],
                    )
                )
        if self.seat:
            masses.append(PointMass("seat", v["model.seat.m"]))
            y = v["model.seat.y"] if self.name == "full_car" else zeros
            elements.append(
                Seat(
                    "seat",
                    BodyPoint(x=v["model.seat.x"], y=y),
                    "seat",
                    v["model.seat.k"],
                    v["model.seat.c"],
                )
            )
        model = assemble(body, masses, elements, self.corners)
        return model.with_outputs(self._output_rows(model, v["model.g"]))

    def _output_rows(self, model: RideModel, g: FloatArray) -> dict[str, OutputRow]:
        B, n, nu = len(model), model.n_dofs, model.n_inputs
        rows: dict[str, OutputRow] = {}

        def row(
            d: FloatArray | None = None,
            a_dof: str | None = None,
            r: FloatArray | None = None,
            offset: FloatArray | None = None,
        ) -> OutputRow:
            acc = np.zeros((B, n))
            if a_dof is not None:
                acc[:, model.dofs.index(a_dof)] = 1.0
            return OutputRow(
                d=np.zeros((B, n)) if d is None else d,
                v=np.zeros((B, n)),
                a=acc,
                r=np.zeros((B, nu)) if r is None else r,
                offset=np.zeros(B) if offset is None else offset,
            )

        statics = {c: model.static_force(f"tire_{c}", g) for c in self.corners}
        for o in self.outputs:
            if o.corner is None:
                dof = {
                    "acceleration": "heave",
                    "pitch_acceleration": "pitch",
                    "roll_acceleration": "roll",
                    "seat_acceleration": "seat",
                }[o.name]
                rows[o.name] = row(a_dof=dof)
                continue
            kind = o.name[len(o.corner) + 1 :]
            w_t, r_t = model.coordinates[f"tire_{o.corner}"]
            k2 = model.stiffness[f"tire_{o.corner}"][:, None]
            if kind == "tire_force":
                rows[o.name] = row(d=-k2 * w_t, r=-k2 * r_t)
            elif kind == "contact_force":
                rows[o.name] = row(d=-k2 * w_t, r=-k2 * r_t, offset=statics[o.corner])
            elif kind == "road_holding":
                rows[o.name] = row(d=w_t.copy(), r=r_t.copy())
            else:  # working_space
                rows[o.name] = row(d=model.coordinates[f"suspension_{o.corner}"][0].copy())
        return rows

    def static_corner_loads(self, values: Mapping[str, ArrayLike]) -> dict[str, FloatArray]:
        """The static load of each corner's tire ``(B,)`` [N] (its contact force at rest on a flat
        road): from the model's static equilibrium under ``model.g`` — for the body alone the
        front share ``b/(a + b)`` of its weight, plus the seat's weight by its lever and the
        unsprung weights; the left/right split of an off-centre seat follows the stiffnesses.
        The damping does not enter the statics: an axle's ``c1`` may be left out (a nonlinear
        damper in its place)."""
        undamped = {f"model.{a}.c1": 0.0 for a in ("front", "rear")}
        v = self.check({**undamped, **values})
        model = self.build(v)
        return {c: model.static_force(f"tire_{c}", v["model.g"]) for c in self.corners}


def _axle(corner: str) -> str:
    return "front" if corner.startswith("front") else "rear"


def half_car(seat: bool = False) -> RideModelType:
    """The half car (pitch plane: heave, pitch, front and rear wheel; 4 degrees of freedom, 5 with
    a seat)."""
    return RideModelType("half_car", seat)


def full_car(seat: bool = False) -> RideModelType:
    """The full car (heave, pitch, roll, four wheels; 7 degrees of freedom, 8 with a seat)."""
    return RideModelType("full_car", seat)


def ride_model_type(name: str, seat: bool = False) -> RideModelType:
    """The model type called ``name`` (``"half_car"`` or ``"full_car"``)."""
    if name not in MODEL_TYPES:
        raise ValueError(f"unknown ride model {name!r}; choose from {MODEL_TYPES}")
    return RideModelType(name, seat)  # type: ignore[arg-type]
