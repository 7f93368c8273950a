"""The catalog: complete against the engine and the spec, plausible ranges, the route's shape."""

from __future__ import annotations

import typing

import pytest
from fastapi import FastAPI
from fastapi.testclient import TestClient

from app.api import catalog as catalog_routes
from app.contract import catalog
from app.contract.analysis_spec import AnalysisSpec
from app.contract.presets import load_preset
from app.contract.spec import Spec, parse_spec
from app.engine.models import vehicle_model
from app.engine.nonlinear import ELEMENT_PARAMETERS
from app.engine.quarter_car import PARAMETER_NAMES
from app.engine.ride import ride_element_parameters
from app.engine.vehicle import MODEL_PARAMETERS, Iso8608Road, ProfileRoad
from app.engine.vehicle import OUTPUT_UNITS as ENGINE_OUTPUT_UNITS
from app.engine.vehicle import OUTPUTS as ENGINE_OUTPUTS


def test_catalog_covers_exactly_the_engines_parameters_and_outputs() -> None:
    engine_paths = {
        *MODEL_PARAMETERS,
        *ELEMENT_PARAMETERS,
        *Iso8608Road.parameters,
        *ProfileRoad.parameters,
    }
    assert {p.path for p in catalog.PARAMETERS} == engine_paths
    assert len(catalog.PARAMETERS) == len(engine_paths)  # no path twice
    assert {f"model.{n}" for n in PARAMETER_NAMES} <= engine_paths
    assert catalog.OUTPUT_NAMES == ENGINE_OUTPUTS  # same names, the engine's row order
    # the engine keeps units of its own for SimulationResult.units: they must agree
    assert dict(ENGINE_OUTPUT_UNITS) == {o.name: o.unit for o in catalog.OUTPUTS}


@pytest.mark.parametrize(
    ("model", "seat"),
    [
        ("quarter_car", False),
        ("half_car", False),
        ("half_car", True),
        ("full_car", False),
        ("full_car", True),
    ],
)
def test_catalog_covers_exactly_each_models_parameters_and_outputs(model: str, seat: bool) -> None:
    record = vehicle_model(model, seat=seat)
    outputs = catalog.model_outputs(model, seat=seat)
    assert tuple(o.name for o in outputs) == record.output_names
    assert {o.name: o.unit for o in outputs} == record.output_units
    assert {o.name: catalog.OUTPUT_UNITS[o.name] for o in outputs} == record.output_units
    parameters = {p.path for p in catalog.model_parameters(model)}
    model_paths = {p for p in parameters if p.startswith("model.")}
    engine = set(record.parameter_names)
    if model == "quarter_car":  # and its nonlinear elements' (app.engine.nonlinear)
        engine |= set(ELEMENT_PARAMETERS)
    else:  # and its axles' elements' (app.engine.ride._nonlinear)
        engine |= set(ride_element_parameters())
    if not seat:  # the catalog lists the seat's parameters; a car without one does not take them
        model_paths = {p for p in model_paths if not p.startswith("model.seat.")}
    assert model_paths == engine


def test_catalog_covers_exactly_the_specs_parameter_fields() -> None:
    spec = parse_spec(load_preset("paper"))
    iso = set(spec.parameters())
    profile_road = {"type": "profile", "distance": [0.0, 500.0], "height": [0.0, 0.0]}
    profile = parse_spec(
        {**load_preset("paper"), "road": {**profile_road, "velocity": 20.0, "duration": 10.0}}
    )
    elements = load_preset("paper")
    elements["model"].pop("c1")
    elements["model"]["damper"] = {
        "type": "degressive",
        "compression": 1000.0,
        "rebound": 3000.0,
        "compression_degressivity": 1.0,
        "rebound_degressivity": 1.0,
    }
    elements["model"]["bump_stop"] = {"clearance": 0.05}
    elements["model"]["rebound_stop"] = {"clearance": 0.05}
    nonlinear = set(parse_spec(elements).parameters())
    assert {p.path for p in catalog.PARAMETERS} == iso | set(profile.parameters()) | nonlinear
    assert tuple(Spec.model_fields["outputs"].default) == catalog.OUTPUT_NAMES


def test_spec_accepts_exactly_the_catalogs_outputs_and_statistics() -> None:
    base = load_preset("quick")
    for name in catalog.OUTPUT_NAMES:
        assert parse_spec({**base, "outputs": [name]}).outputs == [name]
    with pytest.raises(ValueError, match="outputs"):
        parse_spec({**base, "outputs": ["wheel_speed"]})
    for name in catalog.HISTORY_STATISTICS:
        assert AnalysisSpec.model_validate({"statistics": [name]}).statistics == [name]
    with pytest.raises(ValueError):  # a spectral-only statistic is not a history statistic
        AnalysisSpec.model_validate({"statistics": ["expected_peak"]})
    everything = parse_spec({**base, "outputs": list(catalog.OUTPUT_NAMES)})
    assert tuple(everything.outputs) == catalog.OUTPUT_NAMES


def test_units_and_labels() -> None:
    assert catalog.unit_of("model.k1") == "N/m"
    assert catalog.unit_of("model.c1") == "N s/m"
    assert catalog.unit_of("road.G0") == "m^3"
    assert catalog.unit_of("acceleration") == "m/s^2"
    assert catalog.label_of("road.velocity") == "vehicle speed"
    assert catalog.label_of("road.scale") == "profile height scale"
    assert catalog.parameter_label("model.m1") == "sprung mass m1"
    assert catalog.parameter_label("model.unknown") == "model.unknown"
    assert catalog.output_label("tire_force") == "tire force"
    assert catalog.output_label("new_output") == "new output"
    assert catalog.statistic_unit("rms", "tire_force") == "N"
    assert catalog.parameter("road.G0").section == "road"
    assert catalog.parameter("model.m2").field == "m2"
    for lookup, name in (
        (catalog.parameter, "model.m9"),
        (catalog.output, "contact"),
        (catalog.statistic, "mean"),
        (catalog.unit_of, "road.x"),
        (catalog.label_of, "road.x"),
    ):
        with pytest.raises(KeyError, match=r"unknown|neither"):
            lookup(name)


def test_typical_ranges_hold_the_papers_car_and_the_iso_classes() -> None:
    """The paper's Table 1 vehicle and road (an independent passenger-car example) are typical."""
    paper = parse_spec(load_preset("paper"))
    for path, fz in paper.parameters().items():
        lo, hi = catalog.parameter(path).typical
        assert lo <= fz.support[0] and fz.support[1] <= hi, path
    for p in catalog.PARAMETERS:
        assert 0.0 < p.typical[0] <= p.typical[1], p.path
    g0 = catalog.parameter("road.G0").typical
    assert g0 == pytest.approx((8e-6, 524288e-6))  # class A's lower and class H's upper limit


def test_statistics_name_known_outputs() -> None:
    for s in catalog.STATISTICS:
        assert s.outputs is None or set(s.outputs) <= set(catalog.ALL_OUTPUT_NAMES)
        assert s.unit_rule in typing.get_args(catalog.UnitRule)
    assert catalog.HISTORY_STATISTICS == (
        "extremes",
        "rms",
        "weighted_rms",
        "vibration_total",
        "airborne_fraction",
    )
    assert catalog.SPECTRAL_STATISTICS == (
        "rms",
        "weighted_rms",
        "vibration_total",
        "expected_peak",
        "dlc",
        "lift_off_rate",
    )
    assert catalog.statistic("weighted_rms").outputs == (
        "acceleration",
        "pitch_acceleration",
        "roll_acceleration",
        "seat_acceleration",
    )
    assert catalog.statistic("vibration_total").outputs == ("acceleration", "seat_acceleration")
    assert catalog.statistic("dlc", "spectral").unit_rule == "dimensionless"
    assert catalog.statistic_unit("lift_off_rate", "tire_force", "spectral") == "1/s"
    assert catalog.statistic_names("history") == catalog.HISTORY_STATISTICS


def test_catalog_route_has_the_documented_shape() -> None:
    app = FastAPI()
    app.include_router(catalog_routes.router)
    with TestClient(app) as client:
        r = client.get("/api/v1/catalog")
    assert r.status_code == 200
    doc = r.json()
    assert set(doc) == {"parameters", "outputs", "statistics", "vehicle_classes", "models"}
    models = {m["type"]: m for m in doc["models"]}
    assert list(models) == ["quarter_car", "half_car", "full_car"]
    assert [o["name"] for o in models["quarter_car"]["outputs"]] == list(ENGINE_OUTPUTS)
    assert models["quarter_car"]["seat_outputs"] == []
    full = models["full_car"]
    assert {"model.track", "model.front.k_arb", "model.seat.y"} <= {
        p["path"] for p in full["parameters"]
    }
    assert "seat_acceleration" in {o["name"] for o in full["seat_outputs"]}
    assert "seat_acceleration" not in {o["name"] for o in full["outputs"]}
    classes = {c["name"]: c for c in doc["vehicle_classes"]}
    assert list(classes) == ["motorcycle", "passenger_car", "suv_van", "bus", "truck"]
    assert classes["truck"]["typical"]["model.k2"] == [6.0e5, 4.0e6]
    for p in doc["parameters"]:
        assert set(p) == {"path", "section", "symbol", "unit", "label", "description", "typical"}
        assert p["section"] == p["path"].split(".")[0]
        assert len(p["typical"]) == 2
    for o in doc["outputs"]:
        assert set(o) == {"name", "unit", "label", "sign", "weighting"}
    for s in doc["statistics"]:
        assert set(s) == {"name", "label", "domain", "outputs", "unit_rule", "models"}
    k2 = next(p for p in doc["parameters"] if p["path"] == "model.k2")
    assert k2 == {
        "path": "model.k2",
        "section": "model",
        "symbol": "k2",
        "unit": "N/m",
        "label": "tire stiffness",
        "description": k2["description"],
        "typical": [1.0e5, 4.0e5],
    }
    assert [o["name"] for o in doc["outputs"]] == list(ENGINE_OUTPUTS)
    rms = next(s for s in doc["statistics"] if s["name"] == "rms")
    assert rms["outputs"] == list(catalog.ALL_OUTPUT_NAMES) and rms["unit_rule"] == "output"
    assert doc == catalog.catalog_document()
