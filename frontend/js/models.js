// The vehicle models of a spec (quarter car, half car, full car) as the editor needs them: the
// model types and their parameter groups from the catalog (the body, each axle, the seat), the
// schema's defaults of a model type (its axles and seat included), switching the draft's model
// (the model left is kept per type, so switching back restores it), the seat on and off, and the
// full car's track coherence. Pure: no DOM, no fetch; the catalog index (catalog.js) and the
// API's JSON schema are passed in.

import { inElementSlot } from "./elements.js";

/** "full_car" → "full car". */
export function modelLabel(type) {
  return String(type || "quarter_car").replace(/_/g, " ");
}

/** The titles of the parameter groups by the path's second part ("model.front.k1" → front). */
const GROUP_TITLES = {
  body: "Body", front: "Front axle", rear: "Rear axle", seat: "Seat and occupant",
  damper: "Damper (nonlinear)", bump_stop: "Bump stop", rebound_stop: "Rebound stop",
};

/** The quarter car's optional nonlinear elements: sections whose fields are parameters only
 * when the draft has the section (a damper's fields depend on its kind; it replaces c1). */
export const ELEMENT_GROUPS = ["damper", "bump_stop", "rebound_stop"];

/** The group of a model parameter's path: "model.front.k1" → "front", "model.m1" → "body". */
export function groupOf(path) {
  const parts = String(path).split(".");
  return parts.length >= 3 ? parts[1] : "body";
}

/**
 * The model parameters of a catalog model type in groups, in the catalog's order of first
 * appearance: [{key, title, params}] with "body" (the quarter car's whole corner, or the ride
 * models' body), "front", "rear" and "seat" (only when `seat`). `cat` is a catalog index.
 * `model` is the draft's model section: a nonlinear element's parameters (ELEMENT_GROUPS) are
 * listed only for the fields its section has, and `c1` not when a `damper` replaces it.
 * `slots` (elements.js ELEMENT_SLOTS of the type) are the sections the Elements panel edits: their
 * elements' parameters are left out here (the panel shows them), and a slot's `c1` beside its
 * damper too.
 */
export function parameterGroups(cat, type, seat = false, model = null, slots = []) {
  const groups = new Map();
  const present = (key, field) => {
    const sec = model && model[key];
    return Boolean(sec && typeof sec === "object" && sec[field] !== undefined);
  };
  for (const p of cat.section("model", type)) {
    const key = groupOf(p.path);
    if (key === "seat" && !seat) continue;
    if (ELEMENT_GROUPS.includes(key) && !present(key, p.path.split(".")[2])) continue;
    if (p.path === "model.c1" && model && model.damper) continue;
    if (inElementSlot(p.path, slots)) continue;
    if (slots.some((sl) => p.path === `${sl.base}.c1` && getIn(model, sl.base) && getIn(model, sl.base).damper)) continue;
    if (!groups.has(key)) groups.set(key, { key, title: GROUP_TITLES[key] || key, params: [] });
    groups.get(key).params.push(p);
  }
  return [...groups.values()];
}

/** The object at a slot's base ("model", "model.front") within the model section. */
function getIn(model, base) {
  let node = model;
  for (const part of base.split(".").slice(1)) node = node && typeof node === "object" ? node[part] : undefined;
  return node && typeof node === "object" ? node : null;
}

/** The JSON-schema definition of the model type `type` (the one whose `type` is that const). */
export function modelDef(schema, type) {
  const defs = (schema && schema.$defs) || {};
  const model = schema && schema.properties && schema.properties.model;
  const refs = [model, ...((model && (model.oneOf || model.anyOf)) || [])]
    .map((m) => m && m.$ref)
    .filter(Boolean);
  for (const ref of refs) {
    const def = defs[ref.split("/").pop()];
    const t = def && def.properties && def.properties.type;
    if (t && (t.const === type || (Array.isArray(t.enum) && t.enum.includes(type)))) return def;
  }
  return null;
}

/** A model type's summary from its schema description, without the pointer to the code
 * ("Sign conventions: :mod:`…`"); "" when the schema does not describe it. */
export function modelSummary(schema, type) {
  const def = modelDef(schema, type);
  const text = String((def && def.description) || "").replace(/\s+/g, " ").trim();
  return text.replace(/\s*Sign conventions:.*$/s, "").trim();
}

/** The model types the schema's `model` accepts, in its order. */
export function schemaModelTypes(schema) {
  const defs = (schema && schema.$defs) || {};
  const model = schema && schema.properties && schema.properties.model;
  return ((model && (model.oneOf || model.anyOf)) || [])
    .map((m) => m && m.$ref && defs[m.$ref.split("/").pop()])
    .map((def) => def && def.properties && def.properties.type && def.properties.type.const)
    .filter(Boolean);
}

/** The definition a property refers to (directly or as one choice of an anyOf besides null). */
function refDef(schema, prop) {
  const defs = (schema && schema.$defs) || {};
  const ref = prop.$ref || ((prop.anyOf || []).find((p) => p.$ref) || {}).$ref;
  return ref ? defs[ref.split("/").pop()] : null;
}

/**
 * The schema's defaults of a model type's fields by dotted path ({"model.g": 9.81,
 * "model.front.k_arb": 0, "model.seat.x": 0}), nested sections (axles, seat) walked.
 */
export function modelDefaults(schema, type) {
  const out = {};
  const walk = (def, prefix, depth) => {
    for (const [field, prop] of Object.entries((def && def.properties) || {})) {
      if (field === "type") continue;
      const path = `${prefix}.${field}`;
      if ("default" in prop && prop.default !== null && typeof prop.default !== "object") out[path] = prop.default;
      const inner = depth < 3 ? refDef(schema, prop) : null;
      if (inner && inner.properties) walk(inner, path, depth + 1);
    }
  };
  walk(modelDef(schema, type), "model", 0);
  return out;
}

/** The names of the fields of a model type's section `sub` ("" the model itself, "seat", "front"). */
export function sectionFields(schema, type, sub = "") {
  const def = modelDef(schema, type);
  if (!def || !sub) return Object.keys((def && def.properties) || {}).filter((f) => f !== "type");
  // a section may be one of several kinds (a damper: bilinear, degressive, table): every kind's
  const prop = (def.properties || {})[sub] || {};
  const choices = [prop, ...(prop.anyOf || []), ...(prop.anyOf || []).flatMap((c) => c.oneOf || []), ...(prop.oneOf || [])];
  const defs = choices.map((c) => refDef(schema, c)).filter(Boolean);
  return [...new Set(defs.flatMap((d) => Object.keys(d.properties || {})))].filter((f) => f !== "type");
}

/** The model types that drive on two wheel tracks (the road's coherence applies to them). */
export const TWO_TRACKS = ["full_car"];

const clone = (x) => (x === undefined ? undefined : JSON.parse(JSON.stringify(x)));
const KEY = (type) => `model:${type}`;

/**
 * Switch the spec's model to `type`, in place. The model left and its outputs are kept in
 * `stash` (by type); the new one is the stashed one of `type`, else `template`'s (a built-in
 * spec of that type: its model and outputs), else `{type}` (the API then names what is
 * missing). The outputs become those kept for `type`, else the template's, else the current
 * outputs the new model has (its first output when none). History and spectral statistics the
 * new model has no output for are dropped (`cat`: the catalog index). Returns false when the
 * model already is of that type.
 */
export function switchModel(spec, type, stash, template, cat) {
  const current = spec.model && typeof spec.model === "object" ? spec.model : {};
  const from = current.type || "quarter_car";
  if (from === type) return false;
  stash[KEY(from)] = { model: current, outputs: clone(spec.outputs) };
  const kept = stash[KEY(type)];
  const tpl = template && template.model && (template.model.type || "quarter_car") === type ? template : null;
  const model = kept ? kept.model : tpl ? clone(tpl.model) : {};
  model.type = type;
  spec.model = model;
  const seat = Boolean(model.seat);
  const names = cat.outputsOf(type, seat).map((o) => o.name);
  const has = (o) => names.includes(o);
  let outputs = kept && Array.isArray(kept.outputs) ? kept.outputs : tpl && Array.isArray(tpl.outputs) ? clone(tpl.outputs) : null;
  if (!outputs) {
    outputs = (Array.isArray(spec.outputs) ? spec.outputs : []).filter(has);
    if (!outputs.length && names.length) outputs = [names[0]];
  }
  spec.outputs = outputs;
  dropInapplicable(spec, cat);
  // the tracks' coherence is the full car's: kept aside for the models on one track
  const road = spec.road && typeof spec.road === "object" ? spec.road : null;
  if (road && !TWO_TRACKS.includes(type) && road.coherence !== undefined) {
    stash["coherence:tracks"] = road.coherence;
    delete road.coherence;
  } else if (road && TWO_TRACKS.includes(type) && road.coherence === undefined && stash["coherence:tracks"] !== undefined) {
    road.coherence = stash["coherence:tracks"];
  }
  return true;
}

/** Drop the history and spectral statistics of the spec that its model has no output for. */
export function dropInapplicable(spec, cat) {
  const model = spec.model || {};
  const type = model.type || "quarter_car";
  const seat = Boolean(model.seat);
  const analysis = spec.analysis;
  if (!analysis || typeof analysis !== "object") return;
  const keep = (domain) => new Set(cat.statisticsOf(domain, type, seat).map((s) => s.name));
  if (Array.isArray(analysis.statistics) && cat.loaded) {
    const ok = keep("history");
    analysis.statistics = analysis.statistics.filter((s) => ok.has(s));
  }
  const spectral = analysis.spectral;
  if (spectral && Array.isArray(spectral.statistics) && cat.loaded) {
    const ok = keep("spectral");
    spectral.statistics = spectral.statistics.filter((s) => ok.has(s));
  }
}

/**
 * Give the spec's model a seat (`on`) or take it away, in place: a seat taken away is kept in
 * `stash` and comes back as it was; a new one is `template`'s seat (a built-in spec of the same
 * model type) or empty (the API names its required fields). Outputs of the seat are dropped with
 * it. Returns false when nothing changed (or the model is the quarter car: it has no seat).
 */
export function setSeat(spec, on, stash, template, cat) {
  const model = spec.model;
  if (!model || typeof model !== "object" || !model.type || model.type === "quarter_car") return false;
  const key = `seat:${model.type}`;
  if (on === Boolean(model.seat)) return false;
  if (on) {
    const tpl = template && template.model && template.model.type === model.type && template.model.seat;
    model.seat = stash[key] || (tpl ? clone(tpl) : {});
    const names = new Set(cat.outputsOf(model.type, true).map((o) => o.name));
    const seatOnly = [...names].filter((n) => !cat.outputsOf(model.type, false).some((o) => o.name === n));
    if (Array.isArray(spec.outputs)) for (const n of seatOnly) if (!spec.outputs.includes(n)) spec.outputs.push(n);
  } else {
    stash[key] = model.seat;
    delete model.seat;
    const names = new Set(cat.outputsOf(model.type, false).map((o) => o.name));
    if (Array.isArray(spec.outputs)) spec.outputs = spec.outputs.filter((o) => names.has(o));
    dropInapplicable(spec, cat);
  }
  return true;
}

/**
 * The output of a model measuring `quantity` ("contact_force", "working_space"): the quarter
 * car's own name when the model has it, else its first corner's ("front_contact_force",
 * "front_left_contact_force"); `quantity` itself when none has it (`names`: the model's outputs).
 */
export function quantityOutput(names, quantity) {
  if (names.includes(quantity)) return quantity;
  return names.find((n) => n.endsWith(`_${quantity}`)) || quantity;
}

/** The kinds of the full car's track coherence, as `road.coherence` has them (default: absent). */
export const COHERENCE_KINDS = ["default", "identical", "independent", "ammon"];

/** The kind of a road's coherence: "default" when absent, else its type (as given). */
export function coherenceKind(road) {
  const c = road && road.coherence;
  if (c === undefined || c === null) return "default";
  return c && typeof c === "object" && c.type ? String(c.type) : "unknown";
}

/**
 * Set the coherence of `road` to `kind`, in place: "default" removes it (the API's default by
 * the road class applies), "identical"/"independent" are `{type}`, "ammon" comes back with the
 * parameters it had (kept in `stash`), else with `ammonStart` (e.g. the schema's defaults).
 */
export function setCoherence(road, kind, stash, ammonStart = {}) {
  const old = road.coherence;
  if (old && old.type === "ammon") stash["coherence:ammon"] = old;
  if (kind === "default") delete road.coherence;
  else if (kind === "ammon") road.coherence = stash["coherence:ammon"] || { type: "ammon", ...ammonStart };
  else road.coherence = { type: kind };
}
