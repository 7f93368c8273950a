"""Scrambled Sobol' points without importing ``scipy.stats``.

``scipy.stats.qmc.Sobol`` is the reference (its points are what the envelope pools and the design
search have always used), but ``import scipy.stats`` costs ~0.4-0.7 s, a fifth of a spectral
``fuzzyride run``, for a generator of a few thousand points. :func:`scrambled_sobol` reproduces
``qmc.Sobol(d, scramble=True, seed=seed).random_base2(m)`` bit for bit (its direction numbers,
Joe & Kuo's, read from the file scipy ships; the linear matrix scramble and digital shift drawn
from ``np.random.default_rng(seed)`` in the same order; the same Gray-code recurrence), and
``tests/test_sobol.py`` checks it against ``qmc.Sobol`` for many dimensions, seeds and sizes.
Where scipy's data file is missing or differs in layout, the points come from ``qmc.Sobol``
itself (the same numbers, only slower to import).
"""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

__all__ = ["scrambled_sobol"]

_BITS = 30
"""``qmc.Sobol``'s default number of bits (uint32 arithmetic)."""


@functools.cache
def _direction_data() -> tuple[NDArray[np.uint64], NDArray[np.uint64]] | None:
    """``(poly, vinit)`` of scipy's ``_sobol_direction_numbers.npz``, or None if absent."""
    import scipy  # the package alone (~10 ms), not scipy.stats

    path = Path(scipy.__file__).parent / "stats" / "_sobol_direction_numbers.npz"
    try:
        with np.load(path) as dns:
            poly = np.asarray(dns["poly"], dtype=np.uint64)
            vinit = np.asarray(dns["vinit"], dtype=np.uint64)
    except (OSError, KeyError, ValueError):
        return None
    if poly.ndim != 1 or vinit.ndim != 2 or vinit.shape[0] != poly.shape[0]:
        return None
    return poly, vinit


def _direction_numbers(
    d: int, poly: NDArray[np.uint64], vinit: NDArray[np.uint64]
) -> list[list[int]]:
    """The ``(d, bits)`` direction numbers before scrambling (scipy's ``_initialize_v``)."""
    bits = _BITS
    v = [[0] * bits for _ in range(d)]
    v[0] = [1] * bits
    for k in range(1, d):
        p = int(poly[k])
        m = p.bit_length() - 1
        row = v[k]
        for j in range(m):
            row[j] = int(vinit[k, j])
        for j in range(m, bits):
            new = row[j - m]
            pow2 = 1
            for i in range(m):
                pow2 <<= 1
                if (p >> (m - 1 - i)) & 1:
                    new ^= pow2 * row[j - i - 1]
            row[j] = new
    for j in range(bits):
        for k in range(d):
            v[k][bits - 1 - j] *= 1 << j
    return v


def _scramble(v: list[list[int]], ltm: NDArray[np.uint32]) -> list[list[int]]:
    """The direction numbers after the linear matrix scramble (scipy's ``_cscramble``): bit
    ``bits - 1 - p`` of the new ``v[k][j]`` is the parity of (row ``p`` of the lower-triangular
    ``ltm[k]`` with a unit diagonal, read as an integer with column 0 the highest bit) AND
    ``v[k][j]``."""
    bits = _BITS
    weights = 1 << np.arange(bits - 1, -1, -1, dtype=np.uint64)
    out = []
    for k, row in enumerate(v):
        lt = np.array(ltm[k], dtype=np.uint64)
        lt[np.arange(bits), np.arange(bits)] = 1
        masks = [int(x) for x in (lt * weights).sum(axis=1)]  # row p as an integer
        new_row = []
        for vkj in row:
            t = 0
            for p in range(bits):  # row p gives bit bits - 1 - p
                t = (t << 1) | (bin(masks[p] & vkj).count("1") & 1)
            new_row.append(t)
        out.append(new_row)
    return out


def _reference(d: int, seed: int, m: int) -> NDArray[np.float64]:
    from scipy.stats import qmc

    return np.asarray(qmc.Sobol(d, scramble=True, seed=seed).random_base2(m), dtype=np.float64)


def scrambled_sobol(d: int, seed: int, m: int) -> NDArray[np.float64]:
    """The first ``2**m`` points, shape ``(2**m, d)`` in ``[0, 1)``, of
    ``scipy.stats.qmc.Sobol(d, scramble=True, seed=seed)`` (``random_base2(m)``), bit for bit."""
    if d < 1 or m < 0 or m > _BITS:
        raise ValueError(f"need d >= 1 and 0 <= m <= {_BITS}, got d={d}, m={m}")
    data = _direction_data()
    if data is None or d > data[0].shape[0]:
        return _reference(d, seed, m)
    bits = _BITS
    rng = np.random.default_rng(seed)
    shift_bits = rng.integers(0, 2, size=(d, bits), dtype=np.uint32)
    ltm = np.tril(rng.integers(0, 2, size=(d, bits, bits), dtype=np.uint32))
    shift = [int(x) for x in shift_bits.astype(np.uint64) @ (1 << np.arange(bits, dtype=np.uint64))]
    v = np.array(_scramble(_direction_numbers(d, *data), ltm), dtype=np.uint32)  # (d, bits)
    n = 1 << m
    quasi = np.empty((n, d), dtype=np.uint32)
    quasi[0] = shift
    if n > 1:
        # Gray-code order: point i+1 = point i XOR v[:, c] with c the lowest zero bit of i
        j = np.arange(1, n, dtype=np.uint64)  # j = i + 1
        low0 = np.log2((j & (~j + np.uint64(1))).astype(np.float64)).astype(np.intp)
        steps = v[:, low0].T  # (n - 1, d)
        quasi[1:] = np.bitwise_xor.accumulate(steps, axis=0) ^ quasi[0]
    return quasi.astype(np.float64) * (1.0 / 2**bits)
