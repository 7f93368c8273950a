"""Running per-sample extremes over a stream of simulations, with the index of the row attaining
each: the fold of the time-domain envelopes (:class:`app.analysis.envelopes.LevelEnvelope`).

One compiled pass per output and side, without the GIL (the analysis folds each model call's
envelopes while the other part thread simulates) and without the boolean-mask temporaries of
the numpy form it replaces; the values and indices are the same bit for bit: a sample's extreme
is replaced only where the new value is strictly beyond it (NaN never replaces, the first row
attaining a tie is kept).
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

__all__ = ["fold_extremes"]


@njit(cache=True, nogil=True)
def fold_extremes(
    lower: NDArray[np.float64],
    lower_idx: NDArray[np.int64],
    upper: NDArray[np.float64],
    upper_idx: NDArray[np.int64],
    lo: NDArray[np.float64],
    hi: NDArray[np.float64],
    lo_idx: NDArray[np.int64],
    hi_idx: NDArray[np.int64],
    offset: int,
) -> None:  # pragma: no cover - compiled
    """Fold one batch's per-sample minima ``lo`` (attained by rows ``lo_idx``) and maxima ``hi``
    (rows ``hi_idx``) into the running ``lower``/``upper`` and their row indices, the batch's
    rows numbered from ``offset``; every array of the same length ``N``."""
    for k in range(lower.shape[0]):
        if lo[k] < lower[k]:
            lower[k] = lo[k]
            lower_idx[k] = lo_idx[k] + offset
        if hi[k] > upper[k]:
            upper[k] = hi[k]
            upper_idx[k] = hi_idx[k] + offset
