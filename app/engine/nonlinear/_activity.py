"""When the nonlinear elements act: the intervals of time a simulated quarter car spends on its
bump stop, on its rebound stop and off the road (lift-off), from its histories.

Each state has a switching function ``g`` of the histories, positive exactly at the samples in
the state, by the same criteria as the kernel's counts (:data:`._simulate.FRACTIONS`):

* ``airborne``: ``g = k2·(z2 − ξ) − W`` (``road_holding`` ``z2 − ξ``, ``W = (m1 + m2)·g``): the
  contact force before the tire's clip is negative; with the unilateral tire the wheel is off
  the road, with the linear tire it pulls;
* ``bump_stop``: ``g = −s − clearance`` (``working_space`` ``s = z1 − z2``: compressed past the
  bump stop's clearance);
* ``rebound_stop``: ``g = s − clearance`` (extended past the rebound stop's).

An interval runs over consecutive samples in the state; its ends are the zero crossings of ``g``
by linear interpolation between the last sample out of and the first sample in the state (the
record's ends where it starts or ends in the state), so its duration does not round to the
sample interval.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Final

import numpy as np
from numpy.typing import ArrayLike, NDArray

from app.engine.nonlinear._elements import Elements

__all__ = ["ACTIVE_STATES", "active_intervals", "activity_gaps"]

FloatArray = NDArray[np.float64]

#: The states whose intervals :func:`activity_gaps` gives, in this order.
ACTIVE_STATES: Final[tuple[str, ...]] = ("airborne", "bump_stop", "rebound_stop")


def activity_gaps(
    elements: Elements,
    histories: Mapping[str, ArrayLike],
    static_load: ArrayLike,
    k2: ArrayLike,
) -> dict[str, FloatArray]:
    """The switching functions (module docstring) ``(B, N)`` of the states the elements have:
    ``airborne`` always (the tire's contact), each stop that is present. ``histories`` holds
    ``working_space`` [m] and ``road_holding`` [m] ``(B, N)``; ``static_load`` ``W`` [N] and
    ``k2`` [N/m] are scalars or ``(B,)``; the stops' clearances are the elements'."""
    ws = np.atleast_2d(np.asarray(histories["working_space"], dtype=np.float64))
    rh = np.atleast_2d(np.asarray(histories["road_holding"], dtype=np.float64))

    def col(a: ArrayLike) -> FloatArray:
        return np.asarray(a, dtype=np.float64).reshape(-1, 1)

    out = {"airborne": col(k2) * rh - col(static_load)}
    if elements.bump_stop is not None:
        out["bump_stop"] = -ws - col(elements.bump_stop.clearance)
    if elements.rebound_stop is not None:
        out["rebound_stop"] = ws - col(elements.rebound_stop.clearance)
    return out


def active_intervals(gap: ArrayLike, dt: float) -> list[tuple[float, float]]:
    """The intervals ``[(t_start, t_end), ...]`` [s] in which the switching function ``gap``
    (N,), sampled at ``t_k = k·dt``, is positive (module docstring), in time order."""
    g = np.asarray(gap, dtype=np.float64).reshape(-1)
    on = g > 0.0
    if not on.any():
        return []
    edges = np.diff(on.astype(np.int8))
    starts = np.flatnonzero(edges == 1) + 1  # first sample in the state
    ends = np.flatnonzero(edges == -1)  # last sample in the state
    if on[0]:
        starts = np.concatenate([[0], starts])
    if on[-1]:
        ends = np.concatenate([ends, [g.size - 1]])
    out: list[tuple[float, float]] = []
    for k0, k1 in zip(starts.tolist(), ends.tolist(), strict=True):
        t0 = 0.0 if k0 == 0 else (k0 - 1 + (-g[k0 - 1]) / (g[k0] - g[k0 - 1])) * dt
        t1 = (g.size - 1) * dt if k1 == g.size - 1 else (k1 + g[k1] / (g[k1] - g[k1 + 1])) * dt
        out.append((float(t0), float(t1)))
    return out
