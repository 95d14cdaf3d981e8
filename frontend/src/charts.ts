// The session charts (uPlot) and the mode band, fed either by the live rolling
// buffer or by recorded telemetry. Degrees on screen, radians in data.

import uPlot from "uplot";
import { decimateMinMax } from "./buffer";
import { h, setChildren } from "./dom";
import { computeModeSegments, layoutModeBand, MODES, type ModeSegment } from "./modes";
import { RAD_TO_DEG } from "./units";

type Col = ArrayLike<number | null> | undefined;
export type ColumnSource = (name: string) => Col;

interface LineDef {
  /** Key in the derived column set. */
  key: string;
  label: string;
  color: string;
  scale: string;
  dash?: number[];
  width?: number;
  unit: string;
  decimals: number;
}

interface HLine {
  scale: string;
  value: number;
  label: string;
  color: string;
  /** Which end of the line carries the label. */
  align: "left" | "right";
}

interface ChartDef {
  id: "angles" | "stiffness" | "tpi" | "emg";
  testid: string;
  title: string;
  lines: LineDef[];
  axes: Array<{ scale: string; label: string; side: 1 | 3 }>;
  ranges: Record<string, uPlot.Scale.Range>;
  height: number;
}

export interface ThresholdParams {
  /** Active region radius R_a (degrees), if the controller has one. */
  rA?: number;
  /** Passive region radius R_p (degrees). */
  rP?: number;
  tpiLow?: number;
  tpiHigh?: number;
}

/** R_a / R_p in degrees from a session's params (R_a_deg, or R_a in radians). */
export function thresholdsFromParams(params: Record<string, unknown> | null | undefined): ThresholdParams {
  const p = params ?? {};
  const num = (v: unknown) => (typeof v === "number" && Number.isFinite(v) ? v : undefined);
  const deg = (dk: string, rk: string) => num(p[dk]) ?? (num(p[rk]) !== undefined ? num(p[rk])! * RAD_TO_DEG : undefined);
  return {
    rA: deg("R_a_deg", "R_a"),
    rP: deg("R_p_deg", "R_p"),
    tpiLow: num(p["robot_threshold"]) ?? 0.1,
    tpiHigh: num(p["patient_threshold"]) ?? 0.9,
  };
}

/** Derived columns the charts draw (degrees, absolute tracking error). */
export const DERIVED_KEYS = [
  "theta_ref_deg",
  "theta_deg",
  "theta_compliant_deg",
  "stiffness",
  "stiffness_setpoint",
  "K_d",
  "tpi",
  "error_deg",
  "emg_biceps",
  "emg_triceps",
] as const;

/**
 * Compute the derived columns from raw SI columns. `scratch` arrays (one per
 * derived key, any length ≥ n) are reused to spare the garbage collector at
 * 20 redraws per second. Exported for tests.
 */
export function deriveColumns(n: number, col: ColumnSource, scratch?: Float64Array[]): Float64Array[] {
  const get = (name: string) => col(name);
  const out: Float64Array[] = [];
  let slot = 0;
  const alloc = () => {
    const s = scratch?.[slot++];
    return s && s.length >= n ? s.subarray(0, n) : new Float64Array(n);
  };
  const at = (src: Col, i: number): number => {
    const v = src && i < src.length ? src[i] : null;
    return typeof v === "number" ? v : NaN;
  };
  const scaled = (src: Col, k: number) => {
    const a = alloc();
    for (let i = 0; i < n; i++) a[i] = at(src, i) * k;
    return a;
  };
  const ref = get("theta_ref");
  const th = get("theta");
  out.push(scaled(ref, RAD_TO_DEG), scaled(th, RAD_TO_DEG), scaled(get("theta_compliant"), RAD_TO_DEG));
  out.push(scaled(get("stiffness"), 1), scaled(get("stiffness_setpoint"), 1), scaled(get("K_d"), 1));
  out.push(scaled(get("tpi"), 1));
  const err = alloc();
  for (let i = 0; i < n; i++) {
    err[i] = Math.abs(at(ref, i) - at(th, i)) * RAD_TO_DEG;
  }
  out.push(err);
  out.push(scaled(get("emg_biceps"), 1), scaled(get("emg_triceps"), 1));
  return out;
}

const COLORS = {
  ref: "#1f6feb",
  actual: "#d1495b",
  compliant: "#8957e5",
  k: "#0f766e",
  kset: "#e8871e",
  kd: "#5c6bc0",
  tpi: "#1f6feb",
  err: "#6b7280",
  biceps: "#c2410c",
  triceps: "#0e7490",
};

function padRange(min: number, max: number, minSpan: number): uPlot.Range.MinMax {
  if (!Number.isFinite(min) || !Number.isFinite(max)) return [-1, 1];
  let lo = min;
  let hi = max;
  if (hi - lo < minSpan) {
    const mid = (hi + lo) / 2;
    lo = mid - minSpan / 2;
    hi = mid + minSpan / 2;
  }
  const pad = (hi - lo) * 0.08;
  return [lo - pad, hi + pad];
}

function chartDefs(th: ThresholdParams): ChartDef[] {
  return [
    {
      id: "angles",
      testid: "chart-angles",
      title: "Elbow angle (°): reference, actual, compliant reference",
      lines: [
        { key: "theta_ref_deg", label: "θ ref (healthy arm)", color: COLORS.ref, scale: "deg", unit: "°", decimals: 1 },
        { key: "theta_deg", label: "θ (exoskeleton)", color: COLORS.actual, scale: "deg", unit: "°", decimals: 1, width: 2 },
        { key: "theta_compliant_deg", label: "θ compliant", color: COLORS.compliant, scale: "deg", dash: [6, 4], unit: "°", decimals: 1 },
      ],
      axes: [{ scale: "deg", label: "angle (°)", side: 3 }],
      ranges: { deg: (_u, min, max) => padRange(min, max, 10) },
      height: 200,
    },
    {
      id: "stiffness",
      testid: "chart-stiffness",
      title: "Stiffness (N·m/rad): actual K, K^TPI set-point, K_d",
      lines: [
        { key: "stiffness", label: "K (actual)", color: COLORS.k, scale: "k", width: 2, unit: " N·m/rad", decimals: 1 },
        { key: "stiffness_setpoint", label: "K^TPI set-point", color: COLORS.kset, scale: "k", dash: [6, 4], unit: " N·m/rad", decimals: 1 },
        { key: "K_d", label: "K_d (sEMG)", color: COLORS.kd, scale: "k", unit: " N·m/rad", decimals: 1 },
      ],
      axes: [{ scale: "k", label: "N·m/rad", side: 3 }],
      ranges: { k: (_u, _min, max) => [0, Number.isFinite(max) && max > 0 ? max * 1.1 : 1] },
      height: 180,
    },
    {
      id: "tpi",
      testid: "chart-tpi",
      title: "Task performance index TPI (0–1) and tracking error |θ ref − θ| (°)",
      lines: [
        { key: "tpi", label: "TPI", color: COLORS.tpi, scale: "tpi", width: 2, unit: "", decimals: 3 },
        { key: "error_deg", label: "|θ ref − θ|", color: COLORS.err, scale: "err", unit: "°", decimals: 1 },
      ],
      axes: [
        { scale: "tpi", label: "TPI", side: 3 },
        { scale: "err", label: "error (°)", side: 1 },
      ],
      ranges: {
        tpi: [-0.02, 1.02],
        err: (_u, _min, max) => [0, Math.max(Number.isFinite(max) ? max * 1.1 : 0, (th.rP ?? 0) * 1.25, 1)],
      },
      height: 180,
    },
    {
      id: "emg",
      testid: "chart-emg",
      title: "sEMG envelopes (0–1): biceps, triceps",
      lines: [
        { key: "emg_biceps", label: "biceps", color: COLORS.biceps, scale: "emg", unit: "", decimals: 3 },
        { key: "emg_triceps", label: "triceps", color: COLORS.triceps, scale: "emg", unit: "", decimals: 3 },
      ],
      axes: [{ scale: "emg", label: "envelope", side: 3 }],
      ranges: { emg: (_u, _min, max) => [0, Math.max(1, Number.isFinite(max) ? max : 1)] },
      height: 160,
    },
  ];
}

function hLines(def: ChartDef, th: ThresholdParams): HLine[] {
  if (def.id !== "tpi") return [];
  const out: HLine[] = [
    { scale: "tpi", value: th.tpiHigh ?? 0.9, label: `TPI ${th.tpiHigh ?? 0.9}`, color: "#237a35", align: "left" },
    { scale: "tpi", value: th.tpiLow ?? 0.1, label: `TPI ${th.tpiLow ?? 0.1}`, color: "#b32d2d", align: "left" },
  ];
  if (th.rA !== undefined) out.push({ scale: "err", value: th.rA, label: `R_a ${+th.rA.toFixed(2)}°`, color: "#4b5563", align: "right" });
  if (th.rP !== undefined) out.push({ scale: "err", value: th.rP, label: `R_p ${+th.rP.toFixed(2)}°`, color: "#111827", align: "right" });
  return out;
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

export interface SessionChartsOptions {
  /** Live: x shows the last `windowSec` seconds; review: the whole session. */
  live: boolean;
  windowSec?: number;
  thresholds: ThresholdParams;
}

/**
 * Four synchronized charts and the mode band above them. `update()` takes
 * sample times and raw SI columns; it decimates to the plot width.
 */
export class SessionCharts {
  readonly el: HTMLElement;
  private readonly band: HTMLElement;
  private readonly bandInner: HTMLElement;
  private readonly defs: ChartDef[];
  private plots: uPlot[] = [];
  private readonly containers: HTMLElement[] = [];
  private ro: ResizeObserver | null = null;
  private xRange: [number, number] | null = null;
  /** Device time of the session's first sample: the charts show time into the session. */
  private origin = NaN;
  private segments: ModeSegment[] = [];
  private destroyed = false;
  private scratch: Float64Array[] = [];

  constructor(private readonly opts: SessionChartsOptions) {
    this.defs = chartDefs(opts.thresholds);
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
      { class: "session-charts" },
      h("div", { class: "band-wrap" }, h("div", { class: "band-title" }, "Assistance mode"), this.band, legend),
      charts,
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
      for (const l of def.lines) scales[l.scale] = { range: def.ranges[l.scale] };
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
        plugins: [hLinePlugin(hLines(def, this.opts.thresholds))],
        hooks: i === 0 ? { draw: [() => this.drawBand()], setScale: [() => this.drawBand()] } : {},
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
    const w = this.el.clientWidth || this.el.parentElement?.clientWidth || 800;
    return Math.max(280, Math.floor(w) - 2);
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
      this.scratch = Array.from({ length: DERIVED_KEYS.length + 1 }, () => new Float64Array(cap));
    }
    const rel = this.scratch[DERIVED_KEYS.length].subarray(0, n);
    for (let i = 0; i < n; i++) rel[i] = t[i] - this.originOr0;
    this.xRange = xRange ?? null;
    const derived = deriveColumns(n, col, this.scratch);
    const plotW = this.plots[0].bbox.width / (devicePixelRatio || 1) || this.width();
    const buckets = Math.max(100, Math.min(1500, Math.floor(plotW)));
    const dec = decimateMinMax(rel, derived, buckets);
    const idx = new Map<string, number>(DERIVED_KEYS.map((k, i) => [k, i]));
    const mode = col("mode");
    this.segments = mode ? computeModeSegments(rel, mode) : [];
    this.plots.forEach((p, i) => {
      const def = this.defs[i];
      const data: uPlot.AlignedData = [dec.x, ...def.lines.map((l) => dec.ys[idx.get(l.key)!])];
      p.setData(data, true);
      // With the pointer off the chart, the legend shows the newest values.
      const n = dec.x.length;
      if (n && !(p.cursor.left !== undefined && p.cursor.left >= 0)) p.setLegend({ idx: n - 1 }, false);
    });
  }

  private drawBand(): void {
    const p = this.plots[0];
    if (!p) return;
    const dpr = devicePixelRatio || 1;
    const left = p.bbox.left / dpr;
    const width = p.bbox.width / dpr;
    this.band.style.marginLeft = `${left}px`;
    this.band.style.width = `${width}px`;
    const xMin = p.scales.x.min ?? 0;
    const xMax = p.scales.x.max ?? 1;
    const blocks = layoutModeBand(this.segments, xMin, xMax, width);
    setChildren(
      this.bandInner,
      blocks.map((b) =>
        h(
          "div",
          {
            class: `mode-block mode-${b.mode.key}${b.transition ? " transition" : ""}`,
            style: `left:${b.left.toFixed(1)}px;width:${b.width.toFixed(1)}px;background:${b.mode.color}`,
            title: b.title,
            "data-mode": b.mode.key,
          },
          b.label ? h("span", { class: "mode-label" }, b.transition ? `▸ ${b.label}` : b.label) : null,
        ),
      ),
    );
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
