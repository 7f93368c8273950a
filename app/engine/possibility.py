"""Possibility and necessity of exceeding a design limit, and the influence of each input.

The α-cuts of a fuzzy output ``Ỹ`` define its membership function, read as a possibility
distribution: ``Π(Y ∈ A) = sup{μ(y) : y ∈ A}``. For a limit ``L ≤ Y ≤ U`` (either side optional):

* **possibility of exceeding**, ``Π(Y ∉ [L, U]) = sup{α : cut_α ⊄ [L, U]}``: the largest α whose cut
  still reaches beyond a limit (0 if even the α = 0 cut stays inside, 1 if the α = 1 cut is beyond);
* **necessity of exceeding**, ``N(Y ∉ [L, U]) = 1 − Π(Y ∈ [L, U])``, that is
  ``1 − sup{α : cut_α ∩ [L, U] ≠ ∅}`` (1 when even the α = 0 cut lies wholly beyond the limit,
  0 as soon as the α = 1 cut meets the safe side).

Both suprema are found in α between the computed levels, to a stated tolerance, with extra cuts
computed by a caller-supplied ``refine(alpha, outer, inner)`` (e.g. one more propagation level of
just that output, warm-started from its neighbours' argmin/argmax). Two searches give the same
contract (a bracket of width ≤ ``tolerance``), and differ only in where they place the trial levels:

* ``"bisection"`` (the default): the bracket's midpoint, ``⌈log2(width / tolerance)⌉`` refinements;
* ``"interpolation"``: a safeguarded secant search on the *margin* of the bounds to the limit (how
  far a cut reaches beyond it, a continuous quantity whose sign is the predicate): the trial level
  is the root of the secant through the two known levels nearest the root (regula falsi on the
  bracket's ends if it leaves the bracket), moved 0.49·tolerance past it, so that a good estimate
  closes the bracket with the next trial on the other side (two refinements when the bounds are
  near-linear in α, as a cut of triangular inputs through a smooth model is); a pair of steps
  that does not halve the bracket is followed by a bisection step, so it never needs much more
  than twice bisection's count. For callers whose refinement is expensive (a whole propagation
  per level: the design search's constraints, :mod:`app.design.inner`).

The cuts that come back are *nested* here: clipped so that the new cut contains the higher level's
and lies inside the lower level's, exactly as the propagation nests its levels. So the predicates
are monotone in α and the search is well defined.

Contract
--------
* ``cuts`` are computed α-cuts ``[lower, upper]`` of one output; at least one.
* ``refine`` is called only with α strictly between two known levels, or with α = 0 (``outer`` is
  then None) or α = 1 (``inner`` None) when those levels were not given. Without ``refine`` the
  answer is read off the given levels: ``alpha_bracket`` then tells how coarse it is.
* ``possibility``: the midpoint of the final bracket ``(a_exceeds, a_safe)`` with
  ``a_safe − a_exceeds ≤ tolerance``; exactly 0 or 1 at the ends.
* ``scenario``: the input point of the bound that exceeds the limit at ``a_exceeds`` (argmax for
  an upper limit, argmin for a lower one): the inputs that reach beyond the limit.
* ``margins``: ``limit − bound`` at every α computed (the given and the refined levels), the
  smaller of the two sides when both are set; negative where the cut reaches beyond.

The influence of an input (:func:`influence_shares`) is the reduction of the output interval's width
when that input is fixed at its peak value (the others still uncertain), normalised over the inputs.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "Cut",
    "Exceedance",
    "Limit",
    "driving_ends",
    "exceedance",
    "influence_shares",
    "vertex_influence_shares",
]


@dataclass(frozen=True)
class Cut:
    """One α-cut ``[lower, upper]`` of an output with the input points attaining it."""

    alpha: float
    lower: float
    upper: float
    argmin: Mapping[str, float] = field(default_factory=dict)
    argmax: Mapping[str, float] = field(default_factory=dict)
    evaluations: int = 0


@dataclass(frozen=True)
class Limit:
    """A design limit ``lower ≤ y ≤ upper``; either side may be None (unbounded)."""

    lower: float | None = None
    upper: float | None = None

    def __post_init__(self) -> None:
        if self.lower is None and self.upper is None:
            raise ValueError("a limit needs a lower or an upper value")
        for name, v in (("lower", self.lower), ("upper", self.upper)):
            if v is not None and not math.isfinite(v):
                raise ValueError(f"limit {name} must be finite, got {v!r}")
        if self.lower is not None and self.upper is not None and self.lower > self.upper:
            raise ValueError(f"limit lower {self.lower} is above upper {self.upper}")

    def exceeded_side(self, lo: float, hi: float) -> str | None:
        """``"upper"``/``"lower"`` when the interval ``[lo, hi]`` reaches beyond that side (the
        upper side first when both), else None."""
        if self.upper is not None and hi > self.upper:
            return "upper"
        if self.lower is not None and lo < self.lower:
            return "lower"
        return None

    def meets_safe_set(self, lo: float, hi: float) -> bool:
        """Whether ``[lo, hi]`` has a point inside ``[lower, upper]``."""
        return (self.upper is None or lo <= self.upper) and (self.lower is None or hi >= self.lower)

    def margin(self, lo: float, hi: float) -> float:
        """``upper − hi`` and/or ``lo − lower``, the smaller when both sides are set."""
        m = math.inf
        if self.upper is not None:
            m = min(m, self.upper - hi)
        if self.lower is not None:
            m = min(m, lo - self.lower)
        return m


@dataclass(frozen=True)
class Exceedance:
    """Possibility and necessity of exceeding a :class:`Limit` (see the module docstring)."""

    possibility: float
    necessity: float
    alpha_star: float | None
    alpha_bracket: tuple[float, float] | None
    side: str | None
    scenario: dict[str, float] | None
    margins: list[tuple[float, float]]
    evaluations: int
    refinements: int
    cuts: list[Cut]


Refine = Callable[[float, Cut | None, Cut | None], Cut]


def _nest(cut: Cut, outer: Cut | None, inner: Cut | None) -> Cut:
    """``cut`` clipped to contain ``inner`` (higher α) and to lie inside ``outer`` (lower α)."""
    lo, hi = cut.lower, cut.upper
    argmin, argmax = cut.argmin, cut.argmax
    if inner is not None:
        if inner.lower < lo:
            lo, argmin = inner.lower, inner.argmin
        if inner.upper > hi:
            hi, argmax = inner.upper, inner.argmax
    if outer is not None:
        lo = max(lo, outer.lower)
        hi = min(hi, outer.upper)
    return replace(cut, lower=lo, upper=hi, argmin=argmin, argmax=argmax)


class _Levels:
    """The known cuts, sorted by α, with refinement on demand."""

    def __init__(self, cuts: Sequence[Cut], refine: Refine | None) -> None:
        if not cuts:
            raise ValueError("exceedance needs at least one computed cut")
        self.cuts: dict[float, Cut] = {}
        for c in cuts:
            if not 0.0 <= c.alpha <= 1.0:
                raise ValueError(f"cut alpha must lie in [0, 1], got {c.alpha!r}")
            self.cuts[float(c.alpha)] = c
        self.refine = refine
        self.evaluations = 0
        self.refinements = 0

    def neighbours(self, alpha: float) -> tuple[Cut | None, Cut | None]:
        below = [a for a in self.cuts if a < alpha]
        above = [a for a in self.cuts if a > alpha]
        return (
            self.cuts[max(below)] if below else None,
            self.cuts[min(above)] if above else None,
        )

    def at(self, alpha: float) -> Cut | None:
        """The cut at ``alpha``: known, refined (and nested) when a refiner is given, else None."""
        if alpha in self.cuts:
            return self.cuts[alpha]
        if self.refine is None:
            return None
        outer, inner = self.neighbours(alpha)
        cut = _nest(self.refine(alpha, outer, inner), outer, inner)
        cut = replace(cut, alpha=alpha)
        self.cuts[alpha] = cut
        self.evaluations += int(cut.evaluations)
        self.refinements += 1
        return cut

    def sup(
        self,
        holds: Callable[[Cut], bool],
        tolerance: float,
        score: Callable[[Cut], float] | None = None,
    ) -> tuple[float, float] | None:
        """Bracket ``(a_true, a_false)`` of ``sup{α : holds(cut_α)}`` for a predicate true at low α
        and false at high α; ``(1, 1)`` if it holds at α = 1, None if it fails at α = 0. Without a
        refiner, the bracket is that of the known levels (an unknown end counts as undecided).
        ``score``: a continuous function of the cut, ``> 0`` where ``holds`` and ``< 0`` where not,
        to place the trial levels by interpolation (module docstring); None: bisection. Only the
        trial levels depend on it: every decision is ``holds``'s."""
        for end in (0.0, 1.0):
            self.at(end)
        alphas = sorted(self.cuts)
        true_at = [a for a in alphas if holds(self.cuts[a])]
        a_true = max(true_at) if true_at else None
        if a_true is None:
            if alphas[0] == 0.0:
                return None
            a_true = 0.0  # undecided below the lowest known level (no refiner)
        if a_true == 1.0:
            return (1.0, 1.0)
        above = [a for a in alphas if a > a_true]
        a_false = min(above) if above else 1.0
        widths = [a_false - a_true]
        while a_false - a_true > tolerance and self.refine is not None:
            trial = 0.5 * (a_true + a_false)
            # Safeguard: bisect when the last two steps did not halve the bracket.
            if score is not None and not (len(widths) >= 3 and widths[-1] > 0.5 * widths[-3]):
                scored = [(a, score(c)) for a, c in self.cuts.items()]
                trial = _interpolated_trial(a_true, a_false, scored, tolerance)
            cut = self.at(trial)
            assert cut is not None
            if holds(cut):
                a_true = trial
            else:
                a_false = trial
            widths.append(a_false - a_true)
        return (a_true, a_false)


def _interpolated_trial(
    a_t: float, a_f: float, scored: Sequence[tuple[float, float]], tolerance: float
) -> float:
    """The next trial level of the interpolation search in the bracket ``(a_t, a_f)`` (the
    predicate holds at ``a_t``, fails at ``a_f``) from the scores of the known levels ``(α,
    score)``: the root of the secant through the two known levels of least ``|score|`` (nearest
    the root: a local linear model, superlinear as the trials close in), or, if that root falls
    outside the bracket, of the straight line through the bracket's ends; then moved
    ``0.49·tolerance`` towards the farther end (or to ``0.98·tolerance`` from an end when the root
    is within ``0.9·tolerance`` of it), so that a good estimate closes the bracket with the next
    trial. The midpoint when nothing can be
    interpolated (scores not finite or without a sign change across the bracket)."""
    width = a_f - a_t
    mid = 0.5 * (a_t + a_f)
    known = dict(scored)
    s_t, s_f = known.get(a_t, math.nan), known.get(a_f, math.nan)
    if not (math.isfinite(s_t) and math.isfinite(s_f)) or not s_t - s_f > 0.0:
        return mid
    root = a_t + width * min(max(s_t / (s_t - s_f), 0.0), 1.0)
    near = sorted((abs(v), a, v) for a, v in scored if math.isfinite(v))[:2]
    if len(near) == 2 and near[0][2] != near[1][2]:
        (_, a1, v1), (_, a2, v2) = near
        secant = a1 - v1 * (a2 - a1) / (v2 - v1)
        if a_t < secant < a_f:
            root = secant
    step, close = 0.49 * tolerance, 0.9 * tolerance
    if root - a_t <= close:  # root next to an end: a trial just past it closes the bracket
        trial = a_t + 2.0 * step
    elif a_f - root <= close:
        trial = a_f - 2.0 * step
    else:
        trial = root + step if a_f - root >= root - a_t else root - step
    # Strictly inside the bracket (never nearer an end than 0.1 % of its width).
    edge = 1e-3 * width
    return min(max(trial, a_t + edge), a_f - edge)


def exceedance(
    limit: Limit,
    cuts: Sequence[Cut],
    refine: Refine | None = None,
    *,
    tolerance: float = 1e-3,
    search: str = "bisection",
) -> Exceedance:
    """Possibility and necessity of ``Y`` exceeding ``limit``, from its α-cuts (module docstring).

    Parameters
    ----------
    limit : the design limit.
    cuts : the computed α-cuts of ``Y`` (any order).
    refine : ``refine(alpha, outer, inner) -> Cut``, an extra cut at ``alpha`` (``outer``/``inner``
        the known neighbouring cuts at lower/higher α, for warm starts); None: coarse answer.
    tolerance : the bracket width in α to search down to (> 0).
    search : where the trial levels go, ``"bisection"`` or ``"interpolation"`` (module
        docstring); the contract of the answer is the same.
    """
    if not tolerance > 0.0:
        raise ValueError(f"tolerance must be > 0, got {tolerance!r}")
    if search not in ("bisection", "interpolation"):
        raise ValueError(f"search must be 'bisection' or 'interpolation', got {search!r}")
    levels = _Levels(cuts, refine)
    interpolate = search == "interpolation"

    exceed = levels.sup(
        lambda c: limit.exceeded_side(c.lower, c.upper) is not None,
        tolerance,
        (lambda c: -limit.margin(c.lower, c.upper)) if interpolate else None,
    )
    if exceed is None:
        possibility, alpha_star, side, scenario = 0.0, None, None, None
    else:
        a_ex, a_safe = exceed
        possibility = 1.0 if a_ex == 1.0 else 0.5 * (a_ex + a_safe)
        alpha_star = possibility
        c = levels.cuts.get(a_ex)
        if c is None:  # undecided below the lowest level (no refiner)
            side, scenario = None, None
        else:
            side = limit.exceeded_side(c.lower, c.upper)
            scenario = dict(c.argmax if side == "upper" else c.argmin)

    safe = levels.sup(
        lambda c: limit.meets_safe_set(c.lower, c.upper),
        tolerance,
        # how far the cut reaches into the safe set: >= 0 exactly when it meets it
        (lambda c: limit.margin(c.upper, c.lower)) if interpolate else None,
    )
    if safe is None:
        necessity = 1.0
    else:
        s_true, s_false = safe
        necessity = 0.0 if s_true == 1.0 else 1.0 - 0.5 * (s_true + s_false)

    ordered = [levels.cuts[a] for a in sorted(levels.cuts)]
    return Exceedance(
        possibility=possibility,
        necessity=necessity,
        alpha_star=alpha_star,
        alpha_bracket=exceed,
        side=side,
        scenario=scenario,
        margins=[(c.alpha, limit.margin(c.lower, c.upper)) for c in ordered],
        evaluations=levels.evaluations,
        refinements=levels.refinements,
        cuts=ordered,
    )


def influence_shares(
    full: tuple[float, float], fixed: Mapping[str, tuple[float, float]]
) -> dict[str, float]:
    """Each input's share of the output interval's width.

    ``full`` is the output interval with every input uncertain; ``fixed[name]`` the interval
    with input ``name`` fixed at its peak value (the others uncertain). The share of ``name`` is
    its width reduction ``W − W_name`` (clipped at 0) over the sum of all reductions; all shares
    are 0 when no input reduces the width. For a linear ``y = Σ a_i x_i`` with symmetric inputs
    the shares are ``|a_i|·w_i / Σ |a_j|·w_j``. Hanss's normalised influence measures of the
    transformation method coincide there (they average the output's variation between the ends
    of each input's cut over the other inputs' cut points).
    """
    width = full[1] - full[0]
    red = {k: max(0.0, width - (hi - lo)) for k, (lo, hi) in fixed.items()}
    if not math.isfinite(width):
        return {k: math.nan for k in fixed}
    total = sum(red.values())
    if total <= 0.0:
        return dict.fromkeys(fixed, 0.0)
    return {k: v / total for k, v in red.items()}


def vertex_influence_shares(
    vertices: NDArray[np.float64], values: NDArray[np.float64], names: Sequence[str]
) -> dict[str, float]:
    """Hanss-style influence shares from the values at the corners of an α-box.

    ``vertices`` ``(2^d, d)`` are the corners of the box of the ``d`` inputs ``names`` (in any
    order), ``values`` ``(2^d,)`` the output there. For input ``i`` the measure is the mean of
    ``|z(x_i = hi) − z(x_i = lo)|`` over the ``2^(d−1)`` pairs of corners that differ in ``x_i``
    only — the transformation method's gain factor times the cut width, as in Hanss's influence
    measures evaluated on the corner points of one α-level — normalised to sum to 1 (all 0 when
    the output does not vary). Exact for models linear in each input; a monotone model ranks its
    inputs by their end-to-end effect. NaN values make the measure of the affected inputs NaN.
    """
    X = np.asarray(vertices, dtype=np.float64)
    z = np.asarray(values, dtype=np.float64)
    if X.ndim != 2 or X.shape[1] != len(names) or z.shape != (X.shape[0],):
        raise ValueError("vertices must be (2^d, d) with one name per column and one value a row")
    gains: dict[str, float] = {}
    for i, name in enumerate(names):
        col = X[:, i]
        lo, hi = col.min(), col.max()
        if hi <= lo:
            gains[name] = 0.0
            continue
        others = np.delete(X, i, axis=1)
        key = {tuple(r): k for k, r in enumerate(others[col == lo])}
        lo_rows = np.flatnonzero(col == lo)
        diffs = []
        for k_hi in np.flatnonzero(col == hi):
            k = key.get(tuple(others[k_hi]))
            if k is not None:
                diffs.append(abs(z[k_hi] - z[lo_rows[k]]))
        gains[name] = float(np.mean(diffs)) if diffs else math.nan
    total = sum(gains.values())
    if not math.isfinite(total):
        return {k: (math.nan if not math.isfinite(v) else v / total) for k, v in gains.items()}
    if total <= 0.0:
        return dict.fromkeys(names, 0.0)
    return {k: v / total for k, v in gains.items()}


def driving_ends(
    point: Mapping[str, float],
    box: Mapping[str, tuple[float, float]],
    *,
    rtol: float = 1e-9,
) -> dict[str, str]:
    """Where each input of ``point`` sits in its cut ``box[name] = (lo, hi)``: ``"lower"``,
    ``"upper"``, ``"interior"``, or ``"fixed"`` for a degenerate cut (the paper's "degenerate input
    intervals": a bound attained at one end of an input's cut)."""
    out: dict[str, str] = {}
    for name, (lo, hi) in box.items():
        x = point[name]
        span = hi - lo
        if span <= 0.0:
            out[name] = "fixed"
            continue
        tol = rtol * max(span, abs(lo), abs(hi))
        if abs(x - lo) <= tol:
            out[name] = "lower"
        elif abs(x - hi) <= tol:
            out[name] = "upper"
        else:
            out[name] = "interior"
    return out
