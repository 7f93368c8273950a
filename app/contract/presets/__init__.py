"""Built-in specs: ``paper`` (the paper's Table 1 case), smaller variants of it,
``paper-spectral`` (its inputs in the frequency domain), and the half and full car of a mid-size
passenger car (``half-car``, ``full-car``, ``full-car-spectral``)."""

from __future__ import annotations

import copy
import json
from importlib import resources
from typing import Any

__all__ = ["PRESETS", "load_preset", "preset_text"]


def _paper() -> dict[str, Any]:
    return dict(json.loads(preset_text("paper")))


def _quick() -> dict[str, Any]:
    """The paper case with a budget small enough for a demo or a test (a few seconds)."""
    spec = copy.deepcopy(_paper())
    spec["name"] = "paper-case-quick"
    spec["optimizer"].update({"points": 12, "max_iterations": 40})
    spec["analysis"]["envelope_pool"] = 128
    spec["monte_carlo"]["samples"] = 200
    return spec


def _class_d_loaded() -> dict[str, Any]:
    """A heavier, loaded car on a class D road at 25 m/s, with uncertain damping."""
    spec = copy.deepcopy(_paper())
    spec["name"] = "class-d-loaded"
    spec["model"]["m1"] = {
        "type": "trapezoidal",
        "lower": 320.0,
        "core": [350.0, 380.0],
        "upper": 420.0,
    }
    spec["model"]["c1"] = {"type": "triangular", "lower": 2400.0, "peak": 3000.0, "upper": 3600.0}
    spec["road"]["G0"] = {
        "type": "triangular",
        "lower": 0.000512,
        "peak": 0.001024,
        "upper": 0.002048,
    }
    spec["road"]["velocity"] = 25.0
    spec["optimizer"].update({"points": 20, "max_iterations": 150})
    spec["analysis"]["envelope_pool"] = 256
    return spec


def _paper_speed() -> dict[str, Any]:
    """The paper case with an uncertain speed: triangular (15, 20, 25) m/s, the paper's budget."""
    spec = copy.deepcopy(_paper())
    spec["name"] = "paper-case-speed"
    spec["road"]["velocity"] = {"type": "triangular", "lower": 15.0, "peak": 20.0, "upper": 25.0}
    return spec


def _paper_spectral() -> dict[str, Any]:
    """The paper's Table 1 inputs in the frequency domain: every spectral statistic of every
    output, FRF and PSD envelopes. The spiral search runs 60 generations with contraction 0.95
    (its radius shrinks to 0.95^60 = 0.046 of the start, as the paper's 0.99^300 = 0.049 does):
    the statistics are smooth in the parameters, and the job stays within about a second."""
    spec = copy.deepcopy(_paper())
    spec["name"] = "paper-case-spectral"
    spec["analysis"] = {"modes": ["spectral"], "envelope_pool": 1024}
    spec["optimizer"].update({"contraction": 0.95, "max_iterations": 60})
    return spec


def _paper_limits() -> dict[str, Any]:
    """The paper case with the design limits and the inputs' influence: the bump
    stop (working space |max| <= 0.08 m), tire lift-off (contact force min >= 0), ride comfort
    (ISO 2631-1 weighted RMS acceleration <= 1.25 m/s², over the simulated history) and the same
    comfort limit in the frequency domain (the spec adds the spectral mode it needs)."""
    spec = copy.deepcopy(_paper())
    spec["name"] = "paper-case-limits"
    spec["outputs"] = [*spec["outputs"], "contact_force"]
    spec["analysis"]["influence"] = True
    spec["limits"] = [
        {"name": "bump stop", "output": "working_space", "statistic": "abs_max", "upper": 0.08},
        {"name": "lift-off", "output": "contact_force", "statistic": "min", "lower": 0.0},
        {
            "name": "comfort",
            "output": "acceleration",
            "statistic": "weighted_rms",
            "upper": 1.25,
            "domain": "history",
        },
        {
            "name": "comfort (spectral)",
            "output": "acceleration",
            "statistic": "weighted_rms",
            "upper": 1.25,
            "domain": "spectral",
        },
    ]
    return spec


def _paper_probability_spectral() -> dict[str, Any]:
    """The paper's inputs in the frequency domain with the bump stop (working space
    |max| <= 0.08 m) and tire lift-off (contact force min >= 0) read as peaks of the stationary
    response over the 10 s record: per α the interval of the probability of exceeding (Rice's
    up-crossings, Poisson), its p-box, and the possibility that it is above 1 %."""
    spec = _paper_spectral()
    spec["name"] = "paper-case-probability-spectral"
    spec["outputs"] = [*spec["outputs"], "contact_force"]
    spec["limits"] = [
        {
            "name": "bump stop",
            "output": "working_space",
            "statistic": "abs_max",
            "upper": 0.08,
            "domain": "spectral",
            "max_probability": 0.01,
        },
        {
            "name": "lift-off",
            "output": "contact_force",
            "statistic": "min",
            "lower": 0.0,
            "domain": "spectral",
            "max_probability": 0.01,
        },
    ]
    return spec


def _paper_probability() -> dict[str, Any]:
    """The paper case over 32 road realizations (seeds 1 .. 32) with a bump-stop and a lift-off
    limit: per α each road's interval of the working space's peak and of the least contact force,
    and each limit's probability interval of being exceeded within the 10 s (belief and
    plausibility over the roads). The bump stop is met at 30 mm of travel (a jounce bumper's
    first contact; the paper-limits preset's 80 mm is never reached on a class C road), the
    lift-off at zero contact force. The outputs are the limits' two; the spiral search runs 20
    points for 120 generations (as the ride presets: the bounds of the paper's inputs lie at the
    box's vertices, which the robust search evaluates first), so that the 32 roads' searches
    cost about what the paper case's single road does at the paper's budget, times 10."""
    spec = copy.deepcopy(_paper())
    spec["name"] = "paper-case-probability"
    spec["outputs"] = ["working_space", "contact_force"]
    spec["optimizer"].update({"points": 20, "max_iterations": 120})
    spec["road"]["realizations"] = 32
    spec["limits"] = [
        {"name": "bump stop", "output": "working_space", "statistic": "abs_max", "upper": 0.03},
        {"name": "lift-off", "output": "contact_force", "statistic": "min", "lower": 0.0},
    ]
    return spec


def _paper_design() -> dict[str, Any]:
    """Robust design on the paper's inputs (the paper's closing remark): the damper ``c1`` over
    [500, 6000] N·s/m that minimises the α = 0 worst case of the ISO 2631-1 weighted RMS
    acceleration while the RMS working space stays within 0.02 m for every input in range
    (possibility 0), in the frequency domain, 40 designs by the spiral search; the inner
    analyses search as the paper-spectral preset does."""
    spec = _paper_spectral()
    spec["name"] = "paper-case-design"
    spec["outputs"] = ["acceleration", "working_space"]
    spec["limits"] = [
        {
            "name": "stroke",
            "output": "working_space",
            "statistic": "rms",
            "upper": 0.02,
            "domain": "spectral",
        }
    ]
    spec["design"] = {
        "variables": {"model.c1": [500.0, 6000.0]},
        "objectives": [
            {
                "output": "acceleration",
                "statistic": "weighted_rms",
                "alpha": 0.0,
                "side": "upper",
                "sense": "min",
                "domain": "spectral",
            }
        ],
        "constraints": ["stroke"],
        "method": "soa",
        "population": 10,
        "budget": {"designs": 40},
    }
    return spec


def _paper_nonlinear() -> dict[str, Any]:
    """The paper's fuzzy inputs where the limits are: a unilateral tire (the wheel may leave the
    road), a bilinear damper (1500 N·s/m in compression, 4500 in rebound, whose mean is the
    paper's c1 = 3000) and the ADAMS/Car stop table of Project Chrono in bump (50 mm clearance)
    and rebound (30 mm), on a class D road (G0 triangular 512, 1024, 2048e-6 m³) at the paper's
    20 m/s. Bounds of the peak acceleration with the stop impacts, the working space and the
    contact force, and the possibility of lift-off from ``airborne_fraction``; the search budget
    of the quick preset (a simulation costs some 7 times the linear one's: about 20 s)."""
    spec = copy.deepcopy(_paper())
    spec["name"] = "paper-case-nonlinear"
    model = spec["model"]
    del model["c1"]
    model["tire"] = "unilateral"
    model["damper"] = {"compression": 1500.0, "rebound": 4500.0}
    model["bump_stop"] = {"clearance": 0.05}
    model["rebound_stop"] = {"clearance": 0.03}
    spec["road"]["G0"] = {"type": "triangular", "lower": 512e-6, "peak": 1024e-6, "upper": 2048e-6}
    spec["outputs"] = ["acceleration", "working_space", "contact_force"]
    spec["analysis"] = {
        "modes": ["history", "envelope"],
        "statistics": ["extremes", "airborne_fraction"],
        "envelope_pool": 128,
    }
    spec["optimizer"].update({"points": 12, "max_iterations": 40})
    spec["monte_carlo"]["samples"] = 200
    spec["limits"] = [
        {
            "name": "lift-off",
            "output": "contact_force",
            "statistic": "airborne_fraction",
            "upper": 0.0,
        },
        {"name": "harshness", "output": "acceleration", "statistic": "abs_max", "upper": 10.0},
    ]
    return spec


_RIDE_SOURCE = (
    "Ikenaga, Lewis, Campos and Davis, 'Active suspension control of ground vehicle based on a "
    "full-vehicle model', Proc. American Control Conference 2000, pp. 4019-4024 (Table 1)"
)
"""The mid-size passenger car of the ride presets: sprung mass 1460 kg, roll and pitch inertia
460 and 2460 kg·m², CG 1.011 m behind the front and 1.803 m ahead of the rear axle, track 1.522 m;
per front corner an unsprung mass of 40 kg, a spring of 19,960 N/m and a damper of 1290 N·s/m,
per rear corner 35.5 kg, 17,500 N/m and 1620 N·s/m; a tire of 175,500 N/m. The anti-roll bars
(10,000 and 2,000 N/m at the wheel) and the seat (75 kg of seat and driver on 45,000 N/m and
1000 N·s/m, a 3.9 Hz seat mode, 0.35 m behind the CG on the driver's side, 0.37 m left of the
centre line) are typical values of a car of this size, not the source's."""

_TRI = "triangular"


def _tri(lower: float, peak: float, upper: float) -> dict[str, Any]:
    return {"type": _TRI, "lower": lower, "peak": peak, "upper": upper}


def _ride(model_type: str) -> dict[str, Any]:
    """The mid-size car of :data:`_RIDE_SOURCE` as a ``half_car`` (axle values: both wheels) or
    a ``full_car`` (per corner): uncertain sprung mass (the load: 1400 kg nearly empty, 1460 kg
    as the source, 1700 kg with four passengers and luggage), rear spring rate (±15 %: the
    tolerance of a coil spring and its ride height) and the road's roughness (class C), at 20 m/s
    for 10 s; the seat of a driver. The spiral search runs 20 points for 120 generations."""
    per = 2.0 if model_type == "half_car" else 1.0
    rear_k1 = 17500.0 * per
    model: dict[str, Any] = {
        "type": model_type,
        "m1": _tri(1400.0, 1460.0, 1700.0),
        "Iy": 2460.0,
        "a": 1.011,
        "b": 1.803,
        "front": {"m2": 40.0 * per, "k1": 19960.0 * per, "c1": 1290.0 * per, "k2": 175500.0 * per},
        "rear": {
            "m2": 35.5 * per,
            "k1": _tri(0.85 * rear_k1, rear_k1, 1.15 * rear_k1),
            "c1": 1620.0 * per,
            "k2": 175500.0 * per,
        },
        "seat": {"m": 75.0, "k": 45000.0, "c": 1000.0, "x": -0.35},
        "g": 9.81,
    }
    if model_type == "full_car":
        model["Ix"] = 460.0
        model["track"] = 1.522
        model["front"]["k_arb"] = 10000.0
        model["rear"]["k_arb"] = 2000.0
        model["seat"]["y"] = 0.37
    paper = _paper()
    corners = ("front_left", "rear_left") if model_type == "full_car" else ("front", "rear")
    outputs = ["acceleration", "pitch_acceleration"]
    if model_type == "full_car":
        outputs.append("roll_acceleration")
    outputs.append("seat_acceleration")
    outputs += [f"{c}_{o}" for o in ("working_space", "contact_force") for c in corners]
    return {
        "name": f"mid-size-{model_type.replace('_', '-')}",
        "model": model,
        "road": paper["road"],
        "simulation": paper["simulation"],
        "outputs": outputs,
        "alpha_levels": [0.0, 0.5, 1.0],
        "analysis": {
            "modes": ["history", "envelope"],
            "statistics": ["extremes", "rms", "weighted_rms", "vibration_total"],
            "envelope_pool": 256,
        },
        "optimizer": {**paper["optimizer"], "points": 20, "max_iterations": 120},
        "monte_carlo": {"samples": 500, "seed": 3},
    }


def _half_car() -> dict[str, Any]:
    """The mid-size car in the pitch plane (:func:`_ride`)."""
    return _ride("half_car")


def _full_car() -> dict[str, Any]:
    """The mid-size car with pitch and roll on two coherent tracks (Chrono's class-C coherence,
    the default) (:func:`_ride`)."""
    return _ride("full_car")


def _full_car_nonlinear() -> dict[str, Any]:
    """The full car (:func:`_ride`) where its limits are: per axle a unilateral tire, a bilinear
    damper (the source's c1 split 0.6/1.6 into compression and rebound: 774/2064 N·s/m front,
    972/2592 rear, per corner), the ADAMS/Car stop table of Project Chrono in bump (60 mm) and
    rebound (40 mm), on a class D road (G0 triangular 512, 1024, 2048e-6 m³) at 20 m/s for 2 s.
    Bounds of the body's peak acceleration with the stop impacts, the front working space and
    the contact forces, and the possibility of a rear wheel's lift-off from
    ``airborne_fraction`` (the rear's lighter load leaves the road first); a small search
    budget (the nonlinear full car is some 100 times slower than the linear one): about a
    minute on one core (its bounds are a first look, the searches stop early)."""
    spec = _full_car()
    spec["name"] = "mid-size-full-car-nonlinear"
    model = spec["model"]
    for axle, c1 in (("front", 1290.0), ("rear", 1620.0)):
        section = model[axle]
        del section["c1"]
        section["tire"] = "unilateral"
        section["damper"] = {"compression": round(0.6 * c1), "rebound": round(1.6 * c1)}
        section["bump_stop"] = {"clearance": 0.06}
        section["rebound_stop"] = {"clearance": 0.04}
    spec["road"] = {**spec["road"], "duration": 2.0}
    spec["road"]["G0"] = _tri(512e-6, 1024e-6, 2048e-6)
    spec["outputs"] = [
        "acceleration",
        "front_left_working_space",
        "front_left_contact_force",
        "rear_left_contact_force",
    ]
    spec["analysis"] = {
        "modes": ["history", "envelope"],
        "statistics": ["extremes", "airborne_fraction"],
        "envelope_pool": 32,
    }
    spec["optimizer"].update({"points": 4, "max_iterations": 8})
    spec["monte_carlo"]["samples"] = 30
    spec["limits"] = [
        {
            "name": "rear lift-off",
            "output": "rear_left_contact_force",
            "statistic": "airborne_fraction",
            "upper": 0.0,
        },
        {"name": "harshness", "output": "acceleration", "statistic": "abs_max", "upper": 5.0},
    ]
    return spec


def _full_car_spectral() -> dict[str, Any]:
    """The full car in the frequency domain: every spectral statistic of every output, FRF and
    PSD envelopes. The spiral search runs 12 points for 20 generations: its bounds are within
    1.7e-4 (relative) of those of the paper-spectral preset's search (30 points, 60 generations,
    6.7× the evaluations), the statistics being smooth in the parameters; about 6 s."""
    spec = _full_car()
    spec["name"] = "mid-size-full-car-spectral"
    spec["analysis"] = {
        "modes": ["spectral"],
        "statistics": ["extremes", "rms", "weighted_rms", "vibration_total"],
        "envelope_pool": 256,
    }
    spec["optimizer"].update({"points": 12, "contraction": 0.95, "max_iterations": 20})
    return spec


PRESETS = {
    "paper": "The paper's Table 1 case: uncertain m1, k2 and G0 (class C), 20 m/s, 10 s.",
    "quick": "The paper case with a small search budget, for a first try (seconds).",
    "class-d-loaded": "A loaded car on a class D road at 25 m/s with uncertain damping.",
    "paper-speed": "The paper case with an uncertain speed, triangular (15, 20, 25) m/s.",
    "paper-spectral": "The paper's inputs in the frequency domain: seed-free RMS, ISO 2631-1 "
    "comfort, dynamic load, FRF and PSD envelopes (about a second).",
    "paper-limits": "The paper case with design limits (bump stop, lift-off, comfort) and the "
    "inputs' influence shares.",
    "paper-probability-spectral": "The paper's inputs in the frequency domain with the bump "
    "stop and lift-off limits: per α the probability of exceeding each within 10 s (Rice's "
    "up-crossings) and its p-box.",
    "paper-probability": "The paper case over 32 road realizations: the probability interval "
    "of hitting the bump stop and of tire lift-off within 10 s, per α.",
    "paper-design": "Robust design of the damper c1 on the paper's inputs: least worst-case "
    "comfort (ISO 2631-1) within a working-space limit, 40 designs in the frequency domain.",
    "paper-nonlinear": "The paper's inputs with a unilateral tire, a bilinear damper and bump "
    "and rebound stops on a class D road: peak acceleration with stop impacts, the possibility of "
    "lift-off.",
    "half-car": "A mid-size car in the pitch plane with a driver's seat: uncertain load, rear "
    "spring and road class, ISO 2631-1 comfort at the seat.",
    "full-car": "The mid-size car with pitch, roll and a seat on two coherent tracks: uncertain "
    "load, rear spring and road class.",
    "full-car-nonlinear": "The full car with a unilateral tire, a bilinear damper and bump and "
    "rebound stops on every axle, on a class D road: peak accelerations and the possibility of "
    "a rear wheel's lift-off (about a minute).",
    "full-car-spectral": "The full car in the frequency domain: every spectral statistic, FRF "
    "and PSD envelopes (about 6 s).",
}


def preset_text(name: str) -> str:
    """The preset's JSON text as shipped (``paper`` is printed verbatim by the CLI)."""
    if name == "paper":
        return resources.files(__package__).joinpath("paper.json").read_text(encoding="utf-8")
    return json.dumps(load_preset(name), indent=2) + "\n"


def load_preset(name: str) -> dict[str, Any]:
    """A preset spec as a JSON-ready dict. Raises KeyError naming the valid presets."""
    builders = {
        "paper": _paper,
        "quick": _quick,
        "class-d-loaded": _class_d_loaded,
        "paper-speed": _paper_speed,
        "paper-spectral": _paper_spectral,
        "paper-limits": _paper_limits,
        "paper-probability-spectral": _paper_probability_spectral,
        "paper-probability": _paper_probability,
        "paper-design": _paper_design,
        "paper-nonlinear": _paper_nonlinear,
        "half-car": _half_car,
        "full-car": _full_car,
        "full-car-nonlinear": _full_car_nonlinear,
        "full-car-spectral": _full_car_spectral,
    }
    if name not in builders:
        raise KeyError(f"unknown preset '{name}'; choose one of: {', '.join(PRESETS)}")
    return builders[name]()
