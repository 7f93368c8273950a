"""The nonlinear elements of the quarter car: tire, damper, bump and rebound stops.

Every element force is written in *hinge form*, the one representation the kernel evaluates::

    f(x) = a + s0·x + sum_i ds_i · max(0, x - e_i)

(a piecewise-linear function with knots ``e_i`` and slope changes ``ds_i``, extrapolated with its
end slopes), except the degressive damper, which is smooth on each side of ``v = 0``. Sign
conventions (the quarter car of :mod:`app.engine.quarter_car`, positions from static
equilibrium): working space ``s = z1 - z2`` (extension positive), relative velocity ``v = z1' -
z2'`` (rebound positive, compression negative). The suspension force ``F`` pushes the masses
together: ``m1 z1'' = -F``, ``m2 z2'' = F + (contact force - static load)``, with::

    F = k1·s + F_d(v) - F_bump(-s - clearance_bump) + F_rebound(s - clearance_rebound)

where ``F_bump``/``F_rebound`` are zero below zero penetration (the stop tables start at
``(0, 0)``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Final, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "ADAMS_STOP_TABLE",
    "Damper",
    "Elements",
    "Stop",
    "degressive_force",
    "hinge_form",
    "per_variant",
    "stop_knot_rows",
    "table_force",
]

FloatArray = NDArray[np.float64]

#: The bump/rebound stop table of the ADAMS/Car example that Project Chrono hard-codes as its
#: default stop map (``chrono_vehicle/ChSubsysDefs.cpp``, ``SpringForce::enable_stops``):
#: penetration [m], force [N]. 100 kN/m up to 10 mm, then progressively stiffer; the last segment
#: (50 to 60 mm, 11.25 MN/m) is the solid block, extrapolated with that slope.
ADAMS_STOP_TABLE: Final[tuple[tuple[float, float], ...]] = (
    (0.0, 0.0),
    (2.0e-3, 200.0),
    (4.0e-3, 400.0),
    (6.0e-3, 600.0),
    (8.0e-3, 800.0),
    (10.0e-3, 1000.0),
    (20.0e-3, 2500.0),
    (30.0e-3, 4500.0),
    (40.0e-3, 7500.0),
    (50.0e-3, 12500.0),
    (60.0e-3, 125000.0),
)


def _table(points: Sequence[Sequence[float]], what: str) -> tuple[FloatArray, FloatArray]:
    """``(x, y)`` of a table of at least two ``[x, y]`` points with strictly increasing, finite
    ``x`` and finite ``y`` whose slopes are all non-negative; ValueError naming ``what``."""
    try:
        arr = np.asarray(points, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{what} must be a list of [x, y] number pairs") from None
    if arr.ndim != 2 or arr.shape[1] != 2 or arr.shape[0] < 2:
        raise ValueError(f"{what} must be a list of at least two [x, y] pairs")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{what} must be finite")
    x, y = arr[:, 0].copy(), arr[:, 1].copy()
    if np.any(np.diff(x) <= 0.0):
        raise ValueError(f"{what}: the first column must be strictly increasing")
    if np.any(np.diff(y) < 0.0):
        raise ValueError(f"{what}: the force must not decrease (a negative slope)")
    return x, y


def hinge_form(x: FloatArray, y: FloatArray) -> tuple[float, float, FloatArray, FloatArray]:
    """The hinge form ``(a, s0, e, ds)`` of the piecewise-linear function through ``(x, y)``
    extrapolated with its end slopes: ``f(t) = a + s0·t + sum ds_i·max(0, t - e_i)`` with the
    interior knots ``e = x[1:-1]``."""
    slopes = np.diff(y) / np.diff(x)
    s0 = float(slopes[0])
    a = float(y[0] - s0 * x[0])
    return a, s0, x[1:-1].copy(), np.diff(slopes)


def table_force(points: Sequence[Sequence[float]], x: ArrayLike) -> FloatArray:
    """A table's piecewise-linear value at ``x``, extrapolated with the end slopes (reference
    implementation for tests and figures)."""
    px, py = _table(points, "table")
    xs = np.asarray(x, dtype=np.float64)
    inner = np.interp(xs, px, py)
    lo = py[0] + (py[1] - py[0]) / (px[1] - px[0]) * (xs - px[0])
    hi = py[-1] + (py[-1] - py[-2]) / (px[-1] - px[-2]) * (xs - px[-1])
    return np.where(xs < px[0], lo, np.where(xs > px[-1], hi, inner))


def degressive_force(
    v: ArrayLike, compression: float, rebound: float, d_compression: float, d_rebound: float
) -> FloatArray:
    """Chrono's ``DegressiveDamperForce``: ``F = c·v / (1 + d·|v|)`` with the compression pair
    ``(c, d)`` for ``v < 0`` and the rebound pair for ``v >= 0`` [N]."""
    vv = np.asarray(v, dtype=np.float64)
    return np.where(
        vv < 0.0,
        compression * vv / (1.0 + d_compression * np.abs(vv)),
        rebound * vv / (1.0 + d_rebound * np.abs(vv)),
    )


def _positive(name: str, value: ArrayLike, *, allow_zero: bool = False) -> FloatArray:
    arr = np.atleast_1d(np.asarray(value, dtype=np.float64))
    if arr.ndim != 1 or not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite scalars or a (B,) array")
    if np.any(arr < 0.0) or (not allow_zero and np.any(arr == 0.0)):
        raise ValueError(f"{name} must be {'non-negative' if allow_zero else 'positive'}")
    return arr


DamperKind = Literal["linear", "bilinear", "degressive", "table"]


@dataclass(frozen=True, eq=False)
class Damper:
    """A damper force ``F_d(v)`` [N] of the relative velocity ``v = z1' - z2'`` [m/s].

    ``kind``: ``linear`` (``compression`` = ``rebound`` = c), ``bilinear`` (``c_c·v`` for
    ``v < 0``, ``c_r·v`` for ``v >= 0``), ``degressive`` (:func:`degressive_force`) or
    ``table`` (``points`` ``[[v, F], ...]``, piecewise linear, end slopes extrapolated, through
    ``(0, 0)``). Rates [N s/m] and degressivities [s/m] are scalars or ``(B,)`` arrays.
    Build with the class methods, which validate.
    """

    kind: DamperKind
    compression: FloatArray
    rebound: FloatArray
    d_compression: FloatArray
    d_rebound: FloatArray
    points: tuple[tuple[float, float], ...] = ()

    @classmethod
    def linear(cls, c: ArrayLike) -> Damper:
        c_ = _positive("damper rate", c)
        z = np.zeros_like(c_)
        return cls("linear", c_, c_, z, z)

    @classmethod
    def bilinear(cls, compression: ArrayLike, rebound: ArrayLike) -> Damper:
        cc, cr = np.broadcast_arrays(
            _positive("damper compression", compression), _positive("damper rebound", rebound)
        )
        z = np.zeros_like(cc)
        return cls("bilinear", cc.copy(), cr.copy(), z, z)

    @classmethod
    def degressive(
        cls,
        compression: ArrayLike,
        rebound: ArrayLike,
        compression_degressivity: ArrayLike,
        rebound_degressivity: ArrayLike,
    ) -> Damper:
        arrs = np.broadcast_arrays(
            _positive("damper compression", compression),
            _positive("damper rebound", rebound),
            _positive("damper compression_degressivity", compression_degressivity, allow_zero=True),
            _positive("damper rebound_degressivity", rebound_degressivity, allow_zero=True),
        )
        cc, cr, dc, dr = (a.copy() for a in arrs)
        return cls("degressive", cc, cr, dc, dr)

    @classmethod
    def table(cls, points: Sequence[Sequence[float]]) -> Damper:
        x, y = _table(points, "damper points")
        f0 = float(np.interp(0.0, x, y)) if x[0] <= 0.0 <= x[-1] else None
        if f0 is None or abs(f0) > 1e-9 * max(1.0, float(np.max(np.abs(y)))):
            raise ValueError("damper points must span v = 0 with zero force there")
        slopes = np.diff(y) / np.diff(x)
        if slopes[0] <= 0.0 or slopes[-1] <= 0.0:
            raise ValueError("damper points: the end slopes must be positive")
        one = np.ones(1)
        return cls(
            "table",
            one * slopes[0],
            one * slopes[-1],
            0 * one,
            0 * one,
            tuple((float(a), float(b)) for a, b in zip(x, y, strict=True)),
        )

    def force(self, v: ArrayLike) -> FloatArray:
        """``F_d(v)`` [N] of variant 0 (reference implementation, numpy)."""
        if self.kind == "table":
            return table_force(self.points, v)
        return degressive_force(
            v,
            float(self.compression[0]),
            float(self.rebound[0]),
            float(self.d_compression[0]),
            float(self.d_rebound[0]),
        )

    @property
    def max_slope(self) -> FloatArray:
        """The largest ``dF_d/dv`` [N s/m] per variant (at ``v = 0`` for the degressive)."""
        if self.kind == "table":
            x, y = np.array(self.points).T
            return np.full(self.compression.shape, float(np.max(np.diff(y) / np.diff(x))))
        return np.maximum(self.compression, self.rebound)

    @property
    def is_linear(self) -> bool:
        """Whether the force is ``c·v`` for every variant."""
        return self.kind == "linear" or (
            self.kind in ("bilinear", "degressive")
            and bool(np.all(self.compression == self.rebound))
            and bool(np.all(self.d_compression == 0.0))
            and bool(np.all(self.d_rebound == 0.0))
        )


@dataclass(frozen=True, eq=False)
class Stop:
    """A progressive stop: ``clearance`` [m] (scalar or ``(B,)``, > 0) from static equilibrium,
    then ``table`` ``((penetration m, force N), ...)`` from ``(0, 0)``, increasing, extrapolated
    with the last slope. Default table: :data:`ADAMS_STOP_TABLE`."""

    clearance: FloatArray
    table: tuple[tuple[float, float], ...] = ADAMS_STOP_TABLE

    def __post_init__(self) -> None:
        c = _positive("stop clearance", self.clearance)
        x, y = _table(self.table, "stop table")
        if x[0] != 0.0 or y[0] != 0.0:
            raise ValueError("stop table must start at [0, 0] (no force at contact)")
        if np.any(np.diff(y) <= 0.0):
            raise ValueError("stop table: the force must increase with the penetration")
        object.__setattr__(self, "clearance", c)
        object.__setattr__(
            self, "table", tuple((float(a), float(b)) for a, b in zip(x, y, strict=True))
        )

    def force(self, penetration: ArrayLike) -> FloatArray:
        """Stop force [N] at ``penetration`` [m] (zero below 0; reference, numpy)."""
        p = np.asarray(penetration, dtype=np.float64)
        return np.where(p > 0.0, table_force(self.table, np.maximum(p, 0.0)), 0.0)

    def knots(self) -> tuple[FloatArray, FloatArray]:
        """``(e, ds)``: every knot of the stop force ``sum ds_i·max(0, p - e_i)`` in the
        penetration ``p`` (the first at 0 with the first slope)."""
        x, y = np.array(self.table).T
        slopes = np.diff(y) / np.diff(x)
        return x[:-1].copy(), np.diff(np.concatenate([[0.0], slopes]))

    @property
    def max_slope(self) -> float:
        x, y = np.array(self.table).T
        return float(np.max(np.diff(y) / np.diff(x)))


@dataclass(frozen=True, eq=False)
class Elements:
    """The nonlinear elements of a quarter car: ``tire`` ``"linear"`` (can pull) or
    ``"unilateral"`` (contact force ``max(0, W + k2·(ξ - z2))``), the ``damper`` (None: the
    linear ``c1`` of the parameters), optional ``bump_stop`` and ``rebound_stop``."""

    tire: Literal["linear", "unilateral"] = "linear"
    damper: Damper | None = None
    bump_stop: Stop | None = None
    rebound_stop: Stop | None = None

    def __post_init__(self) -> None:
        if self.tire not in ("linear", "unilateral"):
            raise ValueError(f"tire must be 'linear' or 'unilateral', got {self.tire!r}")


def per_variant(name: str, value: ArrayLike, B: int) -> NDArray[np.float64]:
    """``value`` as ``(B,)`` float64: a scalar (or one value) repeated, else its own ``(B,)``;
    any other shape a ValueError naming ``name``."""
    arr = np.atleast_1d(np.asarray(value, dtype=np.float64))
    if arr.shape == (1,):
        return np.full(B, arr[0])
    if arr.shape != (B,):
        raise ValueError(f"{name} must be a scalar or have shape ({B},), got {arr.shape}")
    return arr


def stop_knot_rows(
    elements: Elements, B: int
) -> list[tuple[list[NDArray[np.float64]], list[NDArray[np.float64]]]]:
    """The bump stop's and the rebound stop's knots for the kernels, in this order: per stop the
    knots ``clearance + e_i`` [m] of its hinge form and the slope changes ``ds_i`` [N/m] there,
    each ``(B,)`` (the clearance per variant); empty lists for a stop that is absent."""
    rows: list[tuple[list[NDArray[np.float64]], list[NDArray[np.float64]]]] = []
    for stop in (elements.bump_stop, elements.rebound_stop):
        if stop is None:
            rows.append(([], []))
            continue
        clearance = per_variant("stop clearance", stop.clearance, B)
        e, ds = stop.knots()
        rows.append(([clearance + v for v in e], [np.full(B, v) for v in ds]))
    return rows
