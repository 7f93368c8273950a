"""Running per-frequency extremes of the FRF gains ``|H_y(f)|²`` over a stream of parameter sets.

The FRF envelope of the fuzzy analysis: for each α-box, the lower and upper ``|H_y(f)|`` over every
point evaluated (a pool, the box vertices and every searched point). That is up to ~10⁵ points
× a few hundred frequencies per job, so the update is one fused, compiled loop (no ``(B, F)``
temporaries): :func:`update_gain_envelope`. The gains are the real-arithmetic forms of
:func:`app.engine.spectral.gain_squared` (same formulas, module docstring of
:mod:`app.engine.spectral`); ``tests/test_spectral_analysis.py`` checks them against it.

The response PSD ``S_y = |H_y|²·G_ξ`` needs no second pass: ``|H_y|²`` depends only on the model
parameters and ``G_ξ`` only on the road's, both are >= 0, and an α-box is a product of
intervals, so ``min_box S_y(f) = min_box |H_y(f)|² · min_box G_ξ(f)`` (likewise max) exactly.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from app.engine.quarter_car import OUTPUTS

__all__ = ["GainEnvelope", "update_gain_envelope"]

_MODEL = ("model.m1", "model.m2", "model.k1", "model.c1", "model.k2")


@njit(cache=True, nogil=True)
def _update(
    model: NDArray[np.float64],
    om2: NDArray[np.float64],
    lower: NDArray[np.float64],
    upper: NDArray[np.float64],
) -> None:  # pragma: no cover - compiled
    """Fold the gains of the ``B`` parameter sets ``model`` ``(5, B)`` (rows in the order of
    ``_MODEL``) at the squared angular frequencies ``om2`` ``(F,)`` into ``lower``/``upper``."""
    B = model.shape[1]
    F = om2.shape[0]
    for b in range(B):
        m1, m2, k1, c1, k2 = model[0, b], model[1, b], model[2, b], model[3, b], model[4, b]
        M = m1 + m2
        for j in range(F):
            x = om2[j]
            ci2 = c1 * c1 * x
            ar = k1 - m1 * x
            br = (k1 + k2) - m2 * x
            dr = ar * br - k1 * k1
            di = k2 - M * x
            om4_inv = (x * x) / (dr * dr + ci2 * di * di)
            t = M * k1 - (m1 * m2) * x
            rel2 = (t * t + M * M * ci2) * om4_inv
            g0 = k2 * k2 * (k1 * k1 + ci2) * om4_inv  # acceleration
            g1 = k2 * k2 * rel2  # tire_force
            g2 = (k2 * m1) ** 2 * om4_inv  # working_space
            g3 = rel2  # road_holding
            # widen each output's extremes (in the order of OUTPUTS)
            gains = (g0, g1, g2, g3)
            for o in range(4):
                if gains[o] < lower[o, j]:
                    lower[o, j] = gains[o]
                if gains[o] > upper[o, j]:
                    upper[o, j] = gains[o]


def update_gain_envelope(
    params: Mapping[str, ArrayLike],
    f: NDArray[np.float64],
    lower: NDArray[np.float64],
    upper: NDArray[np.float64],
) -> None:
    """Fold the ``|H_y(f)|²`` of a batch into ``lower``/``upper`` (in place), shape ``(4, F)`` in
    the order of :data:`app.engine.quarter_car.OUTPUTS`.

    ``params``: ``model.m1``, ``model.m2`` [kg], ``model.k1`` [N/m], ``model.c1`` [N s/m],
    ``model.k2`` [N/m], each scalar or ``(B,)``; ``f`` the frequencies [Hz], shape ``(F,)``.
    """
    cols = np.broadcast_arrays(*(np.atleast_1d(np.asarray(params[n], float)) for n in _MODEL))
    model = np.ascontiguousarray(np.stack(cols), dtype=np.float64)
    om2 = np.ascontiguousarray((2.0 * np.pi * np.asarray(f, dtype=np.float64)) ** 2)
    if lower.shape != (len(OUTPUTS), om2.size) or upper.shape != lower.shape:
        raise ValueError(f"lower/upper must have shape ({len(OUTPUTS)}, {om2.size})")
    _update(model, om2, lower, upper)


class GainEnvelope:
    """The running ``|H_y(f)|²`` extremes of every output over the points folded in so far, and
    the extremes of the road PSD ``G_ξ(f)`` over their road parameters.

    ``count`` is the number of points folded in. :meth:`merge` is the min/max of two envelopes.
    """

    def __init__(self, f: NDArray[np.float64]) -> None:
        self.f = np.asarray(f, dtype=np.float64)
        n = len(OUTPUTS)
        self.lower = np.full((n, self.f.size), np.inf)
        self.upper = np.full((n, self.f.size), -np.inf)
        self.road_lower = np.full(self.f.size, np.inf)
        self.road_upper = np.full(self.f.size, -np.inf)
        self.count = 0

    def add(self, params: Mapping[str, ArrayLike], road_psd: NDArray[np.float64]) -> None:
        """Fold in a batch: ``params`` as for :func:`update_gain_envelope`; ``road_psd`` the
        road's ``G_ξ(f)`` of the batch's distinct road parameter sets, shape ``(R, F)``."""
        update_gain_envelope(params, self.f, self.lower, self.upper)
        if road_psd.size:
            np.minimum(self.road_lower, road_psd.min(axis=0), out=self.road_lower)
            np.maximum(self.road_upper, road_psd.max(axis=0), out=self.road_upper)
        self.count += int(np.broadcast(*(np.atleast_1d(params[n]) for n in _MODEL)).shape[0])

    def merge(self, other: GainEnvelope) -> None:
        np.minimum(self.lower, other.lower, out=self.lower)
        np.maximum(self.upper, other.upper, out=self.upper)
        np.minimum(self.road_lower, other.road_lower, out=self.road_lower)
        np.maximum(self.road_upper, other.road_upper, out=self.road_upper)
        self.count += other.count

    def copy(self) -> GainEnvelope:
        new = GainEnvelope(self.f)
        new.lower, new.upper = self.lower.copy(), self.upper.copy()
        new.road_lower, new.road_upper = self.road_lower.copy(), self.road_upper.copy()
        new.count = self.count
        return new

    def frf(self, outputs: Sequence[str]) -> dict[str, tuple[NDArray[np.float64], ...]]:
        """Per output, ``(lower |H|, upper |H|)`` [output unit per m]."""
        return {
            o: (np.sqrt(self.lower[OUTPUTS.index(o)]), np.sqrt(self.upper[OUTPUTS.index(o)]))
            for o in outputs
        }

    def psd(self, outputs: Sequence[str]) -> dict[str, tuple[NDArray[np.float64], ...]]:
        """Per output, ``(lower S, upper S)`` [output unit²/Hz], by the product rule above."""
        return {
            o: (
                self.lower[OUTPUTS.index(o)] * self.road_lower,
                self.upper[OUTPUTS.index(o)] * self.road_upper,
            )
            for o in outputs
        }
