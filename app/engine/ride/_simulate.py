"""Batched time-domain simulation of an assembled ride model on sampled road inputs.

:func:`simulate_ride` is the ride models' counterpart of :func:`app.engine.simulate.simulate`: the
model's first-order form (with the outputs asked for), its exact FOH recursion and the lane kernel;
the reductions come back as a :class:`~app.engine.simulate.SimulationResult`.
:class:`~app.engine.ride.RideProblem` calls it with the rows its roads give each wheel.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from app.engine.ride._codegen import KernelSpec
from app.engine.ride._elements import RideModel
from app.engine.ride._kernel import run_kernel
from app.engine.ride._statespace import (
    discretize,
    discretize_fused,
    fused_kernel_spec,
    fused_system,
    kernel_spec,
    pack,
    state_space,
)
from app.engine.simulate import SimulationResult, check_threads

__all__ = ["simulate_ride"]

FloatArray = NDArray[np.float64]


def _check_road(road: ArrayLike) -> FloatArray:
    arr = np.asarray(road, dtype=np.float64)
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[0] < 1 or arr.shape[1] < 1:
        raise ValueError(f"road must have shape (N,) or (R, N), got {np.shape(road)}")
    if not np.all(np.isfinite(arr)):
        raise ValueError("road heights must be finite")
    return np.ascontiguousarray(arr)


def simulate_ride(
    model: RideModel,
    outputs: Sequence[str],
    road: ArrayLike,
    dt: float,
    *,
    road_index: ArrayLike | None = None,
    road_scale: ArrayLike | None = None,
    envelope: bool = False,
    histories: bool = False,
    weighted: Sequence[tuple[str, str]] = (),
    threads: int | None = None,
    structure: tuple[KernelSpec, KernelSpec | None] | None = None,
) -> SimulationResult:
    """Simulate a batch of ride-model variants on sampled road inputs, with fused reductions.

    Variant ``b``'s input ``m`` (wheel ``model.inputs[m]``) is ``road_scale[b, m]·road[
    road_index[b, m]]`` at ``t_k = k·dt``; the car starts at rest in static equilibrium on the
    inputs at ``t = 0`` (``K q = F u(0)``, zero velocities), and the recursion is exact for inputs
    linear between the samples (``scipy.signal.lsim(interp=True)`` up to rounding).

    Parameters
    ----------
    model : RideModel
        ``B`` variants, with the outputs named in ``outputs``.
    outputs : sequence of str
        Outputs to reduce, in order.
    road : array_like, shape (N,) or (R, N)
        Road rows [m], finite.
    dt : float
        Sample interval [s].
    road_index : array_like of int, shape (B, n_u), optional
        Row of each input (default: row 0 for all).
    road_scale : array_like, shape (B,) or (B, n_u), optional
        Factor on each input's row (default 1).
    envelope, histories : bool
        Per-step envelopes across the batch; full ``(B, N)`` histories.
    weighted : sequence of (output, "W_k" | "W_e")
        Accelerations to report the ISO 2631-1 weighted RMS of (``result.weighted_rms``),
        computed in the same pass: the filters' states, decoupled from the vehicle's
        (:func:`~app.engine.ride._statespace.fused_system`), are advanced with it; the other
        results are bit for bit those of a pass without weighting.
    threads : int, optional
        Parts run at once (``1 .. NUMBA_NUM_THREADS``, default numba's count); results do not
        depend on it.
    structure : (KernelSpec, KernelSpec or None), optional
        The kernel structures to use (pass without weighting, fused pass with the filters)
        instead of those of ``model``'s own non-zero pattern
        (:class:`~app.engine.ride.RideProblem` passes the model type's).

    Returns
    -------
    SimulationResult
        Over ``outputs``; ``rms`` over all ``N`` samples of each output without its static
        offset (a contact force's dynamic part); ``weighted_rms`` keyed by output.
    """
    dt = float(dt)
    if not (np.isfinite(dt) and dt > 0.0):
        raise ValueError(f"dt must be a positive number of seconds, got {dt!r}")
    names = tuple(outputs)
    unknown = [o for o in names if o not in model.outputs]
    if unknown or not names:
        raise ValueError(f"unknown outputs {unknown}; the model has {list(model.outputs)}")
    table = _check_road(road)
    B, nu = len(model), model.n_inputs
    R, N = table.shape
    index = (
        np.zeros((B, nu), dtype=np.intp)
        if road_index is None
        else np.broadcast_to(np.asarray(road_index), (B, nu)).astype(np.intp)
    )
    if index.size and (index.min() < 0 or index.max() >= R):
        raise ValueError(f"road_index values must lie in [0, {R - 1}]")
    scale = np.ones((B, nu)) if road_scale is None else np.asarray(road_scale, dtype=np.float64)
    if scale.ndim == 1:
        scale = np.repeat(scale[:, None], nu, axis=1)
    scale = np.ascontiguousarray(np.broadcast_to(scale, (B, nu)))
    if not np.all(np.isfinite(scale)):
        raise ValueError("road_scale must be finite")
    n_threads = check_threads(threads)
    ny = len(names)
    weighted_rms: dict[str, FloatArray] | None = None
    if weighted:
        # one pass: the filters' states ride along, driven by the road inputs (fused_system)
        fused = fused_system(model, names, list(weighted), dt)
        spec = (
            fused_kernel_spec(fused) if structure is None or structure[1] is None else structure[1]
        )
        coef = pack(spec, discretize_fused(fused, dt), scale)
        nw = len(weighted)
        env_rows = np.concatenate([np.ones(ny, dtype=np.bool_), np.zeros(nw, dtype=np.bool_)])
        slots = (
            np.concatenate([np.arange(ny, dtype=np.intp), np.full(nw, -1, dtype=np.intp)])
            if histories
            else None
        )
        red_f, red_i, ef, ei, hist = run_kernel(
            spec,
            coef,
            index,
            table,
            envelope=envelope,
            envelope_outputs=env_rows,
            hist_slot=slots,
            threads=n_threads,
        )
        nt = ny + nw
        weighted_rms = {
            name: np.sqrt(red_f[:, 2 * nt + ny + i] / N) for i, (name, _) in enumerate(weighted)
        }
        # the vehicle's outputs' reductions in the layout of an unweighted pass
        keep_f = np.r_[0:ny, nt : nt + ny, 2 * nt : 2 * nt + ny]
        keep_i = np.r_[0:ny, nt : nt + ny]
        red_f, red_i = red_f[:, keep_f], red_i[:, keep_i]
        if ef is not None and ei is not None:
            keep_e = np.r_[0:ny, nt : nt + ny]
            ef, ei = ef[keep_e], ei[keep_e]
    else:
        system = state_space(model, names)
        spec = kernel_spec(system) if structure is None else structure[0]
        coef = pack(spec, discretize(system, dt), scale)
        slots = np.arange(ny, dtype=np.intp) if histories else None
        red_f, red_i, ef, ei, hist = run_kernel(
            spec, coef, index, table, envelope=envelope, hist_slot=slots, threads=n_threads
        )
    return reduced_result(
        names, N, dt, red_f, red_i, ef, ei,
        None if hist is None else {n: hist[i] for i, n in enumerate(names)},
        weighted_rms=weighted_rms,
    )  # fmt: skip


def reduced_result(
    names: tuple[str, ...],
    n_steps: int,
    dt: float,
    red_f: NDArray[np.float64],
    red_i: NDArray[np.int64],
    ef: NDArray[np.float64] | None,
    ei: NDArray[np.int64] | None,
    histories: dict[str, NDArray[np.float64]] | None,
    **extra: Any,
) -> SimulationResult:
    """The :class:`SimulationResult` of a ride kernel's reductions over ``n_steps`` samples:
    ``red_f`` (B, 3·ny) = max, min, sum of squares and ``red_i`` (B, 2·ny) = the first indices of
    the extremes of the kernel's ``ny`` rows, the outputs ``names`` first (in order; rows after
    them are the kernel's hidden ones); the envelopes ``ef`` (2·ny, N) and their indices ``ei``
    (maxima first), None without; ``extra``: further fields (``weighted_rms``, ``fractions``)."""
    ny = red_i.shape[1] // 2
    o = {name: i for i, name in enumerate(names)}
    return SimulationResult(
        outputs=names,
        n_variants=red_f.shape[0],
        n_steps=n_steps,
        dt=dt,
        maximum={n: red_f[:, i].copy() for n, i in o.items()},
        minimum={n: red_f[:, ny + i].copy() for n, i in o.items()},
        rms={n: np.sqrt(red_f[:, 2 * ny + i] / n_steps) for n, i in o.items()},
        argmax_time={n: red_i[:, i].astype(np.intp) for n, i in o.items()},
        argmin_time={n: red_i[:, ny + i].astype(np.intp) for n, i in o.items()},
        histories=histories,
        envelope_max=None if ef is None else {n: ef[i].copy() for n, i in o.items()},
        envelope_min=None if ef is None else {n: ef[ny + i].copy() for n, i in o.items()},
        envelope_argmax=None if ei is None else {n: ei[i].astype(np.intp) for n, i in o.items()},
        envelope_argmin=(
            None if ei is None else {n: ei[ny + i].astype(np.intp) for n, i in o.items()}
        ),
        **extra,
    )
