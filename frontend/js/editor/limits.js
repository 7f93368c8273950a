// The design-limits card of the editor (spec `limits`): one row per limit (name, output,
// statistic, lower and/or upper value) and presets: tire lift-off (contact_force min >= 0), the
// bump stop at ±stroke (working_space abs_max <= stroke) and the ISO 2631-1 comfort classes
// (acceleration weighted_rms <= 0.315 / 0.63 / 1 / 1.6 / 2.5 m/s²). The result reports the
// possibility and necessity of exceeding each (the job page's verdict, the limits figure). A row
// shows the domain, the crossing model and the target probability only where they apply
// (limitFields: the rules of app/contract/limit_spec.py and the spec's guards).

import { clear, h, uniqueId } from "../dom.js";
import { catalog } from "../catalog.js";
import { prettyUnit, unitTag } from "../format.js";
import { statisticUnit } from "../limits.js";
import { quantityOutput } from "../models.js";
import { asText, getPath, modelOf } from "../spec.js";
import { textField, selectField, section } from "./fields.js";

/** The editor's labels of the statistics that a limit or a design objective may bound. */
export const STATISTIC_LABELS = {
  max: "max over the history",
  min: "min over the history",
  abs_max: "largest |value| over the history",
  rms: "RMS",
  weighted_rms: "ISO 2631-1 weighted RMS (acceleration)",
  vibration_total: "ISO 2631-1 vibration total (half and full car)",
  expected_peak: "expected peak (spectral)",
  dlc: "dynamic load coefficient (spectral)",
  lift_off_rate: "rate of wheel lift-off (spectral)",
  airborne_fraction: "share of the time airborne (unilateral tire)",
};

/** Select options [{value, label}] of the named statistics, in that order (pure). */
export function statisticOptions(names) {
  return names.map((value) => ({ value, label: STATISTIC_LABELS[value] }));
}

export const LIMIT_STATISTICS = statisticOptions(
  ["max", "min", "abs_max", "rms", "weighted_rms", "vibration_total", "expected_peak", "dlc", "lift_off_rate",
    "airborne_fraction"]);

/** The ISO 2631-1 Annex C comfort classes: the upper end of each class [m/s²]. */
export const COMFORT_CLASSES = [
  { value: 0.315, label: "not uncomfortable" },
  { value: 0.63, label: "a little uncomfortable" },
  { value: 1.0, label: "fairly uncomfortable" },
  { value: 1.6, label: "uncomfortable" },
  { value: 2.5, label: "very uncomfortable" },
];

/**
 * The preset limits, pure (unit-testable): `kind` "lift-off" | "bump-stop" | "comfort". Of the
 * spec's model when `model` gives its output names (`outputs`) and whether it has the ISO 2631-1
 * vibration total (`vibrationTotal`): a ride model's first corner (its output select picks
 * another), the comfort of the seat (or the CG) by the vibration total; the quarter car's else.
 */
export function presetLimit(kind, value, model = null) {
  const names = (model && model.outputs) || [];
  const corner = (quantity) => quantityOutput(names, quantity);
  if (kind === "lift-off") return { name: "tire lift-off", output: corner("contact_force"), statistic: "min", lower: 0.0 };
  if (kind === "bump-stop") {
    const stroke = Number(value) > 0 ? Number(value) : 0.08;
    return { name: `bump stop ±${stroke} m`, output: corner("working_space"), statistic: "abs_max", upper: stroke };
  }
  const cls = COMFORT_CLASSES.find((c) => c.value === Number(value)) || COMFORT_CLASSES[2];
  if (model && model.vibrationTotal) {
    const output = names.includes("seat_acceleration") ? "seat_acceleration" : "acceleration";
    return { name: `comfort < ${cls.value} m/s²`, output, statistic: "vibration_total", upper: cls.value };
  }
  return { name: `comfort < ${cls.value} m/s²`, output: "acceleration", statistic: "weighted_rms", upper: cls.value };
}

/** What the presets need of the spec's model: its output names and the vibration total. */
function presetModel(spec) {
  const { type, seat } = modelOf(spec);
  const cat = catalog();
  return {
    outputs: cat.outputsOf(type, seat).map((o) => o.name),
    vibrationTotal: cat.statisticsOf("history", type, seat).some((s) => s.name === "vibration_total"),
  };
}

/** The limit statistics of each domain, as app/contract/limit_spec.py has them: the history's
 * (LIMIT_HISTORY_STATISTICS), the spectral ones (LIMIT_SPECTRAL_STATISTICS) and the peaks that a
 * limit may also take in the spectral domain with `domain: "spectral"` (LIMIT_SPECTRAL_PEAKS). */
export const HISTORY_LIMIT_STATISTICS = ["max", "min", "abs_max", "rms", "weighted_rms", "vibration_total", "airborne_fraction"];
export const SPECTRAL_LIMIT_STATISTICS = ["rms", "weighted_rms", "vibration_total", "expected_peak", "dlc", "lift_off_rate"];
export const SPECTRAL_PEAKS = ["max", "min", "abs_max"];

/** Where a limit is evaluated (limit_spec.resolved_domain): its `domain`, else the one domain
 * that has its statistic, else the spectral one when the analysis runs the spectral mode. */
export function limitDomain(limit, modes = []) {
  if (limit.domain === "history" || limit.domain === "spectral") return limit.domain;
  if (!HISTORY_LIMIT_STATISTICS.includes(limit.statistic)) return "spectral";
  if (!SPECTRAL_LIMIT_STATISTICS.includes(limit.statistic)) return "history";
  return modes.includes("spectral") ? "spectral" : "history";
}

/**
 * Which of a limit's optional fields apply (pure; the rules of LimitSpec and Spec's guards):
 * `domain` when its statistic is computed in both domains (with the spectral mode in this build:
 * `spectral`), `crossings` for a spectral peak (max/min/abs_max with domain "spectral"),
 * `max_probability` where there is a probability of exceeding: a spectral peak, or a limit
 * evaluated over the history of more than one road realization (`realizations`).
 * `{domain, domains, crossings, maxProbability, resolved}`.
 */
export function limitFields(limit, { modes = [], realizations = 1, spectral = true } = {}) {
  const stat = limit.statistic;
  const domains = [];
  if (HISTORY_LIMIT_STATISTICS.includes(stat)) domains.push("history");
  if (spectral && (SPECTRAL_LIMIT_STATISTICS.includes(stat) || SPECTRAL_PEAKS.includes(stat))) domains.push("spectral");
  const peak = limit.domain === "spectral" && SPECTRAL_PEAKS.includes(stat);
  const resolved = limitDomain(limit, modes);
  return {
    domain: domains.length > 1,
    domains,
    crossings: peak,
    maxProbability: peak || (resolved === "history" && HISTORY_LIMIT_STATISTICS.includes(stat) && limit.domain !== "spectral" && realizations > 1),
    resolved,
  };
}

/** Add a limit to the spec, adding its output to `outputs` when the spec lists them. */
export function addLimit(spec, limit) {
  spec.limits = [...(Array.isArray(spec.limits) ? spec.limits : []), limit];
  if (Array.isArray(spec.outputs) && !spec.outputs.includes(limit.output)) spec.outputs.push(limit.output);
  return spec;
}

const DOMAIN_LABELS = { history: "history (time)", spectral: "spectral (stationary)" };

/**
 * The optional fields of limit `i`: the domain (automatic or one of the domains that compute
 * its statistic), the crossing model of a spectral peak and the target probability. `update()`
 * shows the ones that apply now; a field hidden is taken out of the spec (the API would refuse
 * it) and kept to come back with its value when it applies again.
 */
function limitExtras(form, i, context) {
  const base = `limits.${i}`;
  const kept = {};
  const domain = selectField(form, { path: `${base}.domain`, label: "Domain", options: [{ value: "", label: "automatic" }] });
  const domainSelect = domain.querySelector("select");
  const domainNote = h("span", { class: "hint" });
  domainSelect.after(domainNote);
  const crossings = selectField(form, {
    path: `${base}.crossings`, label: "Crossings",
    options: [
      { value: "", label: "Poisson (default)" },
      { value: "vanmarcke", label: "Vanmarcke" },
    ],
  });
  const crossingsSelect = crossings.querySelector("select");
  const crossingsNote = h("span", { class: "hint" });
  crossingsSelect.after(crossingsNote);
  const target = textField(form, {
    path: `${base}.max_probability`, label: "Max probability", unit: "-",
    hint: "target probability of exceeding (0 to 1): the result adds the largest α above it",
  });
  const targetInput = target.querySelector("input");
  for (const [f, key] of [[domain, "domain"], [crossings, "crossings"], [target, "max_probability"]]) f.dataset.limitField = key;
  /** Show or hide the field `key` of `lim`: hidden, its value leaves the spec (kept). */
  const show = (lim, key, field, visible, control) => {
    field.hidden = !visible;
    if (!visible && lim[key] !== undefined) {
      kept[key] = lim[key];
      delete lim[key];
    } else if (visible && lim[key] === undefined && kept[key] !== undefined) {
      lim[key] = kept[key];
      delete kept[key];
      if (control === targetInput) targetInput.value = asText(lim[key]);
    }
    if (!visible) control.removeAttribute("aria-invalid");
  };
  const update = () => {
    const lim = (form.spec.limits || [])[i];
    if (!lim) return;
    // "" is the select's automatic / default choice: the field left out
    for (const key of ["domain", "crossings"]) if (lim[key] === "") delete lim[key];
    const ctx = context();
    // the domain first: the others depend on it
    show(lim, "domain", domain, limitFields(lim, ctx).domain, domainSelect);
    const on = limitFields(lim, ctx);
    const wanted = [["", `automatic: ${on.resolved}`], ...on.domains.map((d) => [d, DOMAIN_LABELS[d]])];
    if (lim.domain && !on.domains.includes(lim.domain)) wanted.push([lim.domain, String(lim.domain)]);
    const have = [...domainSelect.options].map((o) => [o.value, o.textContent]);
    if (JSON.stringify(have) !== JSON.stringify(wanted)) {
      clear(domainSelect).append(...wanted.map(([value, text]) => h("option", { value }, text)));
    }
    domainSelect.value = lim.domain || "";
    domainNote.textContent = on.resolved === "spectral" && !ctx.modes.includes("spectral")
      ? "the analysis adds the spectral mode for it (an ISO 8608 road, a linear model)"
      : "";
    crossingsNote.textContent = lim.crossings === "vanmarcke"
      ? "corrected for the clumped crossings of a narrow-band response"
      : "Rice's rate of up-crossings, independent";
    show(lim, "crossings", crossings, on.crossings, crossingsSelect);
    crossingsSelect.value = lim.crossings || "";
    show(lim, "max_probability", target, on.maxProbability, targetInput);
  };
  update();
  return { fields: [domain, crossings, target], update };
}

export function limitsSection(form) {
  const rows = h("div", { class: "limits", "data-path": "limits" });
  const errors = form.errorList("limits");
  form.register("limits", { errors, focus: rows });
  const outputs = () => {
    const { type, seat } = modelOf(form.spec);
    return catalog().outputsOf(type, seat).map((o) => ({ value: o.name, label: o.label }));
  };
  let shown = 0;
  // per row: the optional fields (domain, crossings, max_probability) shown only where they apply
  let extras = [];
  const context = () => ({
    modes: getPath(form.spec, "analysis.modes") ?? form.defaultFor("analysis.modes") ?? [],
    realizations: Number(getPath(form.spec, "road.realizations") ?? 1),
    spectral: catalog().statistics.length === 0 || catalog().statisticsOf("spectral").length > 0,
  });
  const refresh = () => extras.forEach((fn) => fn());
  form.refreshers.push(refresh);
  const render = () => {
    for (let i = 0; i < shown; i += 1) form.forget(`limits.${i}`);
    shown = (form.spec.limits || []).length;
    extras = [];
    clear(rows);
    (form.spec.limits || []).forEach((lim, i) => {
      const base = `limits.${i}`;
      const unit = () => statisticUnit(form.spec.limits[i]);
      const lower = textField(form, { path: `${base}.lower`, label: "Lower", unit: unit(), hint: "at least" });
      const upper = textField(form, { path: `${base}.upper`, label: "Upper", unit: unit(), hint: "at most" });
      // the bounds' unit follows the output and the statistic chosen
      const relabel = () => {
        lower.querySelector("label").textContent = `Lower ${unitTag(unit())}`;
        upper.querySelector("label").textContent = `Upper ${unitTag(unit())}`;
      };
      const output = selectField(form, { path: `${base}.output`, label: "Output", options: outputs() });
      const statistic = selectField(form, { path: `${base}.statistic`, label: "Statistic", options: LIMIT_STATISTICS });
      for (const f of [output, statistic]) f.querySelector("select").addEventListener("change", relabel);
      const { fields, update } = limitExtras(form, i, context);
      extras.push(update);
      rows.append(h("div", { class: "grid limit-row", "data-limit": String(i) },
        textField(form, { path: `${base}.name`, label: "Limit", type: "text" }),
        output, statistic, lower, upper, ...fields,
        h("button", {
          type: "button", class: "secondary", "aria-label": `remove limit ${i + 1}`,
          onclick: () => {
            form.spec.limits.splice(i, 1);
            if (!form.spec.limits.length) delete form.spec.limits;
            render();
            form.changed();
          },
        }, "Remove")));
    });
  };
  const add = (limit) => {
    addLimit(form.spec, limit);
    render();
    form.changed();
  };
  const strokeId = uniqueId("stroke");
  const comfortId = uniqueId("comfort");
  const stroke = h("input", { type: "text", id: strokeId, value: "0.08", inputmode: "decimal", autocomplete: "off", class: "inline-value" });
  const accel = prettyUnit(catalog().output("acceleration").unit);
  const comfort = h("select", { id: comfortId },
    COMFORT_CLASSES.map((c) => h("option", { value: String(c.value), selected: c.value === 1.0 }, `${c.label} (< ${c.value} ${accel})`)));
  render();
  return section("Design limits",
    "How possible is it to exceed a limit, in which scenario? Π and N of exceeding each limit, α* bisected to 1e-3.",
    rows, errors,
    h("div", { class: "preset-row" },
      h("button", { type: "button", "data-preset": "lift-off", onclick: () => add(presetLimit("lift-off", null, presetModel(form.spec))) }, "Tire lift-off"),
      h("span", { class: "preset-group" },
        h("label", { for: strokeId }, "Stroke"),
        h("span", { class: "value-unit" }, stroke, h("span", { class: "unit" }, prettyUnit(catalog().output("working_space").unit))),
        h("button", { type: "button", "data-preset": "bump-stop", onclick: () => add(presetLimit("bump-stop", stroke.value, presetModel(form.spec))) }, "Bump stop at ±stroke")),
      h("span", { class: "preset-group" },
        h("label", { for: comfortId }, "Comfort class"),
        comfort,
        h("button", { type: "button", "data-preset": "comfort", onclick: () => add(presetLimit("comfort", comfort.value, presetModel(form.spec))) }, "ISO 2631 comfort")),
      h("button", {
        type: "button", "data-preset": "custom",
        onclick: () => add({ name: `limit ${(form.spec.limits || []).length + 1}`, output: "acceleration", statistic: "max", upper: 5.0 }),
      }, "Add a limit")));
}
