// The model section of the editor: the model picker (every model type of the catalog), the seat
// of the half and full car, the schematic of the chosen model (schematic.js), and the parameter
// cards in groups (the body, the front and the rear axle, the seat), each parameter crisp or
// fuzzy as for the quarter car (param-card.js), and the nonlinear elements' panel (elements.js).
// The parameters, their groups and labels come from the catalog; a model type picked for the first
// time starts from the first built-in spec of that type (its model and outputs), and the model
// left is kept to come back to.

import { endpoints } from "../api.js";
import { h, uniqueId } from "../dom.js";
import { catalog } from "../catalog.js";
import { draft } from "../draft.js";
import { elementSlots } from "../elements.js";
import { modelLabel, modelSummary, parameterGroups, setSeat, switchModel } from "../models.js";
import { modelOf } from "../spec.js";
import { section } from "./fields.js";
import { elementsPanel } from "./elements.js";
import { paramCard } from "./param-card.js";
import { reference } from "./reference.js";
import { schematicPanel } from "./schematic.js";

let templates = null;

/** The first built-in spec of each model type (the presets, fetched once). */
async function templateFor(type) {
  if (!templates) {
    const names = (reference.presets || []).map((p) => p.name);
    const got = await Promise.allSettled(names.map((n) => endpoints.preset(n)));
    const found = new Map();
    for (const r of got) {
      if (r.status !== "fulfilled" || !r.value || typeof r.value !== "object") continue;
      const t = (r.value.model && r.value.model.type) || "quarter_car";
      if (!found.has(t)) found.set(t, r.value);
    }
    // a failed fetch (or presets not loaded yet) is tried again on the next pick
    if (names.length && got.every((r) => r.status === "fulfilled")) templates = found;
    else return found.get(type) || null;
  }
  return templates.get(type) || null;
}

/** Redraw the whole form (the outputs, statistics and road depend on the model) and focus `sel`. */
function redraw(form, sel) {
  if (form.rerender) form.rerender();
  const el = sel && form.root.querySelector(sel);
  if (el) el.focus({ preventScroll: true });
}

function picker(form) {
  const cat = catalog();
  const types = cat.modelTypes().length ? cat.modelTypes() : ["quarter_car"];
  const { type } = modelOf(form.spec);
  const name = uniqueId("model");
  const errors = form.errorList("model.type");
  const status = h("span", { class: "hint", id: "model-pick-status", role: "status" });
  const radios = h("div", { class: "checks model-picker", role: "radiogroup", "aria-label": "Vehicle model", id: "model-picker" },
    types.map((t) => h("label", {}, h("input", {
      type: "radio", name, value: t, checked: t === type, "data-model": t,
      onchange: async () => {
        status.textContent = `Loading the ${modelLabel(t)}…`;
        const kept = draft.stash[`model:${t}`];
        const template = kept ? null : await templateFor(t);
        if (!switchModel(draft.spec, t, draft.stash, template, catalog())) return;
        form.changed();
        redraw(form, `#model-picker input[value="${t}"]`);
      },
    }), modelLabel(t))));
  form.register("model.type", { errors, focus: radios });
  return h("div", { class: "field" }, h("span", { class: "label" }, "Vehicle model"), radios, status, errors);
}

function seatToggle(form) {
  const { type, seat } = modelOf(form.spec);
  if (type === "quarter_car") return null;
  const errors = form.errorList("model.seat");
  const box = h("input", {
    type: "checkbox", id: "model-seat", checked: seat, "aria-describedby": errors.id,
    onchange: async () => {
      const template = box.checked && !draft.stash[`seat:${type}`] ? await templateFor(type) : null;
      if (!setSeat(draft.spec, box.checked, draft.stash, template, catalog())) return;
      form.changed();
      redraw(form, "#model-seat");
    },
  });
  form.register("model.seat", { errors, focus: box });
  return h("div", { class: "field" },
    h("label", { class: "check-line" }, box, " a seat with its occupant (the seat's acceleration and the ISO 2631-1 vibration total at the seat)"),
    errors);
}

/** The model section (rendered again with the whole form when the model or the seat changes). */
export function modelSection(form) {
  const { type, seat } = modelOf(form.spec);
  // the elements' cards are the Elements panel's (per element slot of the model type)
  const groups = parameterGroups(catalog(), type, seat, form.spec.model, elementSlots(type));
  const panel = schematicPanel(() => draft.spec, (path) => form.focusField(path));
  const cards = groups.map((g) => h("div", { class: "param-group", "data-group": g.key },
    groups.length > 1 ? h("h3", { class: "group-title" }, g.title) : null,
    h("div", { class: "params" }, g.params.map((meta) => paramCard(form, meta)))));
  const fieldset = section(`Vehicle model: ${modelLabel(type)}`,
    `${modelSummary(reference.schema, type)} Any parameter may be crisp or a fuzzy number.`.trim(),
    h("div", { class: "model-head" }, picker(form), seatToggle(form)),
    panel.element,
    ...cards,
    elementsPanel(form));
  fieldset.dataset.section = "model";
  // the drawing follows every edit of the model's values
  fieldset.addEventListener("input", () => panel.refresh());
  fieldset.addEventListener("change", () => panel.refresh());
  panel.draw();
  return fieldset;
}
