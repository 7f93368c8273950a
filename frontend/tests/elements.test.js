// The nonlinear elements of the editor's Elements panel (js/elements.js): the slots, switching
// the damper's kind and back (c1 split and restored), the tire, the stops, the tables' and the
// clearance's checks in the API's words. With FUZZYRIDE_SCHEMA_JSON (set by
// tests/test_frontend_unit.py) also the default stop table read from the service's schema.

import assert from "node:assert/strict";
import { readFileSync } from "node:fs";
import { test } from "node:test";

import { createCatalog } from "../js/catalog.js";
import {
  C1_SPLIT, ELEMENT_SLOTS, TABLE_VELOCITIES, centreOf, clearanceProblem, damperFieldProblem, damperKind, defaultStopTable,
  elementParameter, elementSlots, inElementSlot, parseRows, scaleParam, setDamperKind, setStop, setTire,
  tableProblems, tireKind,
} from "../js/elements.js";
import { modelDef, parameterGroups } from "../js/models.js";
import { parseNumber } from "../js/spec.js";

const SLOT = ELEMENT_SLOTS.quarter_car[0];

test("slots: the quarter car's one corner, the ride models' axles; an unknown type has none", () => {
  assert.deepEqual(elementSlots("quarter_car").map((s) => s.base), ["model"]);
  assert.deepEqual(elementSlots(undefined).map((s) => s.base), ["model"]);
  assert.deepEqual(elementSlots("half_car").map((s) => s.base), ["model.front", "model.rear"]);
  assert.deepEqual(elementSlots("full_car").map((s) => s.base), ["model.front", "model.rear"]);
  assert.deepEqual(elementSlots("bicycle"), []);
  // per-axle slots are data: another table of slots drives the same functions
  const axles = { half_car: [{ key: "front", base: "model.front", title: "Front axle" }] };
  assert.equal(elementSlots("half_car", axles)[0].base, "model.front");
  assert.ok(inElementSlot("model.front.damper.rebound", axles.half_car));
  assert.ok(!inElementSlot("model.front.k1", axles.half_car));
  assert.ok(inElementSlot("model.bump_stop.clearance", elementSlots("quarter_car")));
  assert.ok(!inElementSlot("model.c1", elementSlots("quarter_car")));
});

test("bilinear from c1: the mean is c1, rebound three times compression; none restores c1", () => {
  const model = { type: "quarter_car", m1: 300, c1: 3000 };
  const stash = {};
  assert.equal(damperKind(model), "none");
  assert.ok(setDamperKind(model, "bilinear", stash, "k"));
  assert.deepEqual(model.damper, { compression: 1500, rebound: 4500 });
  assert.equal((model.damper.compression + model.damper.rebound) / 2, 3000);
  assert.equal(C1_SPLIT.rebound / C1_SPLIT.compression, 3);
  assert.equal("c1" in model, false);
  assert.equal(setDamperKind(model, "bilinear", stash, "k"), false);
  model.damper.rebound = 6000; // edited, then back to none: c1 as it was
  assert.ok(setDamperKind(model, "none", stash, "k"));
  assert.equal(model.c1, 3000);
  assert.equal("damper" in model, false);
  // and bilinear again: the edited rates come back
  setDamperKind(model, "bilinear", stash, "k");
  assert.deepEqual(model.damper, { compression: 1500, rebound: 6000 });
  // none with nothing kept: the mean of the rates
  const fresh = { damper: { compression: 1000, rebound: 3000 } };
  setDamperKind(fresh, "none", {}, "k");
  assert.equal(fresh.c1, 2000);
});

test("a fuzzy c1 is split as a whole fuzzy number", () => {
  const model = { c1: { type: "triangular", lower: 2000, peak: 3000, upper: 4000 } };
  setDamperKind(model, "bilinear", {}, "k");
  assert.deepEqual(model.damper.compression, { type: "triangular", lower: 1000, peak: 1500, upper: 2000 });
  assert.deepEqual(model.damper.rebound, { type: "triangular", lower: 3000, peak: 4500, upper: 6000 });
  assert.deepEqual(scaleParam({ type: "trapezoidal", lower: 1, core: [2, 3], upper: 4 }, 2),
    { type: "trapezoidal", lower: 2, core: [4, 6], upper: 8 });
  assert.deepEqual(scaleParam({ type: "cuts", cuts: [{ alpha: 0, lower: 1, upper: 3 }] }, 0.5),
    { type: "cuts", cuts: [{ alpha: 0, lower: 0.5, upper: 1.5 }] });
  assert.equal(scaleParam("abc", 2), "abc");
  assert.equal(centreOf({ type: "trapezoidal", lower: 1, core: [2, 4], upper: 5 }), 3);
});

test("degressive keeps the rates with zero degressivity; a table follows the current law", () => {
  const model = { damper: { compression: 1000, rebound: 3000 } };
  const stash = {};
  setDamperKind(model, "degressive", stash, "k");
  assert.deepEqual(model.damper, { type: "degressive", compression: 1000, rebound: 3000, compression_degressivity: 0, rebound_degressivity: 0 });
  model.damper.compression_degressivity = 1;
  setDamperKind(model, "table", stash, "k");
  assert.equal(model.damper.type, "table");
  assert.deepEqual(model.damper.points.map((p) => p[0]), TABLE_VELOCITIES);
  // F = c·v/(1 + d·|v|): c = 1000, d = 1 at -1 m/s is -500 N (the closed form)
  assert.deepEqual(model.damper.points[0], [-1, -500]);
  assert.deepEqual(model.damper.points[6], [1, 3000]);
  assert.deepEqual(tableProblems(model.damper.points, "damper"), []);
  // a table going to bilinear takes the slopes at 0 on each side
  const fromTable = { damper: { type: "table", points: [[-1, -800], [-0.5, -500], [0, 0], [0.4, 1200], [1, 2000]] } };
  setDamperKind(fromTable, "bilinear", {}, "k");
  assert.deepEqual(fromTable.damper, { compression: 1000, rebound: 3000 });
});

test("tire and stops: on with a template or kept, off kept", () => {
  const model = {};
  assert.equal(tireKind(model), "linear");
  setTire(model, "unilateral");
  assert.equal(model.tire, "unilateral");
  setTire(model, "linear");
  assert.equal("tire" in model, false);
  const stash = {};
  assert.ok(setStop(model, "bump_stop", true, stash, "k", { clearance: 0.05 }));
  assert.deepEqual(model.bump_stop, { clearance: 0.05 });
  model.bump_stop.clearance = 0.04;
  assert.ok(setStop(model, "bump_stop", false, stash, "k"));
  assert.equal("bump_stop" in model, false);
  assert.ok(setStop(model, "bump_stop", true, stash, "k", { clearance: 0.05 }));
  assert.equal(model.bump_stop.clearance, 0.04);
  assert.equal(setStop(model, "bump_stop", true, stash, "k"), false);
  assert.ok(setStop(model, "rebound_stop", true, stash, "k"));
  assert.deepEqual(model.rebound_stop, {});
});

test("tables and clearances are checked in the API's words", () => {
  assert.deepEqual(tableProblems([[0, 0], [0.02, 500], [0.01, 800]], "stop"),
    [{ row: 2, message: "table[2]: the first column must be strictly increasing (0.01 after 0.02)" }]);
  assert.equal(tableProblems([[0, 0], [0.01, 500], [0.02, 400]], "stop")[0].message,
    "table[2]: the force decreases (400 after 500): a negative slope is refused");
  assert.equal(tableProblems([[0.001, 0], [0.01, 500]], "stop")[0].message, "table must start at [0, 0] (no force at contact)");
  assert.equal(tableProblems([[0, 0], [0.01, 500], [0.02, 500]], "stop")[0].message, "table[2]: the force must increase with the penetration");
  assert.equal(tableProblems([[0, 0]], "stop")[0].message, "table needs at least two [x, y] points");
  assert.equal(tableProblems([[0, 0], [0.01, ""]], "stop")[0].message, "table[1]: enter two numbers");
  assert.deepEqual(tableProblems([[0, 0], [0.01, 1000], [0.02, 2500]], "stop"), []);
  assert.equal(tableProblems([[0.1, 10], [1, 100]], "damper")[0].message, "points must span v = 0 (compression and rebound)");
  assert.equal(tableProblems([[-1, -900], [1, 1100]], "damper")[0].message, "points must give zero force at v = 0, got 100 N");
  assert.equal(tableProblems([[-1, -1000], [0, 0], [1, 0]], "damper")[0].message,
    "points: the end slopes must be positive (they are extrapolated)");
  assert.deepEqual(tableProblems([[-1, -1000], [0, 0], [1, 3000]], "damper"), []);
  assert.equal(clearanceProblem(0), "clearance must be > 0 over its whole range, got 0");
  assert.equal(clearanceProblem({ type: "triangular", lower: -0.01, peak: 0.05, upper: 0.06 }),
    "clearance must be > 0 over its whole range, got -0.01");
  assert.equal(clearanceProblem(0.05), null);
  assert.equal(damperFieldProblem("rebound", 0), "rebound must be positive over its whole range, got 0");
  assert.equal(damperFieldProblem("compression", { type: "triangular", lower: 100, peak: 200, upper: 300 }), null);
  assert.equal(damperFieldProblem("rebound_degressivity", 0), null);
  assert.match(damperFieldProblem("compression_degressivity", -1), /^compression_degressivity must be >= 0 over its whole range .* got -1$/);
  assert.equal(clearanceProblem("x"), null); // not a number yet: the API's message names it
  assert.deepEqual(parseRows([["0", "0"], ["0.01", "a"], ["", "5"]], parseNumber), [[0, 0], [0.01, "a"], ["", 5]]);
});

test("element parameters: the model's own entry, else the quarter car's under the slot's path", () => {
  const P = (path, label) => ({ path, section: "model", symbol: path.split(".").pop(), unit: "m", label, description: "", typical: null });
  const cat = createCatalog({
    parameters: [P("model.m1", "mass"), P("model.c1", "damping"), P("model.damper.rebound", "rebound damping"), P("model.bump_stop.clearance", "gap")],
    outputs: [{ name: "acceleration", unit: "m/s^2", label: "a", sign: "" }],
    models: [{ type: "quarter_car" }, { type: "half_car", parameters: [P("model.m1", "body"), P("model.front.k1", "k"), P("model.front.damper.rebound", "front rebound")] }],
  });
  assert.equal(elementParameter(cat, "quarter_car", SLOT, "damper.rebound").label, "rebound damping");
  const front = { key: "front", base: "model.front", title: "Front axle" };
  assert.equal(elementParameter(cat, "half_car", front, "damper.rebound").label, "front rebound");
  const borrowed = elementParameter(cat, "half_car", front, "bump_stop.clearance");
  assert.equal(borrowed.path, "model.front.bump_stop.clearance");
  assert.equal(borrowed.label, "gap");
  // the cards of the body group leave the panel's parameters out, and c1 beside a damper
  const model = { damper: { compression: 1, rebound: 2 }, bump_stop: { clearance: 0.05 } };
  const paths = parameterGroups(cat, "quarter_car", false, model, elementSlots("quarter_car")).flatMap((g) => g.params.map((p) => p.path));
  assert.deepEqual(paths, ["model.m1"]);
  const linear = parameterGroups(cat, "quarter_car", false, {}, elementSlots("quarter_car")).flatMap((g) => g.params.map((p) => p.path));
  assert.deepEqual(linear, ["model.m1", "model.c1"]);
  const halfPaths = parameterGroups(cat, "half_car", false, { front: { damper: {} } }, [front]).flatMap((g) => g.params.map((p) => p.path));
  assert.deepEqual(halfPaths, ["model.m1", "model.front.k1"]);
});

const realSchema = process.env.FUZZYRIDE_SCHEMA_JSON;
test("with the service's schema: the default stop table is the engine's, valid by the checks",
  { skip: realSchema ? false : "FUZZYRIDE_SCHEMA_JSON not set (run through pytest)" }, () => {
    const schema = JSON.parse(readFileSync(realSchema, "utf8"));
    const def = modelDef(schema, "quarter_car");
    for (const which of ["bump_stop", "rebound_stop"]) {
      const table = defaultStopTable(schema, def, SLOT, which);
      assert.ok(Array.isArray(table) && table.length >= 2, which);
      assert.deepEqual(table[0], [0, 0]);
      assert.deepEqual(tableProblems(table, "stop"), [], which);
    }
    assert.equal(defaultStopTable(schema, def, { key: "x", base: "model.nowhere" }), null);
  });
