"""The result contract (``result.json``): what CLI, API, worker, figures and dashboard share.

Units: every value of an output is in that output's ``unit`` (m/s², N, m); inputs in theirs (kg,
N/m, N·s/m, m³/cycle, cycle/m, m/s); time in s. Lists indexed by time have the length of ``time``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import Annotated, Any, ClassVar, Final, Literal, cast

import numpy as np
from numpy.typing import NDArray
from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    PrivateAttr,
    SerializerFunctionWrapHandler,
    model_serializer,
    model_validator,
)

from app.contract.catalog import HistoryStatisticName, SpectralStatisticName
from app.contract.codec import decode_array, encode_array
from app.contract.sections import omit_empty_sections

__all__ = [
    "RESULT_VERSION",
    "AnalysisResult",
    "Bound",
    "BoundPointTable",
    "ConvergenceTrace",
    "DesignPoint",
    "DesignResult",
    "DistributionCut",
    "EnvelopeLevel",
    "Hull",
    "InfluenceEntry",
    "InputSummary",
    "LimitMargin",
    "LimitResult",
    "OutputResult",
    "PackedArray",
    "RealizationCut",
    "RealizationsResult",
    "RoadSummary",
    "SpectralBound",
    "SpectralEnvelope",
    "SpectralEnvelopeLevel",
    "WorstCaseHistory",
    "runs_of",
]

RESULT_VERSION = 1


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid")


class _Truncatable(_Model):
    """A document with a ``truncated`` flag, left out of its dump when false (so documents of
    jobs within their budget dump as before the flag existed)."""

    truncated: bool = False
    OPTIONAL: ClassVar[tuple[str, ...]] = ()
    """Fields a later feature added, left out of the dump while None (older documents unchanged)."""

    @model_serializer(mode="wrap")
    def _omit_untruncated(self, handler: SerializerFunctionWrapHandler) -> dict[str, Any]:
        data: dict[str, Any] = handler(self)
        if data.get("truncated") is False:
            del data["truncated"]
        for name in self.OPTIONAL:
            if name in data and data[name] is None:
                del data[name]
        return data


class Hull(_Model):
    """An interval found by a cross-check (the vertex or Monte Carlo hull)."""

    lower: float
    upper: float


class Bound(_Truncatable):
    """The interval of one output (or of its RMS) over one α-box, with the inputs causing it."""

    alpha: float
    lower: float
    upper: float
    argmin: dict[str, float] = Field(description="input values at the lower bound")
    argmax: dict[str, float] = Field(description="input values at the upper bound")
    evaluations: int = Field(description="model evaluations spent on this output and level")
    cross_checks: dict[str, Hull] = Field(default_factory=dict)
    proven_miss: dict[str, str | None] = Field(
        default_factory=dict,
        description="per side, the cross-check that beat the search (its value was taken)",
    )
    clamped: dict[str, bool] = Field(
        default_factory=dict, description="per side, whether nesting across α changed the value"
    )
    restarts: dict[str, int] = Field(
        default_factory=dict,
        description="per side, how often the search continued from a cross-check or envelope "
        "point that beat it (method robust)",
    )
    truncated: bool = Field(
        default=False,
        description="the job's evaluation budget (max_evaluations) ran out before this bound's "
        "search ended: the best found by then, possibly narrower than the true interval (left "
        "out when false)",
    )


class PackedArray(_Model):
    """An array inside ``result.json`` as :func:`app.contract.codec.encode_array` writes it:
    ``data`` is the base64 of the zlib stream (RFC 1950) of the little-endian bytes of the array
    in C order, byte-shuffled first when ``shuffle`` is true (all byte 0 of the items, then all
    byte 1, …). Exact, bit for bit."""

    dtype: Literal["float64", "int64", "int32"]
    shape: list[int]
    shuffle: bool = False
    data: str

    @classmethod
    def of(cls, a: NDArray[Any]) -> PackedArray:
        """The shuffled, fully compressed (zlib level 9) encoding of ``a``."""
        return cls.model_validate(encode_array(np.asarray(a), shuffle=True, level=9))

    def array(self) -> NDArray[Any]:
        """The decoded array (a fresh, writeable copy)."""
        return decode_array(self.model_dump())


def _packed_floats(v: Any) -> Any:
    """A plain list of numbers (the format before packing) becomes a :class:`PackedArray`."""
    if isinstance(v, list | tuple | np.ndarray):
        return PackedArray.of(np.asarray(v, dtype=np.float64).reshape(-1))
    return v


class BoundPointTable(_Model):
    """The distinct input points attaining an envelope: row ``i`` of ``values`` (shape ``(n,
    len(names))``, float64) is point ``i``, its columns the inputs ``names``."""

    names: list[str] = Field(default_factory=list)
    values: PackedArray = Field(default_factory=lambda: PackedArray.of(np.zeros((0, 0))))

    def __len__(self) -> int:
        return self.values.shape[0] if self.values.shape else 0

    @classmethod
    def of_points(cls, points: Sequence[Mapping[str, float]]) -> BoundPointTable:
        """The table of a list of ``{input: value}`` points (a name missing in a point is NaN)."""
        names: list[str] = []
        for p in points:
            names += [k for k in p if k not in names]
        table = np.array(
            [[float(p.get(n, math.nan)) for n in names] for p in points], dtype=np.float64
        ).reshape(len(points), len(names))
        return cls(names=names, values=PackedArray.of(table))


def _point_table(v: Any) -> Any:
    """The list of dicts (the format before packing) becomes a :class:`BoundPointTable`."""
    if isinstance(v, list | tuple):
        return BoundPointTable.of_points(v)
    return v


def _runs(v: Any) -> Any:
    """A per-step index list (the format before runs) becomes ``[[start, index], ...]``."""
    if isinstance(v, list | tuple | np.ndarray) and all(
        isinstance(x, int | np.integer) and not isinstance(x, bool) for x in v
    ):
        return runs_of(np.asarray(v, dtype=np.int64))
    return v


def runs_of(indices: NDArray[Any]) -> list[tuple[int, int]]:
    """Run-length form of a per-step index series: ``(start, index)`` where the index changes."""
    idx = np.asarray(indices, dtype=np.int64).reshape(-1)
    if idx.size == 0:
        return []
    starts = np.flatnonzero(np.diff(idx)) + 1
    starts = np.concatenate([[0], starts])
    return [(int(s), int(idx[s])) for s in starts]


def _expand_runs(runs: Sequence[tuple[int, int]], n: int) -> NDArray[np.int64]:
    if not runs:
        return np.zeros(0, dtype=np.int64)
    starts = np.array([r[0] for r in runs], dtype=np.int64)
    values = np.array([r[1] for r in runs], dtype=np.int64)
    if starts[0] != 0 or np.any(np.diff(starts) <= 0) or starts[-1] >= max(n, 1):
        raise ValueError("runs need starts 0 = s0 < s1 < ... < number of time steps")
    lengths = np.diff(np.append(starts, n))
    return np.repeat(values, lengths)


def _finite_extreme(a: NDArray[np.float64], side: Literal["min", "max"]) -> float | None:
    fin = a[np.isfinite(a)]
    if fin.size == 0:
        return None
    return float(fin.min() if side == "min" else fin.max())


_PackedFloats = Annotated[PackedArray, BeforeValidator(_packed_floats)]
_Runs = Annotated[list[tuple[int, int]], BeforeValidator(_runs)]


class EnvelopeLevel(_Model):
    """Per-time-step interval ``[lower(t), upper(t)]`` of an output over one α-box.

    Stored compactly: ``lower``/``upper`` as :class:`PackedArray` (read them with
    :meth:`lower_array`/:meth:`upper_array`), ``bound_points`` as a :class:`BoundPointTable`,
    ``argmin_point``/``argmax_point`` as runs ``[[start, index], ...]`` (index into the table's
    rows from time step ``start`` up to the next run's start; per-step with
    :meth:`argmin_indices`/:meth:`argmax_indices`). The format before packing (plain lists, a
    list of point dicts, per-step index lists) is accepted on input and converted.
    ``lower_min``/``upper_max`` (the finite min of lower(t) and max of upper(t)) are derived on
    validation, for readers that do not decode.
    """

    alpha: float
    lower: _PackedFloats = Field(description="lower(t), float64, one per time step")
    upper: _PackedFloats = Field(description="upper(t), float64, one per time step")
    lower_min: float | None = Field(
        default=None, description="min over t of lower(t) (finite values; derived)"
    )
    upper_max: float | None = Field(
        default=None, description="max over t of upper(t) (finite values; derived)"
    )
    pool_size: int = Field(description="parameter points simulated for this level")
    doubling_change: float = Field(
        description="max |change| of the envelope when the Sobol pool is doubled, "
        "relative to the envelope's overall range (0 = did not move)"
    )
    bound_points: Annotated[BoundPointTable, BeforeValidator(_point_table)] = Field(
        default_factory=BoundPointTable,
        description="distinct input points that attain a bound at some t",
    )
    argmin_point: _Runs = Field(
        default_factory=list,
        description="runs [start step, row of bound_points] of the point attaining lower(t)",
    )
    argmax_point: _Runs = Field(
        default_factory=list,
        description="runs [start step, row of bound_points] of the point attaining upper(t)",
    )
    history_consistency: dict[str, float] | None = Field(
        None,
        description="max over t of upper(t) and min of lower(t) against the history bounds",
    )
    _cache: dict[str, tuple[object, Any]] = PrivateAttr(default_factory=dict)

    @model_validator(mode="after")
    def _derive(self) -> EnvelopeLevel:
        lo, hi = self.lower_array(), self.upper_array()
        if lo.ndim != 1 or hi.ndim != 1:
            raise ValueError("lower and upper must be 1-D")
        self.lower_min = _finite_extreme(lo, "min")
        self.upper_max = _finite_extreme(hi, "max")
        self.argmin_indices()  # validates the runs
        self.argmax_indices()
        return self

    def _cached(self, key: str, src: object, make: Callable[[], Any]) -> Any:
        hit = self._cache.get(key)
        if hit is not None and hit[0] is src:
            return hit[1]
        value = make()
        if isinstance(value, np.ndarray):
            value.flags.writeable = False
        self._cache[key] = (src, value)
        return value

    def lower_array(self) -> NDArray[np.float64]:
        """lower(t) as a read-only float64 array (decoded once, cached)."""
        return cast("NDArray[np.float64]", self._cached("lower", self.lower, self.lower.array))

    def upper_array(self) -> NDArray[np.float64]:
        """upper(t) as a read-only float64 array (decoded once, cached)."""
        return cast("NDArray[np.float64]", self._cached("upper", self.upper, self.upper.array))

    def argmin_indices(self) -> NDArray[np.int64]:
        """Per time step, the row of :meth:`point_table` attaining lower(t) (empty: none)."""
        n = self.lower.shape[0] if self.lower.shape else 0
        runs = self.argmin_point
        return cast(
            "NDArray[np.int64]", self._cached("argmin", runs, lambda: _expand_runs(runs, n))
        )

    def argmax_indices(self) -> NDArray[np.int64]:
        """Per time step, the row of :meth:`point_table` attaining upper(t) (empty: none)."""
        n = self.upper.shape[0] if self.upper.shape else 0
        runs = self.argmax_point
        return cast(
            "NDArray[np.int64]", self._cached("argmax", runs, lambda: _expand_runs(runs, n))
        )

    def point_names(self) -> list[str]:
        """The inputs (columns) of the bound point table."""
        return list(self.bound_points.names)

    def point_table(self) -> NDArray[np.float64]:
        """The bound points as a read-only ``(n_points, n_inputs)`` array, cached."""
        table = self.bound_points.values
        return cast(
            "NDArray[np.float64]",
            self._cached(
                "points",
                table,
                lambda: table.array().reshape(len(self.bound_points), len(self.point_names())),
            ),
        )

    def point(self, i: int) -> dict[str, float]:
        """Bound point ``i`` as ``{input: value}`` (NaN columns left out)."""
        row = self.point_table()[i]
        return {n: float(v) for n, v in zip(self.point_names(), row, strict=True) if v == v}

    def has_points(self) -> bool:
        """Whether bound points and the steps attaining them are stored."""
        return len(self.bound_points) > 0 and bool(
            self.point_names() and (self.argmin_point or self.argmax_point)
        )


class InfluenceEntry(_Model):
    """The inputs' shares of one output interval's width (one statistic, one α-level).

    ``shares[p]``: the width reduction when input ``p`` is fixed at its peak value (the other
    inputs still uncertain), normalised over the inputs (they sum to 1; all 0 when no input
    reduces the width). ``widths[p]``: the width with ``p`` fixed; ``width``: the full width.
    ``drivers[side][p]``: where ``p`` sits in its cut at the bound of that side (``lower``,
    ``upper``, ``interior``, ``fixed``). ``vertex_shares``: Hanss-style corner gains of the
    box's vertices (mean |z(p = hi) − z(p = lo)| over the corner pairs), normalised; only where
    the vertices were evaluated.
    """

    statistic: str
    domain: str = "history"
    alpha: float
    width: float
    shares: dict[str, float]
    widths: dict[str, float] = Field(default_factory=dict)
    drivers: dict[str, dict[str, str]] = Field(default_factory=dict)
    vertex_shares: dict[str, dict[str, float]] = Field(
        default_factory=dict, description="per side (lower/upper), the corner-gain shares"
    )


class SpectralBound(Bound):
    """The interval of one spectral statistic of an output over one α-box (the keys of a history
    bound plus ``statistic``); in the statistic's unit (:func:`app.contract.catalog.statistic_unit`
    with domain ``"spectral"``)."""

    statistic: SpectralStatisticName
    unit: str = Field(default="", description="unit of the statistic")


class SpectralEnvelopeLevel(_Model):
    """Per-frequency interval ``[lower(f), upper(f)]`` over one α-box."""

    alpha: float
    lower: list[float]
    upper: list[float]
    pool_size: int = Field(0, description="parameter points evaluated for this level")
    doubling_change: float = Field(
        0.0,
        description="max over f of |log(full / half)| of both sides when the Sobol pool is "
        "doubled (0 = did not move; 0.01 is about 1 %)",
    )


class SpectralEnvelope(_Model):
    """FRF magnitude or response PSD envelopes of one output, on a fixed log frequency grid.

    ``frf``: ``|H_y(f)|`` in output units per metre of road; ``psd``: ``S_y(f)`` in output
    units²/Hz (one-sided). ``nominal`` is the curve at the peak values; ``modes_hz`` the body and
    wheel-hop frequencies at the peak values (uncoupled estimates); ``band_hz`` the road's
    temporal band ``[band0·v, band1·v]`` at the peak speed.
    """

    unit: str
    frequency_hz: list[float]
    levels: list[SpectralEnvelopeLevel]
    nominal: list[float] = Field(default_factory=list)
    modes_hz: dict[str, float] = Field(default_factory=dict)
    band_hz: list[float] = Field(default_factory=list)


_OPTIONAL_OUTPUT_KEYS = (
    "worst_histories",
    "weighted_rms",
    "vibration_total",
    "airborne_fraction",
    "spectral",
    "frf",
    "psd",
    "influence",
)

HISTORY_FIELDS: Final[dict[str, str]] = {
    "extremes": "history",
    "rms": "rms",
    "weighted_rms": "weighted_rms",
    "vibration_total": "vibration_total",
    "airborne_fraction": "airborne_fraction",
}
"""Each history statistic -> the :class:`OutputResult` field holding its bounds (report order)."""


ActiveState = Literal["airborne", "bump_stop", "rebound_stop"]
"""The states of the nonlinear quarter car's elements (:data:`app.engine.nonlinear.ACTIVE_STATES`):
the wheel off the road (with the linear tire: a negative contact force), the suspension on its
bump stop, on its rebound stop."""

CornerActiveState = Literal[
    "front_airborne",
    "front_bump_stop",
    "front_rebound_stop",
    "rear_airborne",
    "rear_bump_stop",
    "rear_rebound_stop",
    "front_left_airborne",
    "front_left_bump_stop",
    "front_left_rebound_stop",
    "front_right_airborne",
    "front_right_bump_stop",
    "front_right_rebound_stop",
    "rear_left_airborne",
    "rear_left_bump_stop",
    "rear_left_rebound_stop",
    "rear_right_airborne",
    "rear_right_bump_stop",
    "rear_right_rebound_stop",
]
"""The states of a half or full car's elements, per corner (``<corner>_<state>``, the corner
``front``/``rear`` of the half car, ``front_left`` ... ``rear_right`` of the full car, the state
an :data:`ActiveState`): the names of the ride simulation's ``fractions``."""


class WorstCaseHistory(_Model):
    """The history of an output for the input point of one of its extreme bounds (the car whose
    minimum is the lower bound, or whose maximum the upper one, at ``alpha``), re-simulated, with
    the time its nonlinear elements act: per state the intervals ``[[t_start, t_end], ...]`` [s]
    and their total [s] (the nonlinear models only): the quarter car's :data:`ActiveState`, a
    half or full car's per corner (:data:`CornerActiveState`), those the model has."""

    alpha: float
    side: Literal["lower", "upper"]
    point: dict[str, float] = Field(description="the uncertain inputs' values of the car")
    values: _PackedFloats = Field(description="the output at every time step, float64")
    active: dict[ActiveState | CornerActiveState, list[tuple[float, float]]] = Field(
        default_factory=dict, description="per state, the intervals [t_start, t_end] [s] in it"
    )
    active_time: dict[ActiveState | CornerActiveState, float] = Field(
        default_factory=dict, description="per state, the total time in it [s]"
    )

    def values_array(self) -> NDArray[np.float64]:
        """The history as a float64 array."""
        return np.asarray(self.values.array(), dtype=np.float64)


class OutputResult(_Model):
    """Everything found for one output. The keys of a mode that did not run are left out."""

    unit: str
    history: list[Bound] = Field(default_factory=list, description="extremes over the history")
    rms: list[Bound] = Field(default_factory=list, description="interval of the RMS value")
    envelope: list[EnvelopeLevel] = Field(default_factory=list)
    weighted_rms: list[Bound] = Field(
        default_factory=list,
        description="interval of the ISO 2631-1 weighted RMS over time (a weighted acceleration)",
    )
    vibration_total: list[Bound] = Field(
        default_factory=list,
        description="interval of the ISO 2631-1 point vibration total value a_v over time (a "
        "ride model's seat, or its CG without one) [m/s^2]",
    )
    airborne_fraction: list[Bound] = Field(
        default_factory=list,
        description="interval of the share of the duration with zero contact force (lift-off; "
        "with the linear tire: negative contact force) [-], contact_force only",
    )
    spectral: list[SpectralBound] = Field(
        default_factory=list, description="intervals of the spectral statistics, per α"
    )
    worst_histories: list[WorstCaseHistory] = Field(
        default_factory=list,
        description="the histories of the cars at the extremes' lowest-α bounds, with the "
        "intervals their nonlinear elements act in (the nonlinear quarter car only)",
    )
    frf: SpectralEnvelope | None = Field(default=None, description="|H(f)| envelopes per α")
    psd: SpectralEnvelope | None = Field(default=None, description="S(f) envelopes per α")

    @model_serializer(mode="wrap")
    def _omit_empty(self, handler: SerializerFunctionWrapHandler) -> dict[str, Any]:
        data: dict[str, Any] = handler(self)
        for key in _OPTIONAL_OUTPUT_KEYS:
            if key in data and not data[key]:
                del data[key]
        return data

    influence: list[InfluenceEntry] = Field(
        default_factory=list, description="the inputs' shares of the interval widths"
    )

    def history_bounds(self, statistic: str) -> list[Bound]:
        """The bounds of a history statistic (``extremes``, ``rms``, ``weighted_rms``,
        ``vibration_total``); KeyError for another name."""
        bounds: list[Bound] = getattr(self, HISTORY_FIELDS[statistic])
        return bounds

    def every_bound(self) -> list[Bound]:
        """Every history and spectral bound of the output."""
        return [*(b for f in HISTORY_FIELDS.values() for b in getattr(self, f)), *self.spectral]


class LimitMargin(_Model):
    """``limit − bound`` at one computed α (negative where the cut reaches beyond)."""

    alpha: float
    margin: float


class ProbabilityCut(_Model):
    """At one α-level, the smallest and largest probability of exceeding a limit over the α-cut
    (spectral: Rice/Poisson at the bounding points; time domain: belief and plausibility over the
    road realizations), and where the search found them (``argmin``/``argmax``: the inputs of
    the smallest and the largest; left out of the dump when not known)."""

    alpha: float
    lower: float = Field(ge=0.0, le=1.0)
    upper: float = Field(ge=0.0, le=1.0)
    argmin: dict[str, float] | None = Field(
        default=None, description="the inputs of the smallest probability (spectral)"
    )
    argmax: dict[str, float] | None = Field(
        default=None, description="the inputs of the largest probability (spectral)"
    )

    @model_serializer(mode="wrap")
    def _omit_unknown_points(self, handler: SerializerFunctionWrapHandler) -> dict[str, Any]:
        data: dict[str, Any] = handler(self)
        for name in ("argmin", "argmax"):
            if name in data and data[name] is None:
                del data[name]
        return data


class DistributionCut(_Model):
    """At one α-level, a p-box of a limit's statistic: ``levels`` (ascending, in the limit's
    unit) and the ``lower`` and ``upper`` cumulative distribution functions over them (the
    least and the most probability of the statistic being at or below a level), from whichever
    domain computed it (spectral: the envelope of the Rice/Poisson laws of the peak at members
    of the cut, :mod:`app.analysis.spectral_probability`)."""

    alpha: float
    levels: list[float]
    lower: list[float]
    upper: list[float]


class RealizationCut(_Model):
    """One target at one α-level over the road realizations: each realization's interval of the
    statistic over the α-cut (its focal interval, mass 1/N: a Dempster–Shafer structure), and
    the bounds over the α-cut of the realizations' mean and quantile of the statistic."""

    alpha: float
    focal: list[Hull] = Field(description="per realization k (seed road.seed + k) its interval")
    mean: Hull = Field(description="bounds over the α-cut of the mean over the realizations")
    quantile: Hull = Field(
        description="bounds over the α-cut of the realizations' quantile, in the tail that "
        "reaches out (a minimum's 1 − q, a maximum's or a statistic's q)"
    )


class RealizationsResult(_Model):
    """The time domain over ``count`` road realizations (``road.realizations > 1``)."""

    count: int
    seeds: list[int] = Field(description="the seed of each realization (road.seed + k)")
    quantile: float = Field(description="the quantile reported (analysis.quantile)")
    targets: dict[str, list[RealizationCut]] = Field(
        description="per target (output, or output.statistic) its cuts, ascending α"
    )
    evaluations: int = Field(description="simulations (candidate × realization) spent")
    truncated: bool = Field(
        default=False,
        description="the searches stopped at the job's budget: the intervals may be too narrow",
    )


class LimitResult(_Truncatable):
    """Possibility and necessity of exceeding one design limit (see app.analysis.limits)."""

    OPTIONAL = ("probability", "possibility_of_probability", "distribution")

    name: str
    output: str
    statistic: str
    domain: str
    unit: str
    upper: float | None = None
    lower: float | None = None
    possibility: float = Field(description="Π of exceeding: the largest α whose cut reaches beyond")
    necessity: float = Field(description="N of exceeding: 1 − Π(staying within the limit)")
    necessity_exact: bool = Field(
        True,
        description="False where the statistic's far end is only estimated (an upper bound)",
    )
    alpha_star: float | None = Field(description="Π found by bisection (None: never exceeded)")
    alpha_bracket: list[float] | None = Field(
        None, description="[α still exceeding, α already safe] after the bisection"
    )
    side: str | None = Field(None, description="the side exceeded at α*: lower/upper")
    scenario: dict[str, float] | None = Field(
        None, description="the input values at α* that reach beyond the limit (every input)"
    )
    margins: list[LimitMargin] = Field(default_factory=list)
    probability: list[ProbabilityCut] | None = Field(
        default=None,
        description="per α the interval of the probability of exceeding (None: not computed)",
    )
    possibility_of_probability: float | None = Field(
        default=None,
        description="with max_probability: the largest α whose upper probability is above it",
    )
    distribution: list[DistributionCut] | None = Field(
        None, description="per α the p-box of the statistic (levels, lower and upper CDF)"
    )
    evaluations: int = Field(description="model evaluations of the extra propagation levels")
    refinements: int = Field(0, description="extra α-levels computed by the bisection")
    truncated: bool = Field(
        default=False,
        description="the job's evaluation budget ran out before α* was bisected to its "
        "tolerance: Π, N and α* come from the levels computed by then (alpha_bracket is wider; "
        "left out when false)",
    )
    cuts: list[Hull] = Field(default_factory=list, description="the statistic's cut per α")
    cut_alphas: list[float] = Field(default_factory=list)


class ConvergenceTrace(_Model):
    """Best-so-far value of one search per generation."""

    output: str
    statistic: HistoryStatisticName = "extremes"
    side: Literal["lower", "upper"]
    alpha: float
    best: list[float]
    evaluations: list[int]


class InputSummary(_Model):
    """An uncertain input: its unit, its membership function and its α-cuts."""

    unit: str
    kind: str
    cuts: list[Hull]
    alphas: list[float]
    membership_x: list[float]
    membership_mu: list[float]


class RoadSummary(_Model):
    """The road at the peak parameter values, and its PSD against the ISO 8608 target."""

    kind: str
    height: list[float] = Field(description="road height at each time step [m]")
    psd_n: list[float] = Field(default_factory=list, description="spatial frequency [cycle/m]")
    psd_estimate: list[float] = Field(default_factory=list, description="Welch estimate [m^3]")
    psd_target: list[float] = Field(default_factory=list, description="ISO 8608 G(n) [m^3]")
    iso_class: str | None = None
    corner_heights: dict[str, PackedArray] = Field(
        default_factory=dict,
        description="a ride model: the road height each wheel meets at each time step [m], by "
        "corner (``height`` is the first corner's; left out for the quarter car)",
    )

    @model_serializer(mode="wrap")
    def _omit_empty(self, handler: SerializerFunctionWrapHandler) -> dict[str, Any]:
        return omit_empty_sections(handler(self))


class DesignPoint(_Model):
    """One evaluated design: its crisp ``variables``, its ``objectives`` (the bounds the spec's
    objectives name, in their order), each constraint's possibility of being exceeded, and
    whether every constraint is within ``max_possibility``."""

    variables: dict[str, float]
    objectives: list[float]
    constraints: dict[str, float] = Field(default_factory=dict)
    feasible: bool


class DesignResult(_Model):
    """``result.json``'s ``design``: the robust design's outcome (the rest of the result is the
    full analysis of its ``best`` design)."""

    best: dict[str, float] = Field(description="the best design's variables")
    objectives: list[float] = Field(description="its objectives, in the spec's order")
    constraints: dict[str, float] = Field(
        default_factory=dict, description="per constraint, its possibility of being exceeded"
    )
    feasible: bool
    method: str = Field(description="the outer search: soa or sobol")
    designs: int = Field(description="designs evaluated")
    evaluations: int = Field(description="model evaluations of their inner analyses")
    objective_specs: list[dict[str, Any]] = Field(description="the spec's objectives")
    variable_ranges: dict[str, list[float]]
    max_possibility: float
    best_index: int = Field(description="the best design's index in evaluated")
    evaluated: list[DesignPoint] = Field(description="every design, in the order asked")
    pareto: list[DesignPoint] = Field(description="the non-dominated feasible designs")
    elapsed_s: float | None = None
    stopped_at_budget: bool = Field(
        False, description="the search ended at the job's evaluation budget (left out if not)"
    )

    @model_serializer(mode="wrap")
    def _omit_unset(self, handler: SerializerFunctionWrapHandler) -> dict[str, Any]:
        data: dict[str, Any] = handler(self)
        if data.get("elapsed_s", 0) is None:
            del data["elapsed_s"]
        if data.get("stopped_at_budget") is False:
            del data["stopped_at_budget"]
        return data


class AnalysisResult(_Model):
    """``result.json``."""

    version: int = RESULT_VERSION
    fuzzyride_version: str
    spec: dict[str, object]
    static_wheel_load: float = Field(
        description="(m1 + m2)·g at the peak values [N] (a ride model: its first corner's)"
    )
    static_loads: dict[str, float] = Field(
        default_factory=dict,
        description="a ride model: the static load of every corner at the peak values [N] "
        "(left out for the quarter car)",
    )
    time: list[float]
    inputs: dict[str, InputSummary]
    road: RoadSummary
    outputs: dict[str, OutputResult]
    convergence: list[ConvergenceTrace] = Field(default_factory=list)
    evaluations: int
    elapsed_s: float
    clamp_count: int = 0
    proven_misses: int = 0
    method: str
    modes: list[Literal["history", "envelope", "spectral"]] = Field(
        default_factory=list, description="the analyses that ran"
    )
    statistics: list[HistoryStatisticName] = Field(
        default_factory=list, description="the history statistics that were bounded"
    )
    monte_carlo_samples: int = Field(0, description="Monte Carlo cross-check samples per level")
    limits: list[LimitResult] = Field(default_factory=list)
    warnings: list[str] = Field(default_factory=list)
    design: DesignResult | None = Field(
        default=None,
        description="robust design (a spec with a design section): best, objectives, "
        "constraints, feasible, evaluated, pareto; the rest of the result is the full analysis "
        "of the best design",
    )
    realizations: RealizationsResult | None = Field(
        default=None,
        description="with road.realizations > 1: per target and α the focal intervals of every "
        "road realization, their mean's and quantile's bounds",
    )

    @model_serializer(mode="wrap")
    def _omit_empty(self, handler: SerializerFunctionWrapHandler) -> dict[str, Any]:
        """``limits`` (when the spec has none), ``design`` (a normal result) and
        ``realizations`` (one road) are left out, so results without them dump as before."""
        data = omit_empty_sections(handler(self))
        if data.get("realizations", 0) is None:
            del data["realizations"]
        return data
