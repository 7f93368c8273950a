// The Elements panel of the model section: per element slot of the model type (elements.js
// ELEMENT_SLOTS: the quarter car's one corner today) the tire (linear or unilateral), the damper
// (none: the linear c1; bilinear; degressive; a force-velocity table), the bump and the rebound
// stop (off or on: a clearance, crisp or fuzzy in the usual card, and a force-penetration table
// that starts as the engine's ADAMS/Car table from the API's schema). Switching a kind rewrites
// the draft through elements.js (the kind left is kept to come back to) and draws the form again
// (c1's card comes and goes with the damper). The tables, the clearances and the damper's rates
// are checked as they are typed with the API's rules and words (shown until the API's own 422
// messages, which are shown at their fields as everywhere, come in).

import { endpoints } from "../api.js";
import { catalog } from "../catalog.js";
import { clear, h, uniqueId } from "../dom.js";
import { draft } from "../draft.js";
import {
  DAMPER_FIELDS, DAMPER_KINDS, STOPS, clearanceProblem, damperFieldProblem, damperKind, defaultStopTable, elementParameter,
  elementSlots, parseRows, setDamperKind, setStop, setTire, slotFieldDescription, tableProblems, tireKind,
} from "../elements.js";
import { unitTag } from "../format.js";
import { modelDef } from "../models.js";
import { asText, getPath, modelOf, parseNumber, setPath } from "../spec.js";
import { paramCard } from "./param-card.js";
import { reference } from "./reference.js";

const STOP_TITLES = { bump_stop: "Bump stop (compression)", rebound_stop: "Rebound stop (extension)" };

let presetModels = null;

/** The models of every built-in spec (fetched once; a failed fetch is tried again next time). */
async function builtInModels() {
  if (presetModels) return presetModels;
  const names = (reference.presets || []).map((p) => p.name);
  const got = await Promise.allSettled(names.map((n) => endpoints.preset(n)));
  const models = got.filter((r) => r.status === "fulfilled" && r.value && r.value.model).map((r) => r.value.model);
  if (names.length && got.every((r) => r.status === "fulfilled")) presetModels = models;
  return models;
}

/** A built-in spec's stop `which` at the slot of a model type (its clearance), else null. */
async function stopTemplate(type, slot, which) {
  for (const model of await builtInModels()) {
    if ((model.type || "quarter_car") !== type) continue;
    const section = getPath({ model }, slot.base);
    if (section && section[which] && typeof section[which] === "object") return section[which];
  }
  return null;
}

/** The spec object at the slot's base to edit, created when missing. */
function sectionOf(form, slot) {
  let section = getPath(form.spec, slot.base);
  if (!section || typeof section !== "object") {
    section = {};
    setPath(form.spec, slot.base, section);
  }
  return section;
}

/** The spec object at the slot's base to read (an empty one, not added, when missing). */
function readSection(form, slot) {
  const section = getPath(form.spec, slot.base);
  return section && typeof section === "object" ? section : {};
}

/** Draw the whole form again and focus `sel` (a kind changes the cards of the model section). */
function redraw(form, sel) {
  form.changed();
  if (form.rerender) form.rerender();
  const el = sel && form.root.querySelector(sel);
  if (el) el.focus({ preventScroll: true });
}

/** The list of the problems found as the field is typed, shown until the API's own list has
 * messages for the field (CSS: a non-empty .field-errors hides the .client-errors after it). */
function clientList() {
  return h("ul", { class: "field-errors client-errors", "aria-live": "polite" });
}

function showClient(list, messages) {
  clear(list);
  for (const m of messages) list.append(h("li", {}, m));
}

/**
 * An editable table of [x, y] rows at `path`: `columns` [[name, unit], [name, unit]]; rows from
 * the spec, else `fallback` (the default, shown and marked; the first edit writes it). Rows are
 * added (extrapolated from the last two) and removed; `kind` ("damper" | "stop") checks it.
 */
function tableEditor(form, { path, columns, fallback, kind, fallbackNote, caption }) {
  const wrap = h("div", { class: "force-table", "data-table": path });
  const errors = form.errorList(path);
  const client = clientList();
  const note = h("p", { class: "hint table-note" });
  let inputs = [];
  let restore = null;
  // the default table is offered back once the spec has a table of its own
  const syncRestore = () => {
    if (restore) restore.hidden = !Array.isArray(getPath(form.spec, path));
  };
  const rowsNow = () => inputs.map((pair) => pair.map((el) => el.value));
  const check = () => showClient(client, tableProblems(getPath(form.spec, path) ?? fallback, kind).map((p) => p.message));
  const write = (rows) => {
    setPath(form.spec, path, parseRows(rows, parseNumber));
    note.textContent = "";
    syncRestore();
    check();
    form.changed();
  };
  const render = (focusSel) => {
    form.forget(path);
    const given = getPath(form.spec, path);
    const rows = Array.isArray(given) ? given : fallback || [];
    note.textContent = !Array.isArray(given) && fallback ? fallbackNote || "" : "";
    inputs = rows.map((r, i) => columns.map(([name], j) => {
      const input = h("input", {
        type: "text", inputmode: "decimal", autocomplete: "off", spellcheck: "false",
        "aria-label": `${name}, row ${i + 1}`, "data-path": `${path}.${i}.${j}`,
        value: asText(Array.isArray(r) ? r[j] : ""), "aria-describedby": errors.id,
        oninput: () => write(rowsNow()),
      });
      form.bindInput(`${path}.${i}.${j}`, input);
      return input;
    }));
    const addButton = h("button", {
      type: "button", class: "small", "data-action": "add-row",
      onclick: () => {
        const rows2 = rowsNow();
        const n = rows2.length;
        const num = (i, j) => parseNumber(rows2[i][j]);
        let extra = ["", ""];
        if (n >= 2 && [0, 1].every((j) => typeof num(n - 1, j) === "number" && typeof num(n - 2, j) === "number")) {
          extra = [0, 1].map((j) => String(Number((2 * num(n - 1, j) - num(n - 2, j)).toPrecision(6))));
        }
        write([...rows2, extra]);
        render(`[data-path="${path}.${n}.0"]`);
      },
    }, "Add a row");
    const table = h("table", { class: "rows-table" },
      caption ? h("caption", {}, caption) : null,
      h("thead", {}, h("tr", {},
        columns.map(([name, unit]) => h("th", { scope: "col" }, `${name} ${unitTag(unit)}`)),
        h("th", { scope: "col" }, h("span", { class: "visually-hidden" }, "remove")))),
      h("tbody", {}, inputs.map((pair, i) => h("tr", { "data-row": String(i) },
        pair.map((el) => h("td", {}, el)),
        h("td", {}, h("button", {
          type: "button", class: "small secondary", "aria-label": `remove row ${i + 1}`,
          onclick: () => {
            const rows2 = rowsNow();
            rows2.splice(i, 1);
            write(rows2);
            render('[data-action="add-row"]');
          },
        }, "×"))))));
    restore = fallback
      ? h("button", {
        type: "button", class: "small secondary", "data-action": "default-table",
        onclick: () => {
          const section = getPath(form.spec, path.split(".").slice(0, -1).join("."));
          if (section) delete section[path.split(".").pop()];
          check();
          form.changed();
          render('[data-action="add-row"]');
        },
      }, "Use the default table")
      : null;
    syncRestore();
    form.register(path, { errors, focus: (inputs[0] && inputs[0][0]) || addButton });
    clear(wrap).append(table, h("div", { class: "table-actions" }, addButton, restore), note, errors, client);
    check();
    const el = focusSel && wrap.querySelector(focusSel);
    if (el) el.focus();
  };
  render();
  return wrap;
}

function tireBlock(form, slot, def) {
  const section = readSection(form, slot);
  const path = `${slot.base}.tire`;
  const errors = form.errorList(path);
  const name = uniqueId("tire");
  const about = slotFieldDescription(reference.schema, def, slot, "tire");
  const choices = [
    ["linear", "linear: can pull the wheel to the road"],
    ["unilateral", "unilateral: lifts off the road"],
  ];
  const radios = choices.map(([value]) => h("input", {
    type: "radio", name, value, checked: tireKind(section) === value, "data-element": `tire:${slot.key}`,
    onchange: () => redraw(form, setTireAnd(form, slot, value)),
  }));
  form.register(path, { errors, focus: radios[0] });
  return h("div", { class: "element", "data-element-block": "tire" },
    h("h4", {}, "Tire"),
    h("div", { class: "checks", role: "radiogroup", "aria-label": `Tire (${slot.title})` },
      choices.map(([, text], i) => h("label", {}, radios[i], text))),
    about ? h("p", { class: "hint" }, about) : null,
    errors);
}

function setTireAnd(form, slot, value) {
  setTire(sectionOf(form, slot), value);
  return `input[data-element="tire:${slot.key}"][value="${value}"]`;
}

function cardWithCheck(form, meta, problem) {
  const card = paramCard(form, meta);
  const client = clientList();
  card.append(client);
  const check = () => {
    const msg = problem(getPath(form.spec, meta.path));
    showClient(client, msg ? [msg] : []);
  };
  card.addEventListener("input", check);
  card.addEventListener("change", check);
  check();
  return card;
}

function damperBlock(form, slot, type) {
  const section = readSection(form, slot);
  const kind = damperKind(section);
  const path = `${slot.base}.damper`;
  const errors = form.errorList(path);
  const id = uniqueId("damper");
  const select = h("select", {
    id, "data-element": `damper:${slot.key}`, "aria-describedby": errors.id,
    onchange: () => {
      if (setDamperKind(sectionOf(form, slot), select.value, draft.stash, `elements:${type}:${slot.base}`)) {
        redraw(form, `select[data-element="damper:${slot.key}"]`);
      }
    },
  }, DAMPER_KINDS.map((k) => h("option", { value: k.value, selected: k.value === kind }, k.label)),
  kind === "unknown" ? h("option", { value: "unknown", selected: true, disabled: true }, "unknown") : null);
  form.register(path, { errors, focus: select });
  const cat = catalog();
  let body = null;
  if (kind === "none") {
    const c1 = elementParameter(cat, type, slot, "c1");
    body = h("p", { class: "hint" }, `The damper is linear: ${c1.label} ${c1.symbol} (its card above). A damper of another kind replaces it; its rates start from c1 (compression c1/2, rebound 3·c1/2: the mean is c1), and “none” brings c1 back.`);
  } else if (DAMPER_FIELDS[kind]) {
    body = h("div", { class: "params" }, DAMPER_FIELDS[kind].map((f) => cardWithCheck(
      form, elementParameter(cat, type, slot, `damper.${f}`), (v) => damperFieldProblem(f, v))));
  } else if (kind === "table") {
    body = tableEditor(form, {
      path: `${path}.points`, kind: "damper", columns: [["v", "m/s"], ["F", "N"]],
      caption: "Force over the velocity (rebound positive), piecewise linear, extrapolated with the end slopes",
    });
  }
  return h("div", { class: "element", "data-element-block": "damper" },
    h("h4", {}, h("label", { for: id }, "Damper")), select, body, errors);
}

function stopBlock(form, slot, type, def, which) {
  const section = readSection(form, slot);
  const path = `${slot.base}.${which}`;
  const on = Boolean(section[which]);
  const errors = form.errorList(path);
  const box = h("input", {
    type: "checkbox", checked: on, "data-element": `${which}:${slot.key}`, "aria-describedby": errors.id,
    onchange: async () => {
      const template = box.checked ? await stopTemplate(type, slot, which) : null;
      if (setStop(sectionOf(form, slot), which, box.checked, draft.stash, `elements:${type}:${slot.base}`, template)) {
        redraw(form, `input[data-element="${which}:${slot.key}"]`);
      }
    },
  });
  form.register(path, { errors, focus: box });
  const parts = [];
  if (on) {
    const cat = catalog();
    parts.push(h("div", { class: "params" },
      cardWithCheck(form, elementParameter(cat, type, slot, `${which}.clearance`), clearanceProblem)));
    const fallback = defaultStopTable(reference.schema, def, slot, which);
    parts.push(tableEditor(form, {
      path: `${path}.table`, kind: "stop", columns: [["penetration", "m"], ["force", "N"]], fallback,
      fallbackNote: "The engine's default table (the ADAMS/Car example stop of Project Chrono, from the service's schema); an edit makes it the spec's own.",
      caption: "Force over the penetration beyond the clearance, extrapolated with the last slope",
    }));
  }
  return h("div", { class: "element", "data-element-block": which },
    h("h4", {}, h("label", { class: "check-line" }, box, ` ${STOP_TITLES[which]}`)),
    ...parts, errors);
}

/** The lift-off statistic at hand: a button adding the slot's contact force and
 * airborne_fraction (the share of the time airborne) when the tire is unilateral and the spec
 * does not ask it. */
function airborneHint(form, slot) {
  const section = readSection(form, slot);
  if (tireKind(section) !== "unilateral") return null;
  const stats = getPath(form.spec, "analysis.statistics") ?? form.defaultFor("analysis.statistics") ?? [];
  const outputs = form.spec.outputs;
  const contact = slot.contact || "contact_force";
  if (Array.isArray(stats) && stats.includes("airborne_fraction") && (!Array.isArray(outputs) || outputs.includes(contact))) return null;
  const stat = catalog().statistic("airborne_fraction", "history");
  return h("p", { class: "hint airborne-hint" },
    `The wheel may leave the road: the ${stat.label} bounds how long. `,
    h("button", {
      type: "button", class: "small", id: `airborne-${slot.key}`,
      onclick: () => {
        const now = Array.isArray(stats) ? [...stats] : [];
        if (!now.includes("airborne_fraction")) now.push("airborne_fraction");
        setPath(form.spec, "analysis.statistics", now);
        if (Array.isArray(outputs) && !outputs.includes(contact)) outputs.push(contact);
        redraw(form, '[data-path="analysis.statistics"] input[value="airborne_fraction"]');
      },
    }, "Bound the time airborne"));
}

/** The Elements panel of the model section (null when the model type has no element slot). */
export function elementsPanel(form) {
  const { type } = modelOf(form.spec);
  const slots = elementSlots(type);
  if (!slots.length) return null;
  const def = modelDef(reference.schema, type);
  return h("div", { class: "param-group elements-panel", id: "elements-panel", "data-group": "elements" },
    h("h3", { class: "group-title" }, "Nonlinear elements"),
    h("p", { class: "hint" }, "Where the limits are the linear model is wrong: a tire that lifts off, stops, a damper stiffer in rebound than in compression. The time-domain modes only (the spectral mode is linear)."),
    slots.map((slot) => h("div", { class: "element-slot", "data-slot": slot.key },
      slots.length > 1 ? h("h4", { class: "slot-title" }, slot.title) : null,
      h("div", { class: "elements-grid" },
        tireBlock(form, slot, def),
        damperBlock(form, slot, type),
        STOPS.map((which) => stopBlock(form, slot, type, def, which))),
      airborneHint(form, slot))));
}
