// The design-limit presets of the editor (js/editor/limits.js) and the job page's badge text
// (js/limits.js), as pure functions.

import assert from "node:assert/strict";
import { test } from "node:test";

import { createCatalog } from "../js/catalog.js";
import { OBJECTIVE_STATISTICS } from "../js/editor/design.js";
import {
  addLimit, COMFORT_CLASSES, LIMIT_STATISTICS, presetLimit, STATISTIC_LABELS, statisticOptions,
} from "../js/editor/limits.js";
import { limitBadgeText } from "../js/limits.js";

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

test("statistic options: the limits' and the objectives' lists in their order, each labelled", () => {
  assert.deepEqual(statisticOptions(["rms", "min"]), [
    { value: "rms", label: "RMS" },
    { value: "min", label: "min over the history" },
  ]);
  assert.deepEqual(LIMIT_STATISTICS.map((o) => o.value),
    ["max", "min", "abs_max", "rms", "weighted_rms", "expected_peak", "dlc"]);
  assert.deepEqual(OBJECTIVE_STATISTICS.map((o) => o.value),
    ["rms", "weighted_rms", "max", "abs_max", "expected_peak", "dlc"]);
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

test("badge text: alpha and the scenario with symbols and units", () => {
  const cat = createCatalog({
    parameters: [
      { path: "model.m1", section: "model", symbol: "m1", unit: "kg", label: "sprung mass" },
      { path: "road.G0", section: "road", symbol: "G0", unit: "m^3", label: "road roughness" },
    ],
    outputs: [],
    statistics: [],
  });
  const lim = { name: "tire lift-off", possibility: 0.2305, necessity: 0, scenario: { "model.m1": 280.35, "road.G0": 5.1e-4, "model.g": 9.81 } };
  const text = limitBadgeText(lim, ["model.m1", "road.G0"], cat);
  assert.match(text, /^tire lift-off possible up to α = 0\.23/);
  assert.match(text, /scenario m1 = 280 kg, G0 = /);
  assert.doesNotMatch(text, /g = 9\.81/);
  assert.equal(limitBadgeText({ name: "x", possibility: 0 }, [], cat), "x: not possible (Π = 0)");
});
