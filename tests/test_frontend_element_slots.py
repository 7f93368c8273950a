"""The dashboard's element slots (frontend/js/elements.js ELEMENT_SLOTS) name what the service
has: every slot's section takes the elements in the spec, and its contact output is one of the
model's outputs on which ``airborne_fraction`` applies."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from pathlib import Path

import pytest

from app.contract import catalog
from app.contract.presets import load_preset
from app.contract.spec import Spec

ROOT = Path(__file__).resolve().parents[1]

pytestmark = pytest.mark.skipif(shutil.which("node") is None, reason="node is not installed")


def _slots() -> dict[str, list[dict[str, str]]]:
    script = (
        "import('./frontend/js/elements.js').then(m => "
        "process.stdout.write(JSON.stringify(m.ELEMENT_SLOTS)))"
    )
    out = subprocess.run(
        ["node", "--input-type=module", "-e", script],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=True,
        timeout=60,
    )
    return json.loads(out.stdout)


def _with_elements(spec: dict, base: str) -> dict:
    """``spec`` with every element in the section ``base`` (``model`` or ``model.<axle>``), its
    ``c1`` split into a bilinear damper."""
    target = spec["model"]
    for key in base.split(".")[1:]:
        target = target[key]
    c1 = target.pop("c1")
    target["tire"] = "unilateral"
    target["damper"] = {"compression": c1 / 2, "rebound": 1.5 * c1}
    target["bump_stop"] = {"clearance": 0.05}
    target["rebound_stop"] = {"clearance": 0.03}
    return spec


PRESETS = {"quarter_car": "paper", "half_car": "half-car", "full_car": "full-car"}


def test_every_model_type_has_slots_and_every_slot_is_the_services() -> None:
    slots = _slots()
    assert set(slots) == set(PRESETS)
    for model, entries in slots.items():
        outputs = {o.name for o in catalog.model_outputs(model, seat=True)}
        params = {p.path for p in catalog.model_parameters(model)}
        for slot in entries:
            assert re.fullmatch(r"model(\.\w+)?", slot["base"]), slot
            assert slot["contact"] in outputs, (model, slot)
            assert catalog.statistic("airborne_fraction", "history").applies_to(slot["contact"])
            assert f"{slot['base']}.damper.rebound" in params, (model, slot)
            assert f"{slot['base']}.bump_stop.clearance" in params, (model, slot)
            spec = load_preset(PRESETS[model])
            spec["analysis"] = {
                "modes": ["history"],
                "statistics": ["extremes", "airborne_fraction"],
            }
            spec["outputs"] = [slot["contact"]]
            parsed = Spec.model_validate(_with_elements(spec, slot["base"]))
            assert parsed.model.nonlinear_elements, (model, slot)
