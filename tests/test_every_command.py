"""Every command over every preset and every combination of analysis modes ends cleanly: exit 0,
or exit 2 with one line naming the problem; never a traceback, never exit 1 (an uncaught
error). The specs are cut to a tiny budget (a fraction of a second each) so that the whole
product surface runs: ``validate``, ``simulate``, ``run`` and ``design`` here, ``submit`` against
the live service in ``tests/integration/test_client.py``."""

from __future__ import annotations

import copy
import itertools
import json
from pathlib import Path
from typing import Any

import pytest

from app.cli import main
from app.contract.presets import PRESETS, load_preset

AXLES = ("front", "rear")
ELEMENTS = {"tire", "damper", "bump_stop", "rebound_stop"}
MODES = [
    list(c)
    for n in (1, 2, 3)
    for c in itertools.combinations(("history", "envelope", "spectral"), n)
]


def tiny(name: str, modes: list[str]) -> dict[str, Any]:
    """Preset ``name`` with ``modes`` and a budget of a fraction of a second."""
    data = copy.deepcopy(load_preset(name))
    data["analysis"]["modes"] = modes
    data["analysis"]["envelope_pool"] = 4
    data["optimizer"].update(points=3, max_iterations=2)
    data["monte_carlo"]["samples"] = 3
    data["road"]["duration"] = 0.2
    if "design" in data:
        data["design"]["budget"] = {"designs": 4}
        data["design"]["population"] = 2
    return data


def run_cli(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str]:
    try:
        code = main(argv)
    except SystemExit as exc:
        code = int(exc.code or 0)
    return code, capsys.readouterr().err


def has_ride_elements(preset: str) -> bool:
    """Whether the preset's half or full car has nonlinear elements on an axle: its cases run
    in tests/test_ride_nonlinear.py, beside the other tests of the ride kernel (compiled once
    per run of the suite, tests/conftest.py)."""
    model = load_preset(preset)["model"]
    return any(isinstance(model.get(a), dict) and set(model[a]) & ELEMENTS for a in AXLES)


def check_every_command(
    preset: str, modes: list[str], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Every command on the tiny preset ends cleanly (module docstring)."""
    spec = tmp_path / "spec.json"
    spec.write_text(json.dumps(tiny(preset, modes)))
    commands = [
        ["validate", str(spec)],
        ["simulate", str(spec), "--out", str(tmp_path / "sim")],
        ["run", str(spec), "--out", str(tmp_path / "run"), "--workers", "1", "--quiet"],
        ["design", str(spec), "--out", str(tmp_path / "design"), "--workers", "1", "--quiet"],
    ]
    for argv in commands:
        code, err = run_cli(argv, capsys)
        assert "Traceback" not in err, (argv, err)
        assert code in (0, 2), (argv, err)
        if code == 2:
            errors = [line for line in err.splitlines() if not line.startswith("warning: ")]
            assert len(errors) == 1 and errors[0].startswith("fuzzyride: error: "), (argv, err)
        if argv[0] == "run" and code == 0:
            result = json.loads((tmp_path / "run" / "result.json").read_text())
            assert set(result["modes"]) >= set(modes)
        if argv[0] == "design" and "design" not in tiny(preset, modes):
            assert code == 2  # no design section: said in one line


@pytest.mark.parametrize("modes", MODES, ids=["+".join(m) for m in MODES])
@pytest.mark.parametrize("preset", [p for p in PRESETS if not has_ride_elements(p)])
def test_every_command_ends_cleanly(
    preset: str, modes: list[str], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    check_every_command(preset, modes, tmp_path, capsys)
