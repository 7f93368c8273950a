"""Possibility / necessity of exceeding a limit and influence shares, against closed forms.

References: the membership function of a sum of triangular numbers (closed form), a quadratic whose
cuts are known analytically, a linear model's width shares, and an independent bisection of a
monotone closed form.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest

from app.engine.fuzzy import Triangular
from app.engine.possibility import (
    Cut,
    Limit,
    driving_ends,
    exceedance,
    influence_shares,
    vertex_influence_shares,
)
from app.engine.propagate import propagate
from app.engine.search import box_vertices

X1 = Triangular(1.0, 2.0, 4.0)
X2 = Triangular(0.0, 1.0, 1.5)
# y = x1 + x2 is triangular (1, 3, 5.5).
Y_L, Y_P, Y_U = 1.0, 3.0, 5.5


def _sum_model(b: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    return {"y": b["x1"] + b["x2"]}


def _propagated_refiner(
    model: Callable[[dict[str, np.ndarray]], dict[str, np.ndarray]],
    inputs: dict[str, Triangular],
    calls: list[float],
) -> Callable[[float, Cut | None, Cut | None], Cut]:
    def refine(alpha: float, outer: Cut | None, inner: Cut | None) -> Cut:
        calls.append(alpha)
        r = propagate(
            model, inputs, [alpha], method="soa", cross_checks=True, points=12, max_iterations=40
        )
        b = r.bounds["y"][0]
        return Cut(alpha, b.lower, b.upper, b.argmin, b.argmax, r.evaluations)

    return refine


def _coarse(model, inputs, levels) -> list[Cut]:  # type: ignore[no-untyped-def]
    r = propagate(model, inputs, levels, method="vertex")
    return [
        Cut(b.alpha, b.lower, b.upper, b.argmin, b.argmax, b.evaluations) for b in r.bounds["y"]
    ]


def _pi_greater(c: float) -> float:
    """Closed form Π(Y > c) for the triangular Y = (Y_L, Y_P, Y_U)."""
    if c < Y_P:
        return 1.0
    if c >= Y_U:
        return 0.0
    return (Y_U - c) / (Y_U - Y_P)


def _n_greater(c: float) -> float:
    """Closed form N(Y > c) = 1 − Π(Y ≤ c)."""
    if c >= Y_P:
        return 0.0
    if c <= Y_L:
        return 1.0
    return 1.0 - (c - Y_L) / (Y_P - Y_L)


SEARCHES = ["bisection", "interpolation"]


@pytest.mark.parametrize("search", SEARCHES)
@pytest.mark.parametrize("c", [0.5, 1.7, 2.6, 3.0, 3.9, 4.8, 5.6])
def test_sum_of_triangulars_upper_limit_matches_closed_form(c: float, search: str) -> None:
    inputs = {"x1": X1, "x2": X2}
    calls: list[float] = []
    ex = exceedance(
        Limit(upper=c),
        _coarse(_sum_model, inputs, [0.0, 0.5, 1.0]),
        _propagated_refiner(_sum_model, inputs, calls),
        tolerance=1e-3,
        search=search,
    )
    assert ex.possibility == pytest.approx(_pi_greater(c), abs=1e-3)
    assert ex.necessity == pytest.approx(_n_greater(c), abs=1e-3)
    if 0.0 < _pi_greater(c) < 1.0:
        assert ex.alpha_bracket is not None
        lo, hi = ex.alpha_bracket
        assert hi - lo <= 1e-3 and lo <= _pi_greater(c) + 1e-9 <= hi + 2e-9
        assert ex.refinements == len(calls) > 0 and ex.evaluations > 0
        # The scenario reaches beyond the limit: both inputs near the top of their cut.
        assert ex.scenario is not None
        assert ex.scenario["x1"] + ex.scenario["x2"] > c
        assert ex.side == "upper"
    if _pi_greater(c) == 0.0:
        assert ex.alpha_star is None and ex.scenario is None


@pytest.mark.parametrize("search", SEARCHES)
@pytest.mark.parametrize("c", [0.9, 1.5, 2.5, 3.5])
def test_lower_limit_is_the_mirror(c: float, search: str) -> None:
    """Π(Y < c) = μ(c) on the rising side, N(Y < c) = 1 − Π(Y ≥ c)."""
    inputs = {"x1": X1, "x2": X2}
    ex = exceedance(
        Limit(lower=c),
        _coarse(_sum_model, inputs, [0.0, 1.0]),
        _propagated_refiner(_sum_model, inputs, []),
        search=search,
    )
    pi = 1.0 if c > Y_P else (0.0 if c <= Y_L else (c - Y_L) / (Y_P - Y_L))
    n = 0.0 if c <= Y_P else (1.0 if c >= Y_U else 1.0 - (Y_U - c) / (Y_U - Y_P))
    assert ex.possibility == pytest.approx(pi, abs=1e-3)
    assert ex.necessity == pytest.approx(n, abs=1e-3)


def test_two_sided_limit_beyond_the_whole_support_is_necessary() -> None:
    inputs = {"x1": X1, "x2": X2}
    ex = exceedance(
        Limit(lower=-2.0, upper=0.5),
        _coarse(_sum_model, inputs, [0.0, 1.0]),
        _propagated_refiner(_sum_model, inputs, []),
    )
    assert ex.possibility == 1.0 and ex.necessity == 1.0
    assert all(m < 0 for _, m in ex.margins)


def test_non_monotone_alpha_star_between_levels() -> None:
    """y = −(x − 0.3)², x triangular (0, 0.5, 1): upper(α) = 0 for α ≤ 0.6, −(0.5α − 0.3)² above.
    For U = −0.01 the cut exceeds while 0.5α − 0.3 < 0.1, so α* = 0.8, between the levels 0.5, 1."""
    x = {"x": Triangular(0.0, 0.5, 1.0)}

    def model(b: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        return {"y": -((b["x"] - 0.3) ** 2)}

    coarse = _coarse(model, x, [0.0, 0.5, 1.0])
    # The vertex method is wrong here (interior maximum), so use exact coarse cuts.
    exact = []
    for a in (0.0, 0.5, 1.0):
        lo_x, hi_x = 0.5 * a, 1.0 - 0.5 * a
        up = 0.0 if lo_x <= 0.3 else -((lo_x - 0.3) ** 2)
        low = -max((lo_x - 0.3) ** 2, (hi_x - 0.3) ** 2)
        exact.append(Cut(a, low, up))
    assert coarse[1].upper < exact[1].upper  # the vertex hull misses the interior maximum
    for search in SEARCHES:
        ex = exceedance(Limit(upper=-0.01), exact, _propagated_refiner(model, x, []), search=search)
        assert ex.possibility == pytest.approx(0.8, abs=1e-3)
    assert ex.scenario is not None and -((ex.scenario["x"] - 0.3) ** 2) > -0.01


def test_monotone_alpha_star_equals_independent_bisection() -> None:
    """y = 6.4·x1·x2 on a positive box is monotone: the α-cut upper end is the vertex formula
    6.4·hi1(α)·hi2(α); α* for U is that formula's root, bisected here independently."""
    x1, x2 = Triangular(0.4, 0.6, 0.9), Triangular(0.1, 0.5, 0.9)

    def model(b: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        return {"y": 6.4 * b["x1"] * b["x2"]}

    inputs = {"x1": x1, "x2": x2}
    U = 3.6

    def f(a: float) -> float:
        return 6.4 * x1.cut(a)[1] * x2.cut(a)[1] - U

    lo, hi = 0.0, 1.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if f(mid) > 0 else (lo, mid)
    for search in SEARCHES:
        ex = exceedance(
            Limit(upper=U),
            _coarse(model, inputs, [0.0, 0.5, 1.0]),
            _propagated_refiner(model, inputs, []),
            search=search,
        )
        assert ex.possibility == pytest.approx(lo, abs=1e-3)
        assert ex.alpha_bracket is not None
        assert ex.alpha_bracket[1] - ex.alpha_bracket[0] <= 1e-3


def _exact_refiner(
    upper: Callable[[float], float], calls: list[float]
) -> Callable[[float, Cut | None, Cut | None], Cut]:
    def refine(alpha: float, outer: Cut | None, inner: Cut | None) -> Cut:
        calls.append(alpha)
        return Cut(alpha, 0.0, upper(alpha))

    return refine


@pytest.mark.parametrize("limit", [1.3, 2.05, 3.7])
def test_interpolation_needs_fewer_refinements_on_a_linear_bound(limit: float) -> None:
    """upper(α) = 4 − 3α (a cut of a triangular input through y = x): α* = (4 − U)/3. Bisection
    needs ⌈log2(0.5/1e-3)⌉ = 9 refinements from the levels (0, 0.5, 1); the interpolation search
    closes the bracket around the line's root in two."""
    exact = (4.0 - limit) / 3.0
    counts = {}
    for search in SEARCHES:
        calls: list[float] = []
        ex = exceedance(
            Limit(upper=limit),
            [Cut(a, 0.0, 4.0 - 3.0 * a) for a in (0.0, 0.5, 1.0)],
            _exact_refiner(lambda a: 4.0 - 3.0 * a, calls),
            search=search,
        )
        assert ex.alpha_bracket is not None
        lo, hi = ex.alpha_bracket
        assert hi - lo <= 1e-3 and lo <= exact <= hi
        assert ex.possibility == pytest.approx(exact, abs=5e-4)
        counts[search] = ex.refinements
    assert counts["bisection"] == 9
    assert counts["interpolation"] == 2


def test_interpolation_is_safeguarded_on_a_steep_bound() -> None:
    """A bound that jumps (upper(α) = 10 below α = 0.731, 1 above): the straight line misleads
    every step, and the bisection steps in between still bring the bracket down within about
    twice bisection's count."""
    calls: list[float] = []

    def jump(a: float) -> float:
        return 10.0 if a < 0.731 else 1.0

    ex = exceedance(
        Limit(upper=5.0),
        [Cut(0.0, 0.0, 10.0), Cut(1.0, 0.0, 1.0)],
        _exact_refiner(jump, calls),
        search="interpolation",
    )
    assert ex.alpha_bracket is not None
    lo, hi = ex.alpha_bracket
    assert hi - lo <= 1e-3 and lo < 0.731 <= hi
    assert ex.refinements <= 2 * 10 + 2


def test_unknown_search_is_refused() -> None:
    with pytest.raises(ValueError, match="search must be"):
        exceedance(Limit(upper=1.0), [Cut(0.0, 0.0, 2.0)], search="golden")


def test_without_refiner_reads_the_levels() -> None:
    cuts = [Cut(0.0, 0.0, 10.0), Cut(0.5, 2.0, 8.0), Cut(1.0, 4.0, 6.0)]
    ex = exceedance(Limit(upper=7.0), cuts)
    assert ex.alpha_bracket == (0.5, 1.0) and ex.possibility == pytest.approx(0.75)
    assert ex.refinements == 0
    assert [a for a, _ in ex.margins] == [0.0, 0.5, 1.0]
    assert [m for _, m in ex.margins] == [-3.0, -1.0, 1.0]


def test_refined_cuts_are_nested() -> None:
    """A refiner returning a cut wider than its outer neighbour or narrower than its inner one is
    clipped, so the predicate stays monotone."""
    cuts = [Cut(0.0, 0.0, 10.0), Cut(1.0, 4.0, 6.0)]

    def wild(alpha: float, outer: Cut | None, inner: Cut | None) -> Cut:
        return Cut(alpha, -5.0, 5.0 if alpha > 0.5 else 20.0)

    ex = exceedance(Limit(upper=7.0), cuts, wild)
    for c in ex.cuts:
        assert 0.0 <= c.lower <= 4.0 and 6.0 <= c.upper <= 10.0
    assert ex.possibility == pytest.approx(0.5, abs=1e-3)


def test_bad_limits() -> None:
    with pytest.raises(ValueError, match="lower or an upper"):
        Limit()
    with pytest.raises(ValueError, match="above upper"):
        Limit(lower=2.0, upper=1.0)
    with pytest.raises(ValueError, match="finite"):
        Limit(upper=math.nan)
    with pytest.raises(ValueError, match="at least one"):
        exceedance(Limit(upper=1.0), [])


def test_influence_shares_of_a_linear_model() -> None:
    """y = a·x1 + b·x2: fixing x_i at its peak removes |coef|·w_i of the width."""
    a, b = 3.0, -0.5
    x1, x2 = Triangular(1.0, 2.0, 3.0), Triangular(-4.0, 0.0, 4.0)

    def model(batch: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        return {"y": a * batch["x1"] + b * batch["x2"]}

    full = propagate(model, {"x1": x1, "x2": x2}, [0.0], method="vertex").bounds["y"][0]
    fixed = {}
    for name, other in (("x1", "x2"), ("x2", "x1")):
        peak = {"x1": Triangular(2.0, 2.0, 2.0), "x2": Triangular(0.0, 0.0, 0.0)}[name]
        ins = {name: peak, other: {"x1": x1, "x2": x2}[other]}
        r = propagate(model, ins, [0.0], method="vertex").bounds["y"][0]
        fixed[name] = (r.lower, r.upper)
    shares = influence_shares((full.lower, full.upper), fixed)
    w1, w2 = abs(a) * 2.0, abs(b) * 8.0
    assert shares["x1"] == pytest.approx(w1 / (w1 + w2))
    assert shares["x2"] == pytest.approx(w2 / (w1 + w2))
    assert influence_shares((1.0, 1.0), {"x": (1.0, 1.0)}) == {"x": 0.0}


def test_driving_ends() -> None:
    box = {"m1": (280.0, 340.0), "k2": (1.5e5, 1.5e5), "G0": (1e-4, 5e-4)}
    ends = driving_ends({"m1": 280.0, "k2": 1.5e5, "G0": 3e-4}, box)
    assert ends == {"m1": "lower", "k2": "fixed", "G0": "interior"}
    assert driving_ends({"m1": 340.0, "k2": 1.5e5, "G0": 5e-4}, box)["G0"] == "upper"


def test_vertex_influence_of_a_linear_model_and_a_product() -> None:
    """Corner gains: |a_i|·w_i for a linear model; for z = x1·x2 on [1, 3] × [2, 4] the mean end
    effect of x1 is 2·mean(x2 corners) = 2·3 = 6 and of x2 is 2·mean(x1 corners) = 2·2 = 4."""
    V = box_vertices([1.0, -4.0, 5.0], [3.0, 4.0, 5.0])
    z = 3.0 * V[:, 0] - 0.5 * V[:, 1]
    s = vertex_influence_shares(V, z, ["a", "b", "c"])
    assert s["a"] == pytest.approx(6.0 / 10.0) and s["b"] == pytest.approx(4.0 / 10.0)
    assert s["c"] == 0.0
    V2 = box_vertices([1.0, 2.0], [3.0, 4.0])
    s2 = vertex_influence_shares(V2, V2[:, 0] * V2[:, 1], ["x1", "x2"])
    assert s2["x1"] == pytest.approx(0.6) and s2["x2"] == pytest.approx(0.4)
    with pytest.raises(ValueError, match="one name per column"):
        vertex_influence_shares(V2, V2[:, 0], ["x1"])
