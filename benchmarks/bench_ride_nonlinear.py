"""Benchmark of the nonlinear ride models (app.engine.ride._nonlinear) against the linear ride
kernel in the same run.

The mid-size car of the ride tests (tests/test_ride_models.py: the half car's axle values, the
full car's per corner) with every element active on both axles: a unilateral tire, a bilinear
damper (per corner 900/2600 N·s/m front, 1100/3000 rear; the half car's axle twice that) and
the ADAMS/Car stop table in bump (30/28 mm) and rebound (22/20 mm), the sprung mass varied over
the batch, on a class-E-like road per corner (independent harmonic rows, G0 = 4096e-6 m³,
w = 2, 20 m/s), 10 s at dt = 1 ms (N = 10^4 samples); every output's extremes and RMS and the
per-corner shares of the duration airborne and on the stops. One thread.

Compared, in the same run, with :func:`app.engine.ride.simulate_ride` (the exact FOH recursion,
the linear model with the compression rates) on the same batch and road rows:
``ratio_vs_linear`` = nonlinear / linear throughput.

Run: ``python benchmarks/bench_ride_nonlinear.py [--batch 128] [--repeats 3] [--road-scale 1]``
(``--road-scale 0.5``: a milder road, the elements engaged less often). The last line
is ``full_car_nonlinear_sims_per_s_per_core=<f> full_ratio_vs_linear=<f>
half_car_nonlinear_sims_per_s_per_core=<f> half_ratio_vs_linear=<f>``.
"""

from __future__ import annotations

import argparse

import numpy as np
from _common import best_and_median  # also puts the repository root on sys.path
from numpy.typing import NDArray

from app.engine.nonlinear import Damper, Elements, Stop
from app.engine.ride import RideModelType, full_car, half_car, simulate_ride
from app.engine.ride import simulate_ride_nonlinear as simulate_nl
from tests.test_ride_models import FULL, HALF

DT = 1e-3  # [s]
N_STEPS = 10_001
V = 20.0  # [m/s]
G0 = 4096e-6  # [m^3], class E
ELEMENTS = {"front": (900.0, 2600.0, 0.030, 0.022), "rear": (1100.0, 3000.0, 0.028, 0.020)}


def class_e_rows(n_rows: int, seed: int = 0) -> NDArray[np.float64]:
    """Road heights [m] per corner: harmonic superpositions of G0 (n/0.1)^-2 over
    0.011-2.83 cycle/m, each from 0."""
    rng = np.random.default_rng(seed)
    n = np.linspace(0.011, 2.83, 500)
    amp = np.sqrt(2.0 * G0 * (n / 0.1) ** -2.0 * (n[1] - n[0]))
    t = np.arange(N_STEPS) * DT
    rows = []
    for _ in range(n_rows):
        phase = rng.uniform(0.0, 2.0 * np.pi, n.size)
        y = np.sum(amp[:, None] * np.cos(2 * np.pi * n[:, None] * V * t + phase[:, None]), axis=0)
        rows.append(y - y[0])
    return np.asarray(rows)


def case(model: RideModelType, B: int) -> tuple[object, object, dict[str, Elements]]:
    """The linear model (the compression rates as c1), the undamped one the elements act on,
    and the elements."""
    rng = np.random.default_rng(1)
    base = FULL if model.name == "full_car" else HALF
    per = 2.0 if model.name == "half_car" else 1.0
    values = {k: np.full(B, v) for k, v in base.items()}
    values["model.m1"] = rng.uniform(1300.0, 1700.0, B)
    linear = dict(values)
    undamped = dict(values)
    elements = {}
    for axle, (cc, cr, gb, gr) in ELEMENTS.items():
        linear[f"model.{axle}.c1"] = np.full(B, cc * per)
        undamped[f"model.{axle}.c1"] = np.zeros(B)
        elements[axle] = Elements(
            tire="unilateral",
            damper=Damper.bilinear(cc * per, cr * per),
            bump_stop=Stop(np.array([gb])),
            rebound_stop=Stop(np.array([gr])),
        )
    return model.build(linear), model.build(undamped), elements


def measure(
    model: RideModelType, B: int, repeats: int, road_scale: float = 1.0
) -> tuple[float, float]:
    """Nonlinear and linear simulations per second (one thread) of ``model`` (the road's
    heights times ``road_scale``)."""
    lin_model, nl_model, elements = case(model, B)
    nc = len(model.corners)
    road = class_e_rows(nc) * road_scale
    index = np.arange(nc)[None, :].repeat(B, 0)
    outs = model.output_names

    def nonlinear() -> object:
        return simulate_nl(nl_model, elements, outs, road, DT, road_index=index, threads=1)  # type: ignore[arg-type]

    def linear() -> object:
        return simulate_ride(lin_model, outs, road, DT, road_index=index, threads=1)  # type: ignore[arg-type]

    res = nonlinear()  # compile (or load from the cache) outside the timing
    linear()
    shares = {
        s: float(np.mean([res.fractions[f"{c}_{s}"] for c in model.corners]))  # type: ignore[attr-defined]
        for s in ("airborne", "bump_stop", "rebound_stop")
    }
    print(
        f"{model.name}: road class E x {road_scale:g} at {V:g} m/s, {N_STEPS} steps; mean shares "
        "of the duration over the corners: " + ", ".join(f"{k} {v:.3f}" for k, v in shares.items())
    )
    assert all(v > 0.0 for v in shares.values()), "the road must engage every element"
    best_nl, med_nl = best_and_median(nonlinear, repeats)
    best_lin, med_lin = best_and_median(linear, repeats)
    nl, lin = B / best_nl, B / best_lin
    print(f"  nonlinear: B={B} best {best_nl:.3f} s (median {med_nl:.3f} s): {nl:,.0f}/s")
    print(f"  linear:    B={B} best {best_lin:.3f} s (median {med_lin:.3f} s): {lin:,.0f}/s")
    return nl, lin


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--batch", type=int, default=128)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--road-scale", type=float, default=1.0, help="the road's heights times")
    args = ap.parse_args()
    full_nl, full_lin = measure(full_car(), args.batch, args.repeats, args.road_scale)
    half_nl, half_lin = measure(half_car(), args.batch, args.repeats, args.road_scale)
    print(
        f"full_car_nonlinear_sims_per_s_per_core={full_nl:.1f} "
        f"full_ratio_vs_linear={full_nl / full_lin:.4f} "
        f"half_car_nonlinear_sims_per_s_per_core={half_nl:.1f} "
        f"half_ratio_vs_linear={half_nl / half_lin:.4f}"
    )


if __name__ == "__main__":
    main()
