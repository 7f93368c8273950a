"""The uncertain-parameter specification: the one contract shared by CLI, API and worker.

A spec is JSON (see ``fuzzyride preset paper``). Any numeric field of ``model`` and of the road's
physical parameters may be a fuzzy number instead of a number; a parameter is named by its dotted
path (``model.m1``, ``road.G0``, ``road.velocity``). Units are SI throughout: kg, N/m, N·s/m, m/s²,
m³/cycle for ``G0``, cycle/m for spatial frequencies, m/s, s. The names, units and labels of the
parameters, outputs and statistics come from :mod:`app.contract.catalog`.

Validation names the field of every error. Size guards (:class:`Limits`) keep any accepted spec
within memory and time bounds; the service may pass tighter limits through the validation context
(``Spec.model_validate(data, context={"limits": Limits(...)})``).
"""

from __future__ import annotations

import dataclasses
import difflib
import itertools
import math
import re
import typing
from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass
from typing import Annotated, Any, Literal

from pydantic import (
    BaseModel,
    ConfigDict,
    Discriminator,
    Field,
    SerializerFunctionWrapHandler,
    Tag,
    ValidationInfo,
    field_validator,
    model_serializer,
    model_validator,
)

from app.contract import catalog
from app.contract.sections import omit_empty_sections
from app.engine.fuzzy import Crisp, CutsTable, FuzzyNumber, Trapezoidal, Triangular
from app.engine.road_table import TablePlan, plan_iso8608_table
from app.engine.search.defaults import SOA, default_polish_evaluations
from app.engine.spectral import DEFAULT_POINTS as SPECTRAL_DEFAULT_POINTS

OutputName = catalog.OutputName
StatisticName = catalog.HistoryStatisticName
MethodName = Literal["robust", "soa", "vertex", "monte_carlo", "hybrid"]
SpectralStatisticName = catalog.SpectralStatisticName
ModeName = Literal["history", "envelope", "spectral"]

Number = Annotated[float, Field(strict=True, allow_inf_nan=False)]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True)


def _check_distinct(values: Sequence[object], what: str) -> None:
    """ValueError ``<what> must be distinct`` where two of ``values`` are equal."""
    if len(set(values)) != len(values):
        raise ValueError(f"{what} must be distinct")


# --------------------------------------------------------------------------- fuzzy numbers


class TriangularSpec(_Model):
    """Triangular fuzzy number: membership 0 at ``lower`` and ``upper``, 1 at ``peak``."""

    type: Literal["triangular"]
    lower: Number
    peak: Number
    upper: Number

    @model_validator(mode="after")
    def _ordered(self) -> TriangularSpec:
        if not (self.lower <= self.peak <= self.upper):
            raise ValueError(
                f"need lower <= peak <= upper, got {self.lower} > {self.peak}"
                if self.lower > self.peak
                else f"need lower <= peak <= upper, got peak {self.peak} > upper {self.upper}"
            )
        return self

    def to_fuzzy(self) -> FuzzyNumber:
        return Triangular(self.lower, self.peak, self.upper)


class TrapezoidalSpec(_Model):
    """Trapezoidal fuzzy number: support ``[lower, upper]``, core ``[core[0], core[1]]``."""

    type: Literal["trapezoidal"]
    lower: Number
    core: Annotated[list[Number], Field(min_length=2, max_length=2)]
    upper: Number

    @model_validator(mode="after")
    def _ordered(self) -> TrapezoidalSpec:
        a, b = self.core
        if not (self.lower <= a <= b <= self.upper):
            raise ValueError(
                f"need lower <= core[0] <= core[1] <= upper, got {self.lower}, [{a}, {b}], "
                f"{self.upper}"
            )
        return self

    def to_fuzzy(self) -> FuzzyNumber:
        return Trapezoidal(self.lower, self.core[0], self.core[1], self.upper)


class CutSpec(_Model):
    """One row of a cuts table: the interval ``[lower, upper]`` at level ``alpha``."""

    alpha: Annotated[Number, Field(ge=0.0, le=1.0)]
    lower: Number
    upper: Number

    @model_validator(mode="after")
    def _ordered(self) -> CutSpec:
        if self.lower > self.upper:
            raise ValueError(f"need lower <= upper, got {self.lower} > {self.upper}")
        return self


class CutsSpec(_Model):
    """A fuzzy number as a table of nested α-cuts (α = 0 and α = 1 included); linear between."""

    type: Literal["cuts"]
    cuts: Annotated[list[CutSpec], Field(min_length=2, max_length=101)]

    @model_validator(mode="after")
    def _nested(self) -> CutsSpec:
        rows = sorted(self.cuts, key=lambda c: c.alpha)
        alphas = [c.alpha for c in rows]
        if alphas[0] != 0.0 or alphas[-1] != 1.0:
            raise ValueError("a cuts table must include alpha = 0 and alpha = 1")
        if len(set(alphas)) != len(alphas):
            raise ValueError("cut levels must be distinct")
        for prev, cur in itertools.pairwise(rows):
            if cur.lower < prev.lower or cur.upper > prev.upper:
                raise ValueError(
                    f"cuts must be nested: the cut at alpha={cur.alpha} is not inside the cut at "
                    f"alpha={prev.alpha}"
                )
        return self

    def to_fuzzy(self) -> FuzzyNumber:
        rows = sorted(self.cuts, key=lambda c: c.alpha)
        return CutsTable(
            tuple(c.alpha for c in rows), tuple(c.lower for c in rows), tuple(c.upper for c in rows)
        )


FuzzySpec = TriangularSpec | TrapezoidalSpec | CutsSpec


def _param_kind(v: Any) -> str | None:
    if isinstance(v, Mapping):
        t = v.get("type")
        return t if isinstance(t, str) else "missing"
    if isinstance(v, BaseModel):
        return getattr(v, "type", None)
    return "number"


Param = Annotated[
    Annotated[Number, Tag("number")]
    | Annotated[TriangularSpec, Tag("triangular")]
    | Annotated[TrapezoidalSpec, Tag("trapezoidal")]
    | Annotated[CutsSpec, Tag("cuts")],
    Discriminator(
        _param_kind,
        custom_error_type="invalid_parameter",
        custom_error_message=(
            "expected a number or a fuzzy number with type 'triangular', 'trapezoidal' or 'cuts'"
        ),
    ),
]
"""A crisp number or a fuzzy number."""


def to_fuzzy(value: float | FuzzySpec) -> FuzzyNumber:
    """The engine's fuzzy number for a spec parameter (a crisp number gives :class:`Crisp`)."""
    if isinstance(value, int | float):
        return Crisp(float(value))
    return value.to_fuzzy()


def _support(value: float | FuzzySpec) -> tuple[float, float]:
    return to_fuzzy(value).support


def _positive(cls: Any, value: float | FuzzySpec, info: ValidationInfo) -> float | FuzzySpec:
    lo, _ = _support(value)
    if lo <= 0.0:
        raise ValueError(f"{info.field_name} must be positive over its whole range, got {lo}")
    return value


# --------------------------------------------------------------------------- model and road


def _about(path: str) -> str:
    """A parameter field's schema description, from the catalog."""
    p = catalog.parameter(path)
    return f"{p.label} [{p.unit}]: {p.description}; typically {p.typical[0]:g} to {p.typical[1]:g}"


class QuarterCarSpec(_Model):
    """The 2-DOF quarter-car of the paper's Eq. 8 (masses kg, stiffness N/m, damping N·s/m)."""

    type: Literal["quarter_car"] = "quarter_car"
    m1: Param = Field(description=_about("model.m1"))
    m2: Param = Field(description=_about("model.m2"))
    k1: Param = Field(description=_about("model.k1"))
    c1: Param = Field(description=_about("model.c1"))
    k2: Param = Field(description=_about("model.k2"))
    g: Param = Field(9.81, description=_about("model.g"))

    check_positive = field_validator("m1", "m2", "k1", "c1", "k2", "g")(_positive)


class Iso8608RoadSpec(_Model):
    """A random road with the ISO 8608 displacement PSD ``G(n) = G0·(n/n0)^(−w)``."""

    type: Literal["iso8608"]
    G0: Param = Field(description=_about("road.G0"))
    n0: Param = Field(0.1, description=_about("road.n0"))
    w: Param = Field(2.0, description=_about("road.w"))
    band: Annotated[list[Number], Field(min_length=2, max_length=2)] = Field(
        default_factory=lambda: [0.011, 2.83],
        description="spatial frequency band of the synthesis [cycle/m]",
    )
    harmonics: Annotated[int, Field(strict=True, ge=1, le=100_000)] = Field(
        2000, description="number of harmonics in the superposition"
    )
    velocity: Param = Field(description=_about("road.velocity"))
    duration: Annotated[Number, Field(gt=0.0)] = Field(description="simulated time [s]")
    seed: Annotated[int, Field(strict=True, ge=0, lt=2**63)] = Field(
        1, description="seed of the random phases"
    )

    check_positive = field_validator("G0", "n0", "w", "velocity")(_positive)

    @field_validator("band")
    @classmethod
    def _band(cls, v: list[float]) -> list[float]:
        if not (0.0 < v[0] < v[1]):
            raise ValueError(f"need 0 < band[0] < band[1] (cycle/m), got {v}")
        return v


class ProfileRoadSpec(_Model):
    """A measured road profile: heights [m] at increasing distances [m], driven at ``velocity``.

    Give ``distance`` and ``height`` inline, or (CLI only) ``file``: a CSV or JSON file, relative
    to the spec file, that the CLI loads and inlines before validation.
    """

    type: Literal["profile"]
    distance: list[Number] = Field(
        default_factory=list, description="distances [m]; at most max_profile_points"
    )
    height: list[Number] = Field(
        default_factory=list, description="heights [m]; at most max_profile_points"
    )
    file: str | None = None
    scale: Param = Field(1.0, description=_about("road.scale"))
    velocity: Param = Field(description=_about("road.velocity"))
    duration: Annotated[Number, Field(gt=0.0)] = Field(description="simulated time [s]")

    check_positive = field_validator("scale", "velocity")(_positive)

    @field_validator("distance", "height")
    @classmethod
    def _max_points(cls, v: list[float], info: ValidationInfo) -> list[float]:
        limit = context_limits(info).max_profile_points
        if len(v) > limit:
            raise ValueError(
                f"{len(v)} profile points, over the limit of {limit} (max_profile_points)"
            )
        return v

    @model_validator(mode="after")
    def _profile(self) -> ProfileRoadSpec:
        if self.file is not None:
            if self.distance or self.height:
                raise ValueError("give either file or distance and height, not both")
            return self
        if len(self.distance) < 2 or len(self.distance) != len(self.height):
            raise ValueError(
                "distance and height need the same length, at least 2 points, got "
                f"{len(self.distance)} and {len(self.height)}"
            )
        if any(b <= a for a, b in itertools.pairwise(self.distance)):
            raise ValueError("distance must increase strictly")
        top_speed = _support(self.velocity)[1]
        drive, length = top_speed * self.duration, self.distance[-1] - self.distance[0]
        if drive > length:
            raise ValueError(
                f"the drive (velocity up to {top_speed:g} m/s for duration {self.duration:g} s "
                f"= {drive:g} m) is longer than the profile ({length:g} m)"
            )
        return self


RoadSpec = Annotated[Iso8608RoadSpec | ProfileRoadSpec, Field(discriminator="type")]


# --------------------------------------------------------------------------- analysis settings


class SimulationSpec(_Model):
    """Time integration settings."""

    dt: Annotated[Number, Field(gt=0.0, le=1.0, description="time step [s]")] = 0.001


class SpectralSpec(_Model):
    """The frequency-domain analysis (``"spectral"`` in ``analysis.modes``): exact statistics of
    the stationary response to the ISO 8608 road (:mod:`app.engine.spectral`)."""

    statistics: (
        Annotated[
            list[SpectralStatisticName],
            Field(min_length=1, max_length=len(catalog.SPECTRAL_STATISTICS)),
        ]
        | None
    ) = Field(
        default=None,
        description="spectral statistics to bound (each for the outputs it applies to); "
        "default: all that apply to the spec's outputs",
    )
    points: Annotated[int, Field(strict=True, ge=1, le=64)] = Field(
        default=SPECTRAL_DEFAULT_POINTS,
        description="Gauss-Legendre nodes per panel of the integration grid (15 panels)",
    )

    @field_validator("statistics")
    @classmethod
    def _unique(cls, v: list[str] | None) -> list[str] | None:
        if v is not None:
            _check_distinct(v, "entries")
        return v


class AnalysisSpec(_Model):
    """Which analyses to run (the paper's two ways, and the frequency domain)."""

    modes: Annotated[list[ModeName], Field(min_length=1, max_length=3)] = ["history", "envelope"]
    envelope_pool: Annotated[
        int,
        Field(
            strict=True,
            ge=0,
            le=65_536,
            description="scrambled Sobol points per alpha-box for the envelopes",
        ),
    ] = 1024
    statistics: Annotated[
        list[StatisticName],
        Field(
            min_length=1,
            max_length=len(catalog.HISTORY_STATISTICS),
            description="'extremes': min/max over time; 'rms': the interval of the RMS over time",
        ),
    ] = ["extremes"]

    influence: bool = Field(
        default=False,
        description="also bound every history target with each uncertain input fixed at its "
        "peak (one extra 'influence' part per input), for the inputs' shares of the interval "
        "widths (result: outputs[name].influence). Off by default: it costs about d times the "
        "history searches (d uncertain inputs); the paper-limits preset turns it on.",
    )

    history_parts: Annotated[
        int,
        Field(
            strict=True,
            ge=1,
            le=8,
            description="independent parts the history searches are dealt into, for parallel "
            "workers (1: every search of an alpha-level advances in one batched simulation, the "
            "most work per core; more: more workers share the job). The bounds do not depend "
            "on it.",
        ),
    ] = 2
    spectral: SpectralSpec | None = Field(
        default=None,
        description="settings of the spectral mode (default when the mode is on: all "
        "statistics that apply, the engine's default grid)",
    )

    @field_validator("modes", "statistics")
    @classmethod
    def _unique(cls, v: list[str]) -> list[str]:
        _check_distinct(v, "entries")
        return v

    @model_serializer(mode="wrap")
    def _omit_unset_spectral(self, handler: SerializerFunctionWrapHandler) -> dict[str, Any]:
        """``spectral`` is left out when not given and ``influence`` when off, so specs without
        them dump as before."""
        data: dict[str, Any] = handler(self)
        if data.get("spectral", 0) is None:
            del data["spectral"]
        if data.get("influence") is False:
            del data["influence"]
        return data

    @property
    def time_domain(self) -> bool:
        """Whether a time-domain mode (history or envelope) runs."""
        return "history" in self.modes or "envelope" in self.modes

    def spectral_settings(self) -> SpectralSpec:
        """``spectral`` or its defaults."""
        return self.spectral or SpectralSpec()


class OptimizerSpec(_Model):
    """The bound search: ``robust`` (the default: the paper's Spiral Optimization with a stagnation
    rule, cold restarts over the whole box, box vertices and a polish; see
    :class:`app.engine.search.RobustSearch`), ``soa`` (exactly the paper's), and the
    alternatives."""

    method: MethodName = "robust"
    points: Annotated[int, Field(strict=True, ge=2, le=2000)] = SOA.points
    contraction: Annotated[Number, Field(gt=0.0, lt=1.0)] = SOA.contraction
    angle: Annotated[Number, Field(gt=0.0, lt=2 * math.pi)] = SOA.angle
    dispersion: Annotated[Number, Field(ge=0.0, le=1000.0)] = SOA.dispersion
    max_iterations: Annotated[int, Field(strict=True, ge=0, le=100_000)] = SOA.max_iterations
    tolerance: Annotated[Number, Field(ge=0.0)] = SOA.tolerance
    seed: Annotated[int, Field(strict=True, ge=0, lt=2**63)] = SOA.seed

    def propagate_options(self) -> dict[str, Any]:
        """These settings as :func:`~app.engine.propagate.propagate` options, the same for every
        search of a job: ``points``, ``max_iterations`` and ``seed`` for ``robust``, ``soa``,
        ``hybrid`` and ``monte_carlo``; the spiral's ``contraction``, ``angle``, ``dispersion``
        and ``tolerance`` for ``robust``, ``soa`` and ``hybrid``; none for ``vertex``."""
        options: dict[str, Any] = {}
        if self.method in ("robust", "soa", "hybrid", "monte_carlo"):
            options = {"points": self.points, "max_iterations": self.max_iterations}
            options["seed"] = self.seed
        if self.method in ("robust", "soa", "hybrid"):
            options.update(
                contraction=self.contraction,
                angle=self.angle,
                dispersion=self.dispersion,
                tolerance=self.tolerance,
            )
        return options


class MonteCarloSpec(_Model):
    """The Monte Carlo cross-check: uniform samples in each α-box."""

    samples: Annotated[int, Field(strict=True, ge=0, le=1_000_000)] = 1000
    seed: Annotated[int, Field(strict=True, ge=0, lt=2**63)] = 3


# --------------------------------------------------------------------------- design limits

LimitStatistic = Literal["max", "min", "abs_max", "rms", "weighted_rms", "expected_peak", "dlc"]
LIMIT_HISTORY_STATISTICS: dict[str, str] = {
    "max": "extremes",
    "min": "extremes",
    "abs_max": "extremes",
    "rms": "rms",
    "weighted_rms": "weighted_rms",
}
"""A history limit statistic -> the analysis statistic that bounds it (``max``/``min``/``abs_max``
are read off the ``extremes`` interval, see :mod:`app.analysis.limits`)."""
LIMIT_SPECTRAL_STATISTICS: frozenset[str] = frozenset(
    {"rms", "weighted_rms", "expected_peak", "dlc"}
)
"""The spectral limit statistics (issue 9's spectral mode)."""
_STAT_OUTPUTS: dict[str, tuple[str, ...]] = {
    "weighted_rms": ("acceleration",),
    "dlc": ("tire_force",),
}


def spectral_available() -> bool:
    """Whether this build has the spectral mode (statistics of domain ``spectral`` in the
    catalog)."""
    return any(getattr(st, "domain", "") == "spectral" for st in catalog.STATISTICS)


def history_statistic_available(name: str) -> bool:
    """Whether the history mode of this build bounds statistic ``name``."""
    return name in catalog.HISTORY_STATISTICS


def _resolved_domain(
    domain: str | None,
    statistic: str,
    history: Collection[str],
    spectral: Collection[str],
    modes: Sequence[str],
) -> str:
    """Where a statistic is evaluated: ``domain`` if given, else the one domain whose statistics
    (``history``, ``spectral``) have it, else ``spectral`` if the analysis runs that mode."""
    if domain is not None:
        return domain
    if statistic not in history:
        return "spectral"
    if statistic not in spectral:
        return "history"
    return "spectral" if "spectral" in modes else "history"


class LimitSpec(_Model):
    """A design limit on one statistic of one output: ``lower <= statistic <= upper``.

    ``statistic``: a history one (``max``, ``min``, ``abs_max`` over the time history, ``rms``,
    ``weighted_rms``) or a spectral one (``rms``, ``weighted_rms``, ``expected_peak``, ``dlc``).
    ``domain`` picks one where both compute the name; without it the spectral one is used when the
    analysis runs the spectral mode (``expected_peak``/``dlc`` are spectral, ``max``/``min``/
    ``abs_max`` history, whatever the modes).
    """

    name: Annotated[str, Field(min_length=1, max_length=100)]
    output: OutputName
    statistic: LimitStatistic
    upper: Number | None = None
    lower: Number | None = None
    domain: Literal["history", "spectral"] | None = None

    @field_validator("statistic")
    @classmethod
    def _applies(cls, v: str, info: ValidationInfo) -> str:
        out = info.data.get("output")
        allowed = _STAT_OUTPUTS.get(v)
        if out is not None and allowed is not None and out not in allowed:
            raise ValueError(
                f"limit {info.data.get('name')!r}: statistic {v!r} applies to "
                f"{' and '.join(allowed)} only, not {out!r}"
            )
        return v

    @field_validator("domain")
    @classmethod
    def _domain(cls, v: str | None, info: ValidationInfo) -> str | None:
        stat = info.data.get("statistic")
        if stat is None or v is None:
            return v
        if v == "history" and stat not in LIMIT_HISTORY_STATISTICS:
            raise ValueError(f"statistic {stat!r} is spectral only (no history {stat!r})")
        if v == "spectral" and stat not in LIMIT_SPECTRAL_STATISTICS:
            raise ValueError(f"statistic {stat!r} is history only (no spectral {stat!r})")
        return v

    @model_validator(mode="after")
    def _sides(self) -> LimitSpec:
        if self.upper is None and self.lower is None:
            raise ValueError(f"limit {self.name!r} needs 'upper' and/or 'lower'")
        if self.upper is not None and self.lower is not None and self.lower > self.upper:
            raise ValueError(f"limit {self.name!r}: lower {self.lower} is above upper {self.upper}")
        far = {"max": "lower", "abs_max": "lower", "min": "upper"}.get(self.statistic)
        if far is not None and getattr(self, far) is not None:
            raise ValueError(
                f"limit {self.name!r}: a {far} limit on {self.statistic!r} would need the "
                f"{'smallest' if far == 'lower' else 'largest'} {self.statistic} over the inputs, "
                "which the analysis does not bound (only the side that reaches out: upper for "
                "max/abs_max, lower for min)"
            )
        return self

    def resolved_domain(self, modes: Sequence[str]) -> str:
        """``history`` or ``spectral``: where this limit is evaluated."""
        return _resolved_domain(
            self.domain, self.statistic, LIMIT_HISTORY_STATISTICS, LIMIT_SPECTRAL_STATISTICS, modes
        )


def _with_limit_needs(data: Any) -> Any:
    """The raw spec with what its limits need added: the output in ``outputs``, the history mode
    and the bounded statistic in ``analysis.statistics`` (or the spectral mode and statistic).
    Anything not a plain dict is left for the field validation to report."""
    if not isinstance(data, dict) or not isinstance(data.get("limits"), list):
        return data
    limits = [x for x in data["limits"] if isinstance(x, dict)]
    if not limits:
        return data
    data = dict(data)
    analysis = data.get("analysis", {})
    if isinstance(analysis, BaseModel):
        analysis = analysis.model_dump(mode="json")
    if not isinstance(analysis, dict):
        return data
    analysis = dict(analysis)
    modes = list(analysis.get("modes", AnalysisSpec.model_fields["modes"].default))
    stats = list(analysis.get("statistics", AnalysisSpec.model_fields["statistics"].default))
    outputs = data.get("outputs")
    outputs = list(outputs) if isinstance(outputs, list) else None
    # the spectral mode runs if asked or if a limit can only be spectral; decide that first, so
    # that a limit on a name both domains compute goes to the spectral one whenever it runs
    spectral_on = "spectral" in modes or (
        spectral_available()
        and any(
            x.get("domain") == "spectral"
            or (
                x.get("domain") is None
                and x.get("statistic") in LIMIT_SPECTRAL_STATISTICS
                and x.get("statistic") not in LIMIT_HISTORY_STATISTICS
            )
            for x in limits
        )
    )
    for lim in limits:
        out, stat, dom = lim.get("output"), lim.get("statistic"), lim.get("domain")
        if not isinstance(out, str) or not isinstance(stat, str):
            continue
        if outputs is not None and out in catalog.OUTPUT_NAMES and out not in outputs:
            outputs.append(out)
        if dom is None:
            if stat not in LIMIT_HISTORY_STATISTICS:
                dom = "spectral"
            elif stat not in LIMIT_SPECTRAL_STATISTICS:
                dom = "history"
            else:
                dom = "spectral" if spectral_on else "history"
        if dom == "history" and stat in LIMIT_HISTORY_STATISTICS:
            need = LIMIT_HISTORY_STATISTICS[stat]
            if "history" not in modes:
                modes.insert(0, "history")
            if need not in stats and history_statistic_available(need):
                stats.append(need)
        elif dom == "spectral" and stat in LIMIT_SPECTRAL_STATISTICS and spectral_available():
            if "spectral" not in modes:
                modes.append("spectral")
            spectral = analysis.get("spectral")
            if (
                isinstance(spectral, dict)
                and isinstance(spectral.get("statistics"), list)
                and stat not in spectral["statistics"]
            ):
                analysis["spectral"] = {**spectral, "statistics": [*spectral["statistics"], stat]}
    analysis["modes"] = modes
    analysis["statistics"] = stats
    data["analysis"] = analysis
    if outputs is not None:
        data["outputs"] = outputs
    return data


# --------------------------------------------------------------------------- robust design

DESIGN_SPECTRAL_STATISTICS: tuple[str, ...] = (
    "rms",
    "weighted_rms",
    "expected_peak",
    "dlc",
    "lift_off_rate",
)
"""Objective statistics of the spectral domain (:func:`app.engine.spectral.spectral_statistics`)."""
DESIGN_HISTORY_STATISTICS: tuple[str, ...] = ("max", "min", "abs_max", "rms")
"""Objective statistics of the time-history domain (``max``/``min``/``abs_max`` over time, RMS)."""
DesignStatistic = Literal[
    "rms", "weighted_rms", "expected_peak", "dlc", "lift_off_rate", "max", "min", "abs_max"
]
_DESIGN_STAT_OUTPUTS: dict[str, tuple[str, ...]] = {
    "weighted_rms": ("acceleration",),
    "dlc": ("tire_force",),
    "lift_off_rate": ("tire_force",),
}


class DesignObjectiveSpec(_Model):
    """One objective: the ``side`` (``upper``/``lower``) bound of ``statistic`` of ``output`` at
    ``alpha`` (``upper`` at α = 0 is the worst case of a statistic to minimize), to ``sense``
    (``min``/``max``). ``domain`` as for limits: without it the spectral statistic is used when the
    analysis runs the spectral mode (``expected_peak``/``dlc``/``lift_off_rate``/``weighted_rms``
    are spectral, ``max``/``min``/``abs_max`` history, whatever the modes)."""

    output: OutputName
    statistic: DesignStatistic
    alpha: Annotated[Number, Field(ge=0.0, le=1.0)] = 0.0
    side: Literal["upper", "lower"] = "upper"
    sense: Literal["min", "max"] = "min"
    domain: Literal["history", "spectral"] | None = None

    @model_validator(mode="after")
    def _applies(self) -> DesignObjectiveSpec:
        allowed = _DESIGN_STAT_OUTPUTS.get(self.statistic)
        if allowed is not None and self.output not in allowed:
            raise ValueError(
                f"statistic {self.statistic!r} applies to {' and '.join(allowed)} only, "
                f"not {self.output!r}"
            )
        if self.domain == "history" and self.statistic not in DESIGN_HISTORY_STATISTICS:
            raise ValueError(f"statistic {self.statistic!r} is spectral only (no history one)")
        if self.domain == "spectral" and self.statistic not in DESIGN_SPECTRAL_STATISTICS:
            raise ValueError(f"statistic {self.statistic!r} is history only (no spectral one)")
        return self

    def resolved_domain(self, modes: Sequence[str]) -> str:
        """``spectral`` or ``history`` (see the class docstring)."""
        return _resolved_domain(
            self.domain,
            self.statistic,
            DESIGN_HISTORY_STATISTICS,
            DESIGN_SPECTRAL_STATISTICS,
            modes,
        )


class DesignBudgetSpec(_Model):
    """The outer search's budget: ``designs`` inner fuzzy analyses in all."""

    designs: Annotated[int, Field(strict=True, ge=2, le=100_000)] = 200


class DesignSpec(_Model):
    """Robust design (``fuzzyride design``; :mod:`app.design`): choose the crisp ``variables``
    within their ranges so that the ``objectives`` (bounds of fuzzy statistics at an α) are best
    while every limit named in ``constraints`` has a possibility of being exceeded of at most
    ``max_possibility``. ``method``: the outer search, ``soa`` (Spiral Optimization on the
    feasibility-ranked objective) or ``sobol`` (scipy's scrambled Sobol space filling); see
    :mod:`app.engine.design` for which and why. ``population``: designs per generation (default
    10 for one objective, 20 for two); ``seed``: of the outer search."""

    variables: Annotated[
        dict[str, Annotated[list[Number], Field(min_length=2, max_length=2)]],
        Field(min_length=1, max_length=8),
    ]
    objectives: Annotated[list[DesignObjectiveSpec], Field(min_length=1, max_length=2)]
    constraints: Annotated[
        list[Annotated[str, Field(min_length=1, max_length=100)]], Field(max_length=50)
    ] = []
    max_possibility: Annotated[Number, Field(ge=0.0, le=1.0)] = 0.0
    method: Literal["soa", "sobol"] = "soa"
    budget: DesignBudgetSpec = DesignBudgetSpec()
    population: Annotated[int, Field(strict=True, ge=2, le=1000)] | None = None
    seed: Annotated[int, Field(strict=True, ge=0, lt=2**63)] = 11

    @field_validator("variables")
    @classmethod
    def _variables(cls, v: dict[str, list[float]]) -> dict[str, list[float]]:
        known = {p.path for p in catalog.PARAMETERS}
        for path, (lo, hi) in v.items():
            if path not in known:
                raise ValueError(f"{path}: not a catalog parameter ({', '.join(sorted(known))})")
            if not lo < hi:
                raise ValueError(f"{path}: need lower < upper, got [{lo}, {hi}]")
            if path.startswith("model.") and path != "model.g" and lo <= 0.0:
                raise ValueError(f"{path}: must be positive over its whole range, got {lo}")
        return v

    @field_validator("constraints")
    @classmethod
    def _distinct(cls, v: list[str]) -> list[str]:
        _check_distinct(v, "constraints")
        return v


# --------------------------------------------------------------------------- limits and cost


@dataclass(frozen=True)
class Limits:
    """Size guards. Defaults allow about ten times the paper case."""

    max_time_steps: int = 1_000_000
    """time steps N = duration/dt + 1"""
    max_road_work: int = 200_000_000
    """time steps × harmonics of one road synthesis"""
    max_evaluations: int = 5_000_000
    """estimated model evaluations (simulations) of the whole job"""
    max_step_evaluations: int = 20_000_000_000
    """estimated evaluations × time steps (the work of the job)"""
    max_profile_points: int = 1_000_000
    """points of a measured road profile (road.distance and road.height, each)"""
    max_synthesis_work: int = 20_000_000_000
    """with an uncertain road.w or road.velocity, the harmonic-samples (harmonics × samples) of
    the road's resampling table (:func:`road_table_plan`); about 10 s of synthesis"""

    @classmethod
    def unbounded(cls) -> Limits:
        """Every guard off (each field at 2**62), built from the fields so none can be missed:
        for re-reading a spec that was validated once already, maybe under other limits."""
        return cls(**{f.name: UNBOUNDED for f in dataclasses.fields(cls)})


UNBOUNDED = 2**62
"""The value of a guard that is off (:meth:`Limits.unbounded`)."""

DEFAULT_LIMITS = Limits()


def context_limits(info: ValidationInfo) -> Limits:
    """The limits of a validation: ``context={"limits": ...}``, else :data:`DEFAULT_LIMITS`."""
    limits = info.context.get("limits") if info.context else None
    return limits if isinstance(limits, Limits) else DEFAULT_LIMITS


@dataclass(frozen=True)
class Cost:
    """An upper estimate of the work of a job."""

    evaluations: int
    """every model evaluation: time-domain simulations and spectral evaluations"""
    time_steps: int
    """time steps of one simulation (0 when no time-domain mode runs)"""
    spectral_evaluations: int = 0
    """the part of ``evaluations`` that are spectral evaluations (microseconds each)"""

    @property
    def time_domain_evaluations(self) -> int:
        return self.evaluations - self.spectral_evaluations

    @property
    def step_evaluations(self) -> int:
        """time-domain evaluations × time steps (the spectral ones have no time steps)"""
        return self.time_domain_evaluations * self.time_steps


class Spec(_Model):
    """A complete fuzzyride analysis specification."""

    name: Annotated[str, Field(min_length=1, max_length=200)] = "analysis"
    model: QuarterCarSpec
    road: RoadSpec
    simulation: SimulationSpec = SimulationSpec()
    outputs: Annotated[
        list[OutputName], Field(min_length=1, max_length=len(catalog.OUTPUT_NAMES))
    ] = list(catalog.OUTPUT_NAMES)
    alpha_levels: Annotated[
        list[Annotated[Number, Field(ge=0.0, le=1.0)]], Field(min_length=1, max_length=101)
    ] = [0.0, 0.5, 1.0]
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
        return _with_limit_needs(data)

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
        return self

    @field_validator("outputs", "alpha_levels")
    @classmethod
    def _unique(cls, v: list[Any], info: ValidationInfo) -> list[Any]:
        _check_distinct(v, str(info.field_name).replace("_", " "))  # "outputs", "alpha levels"
        return v

    @model_validator(mode="after")
    def _guards(self, info: ValidationInfo) -> Spec:
        limits = context_limits(info)
        self._check_statistics()
        timed = self.analysis.time_domain
        n = self.time_steps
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
            f_top = self.road.band[1] * _support(self.road.velocity)[1]
            if f_top > nyquist:
                raise ValueError(
                    f"the road's top temporal frequency band[1] x velocity = {f_top:g} Hz is above "
                    f"the Nyquist frequency 1/(2 dt) = {nyquist:g} Hz: reduce simulation.dt"
                )
        cost = estimate_cost(self)
        if cost.evaluations > limits.max_evaluations:
            raise ValueError(
                f"the job needs about {cost.evaluations} evaluations, over the evaluation budget "
                f"of {limits.max_evaluations} (max_evaluations): reduce optimizer.points, "
                "optimizer.max_iterations, monte_carlo.samples, analysis.envelope_pool or the "
                "number of alpha levels"
            )
        if cost.step_evaluations > limits.max_step_evaluations:
            raise ValueError(
                f"the job needs about {cost.step_evaluations:.3g} evaluation time steps, over the "
                f"limit of {limits.max_step_evaluations:.3g} (max_step_evaluations)"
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
            if plan.error_bound > _MAX_TABLE_ERROR:
                raise ValueError(
                    f"uncertain {' and '.join(shape)}: the road table would exceed its memory "
                    f"cap, and its error bound {plan.error_bound:.3g} (relative to the road RMS) "
                    f"would be over {_MAX_TABLE_ERROR:g}; reduce road.duration, the speed or the "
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
        """Per output, the spectral statistics the spectral mode bounds (empty without it)."""
        if "spectral" not in self.analysis.modes:
            return {}
        chosen = self.analysis.spectral_settings().statistics
        return {
            o: [s for s in catalog.spectral_statistics_of(o) if chosen is None or s in chosen]
            for o in self.outputs
        }

    # ----------------------------------------------------------------- derived views

    @property
    def time_steps(self) -> int:
        """Number of samples N = round(duration / dt) + 1."""
        return round(self.road.duration / self.simulation.dt) + 1

    def parameters(self) -> dict[str, FuzzyNumber]:
        """Every numeric model and road parameter by dotted path, as fuzzy numbers."""
        out: dict[str, FuzzyNumber] = {}
        for section in ("model", "road"):
            sub = getattr(self, section)
            for fname in type(sub).model_fields:
                value = getattr(sub, fname)
                if _is_param_value(value) and fname not in _CRISP_ONLY:
                    out[f"{section}.{fname}"] = to_fuzzy(value)
        return out

    def uncertain_parameters(self) -> dict[str, FuzzyNumber]:
        """The parameters whose support is not a single point, by dotted path."""
        return {k: v for k, v in self.parameters().items() if not v.is_crisp}

    def peak_values(self) -> dict[str, float]:
        """Every parameter at its most possible value (the core midpoint)."""
        return {k: v.peak for k, v in self.parameters().items()}


_CRISP_ONLY = frozenset({"duration", "harmonics", "seed", "band", "distance", "height"})


def _is_param_value(value: Any) -> bool:
    return (isinstance(value, int | float) and not isinstance(value, bool)) or isinstance(
        value, TriangularSpec | TrapezoidalSpec | CutsSpec
    )


_MAX_TABLE_ERROR = 1e-6
"""Largest accepted a-priori error of the road table, relative to the road RMS."""


def road_table_plan(spec: Spec) -> TablePlan | None:
    """The road resampling table an uncertain ``road.w`` / ``road.velocity`` needs, else None.

    Its :attr:`~app.engine.road_table.TablePlan.synthesis_work` is the one-off construction cost;
    each evaluation then costs ``nodes × time steps`` multiply-adds (see
    :mod:`app.engine.road_table`). A crisp shape (or a profile road) needs no table.
    """
    if not isinstance(spec.road, Iso8608RoadSpec):
        return None
    uncertain = spec.uncertain_parameters()
    if "road.w" not in uncertain and "road.velocity" not in uncertain:
        return None
    params = spec.parameters()
    return plan_iso8608_table(
        params["road.w"].support,
        params["road.velocity"].support,
        (spec.road.band[0], spec.road.band[1]),
        spec.road.harmonics,
        spec.simulation.dt,
        spec.road.duration,
    )


def n_box_evaluations(spec: Spec) -> tuple[int, int]:
    """(uncertain dimension d, number of α-levels whose box is not a single point)."""
    params = spec.uncertain_parameters()
    d = len(params)
    wide = 0
    for a in spec.alpha_levels:
        if any(fz.cut(a)[0] < fz.cut(a)[1] for fz in params.values()):
            wide += 1
    return d, wide


def estimate_cost(spec: Spec) -> Cost:
    """An upper estimate of the evaluations (simulations) a job makes.

    The job runs ``analysis.history_parts`` history parts and one level part per α-level (see
    :mod:`app.analysis`). Per α-level whose box is not a point: the bound searches (two per output
    and statistic, each a population of ``optimizer.points`` for ``max_iterations + 1`` generations
    for SOA; the vertex and hybrid methods also evaluate the box's 2^d vertices in each history
    part), and the level part's vertices, Monte Carlo cross-check and, for the envelope mode, the
    Sobol pool twice (the second half measures how much the envelope moves when the pool is
    doubled). A degenerate box costs each part one evaluation. Influence parts and the design
    limits' extra levels: :func:`_limits_cost`.
    """
    d, wide = n_box_evaluations(spec)
    n_alpha = len(spec.alpha_levels)
    vertices = 2 ** min(d, 30)
    opt = spec.optimizer
    generations = opt.max_iterations + 1
    spectral = _spectral_cost(spec, d, wide, vertices, generations)
    designs = design_inner_evaluations(spec) * (
        spec.design.budget.designs if spec.design is not None else 0
    )
    if not spec.analysis.time_domain:
        _, extra_spectral = _limits_cost(spec, d, wide, 0, generations)
        total = spectral + extra_spectral + designs
        return Cost(evaluations=total, time_steps=0, spectral_evaluations=total)
    per_level = vertices + spec.monte_carlo.samples
    parts = 1
    if "history" in spec.analysis.modes:
        groups = min(spec.analysis.history_parts, len(spec.outputs))
        parts += groups
        searches = 2 * sum(
            catalog.statistic(s, "history").applies_to(o)
            for o in spec.outputs
            for s in spec.analysis.statistics
        )
        if opt.method in ("soa", "robust"):
            per_level += searches * opt.points * generations
        elif opt.method == "hybrid":
            per_level += (
                searches * (opt.points * generations + default_polish_evaluations(d))
                + groups * vertices
            )
        elif opt.method == "monte_carlo":
            per_level += groups * opt.points * generations
        else:
            per_level += groups * vertices
    searched = per_level - vertices - spec.monte_carlo.samples
    if "envelope" in spec.analysis.modes:
        per_level += 2 * spec.analysis.envelope_pool
    evaluations = wide * per_level + (n_alpha - wide) * parts
    extra, extra_spectral = _limits_cost(spec, d, wide, searched, generations)
    evaluations += extra
    spectral += extra_spectral + designs
    return Cost(
        evaluations=int(evaluations) + spectral,
        time_steps=spec.time_steps,
        spectral_evaluations=spectral,
    )


def limit_refinements(spec: Spec, tolerance: float = 1e-3) -> int:
    """An upper bound on the extra α-levels one limit's bisections compute: two suprema (Π and
    N), each halving a bracket between known levels (at most the widest gap between the spec's
    α-levels and the ends 0, 1) down to ``tolerance``, plus the ends 0 and 1 when not given."""
    levels = sorted({0.0, 1.0, *spec.alpha_levels})
    gap = max(b - a for a, b in itertools.pairwise(levels))
    halvings = max(0, math.ceil(math.log2(gap / tolerance)))
    ends = sum(1 for a in (0.0, 1.0) if a not in spec.alpha_levels)
    return 2 * halvings + ends


def _limits_cost(spec: Spec, d: int, wide: int, searched: int, generations: int) -> tuple[int, int]:
    """(time-domain, spectral) evaluations of the influence parts and the limits' bisections:
    with ``analysis.influence``, one history search of every target per uncertain input at every
    wide α (``d × wide ×`` the history searches of a level); per limit, at most
    :func:`limit_refinements` levels of the two searches of one target."""
    if d == 0:
        return 0, 0
    history = 0
    if spec.analysis.influence and "history" in spec.analysis.modes:
        history += d * wide * searched
    one_target = 2 * spec.optimizer.points * generations
    spectral = 0
    for lim in spec.limits:
        cost = limit_refinements(spec) * one_target
        if lim.resolved_domain(list(spec.analysis.modes)) == "spectral":
            spectral += cost
        else:
            history += cost
    return history, spectral


def _spectral_cost(spec: Spec, d: int, wide: int, vertices: int, generations: int) -> int:
    """Spectral evaluations of the spectral parts: per wide α-level the bound searches of every
    (output, statistic) target, the vertices and Monte Carlo cross-checks and twice the FRF
    envelope pool; a point box costs one evaluation (the cross-checks every part repeats count
    once, as in the result)."""
    targets = sum(len(v) for v in spec.spectral_targets().values())
    if not targets:
        return 0
    opt = spec.optimizer
    searches = 2 * targets
    per_level = vertices + spec.monte_carlo.samples + 2 * spec.analysis.envelope_pool
    if opt.method in ("soa", "robust"):
        per_level += searches * opt.points * generations
    elif opt.method == "hybrid":
        per_level += searches * (opt.points * generations + default_polish_evaluations(d))
    elif opt.method == "monte_carlo":
        per_level += opt.points * generations
    n_alpha = len(spec.alpha_levels)
    return int(wide * per_level + (n_alpha - wide))


DESIGN_REFINEMENTS = 10
"""Extra α-levels a constraint's possibility may cost (bisection to 1e-3 in α)."""


def design_inner_evaluations(spec: Spec) -> int:
    """An upper estimate of the evaluations of one design's inner analysis (:mod:`app.design`):
    per objective one α-level of its statistic, per constraint the spec's α-levels plus
    :data:`DESIGN_REFINEMENTS` bisection levels; each level two bound searches (``points ×
    (max_iterations + 1)`` rows each) and the box's vertices."""
    if spec.design is None:
        return 0
    d = len(spec.uncertain_parameters())
    opt = spec.optimizer
    per_level = 2 * opt.points * (opt.max_iterations + 1) + 2 ** min(d, 30)
    levels = len(spec.design.objectives) + len(spec.design.constraints) * (
        len(spec.alpha_levels) + DESIGN_REFINEMENTS
    )
    return int(levels * per_level)


# --------------------------------------------------------------------------- editing


class SpecEditError(ValueError):
    """A ``--set path=value`` override that does not name a parameter or does not parse."""


def with_overrides(
    spec: Spec, overrides: Mapping[str, Any], *, limits: Limits | None = None
) -> Spec:
    """A new, re-validated spec with dotted-path fields replaced (``{"model.m1": 300.0}``)."""
    data = spec.model_dump(mode="json")
    for path, value in overrides.items():
        parts = path.split(".")
        node: Any = data
        for p in parts[:-1]:
            if not isinstance(node, dict) or p not in node:
                raise SpecEditError(f"unknown field '{path}'")
            node = node[p]
        if not isinstance(node, dict) or parts[-1] not in node:
            raise SpecEditError(f"unknown field '{path}'")
        node[parts[-1]] = value
    return Spec.model_validate(data, context={"limits": limits or DEFAULT_LIMITS})


def parse_spec(data: Any, *, limits: Limits | None = None) -> Spec:
    """Validate a decoded JSON document into a :class:`Spec` (raises pydantic.ValidationError)."""
    return Spec.model_validate(data, context={"limits": limits or DEFAULT_LIMITS})


_UNION_TAGS = frozenset({"number", "triangular", "trapezoidal", "cuts", "iso8608", "profile"})
_UNION_FIELDS = frozenset({"road", *(p.field for p in catalog.PARAMETERS)})
"""Fields whose value is a tagged union: the road, and every parameter (a number or a fuzzy one)."""


def field_path(loc: tuple[int | str, ...]) -> str:
    """A dotted field path from a pydantic error location, without the union tags."""
    parts: list[str] = []
    for i, p in enumerate(loc):
        if i > 0 and p in _UNION_TAGS and loc[i - 1] in _UNION_FIELDS:
            continue
        parts.append(str(p))
    return ".".join(parts)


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


def did_you_mean(name: str, candidates: Sequence[str]) -> str:
    """``"; did you mean 'velocity'?"`` for the closest candidate (difflib), else ``""``."""
    close = difflib.get_close_matches(name, list(candidates), n=1, cutoff=0.6)
    return f"; did you mean '{close[0]}'?" if close else ""


def format_errors(exc: Any) -> list[dict[str, str]]:
    """pydantic errors as ``[{"field": "model.m1.lower", "message": ...}]``; an unknown field
    gets ``Extra inputs are not permitted; did you mean 'm1'?`` (the closest field name at its
    level, if one is close)."""
    out = []
    for err in exc.errors(include_url=False):
        raw_loc = tuple(err.get("loc", ()))
        loc = field_path(raw_loc)
        msg = str(err.get("msg", "invalid"))
        if msg.startswith("Value error, "):
            msg = msg[len("Value error, ") :]
        if err.get("type") == "extra_forbidden" and raw_loc and isinstance(raw_loc[-1], str):
            msg += did_you_mean(raw_loc[-1], sibling_fields(raw_loc))
        if not loc:  # a check across fields names the field its message starts with
            named = _NAMED_FIELD.match(msg)
            loc = named.group(1) if named else ""
        out.append({"field": loc or "(spec)", "message": msg})
    return out


_NAMED_FIELD = re.compile(r"([A-Za-z_][\w.]*(?:\[\d+\][\w.]*)*)(?: \('[^']*'\))?: ")
"""The field path a spec-level check's message starts with: ``design.variables.model.m1: ...``,
``limits[0] ('stroke'): ...``."""
