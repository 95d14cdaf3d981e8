// Parts of the session page shared by its live and review views: heading, summary, export, events, legend.

import type { PageContext } from "../app";
import { ApiError, describeError } from "../api";
import { h, setChildren } from "../dom";
import { summaryRows } from "../summary";
import { modeByKey, type ModeInfo } from "../modes";
import { viewLegend } from "../view3d";
import { type ControllerInfo, type Session, type SessionEvent } from "../types";
import { table } from "../ui";
import { formatSessionTime } from "../units";

const MAX_EVENTS_SHOWN = 200;

export function sessionHeading(s: Session, ctl: ControllerInfo | null, statusEl: HTMLElement): HTMLElement {
  return h(
    "div",
    { class: "session-head" },
    h("p", { class: "crumbs" }, h("a", { href: "/sessions" }, "Sessions"), " / ", `#${s.id}`),
    h(
      "div",
      { class: "page-head" },
      h("h1", null, `Session #${s.id} `, statusEl),
    ),
    h(
      "p",
      { class: "session-sub" },
      "Patient ",
      h("a", { href: `/patients/${s.patient_id}` }, s.patient_code || `#${s.patient_id}`),
      " · device ",
      h("strong", null, s.device_id),
      " · controller ",
      h("strong", null, ctl?.title ? `${ctl.title} (${s.controller})` : s.controller),
      " · ",
      h("span", { testid: "session-supervision" }, supervisionText(s.supervision)),
    ),
    s.task ? h("p", { class: "session-task", testid: "session-task" }, "Task: ", s.task) : null,
  );
}

/** The session's summary, filled in when the backend has it (computed at the end of the session). */
export function summaryCard(ctx: PageContext, session: Session, ctl: ControllerInfo | null): HTMLElement {
  const body = h("div", { testid: "session-summary" }, h("p", { class: "loading" }, "Loading the summary…"));
  const load = async () => {
    // computed by the backend once the recording is complete: a just-stopped session has it within seconds
    for (let attempt = 0; attempt < 20 && !ctx.signal.aborted; attempt++) {
      try {
        const summary = await ctx.app.api.getSessionSummary(session.id, ctx.signal);
        setChildren(body, table("session-summary-table", "Session summary", ["Measure", "Value"], summaryRows(summary, ctl)));
        return;
      } catch (e) {
        if (ctx.signal.aborted) return;
        if (!(e instanceof ApiError && e.status === 409)) {
          setChildren(body, h("p", { class: "msg msg-error", role: "alert" }, `Could not load the summary. ${describeError(e)}`));
          return;
        }
        setChildren(body, h("p", { class: "muted" }, "The summary is being computed…"));
        await new Promise((r) => setTimeout(r, 1000));
      }
    }
  };
  void load();
  return h("section", { class: "card", "aria-labelledby": "summary-title" }, h("h2", { id: "summary-title" }, "Summary"), body);
}

/** Download the recording (the API needs the bearer token, so a plain link would not do). */
export function exportButton(ctx: PageContext, id: number, filename: string): HTMLElement {
  const btn = h("button", { type: "button", class: "btn", testid: "session-export" }, "Export CSV");
  btn.addEventListener("click", async () => {
    btn.disabled = true;
    btn.textContent = "Exporting…";
    try {
      const text = await ctx.app.api.exportSessionCsv(id, ctx.signal);
      const url = URL.createObjectURL(new Blob([text], { type: "text/csv" }));
      const a = h("a", { href: url, download: filename });
      document.body.append(a);
      a.click();
      a.remove();
      setTimeout(() => URL.revokeObjectURL(url), 10_000);
      btn.textContent = "Export CSV";
    } catch (e) {
      btn.textContent = `Export failed: ${describeError(e)} Try again.`;
    } finally {
      btn.disabled = false;
    }
  });
  return btn;
}

/** Who watched the patient, as the clinician reads it. */
export function supervisionText(supervision: string | undefined): string {
  return supervision === "local" ? "therapist at the device" : "supervised from the dashboard";
}

export function eventTime(t: number | null, origin: number): string {
  if (typeof t !== "number" || !Number.isFinite(t)) return "—";
  return formatSessionTime(t - (Number.isFinite(origin) ? origin : 0));
}

export function eventRow(e: SessionEvent, origin: number): HTMLElement {
  const severe = e.kind === "safety_stop" || e.kind === "faulted" || e.kind === "watchdog";
  let detail = e.message || "";
  if (e.kind === "mode_changed" && e.data) {
    const to = e.data["to"] ?? e.data["mode"] ?? e.data["new"];
    if (to !== undefined && !detail) detail = `→ ${modeByKey(to).label}`;
  }
  return h(
    "li",
    { class: `event event-${e.kind}${severe ? " event-severe" : ""}`, "data-seq": String(e.seq) },
    h("span", { class: "event-t", "data-t": typeof e.t === "number" ? String(e.t) : "" }, eventTime(e.t, origin)),
    h("span", { class: `event-kind kind-${e.kind}` }, e.kind.replace(/_/g, " ")),
    h("span", { class: "event-msg" }, detail),
  );
}

export class EventList {
  readonly el: HTMLOListElement;
  private seen = new Set<number>();
  private count = 0;
  private origin = NaN;

  /** Show event times relative to the session's first sample. */
  setOrigin(t0: number): void {
    if (!Number.isFinite(t0) || t0 === this.origin) return;
    this.origin = t0;
    this.el.querySelectorAll<HTMLElement>(".event-t").forEach((span) => {
      const raw = span.dataset.t;
      span.textContent = eventTime(raw ? Number(raw) : null, t0);
    });
  }

  constructor(private readonly newestFirst: boolean) {
    this.el = h("ol", { class: "events", testid: "events-list", "aria-live": newestFirst ? "polite" : null });
  }

  add(e: SessionEvent): void {
    if (e.seq >= 0) {
      if (this.seen.has(e.seq)) return;
      this.seen.add(e.seq);
    }
    const row = eventRow(e, this.origin);
    if (this.newestFirst) this.el.prepend(row);
    else this.el.append(row);
    this.count++;
    while (this.el.children.length > MAX_EVENTS_SHOWN) {
      (this.newestFirst ? this.el.lastElementChild : this.el.firstElementChild)?.remove();
    }
  }

  get size(): number {
    return this.count;
  }
}

/** What the 3D view's colours and shapes mean for this controller. */
export function legend(controller: string): HTMLElement {
  return h("ul", { class: "hint view-legend", testid: "view-legend" }, viewLegend(controller).map((line) => h("li", null, line)));
}

export function setModeDisplay(el: HTMLElement, m: ModeInfo): void {
  if (el.dataset.mode === m.key) return;
  el.dataset.mode = m.key;
  el.style.setProperty("--mode-color", m.color);
  el.style.setProperty("--mode-text", m.text);
  el.textContent = m.label;
}
