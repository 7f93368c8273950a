"""The dashboard's half and full car in a real browser, against the real service: the model
picker built from the catalog, the parameter cards per axle, the schematic the service draws, an
axle parameter edited (fuzzy, and refused with its field named), and a full-car job submitted
from the editor whose ride results (pitch, roll, the seat, ISO 2631-1 values) are shown."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from playwright.sync_api import Page, expect

from .conftest import SCREENSHOTS, Session
from .test_dashboard import (
    _field,
    _no_horizontal_scroll,
    _submit,
    _unlabelled_controls,
    _wait_valid,
    _watch,
)

MODEL = "fieldset[data-section=model]"

# A full car a browser test can wait for: the preset's uncertain inputs, little search.
FULL_CAR_BUDGET = {
    "optimizer.points": "4",
    "optimizer.max_iterations": "5",
    "analysis.envelope_pool": "8",
    "monte_carlo.samples": "8",
    "road.duration": "1",
}


def _catalog_model(session: Session, model_type: str) -> dict[str, Any]:
    doc = session.service.http.get("/api/v1/catalog").json()
    return next(m for m in doc["models"] if m["type"] == model_type)


def _draft(page: Page) -> dict[str, Any]:
    """The draft spec the editor saved (it saves 300 ms after an edit)."""
    page.wait_for_timeout(450)
    text = page.evaluate("localStorage.getItem('fuzzyride.draft.v1')")
    spec: dict[str, Any] = json.loads(text)["spec"]
    return spec


def _cards(page: Page) -> set[str]:
    return set(
        page.locator(f"{MODEL} fieldset.param").evaluate_all(
            "els => els.map((e) => e.dataset.param)"
        )
    )


def _schematic_params(page: Page) -> set[str]:
    return set(
        page.locator("#schematic-svg svg [data-schematic-param]").evaluate_all(
            "els => els.map((e) => e.getAttribute('data-schematic-param'))"
        )
    )


def _pick(page: Page, model_type: str) -> None:
    page.locator(f'#model-picker input[value="{model_type}"]').check()
    expect(page.locator(MODEL).locator("legend").first).to_contain_text(
        model_type.replace("_", " ")
    )


def test_picking_a_model_shows_its_cards_and_schematic(session: Session) -> None:
    page = session.open()
    _wait_valid(page)
    catalog = session.service.http.get("/api/v1/catalog").json()
    # one choice per model the catalog lists; the paper's draft is the quarter car
    expect(page.locator("#model-picker input[type=radio]")).to_have_count(len(catalog["models"]))
    expect(page.locator('#model-picker input[value="quarter_car"]')).to_be_checked()
    # the catalog's model parameters but the nonlinear elements' (the paper's draft has none)
    elements = ("model.damper.", "model.bump_stop.", "model.rebound_stop.")
    quarter = {
        p["path"]
        for p in catalog["parameters"]
        if p["section"] == "model" and not p["path"].startswith(elements)
    }
    assert _cards(page) == quarter
    expect(page.locator("#schematic-svg svg")).to_be_attached()
    assert "model.k1" in _schematic_params(page)

    # the half car: its preset's values, the body and the two axles in groups
    _pick(page, "half_car")
    _wait_valid(page)
    half = _catalog_model(session, "half_car")
    seat = page.locator("#model-seat").is_checked()
    # the axles' nonlinear elements have cards only once the Elements panel adds them
    axle_elements = tuple(
        f"model.{axle}.{e}." for axle in ("front", "rear") for e in ("damper", "bump_stop",
                                                                     "rebound_stop")
    )  # fmt: skip
    wanted = {
        p["path"]
        for p in half["parameters"]
        if p["section"] == "model"
        and (seat or not p["path"].startswith("model.seat."))
        and not p["path"].startswith(axle_elements)
    }
    assert _cards(page) == wanted
    for group in ("body", "front", "rear"):
        expect(page.locator(f'{MODEL} [data-group="{group}"]')).to_have_count(1)
    expect(page.locator(f'{MODEL} [data-group="front"] h3')).to_have_text("Front axle")
    expect(page.locator('[data-param="model.front.k1"] legend')).to_contain_text(
        next(p["label"] for p in half["parameters"] if p["path"] == "model.front.k1")
    )
    expect(
        page.locator("#schematic-svg svg [data-schematic-param='model.rear.c1']").first
    ).to_be_attached()
    # outputs are the half car's
    outputs = {o["name"] for o in (half["seat_outputs"] if seat else half["outputs"])}
    offered = set(
        page.locator('[data-path="outputs"] input').evaluate_all("els => els.map((e) => e.value)")
    )
    assert offered == outputs

    # the full car: anti-roll bars, track, the tracks' coherence, its plan view
    _pick(page, "full_car")
    _wait_valid(page)
    full = _catalog_model(session, "full_car")
    assert {"model.front.k_arb", "model.rear.k_arb", "model.track", "model.Ix"} <= _cards(page)
    assert _cards(page) <= {p["path"] for p in full["parameters"]}
    expect(page.locator('[data-section="coherence"] select')).to_have_value("default")
    # Ammon's model needs its parameters: the service refuses the draft until they are typed
    session.log.allow_console("422")
    page.locator('[data-section="coherence"] select').select_option("ammon")
    expect(
        page.locator('#coherence-params input[data-path="road.coherence.omega_p"]')
    ).to_be_visible()
    _field(page, "road.coherence.omega_p").fill("0.2")
    _field(page, "road.coherence.p").fill("0.5")
    _wait_valid(page)
    assert _draft(page)["road"]["coherence"] == {"type": "ammon", "omega_p": 0.2, "p": 0.5}
    page.locator('[data-section="coherence"] select').select_option("independent")
    _wait_valid(page)
    assert _draft(page)["road"]["coherence"] == {"type": "independent"}
    assert {"model.track", "model.front.k_arb"} <= _schematic_params(page)
    # the seat off: its cards and outputs go, and come back as they were
    if page.locator("#model-seat").is_checked():
        page.locator("#model-seat").uncheck()
        _wait_valid(page)
        assert not any(p.startswith("model.seat.") for p in _cards(page))
        assert "seat" not in _draft(page)["model"]
        assert "seat_acceleration" not in _draft(page)["outputs"]
        page.locator("#model-seat").check()
        _wait_valid(page)
        assert "model.seat.m" in _cards(page)
    assert _unlabelled_controls(page) == []
    session.screenshot("editor-full-car")
    # the drawing fits a narrow window too
    page.set_viewport_size({"width": 420, "height": 800})
    page.wait_for_timeout(200)
    _no_horizontal_scroll(page)
    page.set_viewport_size({"width": 1280, "height": 800})

    # back to the quarter car: the paper's values, as they were left
    paper = session.service.http.get("/api/v1/presets/paper").json()
    _pick(page, "quarter_car")
    _wait_valid(page)
    draft = _draft(page)
    assert {k: v for k, v in draft["model"].items() if k != "type"} == {
        k: v for k, v in paper["model"].items() if k != "type"
    }
    assert draft["outputs"] == paper["outputs"]
    assert _cards(page) == quarter


def test_editing_an_axle_parameter(session: Session) -> None:
    page = session.open()
    _wait_valid(page)
    _pick(page, "full_car")
    _wait_valid(page)
    card = page.locator('[data-param="model.rear.c1"]')
    drawn = int(page.locator("#schematic-svg").get_attribute("data-drawn") or "0")
    shaded = "#schematic-svg svg [data-schematic-param='model.rear.c1'] .fuzzy-param"
    expect(page.locator(shaded)).to_have_count(0)
    card.locator("select").select_option("triangular")
    card.locator('input[data-path="model.rear.c1.upper"]').fill("2100")
    _wait_valid(page)
    c1 = _draft(page)["model"]["rear"]["c1"]
    assert c1["type"] == "triangular" and c1["upper"] == 2100
    # its membership preview, and the schematic drawn again with the uncertain damper shaded
    expect(card.locator("svg.membership")).to_contain_text("rear.c1")
    expect(page.locator("#schematic-svg")).not_to_have_attribute("data-drawn", str(drawn))
    expect(page.locator(shaded)).to_have_count(1)
    uncertain = session.service.http.post("/api/v1/estimate", json=_draft(page)).json()
    assert "model.rear.c1" in uncertain["uncertain_parameters"]

    # a value the service refuses: its message at the axle's card, named by its field
    session.log.allow_console("422")
    card.locator('input[data-path="model.rear.c1.lower"]').fill("-5")
    expect(card.locator(".field-errors li").first).to_be_visible(timeout=15_000)
    expect(page.locator('#error-list li[data-field^="model.rear.c1"]').first).to_be_attached()
    expect(page.locator("#submit")).to_be_disabled()
    card.locator('input[data-path="model.rear.c1.lower"]').fill("1400")
    _wait_valid(page)
    # a label of the schematic focuses its card
    page.locator("#schematic-svg svg [data-schematic-param='model.front.k_arb']").first.click()
    focused = page.evaluate("document.activeElement.closest('[data-param]')?.dataset.param || ''")
    assert focused == "model.front.k_arb"


def test_a_full_car_job_from_the_dashboard(session: Session) -> None:
    page = session.open()
    http = session.service.http
    _wait_valid(page)
    _pick(page, "full_car")
    _wait_valid(page)
    for path, value in FULL_CAR_BUDGET.items():
        _field(page, path).fill(value)
    # the ISO 2631-1 statistics the full car offers
    statistics = page.locator('[data-path="analysis.statistics"]')
    for name in ("extremes", "weighted_rms", "vibration_total"):
        statistics.locator(f'input[value="{name}"]').check()
    # the tire lift-off preset: on the full car's first corner
    page.click('[data-preset="lift-off"]')
    expect(page.locator('[data-limit="0"] select[data-path="limits.0.output"]')).to_have_value(
        "front_left_contact_force"
    )
    _field(page, "name").fill("browser full car")
    _wait_valid(page)
    job_id = _submit(page)
    stored = http.get(f"/api/v1/analyses/{job_id}/spec").json()
    assert stored["model"]["type"] == "full_car"
    status, _progress, _stages = _watch(page, 240.0)
    assert status == "succeeded", page.locator("#job-notices").inner_text()
    result = http.get(f"/api/v1/analyses/{job_id}/result").json()

    # the ride card: every weighted acceleration of the result, the vibration total with the
    # comfort reactions of its interval, each wheel's static load
    ride = page.locator("#ride-card")
    expect(ride).to_have_attribute("data-model", "full_car")
    for name in ("pitch_acceleration", "roll_acceleration", "seat_acceleration"):
        assert name in result["outputs"]
        expect(ride.locator(f'tr[data-output="{name}"]').first).to_be_attached()
    vt = result["outputs"]["seat_acceleration"]["vibration_total"]
    low = min(vt, key=lambda b: b["alpha"])
    row = ride.locator(
        'tr[data-output="seat_acceleration"][data-statistic="vibration_total"][data-domain="history"]'
    )
    expect(row).to_have_count(1)
    assert f"α={low['alpha']:g}:" in row.inner_text()
    # ISO 2631-1:1997 Annex C: the reactions the interval at the lowest α overlaps
    annex_c = [
        ("not uncomfortable", 0.0, 0.315),
        ("a little uncomfortable", 0.315, 0.63),
        ("fairly uncomfortable", 0.5, 1.0),
        ("uncomfortable", 0.8, 1.6),
        ("very uncomfortable", 1.25, 2.5),
        ("extremely uncomfortable", 2.0, float("inf")),
    ]
    reached = [n for n, lo, hi in annex_c if low["lower"] < hi and low["upper"] >= lo]
    assert reached
    expect(row.locator(".comfort")).to_have_text(" / ".join(reached))
    expect(ride.locator("#static-loads div")).to_have_count(len(result["static_loads"]))
    # pitch is rotational: no comfort class
    pitch = ride.locator(
        'tr[data-output="pitch_acceleration"][data-statistic="weighted_rms"]'
    ).first
    expect(pitch.locator(".comfort")).to_have_text("—")
    # the job's model drawn as the report draws it, with the job's values
    schematic = page.locator("#job-schematic svg")
    expect(schematic).to_be_attached()
    expect(schematic.locator("[data-schematic-param='model.rear.k_arb']")).to_have_count(1)
    expect(schematic.locator("[data-schematic-param='model.m1'] .fuzzy-param")).to_have_count(1)
    # the verdict names the outputs and the limit's corner by the full car's catalog
    labels = {o["name"]: o["label"] for o in _catalog_model(session, "full_car")["seat_outputs"]}
    expect(page.locator('#verdict-worst tr[data-output="acceleration"] td').first).to_have_text(
        labels["acceleration"].capitalize()
    )
    assert result["limits"][0]["output"] == "front_left_contact_force"
    expect(page.locator('#verdict-limits tr[data-limit="tire lift-off"]')).to_contain_text(
        labels["front_left_contact_force"]
    )
    # the bounds tables have the vibration total
    expect(
        page.locator('table.bounds[data-output="seat_acceleration"][data-kind="vibration_total"]')
    ).to_have_count(1)

    # figures: a tab per output, labelled by the full car's catalog; the roll's envelope drawn
    tab = page.locator('#figures [role=tab][data-group="roll_acceleration"]')
    expect(tab).to_have_text("Roll acceleration")
    tab.click()
    panel = page.locator("#figures [role=tabpanel]:not([hidden])")
    envelope = panel.locator('figure[data-figure="envelope-roll_acceleration"]')
    envelope.scroll_into_view_if_needed()
    expect(envelope.locator(".js-plotly-plot .main-svg").first).to_be_attached(timeout=30_000)
    expect(page.locator('#figures [role=tab][data-group="acceleration"]')).to_have_text(
        "Body acceleration"
    )
    session.screenshot("job-full-car")
    SCREENSHOTS.mkdir(parents=True, exist_ok=True)
    ride.screenshot(path=str(SCREENSHOTS / "job-full-car-ride.png"))


def test_a_full_car_on_two_measured_tracks(session: Session, tmp_path: Path) -> None:
    session.log.allow_console(r"status of 422")  # the profile road is empty until loaded
    page = session.open()
    _wait_valid(page)
    _pick(page, "full_car")
    _wait_valid(page)
    page.get_by_label("measured profile").check()
    expect(page.locator('[data-section="coherence"]')).to_have_count(0)
    expect(page.locator('label[for="profile-file"]')).to_contain_text("left and right track")
    rows = ["distance_m,left_m,right_m"] + [
        f"{0.25 * i:.2f},{0.004 * ((i * 37) % 11 - 5) / 5:.5f},{0.003 * ((i * 17) % 7 - 3) / 3:.5f}"
        for i in range(1200)
    ]
    csv = tmp_path / "tracks.csv"
    csv.write_text("\n".join(rows) + "\n")
    page.set_input_files("#profile-file", str(csv))
    expect(page.locator("#profile-summary")).to_contain_text("1,200 points")
    expect(page.locator("#profile-summary")).to_contain_text("two tracks")
    _wait_valid(page)
    road = _draft(page)["road"]
    assert "height" not in road
    assert len(road["distance"]) == len(road["height_left"]) == len(road["height_right"]) == 1200
    assert road["height_right"][1] == float(rows[2].split(",")[2])
