"""The editor's nonlinear elements and the limits' probability fields, in a real browser against
the real service (API, Celery worker, Redis).

A nonlinear quarter car is built from the paper's case by the Elements panel alone (a unilateral
tire, a bilinear damper split from c1, a bump stop with the engine's default table from the
schema), checked as typed and by the API, submitted and run by a real worker, whose result
carries the share of the time airborne and the elements' figure. The limits editor shows the
domain, the crossing model and the target probability only where they apply, and a spectral
peak limit with a target made there is accepted by the service.
"""

from __future__ import annotations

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

# the paper's case at a budget a browser test can wait for on the nonlinear simulator
BUDGET = {
    "optimizer.points": "6",
    "optimizer.max_iterations": "8",
    "analysis.envelope_pool": "16",
    "monte_carlo.samples": "20",
    "road.duration": "1",
}


def _shot(element: Any, name: str) -> str:
    SCREENSHOTS.mkdir(parents=True, exist_ok=True)
    path = SCREENSHOTS / f"{name}.png"
    element.screenshot(path=str(path))
    return str(path)


def _card(page: Page, path: str) -> Any:
    return page.locator(f'[data-param="{path}"]')


def _load_paper(page: Page) -> None:
    page.click("#load-paper")
    expect(_field(page, "name")).to_have_value("paper-case")
    _wait_valid(page)


def _draft(page: Page) -> dict[str, Any]:
    """The draft spec as the editor exports it (saved in localStorage on every edit)."""
    page.wait_for_timeout(400)  # the draft is saved 300 ms after an edit
    doc: dict[str, Any] = page.evaluate(
        "() => JSON.parse(localStorage.getItem('fuzzyride.draft.v1')).spec"
    )
    return doc


def test_build_a_nonlinear_quarter_car_in_the_elements_panel_and_run_it(session: Session) -> None:
    session.log.allow_console(r"status of 422")
    page = session.open()
    http = session.service.http
    _wait_valid(page)
    _load_paper(page)
    panel = page.locator("#elements-panel")
    expect(panel).to_be_visible()
    # the paper's car is linear: a linear tire, no damper but c1, no stop
    expect(panel.locator('input[data-element="tire:corner"][value="linear"]')).to_be_checked()
    expect(panel.locator('select[data-element="damper:corner"]')).to_have_value("none")
    expect(_card(page, "model.c1")).to_have_count(1)
    expect(page.locator('[data-param^="model.damper."]')).to_have_count(0)

    for path, value in BUDGET.items():
        _field(page, path).fill(value)
    _field(page, "name").fill("browser nonlinear")
    # a road rough enough for the wheel to leave it (ISO 8608 class E)
    page.click('[data-class="E"]')
    expect(page.locator('[data-class="E"]')).to_have_attribute("aria-pressed", "true")

    # a unilateral tire
    panel.locator('input[data-element="tire:corner"][value="unilateral"]').check()
    expect(panel.locator('input[data-element="tire:corner"][value="unilateral"]')).to_be_checked()
    # a bilinear damper from c1 = 3000: compression c1/2, rebound 3·c1/2, c1 gone
    page.select_option('select[data-element="damper:corner"]', "bilinear")
    expect(_card(page, "model.c1")).to_have_count(0)
    expect(_field(page, "model.damper.compression")).to_have_value("1500")
    expect(_field(page, "model.damper.rebound")).to_have_value("4500")
    # back to none restores c1, and bilinear again its rates
    _field(page, "model.damper.rebound").fill("5000")
    page.select_option('select[data-element="damper:corner"]', "none")
    expect(_field(page, "model.c1")).to_have_value("3000")
    page.select_option('select[data-element="damper:corner"]', "bilinear")
    expect(_field(page, "model.damper.rebound")).to_have_value("5000")
    _field(page, "model.damper.rebound").fill("4500")
    # the degressive and table kinds show their fields; back to bilinear as it was
    page.select_option('select[data-element="damper:corner"]', "degressive")
    expect(page.locator('[data-param^="model.damper."]')).to_have_count(4)
    page.select_option('select[data-element="damper:corner"]', "table")
    expect(page.locator('[data-table="model.damper.points"] tbody tr')).to_have_count(7)
    expect(page.locator('[data-table="model.damper.points"] .client-errors li')).to_have_count(0)
    _shot(page.locator('[data-element-block="damper"]'), "editor-elements-damper-table")
    page.select_option('select[data-element="damper:corner"]', "bilinear")
    expect(_field(page, "model.damper.compression")).to_have_value("1500")

    # a bump stop: the clearance of the built-in nonlinear car, the engine's table (the schema's)
    panel.locator('input[data-element="bump_stop:corner"]').check()
    schema = http.get("/api/v1/schema").json()
    default_table = schema["$defs"]["StopSpec"]["properties"]["table"]["default"]
    preset = http.get("/api/v1/presets/paper-nonlinear").json()
    clearance = preset["model"]["bump_stop"]["clearance"]
    expect(_field(page, "model.bump_stop.clearance")).to_have_value(str(clearance))
    rows = page.locator('[data-table="model.bump_stop.table"] tbody tr')
    expect(rows).to_have_count(len(default_table))
    expect(_field(page, "model.bump_stop.table.2.1")).to_have_value(f"{default_table[2][1]:g}")
    expect(page.locator('[data-table="model.bump_stop.table"] .table-note')).to_contain_text(
        "ADAMS/Car"
    )
    _wait_valid(page)

    # a table that decreases: said as typed, then by the API at the table
    _field(page, "model.bump_stop.table.2.0").fill("0.001")
    table = page.locator('[data-table="model.bump_stop.table"]')
    expect(table.locator(".client-errors li").first).to_contain_text(
        "table[2]: the first column must be strictly increasing"
    )
    expect(table.locator(".field-errors:not(.client-errors) li").first).to_contain_text(
        "strictly increasing", timeout=15_000
    )
    expect(page.locator("#check-status")).not_to_have_text("The spec is valid")
    _field(page, "model.bump_stop.table.2.0").fill(f"{default_table[2][0]:g}")
    # a clearance of zero: said as typed, then by the API at its card
    _field(page, "model.bump_stop.clearance").fill("0")
    expect(_card(page, "model.bump_stop.clearance").locator(".client-errors li")).to_have_text(
        "clearance must be > 0 over its whole range, got 0"
    )
    expect(
        _card(page, "model.bump_stop.clearance").locator(".field-errors:not(.client-errors) li")
    ).to_contain_text("clearance must be > 0", timeout=15_000)
    _field(page, "model.bump_stop.clearance").fill(str(clearance))
    # the table back as the default: the spec takes the engine's (no copy of it)
    page.click('[data-table="model.bump_stop.table"] [data-action="default-table"]')
    _wait_valid(page)

    # the lift-off statistic, offered beside the unilateral tire
    page.click("#airborne-corner")
    expect(
        page.locator('[data-path="analysis.statistics"] input[value="airborne_fraction"]')
    ).to_be_checked()
    expect(page.locator('[data-path="outputs"] input[value="contact_force"]')).to_be_checked()
    expect(page.locator("#airborne-corner")).to_have_count(0)
    _wait_valid(page)
    page.set_viewport_size({"width": 1280, "height": 1000})
    panel.scroll_into_view_if_needed()
    _shot(panel, "editor-elements")
    page.set_viewport_size({"width": 420, "height": 800})
    page.wait_for_timeout(200)
    _no_horizontal_scroll(page)
    _shot(panel, "editor-elements-420")
    page.set_viewport_size({"width": 1280, "height": 800})
    assert _unlabelled_controls(page) == []

    draft = _draft(page)
    model = draft["model"]
    assert "c1" not in model
    assert model["tire"] == "unilateral"
    assert model["damper"] == {"compression": 1500, "rebound": 4500}
    assert model["bump_stop"] == {"clearance": clearance}
    assert "rebound_stop" not in model

    job_id = _submit(page)
    stored = http.get(f"/api/v1/analyses/{job_id}/spec").json()
    assert stored["model"]["tire"] == "unilateral"
    assert stored["model"]["bump_stop"]["table"] == default_table
    assert "airborne_fraction" in stored["analysis"]["statistics"]
    # the first nonlinear job of a fresh checkout also compiles the kernel (numba, cached after)
    status, _, _ = _watch(page, 600.0)
    assert status == "succeeded", page.locator("#job-notices").inner_text()
    result = http.get(f"/api/v1/analyses/{job_id}/result").json()
    airborne = result["outputs"]["contact_force"]["airborne_fraction"]
    assert airborne and all(0.0 <= b["lower"] <= b["upper"] <= 1.0 for b in airborne)
    widest = min(airborne, key=lambda b: b["alpha"])
    assert widest["upper"] > 0.0, airborne  # on class E the light car's wheel does leave it
    names = http.get(f"/api/v1/analyses/{job_id}/figures").json()
    assert "elements" in names
    # the share airborne in the table of bounds, as in result.json
    rows = page.locator(
        'table.bounds[data-output="contact_force"][data-kind="airborne_fraction"] tbody tr'
    )
    expect(rows).to_have_count(len(airborne), timeout=20_000)
    for i, bound in enumerate(sorted(airborne, key=lambda b: b["alpha"])):
        cell = rows.nth(i).locator("td.upper")
        assert float(cell.get_attribute("title") or "nan") == bound["upper"]
    _shot(page.locator('.output-bounds[data-output="contact_force"]'), "results-airborne")
    # the elements' force laws in a tab of their own
    page.click('#figures [role=tab][data-group="elements"]')
    figure = page.locator('#figures [role=tabpanel]:not([hidden]) figure[data-figure="elements"]')
    expect(figure.locator(".js-plotly-plot .main-svg").first).to_be_attached(timeout=30_000)
    figure.scroll_into_view_if_needed()
    _shot(figure, "results-elements-figure")

    # "Edit a copy" brings the elements back into the panel
    page.click("#edit-copy")
    expect(page.locator('select[data-element="damper:corner"]')).to_have_value("bilinear")
    expect(page.locator('input[data-element="bump_stop:corner"]')).to_be_checked()
    _wait_valid(page)


def test_limit_fields_where_they_apply_and_a_spectral_peak_target(session: Session) -> None:
    session.log.allow_console(r"status of 422")
    page = session.open()
    http = session.service.http
    _wait_valid(page)
    _load_paper(page)
    page.click('button[data-preset="custom"]')
    row = page.locator('.limit-row[data-limit="0"]')
    expect(row).to_have_count(1)
    domain = row.locator('[data-limit-field="domain"]')
    crossings = row.locator('[data-limit-field="crossings"]')
    target = row.locator('[data-limit-field="max_probability"]')
    # a max: history by default; the domain may be spectral; no crossings, no target (one road)
    expect(domain).to_be_visible()
    expect(domain.locator("select")).to_have_value("")
    expect(domain.locator("option").first).to_have_text("automatic: history")
    expect(crossings).to_be_hidden()
    expect(target).to_be_hidden()
    # an expected peak is spectral only: no choice of domain
    page.select_option('select[data-path="limits.0.statistic"]', "expected_peak")
    expect(domain).to_be_hidden()
    page.select_option('select[data-path="limits.0.statistic"]', "abs_max")
    expect(domain).to_be_visible()

    # the spectral peak: the crossing model and the target appear
    page.select_option('select[data-path="limits.0.domain"]', "spectral")
    expect(crossings).to_be_visible()
    expect(target).to_be_visible()
    expect(domain).to_contain_text("adds the spectral mode")
    page.select_option('select[data-path="limits.0.crossings"]', "vanmarcke")
    _field(page, "limits.0.max_probability").fill("0.01")
    _field(page, "limits.0.upper").fill("8")
    _field(page, "limits.0.name").fill("peak acceleration")
    _wait_valid(page)
    _shot(page.locator("fieldset:has(.limit-row)"), "editor-limit-fields")
    # a target out of (0, 1): the API's message at the field
    _field(page, "limits.0.max_probability").fill("1.5")
    expect(target.locator(".field-errors li").first).to_be_visible(timeout=15_000)
    _field(page, "limits.0.max_probability").fill("0.01")
    _wait_valid(page)

    # back to the history domain: crossings and target leave the spec, and come back with it
    page.select_option('select[data-path="limits.0.domain"]', "history")
    expect(crossings).to_be_hidden()
    expect(target).to_be_hidden()
    limit = _draft(page)["limits"][0]
    assert limit["domain"] == "history"
    assert "crossings" not in limit and "max_probability" not in limit
    _wait_valid(page)
    # over several road realizations the history limit has a probability: the target applies
    realizations = _field(page, "road.realizations")
    if realizations.count():
        realizations.fill("3")
        expect(target).to_be_visible()
        expect(_field(page, "limits.0.max_probability")).to_have_value("0.01")
        realizations.fill("")
        expect(target).to_be_hidden()
    page.select_option('select[data-path="limits.0.domain"]', "spectral")
    expect(crossings.locator("select")).to_have_value("vanmarcke")
    expect(_field(page, "limits.0.max_probability")).to_have_value("0.01")
    _wait_valid(page)

    spec = _draft(page)
    assert spec["limits"][0] == {
        "name": "peak acceleration",
        "output": "acceleration",
        "statistic": "abs_max",
        "upper": 8,
        "domain": "spectral",
        "crossings": "vanmarcke",
        "max_probability": 0.01,
    }
    r = http.post("/api/v1/estimate", json=spec)
    assert r.status_code == 200, r.text
    # and the service refuses the target where the editor hides it (a history limit, one road)
    bad = {**spec, "limits": [{**spec["limits"][0], "domain": "history", "crossings": None}]}
    del bad["limits"][0]["crossings"]
    r = http.post("/api/v1/estimate", json=bad)
    assert r.status_code == 422
    assert any("max_probability" in e["field"] for e in r.json()["detail"]), r.text


def test_the_full_car_s_axles_take_their_elements_in_the_panel(session: Session) -> None:
    """The ride models' element slots are the axles: the panel puts a front axle's elements
    under ``model.front`` (c1 split into the damper, the table the engine's), the service
    accepts the draft, and the lift-off button bounds that axle's contact force."""
    session.log.allow_console(r"status of 422")
    page = session.open()
    http = session.service.http
    _wait_valid(page)
    page.locator('#model-picker input[value="full_car"]').check()
    _wait_valid(page)
    panel = page.locator("#elements-panel")
    expect(panel).to_be_visible()
    expect(panel.locator('select[data-element="damper:front"]')).to_have_value("none")
    expect(panel.locator('select[data-element="damper:rear"]')).to_have_value("none")
    c1 = float(_field(page, "model.front.c1").input_value())
    panel.locator('input[data-element="tire:front"][value="unilateral"]').check()
    page.select_option('select[data-element="damper:front"]', "bilinear")
    expect(_card(page, "model.front.c1")).to_have_count(0)
    expect(_card(page, "model.rear.c1")).to_have_count(1)
    expect(_field(page, "model.front.damper.rebound")).to_have_value(f"{1.5 * c1:g}")
    panel.locator('input[data-element="bump_stop:front"]').check()
    expect(page.locator('[data-table="model.front.bump_stop.table"] tbody tr')).to_have_count(
        len(
            http.get("/api/v1/schema").json()["$defs"]["StopSpec"]["properties"]["table"]["default"]
        )
    )
    _field(page, "model.front.bump_stop.clearance").fill("0.06")
    page.click("#airborne-front")
    expect(
        page.locator('[data-path="outputs"] input[value="front_left_contact_force"]')
    ).to_be_checked()
    _wait_valid(page)
    page.set_viewport_size({"width": 1280, "height": 1000})
    panel.scroll_into_view_if_needed()
    _shot(panel, "editor-elements-full-car")
    front = _draft(page)["model"]["front"]
    assert "c1" not in front and front["tire"] == "unilateral"
    assert front["damper"] == {"compression": 0.5 * c1, "rebound": 1.5 * c1}
    assert front["bump_stop"] == {"clearance": 0.06}
    rear = _draft(page)["model"]["rear"]
    assert "damper" not in rear and "c1" in rear
    check = http.post("/api/v1/estimate", json=_draft(page))
    assert check.status_code == 200, check.text
