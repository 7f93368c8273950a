"""The nonlinear elements in the spec (model.tire, model.damper, model.bump_stop,
model.rebound_stop): validation naming the field, the routing to the nonlinear simulator, the
airborne_fraction statistic and the paper-nonlinear preset."""

from __future__ import annotations

import copy
import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from pydantic import ValidationError

from app.analysis.problem import build_problem, nonlinear_setup
from app.contract.field_errors import format_errors
from app.contract.presets import load_preset
from app.contract.spec import parse_spec
from app.engine.nonlinear import ADAMS_STOP_TABLE

PAPER = load_preset("paper")


def paper(**model: Any) -> dict[str, Any]:
    """The paper spec with ``model`` fields set (None deletes one)."""
    data = copy.deepcopy(PAPER)
    for k, v in model.items():
        if v is None:
            data["model"].pop(k, None)
        else:
            data["model"][k] = v
    return data


def errors(data: dict[str, Any]) -> list[dict[str, str]]:
    with pytest.raises(ValidationError) as info:
        parse_spec(data)
    return format_errors(info.value)


def test_the_paper_spec_is_unchanged_and_linear() -> None:
    spec = parse_spec(PAPER)
    assert spec.model.nonlinear_elements == ()
    assert nonlinear_setup(spec) is None
    dumped = spec.model_dump(mode="json")["model"]
    assert set(dumped) == set(PAPER["model"])


def test_elements_parse_with_fuzzy_rates_and_the_default_stop_table() -> None:
    tri = {"type": "triangular", "lower": 3000.0, "peak": 4000.0, "upper": 5000.0}
    spec = parse_spec(
        paper(
            c1=None,
            tire="unilateral",
            damper={"compression": 1500.0, "rebound": tri},
            bump_stop={"clearance": 0.05},
            rebound_stop={
                "clearance": {"type": "triangular", "lower": 0.05, "peak": 0.06, "upper": 0.07}
            },
        )
    )
    assert spec.model.nonlinear_elements == (
        "model.tire",
        "model.damper",
        "model.bump_stop",
        "model.rebound_stop",
    )
    unc = spec.uncertain_parameters()
    assert "model.damper.rebound" in unc and "model.rebound_stop.clearance" in unc
    assert "model.c1" not in spec.parameters()
    assert [tuple(p) for p in spec.model.bump_stop.table] == list(ADAMS_STOP_TABLE)  # type: ignore[union-attr]
    setup = nonlinear_setup(spec)
    assert setup is not None and setup.damper == "bilinear" and setup.tire == "unilateral"
    problem = build_problem(spec)
    assert "model.damper.rebound" in problem.parameter_names
    assert "model.c1" not in problem.parameter_names
    # the dump round-trips
    again = parse_spec(json.loads(json.dumps(spec.model_dump(mode="json"))))
    assert again.model.nonlinear_elements == spec.model.nonlinear_elements


@pytest.mark.parametrize(
    "model, field, fragment",
    [
        (
            {"damper": {"compression": 1000.0, "rebound": 2000.0}},
            "model",
            "model.c1 and model.damper",
        ),
        ({"c1": None}, "model.c1", "field required"),
        (
            {"c1": None, "damper": {"compression": -1.0, "rebound": 2000.0}},
            "model.damper.compression",
            "positive",
        ),
        (
            {
                "c1": None,
                "damper": {"type": "table", "points": [[-1, -500], [0, 0], [1, 400], [0.5, 600]]},
            },
            "model.damper.points",
            "strictly increasing",
        ),
        (
            {"c1": None, "damper": {"type": "table", "points": [[-1, -500], [0, 0], [1, -100]]}},
            "model.damper.points",
            "negative slope",
        ),
        (
            {
                "c1": None,
                "damper": {
                    "type": "degressive",
                    "compression": 1000.0,
                    "rebound": 2000.0,
                    "rebound_degressivity": -0.5,
                },
            },
            "model.damper.rebound_degressivity",
            "negative slope",
        ),
        ({"bump_stop": {"clearance": 0.0}}, "model.bump_stop.clearance", "> 0"),
        (
            {"rebound_stop": {"clearance": 0.05, "table": [[0, 0], [0.01, 500], [0.02, 400]]}},
            "model.rebound_stop.table",
            "negative slope",
        ),
        (
            {"rebound_stop": {"clearance": 0.05, "table": [[0, 0], [0.02, 500], [0.01, 800]]}},
            "model.rebound_stop.table",
            "strictly increasing",
        ),
        ({"tire": "sticky"}, "model.tire", ""),
    ],
)
def test_bad_elements_are_refused_naming_the_field(
    model: dict[str, Any], field: str, fragment: str
) -> None:
    errs = errors(paper(**model))
    assert any(e["field"] == field and fragment in e["message"] for e in errs), errs


@pytest.mark.parametrize(
    "damper, field",
    [
        ({"compression": 900.0, "rebound": -5.0}, "model.front.damper.rebound"),
        ({"type": "table", "points": [[-1, -500], [0, 0], [1, -100]]}, "model.front.damper.points"),
    ],
)
def test_an_axle_s_bad_damper_is_named_by_its_spec_path(damper: dict[str, Any], field: str) -> None:
    """The error names the field as the spec writes it (no union tag such as ``bilinear``):
    the CLI's one line, the API's 422 and the dashboard's field all use this path."""
    data = copy.deepcopy(load_preset("full-car-nonlinear"))
    data["model"]["front"]["damper"] = damper
    assert field in [e["field"] for e in errors(data)]


def test_an_explicit_null_c1_beside_a_damper_is_the_damper_alone() -> None:
    """``"c1": null`` (as a JSON client writes an unset field) is c1 left out: with a damper the
    spec is valid, without one the error names model.c1 (the validators never see the None)."""
    damper = {"compression": 1000.0, "rebound": 3000.0}
    data = paper(c1=None, damper=damper)
    data["model"]["c1"] = None
    spec = parse_spec(data)
    assert spec.model.c1 is None and spec.model.damper is not None
    bare = paper(c1=None)
    bare["model"]["c1"] = None
    assert [e["field"] for e in errors(bare)] == ["model.c1"]


def test_spectral_mode_with_elements_names_them() -> None:
    data = load_preset("paper-spectral")
    data["model"]["tire"] = "unilateral"
    data["model"]["bump_stop"] = {"clearance": 0.05}
    (err,) = errors(data)
    assert "spectral mode is linear" in err["message"]
    assert "model.tire" in err["message"] and "model.bump_stop" in err["message"]


def test_cli_refuses_both_c1_and_damper_with_exit_2(tmp_path: Path) -> None:
    bad = tmp_path / "both.json"
    bad.write_text(json.dumps(paper(damper={"compression": 1000.0, "rebound": 2000.0})))
    proc = subprocess.run(
        [sys.executable, "-m", "app.cli", "validate", str(bad)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "model.c1 and model.damper" in lines[0], proc.stderr


def test_api_refuses_a_bad_stop_table_with_422() -> None:
    from fastapi.testclient import TestClient

    from app.api import create_app
    from app.api.deps import get_service
    from app.contract.guards import Limits
    from app.jobs.memory_store import MemoryJobStore, MemoryQueue
    from app.jobs.service import JobService
    from app.settings import Settings

    memory = JobService(MemoryJobStore(), MemoryQueue(), limits=Limits(), max_attempts=3)
    app = create_app(Settings(redis_url="redis://127.0.0.1:1/0", redis_connect_timeout_s=0.2))
    app.dependency_overrides[get_service] = lambda: memory
    data = paper(bump_stop={"clearance": 0.05, "table": [[0, 0], [0.02, 500], [0.01, 800]]})
    with TestClient(app) as client:
        r = client.post("/api/v1/estimate", json=data)
        assert r.status_code == 422, r.text
        assert r.json()["detail"][0]["field"].startswith("model.bump_stop.table"), r.text
        ok = copy.deepcopy(data)
        ok["model"]["bump_stop"] = {"clearance": 0.05}
        assert client.post("/api/v1/estimate", json=ok).status_code == 200


def test_the_schema_offers_the_engines_default_stop_table() -> None:
    """GET /api/v1/schema carries the stop table a stop without ``table`` gets (the engine's
    ADAMS/Car table), so that the dashboard's stop editor starts from it and keeps no copy."""
    from fastapi.testclient import TestClient

    from app.api import create_app
    from app.settings import Settings

    app = create_app(Settings(redis_url="redis://127.0.0.1:1/0", redis_connect_timeout_s=0.2))
    with TestClient(app) as client:
        schema = client.get("/api/v1/schema").json()
    offered = schema["$defs"]["StopSpec"]["properties"]["table"]["default"]
    assert offered == [list(p) for p in ADAMS_STOP_TABLE]
    spec = parse_spec(paper(bump_stop={"clearance": 0.05}))
    assert spec.model.bump_stop is not None
    assert [list(p) for p in spec.model.bump_stop.table] == offered


def test_problem_routes_to_the_nonlinear_simulator_and_counts_lift_off() -> None:
    """A unilateral tire on a class-E road: the contact force's minimum is 0 and the airborne
    share positive; the same spec with a linear tire pulls (negative minimum) and its
    airborne_fraction counts the samples of negative contact force."""
    base = paper(tire="unilateral")
    base["road"]["G0"] = 4096e-6
    base["road"]["duration"] = 3.0
    base["outputs"] = ["acceleration", "contact_force"]
    base["analysis"]["statistics"] = ["extremes", "airborne_fraction"]
    spec = parse_spec(base)
    res = build_problem(spec).simulate({}, histories=True)
    assert res.fractions is not None
    assert res.minimum["contact_force"][0] == 0.0
    share = float(np.mean(res.histories["contact_force"][0] <= 0.0))  # type: ignore[index]
    assert share > 0.01
    assert abs(res.fractions["airborne"][0] - share) <= 2.0 / res.n_steps
    base["model"]["tire"] = "linear"
    lin = parse_spec(base)
    setup = nonlinear_setup(lin)
    assert setup is not None and setup.names == ()
    res = build_problem(lin).simulate({}, histories=True)
    h = res.histories["contact_force"][0]  # type: ignore[index]
    assert res.minimum["contact_force"][0] < 0.0
    assert res.fractions is not None
    assert abs(res.fractions["airborne"][0] - float(np.mean(h < 0.0))) <= 1.0 / res.n_steps


def test_paper_nonlinear_runs_end_to_end_through_the_cli(tmp_path: Path) -> None:
    """The preset (with a small budget and a 2 s road) through ``fuzzyride run``: bounds of the
    peak acceleration, the contact force's minimum 0 (the unilateral tire), the bump stop
    reached, and the lift-off limit's possibility from airborne_fraction."""
    out = tmp_path / "out"
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "app.cli",
            "run",
            "preset:paper-nonlinear",
            *("--set", "optimizer.max_iterations=5", "--set", "road.duration=2"),
            *("--set", "analysis.envelope_pool=32", "--set", "monte_carlo.samples=20"),
            *("--out", str(out)),
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr
    doc = json.loads((out / "result.json").read_text())
    outs = doc["outputs"]
    assert {b["alpha"] for b in outs["acceleration"]["history"]} == {0.0, 0.5, 1.0}
    assert all(b["lower"] == 0.0 for b in outs["contact_force"]["history"])
    assert min(b["lower"] for b in outs["working_space"]["history"]) < -0.05  # the bump stop
    fractions = outs["contact_force"]["airborne_fraction"]
    assert all(0.0 <= b["lower"] <= b["upper"] <= 1.0 for b in fractions)
    (lift,) = [lim for lim in doc["limits"] if lim["name"] == "lift-off"]
    assert lift["statistic"] == "airborne_fraction" and lift["possibility"] > 0.0
    assert (out / "report.html").exists()
    # the elements' figure: the bilinear law and the ADAMS table at the clearance, drawn as given
    from app.contract.results import AnalysisResult
    from app.rendering.figures.registry import build_figure, figure_names

    result = AnalysisResult.model_validate(doc)
    assert "elements" in figure_names(result)
    damper, bump, rebound = build_figure(result, "elements").data
    v, f = np.asarray(damper.x), np.asarray(damper.y)
    np.testing.assert_allclose(f, np.where(v < 0, 1500.0 * v, 4500.0 * v), rtol=1e-12)
    x, y = np.asarray(bump.x), np.asarray(bump.y)
    xs, ys = np.array(ADAMS_STOP_TABLE).T
    np.testing.assert_allclose(-y, np.interp(-x - 0.05, xs, ys), rtol=1e-12, atol=1e-9)
    assert np.min(np.asarray(rebound.x)) == pytest.approx(0.03)


def test_simulate_writes_the_element_forces_and_the_shares(tmp_path: Path) -> None:
    """``fuzzyride simulate preset:paper-nonlinear --element-forces``: the damper's and the stops'
    forces as histories (the bump stop's zero up to its clearance, positive past it), the shares
    of the duration airborne and on the stops; contact_force among the outputs."""
    out = tmp_path / "sim"
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "app.cli",
            "simulate",
            "preset:paper-nonlinear",
            "--element-forces",
            *("--set", "road.duration=4", "--out", str(out)),
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr
    doc = json.loads((out / "simulation.json").read_text())
    assert set(doc["fractions"]) == {"airborne", "bump_stop", "rebound_stop"}
    assert "share of the duration" in proc.stdout
    ws = np.array(doc["outputs"]["working_space"])
    bump = np.array(doc["element_forces"]["bump_stop_force"])
    assert np.all(bump[-ws <= 0.05] == 0.0)
    assert np.all(bump[-ws > 0.0501] > 0.0) and np.any(-ws > 0.0501)
    assert np.mean(-ws > 0.05) == pytest.approx(doc["fractions"]["bump_stop"], abs=1e-3)
    header = (out / "simulation.csv").read_text().splitlines()[3]
    assert header.endswith("damper_force_N,bump_stop_force_N,rebound_stop_force_N")
    assert min(doc["outputs"]["contact_force"]) == 0.0


def test_the_three_damper_forms_of_one_force_law_agree_through_the_spec() -> None:
    """A bilinear damper (1500 / 4500 N·s/m), the degressive form with zero degressivity and a
    table through the same lines give the same simulation through the spec and the problem (to
    1e-9 of each output's range: the same force law in three spellings)."""
    dampers = [
        {"compression": 1500.0, "rebound": 4500.0},
        {"type": "degressive", "compression": 1500.0, "rebound": 4500.0},
        {"type": "table", "points": [[-2.0, -3000.0], [0.0, 0.0], [2.0, 9000.0]]},
    ]
    results = []
    for damper in dampers:
        data = paper(c1=None, damper=damper, tire="unilateral", bump_stop={"clearance": 0.04})
        data["road"]["G0"] = 2048e-6
        data["road"]["duration"] = 2.0
        data["outputs"] = ["acceleration", "working_space", "contact_force"]
        results.append(build_problem(parse_spec(data)).simulate({}, histories=True))
    first = results[0]
    assert first.fractions is not None and first.fractions["bump_stop"][0] > 0.0
    for other in results[1:]:
        for name in first.outputs:
            h0 = first.histories[name][0]  # type: ignore[index]
            h1 = other.histories[name][0]  # type: ignore[index]
            assert np.max(np.abs(h1 - h0)) <= 1e-9 * np.ptp(h0), name
