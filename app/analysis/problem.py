"""From a validated :class:`~app.contract.spec.Spec` to the engine's time-domain problem: the
quarter car's :class:`~app.engine.vehicle.QuarterCarProblem` or a ride model's
:class:`~app.engine.ride.RideProblem`."""

from __future__ import annotations

import base64
from pathlib import Path
from typing import Any

import numpy as np

from app.contract.road_spec import CrgRoadSpec, Iso8608RoadSpec
from app.contract.spec import Spec, crg_tracks
from app.engine.nonlinear import NonlinearSetup
from app.engine.profiles import MeasuredProfile, load_profile
from app.engine.ride import (
    Coherence,
    RideIso8608Road,
    RideModelType,
    RideNonlinearSetup,
    RideProblem,
    RideProfileRoad,
    default_coherence,
)
from app.engine.vehicle import Iso8608Road, ProfileRoad, QuarterCarProblem

__all__ = [
    "Problem",
    "build_problem",
    "coherence_of",
    "inline_profile_file",
    "nonlinear_setup",
    "resolved_coherence",
    "ride_nonlinear_setup",
]


Problem = QuarterCarProblem | RideProblem
"""The time-domain problem of a spec: the quarter car's or a ride model's (the same protocol:
``base``, ``road``, ``dt``, ``outputs``, ``n_steps``, ``parameter_names``, ``time``, ``values``,
``road_height``, ``static_wheel_load``, ``simulate``)."""


def coherence_of(spec: Spec) -> Coherence | None:
    """The engine's coherence of the spec's two tracks (None: the default of the road class,
    :func:`app.engine.ride.default_coherence`)."""
    road = spec.road
    c = getattr(road, "coherence", None)
    if c is None:
        return None
    if c.type == "ammon":
        return Coherence("ammon", c.omega_p, c.p, c.a, c.q)
    return Coherence(c.type)


def resolved_coherence(spec: Spec) -> Coherence:
    """The coherence the analysis uses: the spec's, else the default of the peak G0's class."""
    given = coherence_of(spec)
    if given is not None:
        return given
    peak = spec.peak_values()
    return default_coherence(peak["road.G0"], peak.get("road.n0", 0.1), peak.get("road.w", 2.0))


def nonlinear_setup(spec: Spec) -> NonlinearSetup | None:
    """The quarter car's nonlinear elements (:class:`~app.engine.nonlinear.NonlinearSetup`), or
    None for the linear quarter car (and every ride model: :func:`ride_nonlinear_setup`), which
    keeps its exact kernel. A
    linear quarter car whose history statistics ask for ``airborne_fraction`` gets the setup of
    its linear elements: the nonlinear simulator counts the samples of negative contact force
    (its steps are the linear kernel's exact ones there)."""
    model = spec.model
    if model.type != "quarter_car":
        return None
    wants_airborne = "airborne_fraction" in spec.analysis.statistics and "history" in (
        spec.analysis.modes
    )
    if not model.nonlinear_elements and not wants_airborne:
        return None
    return _axle_setup(model)


def _axle_setup(axle: Any) -> NonlinearSetup:
    """The :class:`~app.engine.nonlinear.NonlinearSetup` of a spec section with elements (the
    quarter car's model, a ride model's axle)."""
    d = axle.damper
    return NonlinearSetup(
        tire=axle.tire,
        damper="c1" if d is None else d.type,
        damper_points=tuple(tuple(p) for p in getattr(d, "points", ())),
        bump_table=None if axle.bump_stop is None else tuple(axle.bump_stop.table),
        rebound_table=None if axle.rebound_stop is None else tuple(axle.rebound_stop.table),
    )


def ride_nonlinear_setup(spec: Spec) -> RideNonlinearSetup | None:
    """A ride model's nonlinear elements per axle
    (:class:`~app.engine.ride.RideNonlinearSetup`), or None for the linear ride model, which
    keeps its exact kernel. A linear ride model whose history statistics ask for
    ``airborne_fraction`` gets the setup of its linear elements (the nonlinear simulator counts
    the samples of negative contact force; its steps are the exact linear ones there)."""
    model = spec.model
    if model.type == "quarter_car":
        return None
    wants_airborne = "airborne_fraction" in spec.analysis.statistics and "history" in (
        spec.analysis.modes
    )
    if not model.nonlinear_elements and not wants_airborne:
        return None
    return RideNonlinearSetup({a: _axle_setup(getattr(model, a)) for a in ("front", "rear")})


def build_problem(spec: Spec) -> Problem:
    """The engine problem for ``spec``, every parameter at its peak value as the base."""
    model = spec.vehicle_model()
    if model.ride is not None:
        return _ride_problem(spec, model.ride)
    road_spec = spec.road
    road: Iso8608Road | ProfileRoad
    if isinstance(road_spec, Iso8608RoadSpec):
        # An uncertain w or velocity: declare its support, so the problem resamples one table.
        uncertain = spec.uncertain_parameters()
        w_fz, v_fz = uncertain.get("road.w"), uncertain.get("road.velocity")
        road = Iso8608Road(
            band=(road_spec.band[0], road_spec.band[1]),
            harmonics=road_spec.harmonics,
            seed=road_spec.seed,
            duration=road_spec.duration,
            w_range=None if w_fz is None else w_fz.support,
            velocity_range=None if v_fz is None else v_fz.support,
        )
    elif isinstance(road_spec, CrgRoadSpec):
        track, _ = crg_tracks(spec)
        road = ProfileRoad(profile=track.sampled(), duration=road_spec.duration)
    else:
        if road_spec.file is not None:
            raise ValueError(
                "road.file must be inlined before the analysis (see inline_profile_file)"
            )
        profile = MeasuredProfile(
            distance=np.asarray(road_spec.distance, dtype=np.float64),
            height=np.asarray(road_spec.height, dtype=np.float64),
        )
        road = ProfileRoad(profile=profile, duration=road_spec.duration)
    return QuarterCarProblem(
        spec.peak_values(), road, spec.simulation.dt, spec.outputs, nonlinear_setup(spec)
    )


def _ride_problem(spec: Spec, model: RideModelType) -> RideProblem:
    """A ride model's problem: its ISO 8608 tracks (coherent, resampled when the speed or the
    wheelbase is uncertain) or its measured tracks."""
    road_spec = spec.road
    road: RideIso8608Road | RideProfileRoad
    if isinstance(road_spec, Iso8608RoadSpec):
        params = spec.parameters()
        uncertain = spec.uncertain_parameters()
        velocity = uncertain.get("road.velocity")
        wheelbase = None
        if "model.a" in uncertain or "model.b" in uncertain:
            a, b = params["model.a"].support, params["model.b"].support
            wheelbase = (a[0] + b[0], a[1] + b[1])
        road = RideIso8608Road(
            band=(road_spec.band[0], road_spec.band[1]),
            harmonics=road_spec.harmonics,
            seed=road_spec.seed,
            duration=road_spec.duration,
            coherence=coherence_of(spec),
            velocity_range=None if velocity is None else velocity.support,
            wheelbase_range=wheelbase,
        )
    elif isinstance(road_spec, CrgRoadSpec):
        left_track, right_track = crg_tracks(spec)
        road = RideProfileRoad(
            left=left_track.sampled(),
            duration=road_spec.duration,
            right=None if right_track is None else right_track.sampled(),
        )
    else:
        if road_spec.file is not None:
            raise ValueError(
                "road.file must be inlined before the analysis (see inline_profile_file)"
            )
        distance = np.asarray(road_spec.distance, dtype=np.float64)
        left, right = road_spec.track_heights()
        road = RideProfileRoad(
            left=MeasuredProfile(distance=distance, height=np.asarray(left, dtype=np.float64)),
            duration=road_spec.duration,
            right=None
            if right is None
            else MeasuredProfile(distance=distance, height=np.asarray(right, dtype=np.float64)),
        )
    return RideProblem(
        model,
        spec.peak_values(),
        road,
        spec.simulation.dt,
        spec.outputs,
        ride_nonlinear_setup(spec),
    )


def inline_road_file(data: Any, base_dir: Path) -> Any:
    """Inline a road's ``file`` (relative to ``base_dir``): a profile's as ``distance``/``height``
    (:func:`inline_profile_file`), a CRG road's as ``content`` (the file's bytes, base64; ``file``
    stays, naming it in messages, and ``name`` is set to it). Only the CLI does this; the service
    refuses ``road.file``. Raises OSError for a file that cannot be read, ValueError on a bad
    profile (a bad CRG file is refused by the spec's validation, naming ``road.file``)."""
    if not isinstance(data, dict):
        return data
    road = data.get("road")
    if not (isinstance(road, dict) and road.get("type") == "crg" and road.get("file")):
        return inline_profile_file(data, base_dir)
    if road.get("content") is not None:
        return data
    path = Path(str(road["file"]))
    if not path.is_absolute():
        path = base_dir / path
    if path.is_dir():
        raise ValueError(f"{road['file']}: not a file")
    raw = path.read_bytes()
    new_road = {**road, "content": base64.b64encode(raw).decode("ascii")}
    new_road.setdefault("name", str(road["file"]))
    return {**data, "road": new_road}


def inline_profile_file(data: Any, base_dir: Path) -> Any:
    """Replace a profile road's ``file`` (relative to ``base_dir``) by inline distance/height.

    Only the CLI does this; the service refuses ``road.file``. Raises ValueError on a bad file.
    """
    if not isinstance(data, dict):
        return data
    road = data.get("road")
    if not (isinstance(road, dict) and road.get("type") == "profile" and road.get("file")):
        return data
    path = Path(str(road["file"]))
    if not path.is_absolute():
        path = base_dir / path
    profile = load_profile(path)
    new_road = {k: v for k, v in road.items() if k != "file"}
    new_road["distance"] = profile.distance.tolist()
    new_road["height"] = profile.height.tolist()
    return {**data, "road": new_road}
