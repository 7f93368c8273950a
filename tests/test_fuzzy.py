"""Fuzzy numbers: analytic cuts, membership, nesting."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from app.engine.fuzzy import Crisp, CutsTable, Trapezoidal, Triangular, alpha_box


def test_triangular_cuts_are_the_analytic_lines() -> None:
    t = Triangular(280.35, 311.5, 342.65)
    assert t.cut(0.0) == (280.35, 342.65)
    assert t.cut(1.0) == (311.5, 311.5)
    lo, hi = t.cut(0.5)
    assert lo == pytest.approx(0.5 * (280.35 + 311.5), rel=1e-15)
    assert hi == pytest.approx(0.5 * (311.5 + 342.65), rel=1e-15)
    assert t.peak == 311.5


def test_trapezoidal_cuts_membership_and_core() -> None:
    z = Trapezoidal(0.375, 0.625, 0.75, 0.875)
    assert z.cut(0.5) == pytest.approx((0.5, 0.8125))
    assert z.core == (0.625, 0.75)
    assert z.peak == pytest.approx(0.6875)
    mu = z.membership([0.3, 0.375, 0.5, 0.7, 0.8125, 0.875, 1.0])
    np.testing.assert_allclose(mu, [0, 0, 0.5, 1, 0.5, 0, 0], atol=1e-15)


def test_crisp_is_a_point_at_every_level() -> None:
    c = Crisp(28.0)
    assert c.cut(0.0) == c.cut(0.7) == (28.0, 28.0)
    assert c.is_crisp and not Triangular(1, 2, 3).is_crisp


def test_cuts_table_interpolates_and_inverts() -> None:
    table = CutsTable((0.0, 0.5, 1.0), (1.0, 2.0, 2.5), (6.0, 4.0, 3.0))
    assert table.cut(0.25) == pytest.approx((1.5, 5.0))
    assert table.cut(1.0) == (2.5, 3.0)
    np.testing.assert_allclose(
        table.membership([1.5, 2.0, 2.75, 5.0, 4.0, 7.0]), [0.25, 0.5, 1.0, 0.25, 0.5, 0.0]
    )


@pytest.mark.parametrize(
    "args, match",
    [
        ((0.0, 1.0), "at least two"),
        (((0.0, 1.0), (1.0, 0.5), (2.0, 2.0)), "nested"),
        (((0.1, 1.0), (1.0, 1.0), (2.0, 2.0)), "strictly"),
        (((0.0, 1.0), (3.0, 1.0), (2.0, 2.0)), "lower <= upper"),
    ],
)
def test_cuts_table_rejects_bad_tables(args: tuple, match: str) -> None:
    if len(args) == 2:
        with pytest.raises(ValueError, match=match):
            CutsTable((0.0,), (1.0,), (2.0,))
        return
    with pytest.raises(ValueError, match=match):
        CutsTable(*args)


def test_bad_numbers_are_rejected() -> None:
    with pytest.raises(ValueError, match="lower <= core"):
        Trapezoidal(1.0, 0.5, 2.0, 3.0)
    with pytest.raises(ValueError, match="finite"):
        Triangular(0.0, math.nan, 1.0)
    with pytest.raises(ValueError, match="alpha"):
        Triangular(0, 1, 2).cut(1.5)


def test_alpha_box() -> None:
    lo, hi = alpha_box([Triangular(0, 1, 2), Crisp(5.0)], 0.5)
    np.testing.assert_array_equal(lo, [0.5, 5.0])
    np.testing.assert_array_equal(hi, [1.5, 5.0])


# no subnormal floats: a support 5e-324 wide has no relative precision left for a membership
ordered = st.lists(
    st.floats(-1e6, 1e6, allow_nan=False, allow_infinity=False, allow_subnormal=False),
    min_size=4,
    max_size=4,
).map(sorted)


@given(ordered, st.lists(st.floats(0, 1), min_size=2, max_size=8))
def test_cuts_are_nested_and_membership_agrees(v: list[float], alphas: list[float]) -> None:
    z = Trapezoidal(*v)
    alphas = sorted(alphas)
    cuts = z.cuts(alphas)
    assert np.all(cuts[:, 0] <= cuts[:, 1])
    assert np.all(np.diff(cuts[:, 0]) >= 0) and np.all(np.diff(cuts[:, 1]) <= 0)
    # rounding the cut's ends (a few ulps of the values) moves the membership by that over the
    # flank's width: up to 1 on a flank an ulp wide (0, 0, 999999.9999999999, 1e6 at α = 0.5)
    ulps = 4.0 * float(np.spacing(max(abs(x) for x in v)))
    tol_lo = 1e-6 + (ulps / (v[1] - v[0]) if v[1] > v[0] else 0.0)
    tol_hi = 1e-6 + (ulps / (v[3] - v[2]) if v[3] > v[2] else 0.0)
    for a, (lo, hi) in zip(alphas, cuts, strict=True):
        # The membership at a cut's ends is at least α (up to rounding).
        mu_lo, mu_hi = z.membership([lo, hi])
        assert mu_lo >= a - tol_lo and mu_hi >= a - tol_hi
    table = CutsTable.from_fuzzy(z, alphas)
    for a in alphas:
        np.testing.assert_allclose(table.cut(a), z.cut(a), rtol=1e-9, atol=1e-9)


def test_cuts_table_membership_with_plateaus() -> None:
    table = CutsTable((0.0, 0.5, 1.0), (0.0, 0.0, 1.0), (3.0, 2.0, 2.0))
    assert table.cut(0.5) == (0.0, 2.0)
    np.testing.assert_allclose(
        table.membership([0.0, 0.5, 2.5, 3.0, 2.0, -1.0]), [0.5, 0.75, 0.25, 0.0, 1.0, 0.0]
    )
