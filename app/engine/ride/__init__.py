"""Linear ride models: the half car and the full car, with a seat, on two coherent wheel tracks.

One layer for every linear ride model: a model is a list of elements over named degrees of
freedom (:func:`assemble`: suspensions, tires, anti-roll bars, a seat → ``M``, ``C``, ``K`` and the
road-input matrix ``F``), batched over ``B`` variants. On it:

* time domain — the exact first-order-hold recursion (one matrix exponential per distinct variant)
  run by a lane kernel generic in the numbers of states, inputs and outputs, with the quarter
  car's fused reductions (maximum, minimum, first argmax/argmin, sum of squares per output),
  optional per-step envelopes and histories, results bitwise independent of the thread count,
  returned as :class:`app.engine.simulate.SimulationResult` (:class:`RideProblem`);
* frequency domain — ``(−ω²M + iωC + K) Q = F`` per frequency, output PSDs ``H S_rr H*`` with the
  input cross-spectral matrix of the delayed and coherent wheel inputs, spectral statistics and
  equivalent gains (:func:`ride_spectral_statistics`, :func:`equivalent_gain`);
* roads — two ISO 8608 tracks with Ammon's coherence (:class:`Coherence`), or measured profiles
  (:class:`RideIso8608Road`, :class:`RideProfileRoad`);
* nonlinear corner elements — per axle the quarter car's unilateral tire, bilinear, degressive
  or table damper and bump and rebound stops (:class:`RideNonlinearSetup`,
  :func:`simulate_ride_nonlinear`: RK4 with kink splitting, the exact linear step where no
  element is in reach; :func:`ride_activity_gaps`: when each corner's elements act);
* ISO 2631-1 — ``W_k`` on vertical and ``W_e`` on rotational accelerations, and the point
  vibration total value (:func:`ride_vibration_total`).

Coordinates and sign conventions (ISO 8855 vehicle axes: ``x`` forward, ``y`` left, ``z`` up)
---------------------------------------------------------------------------------------------
Every displacement is measured from the static equilibrium.

* ``heave`` ``z`` [m]: the body's CG, positive up. ``pitch`` ``θ`` [rad]: positive **nose down**
  (right-handed about the lateral axis ``y`` pointing left). ``roll`` ``φ`` [rad]: positive
  **left side up** (right-handed about the longitudinal axis ``x`` pointing forward). A body point
  ``x`` [m] ahead of the CG and ``y`` [m] left of the centre line moves by ``z − x·θ + y·φ``.
* Wheels ``wheel_<corner>`` [m] and the ``seat`` [m]: positive up.
* Geometry: the front axle is ``a`` ahead of the CG, the rear axle ``b`` behind it; the wheels are
  at ``y = ±track/2``. The road arrives at the front first: the rear wheel on each track meets
  the road the front wheel met ``(a + b)/v`` earlier; both axles are on the road from ``t = 0``.
* Outputs (the quarter car's conventions, per corner): ``<corner>_working_space`` = body point −
  wheel, positive in **rebound** (extension); ``<corner>_road_holding`` = wheel − road
  (the tire's deflection, negative when compressed); ``<corner>_tire_force`` =
  ``k2·(road − wheel)``, positive when the tire is **compressed beyond static**;
  ``<corner>_contact_force`` = static corner load + tire force (compressive positive; below 0 the
  wheel has lifted off, where the linear model no longer holds). ``acceleration`` (vertical at the
  CG) and ``seat_acceleration`` are positive up [m/s²]; ``pitch_acceleration`` and
  ``roll_acceleration`` [rad/s²] follow ``θ`` and ``φ``.
* Static corner loads: from the model's static equilibrium under ``model.g`` (front share
  ``b/(a + b)`` of the body's weight; the seat's weight by its lever; the unsprung weights).
* The half car's per-axle values are the whole axle's; the full car's are per corner (left and
  right alike). The anti-roll bar is a spring ``k_arb`` on ``δ_left − δ_right`` of its axle (roll
  stiffness ``k_arb·track²``).

Corners: ``front``, ``rear`` (half car); ``front_left``, ``front_right``, ``rear_left``,
``rear_right`` (full car); the half car's single track is the left one.
"""

from app.engine.ride._coherence import AMMON_CLASS_DEFAULTS, Coherence, default_coherence
from app.engine.ride._elements import (
    AntiRollBar,
    Body,
    BodyPoint,
    OutputRow,
    PointMass,
    RideModel,
    Seat,
    Suspension,
    Tire,
    assemble,
)
from app.engine.ride._models import (
    MODEL_TYPES,
    OutputInfo,
    ParameterInfo,
    RideModelType,
    full_car,
    half_car,
    ride_model_type,
)
from app.engine.ride._nonlinear import (
    AXLES,
    RIDE_FRACTIONS,
    RIDE_THETA,
    RideNonlinearSetup,
    ride_activity_gaps,
    ride_element_force_names,
    ride_element_parameters,
    simulate_ride_nonlinear,
)
from app.engine.ride._problem import RideProblem, RideRoad, ride_vibration_total
from app.engine.ride._roads import RideIso8608Road, RideProfileRoad, right_track_phases
from app.engine.ride._simulate import simulate_ride
from app.engine.ride._spectral import (
    GRID_ERROR,
    RIDE_STATISTICS,
    RideSpectralRoad,
    applicable_statistics,
    equivalent_gain,
    frequency_grid,
    gains_and_psd,
    modal_frequencies,
    response_psd,
    ride_response_moments,
    ride_spectral_statistics,
)
from app.engine.ride._statespace import StateSpace, state_space

__all__ = [
    "AMMON_CLASS_DEFAULTS",
    "AXLES",
    "GRID_ERROR",
    "MODEL_TYPES",
    "RIDE_FRACTIONS",
    "RIDE_STATISTICS",
    "RIDE_THETA",
    "AntiRollBar",
    "Body",
    "BodyPoint",
    "Coherence",
    "OutputInfo",
    "OutputRow",
    "ParameterInfo",
    "PointMass",
    "RideIso8608Road",
    "RideModel",
    "RideModelType",
    "RideNonlinearSetup",
    "RideProblem",
    "RideProfileRoad",
    "RideRoad",
    "RideSpectralRoad",
    "Seat",
    "StateSpace",
    "Suspension",
    "Tire",
    "applicable_statistics",
    "assemble",
    "default_coherence",
    "equivalent_gain",
    "frequency_grid",
    "full_car",
    "gains_and_psd",
    "half_car",
    "modal_frequencies",
    "response_psd",
    "ride_activity_gaps",
    "ride_element_force_names",
    "ride_element_parameters",
    "ride_model_type",
    "ride_response_moments",
    "ride_spectral_statistics",
    "ride_vibration_total",
    "right_track_phases",
    "simulate_ride",
    "simulate_ride_nonlinear",
    "state_space",
]
