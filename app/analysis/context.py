"""What the part runners share: the problem built from the spec, the targets, cancellation."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from app.analysis.problem import Problem, build_problem
from app.analysis.progress import ProgressCallback
from app.contract.spec import Spec
from app.engine.fuzzy import FuzzyNumber
from app.engine.models import QUARTER_CAR, VehicleModel
from app.engine.propagate import Cancelled
from app.engine.simulate import SimulationResult

__all__ = [
    "BoundQuery",
    "PartContext",
    "PartRun",
    "WarmStart",
    "checker",
    "target_values",
    "targets_of",
    "wants_weighted_rms",
]

WarmStart = Mapping[str, Mapping[str, Sequence[Mapping[str, float]]]]
"""Per target and side (``"lower"``/``"upper"``), the points a search starts from (the
``warm_start`` of :func:`~app.engine.propagate.propagate`)."""


@dataclass
class PartContext:
    """What the part runners share: the spec, its time-domain problem, its model's record, the
    uncertain inputs and their order."""

    spec: Spec
    problem: Problem
    inputs: dict[str, FuzzyNumber]
    names: list[str] = field(default_factory=list)
    model: VehicleModel = QUARTER_CAR

    @classmethod
    def build(cls, spec: Spec) -> PartContext:
        inputs = spec.uncertain_parameters()
        return cls(spec, build_problem(spec), inputs, list(inputs), spec.vehicle_model())

    def batch(self, points: NDArray[np.float64]) -> dict[str, NDArray[np.float64]]:
        return {n: np.ascontiguousarray(points[:, j]) for j, n in enumerate(self.names)}


@dataclass(frozen=True)
class BoundQuery:
    """What a bound search is asked: the bounds of ``targets`` at ``alphas`` over the α-boxes of
    ``inputs`` (the other parameters at their peak values), from ``warm_start`` if given."""

    inputs: Mapping[str, FuzzyNumber]
    targets: Sequence[str]
    alphas: Sequence[float]
    warm_start: WarmStart | None = None

    @classmethod
    def of(cls, ctx: PartContext, targets: Sequence[str]) -> BoundQuery:
        """``targets`` over every uncertain input of the context, at the spec's α-levels."""
        return cls(ctx.inputs, targets, ctx.spec.alpha_levels)


@dataclass(frozen=True)
class PartRun:
    """How a part (or a search) runs: where its progress goes (``report(fraction, stage)``;
    default: nowhere), when it stops
    (``should_stop``, polled; it then raises Cancelled), the simulation threads (None: numba's
    default), whether its envelopes are encoded (``encode=False``: handed over live) and the
    most evaluations its searches may spend (``budget``, None: no limit; see
    :mod:`app.analysis.budget`)."""

    report: ProgressCallback = field(default=lambda fraction, stage: None)
    should_stop: Callable[[], bool] | None = None
    threads: int | None = None
    encode: bool = True
    budget: int | None = None


def model_vibration_total(
    model: VehicleModel, weighted: Mapping[str, NDArray[np.float64]]
) -> NDArray[np.float64]:
    """The point vibration total value ``a_v`` [m/s²] of a ride model from its weighted RMS
    accelerations (:func:`app.engine.ride.ride_vibration_total`)."""
    from app.engine.ride import ride_vibration_total

    assert model.ride is not None, "the quarter car has no vibration total value"
    return ride_vibration_total(model.ride, weighted)


def checker(
    should_stop: Callable[[], bool] | None,
) -> Callable[[], None]:
    def check() -> None:
        if should_stop is not None and should_stop():
            raise Cancelled("cancelled")

    return check


def targets_of(spec: Spec, outputs: Sequence[str]) -> list[str]:
    """The bounded history quantities of ``outputs`` (:meth:`Spec.history_targets`)."""
    return spec.history_targets(outputs)


def wants_weighted_rms(spec: Spec) -> bool:
    """Whether the history simulations must compute the weighted RMS accelerations."""
    return any(
        t.endswith((".weighted_rms", ".vibration_total")) for t in targets_of(spec, spec.outputs)
    )


def target_values(
    res: SimulationResult, targets: Sequence[str], model: VehicleModel = QUARTER_CAR
) -> Mapping[str, tuple[NDArray[Any], NDArray[Any]]]:
    """Per target, the ``(lo, hi)`` values of the simulated points: the minimum and maximum over
        time for ``name``, the RMS (both sides) for ``name.rms``, the weighted RMS for
        ``name.weighted_rms`` and the point vibration total value of ``model`` for
        ``name.vibration_total`` (both need the simulation's weighted RMS), the share of the samples
    with zero (or, with the linear tire, negative) contact force for
    ``contact_force.airborne_fraction`` (a ride model's ``<corner>_contact_force``)."""
    out: dict[str, tuple[NDArray[Any], NDArray[Any]]] = {}
    for t in targets:
        name, _, stat = t.partition(".")
        if stat in ("weighted_rms", "vibration_total"):
            assert res.weighted_rms is not None, "simulate with weighted_rms=True"
            v = (
                res.weighted_rms[name]
                if stat == "weighted_rms"
                else model_vibration_total(model, res.weighted_rms)
            )
            out[t] = (v, v)
        elif stat == "airborne_fraction":
            assert res.fractions is not None, "the nonlinear simulator counts the lift-off"
            # the quarter car's "airborne", a ride model's corner's "<corner>_airborne"
            corner = name.removesuffix("contact_force")
            share = res.fractions[f"{corner}airborne"]
            out[t] = (share, share)
        elif stat:
            out[t] = (res.rms[name], res.rms[name])
        else:
            out[t] = (res.minimum[name], res.maximum[name])
    return out
