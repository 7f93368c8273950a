"""Robust design through the real service: Redis, Celery worker(s), the live API.

A design job's generations run as chords of ``design`` parts spread over the workers; the best
design must be exactly the one the local driver (:func:`app.design.run_design`, what
``fuzzyride design`` runs) finds, whatever the number of workers; progress is reported per
generation, and cancelling stops the generation loop.
"""

from __future__ import annotations

import copy
import itertools
import signal
import time
from collections.abc import Callable
from typing import Any

import pytest

from app.contract.spec import parse_spec
from app.design import design_section, run_design
from tests.factories import c1_design

from .support import LiveAPI, RedisServer, Service, WorkerProcess, small_spec, wait_for

pytestmark = pytest.mark.integration


def design_spec(designs: int = 24, population: int = 8, name: str = "design") -> dict[str, Any]:
    """A spectral design problem: c1 over [300, 6000] N·s/m, the α = 0 worst case of the RMS
    sprung-mass acceleration under fuzzy m1, m2, k2, the spectral mode only (cheap inner runs)."""

    def tri(lo: float, peak: float, hi: float) -> dict[str, Any]:
        return {"type": "triangular", "lower": lo, "peak": peak, "upper": hi}

    return {
        "name": name,
        "model": {
            "m1": tri(250.0, 300.0, 350.0),
            "m2": tri(35.0, 40.0, 45.0),
            "k1": 20000.0,
            "c1": 1000.0,
            "k2": tri(160000.0, 180000.0, 200000.0),
        },
        "road": {
            "type": "iso8608",
            "G0": 1e-4,
            "n0": 0.1,
            "w": 2.0,
            "band": [0.01, 10.0],
            "velocity": 20.0,
            "duration": 1.0,
            "harmonics": 50,
        },
        "outputs": ["acceleration", "working_space"],
        "alpha_levels": [0.0, 1.0],
        "analysis": {"modes": ["spectral"]},
        "optimizer": {"method": "robust", "points": 6, "max_iterations": 8},
        "monte_carlo": {"samples": 0},
        "design": c1_design(population=population, budget={"designs": designs}),
    }


_LOCAL: dict[int, dict[str, Any]] = {}


def local_section(designs: int = 24) -> dict[str, Any]:
    """The design section the local driver gives (here, in this process), cached per budget."""
    if designs not in _LOCAL:
        spec = parse_spec(design_spec(designs))
        _, docs = run_design(spec, workers=1)
        _LOCAL[designs] = design_section(spec, docs)
    return _LOCAL[designs]


def watch(http: Any, job_id: str, timeout: float) -> tuple[dict[str, Any], list[tuple[float, str]]]:
    """Poll the job until it is finished; its last document and every (progress, stage) seen."""
    seen: list[tuple[float, str]] = []
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        doc: dict[str, Any] = http.get(f"/api/v1/analyses/{job_id}").json()
        seen.append((float(doc["progress"]), str(doc.get("stage") or "")))
        if doc["status"] in ("succeeded", "failed", "cancelled"):
            return doc, seen
        time.sleep(0.05)
    raise AssertionError(f"job {job_id} not finished after {timeout:g} s: {seen[-3:]}")


def check_result(http: Any, job_id: str) -> dict[str, Any]:
    r = http.get(f"/api/v1/analyses/{job_id}/result")
    assert r.status_code == 200, r.text
    result: dict[str, Any] = r.json()
    design = result["design"]
    expected = local_section()
    assert design["best"] == expected["best"]  # exactly: same floats
    assert design["objectives"] == expected["objectives"]
    assert design["evaluated"] == expected["evaluated"]
    assert design["designs"] == 24 and design["feasible"]
    # the full analysis of the best design: c1 crisp at the best value
    assert result["spec"]["design"]["variables"] == {"model.c1": [300.0, 6000.0]}
    assert "acceleration" in result["outputs"]
    return result


def test_design_job_matches_the_local_driver_and_reports_progress(service: Service) -> None:
    job = service.submit(design_spec())
    doc, seen = watch(service.http, job["id"], 240)
    assert doc["status"] == "succeeded", (doc, service.worker.tail())
    check_result(service.http, job["id"])
    # progress was reported while the generations ran: strictly between 0 and 1, by generation
    during = [(p, s) for p, s in seen if 0.0 < p < 1.0]
    assert any("design generation" in s for _, s in during), seen
    fractions = [p for p, s in seen if "design generation" in s]
    assert fractions and max(fractions) <= 0.9 + 1e-9
    # the progress never goes back (the best design's analysis follows the designs' 90 %)
    values = [p for p, _ in seen]
    assert all(b >= a - 1e-9 for a, b in itertools.pairwise(values)), values
    assert doc["progress"] == 1.0
    # the report has the design section
    r = service.http.get(f"/api/v1/analyses/{job['id']}/report.html")
    assert r.status_code == 200 and "design" in r.text.lower()


def test_cancel_a_design_job_stops_its_generations(service: Service) -> None:
    spec = design_spec(designs=400, population=4, name="design-cancel")
    job = service.submit(spec)
    jid = job["id"]

    def two_generations_done() -> dict[str, Any] | None:
        d = service.job(jid)
        return d if d["status"] == "running" and d["progress"] >= 0.9 * 8 / 400 - 1e-6 else None

    wait_for(two_generations_done, 120, interval=0.05, what="two design generations")
    r = service.http.post(f"/api/v1/analyses/{jid}/cancel")
    assert r.status_code == 200 and r.json()["status"] == "cancelled", r.text
    service.wait_status(jid, {"cancelled"}, 5)
    parts_then = service.job(jid)["parts"]
    # the generation's parts already sent run (or are skipped) and its callback with them: it
    # must not go on to the next generation
    service.wait_drained()
    after = service.job(jid)
    assert after["status"] == "cancelled" and after["parts"] == parts_then
    assert parts_then < 100  # 400 designs in parts of at most 4 designs would be 100 parts
    assert service.http.get(f"/api/v1/analyses/{jid}/result").status_code == 409
    # the worker is free for the next job
    nxt = service.submit(small_spec("after-design-cancel"))
    service.wait_status(nxt["id"], {"succeeded"}, 120)


def test_two_workers_give_the_same_best_design(
    own_redis: RedisServer,
    start_worker: Callable[..., WorkerProcess],
    start_api: Callable[..., LiveAPI],
) -> None:
    # the first worker as deployed (warmed up before its pool forks), the second as the suite's
    first = start_worker(own_redis.url, name="d1", worker_warm_up=True)
    second = start_worker(own_redis.url, name="d2")
    api = start_api(own_redis.url)
    with api.client() as http:
        r = http.post("/api/v1/analyses", json=copy.deepcopy(design_spec(name="design-2w")))
        assert r.status_code == 202, r.text
        jid = r.json()["id"]
        doc, _ = watch(http, jid, 240)
        assert doc["status"] == "succeeded", (doc, first.tail(), second.tail())
        check_result(http, jid)
    # both workers took design parts; only the first warmed up
    for w in (first, second):
        assert "fuzzyride.run_design_part" in w.log.read_text(errors="replace"), w.tail()
    assert "warmed up in" in first.log.read_text(errors="replace"), first.tail()
    assert "warmed up in" not in second.log.read_text(errors="replace"), second.tail()


def hold_the_requeue_lock_as_a_dead_worker_would(redis_url: str) -> None:
    """The worst moment for a SIGKILL: while the worker holds the lock under which workers
    requeue the messages of lost workers (kombu's ``unacked_mutex``), which then stays until it
    expires. The lock taken here, as kombu takes it, with the configured expiry: the lost part
    must still come back within the test's wait (with kombu's default of 5 minutes it did not)."""
    import redis

    from app.jobs.celery_queue import make_celery
    from app.settings import Settings

    settings = Settings(redis_url=redis_url)
    options = make_celery(settings).conf.broker_transport_options
    name = f"{options['global_keyprefix']}unacked_mutex"
    expire = float(options.get("unacked_mutex_expire", 300))
    client = redis.Redis.from_url(redis_url)
    try:
        client.lock(name, timeout=expire).acquire(blocking=False)  # held by nobody alive
    finally:
        client.close()


def part_in_flight(worker: WorkerProcess) -> str | None:
    """The task id of the design part that ``worker`` last received, once it has received one of
    a generation it dispatched last and not finished it yet; None otherwise."""
    lines = worker.log.read_text(errors="replace").splitlines()
    dispatched = max(
        (i for i, ln in enumerate(lines) if "dispatched design generation" in ln), default=-1
    )
    for line in reversed(lines[dispatched + 1 :]):
        if "fuzzyride.run_design_part[" in line:
            task = line.split("fuzzyride.run_design_part[", 1)[1].split("]", 1)[0]
            return task if line.rstrip().endswith("received") else None
    return None


def test_a_lost_worker_loses_no_design(
    own_redis: RedisServer,
    start_worker: Callable[..., WorkerProcess],
    start_api: Callable[..., LiveAPI],
) -> None:
    """SIGKILL the only worker while a design part runs, and as if it held the requeue lock at
    that moment: the part comes back (visibility timeout) to a restarted worker and the job ends
    with exactly the local driver's designs."""
    # the visibility timeout short (the lost part comes back after it), the time limits below it
    # still far above the longest task (the best design's analysis: about 3 s on a busy machine)
    limits = {"soft_time_limit_s": 8, "hard_time_limit_s": 9, "visibility_timeout_s": 10}
    doomed = start_worker(own_redis.url, name="doomed", **limits)
    api = start_api(own_redis.url)
    spec = design_spec(designs=80, population=8, name="design-survivor")
    with api.client() as http:
        r = http.post("/api/v1/analyses", json=spec)
        assert r.status_code == 202, r.text
        jid = r.json()["id"]

        def two_generations() -> bool:
            d = http.get(f"/api/v1/analyses/{jid}").json()
            return bool(d["status"] == "running" and d["progress"] >= 0.9 * 16 / 80 - 1e-6)

        wait_for(two_generations, 120, interval=0.02, what="two design generations")
        # the kill while a part of the next generation runs (received: recorded as
        # unacknowledged; with one process and a prefetch of one, nothing else is being fetched),
        # not while the worker fetches it: the broker pops a message before it records it as
        # unacknowledged, and a SIGKILL in between loses it (README: Reliability, residual windows)
        in_flight = wait_for(
            lambda: part_in_flight(doomed), 60, interval=0.002, what="a design part running"
        )
        doomed.kill(signal.SIGKILL)
        hold_the_requeue_lock_as_a_dead_worker_would(own_redis.url)
        assert http.get(f"/api/v1/analyses/{jid}").json()["status"] == "running"
        restarted = start_worker(own_redis.url, name="restarted", **limits)
        doc, _ = watch(http, jid, 240)
        assert doc["status"] == "succeeded", doc
        design = http.get(f"/api/v1/analyses/{jid}/result").json()["design"]
    if f"[{in_flight}] succeeded" not in doomed.log.read_text(errors="replace"):
        # it was running at the kill: it came back, past the visibility timeout and the lock
        assert f"[{in_flight}] received" in restarted.log.read_text(errors="replace")
    local = parse_spec(spec)
    _, docs = run_design(local, workers=1)
    expected = design_section(local, docs)
    assert design["designs"] == 80
    assert design["evaluated"] == expected["evaluated"]
    assert design["best"] == expected["best"]
