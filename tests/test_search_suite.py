"""Analytic problems with known α-cuts: the default method finds them to 1e-3 of the width.

References are closed forms or dense brute-force grids computed here, never the code's output.
Budget: at most the paper's 30 points × 301 generations per side.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from app.engine.fuzzy import FuzzyNumber, Triangular
from app.engine.propagate import DEFAULT_METHOD, propagate

PAPER_BUDGET = 30 * 301
LEVELS = [0.0, 0.5, 1.0]


def tri(lo: float, peak: float, hi: float) -> FuzzyNumber:
    return Triangular(lo, peak, hi)


def bumps(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Three local maxima; the global one (1.2) sits on the edge x = 1 of the α = 0 box."""
    return (
        np.exp(-((x - 0.3) ** 2 + (y - 0.4) ** 2) / 0.02)
        + 0.9 * np.exp(-((x - 0.75) ** 2 + (y - 0.7) ** 2) / 0.01)
        + 1.2 * np.exp(-((x - 1.0) ** 2 + (y - 0.15) ** 2) / 0.01)
    )


def grid_cut(f, lo: np.ndarray, hi: np.ndarray, n: int = 1201) -> tuple[float, float]:
    axes = [np.linspace(a, b, n) for a, b in zip(lo, hi, strict=True)]
    G = np.meshgrid(*axes, indexing="ij")
    v = f(*G)
    return float(v.min()), float(v.max())


def box_ref(f, x: FuzzyNumber, y: FuzzyNumber, alpha: float, n: int = 1201) -> tuple[float, float]:
    """[min, max] of ``f(x, y)`` over the α-cut box of ``x`` and ``y``: the value itself where the
    cut of ``x`` is a point (α = 1 of a triangle), else :func:`grid_cut` on an ``n``² grid."""
    cx, cy = x.cut(alpha), y.cut(alpha)
    if cx[0] == cx[1]:
        v = float(f(np.array(cx[0]), np.array(cy[0])))
        return v, v
    return grid_cut(f, np.array([cx[0], cy[0]]), np.array([cx[1], cy[1]]), n)


def check(result, name, refs, budget=PAPER_BUDGET) -> None:
    for b in result.bounds[name]:
        lo_ref, hi_ref = refs[b.alpha]
        width = max(hi_ref - lo_ref, 1e-12)
        assert abs(b.lower - lo_ref) <= 1e-3 * width, (b.alpha, "lower", b.lower, lo_ref)
        assert abs(b.upper - hi_ref) <= 1e-3 * width, (b.alpha, "upper", b.upper, hi_ref)
        assert b.evaluations <= 2 * budget + 2 ** len(b.argmin)


def bumps_inputs() -> dict[str, FuzzyNumber]:
    # the α = 0.5 box holds only the local maximum at (0.3, 0.4): the warm start of α = 0
    return {"x": tri(0.0, 0.3, 1.0), "y": tri(0.0, 0.4, 1.0)}


def bumps_model(batch):
    return {"f": bumps(batch["x"], batch["y"])}


def bumps_refs() -> dict[float, tuple[float, float]]:
    inputs = bumps_inputs()
    return {a: box_ref(bumps, inputs["x"], inputs["y"], a) for a in LEVELS}


def test_paper_soa_warm_started_misses_the_edge_maximum() -> None:
    """The issue's failure: the paper's SOA, warm-started at the α = 0.5 argmax (a local
    optimum), falls short of the α = 0 maximum on the box's edge (for most streams)."""
    refs = bumps_refs()
    misses = 0
    for seed in range(6):
        res = propagate(bumps_model, bumps_inputs(), LEVELS, method="soa", seed=seed)
        b0 = res.bounds["f"][0]
        if refs[0.0][1] - b0.upper > 1e-3 * (refs[0.0][1] - refs[0.0][0]):
            misses += 1
    assert misses >= 1


@pytest.mark.parametrize("seed", range(6))
def test_default_finds_the_edge_maximum_in_2d(seed: int) -> None:
    assert DEFAULT_METHOD == "robust"
    res = propagate(bumps_model, bumps_inputs(), LEVELS, seed=seed)
    check(res, "f", bumps_refs())


C5 = np.array([0.31, 0.62, 0.47, 0.55, 0.4])


def bowl5(X: np.ndarray) -> np.ndarray:
    """Interior minimum 0 at C5 and, along a second basin, an interior maximum region: a
    quadratic bowl minus a Gaussian ridge (two interior optima for the maximum side)."""
    r2 = np.sum((X - C5) ** 2, axis=-1)
    return r2 + 0.3 * np.exp(-np.sum((X - 0.8) ** 2, axis=-1) / 0.02)


@pytest.mark.parametrize("seed", range(3))
def test_interior_optimum_in_5d(seed: int) -> None:
    names = [f"x{i}" for i in range(5)]
    inputs = {n: tri(0.0, float(c), 1.0) for n, c in zip(names, C5, strict=True)}

    def model(batch):
        X = np.column_stack([batch[n] for n in names])
        return {"f": bowl5(X)}

    res = propagate(model, inputs, LEVELS, seed=seed)
    refs = {}
    for a in LEVELS:
        cuts = np.array([inputs[n].cut(a) for n in names])
        lo, hi = cuts[:, 0], cuts[:, 1]
        # minimum: 0 at the centre (inside every cut: the peaks are C5); maximum: a corner of
        # the box or the bump near 0.8 — brute force over corners and a dense grid near the bump
        corners = np.array(list(itertools.product(*zip(lo, hi, strict=True))))
        near = np.clip(
            0.8 + np.stack(np.meshgrid(*[np.linspace(-0.1, 0.1, 11)] * 5)).reshape(5, -1).T,
            lo,
            hi,
        )
        cand = np.vstack([corners, near])
        if a < 1:
            refs[a] = (0.0, float(bowl5(cand).max()))
        else:
            v = float(bowl5(C5[None, :])[0])
            refs[a] = (v, v)
    check(res, "f", refs)


@pytest.mark.parametrize("seed", range(3))
def test_optimum_on_an_edge(seed: int) -> None:
    """max of −(x − 2)² − (y − 0.5)² over [0, 1]²-like cuts: on the edge x = upper, y interior."""
    inputs = {"x": tri(0.0, 0.4, 1.0), "y": tri(0.0, 0.5, 1.0)}

    def model(batch):
        x, y = batch["x"], batch["y"]
        return {"f": -((x - 2.0) ** 2) - (y - 0.5) ** 2 + 0.2 * np.sin(7.0 * y)}

    res = propagate(model, inputs, LEVELS, seed=seed)

    def f(x, y):
        return -((x - 2.0) ** 2) - (y - 0.5) ** 2 + 0.2 * np.sin(7.0 * y)

    refs = {a: box_ref(f, inputs["x"], inputs["y"], a, 2001) for a in LEVELS}
    check(res, "f", refs)


def resonance_peak(m: np.ndarray, k: np.ndarray, w: float = 10.0, zeta: float = 0.02):
    """Steady-state amplitude of a damped oscillator at forcing ω (closed form)."""
    wn = np.sqrt(k / m)
    r = w / wn
    return 1.0 / np.sqrt((1 - r**2) ** 2 + (2 * zeta * r) ** 2)


@pytest.mark.parametrize("seed", range(3))
def test_resonance_where_the_vertices_fail(seed: int) -> None:
    """The amplitude peaks where √(k/m) ≈ ω, inside the box: the vertex hull misses it."""
    inputs = {"m": tri(0.8, 1.0, 1.2), "k": tri(70.0, 100.0, 140.0)}

    def model(batch):
        return {"a": resonance_peak(batch["m"], batch["k"])}

    res = propagate(model, inputs, LEVELS, seed=seed)
    # closed form of the maximum: the resonance r = sqrt(1 − 2ζ²) lies inside the α = 0 and 0.5
    # boxes (k/m = ω²/(1 − 2ζ²) ≈ 100.08 is attained), value 1/(2ζ·sqrt(1 − ζ²))
    zeta = 0.02
    peak = 1.0 / (2 * zeta * np.sqrt(1 - zeta**2))
    refs = {}
    for a in LEVELS:
        lo, hi = box_ref(resonance_peak, inputs["m"], inputs["k"], a)
        if lo == hi:  # a point: the α = 1 cut
            refs[a] = (lo, hi)
            continue
        refs[a] = (lo, peak)
        vertex_hi = res.bounds["a"][LEVELS.index(a)].cross_checks["vertex"][1]
        assert peak - vertex_hi > 0.1 * (peak - lo)  # the vertex method fails here
    check(res, "a", refs)
