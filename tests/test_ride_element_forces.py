"""The ride models' element forces (``simulate_ride_nonlinear(..., element_forces=True)`` and
``fuzzyride simulate --element-forces`` for the half and full car) against independent
references.

* The suspension velocity history against ``solve_ivp`` (the equations of motion and the
  reference of tests/test_ride_nonlinear.py, the velocity taken from the reference's states):
  within 1e-6 of its range, the tolerance that file holds every output to.
* Every corner's damper and stop forces equal the force laws written here (the bilinear
  damper ``c_c·v`` or ``c_r·v`` by the sign of ``v``; a stop's piecewise-linear table beyond
  its clearance, extrapolated with its last slope) at the kernel's working space and velocity
  histories (to rounding), and the laws at the reference's states within 1e-6 of each force's
  range; asking for them changes no other result (bitwise).
* The CLI writes them for a full car with elements (per corner, in the JSON and the CSV) and
  for a linear half car (``c1·v``, no stops), as for the quarter car; a bad request is still
  one line and exit code 2.
"""

from __future__ import annotations

import copy
import csv
import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from numpy.typing import NDArray
from scipy.integrate import solve_ivp

from app.analysis.problem import build_problem
from app.cli.main import main
from app.contract.presets import load_preset
from app.contract.spec import parse_spec
from app.engine.ride import full_car, ride_element_force_names, simulate_ride_nonlinear
from tests.test_ride_nonlinear import (
    DT,
    ELEMENTS,
    _elements,
    _stop_force,
    _values,
    _without_damping,
    geometry,
    rhs,
    rough_road,
)

# the ride kernel compiled once per run of the suite (tests/conftest.py)
pytestmark = pytest.mark.usefixtures("ride_kernel_compiled")

FloatArray = NDArray[np.float64]
FORCES = ("damper_force", "bump_stop_force", "rebound_stop_force")


def bilinear(v: FloatArray, cc: float, cr: float) -> FloatArray:
    """The bilinear damper's force [N]: ``c_c·v`` in compression (``v < 0``), ``c_r·v`` in
    rebound."""
    return np.where(v < 0.0, cc * v, cr * v)


def table_stop(penetration: FloatArray, table: Sequence[Sequence[float]]) -> FloatArray:
    """A stop's force [N] at ``penetration`` [m]: zero up to contact, the table's linear
    interpolation, its last slope beyond its last point."""
    xs, ys = np.array(table, dtype=np.float64).T
    p = np.asarray(penetration, dtype=np.float64)
    last = ys[-1] + (ys[-1] - ys[-2]) / (xs[-1] - xs[-2]) * (p - xs[-1])
    return np.where(p <= 0.0, 0.0, np.where(p <= xs[-1], np.interp(p, xs, ys), last))


def reference_states(
    p: Mapping[str, float], road: FloatArray
) -> tuple[dict[str, FloatArray], dict[str, FloatArray]]:
    """The full car with :data:`ELEMENTS` by ``solve_ivp`` (DOP853, rtol 1e-10, restarted at
    every sample, the road linear in between; :func:`tests.test_ride_nonlinear.rhs`): per
    corner the working space and the suspension velocity ``δ'`` at the samples."""
    model = full_car()
    geo = geometry(model, p)
    nb = 3
    n = nb + len(geo)
    x = np.zeros(2 * n)
    ws: dict[str, list[float]] = {c: [] for c, *_ in geo}
    vel: dict[str, list[float]] = {c: [] for c, *_ in geo}
    for k in range(road.shape[1]):
        q, qd = x[:n], x[n:]
        for m, (c, _, xc, yc) in enumerate(geo):
            ws[c].append(q[0] - xc * q[1] + yc * q[2] - q[nb + m])
            vel[c].append(qd[0] - xc * qd[1] + yc * qd[2] - qd[nb + m])
        if k == road.shape[1] - 1:
            break
        u0, u1 = road[:, k], road[:, k + 1]
        sol = solve_ivp(
            lambda t, y, a, b: rhs(model, p, ELEMENTS, y, a + (b - a) * (t / DT))[0],
            (0.0, DT),
            x,
            method="DOP853",
            rtol=1e-10,
            atol=1e-13,
            args=(u0, u1),
        )
        x = sol.y[:, -1]
    return (
        {c: np.asarray(v) for c, v in ws.items()},
        {c: np.asarray(v) for c, v in vel.items()},
    )


def _laws(axle: str, ws: FloatArray, v: FloatArray) -> dict[str, FloatArray]:
    """The force laws of :data:`ELEMENTS` (per corner of the full car) at ``ws`` and ``v``."""
    cc, cr, gap_b, gap_r = ELEMENTS[axle]
    stop = np.vectorize(_stop_force)
    return {
        "damper_force": bilinear(v, cc, cr),
        "bump_stop_force": stop(-ws - gap_b),
        "rebound_stop_force": stop(ws - gap_r),
    }


def test_velocity_and_forces_match_solve_ivp_and_the_force_laws() -> None:
    model = full_car()
    m1 = np.array([1450.0])
    values = _values(model, m1)
    corners = model.corners
    road = rough_road(len(corners), seed=3)
    # one working space requested, the others the kernel's hidden rows
    outs = ["acceleration", "front_left_working_space", "rear_right_contact_force"]
    kw: dict[str, Any] = dict(road_index=np.arange(len(corners))[None, :], histories=True)
    undamped = _without_damping(model, values)
    res = simulate_ride_nonlinear(
        undamped, _elements(model), outs, road, DT, element_forces=True, **kw,  # type: ignore[arg-type]
    )  # fmt: skip
    plain = simulate_ride_nonlinear(undamped, _elements(model), outs, road, DT, **kw)  # type: ignore[arg-type]
    assert res.histories is not None and plain.histories is not None
    # the element forces change no other result
    for o in outs:
        for field in ("maximum", "minimum", "rms", "argmax_time", "argmin_time"):
            assert np.array_equal(getattr(res, field)[o], getattr(plain, field)[o]), (o, field)
        assert np.array_equal(res.histories[o], plain.histories[o])
    assert res.fractions is not None and plain.fractions is not None
    assert all(np.array_equal(res.fractions[k], plain.fractions[k]) for k in plain.fractions)
    names = ride_element_force_names(corners)
    assert names[:3] == tuple(f"front_left_{f}" for f in FORCES)
    assert set(res.histories) == {
        *outs, *names, *(f"{c}_suspension_velocity" for c in corners),
    }  # fmt: skip

    p = {k: float(v[0]) for k, v in values.items()}
    ref_ws, ref_v = reference_states(p, road)
    # the requested working space is the reference's (the hidden ones are checked through
    # the stop forces below)
    span = np.ptp(ref_ws["front_left"])
    assert np.max(np.abs(res.histories["front_left_working_space"][0] - ref_ws["front_left"])) <= (
        1e-6 * span
    )
    engaged = dict.fromkeys(FORCES, False)
    for c, axle, *_ in geometry(model, p):
        v = res.histories[f"{c}_suspension_velocity"][0]
        span_v = float(np.ptp(ref_v[c]))
        assert span_v > 0.0
        assert np.max(np.abs(v - ref_v[c])) <= 1e-6 * span_v, c
        ref = _laws(axle, ref_ws[c], ref_v[c])
        for f in FORCES:
            got = res.histories[f"{c}_{f}"][0]
            engaged[f] = engaged[f] or bool(np.any(got != 0.0))
            span_f = float(np.ptp(ref[f]))
            assert np.max(np.abs(got - ref[f])) <= 1e-6 * max(span_f, 1.0), (c, f)
        # at the kernel's own velocity the damper's law to rounding
        np.testing.assert_allclose(
            res.histories[f"{c}_damper_force"][0],
            bilinear(v, *ELEMENTS[axle][:2]),
            rtol=1e-13,
            atol=0.0,
        )
    # at the kernel's own working space (the requested corner's) the stops' laws to rounding
    own = _laws("front", res.histories["front_left_working_space"][0], ref_v["front_left"])
    for f in FORCES[1:]:
        np.testing.assert_allclose(
            res.histories[f"front_left_{f}"][0], own[f], rtol=1e-12, atol=1e-9
        )
    # the rough road hits both stops and drives the dampers
    assert all(engaged.values()), engaged


def _full_car_spec() -> dict[str, Any]:
    """The full-car-nonlinear preset on a 1 s road, every working space an output, explicit
    stop tables with small clearances (both stops engage)."""
    data = copy.deepcopy(load_preset("full-car-nonlinear"))
    data["road"]["duration"] = 1.0
    data["road"]["G0"] = 4096e-6
    for axle in ("front", "rear"):
        data["model"][axle]["bump_stop"] = {"clearance": 0.012, "table": BUMP}
        data["model"][axle]["rebound_stop"] = {"clearance": 0.010, "table": REBOUND}
    corners = ("front_left", "front_right", "rear_left", "rear_right")
    data["outputs"] = ["acceleration", *(f"{c}_working_space" for c in corners)]
    return data


BUMP = [[0.0, 0.0], [0.01, 2000.0], [0.02, 9000.0]]
REBOUND = [[0.0, 0.0], [0.005, 500.0], [0.015, 4000.0]]
#: The preset's per-corner dampers: compression and rebound [N s/m].
DAMPERS = {"front": (774.0, 2064.0), "rear": (972.0, 2592.0)}


def test_cli_writes_every_corners_element_forces(tmp_path: Path) -> None:
    data = _full_car_spec()
    spec_path = tmp_path / "full.json"
    spec_path.write_text(json.dumps(data))
    out = tmp_path / "o"
    assert main(["simulate", str(spec_path), "--element-forces", "--out", str(out)]) == 0
    doc = json.loads((out / "simulation.json").read_text())
    corners = ("front_left", "front_right", "rear_left", "rear_right")
    names = [f"{c}_{f}" for c in corners for f in FORCES]
    assert list(doc["element_forces"]) == names
    with (out / "simulation.csv").open() as fh:
        rows = [r for r in csv.reader(line for line in fh if not line.startswith("#"))]
    assert rows[0][-len(names) :] == [f"{n}_N" for n in names]
    assert len(rows) == 1 + len(doc["time"])
    # the velocity of the engine's history (checked against solve_ivp above)
    problem = build_problem(parse_spec(data))
    hist = problem.simulate({}, histories=True, element_forces=True).histories
    assert hist is not None
    engaged = dict.fromkeys(FORCES, False)
    for c in corners:
        axle = c.split("_")[0]
        ws = np.array(doc["outputs"][f"{c}_working_space"])
        v = hist[f"{c}_suspension_velocity"][0]
        forces = {f: np.array(doc["element_forces"][f"{c}_{f}"]) for f in FORCES}
        np.testing.assert_allclose(
            forces["damper_force"], bilinear(v, *DAMPERS[axle]), rtol=1e-13, atol=0.0
        )
        np.testing.assert_allclose(
            forces["bump_stop_force"], table_stop(-ws - 0.012, BUMP), rtol=1e-12, atol=1e-9
        )
        np.testing.assert_allclose(
            forces["rebound_stop_force"], table_stop(ws - 0.010, REBOUND), rtol=1e-12, atol=1e-9
        )
        # the CSV's columns are the JSON's
        col = rows[0].index(f"{c}_bump_stop_force_N")
        np.testing.assert_allclose([float(r[col]) for r in rows[1:]], forces["bump_stop_force"])
        for f in FORCES:
            engaged[f] = engaged[f] or bool(np.any(forces[f] != 0.0))
    assert all(engaged.values()), engaged


def test_cli_writes_a_linear_half_cars_damper_forces_and_no_stops(tmp_path: Path) -> None:
    """As for the quarter car, a car without elements is accepted: its ``c1`` dampers, no
    stops; its outputs those of the linear simulation."""
    data = copy.deepcopy(load_preset("half-car"))
    data["road"]["duration"] = 1.0
    data["outputs"] = ["acceleration", "front_working_space", "rear_working_space"]
    spec_path = tmp_path / "half.json"
    spec_path.write_text(json.dumps(data))
    assert main(["simulate", str(spec_path), "--element-forces", "--out", str(tmp_path / "f")]) == 0
    assert main(["simulate", str(spec_path), "--out", str(tmp_path / "l")]) == 0
    doc = json.loads((tmp_path / "f" / "simulation.json").read_text())
    lin = json.loads((tmp_path / "l" / "simulation.json").read_text())
    assert list(doc["element_forces"]) == [f"{c}_{f}" for c in ("front", "rear") for f in FORCES]
    spec = parse_spec(data)
    hist = build_problem(spec).simulate({}, histories=True, element_forces=True).histories
    assert hist is not None
    for c in ("front", "rear"):
        c1 = doc["parameters"][f"model.{c}.c1"]
        v = hist[f"{c}_suspension_velocity"][0]
        np.testing.assert_allclose(
            doc["element_forces"][f"{c}_damper_force"], c1 * v, rtol=1e-13, atol=0.0
        )
        assert not np.any(doc["element_forces"][f"{c}_bump_stop_force"])
        assert not np.any(doc["element_forces"][f"{c}_rebound_stop_force"])
    for o in data["outputs"]:
        y, ref = np.array(doc["outputs"][o]), np.array(lin["outputs"][o])
        assert np.max(np.abs(y - ref)) <= 1e-9 * np.ptp(ref), o


def test_a_bad_request_with_element_forces_is_one_line_and_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    spec_path = tmp_path / "full.json"
    spec_path.write_text(json.dumps(_full_car_spec()))
    out = tmp_path / "o"
    with pytest.raises(SystemExit) as info:
        main(
            ["simulate", str(spec_path), "--element-forces", "--out", str(out),
             "--set", "model.front.damper.rebound=-5"]
        )  # fmt: skip
    assert info.value.code == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and "model.front.damper" in lines[0], lines
    assert not out.exists()
