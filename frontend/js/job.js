// One job's page (#/jobs/ID): live progress with the stage text, elapsed time, attempts, cancel;
// the error of a failed job; the results once it succeeded.

import { ApiError, NetworkError, endpoints } from "./api.js";
import { View, append, clear, h, mount } from "./dom.js";
import { dateTime, duration, int, percent } from "./format.js";
import { setDraft } from "./draft.js";
import { renderResults } from "./results.js";

/** The statuses of a job that is not finished. */
export const ACTIVE = new Set(["queued", "running"]);
const FINISHED_CLASS = { succeeded: " done", failed: " failed", cancelled: " cancelled" };

/** The classes of a progress bar of a job in `status` ("progress done", "progress mini failed"). */
export function progressClass(status, mini = false) {
  return `progress${mini ? " mini" : ""}${FINISHED_CLASS[status] || ""}`;
}
const POLL_MS = 600;

export function statusBadge(status) {
  return h("span", { class: `status ${status}`, "data-status": status }, status);
}

export function mountJob(root, id) {
  return mount(new JobView(root, id));
}

class JobView extends View {
  constructor(root, id) {
    super(root);
    this.id = id;
    this.job = null;
    this.fetchedAt = 0;
    this.ticker = null;
    this.resultsCleanup = null;
    this.message = "";
  }

  start() {
    clear(this.root).append(h("p", { class: "loading" }, "Loading the analysis…"));
    this.poll();
    this.ticker = setInterval(() => this.tick(), 500);
  }

  destroy() {
    super.destroy();
    clearInterval(this.ticker);
    if (this.resultsCleanup) this.resultsCleanup();
  }

  /** Read the job now and while it is active (a call replaces the read already scheduled). */
  poll() {
    return this.repeat(() => this.read());
  }

  /** One read of the job; the delay to the next (null: none). */
  async read() {
    try {
      const job = await endpoints.job(this.id);
      if (this.destroyed) return null;
      this.fetchedAt = performance.now();
      this.update(job);
      return ACTIVE.has(job.status) ? POLL_MS : null;
    } catch (err) {
      if (this.destroyed) return null;
      if (err instanceof ApiError && err.status === 404) {
        this.notFound(err);
        return null;
      }
      if (!this.job) {
        clear(this.root).append(h("p", { class: "notice error" }, `Could not load the analysis: ${err.message}. Retrying…`));
      }
      return err instanceof NetworkError || (err instanceof ApiError && err.status === 503) ? 2500 : 2000;
    }
  }

  notFound(err) {
    clear(this.root).append(
      h("p", {}, h("a", { href: "#/jobs" }, "← All jobs")),
      h("div", { class: "notice error", role: "alert" },
        h("h1", {}, "No such analysis"),
        h("p", {}, `${err.message}. It may have been deleted, or it expired.`)));
  }

  // ---------------------------------------------------------------------------- rendering

  skeleton() {
    this.els = {
      title: h("h1", { id: "job-title" }),
      badge: h("span", { id: "job-status" }),
      bar: h("div", { class: "bar", style: { width: "0%" } }),
      pct: h("span", { class: "pct" }),
      stage: h("p", { class: "stage", id: "job-stage" }),
      // status changes are announced; the stage text changes too often to be
      announce: h("p", { class: "visually-hidden", role: "status", id: "job-announce" }),
      facts: h("dl", { class: "facts", id: "job-facts" }),
      actions: h("div", { class: "toolbar", id: "job-actions" }),
      message: h("p", { class: "io-status", role: "status", id: "job-message" }),
      notices: h("div", { id: "job-notices" }),
      results: h("div", { id: "job-results" }),
    };
    this.els.progress = h("div", {
      class: "progress", role: "progressbar", id: "job-progress", "aria-label": "Progress of the analysis",
      "aria-valuemin": "0", "aria-valuemax": "100", "aria-valuenow": "0",
    }, this.els.bar, this.els.pct);
    clear(this.root).append(
      h("p", {}, h("a", { href: "#/jobs" }, "← All jobs")),
      h("section", { class: "card", "aria-labelledby": "job-title" },
        h("div", { class: "page-head" },
          h("div", {}, h("div", { style: { display: "flex", gap: ".6rem", alignItems: "center", flexWrap: "wrap" } }, this.els.title, this.els.badge),
            h("p", { class: "mono", style: { fontSize: ".8rem" } }, `id ${this.id}`)),
          this.els.actions),
        this.els.progress, this.els.stage, this.els.announce, this.els.facts, this.els.message, this.els.notices),
      this.els.results);
  }

  update(job) {
    const first = !this.job;
    const prev = this.job;
    this.job = job;
    if (first) this.skeleton();
    const e = this.els;
    document.title = `${job.name} (${job.status}) — fuzzyride`;
    e.title.textContent = job.name;
    clear(e.badge).append(statusBadge(job.status));
    const frac = Math.min(Math.max(job.progress || 0, 0), 1);
    e.bar.style.width = `${(frac * 100).toFixed(1)}%`;
    e.pct.textContent = percent(frac, frac > 0 && frac < 0.1 ? 1 : 0);
    e.progress.setAttribute("aria-valuenow", String(Math.round(frac * 1000) / 10));
    e.progress.setAttribute("aria-valuetext", `${percent(frac)}: ${job.stage}`);
    e.progress.dataset.progress = String(frac);
    e.progress.className = progressClass(job.status);
    let stage = job.stage || "";
    if (job.cancel_requested && ACTIVE.has(job.status)) stage = `cancelling… (${stage})`;
    e.stage.textContent = stage;
    this.renderFacts();
    if (first || !prev || prev.status !== job.status || prev.cancel_requested !== job.cancel_requested) {
      if (prev && prev.status !== job.status && !ACTIVE.has(job.status)) this.say("");
      if (prev && prev.status !== job.status) window.dispatchEvent(new Event("fuzzyride:jobs-changed"));
      if (prev && prev.status !== job.status) e.announce.textContent = `The analysis ${job.status === "running" ? "is running" : job.status}.`;
      this.renderActions();
      this.renderNotices();
    }
    if (job.status === "succeeded" && !this.resultsCleanup) {
      this.resultsCleanup = renderResults(e.results, job);
    }
  }

  elapsed() {
    const job = this.job;
    if (!job) return null;
    if (job.status === "running" && typeof job.running_s === "number") {
      return job.running_s + (performance.now() - this.fetchedAt) / 1000;
    }
    return job.running_s;
  }

  tick() {
    if (this.job && ACTIVE.has(this.job.status)) this.renderFacts();
  }

  renderFacts() {
    const job = this.job;
    const waited = job.status === "queued"
      ? Math.max(0, (Date.now() - Date.parse(job.created_at)) / 1000)
      : job.queued_s;
    const facts = [
      ["Created", dateTime(job.created_at), "created"],
      [job.status === "queued" ? "Waiting for" : "Queued for", duration(waited), "queued"],
      ["Elapsed", job.started_at ? duration(this.elapsed()) : "not started", "elapsed"],
      ["Attempts", `${job.attempts} of ${job.max_attempts}`, "attempts"],
      ["Evaluations", job.evaluations ? `${int(job.evaluations)} of ≈ ${int(job.estimated_evaluations)}` : `≈ ${int(job.estimated_evaluations)} estimated`, "evaluations"],
      ["Time steps", int(job.time_steps), "time-steps"],
      ["Parts", job.parts ? int(job.parts) : "—", "parts"],
      ["Finished", job.finished_at ? dateTime(job.finished_at) : "—", "finished"],
    ];
    append(clear(this.els.facts), facts.map(([k, v, key]) => h("div", { "data-fact": key }, h("dt", {}, k), h("dd", {}, v))));
  }

  renderActions() {
    const job = this.job;
    const a = clear(this.els.actions);
    if (ACTIVE.has(job.status)) {
      a.append(h("button", {
        type: "button", class: "danger", id: "cancel-job", disabled: job.cancel_requested,
        onclick: () => this.cancel(),
      }, job.cancel_requested ? "Cancelling…" : "Cancel the analysis"));
    }
    a.append(h("button", { type: "button", id: "edit-copy", onclick: () => this.editCopy() }, "Edit a copy"));
    if (!ACTIVE.has(job.status)) {
      a.append(h("button", { type: "button", class: "danger", id: "delete-job", onclick: () => this.remove() }, "Delete"));
    }
  }

  renderNotices() {
    const job = this.job;
    const n = clear(this.els.notices);
    if (job.status === "failed") {
      n.append(h("div", { class: "notice error", role: "alert", id: "job-error" },
        h("strong", {}, "The analysis failed: "), job.error || "no message was recorded."));
    } else if (job.status === "cancelled") {
      n.append(h("p", { class: "notice warn", id: "job-cancelled" }, "The analysis was cancelled; it has no result."));
    } else if (job.status === "queued") {
      n.append(h("p", { class: "hint" }, "Waiting for a free worker. If it waits long, check that a worker runs (fuzzyride worker)."));
    }
    if (job.warnings && job.warnings.length && job.status !== "succeeded") {
      n.append(h("div", { class: "notice warn" }, h("strong", {}, "Warnings"), h("ul", {}, job.warnings.map((w) => h("li", {}, w)))));
    }
  }

  say(text, bad = false) {
    this.els.message.textContent = text;
    this.els.message.className = text ? `io-status notice ${bad ? "error" : "ok"}` : "io-status";
  }

  async cancel() {
    try {
      const job = await endpoints.cancel(this.id);
      this.fetchedAt = performance.now();
      this.update(job);
      if (job.status !== "cancelled") this.say("Cancel requested: the job stops at its next iteration.");
      this.poll();
    } catch (err) {
      this.say(`Could not cancel: ${err.message}`, true);
      this.poll();
    }
  }

  async editCopy() {
    try {
      const spec = await endpoints.jobSpec(this.id);
      setDraft(spec, `a copy of “${this.job.name}”`);
      location.hash = "#/new";
    } catch (err) {
      this.say(`Could not load the spec: ${err.message}`, true);
    }
  }

  async remove() {
    // eslint-disable-next-line no-alert
    if (!window.confirm(`Delete the analysis “${this.job.name}” and its results?`)) return;
    try {
      await endpoints.remove(this.id);
      location.hash = "#/jobs";
    } catch (err) {
      this.say(`Could not delete: ${err.message}`, true);
    }
  }
}
