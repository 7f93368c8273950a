"""The uncertain-parameter specification: the one contract shared by CLI, API and worker.

A spec is JSON (see ``fuzzyride preset paper``). Any numeric field of ``model`` and of the road's
physical parameters may be a fuzzy number instead of a number (:mod:`app.contract.fuzzy_spec`); a
parameter is named by its dotted path (``model.m1``, ``road.G0``, ``road.velocity``). Units are SI
throughout: kg, N/m, N·s/m, m/s², m³/cycle for ``G0``, cycle/m for spatial frequencies, m/s, s.
The names, units and labels of the parameters, outputs and statistics come from
:mod:`app.contract.catalog`.

:class:`Spec` composes the sections, each in a module of its own: the vehicle model
(:mod:`~app.contract.model_spec`), the road (:mod:`~app.contract.road_spec`), the analysis
settings (:mod:`~app.contract.analysis_spec`), the design limits (:mod:`~app.contract.limit_spec`)
and the robust design (:mod:`~app.contract.design_spec`). Validation names the field of every
error (:mod:`app.contract.field_errors`). The size guards (:mod:`app.contract.guards`) keep any
accepted spec within memory and time bounds, the cost estimate (:mod:`app.contract.cost`) being
one of them; the service may pass tighter limits through the validation context
(``Spec.model_validate(data, context={"limits": Limits(...)})``).
"""

from __future__ import annotations

import typing
from collections.abc import Mapping, Sequence
from typing import Annotated, Any

from pydantic import (
    BaseModel,
    Field,
    SerializerFunctionWrapHandler,
    ValidationInfo,
    field_validator,
    model_serializer,
    model_validator,
)

from app.contract import catalog
from app.contract.analysis_spec import (
    AnalysisSpec,
    MonteCarloSpec,
    OptimizerSpec,
    SimulationSpec,
)
from app.contract.cost import MAX_TABLE_ERROR, Cost, estimate_cost, road_table_plan
from app.contract.design_spec import DesignSpec
from app.contract.fuzzy_spec import (
    Number,
    SpecModel,
    check_distinct,
    is_param_value,
    support_of,
    to_fuzzy,
)
from app.contract.guards import DEFAULT_LIMITS, Limits, context_limits
from app.contract.limit_spec import (
    LIMIT_HISTORY_STATISTICS,
    LIMIT_SPECTRAL_PEAKS,
    LimitSpec,
    history_statistic_available,
    spectral_available,
    with_limit_needs,
)
from app.contract.model_spec import ModelSpec, model_seat
from app.contract.road_spec import CrgRoadSpec, Iso8608RoadSpec, ProfileRoadSpec, RoadSpec
from app.contract.sections import omit_empty_sections
from app.engine.fuzzy import FuzzyNumber
from app.engine.models import VehicleModel, vehicle_model

if typing.TYPE_CHECKING:
    from app.engine.profiles import CrgTrack

__all__ = [
    "Spec",
    "SpecEditError",
    "crg_tracks",
    "parse_spec",
    "sibling_fields",
    "with_overrides",
]

OutputName = catalog.OutputName


class Spec(SpecModel):
    """A complete fuzzyride analysis specification."""

    name: Annotated[str, Field(min_length=1, max_length=200)] = "analysis"
    model: ModelSpec
    road: RoadSpec
    simulation: SimulationSpec = SimulationSpec()
    outputs: Annotated[
        list[OutputName], Field(min_length=1, max_length=len(catalog.ALL_OUTPUT_NAMES))
    ] = Field(
        default=list(catalog.OUTPUT_NAMES),
        description="the outputs to bound, of the spec's model (default: every output of it)",
    )
    alpha_levels: Annotated[
        list[Annotated[Number, Field(ge=0.0, le=1.0)]], Field(min_length=1, max_length=101)
    ] = Field(default=[0.0, 0.5, 1.0])
    analysis: AnalysisSpec = AnalysisSpec()
    optimizer: OptimizerSpec = OptimizerSpec()
    monte_carlo: MonteCarloSpec = MonteCarloSpec()
    limits: Annotated[list[LimitSpec], Field(max_length=50)] = Field(
        default_factory=list,
        description="design limits: possibility and necessity of exceeding each (result: limits)",
    )

    @model_validator(mode="before")
    @classmethod
    def _limit_needs(cls, data: Any) -> Any:
        return with_limit_needs(_with_model_outputs(data))

    @model_validator(mode="after")
    def _outputs_of_the_model(self) -> Spec:
        known = self.vehicle_model().output_names
        for i, o in enumerate(self.outputs):
            if o not in known:
                raise ValueError(
                    f"outputs[{i}]: {o!r} is not an output of the {self.model_label()} (its "
                    f"outputs: {', '.join(known)})"
                )
        return self

    @model_validator(mode="after")
    def _road_fits_the_model(self) -> Spec:
        """A measured profile under a ride model: one track per side the model has, and long
        enough that the front axle drives on it for the whole duration while the rear starts
        at its beginning (``a + b + v·T`` at the largest wheelbase and speed; no padding)."""
        road = self.road
        if isinstance(road, CrgRoadSpec):
            if road.content is not None:
                crg_tracks(self)  # raises naming road.offset, road.start, road.duration
            return self
        if not isinstance(road, ProfileRoadSpec) or road.file is not None or not road.distance:
            return self
        two = bool(road.height_left)
        if two and self.model.type != "full_car":
            raise ValueError(
                f"road.height_left: the {self.model_label()} drives one track; give road.height "
                "(height_left and height_right are the full car's two tracks)"
            )
        if self.model.type == "quarter_car":
            return self
        a_hi, b_hi = (support_of(getattr(self.model, k))[1] for k in ("a", "b"))
        v_hi = support_of(road.velocity)[1]
        need = a_hi + b_hi + v_hi * road.duration
        length = road.distance[-1] - road.distance[0]
        if need > length * (1.0 + 1e-12):
            field = "road.height_left" if two else "road.height"
            raise ValueError(
                f"{field}: the profile ({length:g} m) is shorter than the front axle's drive: "
                f"wheelbase a + b up to {a_hi + b_hi:g} m plus velocity up to {v_hi:g} m/s for "
                f"{road.duration:g} s = {need:g} m (the rear axle starts at the profile's "
                "beginning)"
            )
        return self

    design: DesignSpec | None = Field(
        default=None,
        description="robust design: the crisp variables to choose, the objectives and the limits "
        "as constraints (fuzzyride design; result: design)",
    )

    @model_serializer(mode="wrap")
    def _omit_empty(self, handler: SerializerFunctionWrapHandler) -> dict[str, Any]:
        """``limits`` (when there are none) and ``design`` (when not given) are left out, so
        specs without them dump as before."""
        return omit_empty_sections(handler(self))

    @model_validator(mode="after")
    def _design_fits(self) -> Spec:
        if self.design is None:
            return self
        params = self.parameters()
        for path in self.design.variables:
            if path not in params:
                raise ValueError(
                    f"design.variables.{path}: not a parameter of this spec's model or road"
                )
            if not params[path].is_crisp:
                raise ValueError(
                    f"design.variables.{path}: is fuzzy in the spec; a design variable must be "
                    "crisp (the fuzzy inputs are the uncertainty the design must be robust against)"
                )
        modes = list(self.analysis.modes)
        for i, obj in enumerate(self.design.objectives):
            if obj.output not in self.outputs:
                raise ValueError(
                    f"design.objectives[{i}].output: {obj.output!r} is not among the outputs"
                )
            dom = obj.resolved_domain(modes)
            if not self.statistic_applies(obj.statistic, obj.output, dom):
                raise ValueError(
                    f"design.objectives[{i}].statistic: the {dom} {obj.statistic!r} does not "
                    f"apply to {obj.output!r} of the {self.model_label()}"
                )
            if obj.resolved_domain(modes) == "spectral" and not isinstance(
                self.road, Iso8608RoadSpec
            ):
                raise ValueError(
                    f"design.objectives[{i}].statistic: the spectral {obj.statistic!r} needs an "
                    "ISO 8608 road (road.type 'iso8608')"
                )
        names = [str(getattr(lim, "name", "")) for lim in getattr(self, "limits", [])]
        for i, c in enumerate(self.design.constraints):
            if c not in names:
                raise ValueError(
                    f"design.constraints[{i}]: {c!r} names no entry of limits"
                    + (f" ({', '.join(names)})" if names else " (the spec has no limits)")
                )
            lim = self.limits[names.index(c)]
            if lim.spectral_peak:
                raise ValueError(
                    f"design.constraints[{i}]: {c!r} is a spectral {lim.statistic!r} (a "
                    "probability of exceeding), which a design constraint cannot take; "
                    "constrain its expected peak instead (statistic 'expected_peak')"
                )
        return self

    @model_validator(mode="after")
    def _limits_computable(self) -> Spec:
        for i, lim in enumerate(self.limits):
            where = f"limits[{i}] ({lim.name!r})"
            dom = lim.resolved_domain(list(self.analysis.modes))
            if dom == "spectral" and not spectral_available():
                raise ValueError(
                    f"{where}.statistic: the spectral {lim.statistic!r} needs the spectral mode, "
                    "which this build does not have; use a history statistic (max, min, abs_max, "
                    "rms) or domain 'history'"
                )
            if dom == "history":
                need = LIMIT_HISTORY_STATISTICS[lim.statistic]
                if not history_statistic_available(need):
                    raise ValueError(
                        f"{where}.statistic: the history mode of this build does not bound "
                        f"{lim.statistic!r} (history statistics: "
                        f"{', '.join(catalog.HISTORY_STATISTICS)})"
                    )
            if lim.output not in self.outputs:
                raise ValueError(f"{where}.output: {lim.output!r} is not among the outputs")
            if not self.statistic_applies(lim.statistic, lim.output, dom):
                raise ValueError(
                    f"{where}.statistic: the {dom} {lim.statistic!r} does not apply to "
                    f"{lim.output!r} of the {self.model_label()}"
                )
        return self

    def statistic_applies(self, statistic: str, output: str, domain: str) -> bool:
        """Whether a limit's or an objective's ``statistic`` of ``output`` is bounded by this
        spec's model in ``domain``: over the history ``max``/``min``/``abs_max``/``rms`` of any
        output, ``weighted_rms`` of a weighted acceleration, ``vibration_total`` of the model's
        vibration point, ``airborne_fraction`` of a contact force (the quarter car's or a ride
        model's corner's); in the frequency domain what the model defines for the output."""
        model = self.vehicle_model()
        if domain == "spectral":
            if statistic in LIMIT_SPECTRAL_PEAKS:  # the peak's law needs what its mean does
                statistic = "expected_peak"
            return statistic in model.applicable_statistics(output)
        if statistic == "weighted_rms":
            return output in model.weighted_outputs
        if statistic == "vibration_total":
            return output == model.vibration_point
        if statistic == "airborne_fraction":
            return catalog.statistic("airborne_fraction", "history").applies_to(output)
        return statistic in ("max", "min", "abs_max", "rms")

    @field_validator("outputs", "alpha_levels")
    @classmethod
    def _unique(cls, v: list[Any], info: ValidationInfo) -> list[Any]:
        check_distinct(v, str(info.field_name).replace("_", " "))  # "outputs", "alpha levels"
        return v

    @model_validator(mode="after")
    def _guards(self, info: ValidationInfo) -> Spec:
        limits = context_limits(info)
        self._check_statistics()
        timed = self.analysis.time_domain
        n = self.time_steps
        if self.realizations > 1 and "history" not in self.analysis.modes:
            raise ValueError(
                "road.realizations: more than one road realization needs the history mode "
                "(analysis.modes), whose searches bound each realization's statistics"
            )
        for i, lim in enumerate(self.limits):
            if lim.max_probability is not None and not lim.spectral_peak and self.realizations < 2:
                raise ValueError(
                    f"limits.{i}.max_probability: limit {lim.name!r} has a probability of "
                    "exceeding only over road realizations (road.realizations > 1) or as a "
                    "spectral peak (domain 'spectral' with max, min or abs_max)"
                )
        if timed and n > limits.max_time_steps:
            raise ValueError(
                f"road.duration / simulation.dt gives {n} time steps, over the limit of "
                f"{limits.max_time_steps} (max_time_steps)"
            )
        if timed and isinstance(self.road, Iso8608RoadSpec):
            work = n * self.road.harmonics
            if work > limits.max_road_work:
                raise ValueError(
                    f"time steps x road.harmonics = {work}, over the limit of "
                    f"{limits.max_road_work} (max_road_work)"
                )
            nyquist = 0.5 / self.simulation.dt
            f_top = self.road.band[1] * support_of(self.road.velocity)[1]
            if f_top > nyquist:
                raise ValueError(
                    f"the road's top temporal frequency band[1] x velocity = {f_top:g} Hz is above "
                    f"the Nyquist frequency 1/(2 dt) = {nyquist:g} Hz: reduce simulation.dt"
                )
        cost = estimate_cost(self)
        if cost.evaluations > limits.max_evaluations:
            raise ValueError(_over_budget(cost, limits))
        if cost.step_evaluations > limits.max_step_evaluations:
            driver = cost.driver()
            raise ValueError(
                f"{driver.field if driver else 'road.duration'}: the job needs about "
                f"{cost.step_evaluations:.3g} evaluation time steps, over the limit of "
                f"{limits.max_step_evaluations:.3g} (max_step_evaluations); shorten "
                "road.duration, coarsen simulation.dt or reduce "
                f"{driver.field if driver else 'the searches'}"
            )
        shape = [p for p in ("road.w", "road.velocity") if p in self.uncertain_parameters()]
        if shape and timed and isinstance(self.road, Iso8608RoadSpec):
            # only the time-domain evaluations resample the road; spectral ones change G_xi only
            plan = road_table_plan(self)
            assert plan is not None
            if plan.synthesis_work > limits.max_synthesis_work:
                raise ValueError(
                    f"uncertain {' and '.join(shape)} change the road's shape: its resampling "
                    f"table needs about {plan.synthesis_work:.3g} harmonic-samples of synthesis, "
                    f"over the limit of {limits.max_synthesis_work:.3g} (max_synthesis_work); "
                    "reduce road.harmonics, road.duration, the support of road.w, or make them "
                    "crisp"
                )
            if plan.error_bound > MAX_TABLE_ERROR:
                raise ValueError(
                    f"uncertain {' and '.join(shape)}: the road table would exceed its memory "
                    f"cap, and its error bound {plan.error_bound:.3g} (relative to the road RMS) "
                    f"would be over {MAX_TABLE_ERROR:g}; reduce road.duration, the speed or the "
                    "support of road.w"
                )
            resample = cost.evaluations * cost.time_steps * plan.nodes
            if resample > limits.max_step_evaluations:
                raise ValueError(
                    f"resampling the uncertain road shape costs about {resample:.3g} node time "
                    f"steps ({plan.nodes} nodes in road.w), over the limit of "
                    f"{limits.max_step_evaluations:.3g} (max_step_evaluations)"
                )
        return self

    def _check_statistics(self) -> None:
        """Statistics that apply to none of the outputs, and the spectral mode's road."""
        outputs = list(self.outputs)
        for name in self.analysis.statistics:
            if "history" in self.analysis.modes and not any(
                catalog.statistic(name, "history").applies_to(o) for o in outputs
            ):
                raise ValueError(
                    f"analysis.statistics: {name!r} applies to none of the outputs "
                    f"{', '.join(outputs)}"
                )
        elements = getattr(self.model, "nonlinear_elements", ())
        if elements and "spectral" in self.analysis.modes:
            raise ValueError(
                "analysis.modes: the spectral mode is linear; the nonlinear elements "
                f"{', '.join(elements)} need the time domain (modes 'history', 'envelope')"
            )
        if elements and self.model.type != "quarter_car":
            # the ride models' nonlinear simulator has no ISO 2631-1 filters (the quarter car's has)
            for name in ("weighted_rms", "vibration_total"):
                if name in self.analysis.statistics:
                    raise ValueError(
                        f"analysis.statistics: {name!r} is not available with the ride model's "
                        f"nonlinear elements {', '.join(elements)}"
                    )
        if "spectral" in self.analysis.modes:
            if not isinstance(self.road, Iso8608RoadSpec):
                raise ValueError(
                    "analysis.modes: the spectral mode needs a stationary random road "
                    "(road.type 'iso8608'), not a measured profile"
                )
            for name in self.analysis.spectral_settings().statistics or ():
                if not any(catalog.statistic(name, "spectral").applies_to(o) for o in outputs):
                    raise ValueError(
                        f"analysis.spectral.statistics: {name!r} applies to none of the outputs "
                        f"{', '.join(outputs)}"
                    )

    def spectral_targets(self) -> dict[str, list[str]]:
        """Per output, the spectral statistics the spectral mode bounds (empty without it): those
        of the catalog that the model defines for the output and the spec chose."""
        if "spectral" not in self.analysis.modes:
            return {}
        chosen = self.analysis.spectral_settings().statistics
        model = self.vehicle_model()
        return {
            o: [
                s
                for s in catalog.spectral_statistics_of(o)
                if (chosen is None or s in chosen) and s in model.applicable_statistics(o)
            ]
            for o in self.outputs
        }

    def history_targets(self, outputs: Sequence[str] | None = None) -> list[str]:
        """The bounded history quantities of ``outputs`` (default: the spec's): ``name``
        (extremes over t), ``name.rms``, ``name.weighted_rms`` (a weighted acceleration of the
        model) and ``name.vibration_total`` (the model's vibration point), as the spec asks."""
        stats = self.analysis.statistics
        model = self.vehicle_model()
        weighted = model.weighted_outputs
        return [
            t
            for name in (self.outputs if outputs is None else outputs)
            for t in ((name,) if "extremes" in stats else ())
            + ((f"{name}.rms",) if "rms" in stats else ())
            + (
                (f"{name}.airborne_fraction",)
                if "airborne_fraction" in stats and name.endswith("contact_force")
                else ()
            )
            + ((f"{name}.weighted_rms",) if "weighted_rms" in stats and name in weighted else ())
            + (
                (f"{name}.vibration_total",)
                if "vibration_total" in stats and name == model.vibration_point
                else ()
            )
        ]

    @property
    def realizations(self) -> int:
        """The time domain's road realizations (``road.realizations``; 1 for a measured profile,
        whose one road has no seed)."""
        return int(getattr(self.road, "realizations", 1))

    def realization_targets(self) -> list[str]:
        """The targets bounded per road realization (with ``road.realizations > 1``): the history
        targets (:meth:`history_targets`) and, for every history limit on ``max``, ``min`` or
        ``abs_max``, that statistic as a target of its own (``name.max``, ...: its focal
        intervals need both sides of the statistic, which the extremes' interval does not
        give), in the spec's order, each once."""
        targets = self.history_targets()
        modes = list(self.analysis.modes)
        for lim in self.limits:
            if lim.resolved_domain(modes) != "history":
                continue
            stat = LIMIT_HISTORY_STATISTICS[lim.statistic]
            t = f"{lim.output}.{lim.statistic if stat == 'extremes' else stat}"
            if t not in targets:
                targets.append(t)
        return targets

    def vehicle_model(self) -> VehicleModel:
        """The engine's record of the spec's model (:mod:`app.engine.models`)."""
        return vehicle_model(self.model.type, model_seat(self.model))

    def model_label(self) -> str:
        """``quarter car``, ``half car with a seat``..."""
        seat = " with a seat" if model_seat(self.model) else ""
        return f"{self.model.type.replace('_', ' ')}{seat}"

    # ----------------------------------------------------------------- derived views

    @property
    def time_steps(self) -> int:
        """Number of samples N = round(duration / dt) + 1."""
        return round(self.road.duration / self.simulation.dt) + 1

    def parameters(self) -> dict[str, FuzzyNumber]:
        """Every numeric model and road parameter by dotted path (``model.front.k1`` for a
        ride model's axle), as fuzzy numbers."""
        out: dict[str, FuzzyNumber] = {}

        def walk(prefix: str, sub: Any) -> None:
            for fname in type(sub).model_fields:
                value = getattr(sub, fname)
                if is_param_value(value):
                    if fname not in _CRISP_ONLY:
                        out[f"{prefix}.{fname}"] = to_fuzzy(value)
                elif isinstance(value, SpecModel) and fname not in _NOT_PARAMETERS:
                    walk(f"{prefix}.{fname}", value)

        walk("model", self.model)
        walk("road", self.road)
        return out

    def uncertain_parameters(self) -> dict[str, FuzzyNumber]:
        """The parameters whose support is not a single point, by dotted path."""
        return {k: v for k, v in self.parameters().items() if not v.is_crisp}

    def peak_values(self) -> dict[str, float]:
        """Every parameter at its most possible value (the core midpoint)."""
        return {k: v.peak for k, v in self.parameters().items()}


_ADVICE = {
    "optimizer": "reduce optimizer.points or optimizer.max_iterations, the outputs or the alpha "
    "levels",
    "alpha_levels": "use fewer alpha levels or fewer uncertain inputs (2^d vertices per level)",
    "monte_carlo.samples": "reduce monte_carlo.samples",
    "analysis.envelope_pool": "reduce analysis.envelope_pool",
    "analysis.influence": "turn analysis.influence off or make inputs crisp",
    "design.budget.designs": "reduce design.budget.designs, or the inner analysis's optimizer "
    "budget",
}


def _over_budget(cost: Cost, limits: Limits) -> str:
    """The size guard's message: the field that drives the cost first (the 422's field), what it
    costs, the budget and what to change."""
    driver = cost.driver()
    assert driver is not None
    advice = _ADVICE.get(driver.field.split("[")[0], "reduce the searches' budget")
    return (
        f"{driver.field}: the job is expected to need about {cost.evaluations:,} evaluations, "
        f"over the evaluation budget of {limits.max_evaluations:,} (max_evaluations); "
        f"{driver.what} take {driver.evaluations:,} of them: {advice}, or raise the budget "
        "(FUZZYRIDE_LIMITS, or --max-evaluations on the command line)"
    )


_CRISP_ONLY = frozenset(
    {
        "duration",
        "harmonics",
        "seed",
        "realizations",
        "band",
        "distance",
        "height",
        "points",
        "table",
        "offset",
        "start",
    }
)


_NOT_PARAMETERS = frozenset({"coherence"})
"""Sub-sections that are settings, not parameters (the tracks' coherence model)."""


def crg_tracks(spec: Spec) -> tuple[CrgTrack, CrgTrack | None]:
    """The wheel paths of a spec's CRG road for its model (:meth:`CrgRoadSpec.tracks`): the full
    car's at ``road.offset ± model.track/2`` (``model.track`` crisp), long enough for the front
    axle's drive ``a + b + v·T`` at the largest wheelbase and speed. ValueError naming the field."""
    road = spec.road
    assert isinstance(road, CrgRoadSpec)
    model = spec.model
    reach = support_of(road.velocity)[1] * road.duration
    if model.type != "quarter_car":
        reach += sum(support_of(getattr(model, k))[1] for k in ("a", "b"))
    width = None
    if model.type == "full_car":
        lo, hi = support_of(model.track)
        if lo != hi:
            raise ValueError(
                "model.track: must be crisp with a CRG road (its tracks are read at road.offset "
                "± model.track/2)"
            )
        width = hi
    return road.tracks(model.type, width, reach)


def _with_model_outputs(data: Any) -> Any:
    """The raw spec with its model's outputs as the default ``outputs`` (a ride model's when its
    ``model.type`` says so; the quarter car's otherwise, as the field's default)."""
    if not isinstance(data, dict) or "outputs" in data:
        return data
    model = data.get("model")
    if not isinstance(model, dict) or model.get("type") not in ("half_car", "full_car"):
        return data
    seat = model.get("seat") is not None
    return {**data, "outputs": list(vehicle_model(str(model["type"]), seat).output_names)}


# --------------------------------------------------------------------------- editing


class SpecEditError(ValueError):
    """A ``--set path=value`` override that does not name a parameter or does not parse."""


def with_overrides(
    spec: Spec, overrides: Mapping[str, Any], *, limits: Limits | None = None
) -> Spec:
    """A new, re-validated spec with dotted-path fields replaced (``{"model.m1": 300.0}``); a
    field the spec leaves out (an optional one, e.g. ``model.vehicle_class``) may be set too."""
    data = spec.model_dump(mode="json")
    for path, value in overrides.items():
        parts = path.split(".")
        node: Any = data
        for p in parts[:-1]:
            if not isinstance(node, dict) or p not in node:
                raise SpecEditError(f"unknown field '{path}'")
            node = node[p]
        known = isinstance(node, dict) and (
            parts[-1] in node or parts[-1] in sibling_fields(tuple(parts))
        )
        if not known:
            raise SpecEditError(f"unknown field '{path}'")
        node[parts[-1]] = value
    return Spec.model_validate(data, context={"limits": limits or DEFAULT_LIMITS})


def parse_spec(data: Any, *, limits: Limits | None = None) -> Spec:
    """Validate a decoded JSON document into a :class:`Spec` (raises pydantic.ValidationError)."""
    return Spec.model_validate(data, context={"limits": limits or DEFAULT_LIMITS})


def _models_in(annotation: Any) -> list[type[BaseModel]]:
    """The pydantic models an annotation can hold (through Annotated, unions and lists)."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return [annotation]
    return [m for arg in typing.get_args(annotation) for m in _models_in(arg)]


def _type_tag(model: type[BaseModel]) -> str | None:
    f = model.model_fields.get("type")
    args = typing.get_args(f.annotation) if f is not None else ()
    return str(args[0]) if len(args) == 1 else None


def sibling_fields(loc: tuple[int | str, ...]) -> list[str]:
    """The field names allowed next to the last element of a pydantic error location (of
    :class:`Spec`); empty if the location does not lead through models."""
    models: list[type[BaseModel]] = [Spec]
    for p in loc[:-1]:
        if isinstance(p, int):
            continue
        tagged = [m for m in models if _type_tag(m) == p]
        if tagged:
            models = tagged
            continue
        models = [
            sub
            for m in models
            if p in m.model_fields
            for sub in _models_in(m.model_fields[p].annotation)
        ]
        if not models:
            return []
    return sorted({name for m in models for name in m.model_fields})
