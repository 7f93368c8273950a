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

__all__ = ["Extremes", "fold_extremes"]

Extremes = tuple[NDArray[np.float64], NDArray[np.int64], NDArray[np.float64], NDArray[np.int64]]
"""Per-sample ``(minimum, row attaining it, maximum, row attaining it)``, each of length ``N``."""


@njit(cache=True, nogil=True)
def fold_extremes(running: Extremes, batch: Extremes, offset: int) -> None:  # pragma: no cover
    """Fold one batch's extremes (its rows numbered from ``offset``) into the ``running`` ones,
    in place."""
    lower, lower_idx, upper, upper_idx = running
    lo, lo_idx, hi, hi_idx = batch
    for k in range(lower.shape[0]):
        if lo[k] < lower[k]:
            lower[k] = lo[k]
            lower_idx[k] = lo_idx[k] + offset
        if hi[k] > upper[k]:
            upper[k] = hi[k]
            upper_idx[k] = hi_idx[k] + offset
