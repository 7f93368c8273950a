"""Benchmark of the nonlinear quarter-car simulator (app.engine.nonlinear).

The paper car (m1 in [280.35, 342.65] kg, k2 in [1.35e5, 1.65e5] N/m, m2 = 28 kg, k1 = 2.1e4
N/m) with every element active: a unilateral tire, a bilinear damper (1500 / 4500 N·s/m), the
ADAMS/Car stop table in bump (40 mm clearance) and rebound (25 mm), on an ISO 8608 class-E
road (G0 = 4096e-6 m³, w = 2) at 20 m/s, 10 s at dt = 1 ms (N = 10^4 samples); extremes of the
five outputs and the airborne / stop shares. One thread; throughputs from the best of
``--repeats`` calls' CPU time of that thread (``time.thread_time``: the machine is shared), the
wall time printed too, with the load average.

The kernel (:mod:`app.engine.nonlinear._regime`) takes each interval's exact step of the lane's
regime (the elements are piecewise linear) and takes the ~5 % of *event* intervals, where a
knot is crossed, in pieces, each on the quintic Hermite interpolant between its start and its
regime's exact step from there; its error against ``solve_ivp`` is 4e-12 to 9e-10 of each
output's range (tests/test_nonlinear.py).

Measured (2 shared CPUs, load average 3-4: other runs on them; the first call compiles in
11-17 s, 0.2 s from the cache): the kernel 50-58 ms per call (median of 31) against 56-65 ms
with the reductions folded, the event lanes scanned and the road gathered at every sample,
calls alternating in one process (paired median 1.12-1.14 times faster, three runs); the
script's own runs, alternating with that version's (six each), ``nonlinear_sims_per_s_per_core``
2,902-4,927 (median 4,435) against 2,179-4,143 (median 3,807; the load swung during the runs),
``ratio_vs_linear`` 0.298-0.360, 5.0 % event intervals. Earlier, at a load of 3.4-3.8:
``ratio_vs_solve_ivp`` 17,600 (solve_ivp 0.24/s at that load). The RK4 kernel (the
degressive damper's, :mod:`app.engine.nonlinear._kernel`): 310/s against the linear kernel's
13,565/s at a load of 1.0 (``ratio_vs_linear=0.0228``). Below the 10,000/s of issue 23.

Where the time goes, in the version compared above (B = 256, at a load of 3.4-3.8; variants
of the kernel for timing only, each alternating with it, best of 11 calls): 127,500 event steps
per call, ~22 ms of the ~58 ms
(~0.17 µs each: a scalar, latency-bound chain per lane of the root search, the interpolant at
the cut, the new regime's exact step from there, the interpolant at the interval's end and the
boundary tests of each piece), ~4 ms the re-entry into the new regime (the knot search, the
copy of the regime's 41 values into the lane rows, its outputs; a second re-entry per event
adds 3.5-4 ms), the other ~34 ms the exact-step vector loop (vectorized 4-wide), the
reductions (~9 ms folded at every sample), the road loads and the dispatch over the lanes: 6-7
ms less in this kernel (:mod:`app.engine.nonlinear._regime`'s docstring). The root search is
~7 ms of the event steps (one secant step in its place takes 9-10 % off the call; 1.01 searches per
event); stopping its Newton iteration at 1e-9 of its scale instead of 1e-14 gains nothing
measurable. Every function of the kernel but its allocating wrapper is compiled without
numba's reference counting: with it, each call of a helper increments and decrements its ~15
array arguments atomically, ~0.3 µs per event. The event steps are real crossings (2.0 pieces
per event, 0.2 % of them none and 0.9 % more than one; per variant ~500 in the 10 s: the stop
table's knots 38 %, the damper's ``v = 0`` 37 %, the tire's lift-off and landing 25 %; the
knots are minimal: collinear table points are none), not to be made rarer exactly: to
approach 10,000/s they must be batched across lanes (SIMD), and the exact steps' loop made
cheaper.

Compared, in the same run, with
* the linear kernel (:func:`app.engine.simulate.simulate`) on the same batch and road (the
  exact FOH recursion, no elements): ``ratio_vs_linear`` = nonlinear / linear throughput;
* the naive approach, ``scipy.integrate.solve_ivp`` (DOP853, rtol 1e-10, restarted at every
  road sample: the tests' reference) per variant, on ``--naive`` variants:
  ``ratio_vs_solve_ivp`` = nonlinear / solve_ivp throughput.

Run: ``python benchmarks/bench_nonlinear.py [--batch 256] [--repeats 3] [--naive 1]``.
The last line is ``nonlinear_sims_per_s_per_core=<float> ratio_vs_linear=<float>``.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np
from _common import best_and_median  # also puts the repository root on sys.path
from numpy.typing import NDArray
from scipy.integrate import solve_ivp

from app.engine.nonlinear import ADAMS_STOP_TABLE, Damper, Elements, Stop, simulate_nonlinear
from app.engine.quarter_car import QuarterCarParams
from app.engine.simulate import simulate

DT = 1e-3  # [s]
N_STEPS = 10_001
V = 20.0  # [m/s]
G0 = 4096e-6  # [m^3], class E
CC, CR, BUMP, REBOUND = 1500.0, 4500.0, 0.04, 0.025


def class_e_road(seed: int = 0) -> NDArray[np.float64]:
    """Road heights [m]: harmonic superposition of G0 (n/0.1)^-2 over 0.011-2.83 cycle/m,
    starting at 0."""
    rng = np.random.default_rng(seed)
    n = np.linspace(0.011, 2.83, 500)
    amp = np.sqrt(2.0 * G0 * (n / 0.1) ** -2.0 * (n[1] - n[0]))
    phase = rng.uniform(0.0, 2.0 * np.pi, n.size)
    t = np.arange(N_STEPS) * DT
    road = np.sum(amp[:, None] * np.cos(2 * np.pi * n[:, None] * V * t + phase[:, None]), axis=0)
    return np.asarray(road - road[0])


def batch(B: int) -> QuarterCarParams:
    rng = np.random.default_rng(1)
    return QuarterCarParams.from_values(
        m1=rng.uniform(280.35, 342.65, B),
        m2=28.0,
        k1=21000.0,
        c1=3000.0,
        k2=rng.uniform(1.35e5, 1.65e5, B),
    )


def stop_force(d: float) -> float:
    """The ADAMS stop table at penetration ``d`` > 0 (last slope extrapolated)."""
    xs, ys = np.array(ADAMS_STOP_TABLE).T
    if d <= xs[-1]:
        return float(np.interp(d, xs, ys))
    return float(ys[-1] + (ys[-1] - ys[-2]) / (xs[-1] - xs[-2]) * (d - xs[-1]))


def naive_one(m1: float, k2: float, road: NDArray[np.float64]) -> float:
    """The largest |acceleration| of one variant by solve_ivp restarted at every sample."""
    W = (m1 + 28.0) * 9.81

    def rhs(t: float, x: NDArray[np.float64], u0: float, u1: float) -> list[float]:
        s, v = x[0] - x[1], x[2] - x[3]
        f = 21000.0 * s + (CC if v < 0 else CR) * v
        f -= stop_force(-s - BUMP) if -s > BUMP else 0.0
        f += stop_force(s - REBOUND) if s > REBOUND else 0.0
        tf = max(k2 * (u0 + (u1 - u0) * t / DT - x[1]), -W)
        return [x[2], x[3], -f / m1, (f + tf) / 28.0]

    x = np.array([road[0], road[0], 0.0, 0.0])
    peak = 0.0
    for k in range(len(road) - 1):
        sol = solve_ivp(
            rhs, (0.0, DT), x, method="DOP853", rtol=1e-10, atol=1e-13, args=(road[k], road[k + 1])
        )
        x = sol.y[:, -1]
        peak = max(peak, abs(rhs(DT, x, road[k], road[k + 1])[2]))
    return peak


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--batch", type=int, default=256)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--naive", type=int, default=1, help="variants run by solve_ivp")
    args = ap.parse_args()
    road = class_e_road()
    params = batch(args.batch)
    el = Elements(
        tire="unilateral",
        damper=Damper.bilinear(CC, CR),
        bump_stop=Stop(BUMP),
        rebound_stop=Stop(REBOUND),
    )
    t0 = time.perf_counter()
    simulate_nonlinear(params, road[:50], DT, el, threads=1)  # compile outside the timing
    print(f"first call (numba compile or cache load): {time.perf_counter() - t0:.1f} s")
    simulate(params, road[:50], DT, threads=1)
    stats: dict[str, NDArray[np.float64]] = {}
    res = simulate_nonlinear(params, road, DT, el, threads=1, stats=stats)
    assert res.fractions is not None
    shares = {k: float(np.mean(v)) for k, v in res.fractions.items()}
    print(
        f"road class E at {V:g} m/s, {N_STEPS} steps; mean shares of the duration: "
        + ", ".join(f"{k} {v:.3f}" for k, v in shares.items())
        + f"; intervals stepped in pieces (events) {float(np.mean(stats['event_fraction'])):.4f}"
    )
    assert all(v > 0.0 for v in shares.values()), "the road must engage every element"
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs")
    timings = {}
    for clock_name, clock in (("CPU", time.thread_time), ("wall", time.perf_counter)):
        best_nl, med_nl = best_and_median(
            lambda: simulate_nonlinear(params, road, DT, el, threads=1), args.repeats, clock
        )
        best_lin, med_lin = best_and_median(
            lambda: simulate(params, road, DT, threads=1), args.repeats, clock
        )
        timings[clock_name] = (args.batch / best_nl, args.batch / best_lin)
        for name, best, med in (("nonlinear", best_nl, med_nl), ("linear", best_lin, med_lin)):
            print(
                f"{name:9s} ({clock_name} time): B={args.batch} best {best:.3f} s "
                f"(median {med:.3f} s): {args.batch / best:,.0f}/s"
            )
    nl, lin = timings["CPU"]
    t0 = time.perf_counter()
    for b in range(args.naive):
        peak = naive_one(float(params.m1[b]), float(params.k2[b]), road)
        ours = max(res.maximum["acceleration"][b], -res.minimum["acceleration"][b])
        print(f"solve_ivp variant {b}: peak |acceleration| {peak:.6f} (fuzzyride {ours:.6f})")
    if args.naive > 0:
        naive = args.naive / (time.perf_counter() - t0)
        print(f"solve_ivp (DOP853, restarted per sample): {naive:.4f}/s")
        print(f"ratio_vs_solve_ivp={nl / naive:.0f}")
    print(f"nonlinear_sims_per_s_per_core={nl:.1f} ratio_vs_linear={nl / lin:.4f}")


if __name__ == "__main__":
    main()
