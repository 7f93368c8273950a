"""app.engine.extremes.fold_extremes: the running envelope fold, bit for bit the boolean-mask
numpy form (strictly beyond replaces; ties keep the first row; NaN never replaces)."""

from __future__ import annotations

import numpy as np

from app.engine.extremes import Extremes, fold_extremes


def _mask_fold(running: Extremes, batch: Extremes, offset: int) -> None:
    """The numpy form the compiled fold replaced."""
    lower, lower_idx, upper, upper_idx = running
    lo, lo_idx, hi, hi_idx = batch
    m = lo < lower
    lower[m] = lo[m]
    lower_idx[m] = lo_idx[m] + offset
    m = hi > upper
    upper[m] = hi[m]
    upper_idx[m] = hi_idx[m] + offset


def test_fold_equals_the_mask_form_with_ties_nan_and_infinities() -> None:
    rng = np.random.default_rng(7)
    N = 257
    pick = np.array([0.0, -0.0, 1.0, -1.0, np.inf, -np.inf, np.nan, 2.5])
    state_a: Extremes = (np.full(N, np.inf), np.full(N, -1), np.full(N, -np.inf), np.full(N, -1))
    state_b: Extremes = (
        state_a[0].copy(),
        state_a[1].copy(),
        state_a[2].copy(),
        state_a[3].copy(),
    )
    offset = 0
    for _ in range(40):
        lo = rng.choice(pick, N) if rng.random() < 0.5 else rng.normal(size=N)
        hi = rng.choice(pick, N) if rng.random() < 0.5 else rng.normal(size=N)
        rows = int(rng.integers(1, 20))
        lo_idx = rng.integers(0, rows, N)
        hi_idx = rng.integers(0, rows, N)
        fold_extremes(state_a, (lo, lo_idx, hi, hi_idx), offset)
        _mask_fold(state_b, (lo, lo_idx, hi, hi_idx), offset)
        offset += rows
    for a, b in zip(state_a, state_b, strict=True):
        assert a.tobytes() == b.tobytes()
    assert (state_a[1] >= 0).any() and (state_a[3] >= 0).any()
