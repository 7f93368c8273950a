"""Nonlinear elements of the quarter car (tire lift-off, bump and rebound stops, bilinear,
degressive and table dampers) and their batched time-domain simulator.

Public face of the package: the elements (:class:`Elements`, :class:`Damper`, :class:`Stop`, the
default :data:`ADAMS_STOP_TABLE`), :func:`simulate_nonlinear` (with the ISO 2631-1 weighted RMS
of its acceleration samples, :mod:`._weighted`), the intervals the elements act in
(:func:`activity_gaps`, :func:`active_intervals`) and :class:`NonlinearSetup` (the
elements of a problem, their parameters named by dotted path).
"""

from app.engine.nonlinear._activity import ACTIVE_STATES, active_intervals, activity_gaps
from app.engine.nonlinear._elements import (
    ADAMS_STOP_TABLE,
    Damper,
    Elements,
    Stop,
    degressive_force,
    hinge_form,
    per_variant,
    stop_knot_rows,
    table_force,
)
from app.engine.nonlinear._setup import ELEMENT_PARAMETERS, NonlinearSetup
from app.engine.nonlinear._simulate import (
    DEFAULT_THETA,
    ELEMENT_FORCES,
    FRACTIONS,
    OUTPUTS,
    NonlinearResult,
    element_forces_at,
    pack_nonlinear,
    simulate_nonlinear,
)

__all__ = [
    "ACTIVE_STATES",
    "ADAMS_STOP_TABLE",
    "DEFAULT_THETA",
    "ELEMENT_FORCES",
    "ELEMENT_PARAMETERS",
    "FRACTIONS",
    "OUTPUTS",
    "Damper",
    "Elements",
    "NonlinearResult",
    "NonlinearSetup",
    "Stop",
    "active_intervals",
    "activity_gaps",
    "degressive_force",
    "element_forces_at",
    "hinge_form",
    "pack_nonlinear",
    "per_variant",
    "simulate_nonlinear",
    "stop_knot_rows",
    "table_force",
]
