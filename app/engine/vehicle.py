"""The vehicle problem: parameter batches (by dotted path) → quarter-car simulations on a road.

:class:`QuarterCarProblem` binds a quarter-car, a road and a time grid. Its parameters are named by
the dotted paths of the spec (``model.m1``, ``model.k2``, ``road.G0``, ``road.velocity``); a batch
gives some of them as arrays of shape ``(B,)`` and the rest take their base values. Road shapes are
cached: for an ISO 8608 road the height is ``sqrt(G0·n0^w)`` times a unit shape that depends only on
``(w, velocity)`` and the crisp synthesis settings, so the usual fuzzy ``G0`` (and ``n0``) costs
nothing extra.

An uncertain ``road.w`` or ``road.velocity`` changes the shape per variant. When the road is given
their supports (:attr:`Iso8608Road.w_range`, :attr:`Iso8608Road.velocity_range`), the problem
gets one :class:`~app.engine.road_table.Iso8608Table` over that box on first use (built once per
process, :func:`~app.engine.road_table.shared_table`) and resamples every variant's row from it
(``O(N·d)`` per row instead of an ``O(H·N)`` synthesis), within the table's stated error bound of
the exact synthesis. Without ranges (crisp shape) nothing changes:
the exact synthesis, bit for bit. :meth:`QuarterCarProblem.road_height` always synthesizes exactly
(it is the reference the results are certified against).
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from app.engine.nonlinear import NonlinearSetup, simulate_nonlinear
from app.engine.profiles import SampledTrack
from app.engine.quarter_car import DERIVED_OUTPUT_UNITS, DERIVED_OUTPUTS, QuarterCarParams
from app.engine.road import unit_iso8608_height
from app.engine.road_table import (
    DEFAULT_TOLERANCE,
    Iso8608Table,
    plan_iso8608_table,
    shared_table,
)
from app.engine.simulate import OUTPUT_UNITS as KERNEL_OUTPUT_UNITS
from app.engine.simulate import OUTPUTS as KERNEL_OUTPUTS
from app.engine.simulate import SimulationResult, merge_results, simulate

__all__ = [
    "MODEL_PARAMETERS",
    "OUTPUTS",
    "OUTPUT_UNITS",
    "Iso8608Road",
    "ProfileRoad",
    "QuarterCarProblem",
    "quarter_car_params",
]

MODEL_PARAMETERS = ("model.m1", "model.m2", "model.k1", "model.c1", "model.k2", "model.g")
"""Dotted paths of the quarter-car parameters, in the order of the engine's arrays (their units
and labels: ``app.contract.catalog``)."""

OUTPUTS: tuple[str, ...] = (*KERNEL_OUTPUTS, *DERIVED_OUTPUTS)
"""Every output a :class:`QuarterCarProblem` simulates: the kernel's, then ``contact_force``
``= (m1 + m2)·g + tire_force`` [N] (compressive positive; below zero the tire has left the road,
where the linear model no longer holds). Its maximum, minimum, their times and its per-time-step
envelope are exact; its ``rms`` is that of its *dynamic part* about the static load, i.e. the
tire force's RMS (the same convention as the spectral statistics, which describe the fluctuation
about the static mean)."""

OUTPUT_UNITS: dict[str, str] = {**KERNEL_OUTPUT_UNITS, **DERIVED_OUTPUT_UNITS}
"""SI unit of every output of :data:`OUTPUTS`."""

_CACHE_BYTES = 256 * 2**20
#: Largest per-call array of resampled road rows; bigger batches are simulated in chunks.
_TABLE_ROWS_BYTES = 32 * 2**20


def quarter_car_params(values: Mapping[str, ArrayLike]) -> QuarterCarParams:
    """The quarter-car variants of a batch of parameter values keyed by their dotted paths
    (``model.m1``, ``model.m2`` [kg], ``model.k1`` [N/m], ``model.c1`` [N s/m], ``model.k2``
    [N/m]; scalars or ``(B,)``, as :meth:`QuarterCarProblem.values` gives them). Without
    ``model.c1`` (a nonlinear damper replaces it) ``c1`` is 1: a placeholder the nonlinear
    simulator does not read."""
    return QuarterCarParams.from_values(
        **{name.removeprefix("model."): values.get(name, 1.0) for name in MODEL_PARAMETERS[:5]}
    )


@dataclass(frozen=True)
class Iso8608Road:
    """Crisp synthesis settings of an ISO 8608 road (the physical parameters come per variant).

    Per-variant parameters: ``road.G0`` [m³/cycle], ``road.n0`` [cycle/m], ``road.w`` [-],
    ``road.velocity`` [m/s].

    ``w_range`` and ``velocity_range`` are the supports of an uncertain ``road.w`` /
    ``road.velocity`` (``None``: crisp). If either is a proper interval, variants whose ``(w, v)``
    lie in the box get their road from one :class:`~app.engine.road_table.Iso8608Table` with the a
    priori error bound ``table_tolerance`` (relative to the road RMS); others are synthesized
    exactly.
    """

    band: tuple[float, float]
    harmonics: int
    seed: int
    duration: float
    w_range: tuple[float, float] | None = None
    velocity_range: tuple[float, float] | None = None
    table_tolerance: float = DEFAULT_TOLERANCE

    parameters = ("road.G0", "road.n0", "road.w", "road.velocity")
    shape_parameters = ("road.w", "road.velocity")

    def unit_height(self, shape: tuple[float, ...], dt: float) -> NDArray[np.float64]:
        w, velocity = shape
        return unit_iso8608_height(
            w, self.band, self.harmonics, self.seed, velocity, dt, self.duration
        )

    def scale(self, values: Mapping[str, NDArray[np.float64]]) -> NDArray[np.float64]:
        return np.sqrt(values["road.G0"] * values["road.n0"] ** values["road.w"])

    @property
    def uses_table(self) -> bool:
        """Whether an uncertain shape (a proper ``w_range`` or ``velocity_range``) is declared."""
        return any(r is not None and r[0] < r[1] for r in (self.w_range, self.velocity_range))

    def table(self, base_w: float, base_v: float, dt: float) -> Iso8608Table:
        """The resampling table over the declared box (a crisp side at its base value), shared
        by every problem of the process with the same box and settings
        (:func:`~app.engine.road_table.shared_table`)."""
        plan = plan_iso8608_table(
            self.w_range or (base_w, base_w),
            self.velocity_range or (base_v, base_v),
            self.band,
            self.harmonics,
            dt,
            self.duration,
            self.table_tolerance,
        )
        return shared_table(plan, self.seed)


@dataclass(frozen=True)
class ProfileRoad:
    """A measured profile (or an OpenCRG track: any :class:`~app.engine.profiles.SampledTrack`);
    per-variant parameters ``road.velocity`` [m/s], ``road.scale`` [-]."""

    profile: SampledTrack
    duration: float

    parameters = ("road.velocity", "road.scale")
    shape_parameters = ("road.velocity",)

    def unit_height(self, shape: tuple[float, ...], dt: float) -> NDArray[np.float64]:
        (velocity,) = shape
        return self.profile.sample(velocity, dt, self.duration)

    def scale(self, values: Mapping[str, NDArray[np.float64]]) -> NDArray[np.float64]:
        return values["road.scale"]


Road = Iso8608Road | ProfileRoad


class QuarterCarProblem:
    """Batched quarter-car simulations with parameters named by dotted path.

    Parameters
    ----------
    base : mapping of every parameter path to its value (the crisp value, or any value in the
        range for an uncertain one); batches override some of them.
    road : the road's crisp settings.
    dt : time step [s]; the grid is ``t_k = k·dt`` for ``k = 0 .. N-1``, ``N = round(T/dt) + 1``.
    outputs : output names, a subset of :data:`app.engine.simulate.OUTPUTS`.
    nonlinear : the nonlinear elements (:class:`~app.engine.nonlinear.NonlinearSetup`; their
        parameters join the problem's, and ``model.c1`` leaves it when a nonlinear damper
        replaces it); None: the linear quarter car and its exact kernel. With elements every
        batch runs :func:`~app.engine.nonlinear.simulate_nonlinear`, whose result carries the
        ``fractions`` (airborne, on a stop).
    """

    def __init__(
        self,
        base: Mapping[str, float],
        road: Road,
        dt: float,
        outputs: Sequence[str] = OUTPUTS,
        nonlinear: NonlinearSetup | None = None,
    ) -> None:
        self.nonlinear = nonlinear
        self._model_parameters: tuple[str, ...] = MODEL_PARAMETERS
        if nonlinear is not None:
            keep = [p for p in MODEL_PARAMETERS if nonlinear.uses_c1 or p != "model.c1"]
            self._model_parameters = (*keep, *nonlinear.parameters)
        missing = [p for p in (*self._model_parameters, *road.parameters) if p not in base]
        if missing:
            raise ValueError(f"base values missing for {missing}")
        unknown = [o for o in outputs if o not in OUTPUTS]
        if unknown:
            raise ValueError(f"unknown outputs {unknown}; choose from {list(OUTPUTS)}")
        self.base = {k: float(v) for k, v in base.items()}
        self.road = road
        self.dt = float(dt)
        self.outputs = tuple(outputs)
        self.n_steps = round(road.duration / self.dt) + 1
        self._cache: OrderedDict[tuple[float, ...], NDArray[np.float64]] = OrderedDict()
        self._cache_rows = max(4, _CACHE_BYTES // (8 * self.n_steps))
        self._table: Iso8608Table | None = None
        self._use_table = isinstance(road, Iso8608Road) and road.uses_table

    @property
    def road_table(self) -> Iso8608Table | None:
        """The resampling table of an uncertain road shape (built on first use), else ``None``."""
        if not self._use_table:
            return None
        if self._table is None:
            assert isinstance(self.road, Iso8608Road)
            self._table = self.road.table(self.base["road.w"], self.base["road.velocity"], self.dt)
        return self._table

    @property
    def parameter_names(self) -> tuple[str, ...]:
        """Every parameter path the problem accepts."""
        return (*self._model_parameters, *self.road.parameters)

    @property
    def time(self) -> NDArray[np.float64]:
        """The time grid ``(N,)`` [s]."""
        return np.arange(self.n_steps, dtype=np.float64) * self.dt

    def values(self, batch: Mapping[str, ArrayLike]) -> dict[str, NDArray[np.float64]]:
        """Every parameter as a ``(B,)`` array: the batch's, else the base value broadcast."""
        unknown = [k for k in batch if k not in self.base]
        if unknown:
            raise ValueError(f"unknown parameters {unknown}; known: {sorted(self.base)}")
        arrays = {k: np.atleast_1d(np.asarray(v, dtype=np.float64)) for k, v in batch.items()}
        sizes = {a.shape[0] for a in arrays.values()} or {1}
        if len(sizes) > 1:
            raise ValueError(f"batch arrays differ in length: {sorted(sizes)}")
        (size,) = sizes
        out = {}
        for name, v in self.base.items():
            arr = arrays.get(name)
            out[name] = np.full(size, v) if arr is None else np.ascontiguousarray(arr.ravel())
        return out

    def road_rows(
        self,
        values: Mapping[str, NDArray[np.float64]],
        *,
        exact: bool = False,
        threads: int | None = None,
    ) -> tuple[NDArray[np.float64], NDArray[np.intp], NDArray[np.float64]]:
        """Road rows ``(R, N)`` [m], each variant's row index ``(B,)`` and scale ``(B,)``.

        With a resampling table (uncertain shape) and ``exact=False``, the rows of shapes inside
        the table's box are resampled from it (on ``threads`` numba threads, default numba's
        count); every other row is synthesized exactly.
        """
        shapes = np.stack([values[p] for p in self.road.shape_parameters], axis=1)
        uniq, index = np.unique(shapes, axis=0, return_inverse=True)
        rows = np.empty((uniq.shape[0], self.n_steps))
        table = None if exact else self.road_table
        inside = np.zeros(uniq.shape[0], dtype=bool)
        if table is not None:
            inside = table.covers(uniq[:, 0], uniq[:, 1])
            if inside.all():
                table.rows(uniq[:, 0], uniq[:, 1], out=rows, threads=threads)
            elif inside.any():
                rows[inside] = table.rows(uniq[inside, 0], uniq[inside, 1], threads=threads)
        for r in np.flatnonzero(~inside):
            rows[r] = self._unit(tuple(uniq[r].tolist()))
        return rows, index.reshape(-1).astype(np.intp), self.road.scale(values)

    def _unit(self, key: tuple[float, ...]) -> NDArray[np.float64]:
        row = self._cache.get(key)
        if row is None:
            row = self.road.unit_height(key, self.dt)
            self._cache[key] = row
            while len(self._cache) > self._cache_rows:
                self._cache.popitem(last=False)
        else:
            self._cache.move_to_end(key)
        return row

    def road_height(self, values: Mapping[str, float] | None = None) -> NDArray[np.float64]:
        """The road height ``(N,)`` [m] for one parameter set (default: the base values)."""
        vals = self.values({k: [v] for k, v in (values or {}).items()})
        rows, index, scale = self.road_rows(vals, exact=True)
        return np.asarray(rows[index[0]] * scale[0])

    def static_wheel_load(
        self, values: Mapping[str, ArrayLike] | None = None
    ) -> NDArray[np.float64]:
        """Static wheel load ``(m1 + m2)·g`` [N], shape ``(B,)``."""
        v = self.values(values or {})
        return np.asarray((v["model.m1"] + v["model.m2"]) * v["model.g"])

    def simulate(
        self,
        batch: Mapping[str, ArrayLike],
        *,
        envelope: bool = False,
        histories: bool = False,
        weighted_rms: bool = False,
        threads: int | None = None,
        element_forces: bool = False,
    ) -> SimulationResult:
        """Simulate a batch: reductions of every output (:func:`~app.engine.simulate.simulate`).

        ``element_forces=True`` adds the histories of the damper's and the stops' forces
        (:data:`app.engine.nonlinear.ELEMENT_FORCES`, by the nonlinear simulator, whose steps
        are the exact linear ones for a linear car) to the histories.

        ``weighted_rms=True`` adds the ISO 2631-1 W_k-weighted RMS acceleration
        (``result.weighted_rms["acceleration"]``): exact for the linear car, from the simulated
        acceleration samples with nonlinear elements (``O(dt²)``, see
        :mod:`app.engine.nonlinear._weighted`). With a resampling table the batch is
        simulated in chunks whose road rows stay below 32 MB, merged with
        :func:`~app.engine.simulate.merge_results` (bitwise the same as one call on the whole
        batch).
        """
        values = self.values(batch)
        size = next(iter(values.values())).shape[0]
        chunk = max(1, _TABLE_ROWS_BYTES // (8 * self.n_steps))
        if self._use_table and size > chunk:
            parts = [
                self._simulate_values(
                    {k: v[i : i + chunk] for k, v in values.items()},
                    envelope=envelope,
                    histories=histories,
                    weighted_rms=weighted_rms,
                    threads=threads,
                    element_forces=element_forces,
                )
                for i in range(0, size, chunk)
            ]
            return merge_results(parts)
        return self._simulate_values(
            values,
            envelope=envelope,
            histories=histories,
            weighted_rms=weighted_rms,
            threads=threads,
            element_forces=element_forces,
        )

    def _simulate_values(
        self,
        values: Mapping[str, NDArray[np.float64]],
        *,
        envelope: bool,
        histories: bool,
        weighted_rms: bool,
        threads: int | None,
        element_forces: bool = False,
    ) -> SimulationResult:
        params = quarter_car_params(values)
        rows, index, scale = self.road_rows(values, threads=threads)
        derived = [o for o in self.outputs if o in DERIVED_OUTPUTS]
        kernel = [o for o in self.outputs if o not in DERIVED_OUTPUTS]
        if derived and "tire_force" not in kernel:
            kernel.append("tire_force")
        static = (values["model.m1"] + values["model.m2"]) * values["model.g"]
        # The contact force's envelope across the batch is the tire force's shifted by the
        # static load only when that load is the same for every variant; else from histories.
        varying = bool(derived) and envelope and bool(np.any(static != static[0]))
        setup = self.nonlinear or (NonlinearSetup() if element_forces else None)
        if setup is not None:
            # with elements the weighted RMS filters the simulated acceleration samples
            # (app.engine.nonlinear._weighted, O(dt²)); without any (a linear car simulated for
            # its lift-off count) it is the linear kernel's exact one, as without the count
            exact_wk = weighted_rms and not setup.names
            res = simulate_nonlinear(
                params,
                rows,
                self.dt,
                setup.elements(values),
                g=values["model.g"],
                road_index=index,
                road_scale=scale,
                outputs=self.outputs,
                histories=histories,
                envelope=envelope,
                threads=threads,
                element_forces=element_forces,
                weighted_rms=weighted_rms and not exact_wk,
            )
            if exact_wk:
                lin = simulate(
                    params,
                    rows,
                    self.dt,
                    road_index=index,
                    road_scale=scale,
                    outputs=["acceleration"],
                    weighted_rms=True,
                    threads=threads,
                )
                res = replace(res, weighted_rms=lin.weighted_rms)
            return res
        res = simulate(
            params,
            rows,
            self.dt,
            road_index=index,
            road_scale=scale,
            outputs=kernel,
            histories=histories or varying,
            envelope=envelope,
            weighted_rms=weighted_rms,
            threads=threads,
        )
        if not derived and tuple(kernel) == self.outputs:
            return res
        return _with_contact_force(res, self.outputs, static, varying, histories)


def _with_contact_force(
    res: SimulationResult,
    outputs: Sequence[str],
    static: NDArray[np.float64],
    from_histories: bool,
    keep_histories: bool,
) -> SimulationResult:
    """``res`` with ``contact_force = static + tire_force`` added, restricted to ``outputs``."""

    def pick(d: Mapping[str, NDArray[np.generic]] | None) -> dict[str, NDArray[np.generic]] | None:
        return None if d is None else {o: d[o] for o in outputs if o in d}

    mx, mn, rms = dict(res.maximum), dict(res.minimum), dict(res.rms)
    amx, amn = dict(res.argmax_time), dict(res.argmin_time)
    mx["contact_force"] = static + res.maximum["tire_force"]
    mn["contact_force"] = static + res.minimum["tire_force"]
    rms["contact_force"] = res.rms["tire_force"].copy()
    amx["contact_force"] = res.argmax_time["tire_force"]
    amn["contact_force"] = res.argmin_time["tire_force"]
    hist = dict(res.histories) if res.histories is not None else None
    if hist is not None:
        hist["contact_force"] = static[:, None] + hist["tire_force"]
    env = [
        dict(e) if e is not None else None
        for e in (res.envelope_max, res.envelope_min, res.envelope_argmax, res.envelope_argmin)
    ]
    if env[0] is not None:
        if from_histories:
            assert hist is not None
            h = hist["contact_force"]
            env[2]["contact_force"] = np.argmax(h, axis=0).astype(np.intp)  # type: ignore[index]
            env[3]["contact_force"] = np.argmin(h, axis=0).astype(np.intp)  # type: ignore[index]
            env[0]["contact_force"] = np.max(h, axis=0)
            env[1]["contact_force"] = np.min(h, axis=0)  # type: ignore[index]
        else:
            w = float(static[0])
            env[0]["contact_force"] = w + res.envelope_max["tire_force"]  # type: ignore[index]
            env[1]["contact_force"] = w + res.envelope_min["tire_force"]  # type: ignore[index]
            env[2]["contact_force"] = res.envelope_argmax["tire_force"]  # type: ignore[index]
            env[3]["contact_force"] = res.envelope_argmin["tire_force"]  # type: ignore[index]
    return replace(
        res,
        outputs=tuple(outputs),
        maximum=pick(mx),  # type: ignore[arg-type]
        minimum=pick(mn),  # type: ignore[arg-type]
        rms=pick(rms),  # type: ignore[arg-type]
        argmax_time=pick(amx),  # type: ignore[arg-type]
        argmin_time=pick(amn),  # type: ignore[arg-type]
        histories=pick(hist) if keep_histories else None,  # type: ignore[arg-type]
        envelope_max=pick(env[0]),  # type: ignore[arg-type]
        envelope_min=pick(env[1]),  # type: ignore[arg-type]
        envelope_argmax=pick(env[2]),  # type: ignore[arg-type]
        envelope_argmin=pick(env[3]),  # type: ignore[arg-type]
    )
