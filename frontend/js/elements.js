// The nonlinear elements of a model as the editor's Elements panel edits them: the tire (linear
// or unilateral), the damper (none: the linear c1; bilinear; degressive; a force-velocity table)
// and the bump and rebound stops (a clearance and a force-penetration table). Pure: no DOM, no
// fetch; the API's JSON schema and the catalog index are passed in.
//
// The panel is driven by the element *slots* of a model type (ELEMENT_SLOTS): a slot is the
// section of the spec that holds one set of elements ("model" for the quarter car's one corner,
// "model.front" and "model.rear" for the axles of the half and full car): every path below is
// `${slot.base}.<field>`.

import { shapeOf } from "./fuzzy.js";

/** The element slots of each model type: `base` is the spec section holding `tire`, `c1`,
 * `damper`, `bump_stop` and `rebound_stop`; `title` heads its part of the panel; `contact` is
 * the output whose `airborne_fraction` counts the slot's lift-off. */
export const ELEMENT_SLOTS = {
  quarter_car: [{ key: "corner", base: "model", title: "The wheel's corner", contact: "contact_force" }],
  half_car: [
    { key: "front", base: "model.front", title: "Front axle", contact: "front_contact_force" },
    { key: "rear", base: "model.rear", title: "Rear axle", contact: "rear_contact_force" },
  ],
  // the full car's two corners of an axle share the axle's elements; the lift-off button bounds
  // the left corner's (the right one is one more output of the same axle)
  full_car: [
    { key: "front", base: "model.front", title: "Front axle (both corners)", contact: "front_left_contact_force" },
    { key: "rear", base: "model.rear", title: "Rear axle (both corners)", contact: "rear_left_contact_force" },
  ],
};

/** The element slots of a model type ([] when it has none). */
export function elementSlots(type, slots = ELEMENT_SLOTS) {
  return slots[type || "quarter_car"] || [];
}

/** The sections of a slot that hold an element's parameters (their cards are the panel's). */
export const ELEMENT_SECTIONS = ["damper", "bump_stop", "rebound_stop"];
export const STOPS = ["bump_stop", "rebound_stop"];

/** Whether the model parameter at `path` belongs to a slot's element (the panel shows it). */
export function inElementSlot(path, slots) {
  return slots.some((s) => ELEMENT_SECTIONS.some((e) => String(path).startsWith(`${s.base}.${e}.`)));
}

/** The damper kinds the panel offers, in its order; "none" is the linear c1. */
export const DAMPER_KINDS = [
  { value: "none", label: "none: the linear damper c1" },
  { value: "bilinear", label: "bilinear: one rate in compression, one in rebound" },
  { value: "degressive", label: "degressive: F = c·v/(1 + d·|v|) per direction" },
  { value: "table", label: "table: a measured force-velocity curve" },
];

/** The kind of a slot section's damper: "none" without one, its type ("bilinear" when not given). */
export function damperKind(section) {
  const d = section && section.damper;
  if (d === undefined || d === null) return "none";
  if (typeof d !== "object" || Array.isArray(d)) return "unknown";
  const t = d.type === undefined ? "bilinear" : d.type;
  return DAMPER_KINDS.some((k) => k.value === t) ? t : "unknown";
}

/** The split of c1 when a damper replaces it: compression c1/2 and rebound 3·c1/2, whose mean is
 * c1 and whose ratio 3 is mid of the usual 2-4 (the paper-nonlinear preset's 1500/4500 of 3000). */
export const C1_SPLIT = { compression: 0.5, rebound: 1.5 };

const round6 = (x) => (Number.isFinite(x) ? Number(x.toPrecision(6)) : x);
const clone = (x) => (x === undefined ? undefined : JSON.parse(JSON.stringify(x)));
const isNum = (v) => typeof v === "number" && Number.isFinite(v);

/** A crisp or fuzzy number times `f` (every number of it); anything else as it is. */
export function scaleParam(value, f) {
  if (isNum(value)) return round6(value * f);
  if (!value || typeof value !== "object" || Array.isArray(value)) return value;
  const out = clone(value);
  for (const key of ["lower", "peak", "upper"]) if (isNum(out[key])) out[key] = round6(out[key] * f);
  if (Array.isArray(out.core)) out.core = out.core.map((v) => (isNum(v) ? round6(v * f) : v));
  if (Array.isArray(out.cuts)) {
    out.cuts = out.cuts.map((c) => (c && typeof c === "object"
      ? { ...c, lower: isNum(c.lower) ? round6(c.lower * f) : c.lower, upper: isNum(c.upper) ? round6(c.upper * f) : c.upper }
      : c));
  }
  return out;
}

/** The centre of a crisp or fuzzy number (its peak, its core's middle), else undefined. */
export function centreOf(value) {
  if (isNum(value)) return value;
  const shape = shapeOf(value);
  if (!shape.ok) return undefined;
  return (shape.core[0] + shape.core[1]) / 2;
}

/** The velocities [m/s] (rebound positive) of a table made from another damper's law. */
export const TABLE_VELOCITIES = [-1, -0.5, -0.2, 0, 0.2, 0.5, 1];

/** The force [N] at velocity `v` of a bilinear or degressive damper at its rates' centres. */
function lawForce(damper, v) {
  const side = v < 0 ? "compression" : "rebound";
  const c = centreOf(damper[side]);
  const d = centreOf(damper[`${side}_degressivity`]) || 0;
  return c === undefined ? undefined : (c * v) / (1 + d * Math.abs(v));
}

/** The slopes through (0, 0) of a table's first points on each side of v = 0: {compression, rebound}. */
function tableSlopes(points) {
  const ok = Array.isArray(points) && points.every((p) => Array.isArray(p) && isNum(p[0]) && isNum(p[1]));
  if (!ok) return {};
  const below = points.filter((p) => p[0] < 0).pop();
  const above = points.find((p) => p[0] > 0);
  return {
    compression: below ? round6(below[1] / below[0]) : undefined,
    rebound: above ? round6(above[1] / above[0]) : undefined,
  };
}

/** The rates {compression, rebound} a damper or c1 gives a bilinear damper. */
function ratesOf(section) {
  const kind = damperKind(section);
  if (kind === "none") {
    const c1 = section.c1;
    return c1 === undefined || c1 === null
      ? {}
      : { compression: scaleParam(c1, C1_SPLIT.compression), rebound: scaleParam(c1, C1_SPLIT.rebound) };
  }
  if (kind === "table") return tableSlopes(section.damper.points);
  return { compression: clone(section.damper.compression), rebound: clone(section.damper.rebound) };
}

/** c1 of a damper going back to linear: the mean of its rates (at their centres). */
function c1Of(section) {
  const { compression, rebound } = ratesOf(section);
  const a = centreOf(compression);
  const b = centreOf(rebound);
  return a === undefined || b === undefined ? undefined : round6((a + b) / 2);
}

const defined = (obj) => Object.fromEntries(Object.entries(obj).filter(([, v]) => v !== undefined));

/**
 * Switch the damper of a slot's `section` (the spec object at `slot.base`) to `kind`, in place.
 * What is left is kept in `stash` (under `key`, by kind) and comes back when that kind is picked
 * again; a kind picked for the first time starts from the current law: bilinear from c1 split by
 * C1_SPLIT (or from a table's slopes at 0), degressive with the bilinear rates and degressivities
 * 0 (the same force until they are set), a table of the current law at TABLE_VELOCITIES, and
 * "none" restores the c1 it replaced (else the mean of the rates). A damper removes c1 (the
 * spec takes one or the other). Returns false when the damper already is of that kind.
 */
export function setDamperKind(section, kind, stash, key) {
  const from = damperKind(section);
  if (from === kind || !DAMPER_KINDS.some((k) => k.value === kind)) return false;
  const saved = (k) => stash[`${key}:damper:${k}`];
  if (from === "none") stash[`${key}:damper:none`] = section.c1;
  else stash[`${key}:damper:${from}`] = clone(section.damper);
  if (kind === "none") {
    const c1 = saved("none") !== undefined ? saved("none") : c1Of(section);
    delete section.damper;
    if (c1 !== undefined) section.c1 = c1;
    return true;
  }
  let next = saved(kind) !== undefined ? clone(saved(kind)) : undefined;
  if (next === undefined) {
    const rates = ratesOf(section);
    if (kind === "bilinear") next = defined(rates);
    else if (kind === "degressive") {
      const d = section.damper && section.damper.type === "degressive" ? section.damper : {};
      next = { type: "degressive", ...defined(rates), compression_degressivity: d.compression_degressivity ?? 0, rebound_degressivity: d.rebound_degressivity ?? 0 };
    } else {
      const law = from === "degressive" ? section.damper : defined(rates);
      const points = TABLE_VELOCITIES.map((v) => [v, v === 0 ? 0 : lawForce(law, v)]);
      next = { type: "table", points: points.every((p) => isNum(p[1])) ? points.map(([v, f]) => [v, round6(f)]) : [] };
    }
  }
  section.damper = next;
  delete section.c1;
  return true;
}

/** The tire of a slot's section: "linear" (also when absent: the default) or "unilateral". */
export function tireKind(section) {
  return (section && section.tire) || "linear";
}

/** Set the tire: "linear" leaves the field out (the default), "unilateral" writes it. */
export function setTire(section, kind) {
  if (kind === "linear") delete section.tire;
  else section.tire = kind;
}

/**
 * Turn the stop `which` ("bump_stop" | "rebound_stop") of a slot's section on or off, in place:
 * a stop turned off is kept in `stash` and comes back as it was; a new one is `template`'s (a
 * built-in spec's stop, e.g. {clearance: 0.05}) or {} (the API then names the clearance it
 * needs). Without `table` a stop takes the engine's default table (the schema's). Returns false
 * when nothing changed.
 */
export function setStop(section, which, on, stash, key, template = null) {
  const has = Boolean(section[which]);
  if (on === has) return false;
  const k = `${key}:${which}`;
  if (on) section[which] = stash[k] ? clone(stash[k]) : template ? clone(template) : {};
  else {
    stash[k] = clone(section[which]);
    delete section[which];
  }
  return true;
}

/** The schema's definition of a slot's section ("model" or "model.front") of a model type. */
function slotDef(schema, modelDefinition, slot) {
  const defs = (schema && schema.$defs) || {};
  const ref = (prop) => {
    const r = prop && (prop.$ref || ((prop.anyOf || []).find((p) => p.$ref) || {}).$ref);
    return r ? defs[r.split("/").pop()] : null;
  };
  let def = modelDefinition;
  for (const part of slot.base.split(".").slice(1)) def = ref(def && def.properties && def.properties[part]);
  return { def, ref };
}

/** The default force table of a stop in the API's schema (the engine's ADAMS/Car table), or
 * null when the schema does not give one. `modelDefinition`: the model type's schema def. */
export function defaultStopTable(schema, modelDefinition, slot, which = "bump_stop") {
  const { def, ref } = slotDef(schema, modelDefinition, slot);
  const stop = ref(def && def.properties && def.properties[which]);
  const table = stop && stop.properties && stop.properties.table;
  return table && Array.isArray(table.default) ? clone(table.default) : null;
}

/** The description of a slot's field in the schema ("" when absent), e.g. the tire's. */
export function slotFieldDescription(schema, modelDefinition, slot, field) {
  const { def } = slotDef(schema, modelDefinition, slot);
  const prop = def && def.properties && def.properties[field];
  return String((prop && prop.description) || "");
}

/**
 * The catalog entry of a slot's element parameter `rel` ("damper.compression"): the model's own
 * entry at `${slot.base}.${rel}`, else the quarter car's `model.${rel}` under the slot's path,
 * else the catalog's stand-in.
 */
export function elementParameter(cat, type, slot, rel) {
  const path = `${slot.base}.${rel}`;
  const own = cat.section("model", type).find((p) => p.path === path);
  if (own) return own;
  const quarter = cat.section("model").find((p) => p.path === `model.${rel}`);
  return quarter ? { ...quarter, path } : cat.parameter(path, type);
}

/** The parameters of a damper kind, as `damper.<field>`. */
export const DAMPER_FIELDS = {
  bilinear: ["compression", "rebound"],
  degressive: ["compression", "rebound", "compression_degressivity", "rebound_degressivity"],
};

const fmt = (x) => String(round6(x));

/**
 * The problems of a force table as the API words them ([{row, message}], [] when none):
 * `kind` "damper" (velocity-force: v strictly increasing, F never decreasing, spanning v = 0
 * with zero force there, positive end slopes) or "stop" (penetration-force from [0, 0], both
 * strictly increasing). At least two rows, each two numbers.
 */
export function tableProblems(points, kind) {
  const name = kind === "damper" ? "points" : "table";
  if (!Array.isArray(points) || points.length < 2) return [{ row: null, message: `${name} needs at least two [x, y] points` }];
  const bad = points.findIndex((p) => !Array.isArray(p) || p.length !== 2 || !isNum(p[0]) || !isNum(p[1]));
  if (bad >= 0) return [{ row: bad, message: `${name}[${bad}]: enter two numbers` }];
  for (let i = 1; i < points.length; i += 1) {
    const [x0, y0] = points[i - 1];
    const [x1, y1] = points[i];
    if (!(x1 > x0)) return [{ row: i, message: `${name}[${i}]: the first column must be strictly increasing (${fmt(x1)} after ${fmt(x0)})` }];
    if (y1 < y0) return [{ row: i, message: `${name}[${i}]: the force decreases (${fmt(y1)} after ${fmt(y0)}): a negative slope is refused` }];
  }
  if (kind === "stop") {
    if (points[0][0] !== 0 || points[0][1] !== 0) return [{ row: 0, message: "table must start at [0, 0] (no force at contact)" }];
    for (let i = 1; i < points.length; i += 1) {
      if (!(points[i][1] > points[i - 1][1])) return [{ row: i, message: `table[${i}]: the force must increase with the penetration` }];
    }
    return [];
  }
  const xs = points.map((p) => p[0]);
  if (!(xs[0] <= 0 && 0 <= xs[xs.length - 1])) return [{ row: null, message: "points must span v = 0 (compression and rebound)" }];
  const i = xs.findIndex((x, j) => j >= 1 && x >= 0);
  const [[xa, ya], [xb, yb]] = [points[i - 1], points[i]];
  const f0 = ya + ((yb - ya) * (0 - xa)) / (xb - xa);
  if (Math.abs(f0) > 1e-9 * Math.max(1, ...points.map((p) => Math.abs(p[1])))) {
    return [{ row: null, message: `points must give zero force at v = 0, got ${fmt(f0)} N` }];
  }
  const n = points.length;
  if (!(points[1][1] > points[0][1] && points[n - 1][1] > points[n - 2][1])) {
    return [{ row: null, message: "points: the end slopes must be positive (they are extrapolated)" }];
  }
  return [];
}

/** The problem of a stop's clearance as the API words it (null when none or not a number yet:
 * the API's message then names it): it must be > 0 over its whole range. */
export function clearanceProblem(value) {
  const shape = shapeOf(value);
  if (!shape.ok) return null;
  const lo = shape.support[0];
  return lo <= 0 ? `clearance must be > 0 over its whole range, got ${fmt(lo)}` : null;
}

/** The problem of a damper field as the API words it (null when none or not a number yet):
 * a rate ("compression", "rebound") must be positive, a degressivity >= 0, over the whole range. */
export function damperFieldProblem(field, value) {
  const shape = shapeOf(value);
  if (!shape.ok) return null;
  const lo = shape.support[0];
  if (field.endsWith("_degressivity")) {
    return lo < 0 ? `${field} must be >= 0 over its whole range (a negative degressivity gives a damper of negative slope), got ${fmt(lo)}` : null;
  }
  return lo <= 0 ? `${field} must be positive over its whole range, got ${fmt(lo)}` : null;
}

/** Parse the rows of a table editor ([[text, text], ...]) into numbers (text kept as typed,
 * an empty cell ""), so the API's message names what is wrong. */
export function parseRows(rows, parse) {
  return rows.map((r) => r.map((t) => {
    const v = parse(t);
    return v === undefined ? "" : v;
  }));
}
