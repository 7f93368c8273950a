// The jobs list (#/jobs): status, name, creation time, progress; past results reopen.

import { ApiError, endpoints } from "./api.js";
import { View, clear, h, mount } from "./dom.js";
import { ago, dateTime, duration, int, percent } from "./format.js";
import { ACTIVE, progressClass, statusBadge } from "./job.js";

const PAGE = 20;

/** Listeners of the number of active jobs (the nav badge). */
export const activeJobs = new EventTarget();

export function mountJobs(root) {
  return mount(new JobsView(root));
}

class JobsView extends View {
  constructor(root) {
    super(root);
    this.limit = PAGE;
  }

  start() {
    this.tbody = h("tbody", { id: "jobs-body" });
    this.more = h("div", { class: "toolbar", style: { marginTop: ".7rem" } });
    this.status = h("p", { class: "hint", id: "jobs-status", role: "status" }, "Loading…");
    this.table = h("div", { class: "table-wrap" },
      h("table", { class: "data jobs", id: "jobs-table" },
        h("caption", { class: "visually-hidden" }, "Analyses, newest first"),
        h("thead", {}, h("tr", {},
          h("th", { scope: "col" }, "Name"),
          h("th", { scope: "col" }, "Status"),
          h("th", { scope: "col" }, "Progress"),
          h("th", { scope: "col" }, "Created"),
          h("th", { scope: "col", class: "num" }, "Run time"),
          h("th", { scope: "col", class: "num" }, "Evaluations"),
          h("th", { scope: "col" }, h("span", { class: "visually-hidden" }, "Actions")))),
        this.tbody));
    clear(this.root).append(
      h("div", { class: "page-head" },
        h("div", {}, h("h1", {}, "Jobs"), h("p", {}, "Every analysis submitted to this service, newest first.")),
        h("div", { class: "toolbar" },
          h("button", { type: "button", onclick: () => this.refresh() }, "Refresh"),
          h("a", { class: "button primary", href: "#/new" }, "New analysis"))),
      h("section", { class: "card", "aria-label": "Analyses" }, this.status, this.table, this.more));
    this.refresh();
  }

  /** Read the page now and again later, sooner while a job is active (a call replaces the read
   *  already scheduled). */
  refresh() {
    return this.repeat(() => this.read());
  }

  /** One read of the page; the delay to the next. */
  async read() {
    try {
      const page = await endpoints.jobs(0, this.limit);
      if (this.destroyed) return null;
      this.render(page);
      const active = page.items.filter((j) => ACTIVE.has(j.status)).length;
      activeJobs.dispatchEvent(new CustomEvent("count", { detail: active }));
      return active ? 1500 : 10_000;
    } catch (err) {
      if (this.destroyed) return null;
      this.status.textContent = `Could not load the jobs: ${err.message}`;
      this.status.className = "notice error";
      return err instanceof ApiError && err.status !== 503 ? 10_000 : 3000;
    }
  }

  render(page) {
    const now = Date.now();
    this.status.className = "hint";
    this.status.textContent = page.total
      ? `${int(page.total)} analys${page.total === 1 ? "is" : "es"}${page.total > page.items.length ? `, showing the newest ${page.items.length}` : ""}.`
      : "";
    clear(this.tbody);
    if (!page.items.length) {
      this.tbody.append(h("tr", {}, h("td", { colspan: "7" },
        "No analyses yet. ", h("a", { href: "#/new" }, "Start one"), " — the paper's case is one click away.")));
    }
    for (const job of page.items) {
      const frac = Math.min(Math.max(job.progress || 0, 0), 1);
      this.tbody.append(h("tr", { "data-job": job.id, "data-status": job.status },
        h("td", { "data-label": "Name", class: "job-name" }, h("a", { href: `#/jobs/${job.id}`, class: "job-link" }, job.name)),
        h("td", { "data-label": "Status" }, statusBadge(job.status), job.error ? h("div", { class: "hint", title: job.error }, truncate(job.error, 60)) : null),
        h("td", { "data-label": "Progress" }, h("div", {
          class: progressClass(job.status, true),
          role: "progressbar", "aria-label": `progress of ${job.name}`,
          "aria-valuemin": "0", "aria-valuemax": "100", "aria-valuenow": String(Math.round(frac * 100)),
        }, h("div", { class: "bar", style: { width: `${frac * 100}%` } })),
        h("span", { class: "hint", title: job.stage }, `${percent(frac)} · ${truncate(job.stage, 40)}`)),
        h("td", { "data-label": "Created", title: dateTime(job.created_at) }, h("time", { datetime: job.created_at }, ago(job.created_at, now))),
        h("td", { class: "num", "data-label": "Run time" }, job.running_s !== null && job.running_s !== undefined ? duration(job.running_s) : "—"),
        h("td", { class: "num", "data-label": "Evaluations" }, int(job.evaluations || job.estimated_evaluations)),
        h("td", { class: "job-actions" }, h("a", { class: "button small", href: `#/jobs/${job.id}`, "aria-label": `Open ${job.name}` },
          job.status === "succeeded" ? "Results" : "Open"),
        ACTIVE.has(job.status) && !job.cancel_requested
          ? [" ", h("button", {
            type: "button", class: "small danger", "aria-label": `Cancel ${job.name}`,
            onclick: async (ev) => {
              ev.target.disabled = true;
              try {
                await endpoints.cancel(job.id);
              } catch (err) {
                this.status.textContent = `Could not cancel ${job.name}: ${err.message}`;
              }
              this.refresh();
            },
          }, "Cancel")]
          : null)));
    }
    clear(this.more);
    if (page.next_offset !== null && page.next_offset !== undefined && this.limit < 100) {
      this.more.append(h("button", {
        type: "button",
        onclick: () => {
          this.limit = Math.min(100, this.limit + PAGE);
          this.refresh();
        },
      }, "Show more"));
    }
  }
}

function truncate(text, n) {
  const t = String(text || "");
  return t.length > n ? `${t.slice(0, n - 1)}…` : t;
}
