// The design-limit presets of the editor (js/editor/limits.js) and the job page's badge text
// (js/limits.js), as pure functions.

import assert from "node:assert/strict";
import { readFileSync } from "node:fs";
import { test } from "node:test";

import { createCatalog } from "../js/catalog.js";
import { OBJECTIVE_STATISTICS } from "../js/editor/design.js";
import {
  addLimit, COMFORT_CLASSES, LIMIT_STATISTICS, limitDomain, limitFields, presetLimit, STATISTIC_LABELS, statisticOptions,
} from "../js/editor/limits.js";
import {
  limitBound, limitLevel, limitVerdict, percent, probabilityText, scenarioText, statisticUnit,
  truncatedBounds, widestProbability, withUnit, worstCaseRows, worstLimit,
} from "../js/limits.js";

test("presets: lift-off, bump stop at the stroke, the ISO 2631 comfort classes", () => {
  assert.deepEqual(presetLimit("lift-off"), { name: "tire lift-off", output: "contact_force", statistic: "min", lower: 0 });
  const bump = presetLimit("bump-stop", "0.1");
  assert.equal(bump.statistic, "abs_max");
  assert.equal(bump.upper, 0.1);
  assert.equal(presetLimit("bump-stop", "nonsense").upper, 0.08);
  assert.deepEqual(COMFORT_CLASSES.map((c) => c.value), [0.315, 0.63, 1.0, 1.6, 2.5]);
  const comfort = presetLimit("comfort", "1.6");
  assert.equal(comfort.output, "acceleration");
  assert.equal(comfort.statistic, "weighted_rms");
  assert.equal(comfort.upper, 1.6);
});

test("presets of a ride model: its first corner, the comfort of the seat by the vibration total", () => {
  const full = { outputs: ["acceleration", "seat_acceleration", "front_left_working_space", "rear_left_contact_force", "front_left_contact_force"], vibrationTotal: true };
  assert.equal(presetLimit("lift-off", null, full).output, "rear_left_contact_force");
  assert.equal(presetLimit("bump-stop", "0.1", full).output, "front_left_working_space");
  assert.deepEqual(presetLimit("comfort", "0.63", full), { name: "comfort < 0.63 m/s²", output: "seat_acceleration", statistic: "vibration_total", upper: 0.63 });
  const seatless = { outputs: ["acceleration", "front_contact_force"], vibrationTotal: true };
  assert.equal(presetLimit("comfort", "1", seatless).output, "acceleration");
  assert.equal(presetLimit("comfort", "1", seatless).statistic, "vibration_total");
  // the quarter car's outputs keep the quarter car's presets
  const quarter = { outputs: ["acceleration", "working_space", "contact_force"], vibrationTotal: false };
  assert.deepEqual(presetLimit("lift-off", null, quarter), presetLimit("lift-off"));
  assert.deepEqual(presetLimit("comfort", "1.6", quarter), presetLimit("comfort", "1.6"));
});

test("statistic options: the limits' and the objectives' lists in their order, each labelled", () => {
  assert.deepEqual(statisticOptions(["rms", "min"]), [
    { value: "rms", label: "RMS" },
    { value: "min", label: "min over the history" },
  ]);
  assert.deepEqual(LIMIT_STATISTICS.map((o) => o.value),
    ["max", "min", "abs_max", "rms", "weighted_rms", "vibration_total", "expected_peak", "dlc", "lift_off_rate",
      "airborne_fraction"]);
  assert.deepEqual(OBJECTIVE_STATISTICS.map((o) => o.value),
    ["rms", "weighted_rms", "vibration_total", "max", "min", "abs_max", "expected_peak", "dlc", "lift_off_rate"]);
  for (const o of [...LIMIT_STATISTICS, ...OBJECTIVE_STATISTICS]) {
    assert.equal(o.label, STATISTIC_LABELS[o.value]);
    assert.equal(typeof o.label, "string", o.value);
  }
});

test("adding a limit adds its output to a listed outputs", () => {
  const spec = { outputs: ["acceleration"] };
  addLimit(spec, presetLimit("lift-off"));
  assert.deepEqual(spec.outputs, ["acceleration", "contact_force"]);
  assert.equal(spec.limits.length, 1);
  const bare = addLimit({}, presetLimit("lift-off"));
  assert.equal(bare.outputs, undefined);
});

const CAT = createCatalog({
  parameters: [
    { path: "model.m1", section: "model", symbol: "m1", unit: "kg", label: "sprung mass" },
    { path: "model.c1", section: "model", symbol: "c1", unit: "N s/m", label: "suspension damping" },
    { path: "road.G0", section: "road", symbol: "G0", unit: "m^3", label: "road roughness" },
  ],
  outputs: [
    { name: "acceleration", unit: "m/s^2", label: "sprung-mass acceleration" },
    { name: "tire_force", unit: "N", label: "tire force" },
    { name: "working_space", unit: "m", label: "suspension working space" },
  ],
  statistics: [
    { name: "extremes", label: "extreme values over the time history", domain: "history", unit_rule: "output" },
    { name: "rms", label: "RMS over time", domain: "history", unit_rule: "output" },
    { name: "rms", label: "stationary RMS (spectral)", domain: "spectral", unit_rule: "output" },
    { name: "expected_peak", label: "expected largest |value|", domain: "spectral", unit_rule: "output" },
    { name: "dlc", label: "dynamic load coefficient", domain: "spectral", unit_rule: "dimensionless" },
    { name: "lift_off_rate", label: "rate of wheel lift-off", domain: "spectral", unit_rule: "per_second" },
  ],
});

test("units of a limit's bounds and of a design objective: the output's or the statistic's", () => {
  assert.equal(statisticUnit({ output: "working_space", statistic: "abs_max" }, CAT), "m");
  assert.equal(statisticUnit({ output: "acceleration", statistic: "rms", domain: "spectral" }, CAT), "m/s^2");
  assert.equal(statisticUnit({ output: "tire_force", statistic: "dlc" }, CAT), "-");
  assert.equal(statisticUnit({ output: "tire_force", statistic: "lift_off_rate" }, CAT), "1/s");
  assert.equal(withUnit(0.08, "m"), "0.08 m");
  assert.equal(withUnit(0.2, "-"), "0.2");
  assert.equal(limitBound({ lower: 0, unit: "N" }), "≥ 0 N");
  assert.equal(limitBound({ upper: 1.25, unit: "m/s^2" }), "≤ 1.25 m/s²");
});

test("the verdict of a limit: Π, N in words, the worst limit and its scenario with units", () => {
  const lift = { name: "tire lift-off", possibility: 0.2305, necessity: 0, scenario: { "model.m1": 280.35, "road.G0": 5.12e-4, "model.g": 9.81 } };
  const comfort = { name: "comfort", possibility: 1, necessity: 0.18 };
  const stop = { name: "bump stop", possibility: 0, necessity: 0 };
  assert.equal(limitVerdict(lift), "possible up to α = 0.231: only inputs away from their nominal values exceed it");
  assert.equal(limitVerdict(stop), "not possible: no input within the supports exceeds it");
  assert.equal(limitVerdict(comfort), "exceeded at the nominal values, and necessarily to degree N = 0.18");
  assert.equal(limitVerdict({ possibility: 1, necessity: 0 }), "exceeded at the nominal values (Π = 1)");
  assert.deepEqual([lift, comfort, stop].map(limitLevel), ["warn", "bad", "ok"]);
  assert.equal(worstLimit([lift, comfort, stop]), comfort);
  assert.equal(worstLimit([{ ...comfort, necessity: 0 }, { ...comfort, name: "b", necessity: 0.5 }]).name, "b");
  assert.equal(worstLimit([stop]), null);
  assert.equal(scenarioText(lift.scenario, ["model.m1", "road.G0"], CAT), "m1 = 280.4 kg, G0 = 5.12e-4 m³");
});

test("the worst case per output: its headline statistic at the lowest α, with its unit", () => {
  const bound = (alpha, lower, upper, extra = {}) => ({ alpha, lower, upper, ...extra });
  const result = {
    outputs: {
      acceleration: {
        unit: "m/s^2",
        history: [bound(1, -4, 4), bound(0, -9.2, 9.4, { truncated: true })],
        rms: [bound(0, 0.8, 2.2)],
      },
      tire_force: {
        unit: "N",
        spectral: [
          { ...bound(0, 0.1, 0.3), statistic: "dlc", unit: "-" },
          { ...bound(0, 1392, 3167), statistic: "expected_peak", unit: "N" },
        ],
      },
      working_space: { unit: "m", spectral: [{ ...bound(0.5, 0.01, 0.02), statistic: "rms", unit: "m" }] },
    },
  };
  const rows = worstCaseRows(result, CAT);
  assert.deepEqual(rows.map((r) => [r.output, r.what, r.alpha, r.lower, r.upper, r.unit, r.truncated]), [
    ["acceleration", "extreme values over the time history", 0, -9.2, 9.4, "m/s^2", true],
    ["tire_force", "expected largest |value|", 0, 1392, 3167, "N", false],
    ["working_space", "stationary RMS (spectral)", 0.5, 0.01, 0.02, "m", false],
  ]);
  assert.deepEqual(truncatedBounds(result), ["acceleration extremes at α = 0"]);
});

test("probability: the widest interval (lowest α) in percent, and nothing without one", () => {
  const stop = {
    name: "bump stop",
    probability: [
      { alpha: 1, lower: 0.004, upper: 0.004 },
      { alpha: 0, lower: 0.002, upper: 0.041 },
      { alpha: 0.5, lower: 0.003, upper: 0.012 },
    ],
  };
  assert.deepEqual(widestProbability(stop), { alpha: 0, lower: 0.002, upper: 0.041 });
  assert.equal(probabilityText(stop, 10), "P(bump stop within 10 s) ∈ [0.20 %, 4.1 %] at α = 0");
  assert.equal(probabilityText(stop), "P(bump stop) ∈ [0.20 %, 4.1 %] at α = 0");
  assert.equal(widestProbability({ name: "x" }), null);
  assert.equal(probabilityText({ name: "x", probability: [] }, 10), "");
  assert.equal(percent(0), "0 %");
  assert.equal(percent(1), "100.0 %");
  assert.equal(percent(3e-6), "< 0.01 %");
  assert.equal(percent(0.25), "25.0 %");
  assert.equal(percent(Number.NaN), "—");
});

test("with the service's schema: the limits and objectives offer every statistic the spec accepts",
  { skip: process.env.FUZZYRIDE_SCHEMA_JSON ? false : "FUZZYRIDE_SCHEMA_JSON not set (run through pytest)" }, () => {
    const schema = JSON.parse(readFileSync(process.env.FUZZYRIDE_SCHEMA_JSON, "utf8"));
    const values = (options) => options.map((o) => o.value).sort();
    assert.deepEqual(values(LIMIT_STATISTICS), [...schema.$defs.LimitSpec.properties.statistic.enum].sort());
    assert.deepEqual(values(OBJECTIVE_STATISTICS), [...schema.$defs.DesignObjectiveSpec.properties.statistic.enum].sort());
  });

test("a limit's domain, crossings and max_probability apply where limit_spec.py accepts them", () => {
  const L = (statistic, extra = {}) => ({ name: "x", output: "acceleration", statistic, upper: 1, ...extra });
  const hist = { modes: ["history"], realizations: 1 };
  // a peak: history by default, spectral with domain spectral only (then crossings and a target)
  let f = limitFields(L("abs_max"), hist);
  assert.deepEqual([f.domain, f.domains, f.crossings, f.maxProbability, f.resolved], [true, ["history", "spectral"], false, false, "history"]);
  f = limitFields(L("abs_max", { domain: "spectral" }), hist);
  assert.deepEqual([f.crossings, f.maxProbability, f.resolved], [true, true, "spectral"]);
  // a target in the time domain needs more than one road realization
  assert.equal(limitFields(L("max"), { modes: ["history"], realizations: 4 }).maxProbability, true);
  assert.equal(limitFields(L("max", { domain: "history" }), { modes: ["history"], realizations: 4 }).crossings, false);
  // rms is both: spectral when the spectral mode runs (no target, no crossings there)
  f = limitFields(L("rms"), { modes: ["history", "spectral"], realizations: 4 });
  assert.deepEqual([f.domain, f.resolved, f.crossings, f.maxProbability], [true, "spectral", false, false]);
  // one domain only: no choice
  assert.equal(limitFields(L("expected_peak"), hist).domain, false);
  assert.equal(limitFields(L("expected_peak"), hist).resolved, "spectral");
  assert.equal(limitFields(L("airborne_fraction", { output: "contact_force" }), hist).domain, false);
  assert.equal(limitFields(L("airborne_fraction", { output: "contact_force" }), { ...hist, realizations: 3 }).maxProbability, true);
  // a build without the spectral mode offers no spectral domain
  assert.deepEqual(limitFields(L("max"), { ...hist, spectral: false }).domains, ["history"]);
  assert.equal(limitDomain(L("dlc")), "spectral");
  assert.equal(limitDomain(L("min")), "history");
  assert.equal(limitDomain(L("min", { domain: "spectral" })), "spectral");
});
