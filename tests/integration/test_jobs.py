"""A job through the real service: submit, poll with progress, the CLI's result, the artifacts."""

from __future__ import annotations

import copy
import csv
import io
import json
import os
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

from app.contract.presets import load_preset

from .support import ROOT, Service, medium_spec, small_spec

pytestmark = pytest.mark.integration

BLAS_ONE_THREAD = {
    "OMP_NUM_THREADS": "1",
    "OPENBLAS_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
    "NUMBA_NUM_THREADS": "1",
}


class CLIRun:
    """``fuzzyride run SPEC --out DIR`` for ``spec``, started at once in a subprocess (so that
    it runs on the second core while the service's one worker process computes the same
    spec); :meth:`result` waits for it and reads its result.json."""

    def __init__(self, spec: dict[str, Any], folder: Path) -> None:
        folder.mkdir(parents=True, exist_ok=True)
        path = folder / "spec.json"
        path.write_text(json.dumps(spec), encoding="utf-8")
        self.out = folder / "out"
        # The workers pin BLAS to one thread per process; so does this run. (The road synthesis
        # is a BLAS matrix product, whose last bit depends on how many threads share it.)
        env = {**os.environ, **BLAS_ONE_THREAD}
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "app.cli", "run", str(path), "--out", str(self.out)],
            cwd=ROOT,
            env=env,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
        )

    def result(self) -> dict[str, Any]:
        try:
            _, err = self.proc.communicate(timeout=180)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.communicate()
            raise
        assert self.proc.returncode == 0, f"fuzzyride run exited {self.proc.returncode}: {err}"
        doc: dict[str, Any] = json.loads((self.out / "result.json").read_text(encoding="utf-8"))
        return doc

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.communicate()


SideBySide = tuple[dict[str, Any], dict[str, Any], list[tuple[float, str]], CLIRun]
"""The submit response, the finished job, the (progress, stage) pairs seen, the CLI run."""


@pytest.fixture
def beside_cli(
    service: Service, tmp_path: Path
) -> Iterator[Callable[[dict[str, Any], float], SideBySide]]:
    """Submit a spec and start :class:`CLIRun` on it at once (the two compute it side by side),
    then poll the job until it finished (within ``timeout`` s) and assert that it succeeded; any
    CLI run still running after the test (it failed) is killed."""
    runs: list[CLIRun] = []

    def run(spec: dict[str, Any], timeout: float) -> SideBySide:
        submitted = service.submit(spec)
        runs.append(CLIRun(spec, tmp_path / "cli"))
        doc, seen = poll_progress(service, submitted["id"], timeout)
        assert doc["status"] == "succeeded", doc
        return submitted, doc, seen, runs[-1]

    yield run
    for cli in runs:
        cli.stop()


def first_difference(a: Any, b: Any, path: str = "") -> str | None:
    if type(a) is not type(b):
        return f"{path}: {type(a).__name__} != {type(b).__name__}"
    if isinstance(a, dict):
        for k in sorted(set(a) | set(b)):
            if k not in a or k not in b:
                return f"{path}.{k}: missing on one side"
            d = first_difference(a[k], b[k], f"{path}.{k}")
            if d:
                return d
        return None
    if isinstance(a, list):
        if len(a) != len(b):
            return f"{path}: length {len(a)} != {len(b)}"
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            d = first_difference(x, y, f"{path}[{i}]")
            if d:
                return d
        return None
    return None if a == b else f"{path}: {a!r} != {b!r}"


def assert_same_result(service_doc: dict[str, Any], cli_doc: dict[str, Any]) -> None:
    a, b = dict(service_doc), dict(cli_doc)
    assert isinstance(a.pop("elapsed_s"), float)
    b.pop("elapsed_s")
    diff = first_difference(a, b)
    assert diff is None, f"service and CLI results differ at {diff}"


def poll_progress(service: Service, job_id: str, timeout: float) -> tuple[dict[str, Any], list]:
    """Poll until the job finishes; the (progress, stage) pairs seen on the way."""
    seen: list[tuple[float, str]] = []
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        doc = service.job(job_id)
        if doc["status"] == "running" and (not seen or seen[-1] != (doc["progress"], doc["stage"])):
            seen.append((doc["progress"], doc["stage"]))
        if doc["status"] in ("succeeded", "failed", "cancelled"):
            return doc, seen
        time.sleep(0.03)
    raise AssertionError(f"job {job_id} did not finish in {timeout} s:\n{service.worker.tail()}")


def check_artifacts(service: Service, job_id: str, doc: dict[str, Any]) -> None:
    http = service.http
    base = f"/api/v1/analyses/{job_id}"
    names = http.get(f"{base}/figures").json()
    assert "inputs" in names and "convergence" in names
    assert any(n.startswith("envelope-") for n in names)
    for name in names:
        r = http.get(f"{base}/figures/{name}")
        assert r.status_code == 200, (name, r.text)
        fig = r.json()
        assert "data" in fig and "layout" in fig, name
    assert http.get(f"{base}/figures/no-such-figure").status_code == 404
    r = http.get(f"{base}/report.html")
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/html")
    assert "<html" in r.text.lower() and "plotly" in r.text.lower()
    assert r.headers.get("content-encoding") == "gzip"  # large bodies travel compressed
    r = http.get(f"{base}/export.csv")
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/csv")
    rows = list(csv.DictReader(io.StringIO(r.text)))
    kinds = {row["kind"] for row in rows}
    assert {"history", "envelope"} <= kinds
    bounds = [row for row in rows if row["kind"] == "history"]
    output = next(iter(doc["outputs"]))
    first = doc["outputs"][output]["history"][0]
    match = [r for r in bounds if r["output"] == output and float(r["alpha"]) == first["alpha"]]
    assert match and float(match[0]["lower"]) == first["lower"]
    assert len(http.get(f"{base}/export.csv", params={"table": "bounds"}).text) < len(r.text)


def test_submit_poll_result_identical_to_cli(
    service: Service, beside_cli: Callable[..., SideBySide]
) -> None:
    job, doc, seen, cli = beside_cli(small_spec("identical"), 90)
    assert job["status"] == "queued" and job["attempts"] == 0
    assert doc["progress"] == 1.0 and doc["attempts"] == 1 and doc["parts"] == 1
    assert doc["running_s"] > 0 and doc["queued_s"] >= 0 and doc["evaluations"] > 0
    # progress moved while it ran, with a stage text
    assert seen, "never saw the job running"
    assert any(0.0 < p < 1.0 for p, _ in seen), seen
    assert all(stage for _, stage in seen)

    r = service.http.get(f"/api/v1/analyses/{job['id']}/result")
    assert r.status_code == 200
    result = r.json()
    assert_same_result(result, cli.result())
    assert result["evaluations"] == doc["evaluations"]
    check_artifacts(service, job["id"], result)
    spec_back = service.http.get(f"/api/v1/analyses/{job['id']}/spec").json()
    assert spec_back == result["spec"]


def full_car_spec(name: str = "full-car") -> dict[str, Any]:
    """The full-car preset cut to a few seconds of work: every mode, a limit on a corner."""
    spec = copy.deepcopy(load_preset("full-car"))
    spec["name"] = name
    spec["optimizer"].update(points=4, max_iterations=5)
    spec["monte_carlo"]["samples"] = 8
    spec["analysis"].update(envelope_pool=8, modes=["history", "envelope", "spectral"])
    spec["road"]["duration"] = 1.0
    spec["outputs"] = ["seat_acceleration", "roll_acceleration", "rear_left_contact_force"]
    spec["limits"] = [
        {"name": "lift-off", "output": "rear_left_contact_force", "statistic": "min", "lower": 0.0}
    ]
    return spec


def test_a_full_car_job_runs_on_the_workers_as_on_the_cli(
    service: Service, beside_cli: Callable[..., SideBySide]
) -> None:
    """The full car with a seat through the queue and a real worker: the same result as the CLI,
    its figures and report (with the model's schematic) served."""
    job, _doc, _seen, cli = beside_cli(full_car_spec(), 240)
    result = service.http.get(f"/api/v1/analyses/{job['id']}/result").json()
    assert_same_result(result, cli.result())
    assert set(result["static_loads"]) == {"front_left", "front_right", "rear_left", "rear_right"}
    assert result["outputs"]["roll_acceleration"]["unit"] == "rad/s^2"
    assert result["limits"][0]["output"] == "rear_left_contact_force"
    check_artifacts(service, job["id"], result)
    report = service.http.get(f"/api/v1/analyses/{job['id']}/report.html").text
    assert "model-schematic" in report and "data-param='model.front.k_arb'" in report


def paper_nonlinear_spec() -> dict[str, Any]:
    """The paper-nonlinear preset (unilateral tire, bilinear damper, both stops; its limits on
    lift-off and harshness) cut to a few seconds of work: a 2 s road, small search budgets."""
    spec = copy.deepcopy(load_preset("paper-nonlinear"))
    spec["name"] = "paper-nonlinear-cut"
    spec["optimizer"].update(points=6, max_iterations=8)
    spec["monte_carlo"]["samples"] = 16
    spec["analysis"]["envelope_pool"] = 16
    spec["road"]["duration"] = 2.0
    return spec


def test_the_paper_nonlinear_job_runs_on_the_workers_as_on_the_cli(
    service: Service, beside_cli: Callable[..., SideBySide]
) -> None:
    """The nonlinear quarter car through the queue and a real worker: the same result as the
    CLI; the peak acceleration's bounds with the stops' impacts, the possibility of lift-off
    from ``airborne_fraction``, the elements' force laws and the worst-case histories with the
    time each element acts served as figures, the report naming the elements."""
    job, _doc, _seen, cli = beside_cli(paper_nonlinear_spec(), 240)
    jid = job["id"]
    result = service.http.get(f"/api/v1/analyses/{jid}/result").json()
    assert_same_result(result, cli.result())
    contact = result["outputs"]["contact_force"]
    widest = min(contact["airborne_fraction"], key=lambda b: b["alpha"])
    assert 0.0 <= widest["lower"] < widest["upper"] <= 1.0  # some cars of the cut lift off
    acc = min(result["outputs"]["acceleration"]["history"], key=lambda b: b["alpha"])
    assert acc["lower"] < 0.0 < acc["upper"]
    lift_off = next(li for li in result["limits"] if li["name"] == "lift-off")
    assert lift_off["statistic"] == "airborne_fraction" and lift_off["possibility"] > 0.0
    names = service.http.get(f"/api/v1/analyses/{jid}/figures").json()
    assert {"elements", "worst-histories-acceleration"} <= set(names), names
    worst = service.http.get(f"/api/v1/analyses/{jid}/figures/worst-histories-acceleration").json()
    shaded = {t.get("name", "") for t in worst["data"]}
    assert any("lift-off" in n or "stop" in n for n in shaded), shaded
    histories = result["outputs"]["acceleration"]["worst_histories"]
    assert histories and any(sum(h["active_time"].values()) > 0.0 for h in histories)
    check_artifacts(service, jid, result)
    report = service.http.get(f"/api/v1/analyses/{jid}/report.html").text
    assert "unilateral tire (lift-off), a bilinear damper, a bump stop and a rebound stop" in report


def test_split_job_runs_as_parts_with_the_same_result(
    service: Service, beside_cli: Callable[..., SideBySide]
) -> None:
    job, doc, seen, cli = beside_cli(medium_spec("split"), 150)
    assert doc["parts"] > 1, "a job over the split threshold runs as parts"
    assert any(stage.startswith("part ") for _, stage in seen), seen
    result = service.http.get(f"/api/v1/analyses/{job['id']}/result").json()
    assert_same_result(result, cli.result())
    # the parts' intermediate results are gone after the merge
    keys = service.redis.client().keys(f"fuzzyride:job:{job['id']}:parts")
    assert keys == []


def test_idempotency_key_returns_the_same_job(service: Service) -> None:
    spec = small_spec("idempotent")
    spec["optimizer"]["seed"] = 11
    first = service.http.post("/api/v1/analyses", json=spec, headers={"Idempotency-Key": "k-1"})
    again = service.http.post("/api/v1/analyses", json=spec, headers={"Idempotency-Key": "k-1"})
    assert first.status_code == again.status_code == 202
    assert first.json()["id"] == again.json()["id"]
    assert again.headers.get("idempotent-replayed") == "true"
    assert first.headers["location"] == f"/api/v1/analyses/{first.json()['id']}"
    other = dict(spec, name="another")
    r = service.http.post("/api/v1/analyses", json=other, headers={"Idempotency-Key": "k-1"})
    assert r.status_code == 422
    assert r.json()["detail"][0]["field"] == "Idempotency-Key"
    service.wait_status(first.json()["id"], {"succeeded"}, 90)


def test_list_result_before_finish_and_delete(service: Service) -> None:
    a = service.submit(small_spec("list-a"))
    b = service.submit(small_spec("list-b"))
    r = service.http.get(f"/api/v1/analyses/{b['id']}/result")
    if service.job(b["id"])["status"] != "succeeded":
        assert r.status_code == 409 and "not ready" in r.json()["detail"]
    page = service.http.get("/api/v1/analyses", params={"limit": 2}).json()
    assert [j["id"] for j in page["items"]] == [b["id"], a["id"]]  # newest first
    assert page["total"] >= 2 and page["limit"] == 2
    if page["total"] > 2:
        assert page["next_offset"] == 2
    # a live job cannot be deleted
    if service.job(b["id"])["status"] in ("queued", "running"):
        assert service.http.delete(f"/api/v1/analyses/{b['id']}").status_code == 409
    for j in (a, b):
        service.wait_status(j["id"], {"succeeded"}, 90)
    assert service.http.delete(f"/api/v1/analyses/{a['id']}").status_code == 204
    assert service.http.get(f"/api/v1/analyses/{a['id']}").status_code == 404
    assert service.http.get(f"/api/v1/analyses/{a['id']}/result").status_code == 404
    assert service.redis.client().keys(f"fuzzyride:job:{a['id']}*") == []
    assert service.http.delete(f"/api/v1/analyses/{a['id']}").status_code == 404


def test_unknown_id_is_404_not_pending(service: Service) -> None:
    for path in ("", "/result", "/figures", "/report.html", "/export.csv", "/spec"):
        r = service.http.get(f"/api/v1/analyses/{'0' * 32}{path}")
        assert r.status_code == 404, path
        assert "no analysis" in r.json()["detail"]
    assert service.http.post(f"/api/v1/analyses/{'0' * 32}/cancel").status_code == 404


def test_ready_and_catalog(service: Service) -> None:
    r = service.http.get("/readyz")
    assert r.status_code == 200, r.text
    assert service.worker.name in r.json()["workers"]
    assert service.http.get("/healthz").json()["status"] == "ok"
    presets = service.http.get("/api/v1/presets").json()
    assert {"paper", "quick"} <= {p["name"] for p in presets}
    paper = service.http.get("/api/v1/presets/paper").json()
    est = service.http.post("/api/v1/estimate", json=paper).json()
    # the paper case expects about 50,000 evaluations, at most three times that
    assert 40_000 < est["estimated_evaluations"] < est["most_evaluations"]
    assert est["uncertain_parameters"]
    assert service.http.get("/api/v1/presets/nope").status_code == 404
    classes = service.http.get("/api/v1/iso8608-classes").json()
    assert [c["name"] for c in classes] == list("ABCDEFGH")
    assert service.http.get("/api/v1/schema").json()["title"] == "Spec"
    js = service.http.get("/static/plotly.min.js")
    assert js.status_code == 200 and len(js.content) > 1_000_000
    assert service.http.get("/").status_code == 200


def test_split_job_with_limits_and_influence_matches_the_cli(
    service: Service, beside_cli: Callable[..., SideBySide]
) -> None:
    """The service's merge task runs the same post-processing as the CLI: limits and influence."""
    spec = medium_spec("limits")
    spec["road"]["duration"] = 2.0
    spec["analysis"]["influence"] = True
    spec["limits"] = [
        {"name": "lift-off", "output": "contact_force", "statistic": "min", "lower": 0.0},
        {"name": "comfort", "output": "acceleration", "statistic": "rms", "upper": 1.0},
    ]
    job, doc, _, cli = beside_cli(spec, 300)
    assert doc["parts"] > 1
    result = service.http.get(f"/api/v1/analyses/{job['id']}/result").json()
    assert [lim["name"] for lim in result["limits"]] == ["lift-off", "comfort"]
    # a limit decided by the computed levels alone needs no extra level (and no evaluation)
    assert all((lim["evaluations"] > 0) == (lim["refinements"] > 0) for lim in result["limits"])
    assert all(0.0 <= lim["necessity"] <= lim["possibility"] <= 1.0 for lim in result["limits"])
    assert result["outputs"]["acceleration"]["influence"]
    assert_same_result(result, cli.result())
