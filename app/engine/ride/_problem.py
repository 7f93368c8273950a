"""The ride problem: parameter batches (by dotted path) → half or full car simulations on a road.

:class:`RideProblem` has the protocol of :class:`app.engine.vehicle.QuarterCarProblem` (``base``,
``road``, ``dt``, ``outputs``, ``n_steps``, ``parameter_names``, ``time``, ``values``,
``road_height``, ``static_wheel_load``, ``simulate``), so that the analysis layer can hold either;
``road_height`` and ``static_wheel_load`` are per corner here (dicts keyed by corner).

A batch: the model is assembled for every variant (:meth:`RideModelType.build`), put in first-order
form with the problem's outputs, discretized exactly (one matrix exponential per distinct variant)
and run by the lane kernel (:mod:`app.engine.ride._kernel`) on the rows its wheels meet
(:mod:`app.engine.ride._roads`). The kernel's structure comes from a *generic* variant of the model
type (every coupling the type can have), so one compiled kernel serves every value of the
parameters.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from app.engine.iso2631 import vibration_total
from app.engine.ride._codegen import KernelSpec
from app.engine.ride._coherence import Coherence, default_coherence
from app.engine.ride._models import RideModelType
from app.engine.ride._nonlinear import (
    AXLES,
    RideNonlinearSetup,
    ride_activity_gaps,
    ride_element_force_names,
    simulate_ride_nonlinear,
)
from app.engine.ride._roads import RideIso8608Road, RideProfileRoad, TrackSynthesis
from app.engine.ride._simulate import simulate_ride
from app.engine.ride._statespace import fused_kernel_spec, fused_system, kernel_spec, state_space
from app.engine.road import road_time_grid
from app.engine.simulate import SimulationResult, check_threads, merge_results

__all__ = ["RideProblem", "RideRoad", "ride_vibration_total"]

FloatArray = NDArray[np.float64]
RideRoad = RideIso8608Road | RideProfileRoad

#: Largest road-row table of one kernel call; bigger batches (resampled rows) run in chunks.
_ROWS_BYTES = 32 * 2**20


def ride_vibration_total(
    model: RideModelType, weighted: Mapping[str, NDArray[np.float64]]
) -> FloatArray:
    """The point vibration total value ``a_v`` [m/s²] of a simulation's (or the spectral
    statistics') weighted RMS values, keyed by output: at the seat (``seat_acceleration``) or,
    without a seat, the CG (``acceleration``), with the body's pitch and roll
    (:func:`app.engine.iso2631.vibration_total`)."""
    return vibration_total(
        weighted[model.vibration_point],
        weighted.get("pitch_acceleration"),
        weighted.get("roll_acceleration") if model.name == "full_car" else None,
    )


def _generic_values(model: RideModelType, base: Mapping[str, float]) -> dict[str, FloatArray]:
    """A variant of ``model`` with every coupling present (no zero rates or centred seat): the
    base values nudged apart, zeros made non-zero; its non-zero pattern is the type's."""
    out: dict[str, FloatArray] = {}
    for i, p in enumerate(model.parameters):
        v = float(base[p.path])
        bump = 1.0 + 0.0137 * (i + 1)
        if p.domain == "finite":
            out[p.path] = np.array([v + 0.1 * (i + 1)])
        elif v == 0.0:
            out[p.path] = np.array([1000.0 * bump])
        else:
            out[p.path] = np.array([v * bump])
    return out


class RideProblem:
    """Batched half-car or full-car simulations with parameters named by dotted path.

    Parameters
    ----------
    model : RideModelType
        The model (``half_car(seat=...)`` or ``full_car(seat=...)``).
    base : mapping of every parameter path to its value
        ``model.parameter_names`` and the road's parameters; batches override some of them.
    road : RideIso8608Road or RideProfileRoad
        The road's crisp settings.
    dt : float
        Time step [s]; the grid is ``t_k = k·dt``, ``k = 0 .. N−1``, ``N = round(T/dt) + 1``.
    outputs : sequence of str, optional
        Outputs to simulate (default every output of the model).
    nonlinear : RideNonlinearSetup, optional
        The axles' nonlinear elements (:mod:`app.engine.ride._nonlinear`): their parameters
        join the problem's (``model.front.damper.compression``, ...), the ``c1`` a damper
        replaces leaves it, and every batch runs
        :func:`~app.engine.ride._nonlinear.simulate_ride_nonlinear` (its result carries the
        per-corner ``fractions``: airborne, on a stop). None: the linear model and its exact
        kernel.

    Notes
    -----
    Uncertain speed or wheelbase (``road.velocity``, ``model.a``, ``model.b``) move the wheels along
    the road, so each variant's rows differ. Declare their supports on the road
    (``velocity_range``, ``wheelbase_range`` = the support of ``a + b``): every row is then
    resampled from one dense synthesis per track (built once per problem, about 0.4 s for 2000
    harmonics over 300 m; then about 0.16 ms per row, four rows per full-car variant, within the
    road's ``tolerance``, 1e-9 of the RMS). Without a declared range each distinct row is
    synthesized exactly and cached (about 20 ms per left row and 40 ms per right row for 2000
    harmonics and 10⁴ samples): right for a crisp geometry and speed (four rows in all), a
    hundred times a simulation for a search over them. An uncertain ``road.w`` or (with Ammon's
    coherence) ``model.track`` changes the harmonics themselves: each distinct value costs a
    synthesis (exact per row, or a dense track when resampling). A crisp road shape with an
    uncertain ``road.G0``/``road.n0`` (a scale) costs nothing: the rows are shared.
    """

    def __init__(
        self,
        model: RideModelType,
        base: Mapping[str, float],
        road: RideRoad,
        dt: float,
        outputs: Sequence[str] | None = None,
        nonlinear: RideNonlinearSetup | None = None,
    ) -> None:
        self.nonlinear = nonlinear
        replaced = () if nonlinear is None else nonlinear.replaced
        extra = () if nonlinear is None else nonlinear.parameters
        own = tuple(p for p in model.parameter_names if p not in replaced)
        self._model_parameters: tuple[str, ...] = (*own, *extra)
        names = (*self._model_parameters, *road.parameters)
        missing = [p for p in names if p not in base]
        if missing:
            raise ValueError(f"base values missing for {missing}")
        outs = model.output_names if outputs is None else tuple(outputs)
        unknown = [o for o in outs if o not in model.output_names]
        if unknown:
            raise ValueError(
                f"unknown outputs {unknown} for {model.name}; "
                f"choose from {list(model.output_names)}"
            )
        if not outs or len(set(outs)) != len(outs):
            raise ValueError(f"outputs must be distinct and at least one, got {list(outs)}")
        self.model = model
        self.base = {k: float(v) for k, v in base.items() if k not in replaced}
        # a damper replacing an axle's c1: the linear model is assembled without that damping
        # (the element's force law acts instead); the placeholder is no parameter of the problem
        self._placeholders = dict.fromkeys(replaced, 0.0)
        model.check({**self.base, **self._placeholders})
        self.dt = float(dt)
        if not (np.isfinite(self.dt) and self.dt > 0.0):
            raise ValueError(f"simulation.dt must be > 0 s, got {dt!r}")
        self.outputs = outs
        self.n_steps = int(road_time_grid(self.dt, road.duration).shape[0])
        self.coherence: Coherence | None = None
        self._synthesis: TrackSynthesis | None = None
        if isinstance(road, RideIso8608Road):
            self.coherence = road.coherence or default_coherence(
                self.base["road.G0"], self.base["road.n0"], self.base["road.w"]
            )
            if road.resamples:
                wb = self.base["model.a"] + self.base["model.b"]
                v = self.base["road.velocity"]
                road = replace(
                    road,
                    velocity_range=road.velocity_range or (v, v),
                    wheelbase_range=road.wheelbase_range or (wb, wb),
                )
            self._synthesis = TrackSynthesis(road, self.coherence, self.dt)
        self.road: RideRoad = road
        generic = self.model.build(_generic_values(model, {**self.base, **self._placeholders}))
        self._spec: KernelSpec = kernel_spec(state_space(generic, self.outputs))
        self._weighted = list(model.weighted_outputs.items())
        self._wspec: KernelSpec = fused_kernel_spec(
            fused_system(generic, self.outputs, self._weighted, self.dt)
        )
        self._profile_rows: dict[tuple[str, float, float], FloatArray] = {}

    # ------------------------------------------------------------------ protocol
    @property
    def parameter_names(self) -> tuple[str, ...]:
        """Every parameter path the problem accepts (with elements: theirs, without the
        ``c1`` a damper replaces)."""
        return (*self._model_parameters, *self.road.parameters)

    @property
    def corners(self) -> tuple[str, ...]:
        return self.model.corners

    @property
    def time(self) -> FloatArray:
        """The time grid ``(N,)`` [s]."""
        return np.arange(self.n_steps, dtype=np.float64) * self.dt

    def values(self, batch: Mapping[str, ArrayLike]) -> dict[str, FloatArray]:
        """Every parameter as a ``(B,)`` array: the batch's, else the base value broadcast
        (with elements, also a replaced ``c1`` as 0: the model is assembled without it)."""
        unknown = [k for k in batch if k not in self.base]
        if unknown:
            raise ValueError(f"unknown parameters {unknown}; known: {sorted(self.base)}")
        arrays = {k: np.atleast_1d(np.asarray(v, dtype=np.float64)) for k, v in batch.items()}
        sizes = {a.shape[0] for a in arrays.values()} or {1}
        if len(sizes) > 1:
            raise ValueError(f"batch arrays differ in length: {sorted(sizes)}")
        (size,) = sizes
        out = {
            name: np.full(size, v)
            if name not in arrays
            else np.ascontiguousarray(arrays[name].ravel())
            for name, v in self.base.items()
        }
        return out | {name: np.full(size, v) for name, v in self._placeholders.items()}

    def road_rows(
        self, values: Mapping[str, FloatArray], *, exact: bool = False
    ) -> tuple[FloatArray, NDArray[np.intp], FloatArray]:
        """The unit road rows ``(R, N)``, each variant's row per wheel ``(B, n_corners)`` and its
        scale ``(B,)`` (the heights wheel ``m`` of variant ``b`` meets are
        ``scale[b]·rows[index[b, m]]`` [m]). ``exact``: synthesize even where the road resamples."""
        uniq, index = self._row_keys(values)
        rows = np.empty((uniq.shape[0], self.n_steps))
        for r, (tid, w, vr, off, wid) in enumerate(uniq):
            track = "right" if tid == 1.0 else "left"
            rows[r] = self._row(track, float(w), float(vr), float(off), float(wid), exact)
        return rows, index, np.asarray(self.road.scale(dict(values)), dtype=np.float64)

    def _row_keys(self, values: Mapping[str, FloatArray]) -> tuple[FloatArray, NDArray[np.intp]]:
        """The distinct row keys ``(R, 5)`` = (right track, w, speed, offset, width) and each
        variant's row per wheel ``(B, n_corners)``."""
        offsets = self.model.input_offsets(values)
        B = offsets.shape[0]
        v = np.asarray(values["road.velocity"], dtype=np.float64)
        width = (
            np.asarray(values["model.track"], dtype=np.float64)
            if self.model.name == "full_car"
            else np.zeros(B)
        )
        tracks = self.model.tracks
        nu = len(tracks)
        # one key per (variant, wheel): track, w, speed, offset, and the width where the right
        # track's harmonics depend on it; the distinct keys are the rows
        table = np.zeros((B, nu, 5))
        for m, track in enumerate(tracks):
            table[:, m, 0] = 1.0 if track == "right" else 0.0
            table[:, m, 2] = v
            table[:, m, 3] = offsets[:, m]
            if isinstance(self.road, RideIso8608Road):
                assert self._synthesis is not None
                table[:, m, 1] = values["road.w"]
                if len(self._synthesis.key(track, 0.0, 1.0)) == 3:
                    table[:, m, 4] = width
        uniq, inverse = np.unique(table.reshape(B * nu, 5), axis=0, return_inverse=True)
        return uniq, inverse.reshape(B, nu).astype(np.intp)

    def _row(
        self, track: str, w: float, v: float, offset: float, width: float, exact: bool
    ) -> FloatArray:
        if isinstance(self.road, RideIso8608Road):
            assert self._synthesis is not None
            return self._synthesis.row(track, w, v, offset, width, exact=exact)
        key = (track, v, offset)
        row = self._profile_rows.get(key)
        if row is None:
            row = self.road.sample(track, v, offset, self.dt)
            if len(self._profile_rows) > 64:
                self._profile_rows.clear()
            self._profile_rows[key] = row
        return row

    def road_height(self, values: Mapping[str, float] | None = None) -> dict[str, FloatArray]:
        """The road height ``(N,)`` [m] each wheel meets, keyed by corner, for one parameter set
        (default: the base values); always synthesized exactly."""
        vals = self.values({k: [v] for k, v in (values or {}).items()})
        rows, index, scale = self.road_rows(vals, exact=True)
        return {c: np.asarray(rows[index[0, m]] * scale[0]) for m, c in enumerate(self.corners)}

    def static_wheel_load(
        self, values: Mapping[str, ArrayLike] | None = None
    ) -> dict[str, FloatArray]:
        """Static corner loads ``(B,)`` [N] keyed by corner
        (:meth:`RideModelType.static_corner_loads`)."""
        return self.model.static_corner_loads(self.values(values or {}))

    def activity_gaps(
        self, batch: Mapping[str, ArrayLike], histories: Mapping[str, ArrayLike]
    ) -> dict[str, FloatArray]:
        """The switching functions ``(B, N)`` of every corner's element states
        (:func:`~app.engine.ride._nonlinear.ride_activity_gaps`, keyed as the simulation's
        ``fractions``) of the batch's cars, from their ``histories`` (those of
        :meth:`simulate` with ``histories=True`` and every corner's ``working_space`` and
        ``road_holding`` among :attr:`outputs`); needs the problem's nonlinear setup."""
        if self.nonlinear is None:
            raise ValueError("the activity of the elements needs a nonlinear setup")
        values = self.values(batch)
        undamped = {**values, **{f"model.{a}.c1": 0.0 * values[f"model.{a}.c1"] for a in AXLES}}
        return ride_activity_gaps(
            self.model.build(undamped),
            self.nonlinear.elements(values),
            histories,
            values["model.g"],
        )

    def vibration_total(self, result: SimulationResult) -> FloatArray:
        """``a_v`` [m/s²] ``(B,)`` of a result simulated with ``weighted_rms=True``."""
        if result.weighted_rms is None:
            raise ValueError("simulate with weighted_rms=True for the vibration total value")
        return ride_vibration_total(self.model, result.weighted_rms)

    # ------------------------------------------------------------------ simulation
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
        """Simulate a batch: reductions of every output, as :func:`app.engine.simulate.simulate`.

        Returns a :class:`~app.engine.simulate.SimulationResult` over :attr:`outputs`:
        ``maximum``, ``minimum`` and their first sample indices, ``rms`` over all ``N`` samples
        (a contact force's about its static load: its dynamic part's), optionally the histories
        and the per-step envelopes across the batch (lowest index attaining each extreme), and
        with ``weighted_rms=True`` the ISO 2631-1 weighted RMS of every acceleration of the model
        (W_k vertical, W_e pitch and roll; filters at rest at ``t = 0``) keyed by output name,
        whether or not it is among :attr:`outputs` (:meth:`vibration_total` combines them).
        ``threads``: parts run at once (``1 .. NUMBA_NUM_THREADS``, default numba's count); the
        results do not depend on it (bitwise). A batch whose distinct road rows would exceed 32 MB
        (an uncertain speed or wheelbase) runs in chunks merged by
        :func:`~app.engine.simulate.merge_results` (bitwise the same).

        ``element_forces=True`` adds to the histories every corner's damper, bump-stop and
        rebound-stop force ``(B, N)`` [N] (:attr:`element_force_names`; the force laws at the
        kernel's working space and suspension rate, see
        :func:`~app.engine.ride._nonlinear.simulate_ride_nonlinear`), by the nonlinear
        simulator also without a nonlinear setup (the linear car: its ``model.<axle>.c1``
        dampers, no stops; its steps the exact linear ones).
        """
        values = self.values(batch)
        size = next(iter(values.values())).shape[0]
        n_threads = check_threads(threads)
        per_variant = 8 * self.n_steps * len(self.corners)
        chunk = max(1, _ROWS_BYTES // per_variant)
        if size > chunk and 8 * self.n_steps * len(self._row_keys(values)[0]) > _ROWS_BYTES:
            parts = [
                self._simulate_values(
                    {k: v[i : i + chunk] for k, v in values.items()},
                    envelope,
                    histories,
                    weighted_rms,
                    n_threads,
                    element_forces,
                )
                for i in range(0, size, chunk)
            ]
            return merge_results(parts)
        return self._simulate_values(
            values, envelope, histories, weighted_rms, n_threads, element_forces
        )

    @property
    def element_force_names(self) -> tuple[str, ...]:
        """The histories ``simulate(..., element_forces=True)`` adds: per corner
        ``<corner>_damper_force``, ``<corner>_bump_stop_force``, ``<corner>_rebound_stop_force``
        [N] (:func:`~app.engine.ride._nonlinear.ride_element_force_names`)."""
        return ride_element_force_names(self.corners)

    def _simulate_values(
        self,
        values: Mapping[str, FloatArray],
        envelope: bool,
        histories: bool,
        weighted_rms: bool,
        threads: int,
        element_forces: bool = False,
    ) -> SimulationResult:
        rows, index, scale = self.road_rows(values)
        setup = self.nonlinear or (RideNonlinearSetup() if element_forces else None)
        if setup is not None:
            if weighted_rms and setup.names:
                raise ValueError(
                    "the weighted RMS accelerations are not available with nonlinear elements"
                )
            undamped = {**values, **{f"model.{a}.c1": 0.0 * values[f"model.{a}.c1"] for a in AXLES}}
            res = simulate_ride_nonlinear(
                self.model.build(undamped),
                setup.elements(values),
                self.outputs,
                rows,
                self.dt,
                c1={a: values[f"model.{a}.c1"] for a in AXLES if setup.of(a).uses_c1},
                g=values["model.g"],
                road_index=index,
                road_scale=scale,
                envelope=envelope and not weighted_rms,
                histories=histories and not weighted_rms,
                threads=threads,
                element_forces=element_forces,
            )
            if not weighted_rms:
                return replace(res, output_units=self.model.output_units)
            # a linear car asked for its lift-off shares and its weighted RMS: the shares (and
            # the element forces) from the nonlinear simulator (exact linear steps throughout),
            # the rest from the linear kernel's fused pass
            shares = res.fractions
            forces = res.histories if element_forces else None
        else:
            shares, forces = None, None
        res = simulate_ride(
            self.model.build(values),
            self.outputs,
            rows,
            self.dt,
            road_index=index,
            road_scale=scale,
            envelope=envelope,
            histories=histories or element_forces,
            weighted=self._weighted if weighted_rms else (),
            threads=threads,
            structure=(self._spec, self._wspec),
        )
        if forces is not None and res.histories is not None:
            res = replace(res, histories={**res.histories, **forces})
        return replace(res, output_units=self.model.output_units, fractions=shares)
