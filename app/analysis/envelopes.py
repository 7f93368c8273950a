"""Per-time-step envelopes of the outputs over the points simulated at one α-level."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from app.analysis.part_results import EncodedArray, EnvelopeDoc
from app.engine.extremes import Extremes, fold_extremes
from app.engine.simulate import SimulationResult

__all__ = ["LevelEnvelope"]


@dataclass
class LevelEnvelope:
    """Per-time-step extremes over the points simulated so far at one α-level.

    ``lower``/``upper`` have shape ``(n_outputs, N)``; ``lower_idx``/``upper_idx`` (same shape)
    index the rows of :meth:`table` (the input points seen, ``(P, d)``) that attain each value,
    so an update costs O(N) and not O(N·d). Ties keep the earlier point, so merging is
    deterministic and associative. ``count`` is the number of points simulated.
    """

    lower: NDArray[np.float64]
    upper: NDArray[np.float64]
    lower_idx: NDArray[np.int64]
    upper_idx: NDArray[np.int64]
    d: int
    chunks: list[NDArray[np.float64]] = field(default_factory=list)
    n_rows: int = 0
    count: int = 0

    @classmethod
    def empty(cls, n_outputs: int, n_steps: int, d: int) -> LevelEnvelope:
        return cls(
            np.full((n_outputs, n_steps), np.inf),
            np.full((n_outputs, n_steps), -np.inf),
            np.zeros((n_outputs, n_steps), dtype=np.int64),
            np.zeros((n_outputs, n_steps), dtype=np.int64),
            d,
        )

    def table(self) -> NDArray[np.float64]:
        """Every point recorded, ``(P, d)`` (the rows the indices refer to)."""
        if len(self.chunks) != 1:
            self.chunks = [np.concatenate(self.chunks) if self.chunks else np.zeros((1, self.d))]
        return self.chunks[0]

    def points(self, side: str, i: int) -> NDArray[np.float64]:
        """The input points attaining the ``side`` ("lower"/"upper") bound of output ``i``."""
        return self.table()[self.lower_idx[i] if side == "lower" else self.upper_idx[i]]

    def _append(self, points: NDArray[np.float64]) -> int:
        offset = self.n_rows
        self.chunks.append(points)
        self.n_rows += points.shape[0]
        return offset

    def add_simulation(
        self, res: SimulationResult, outputs: Sequence[str], points: NDArray[np.float64]
    ) -> None:
        emin, emax = res.envelope_min, res.envelope_max
        amin, amax = res.envelope_argmin, res.envelope_argmax
        if emin is None or emax is None or amin is None or amax is None:
            raise ValueError("the simulation was run without envelope=True")
        offset = self._append(np.array(points, dtype=np.float64))
        for i, name in enumerate(outputs):
            self._update(i, (emin[name], amin[name], emax[name], amax[name]), offset)
        self.count += points.shape[0]

    def _update(self, i: int, batch: Extremes, offset: int) -> None:
        """Output ``i``'s extremes widened by a batch's (its rows numbered from ``offset``)."""
        running = (self.lower[i], self.lower_idx[i], self.upper[i], self.upper_idx[i])
        fold_extremes(running, batch, offset)

    def merge(self, other: LevelEnvelope) -> None:
        offset = self._append(other.table())
        for i in range(self.lower.shape[0]):
            batch = (other.lower[i], other.lower_idx[i], other.upper[i], other.upper_idx[i])
            self._update(i, batch, offset)
        self.count += other.count

    def copy(self) -> LevelEnvelope:
        return LevelEnvelope(
            self.lower.copy(),
            self.upper.copy(),
            self.lower_idx.copy(),
            self.upper_idx.copy(),
            self.d,
            list(self.chunks),
            self.n_rows,
            self.count,
        )

    def to_doc(self) -> EnvelopeDoc:
        """The extremes and the points attaining them, ``(n_outputs, N, d)`` each side."""
        table = self.table()
        return EnvelopeDoc(
            lower=EncodedArray.of(self.lower),
            upper=EncodedArray.of(self.upper),
            lower_at=EncodedArray.of(table[self.lower_idx]),
            upper_at=EncodedArray.of(table[self.upper_idx]),
            count=self.count,
        )

    @classmethod
    def from_doc(cls, doc: EnvelopeDoc) -> LevelEnvelope:
        lower, upper = doc.lower.array(), doc.upper.array()
        lower_at, upper_at = doc.lower_at.array(), doc.upper_at.array()
        n_out, n, d = lower_at.shape
        k = n_out * n
        idx = np.arange(k, dtype=np.int64).reshape(n_out, n)
        table = np.concatenate([lower_at.reshape(k, d), upper_at.reshape(k, d)])
        return cls(lower, upper, idx, idx + k, d, [table], 2 * k, int(doc.count))
