// The results of a succeeded job: the verdict first (Π, N and α* per design limit, the worst
// case per output: limits.js), the summary and downloads, the best design, the Plotly figures of
// app/rendering/figures (GET /figures, then /figures/{name} for each figure of the tab shown), and
// the table of bounds per output and α with argmin/argmax and the flags (proven misses, clamped
// cuts, bounds the evaluation budget truncated).

import { endpoints, jobLinks } from "./api.js";
import { clear, h, uniqueId } from "./dom.js";
import { catalog } from "./catalog.js";
import { capitalize, duration, int, num, prettyUnit, safeName } from "./format.js";
import { statisticUnit, truncatedBounds, verdictCard, withUnit } from "./limits.js";
import { drawFigure, loadPlotly, purge, refit } from "./plotly.js";
import { resultModel } from "./ride.js";
import { modelCard } from "./model-card.js";
import { rideCard } from "./ride-card.js";

const CHECK_NAMES = { monte_carlo: "Monte Carlo", vertex: "vertex", envelope: "envelope" };

/** Render the results of job `job` into `root`; returns a cleanup function. */
export function renderResults(root, job) {
  const state = { destroyed: false, plots: [] };
  clear(root).append(h("p", { class: "loading" }, "Loading the result…"));
  load(root, job, state);
  return () => {
    state.destroyed = true;
    state.plots.forEach(purge);
  };
}

async function load(root, job, state) {
  let result;
  let names;
  try {
    [result, names] = await Promise.all([endpoints.result(job.id), endpoints.figures(job.id)]);
  } catch (err) {
    if (!state.destroyed) clear(root).append(h("p", { class: "notice error" }, `Could not load the result: ${err.message}`));
    return;
  }
  if (state.destroyed) return;
  loadPlotly().catch(() => {}); // start fetching plotly.js while the tables render
  clear(root).append(
    ...[verdictCard(result), rideCard(result), summaryCard(job, result), modelCard(result), designCard(result)].filter(Boolean),
    figuresCard(job, names, state, Object.keys(result.outputs || {}), resultModel(result).type),
    boundsCard(result),
    ...spectralCard(result),
  );
}

// ------------------------------------------------------------------------------ summary

function summaryCard(job, result) {
  const links = jobLinks(job.id);
  const base = safeName(job.name);
  const facts = [
    ["Method", result.method],
    ["Analyses", (result.modes || []).join(", ") || "—"],
    ["Statistics", (result.statistics || []).join(", ") || "—"],
    ["Model evaluations", int(result.evaluations)],
    ["Compute time", duration(result.elapsed_s)],
    // a ride model's wheels each have theirs (the ride card lists them)
    ...(Object.keys(result.static_loads || {}).length > 1 ? [] : [["Static wheel load", `${num(result.static_wheel_load)} N`]]),
    ["Monte Carlo samples", `${int(result.monte_carlo_samples)} per α`],
    ["Proven misses", int(result.proven_misses)],
    ["Clamped cuts", int(result.clamp_count)],
  ];
  const truncated = truncatedBounds(result);
  const truncatedLimits = (result.limits || []).filter((lim) => lim.truncated).map((lim) => lim.name);
  if (truncated.length || truncatedLimits.length) facts.push(["Truncated by the budget", int(truncated.length + truncatedLimits.length)]);
  return h("section", { class: "card", "aria-labelledby": "res-summary" },
    h("h2", { id: "res-summary" }, "Result"),
    h("dl", { class: "facts" }, facts.map(([k, v]) => h("div", {}, h("dt", {}, k), h("dd", {}, v)))),
    truncated.length || truncatedLimits.length
      ? h("div", { class: "notice warn", role: "note", id: "truncated-note" },
        h("strong", {}, "Truncated by the evaluation budget: "),
        "the job hit its evaluation budget (max_evaluations) before these searches ended; they are the best found by then, and the true intervals may be wider: ",
        [...truncated, ...truncatedLimits.map((n) => `limit “${n}” (α* bisection)`)].join("; "), ".")
      : null,
    result.warnings && result.warnings.length
      ? h("div", { class: "notice warn", role: "note" }, h("strong", {}, "Warnings"), h("ul", {}, result.warnings.map((w) => h("li", {}, w))))
      : null,
    h("h3", { style: { marginTop: "1rem" } }, "Downloads"),
    h("div", { class: "downloads", id: "downloads" },
      h("a", { class: "button", href: links.result, download: `${base}-result.json` }, "result.json"),
      h("a", { class: "button", href: links.csv, download: `${base}.csv` }, "CSV (all)"),
      h("a", { class: "button", href: links.csvBounds, download: `${base}-bounds.csv` }, "CSV bounds"),
      h("a", { class: "button", href: links.csvEnvelopes, download: `${base}-envelopes.csv` }, "CSV envelopes"),
      h("a", { class: "button", href: links.report, download: `${base}-report.html` }, "HTML report"),
      h("a", { class: "button", href: links.report, target: "_blank", rel: "noopener" }, "Open the report ↗"),
      h("a", { class: "button", href: links.spec, download: `${base}-spec.json` }, "spec.json")));
}

// ------------------------------------------------------------------------------ robust design

/** The best design of a design result (its variables, objectives, constraints, with units), or null. */
function designCard(result) {
  const d = result.design;
  if (!d) return null;
  const cat = catalog();
  const facts = [
    ...Object.entries(d.best).map(([k, v]) => [cat.inputLabel(k), withUnit(v, cat.parameter(k).unit, 5)]),
    ...(d.objective_specs || []).map((o, i) => [
      `${o.sense === "max" ? "max" : "min"} ${o.side} α=${o.alpha} ${o.statistic} of ${cat.outputLabel(o.output, resultModel(result).type)}`,
      withUnit(d.objectives[i], statisticUnit(o, cat), 5)]),
    ...Object.entries(d.constraints || {}).map(([k, v]) => [`Π(${k} exceeded) [–]`, num(v)]),
    ["Feasible", d.feasible ? "yes" : "no: no evaluated design meets every constraint"],
    ["Designs evaluated", `${int(d.designs)} by ${d.method}`],
  ];
  return h("section", { class: "card", "aria-labelledby": "res-design", "data-design": "best" },
    h("h2", { id: "res-design" }, "Best design"),
    d.stopped_at_budget
      ? h("p", { class: "notice warn", id: "design-budget" },
        `The search stopped at the job's evaluation budget (max_evaluations) after ${int(d.designs)} designs: the best design is the best of those evaluated; a larger budget may find a better one.`)
      : null,
    h("p", {}, "The figures and tables below are the full fuzzy analysis of this design."),
    h("dl", { class: "facts" }, facts.map(([k, v]) => h("div", {}, h("dt", {}, k), h("dd", {}, v)))));
}

// ------------------------------------------------------------------------------ bounds table

function boundsCard(result) {
  const card = h("section", { class: "card", "aria-labelledby": "res-bounds" },
    h("h2", { id: "res-bounds" }, "Bounds per output and α"),
    h("p", { class: "legend-note" },
      "Each row is the interval of the output over one α-box of the uncertain inputs, with the input values that attain its ",
      h("span", { style: { color: "var(--lower)", fontWeight: 600 } }, "lower"), " and ",
      h("span", { style: { color: "var(--upper)", fontWeight: 600 } }, "upper"),
      " bound. A proven miss is a side where a cross-check beat the search (its value was taken); a clamped side was changed to keep the cuts nested across α."));
  const cat = catalog();
  const model = resultModel(result).type;
  const history = (stat) => cat.statistic(stat).label;
  for (const [name, out] of Object.entries(result.outputs || {})) {
    const meta = cat.output(name, model);
    const unit = prettyUnit(meta.unit || out.unit);
    const tables = [];
    if (out.history && out.history.length) tables.push(boundTable(name, unit, "history", history("extremes"), out.history));
    if (out.rms && out.rms.length) tables.push(boundTable(name, unit, "rms", history("rms"), out.rms));
    if (out.weighted_rms && out.weighted_rms.length) {
      tables.push(boundTable(name, unit, "weighted_rms", history("weighted_rms"), out.weighted_rms));
    }
    if (out.vibration_total && out.vibration_total.length) {
      tables.push(boundTable(name, unit, "vibration_total", history("vibration_total"), out.vibration_total));
    }
    if (out.airborne_fraction && out.airborne_fraction.length) {
      // a share of the duration: dimensionless whatever the output's unit
      tables.push(boundTable(name, "–", "airborne_fraction", history("airborne_fraction"), out.airborne_fraction));
    }
    if (out.envelope && out.envelope.length) tables.push(envelopeTable(name, unit, out.envelope));
    if (!tables.length) continue;
    card.append(h("div", { class: "output-bounds", "data-output": name },
      h("h3", { style: { marginTop: "1rem" } }, `${capitalize(meta.label)} [${unit}]`), tables));
  }
  return card;
}

/** The frequency-domain bounds: per output, one table per spectral statistic (none: no card). */
function spectralCard(result) {
  const outputs = Object.entries(result.outputs || {}).filter(([, out]) => out.spectral && out.spectral.length);
  if (!outputs.length) return [];
  const cat = catalog();
  const model = resultModel(result).type;
  const card = h("section", { class: "card", "aria-labelledby": "res-spectral", id: "spectral-bounds" },
    h("h2", { id: "res-spectral" }, "Frequency-domain bounds (stationary response)"),
    h("p", { class: "legend-note" },
      "Exact statistics of the stationary response to the ISO 8608 road (no seed), bounded over each α-box by the same search and cross-checks as the history."));
  for (const [name, out] of outputs) {
    const meta = cat.output(name, model);
    const byStat = new Map();
    for (const b of out.spectral) {
      if (!byStat.has(b.statistic)) byStat.set(b.statistic, []);
      byStat.get(b.statistic).push(b);
    }
    const tables = [...byStat.entries()].map(([stat, rows]) => boundTable(
      name, prettyUnit(rows[0].unit || meta.unit || out.unit), `spectral-${stat}`, cat.statistic(stat, "spectral").label, rows));
    card.append(h("div", { class: "output-bounds", "data-output": name },
      h("h3", { style: { marginTop: "1rem" } }, capitalize(meta.label)), tables));
  }
  return [card];
}

function boundTable(output, unit, kind, what, bounds) {
  const rows = [...bounds].sort((a, b) => a.alpha - b.alpha);
  return h("div", { class: "table-wrap" },
    h("table", { class: "data bounds", "data-output": output, "data-kind": kind },
      h("caption", {}, `${capitalize(what)} [${unit}]`),
      h("thead", {}, h("tr", {},
        h("th", { scope: "col", class: "num" }, "α [–]"),
        h("th", { scope: "col", class: "num" }, `lower [${unit}]`),
        h("th", { scope: "col", class: "num" }, `upper [${unit}]`),
        h("th", { scope: "col" }, "argmin (inputs at the lower bound)"),
        h("th", { scope: "col" }, "argmax (inputs at the upper bound)"),
        h("th", { scope: "col" }, `cross-checks [${unit}]`),
        h("th", { scope: "col" }, "flags"),
        h("th", { scope: "col", class: "num" }, "evaluations"))),
      h("tbody", {}, rows.map((b) => h("tr", { "data-alpha": String(b.alpha), class: b.truncated ? "truncated" : undefined },
        h("td", { class: "num" }, String(b.alpha)),
        h("td", { class: "num lower", title: String(b.lower) }, num(b.lower, 5)),
        h("td", { class: "num upper", title: String(b.upper) }, num(b.upper, 5)),
        h("td", { class: "args" }, argList(b.argmin)),
        h("td", { class: "args" }, argList(b.argmax)),
        h("td", { class: "args" }, checkList(b.cross_checks)),
        h("td", { class: "flags" }, flagList(b)),
        h("td", { class: "num" }, int(b.evaluations)))))));
}

function argList(point) {
  const entries = Object.entries(point || {});
  if (!entries.length) return "—";
  const cat = catalog();
  return entries.map(([path, value], i) => {
    const meta = cat.parameter(path);
    return [i ? h("br") : null, `${meta.symbol} = ${num(value, 5)} ${prettyUnit(meta.unit)}`];
  });
}

function checkList(checks) {
  const entries = Object.entries(checks || {});
  if (!entries.length) return "—";
  return entries.map(([name, hull], i) => [
    i ? h("br") : null,
    `${CHECK_NAMES[name] || name} [${num(hull.lower)}, ${num(hull.upper)}]`,
  ]);
}

function flagList(bound) {
  const flags = [];
  for (const side of ["lower", "upper"]) {
    const miss = bound.proven_miss && bound.proven_miss[side];
    if (miss) {
      flags.push(h("span", { class: "flag miss", title: `the ${CHECK_NAMES[miss] || miss} cross-check beat the search on the ${side} bound; its value was taken` },
        `${side}: proven miss (${CHECK_NAMES[miss] || miss})`));
    }
    if (bound.clamped && bound.clamped[side]) {
      flags.push(h("span", { class: "flag clamp", title: `the ${side} bound was clamped to keep the α-cuts nested` }, `${side}: clamped`));
    }
  }
  if (bound.truncated) {
    flags.push(h("span", { class: "flag trunc", title: "the job's evaluation budget (max_evaluations) ran out before this search ended: the best found by then, possibly narrower than the true interval" },
      "truncated by the budget"));
  }
  return flags.length ? flags : h("span", { class: "flag none" }, "none");
}

/** The envelope levels' table. result.json packs lower(t)/upper(t) (base64 zlib arrays); the
 * table needs only their extremes, the plain `lower_min`/`upper_max` of each level (an older
 * result with plain lists: their min/max). */
function envelopeTable(output, unit, levels) {
  const rows = [...levels].sort((a, b) => a.alpha - b.alpha);
  const min = (xs) => xs.reduce((m, x) => (typeof x === "number" && x < m ? x : m), Infinity);
  const max = (xs) => xs.reduce((m, x) => (typeof x === "number" && x > m ? x : m), -Infinity);
  return h("div", { class: "table-wrap" },
    h("table", { class: "data envelope", "data-output": output },
      h("caption", {}, `Envelope over time [${unit}]`),
      h("thead", {}, h("tr", {},
        h("th", { scope: "col", class: "num" }, "α [–]"),
        h("th", { scope: "col", class: "num" }, `min of lower(t) [${unit}]`),
        h("th", { scope: "col", class: "num" }, `max of upper(t) [${unit}]`),
        h("th", { scope: "col", class: "num" }, "pool [points]"),
        h("th", { scope: "col", class: "num" }, "change on doubling [–]"))),
      h("tbody", {}, rows.map((e) => h("tr", {},
        h("td", { class: "num" }, String(e.alpha)),
        h("td", { class: "num lower" }, num(typeof e.lower_min === "number" ? e.lower_min : min(Array.isArray(e.lower) ? e.lower : []), 5)),
        h("td", { class: "num upper" }, num(typeof e.upper_max === "number" ? e.upper_max : max(Array.isArray(e.upper) ? e.upper : []), 5)),
        h("td", { class: "num" }, int(e.pool_size)),
        h("td", { class: "num", title: "largest change of the envelope when the Sobol pool is doubled, relative to its range" }, num(e.doubling_change, 3)))))));
}

// ------------------------------------------------------------------------------ figures

/** Figure names grouped into tabs: the outputs first (the answer), then inputs/road, search. */
function groupFigures(names, outputs, model) {
  const groups = [];
  const taken = new Set();
  const design = names.filter((n) => n === "design" || n === "design-pareto");
  design.forEach((n) => taken.add(n));
  if (design.length) groups.push({ key: "design", label: "Robust design", names: design });
  for (const out of outputs) {
    const mine = names.filter((n) => n.endsWith(`-${out}`));
    mine.forEach((n) => taken.add(n));
    if (mine.length) groups.push({ key: out, label: capitalize(catalog().outputLabel(out, model)), names: mine });
  }
  const pick = (key, label, wanted) => {
    const mine = names.filter((n) => wanted.includes(n) && !taken.has(n));
    mine.forEach((n) => taken.add(n));
    if (mine.length) groups.push({ key, label, names: mine });
  };
  pick("inputs", "Inputs and road", ["inputs", "road"]);
  pick("elements", "Nonlinear elements", ["elements"]);
  pick("convergence", "Search convergence", ["convergence"]);
  const rest = names.filter((n) => !taken.has(n));
  if (rest.length) groups.push({ key: "other", label: "Other", names: rest });
  return groups;
}

function figuresCard(job, names, state, outputs, model) {
  const groups = groupFigures(names, outputs, model);
  const card = h("section", { class: "card", "aria-labelledby": "res-figures", id: "figures" },
    h("h2", { id: "res-figures" }, "Figures"),
    h("p", { class: "legend-note" },
      "Lower bound blue, upper bound purple, α-levels grey (light α = 0 to dark α = 1), cross-checks: Monte Carlo red, vertex cyan. Hover for values; the camera icon saves a PNG."));
  if (!groups.length) {
    card.append(h("p", {}, "This result has no figures."));
    return card;
  }
  const tablist = h("div", { class: "tabs", role: "tablist", "aria-label": "Figure groups" });
  const panels = h("div", {});
  const tabs = groups.map((g, i) => {
    const tabId = uniqueId("tab");
    const panelId = uniqueId("panel");
    const tab = h("button", {
      type: "button", role: "tab", id: tabId, "aria-controls": panelId,
      "aria-selected": i === 0 ? "true" : "false", tabindex: i === 0 ? "0" : "-1", "data-group": g.key,
      onclick: () => select(i),
      onkeydown: (e) => {
        const step = { ArrowRight: 1, ArrowLeft: -1 }[e.key];
        if (step) {
          e.preventDefault();
          const j = (i + step + groups.length) % groups.length;
          select(j);
          tabs[j].tab.focus();
        } else if (e.key === "Home" || e.key === "End") {
          e.preventDefault();
          const j = e.key === "Home" ? 0 : groups.length - 1;
          select(j);
          tabs[j].tab.focus();
        }
      },
    }, g.label);
    const panel = h("div", { role: "tabpanel", id: panelId, "aria-labelledby": tabId, class: "fig-group", hidden: i !== 0, tabindex: "0" });
    tablist.append(tab);
    panels.append(panel);
    return { tab, panel, group: g, filled: false };
  });
  const fill = async (t) => {
    if (t.filled) return;
    t.filled = true;
    const grid = h("div", { class: "figs" });
    const boxes = t.group.names.map((name) => figureBox(job, name, state));
    boxes.forEach((b) => grid.append(b.box));
    t.panel.append(grid);
    // fetched together, drawn one after the other (the page stays responsive while they draw)
    const fetched = t.group.names.map((name) => endpoints.figure(job.id, name).then(
      (figure) => ({ figure }), (error) => ({ error })));
    for (const [i, b] of boxes.entries()) {
      if (state.destroyed) return;
      await b.draw(fetched[i]);
    }
  };
  const select = (i) => {
    tabs.forEach((t, j) => {
      t.tab.setAttribute("aria-selected", String(i === j));
      t.tab.tabIndex = i === j ? 0 : -1;
      t.panel.hidden = i !== j;
    });
    fill(tabs[i]);
    // Plotly sizes a plot when drawn: a plot drawn hidden is resized when shown.
    tabs[i].panel.querySelectorAll(".js-plotly-plot").forEach(refit);
  };
  fill(tabs[0]);
  card.append(tablist, panels);
  return card;
}

function figureBox(job, name, state) {
  const status = h("p", { class: "fig-status" }, `Loading the figure “${name}”…`);
  const plot = h("div", { class: "fig-plot" });
  const box = h("figure", { class: "fig", "data-figure": name, "aria-label": name }, status, plot);
  const draw = async (fetched) => {
    try {
      const { figure, error } = await fetched;
      if (error) throw error;
      if (state.destroyed) return;
      const title = figure.layout && figure.layout.title && figure.layout.title.text;
      if (title) box.setAttribute("aria-label", String(title).replace(/<br>/g, " ").replace(/<[^>]+>/g, ""));
      await drawFigure(plot, figure, `${safeName(job.name)}-${name}`);
      state.plots.push(plot);
      status.remove();
    } catch (err) {
      status.textContent = `Could not draw “${name}”: ${err.message}`;
      status.classList.add("error");
    }
  };
  return { box, draw };
}
