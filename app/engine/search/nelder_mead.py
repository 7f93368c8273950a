"""Bounded Nelder–Mead as a generator: scipy's ``minimize(method="Nelder-Mead", bounds=...)``
step for step, without a thread and without importing :mod:`scipy.optimize`.

:class:`~app.engine.search.PolishSearch` polishes in ask/tell form. Driving scipy's minimizer
for that needs a worker thread per polish (its objective blocks until the driver has the value)
and ``import scipy.optimize`` (~0.35 s): for a spectral analysis, whose model calls cost
microseconds, those thread hand-offs under the GIL and that import were a third of the run.

:func:`nelder_mead` is the body of scipy's ``_minimize_neldermead`` (scipy 1.11–1.17, with
``bounds``, an ``initial_simplex``, ``maxfev`` set and ``maxiter`` not, ``adaptive=False``, no
callback) with each objective call turned into ``value = yield point``: the same operations on
the same arrays in the same order, so the points it asks for and the minimum it ends on are
bitwise scipy's (``tests/test_search.py`` runs both on the same objectives and compares every
point). The generator returns scipy's ``res.message``.
"""

from __future__ import annotations

from collections.abc import Generator

import numpy as np
from numpy.typing import ArrayLike

from app.engine.search.protocol import FloatArray

__all__ = ["MESSAGES", "nelder_mead"]

MESSAGES = {
    "success": "Optimization terminated successfully.",
    "maxfev": "Maximum number of function evaluations has been exceeded.",
}
"""scipy's ``_status_message`` texts that Nelder–Mead can end with (``maxiter`` is not set)."""


class _MaxFuncCallError(Exception):
    """scipy's ``_MaxFuncCallError``: the ``maxfev`` budget is spent."""


def _by_value(sim: FloatArray, fsim: FloatArray) -> tuple[FloatArray, FloatArray]:
    """scipy's sort of the simplex: the vertices and their values in increasing order of value
    (``np.argsort``'s default kind, then ``np.take`` of each by the same indices)."""
    ind = np.argsort(fsim)
    return np.take(sim, ind, 0), np.take(fsim, ind, 0)


def nelder_mead(
    initial_simplex: ArrayLike,
    lower: ArrayLike,
    upper: ArrayLike,
    *,
    xatol: float,
    fatol: float,
    maxfev: int,
) -> Generator[FloatArray, float, str]:
    """Minimize by bounded Nelder–Mead: yields each point to evaluate (a fresh ``(d,)`` array),
    is sent its objective value (a float), returns the termination message (:data:`MESSAGES`).

    ``initial_simplex`` is ``(d + 1, d)``; ``lower``/``upper`` the ``(d,)`` bounds. ``maxfev``
    counts every call, the simplex's first vertex included (as scipy's does)."""
    rho, chi, psi, sigma = 1, 2, 0.5, 0.5
    lower_bound = np.asarray(lower, dtype=np.float64)
    upper_bound = np.asarray(upper, dtype=np.float64)
    sim = np.atleast_2d(initial_simplex).copy()
    dtype = sim.dtype if np.issubdtype(sim.dtype, np.inexact) else np.float64
    sim = np.asarray(sim, dtype=dtype)
    if sim.ndim != 2 or sim.shape[0] != sim.shape[1] + 1:
        raise ValueError("`initial_simplex` should be an array of shape (N+1,N)")
    n = sim.shape[1]
    maxfun = maxfev

    # reflect vertices above the upper bound into the interior, then clip
    msk = sim > upper_bound
    sim = np.where(msk, 2 * upper_bound - sim, sim)
    sim = np.clip(sim, lower_bound, upper_bound)

    one2np1 = list(range(1, n + 1))
    fsim = np.full((n + 1,), np.inf, dtype=float)
    ncalls = [0]

    def func(x: FloatArray) -> Generator[FloatArray, float, float]:
        if ncalls[0] >= maxfun:
            raise _MaxFuncCallError("Too many function calls")
        ncalls[0] += 1
        fx = yield np.copy(x)
        return float(fx)

    try:
        for k in range(n + 1):
            fsim[k] = yield from func(sim[k])
    except _MaxFuncCallError:
        pass
    # twice, as scipy does (argsort's default kind is not stable: the second may reorder ties)
    sim, fsim = _by_value(sim, fsim)
    sim, fsim = _by_value(sim, fsim)

    while ncalls[0] < maxfun:
        try:
            if (
                np.max(np.ravel(np.abs(sim[1:] - sim[0]))) <= xatol
                and np.max(np.abs(fsim[0] - fsim[1:])) <= fatol
            ):
                break

            xbar = np.add.reduce(sim[:-1], 0) / n
            xr = (1 + rho) * xbar - rho * sim[-1]
            xr = np.clip(xr, lower_bound, upper_bound)
            fxr = yield from func(xr)
            doshrink = 0

            if fxr < fsim[0]:
                xe = (1 + rho * chi) * xbar - rho * chi * sim[-1]
                xe = np.clip(xe, lower_bound, upper_bound)
                fxe = yield from func(xe)
                if fxe < fxr:
                    sim[-1] = xe
                    fsim[-1] = fxe
                else:
                    sim[-1] = xr
                    fsim[-1] = fxr
            elif fxr < fsim[-2]:
                sim[-1] = xr
                fsim[-1] = fxr
            else:
                if fxr < fsim[-1]:
                    # outside contraction
                    xc = (1 + psi * rho) * xbar - psi * rho * sim[-1]
                    xc = np.clip(xc, lower_bound, upper_bound)
                    fxc = yield from func(xc)
                    if fxc <= fxr:
                        sim[-1] = xc
                        fsim[-1] = fxc
                    else:
                        doshrink = 1
                else:
                    # inside contraction
                    xcc = (1 - psi) * xbar + psi * sim[-1]
                    xcc = np.clip(xcc, lower_bound, upper_bound)
                    fxcc = yield from func(xcc)
                    if fxcc < fsim[-1]:
                        sim[-1] = xcc
                        fsim[-1] = fxcc
                    else:
                        doshrink = 1
                if doshrink:
                    for j in one2np1:
                        sim[j] = sim[0] + sigma * (sim[j] - sim[0])
                        sim[j] = np.clip(sim[j], lower_bound, upper_bound)
                        fsim[j] = yield from func(sim[j])
        except _MaxFuncCallError:
            pass
        sim, fsim = _by_value(sim, fsim)

    return MESSAGES["maxfev"] if ncalls[0] >= maxfun else MESSAGES["success"]
