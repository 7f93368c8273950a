"""Benchmark of the spectral statistics against the batched time-domain simulator.

Paper case (section 4, Table 1): m1 in [280.35, 342.65] kg, k2 in [1.35e5, 1.65e5] N/m,
G0 in [128e-6, 512e-6] m^3 (uniform random variants), m2 = 28 kg, k1 = 2.1e4 N/m,
c1 = 3e3 N s/m, n0 = 0.1 cycle/m, w = 2, v = 20 m/s, band 0.011-2.99 cycle/m, T = 10 s.

One spectral evaluation = every statistic of all four outputs (rms x4, weighted_rms,
expected_peak x4, dlc, lift_off_rate) on the default grid (75 nodes, <= 1e-4 relative error).
The time-domain comparison computes the same kind of statistics with the batched simulator:
10^4 steps (dt = 1 ms), max/min/rms of all outputs plus the W_k-weighted RMS, discretization
included. Both single-threaded (numba threads=1, BLAS limited to 1 thread).

End to end: ``fuzzyride run preset:paper-spectral --out DIR`` in a fresh process (interpreter
start, imports, the analysis, result.json and report.html), wall and CPU time, printed on the line
before the last (``--no-end-to-end`` skips it). Target: <= 2 s.

Run: ``python benchmarks/bench_spectral.py [--batch 4096] [--repeats 7]``.
The last line is ``spectral_evals_per_s_per_core=<f> ratio_vs_time_domain=<f>``.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from typing import Any

import numpy as np
from _common import best_and_median
from threadpoolctl import threadpool_limits

from app.engine.quarter_car import PAPER_NOMINAL, QuarterCarParams
from app.engine.road import iso8608_scale, unit_iso8608_height
from app.engine.simulate import simulate
from app.engine.spectral import SpectralRoad, spectral_statistics

BAND = (0.011, 2.99)  # [cycle/m]
V = 20.0  # [m/s]
DT = 1e-3  # [s]
DURATION = 10.0  # [s] (N = 10^4 + 1 samples)


def paper_values(B: int, seed: int) -> dict[str, Any]:
    rng = np.random.default_rng(seed)
    values: dict[str, Any] = {f"model.{k}": v for k, v in PAPER_NOMINAL.items()}
    values["model.m1"] = rng.uniform(280.35, 342.65, B)
    values["model.k2"] = rng.uniform(1.35e5, 1.65e5, B)
    values |= {
        "model.g": 9.81,
        "road.G0": rng.uniform(128e-6, 512e-6, B),
        "road.n0": 0.1,
        "road.w": 2.0,
        "road.velocity": V,
    }
    return values


def end_to_end(repeats: int) -> tuple[float, float, float]:
    """``fuzzyride run preset:paper-spectral`` in a fresh process, ``repeats`` times (after one
    warm-up run that fills the numba cache): (best wall [s], median wall [s], best CPU [s])."""
    cmd = [sys.executable, "-m", "app.cli", "run", "preset:paper-spectral", "--quiet"]
    walls, cpus = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(repeats + 1):
            before = resource.getrusage(resource.RUSAGE_CHILDREN)
            t0 = time.perf_counter()
            subprocess.run(
                [*cmd, "--out", os.path.join(tmp, str(k))], check=True, stdout=subprocess.DEVNULL
            )
            wall = time.perf_counter() - t0
            after = resource.getrusage(resource.RUSAGE_CHILDREN)
            cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
            if k:
                walls.append(wall)
                cpus.append(cpu)
    return min(walls), statistics.median(walls), min(cpus)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--batch", type=int, default=4096, help="spectral variants per call")
    ap.add_argument("--td-batch", type=int, default=256, help="time-domain variants per call")
    ap.add_argument("--repeats", type=int, default=7, help="timed calls per configuration")
    ap.add_argument("--no-end-to-end", action="store_true", help="skip the paper-spectral run")
    args = ap.parse_args()

    road = SpectralRoad(BAND, DURATION)
    values = paper_values(args.batch, 0)
    td = paper_values(args.td_batch, 1)
    params = QuarterCarParams.from_values(
        **{k[6:]: td[f"model.{k[6:]}"] for k in td if k[:6] == "model." and k != "model.g"}
    )
    unit = unit_iso8608_height(2.0, BAND, 2000, 1, V, DT, DURATION)
    scale = np.array([iso8608_scale(g, 0.1, 2.0) for g in td["road.G0"]])

    with threadpool_limits(1):
        spectral_statistics(values, road)  # warm-up
        s_best, s_med = best_and_median(lambda: spectral_statistics(values, road), args.repeats)
        simulate(params[:32], unit, DT, road_scale=scale[:32], weighted_rms=True, threads=1)
        t_best, t_med = best_and_median(
            lambda: simulate(params, unit, DT, road_scale=scale, weighted_rms=True, threads=1),
            max(3, args.repeats // 2),
        )
        p_best, p_med = best_and_median(
            lambda: simulate(params, unit, DT, road_scale=scale, threads=1),
            max(3, args.repeats // 2),
        )

    spec_rate = args.batch / s_best
    td_rate = args.td_batch / t_best
    plain_rate = args.td_batch / p_best
    print(
        "paper case, single thread; spectral: all statistics of 4 outputs (75 nodes); "
        "time domain: N = 10^4 steps, max/min/rms x4 + W_k weighted RMS"
    )
    rows = [
        (f"spectral B={args.batch}", s_best, s_med, spec_rate),
        (f"time domain B={args.td_batch} (+weighted_rms)", t_best, t_med, td_rate),
        (f"time domain B={args.td_batch} (no weighted_rms)", p_best, p_med, plain_rate),
    ]
    print(f"{'configuration':44s} {'best [ms]':>10s} {'median [ms]':>12s} {'evals/s':>12s}")
    for name, best, med, rate in rows:
        print(f"{name:44s} {1e3 * best:10.3f} {1e3 * med:12.3f} {rate:12.1f}")
    ratio = spec_rate / td_rate
    if not args.no_end_to_end:
        e_best, e_med, e_cpu = end_to_end(3)
        print(
            f"end to end (fuzzyride run preset:paper-spectral, fresh process): best "
            f"{e_best:.2f} s, median {e_med:.2f} s wall, {e_cpu:.2f} s CPU; load average "
            f"{os.getloadavg()[0]:.2f}"
        )
    print(f"spectral_evals_per_s_per_core={spec_rate:.1f} ratio_vs_time_domain={ratio:.1f}")


if __name__ == "__main__":
    main()
