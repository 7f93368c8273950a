"""The limits editor offers a limit's ``domain``, ``crossings`` and ``max_probability`` exactly
where the service accepts them: the dashboard's ``limitFields`` (frontend/js/editor/limits.js,
evaluated by node) against :class:`app.contract.limit_spec.LimitSpec` for every statistic and
domain, and against the whole spec's guards (one road realization or several) on the paper's
quarter car.
"""

from __future__ import annotations

import copy
import json
import shutil
import subprocess
from pathlib import Path
from typing import Any, get_args

import pytest
from pydantic import ValidationError

from app.contract.limit_spec import LimitSpec, LimitStatistic, applicable_outputs
from app.contract.presets import load_preset
from app.contract.spec import parse_spec

ROOT = Path(__file__).resolve().parents[1]
NODE = shutil.which("node")
DOMAINS: tuple[str | None, ...] = (None, "history", "spectral")

pytestmark = pytest.mark.skipif(NODE is None, reason="node is not installed")


def _client(limits: list[dict[str, Any]], ctx: dict[str, Any]) -> list[dict[str, Any]]:
    """``limitFields(limit, ctx)`` of the dashboard for each limit."""
    assert NODE is not None
    module = (ROOT / "frontend" / "js" / "editor" / "limits.js").as_uri()
    script = (
        f"import({json.dumps(module)}).then((m) => {{"
        " const [limits, ctx] = JSON.parse(process.argv[1]);"
        " console.log(JSON.stringify(limits.map((l) => m.limitFields(l, ctx)))); })"
    )
    proc = subprocess.run(
        [NODE, "--input-type=module", "-e", script, json.dumps([limits, ctx])],
        capture_output=True,
        text=True,
        timeout=60,
        check=True,
    )
    out: list[dict[str, Any]] = json.loads(proc.stdout)
    return out


def _limit(statistic: str, domain: str | None, **extra: Any) -> dict[str, Any]:
    side = "lower" if statistic == "min" else "upper"  # the side the analysis bounds
    doc: dict[str, Any] = {
        "name": "x",
        "output": applicable_outputs(statistic)[0],
        "statistic": statistic,
        side: 1.0,
    }
    if domain is not None:
        doc["domain"] = domain
    return {**doc, **extra}


def _accepted(doc: dict[str, Any]) -> bool:
    try:
        LimitSpec.model_validate(doc)
    except ValidationError:
        return False
    return True


def test_the_editors_domains_crossings_and_targets_are_the_limit_specs() -> None:
    stats = list(get_args(LimitStatistic))
    ctx = {"modes": ["history"], "realizations": 3, "spectral": True}
    bare = _client([_limit(s, None) for s in stats], ctx)
    checked = 0
    for stat, fields in zip(stats, bare, strict=True):
        accepted = [d for d in ("history", "spectral") if _accepted(_limit(stat, d))]
        assert fields["domains"] == accepted, stat
        assert fields["domain"] == (len(accepted) > 1), stat
        for domain in (None, *accepted):
            with_domain = _client([_limit(stat, domain)], ctx)[0]
            crossings = _accepted(_limit(stat, domain, crossings="vanmarcke"))
            target = _accepted(_limit(stat, domain, max_probability=0.1))
            assert with_domain["crossings"] == crossings, (stat, domain)
            assert with_domain["maxProbability"] == target, (stat, domain)
            checked += 1
    assert checked >= 2 * len(stats)


def test_the_target_needs_several_road_realizations_as_the_spec_guard_says() -> None:
    """On the paper's quarter car (its history and envelope modes): ``max_probability`` offered
    iff the whole spec with it parses, with one road realization and with three."""
    paper = load_preset("paper")
    for realizations in (1, 3):
        ctx = {"modes": list(paper["analysis"]["modes"]), "realizations": realizations}
        cases = [(s, d) for s in ("max", "min", "abs_max", "rms") for d in DOMAINS]
        fields = _client([_limit(s, d, output="acceleration") for s, d in cases], ctx)
        for (stat, domain), shown in zip(cases, fields, strict=True):
            spec = copy.deepcopy(paper)
            spec["road"]["realizations"] = realizations
            spec["limits"] = [_limit(stat, domain, output="acceleration", max_probability=0.1)]
            try:
                parse_spec(spec)
                ok = True
            except (ValidationError, ValueError):
                ok = False
            assert shown["maxProbability"] == ok, (stat, domain, realizations)
