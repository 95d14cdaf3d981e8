// The session charts (uPlot) and the mode band, fed either by the live rolling
// buffer or by recorded telemetry. What is drawn comes from the controller's
// layout (layouts.ts); this module only renders it.

import uPlot from "uplot";
import { ColumnDecimator, decimateMinMax } from "./buffer";
import { h } from "./dom";
import { computeModeSegments, layoutModeBand, MODES, type ModeSegment } from "./modes";
import { deriveColumns, layoutLines, resolveRange, type ChartDef, type ColumnSource, type Extract, type HLine, type RangeRule, type SessionLayout } from "./layouts";

export type { ColumnSource } from "./layouts";
export { thresholdsFromParams, type ThresholdParams } from "./layouts";

/** uPlot range function of a range rule. */
function uRange(rule: RangeRule): uPlot.Scale.Range {
  return (_u, min, max) => resolveRange(rule, min, max);
}

function hLinePlugin(lines: HLine[]): uPlot.Plugin {
  return {
    hooks: {
      draw: (u: uPlot) => {
        const ctx = u.ctx;
        const { left, width, top, height } = u.bbox;
        ctx.save();
        ctx.lineWidth = 1 * devicePixelRatio;
        ctx.font = `${11 * devicePixelRatio}px system-ui, sans-serif`;
        ctx.textBaseline = "bottom";
        for (const l of lines) {
          if (!u.scales[l.scale]) continue;
          const y = Math.round(u.valToPos(l.value, l.scale, true)) + 0.5;
          if (y < top || y > top + height) continue;
          ctx.strokeStyle = l.color;
          ctx.setLineDash([4 * devicePixelRatio, 4 * devicePixelRatio]);
          ctx.beginPath();
          ctx.moveTo(left, y);
          ctx.lineTo(left + width, y);
          ctx.stroke();
          ctx.fillStyle = l.color;
          ctx.textAlign = l.align;
          const pad = 4 * devicePixelRatio;
          ctx.fillText(l.label, l.align === "left" ? left + pad : left + width - pad, y - 2);
        }
        ctx.restore();
      },
    },
  };
}

function formatTimeTick(v: number, span: number): string {
  if (span > 120) {
    const sign = v < 0 ? "−" : "";
    const a = Math.abs(v);
    const m = Math.floor(a / 60);
    const s = Math.round(a - m * 60);
    return `${sign}${m}:${String(s).padStart(2, "0")}`;
  }
  return `${+v.toFixed(span < 5 ? 2 : 1)} s`;
}

/** What the live charts draw from: the rolling window (a `RollingBuffer`). */
export interface LiveSource {
  readonly length: number;
  times(): Float64Array;
  column(name: string): Float64Array | undefined;
}

export interface SessionChartsOptions {
  /** Live: x shows the last `windowSec` seconds; review: the whole session. */
  live: boolean;
  windowSec?: number;
  /** What to draw: the session controller's charts (`sessionLayout`). */
  layout: SessionLayout;
  /** Called each time the charts have been drawn (the last chart's draw hook: every chart has painted). */
  onDraw?: () => void;
}

/**
 * The layout's synchronized charts and the mode band above them. `update()`
 * takes sample times and raw SI columns; it decimates to the plot width.
 */
export class SessionCharts {
  readonly el: HTMLElement;
  private readonly band: HTMLElement;
  private readonly bandInner: HTMLElement;
  private readonly defs: ChartDef[];
  /** Every line of every chart, in order; `lineStart[i]` is chart i's first. */
  private readonly lines: ReturnType<typeof layoutLines>;
  private readonly lineStart: number[] = [];
  private plots: uPlot[] = [];
  private readonly containers: HTMLElement[] = [];
  private ro: ResizeObserver | null = null;
  private xRange: [number, number] | null = null;
  /** Device time of the session's first sample: the charts show time into the session. */
  private origin = NaN;
  private segments: ModeSegment[] = [];
  private destroyed = false;
  private scratch: Float64Array[] = [];
  /** Live: the window's samples, min/max-decimated per pixel column as they arrive. */
  private live: { source: LiveSource; dec: ColumnDecimator; extracts: Extract[]; scratch: Float64Array[] } | null = null;

  constructor(private readonly opts: SessionChartsOptions) {
    this.defs = opts.layout.charts;
    this.lines = layoutLines(opts.layout);
    let k = 0;
    for (const d of this.defs) {
      this.lineStart.push(k);
      k += d.lines.length;
    }
    this.bandInner = h("div", { class: "mode-band-inner" });
    this.band = h(
      "div",
      { class: "mode-band", testid: "mode-band", role: "img", "aria-label": "Assistance mode over time: no data yet" },
      this.bandInner,
    );
    const legend = h(
      "div",
      { class: "mode-legend", "aria-hidden": "true" },
      MODES.map((m) => h("span", { class: "mode-key" }, h("span", { class: "swatch", style: `background:${m.color}` }), m.label)),
    );
    const charts = this.defs.map((d) => {
      const c = h("figure", { class: "chart", testid: d.testid, "aria-label": d.title }, h("figcaption", null, d.title));
      this.containers.push(c);
      return c;
    });
    this.el = h(
      "div",
      { class: "session-charts", "data-layout": opts.layout.kind },
      h("div", { class: "band-wrap" }, h("div", { class: "band-title" }, "Assistance mode"), this.band, legend),
      charts.length ? charts : h("p", { class: "muted" }, "This recording has no series the dashboard knows how to plot."),
    );
  }

  /** Create the uPlot instances; call once `el` is in the document. */
  mount(): void {
    const width = this.width();
    const sync = uPlot.sync(`session-${Math.random().toString(36).slice(2)}`);
    this.plots = this.defs.map((def, i) => {
      const scales: uPlot.Scales = {
        x: {
          time: false,
          range: (_u, min, max) => {
            if (this.xRange) return [this.xRange[0] - this.originOr0, this.xRange[1] - this.originOr0];
            if (!Number.isFinite(min) || !Number.isFinite(max) || min === max) return [min || 0, (max || 0) + 1];
            return [min, max];
          },
        },
      };
      for (const l of def.lines) {
        const rule = def.ranges[l.scale];
        scales[l.scale] = rule ? { range: uRange(rule) } : {};
      }
      const axes: uPlot.Axis[] = [
        {
          scale: "x",
          values: (u, splits) => {
            const span = (u.scales.x.max ?? 0) - (u.scales.x.min ?? 0);
            return splits.map((v) => formatTimeTick(v, span));
          },
          stroke: "#4b5563",
          grid: { stroke: "#e5e7eb" },
          ticks: { stroke: "#d1d5db" },
        },
        ...def.axes.map<uPlot.Axis>((a) => ({
          scale: a.scale,
          label: a.label,
          side: a.side,
          stroke: "#4b5563",
          size: 56,
          labelSize: 18,
          grid: { show: a.side === 3, stroke: "#eef0f3" },
          ticks: { stroke: "#d1d5db" },
        })),
      ];
      const series: uPlot.Series[] = [
        { label: "t", value: (_u, v) => (v === null || v === undefined ? "—" : `${v.toFixed(2)} s`) },
        ...def.lines.map<uPlot.Series>((l) => ({
          label: l.label,
          stroke: l.color,
          width: l.width ?? 1.5,
          dash: l.dash,
          scale: l.scale,
          points: { show: false },
          spanGaps: false,
          value: (_u, v) => (v === null || v === undefined ? "—" : `${v.toFixed(l.decimals)}${l.unit}`),
        })),
      ];
      const opts: uPlot.Options = {
        width,
        height: def.height,
        scales,
        axes,
        series,
        legend: { show: true, live: true },
        cursor: { sync: { key: sync.key }, drag: { x: !this.opts.live, y: false } },
        bands: def.bands?.map((b) => ({ series: [b.upper + 1, b.lower + 1] as [number, number], fill: b.fill })),
        plugins: [hLinePlugin(def.hlines ?? [])],
        hooks: {
          ...(i === 0 ? { setScale: [() => this.drawBand()] } : {}),
          draw: [
            ...(i === 0 ? [() => this.drawBand()] : []),
            ...(i === this.defs.length - 1 && this.opts.onDraw ? [() => this.opts.onDraw?.()] : []),
          ],
        },
      };
      const empty: uPlot.AlignedData = [[], ...def.lines.map(() => [] as number[])];
      return new uPlot(opts, empty, this.containers[i]);
    });
    if (typeof ResizeObserver !== "undefined") {
      this.ro = new ResizeObserver(() => this.resize());
      this.ro.observe(this.el);
    }
  }

  private width(): number {
    if (this.fixedWidth !== null) return this.fixedWidth;
    const w = this.el.clientWidth || this.el.parentElement?.clientWidth || 800;
    return Math.max(280, Math.floor(w) - 2);
  }

  private fixedWidth: number | null = null;
  /**
   * Draw the charts `w` CSS pixels wide whatever their container (for printing: the page's width on paper),
   * or follow the container again with null.
   */
  setFixedWidth(w: number | null): void {
    this.fixedWidth = w === null ? null : Math.max(280, Math.floor(w));
    this.el.style.width = this.fixedWidth === null ? "" : `${this.fixedWidth + 2}px`;
    this.resize();
  }

  private lastWidth = 0;
  resize(): void {
    if (this.destroyed) return;
    const w = this.width();
    if (w === this.lastWidth) return;
    this.lastWidth = w;
    this.plots.forEach((p, i) => p.setSize({ width: w, height: this.defs[i].height }));
    this.drawBand();
  }

  /**
   * Redraw from times `t` (s) and raw columns. `xRange` fixes the visible
   * window (live); omitted, the whole data are shown (review).
   */
  update(t: ArrayLike<number>, col: ColumnSource, xRange?: [number, number]): void {
    if (this.destroyed || !this.plots.length) return;
    const n = t.length;
    // Without a known session start, the first sample shown is time zero.
    if (n && Number.isNaN(this.origin)) this.origin = t[0];
    if (!this.scratch.length || this.scratch[0].length < n) {
      const cap = Math.max(1024, 2 ** Math.ceil(Math.log2(n + 1)));
      this.scratch = Array.from({ length: this.lines.length + 1 }, () => new Float64Array(cap));
    }
    const rel = this.scratch[this.lines.length].subarray(0, n);
    for (let i = 0; i < n; i++) rel[i] = t[i] - this.originOr0;
    this.xRange = xRange ?? null;
    const derived = deriveColumns(n, col, this.lines.map((l) => l.value), this.scratch);
    const plotW = this.plots[0].bbox.width / (devicePixelRatio || 1) || this.width();
    const buckets = Math.max(100, Math.min(1500, Math.floor(plotW)));
    const dec = decimateMinMax(rel, derived, buckets);
    const mode = col("mode");
    this.segments = mode ? computeModeSegments(rel, mode) : [];
    this.plots.forEach((p, i) => {
      const def = this.defs[i];
      const first = this.lineStart[i];
      const data: uPlot.AlignedData = [dec.x, ...def.lines.map((_l, j) => dec.ys[first + j])];
      p.setData(data, true);
    });
    this.showLatest();
    // uPlot commits new data in a microtask that resets the legend: set it again after that
    // (a live chart would get it at its next redraw; a recording is drawn once).
    if (!this.opts.live) queueMicrotask(() => this.showLatest());
  }

  /** The plot's width in CSS pixels: one decimation column each (100 … 1500). */
  private columnsWanted(): number {
    const plotW = (this.plots[0]?.bbox.width ?? 0) / (devicePixelRatio || 1) || this.width();
    return Math.max(100, Math.min(1500, Math.floor(plotW)));
  }

  /**
   * Live: draw from `source`, the rolling window; tell the charts of each
   * append (`appended`), then `drawLive` redraws at the cost of the plot's
   * pixel columns rather than of the window's samples.
   */
  attach(source: LiveSource): void {
    const windowSec = this.opts.windowSec ?? 20;
    const extracts: Extract[] = [...this.lines.map((l) => l.value), { col: "mode" }]; // the band's mode last
    this.live = { source, dec: new ColumnDecimator(extracts.length, windowSec, this.columnsWanted()), extracts, scratch: [] };
    this.appended(source.length, true);
  }

  /** The source appended its last `count` samples (`reset`: it was cleared before them). */
  appended(count: number, reset = false): void {
    const live = this.live;
    if (!live || this.destroyed) return;
    if (reset) live.dec.reset();
    const n = live.source.length;
    const k = Math.min(count, n);
    if (k <= 0) return;
    const from = n - k;
    const t = live.source.times().subarray(from);
    const col = (name: string) => live.source.column(name)?.subarray(from);
    if (!live.scratch.length || live.scratch[0].length < k) {
      const cap = Math.max(64, 2 ** Math.ceil(Math.log2(k + 1)));
      live.scratch = live.extracts.map(() => new Float64Array(cap));
    }
    const values = deriveColumns(k, col, live.extracts, live.scratch);
    live.dec.push(t, values);
  }

  /** Live: redraw the window `xRange` (device times) from the decimated columns. */
  drawLive(xRange: [number, number]): void {
    const live = this.live;
    if (!live || this.destroyed || !this.plots.length) return;
    if (Number.isNaN(this.origin) && live.source.length) this.origin = live.source.times()[0];
    const columns = this.columnsWanted();
    if (columns !== live.dec.columns) {
      live.dec.reset(columns); // the plot's width changed: decimate the window again
      this.appended(live.source.length);
    }
    this.xRange = xRange;
    const dec = live.dec.output(this.originOr0);
    this.segments = computeModeSegments(dec.x, dec.ys[this.lines.length]);
    this.plots.forEach((p, i) => {
      const def = this.defs[i];
      const first = this.lineStart[i];
      p.setData([dec.x, ...def.lines.map((_l, j) => dec.ys[first + j])], true);
    });
    this.showLatest();
  }

  /** With the pointer off a chart, its legend shows the newest values. */
  private showLatest(): void {
    if (this.destroyed) return;
    for (const p of this.plots) {
      const n = p.data[0]?.length ?? 0;
      if (n && !(p.cursor.left !== undefined && p.cursor.left >= 0)) p.setLegend({ idx: n - 1 }, false);
    }
  }

  private drawBand(): void {
    const p = this.plots[0];
    if (!p) return;
    const dpr = devicePixelRatio || 1;
    const left = p.bbox.left / dpr;
    const width = p.bbox.width / dpr;
    // in % of the charts' width, so that the band stays over the plot when a print stylesheet scales the charts
    const total = p.width || width + left;
    this.band.style.marginLeft = `${((left / total) * 100).toFixed(3)}%`;
    this.band.style.width = `${((width / total) * 100).toFixed(3)}%`;
    const xMin = p.scales.x.min ?? 0;
    const xMax = p.scales.x.max ?? 1;
    const blocks = layoutModeBand(this.segments, xMin, xMax, width);
    // the band's blocks are updated in place (a live chart redraws it every frame: no new nodes each time)
    const pct = (px: number) => `${((px / width) * 100).toFixed(3)}%`; // % keeps the band over the plot when printed
    const kids = this.bandInner.children;
    blocks.forEach((b, i) => {
      let el = kids[i] as HTMLElement | undefined;
      if (!el) {
        el = h("div", null, h("span", { class: "mode-label" }));
        this.bandInner.append(el);
      }
      const cls = `mode-block mode-${b.mode.key}${b.transition ? " transition" : ""}`;
      if (el.className !== cls) el.className = cls;
      const style = `left:${pct(b.left)};width:${pct(b.width)};background:${b.mode.color};color:${b.mode.text}`;
      if (el.getAttribute("style") !== style) el.setAttribute("style", style);
      if (el.title !== b.title) el.title = b.title;
      if (el.dataset.mode !== b.mode.key) el.dataset.mode = b.mode.key;
      const label = el.firstElementChild as HTMLElement;
      const text = b.label ? (b.transition ? `▸ ${b.label}` : b.label) : "";
      if (label.textContent !== text) label.textContent = text;
      label.hidden = !text;
    });
    while (kids.length > blocks.length) kids[kids.length - 1].remove();
    const changes = blocks.filter((b) => b.transition).length;
    const last = blocks[blocks.length - 1];
    this.band.setAttribute(
      "aria-label",
      blocks.length
        ? `Assistance mode over time: ${(blocks.length > 6 ? ["…", ...blocks.slice(-6).map((b) => b.mode.label)] : blocks.map((b) => b.mode.label)).join(", then ")}` +
            (changes ? ` (${changes} change${changes > 1 ? "s" : ""} shown)` : "") +
            (last ? `; now ${last.mode.label}` : "")
        : "Assistance mode over time: no data yet",
    );
  }

  /** Set the device time that is shown as 0 (the session's first sample). */
  setOrigin(t0: number): void {
    if (Number.isFinite(t0)) this.origin = t0;
  }

  private get originOr0(): number {
    return Number.isNaN(this.origin) ? 0 : this.origin;
  }

  get modeSegments(): readonly ModeSegment[] {
    return this.segments;
  }

  destroy(): void {
    this.destroyed = true;
    this.ro?.disconnect();
    this.plots.forEach((p) => p.destroy());
    this.plots = [];
  }
}
