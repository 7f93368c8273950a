"""Benchmark of the batched quarter-car simulator against scipy.signal.lsim.

Paper case (section 4, Table 1): m1 in [280.35, 342.65] kg, k2 in [1.35e5, 1.65e5] N/m,
m2 = 28 kg, k1 = 2.1e4 N/m, c1 = 3e3 N s/m, a class-C road (G0 = 256e-6 m^3, n0 = 0.1
cycle/m, w = 2) at v = 20 m/s, each variant's road scaled by sqrt(G0 / 256e-6) with
G0 in [128e-6, 512e-6]; 10 s at dt = 1 ms (N = 10^4 samples); max and min of all four
outputs. fuzzyride timings include the discretization (expm) and all per-call work.

The B = 240 rows also time the call with ``envelope=True`` (the per-step min/max across the
batch with the lowest index attaining it, as the analysis asks for every simulation).

Run: ``python benchmarks/bench_simulate.py [--batch 1000] [--repeats 5] [--lsim 5]``.
The last line is ``sims_per_s_per_core=<float> ratio_vs_lsim=<float>``.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

import numba
import numpy as np
from _common import best_and_median  # also puts the repository root on sys.path
from numpy.typing import ArrayLike, NDArray

from app.engine.quarter_car import OUTPUTS, PAPER_NOMINAL, QuarterCarParams
from app.engine.simulate import simulate
from tests.factories import lsim_outputs

DT = 1e-3  # [s]
DURATION = 10.0  # [s]
V = 20.0  # [m/s]
N0 = 0.1  # [cycle/m]
G0_REF = 256e-6  # [m^3]


def class_c_road(n_steps: int, dt: float, seed: int = 0) -> NDArray[np.float64]:
    """Road heights [m], shape (n_steps,): harmonic superposition of G0_REF (n/n0)^-2."""
    rng = np.random.default_rng(seed)
    n = np.linspace(0.011, 2.99, 400)  # midpoints of 400 bands over 0.01..3 cycle/m
    dn = n[1] - n[0]
    amp = np.sqrt(2.0 * G0_REF * (n / N0) ** -2.0 * dn)
    phase = rng.uniform(0.0, 2.0 * np.pi, n.size)
    t = np.arange(n_steps) * dt
    road = np.zeros(n_steps)
    for a, k, p in zip(amp, n, phase, strict=True):
        road += a * np.cos(2.0 * np.pi * k * V * t + p)
    return road


def paper_batch(B: int, seed: int) -> tuple[QuarterCarParams, NDArray[np.float64]]:
    """``B`` paper variants (m1, k2 uniform in their intervals) and their road scales."""
    rng = np.random.default_rng(seed)
    kw: dict[str, ArrayLike] = dict(PAPER_NOMINAL)
    kw["m1"] = rng.uniform(280.35, 342.65, B)
    kw["k2"] = rng.uniform(1.35e5, 1.65e5, B)
    g0 = rng.uniform(128e-6, 512e-6, B)
    return QuarterCarParams.from_values(**kw), np.sqrt(g0 / G0_REF)


def lsim_extremes(
    params: QuarterCarParams, b: int, u: NDArray[np.float64], dt: float
) -> NDArray[np.float64]:
    """(2, 4) max and min of the four outputs of variant ``b`` by scipy.signal.lsim."""
    y = lsim_outputs(params, b, u, dt)
    return np.stack([y.max(axis=0), y.min(axis=0)])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--batch", type=int, default=1000, help="variants per simulate() call")
    ap.add_argument("--repeats", type=int, default=5, help="timed calls per configuration")
    ap.add_argument("--lsim", type=int, default=5, help="variants simulated with lsim")
    args = ap.parse_args()

    n_steps = round(DURATION / DT)
    road = class_c_road(n_steps, DT)
    B = args.batch
    batches = [paper_batch(B, seed) for seed in range(args.repeats)]
    n_threads = numba.get_num_threads()

    # warm-up: numba compilation / cache load, OpenMP pool start
    simulate(batches[0][0][:64], road, DT, road_scale=batches[0][1][:64], threads=1)
    simulate(batches[0][0], road, DT, road_scale=batches[0][1])

    def run(threads: int) -> Callable[[], object]:
        it = iter(batches * 2)

        def call() -> object:
            params, scale = next(it)
            return simulate(params, road, DT, road_scale=scale, threads=threads)

        return call

    t1_best, t1_med = best_and_median(run(1), args.repeats)
    tn_best, tn_med = best_and_median(run(n_threads), args.repeats)

    # per-call overhead at B = 240: whole call at N = 2 (discretization, validation,
    # dispatch, allocation) and the full N = 10^4 call
    p240, s240 = paper_batch(240, 99)
    simulate(p240, road[:2], DT, road_scale=s240, threads=1)
    oh_best, oh_med = best_and_median(
        lambda: simulate(p240, road[:2], DT, road_scale=s240, threads=1), 20
    )
    c240_best, c240_med = best_and_median(
        lambda: simulate(p240, road, DT, road_scale=s240, threads=1), 10
    )
    c240n_best, c240n_med = best_and_median(
        lambda: simulate(p240, road, DT, road_scale=s240, threads=n_threads), 10
    )
    # the same with the per-step envelope across the batch (what the analysis asks for)
    e240_best, e240_med = best_and_median(
        lambda: simulate(p240, road, DT, road_scale=s240, envelope=True, threads=1), 10
    )

    # scipy.signal.lsim on a few of the same variants, same reductions
    params, scale = batches[0]
    k = min(args.lsim, B)
    t0 = time.perf_counter()
    ref = [lsim_extremes(params, b, scale[b] * road, DT) for b in range(k)]
    t_lsim = time.perf_counter() - t0
    ours = simulate(params, road, DT, road_scale=scale)
    worst = 0.0
    for b, r in enumerate(ref):
        for o, name in enumerate(OUTPUTS):
            span = max(abs(r[0, o]), abs(r[1, o]))
            worst = max(
                worst,
                abs(ours.maximum[name][b] - r[0, o]) / span,
                abs(ours.minimum[name][b] - r[1, o]) / span,
            )

    sims_core = B / t1_best
    sims_all = B / tn_best
    sims_lsim = k / t_lsim
    print(
        f"paper case: B={B} variants/call, N={n_steps} steps (dt={DT:g} s), "
        f"4 outputs max/min, discretization included; numba threads={n_threads}, "
        f"layer={numba.threading_layer()}"
    )
    print(f"{'configuration':<40}{'best [ms]':>12}{'median [ms]':>13}{'sims/s':>14}")
    rows = [
        (f"fuzzyride threads=1, B={B}", t1_best, t1_med, sims_core),
        (f"fuzzyride threads={n_threads}, B={B}", tn_best, tn_med, sims_all),
        ("fuzzyride threads=1, B=240", c240_best, c240_med, 240 / c240_best),
        (f"fuzzyride threads={n_threads}, B=240", c240n_best, c240n_med, 240 / c240n_best),
        ("fuzzyride threads=1, B=240, envelope", e240_best, e240_med, 240 / e240_best),
        ("per-call overhead B=240 (N=2)", oh_best, oh_med, float("nan")),
        (f"scipy.signal.lsim x{k} (sequential)", t_lsim, t_lsim, sims_lsim),
    ]
    for label, best, med, rate in rows:
        print(f"{label:<40}{best * 1e3:>12.3f}{med * 1e3:>13.3f}{rate:>14.1f}")
    print(
        f"per-core all-thread speed-up: {sims_all / sims_core:.2f}x; "
        f"B=240 overhead share (threads=1): {oh_best / c240_best:.1%}; "
        f"envelope cost at B=240 (threads=1): +{e240_best / c240_best - 1.0:.0%}"
    )
    print(f"max rel. difference of extremes vs lsim: {worst:.2e}")
    print(f"sims_per_s_per_core={sims_core:.1f} ratio_vs_lsim={sims_core / sims_lsim:.1f}")


if __name__ == "__main__":
    main()
