// The patient page's progress card: uPlot charts of the patient's ended sessions over time
// (GET /patients/{id}/progress, shaped by ../progress.ts). Clicking a point opens its session.

import uPlot from "uplot";
import type { PageContext } from "../app";
import { describeError } from "../api";
import { h, setChildren } from "../dom";
import { pointLabel, PROGRESS_HEADERS, progressRows, progressView, valueText, type ProgressChart, type ProgressView } from "../progress";
import type { Patient } from "../types";
import { table } from "../ui";

/** Sessions asked for: the newest this many ended sessions are drawn. */
export const PROGRESS_LIMIT = 200;
const CHART_HEIGHT = 170;

class ProgressCharts {
  readonly el: HTMLElement;
  private plots: uPlot[] = [];
  private readonly figures: HTMLElement[];
  private ro: ResizeObserver | null = null;

  constructor(
    private readonly view: ProgressView,
    private readonly open: (sessionId: number) => void,
  ) {
    this.figures = view.charts.map((c) =>
      h(
        "figure",
        { class: "chart progress-chart", testid: c.testid, "data-sessions": c.sessionIds.join(","), "aria-label": `${c.title}${c.unit ? ` (${c.unit})` : ""}, one point per session` },
        h("figcaption", null, c.title, c.unit ? h("span", { class: "muted" }, ` (${c.unit})`) : null),
      ),
    );
    this.el = h("div", { class: "progress-charts" }, this.figures);
  }

  /** The width of a chart: its figure's (the charts sit in a grid of one or two columns). */
  private width(figure: HTMLElement): number {
    const w = figure.clientWidth || this.el.clientWidth || 600;
    return Math.max(260, Math.floor(w) - 2);
  }

  mount(): void {
    const { view } = this;
    const sync = uPlot.sync(`progress-${Math.random().toString(36).slice(2)}`);
    this.plots = view.charts.map((c, i) => this.plot(c, this.width(this.figures[i]), sync.key, this.figures[i]));
    if (typeof ResizeObserver !== "undefined") {
      this.ro = new ResizeObserver(() => {
        this.plots.forEach((p, i) => {
          const w = this.width(this.figures[i]);
          if (w !== p.width) p.setSize({ width: w, height: CHART_HEIGHT });
        });
      });
      this.ro.observe(this.el);
    }
  }

  private plot(c: ProgressChart, width: number, syncKey: string, target: HTMLElement): uPlot {
    const { view } = this;
    const opts: uPlot.Options = {
      width,
      height: CHART_HEIGHT,
      scales: {
        x: { time: true, range: () => view.xRange },
        y: { range: () => c.range },
      },
      axes: [
        { stroke: "#4b5563", grid: { stroke: "#e5e7eb" }, ticks: { stroke: "#d1d5db" } },
        { label: c.unit === "°" ? "degrees" : c.unit, stroke: "#4b5563", size: 56, labelSize: 18, grid: { stroke: "#eef0f3" }, ticks: { stroke: "#d1d5db" } },
      ],
      series: [
        { label: "Session", value: (_u, _v, _si, idx) => (idx === null || idx === undefined || !view.sessions[idx] ? "—" : pointLabel(view.sessions[idx])) },
        ...c.series.map<uPlot.Series>((s) => ({
          label: s.label,
          stroke: s.color,
          width: 1.5,
          dash: s.dash,
          spanGaps: true,
          points: { show: true, size: 8, width: 2, stroke: s.color, fill: s.hollow ? "#ffffff" : s.color },
          // a session of another controller has no value here: nothing rather than a dash
          value: (_u, v) => (v === null || v === undefined ? "" : valueText(v, c.decimals, c.unit)),
        })),
      ],
      legend: { show: true, live: true },
      cursor: { sync: { key: syncKey }, drag: { x: false, y: false }, points: { size: 11 } },
    };
    const data: uPlot.AlignedData = [view.x, ...c.series.map((s) => s.values)];
    const u = new uPlot(opts, data, target);
    // with the pointer off the chart, the legend shows the newest session
    const showNewest = () => {
      if (!(u.cursor.left !== undefined && u.cursor.left >= 0) && view.x.length) u.setLegend({ idx: view.x.length - 1 }, false);
    };
    showNewest();
    queueMicrotask(showNewest); // uPlot commits its data in a microtask that resets the legend
    u.over.addEventListener("mouseleave", () => setTimeout(showNewest, 0));
    u.over.title = "Click a point to open its session";
    u.over.style.cursor = "pointer";
    u.over.addEventListener("click", () => {
      const idx = u.cursor.idx;
      if (idx !== null && idx !== undefined && view.sessions[idx]) this.open(view.sessions[idx].id);
    });
    return u;
  }

  destroy(): void {
    this.ro?.disconnect();
    this.plots.forEach((p) => p.destroy());
    this.plots = [];
  }
}

/** The progress card of a patient's page: loads, then draws the charts, the key and the table of sessions. */
export function progressSection(patient: Patient, ctx: PageContext): HTMLElement {
  const body = h("div", { testid: "progress-body" }, h("p", { class: "loading" }, "Loading the progress charts…"));
  const section = h(
    "section",
    { class: "card", "aria-labelledby": "pt-progress", testid: "progress" },
    h("h2", { id: "pt-progress" }, "Progress across sessions"),
    body,
  );
  let charts: ProgressCharts | null = null;
  ctx.onCleanup(() => charts?.destroy());

  const load = async () => {
    setChildren(body, h("p", { class: "loading" }, "Loading the progress charts…"));
    let progress;
    try {
      progress = await ctx.app.api.getPatientProgress(patient.id, { limit: PROGRESS_LIMIT }, ctx.signal);
    } catch (e) {
      if (ctx.signal.aborted) return;
      const retry = h("button", { type: "button", class: "btn btn-small", onclick: () => void load() }, "Try again");
      setChildren(
        body,
        h("div", { class: "msg msg-error", role: "alert", testid: "progress-error" }, `Could not load the progress charts. ${describeError(e)}`),
        retry,
      );
      return;
    }
    if (ctx.signal.aborted) return;
    charts?.destroy();
    charts = null;
    const view = progressView(progress.items);
    if (!view.sessions.length) {
      setChildren(
        body,
        h(
          "p",
          { class: "muted", testid: "progress-empty" },
          `No ended sessions yet for ${patient.code}. The charts fill in as sessions end: one point per session.`,
        ),
      );
      return;
    }
    const rows = progressRows(view.sessions).map((r, i) => [h("a", { href: `/sessions/${view.sessions[i].id}` }, r[0]), ...r.slice(1)]);
    const capped =
      progress.total > progress.items.length
        ? h("p", { class: "hint" }, `Showing the newest ${progress.items.length} of ${progress.total} ended sessions.`)
        : null;
    const key = h(
      "p",
      { class: "progress-key", testid: "progress-key" },
      view.controllers.map((c) => h("span", { class: "progress-key-item" }, h("span", { class: "swatch", style: `background:${c.color}` }), ` ${c.label}`)),
      h("span", { class: "muted" }, " · one point per session at its start; click a point to open the session."),
    );
    charts = new ProgressCharts(view, (id) => ctx.app.navigate(`/sessions/${id}`));
    setChildren(
      body,
      capped,
      key,
      view.charts.length
        ? charts.el
        : h("p", { class: "muted", testid: "progress-no-summary" }, "None of these sessions has a summary to plot (it is computed when a session ends with recorded data)."),
      h(
        "details",
        { class: "progress-table" },
        h("summary", null, `The ${view.sessions.length} session${view.sessions.length > 1 ? "s" : ""} in numbers`),
        table("progress-table", `Ended sessions of ${patient.code}`, PROGRESS_HEADERS, rows),
      ),
    );
    if (view.charts.length) charts.mount();
  };
  void load();
  return section;
}
