// A patient's progress across sessions (GET /patients/{id}/progress) as chart series: one point per ended
// session at its start, one colour per controller. Pure data shaping (no DOM, no uPlot): the charts are drawn
// by pages/progress.ts. Units: deviation in degrees (joint angle, 1-DOF elbow) or mm (the handle, 2-DOF
// devices), stiffness in the controller's own unit, patient-in-charge in %, range of motion in degrees.

import type { ProgressSession } from "./types";
import { fmt, formatDateTime, formatDuration, parseTimestamp, RAD_TO_DEG } from "./units";

export interface ControllerStyle {
  name: string;
  label: string;
  color: string;
}

export interface ProgressSeries {
  label: string;
  controller: string;
  color: string;
  /** Dashed: the reference (K_d) of a stiffness chart. */
  dash?: number[];
  /** Hollow points: the second joint or axis (y, elbow of a 2-DOF arm). */
  hollow: boolean;
  /** One value per session of the view (null: another controller's session, or not measured: a gap). */
  values: Array<number | null>;
}

export interface ProgressChart {
  testid: string;
  title: string;
  /** Unit shown on the y axis and after the values ("°", "mm", "%", "N·m/rad" …). */
  unit: string;
  decimals: number;
  series: ProgressSeries[];
  /** The y range to show. */
  range: [number, number];
  /** Ids of the sessions with a point on this chart. */
  sessionIds: number[];
}

export interface ProgressView {
  /** Session start, Unix seconds, ascending: the x of every chart. */
  x: number[];
  sessions: ProgressSession[];
  charts: ProgressChart[];
  controllers: ControllerStyle[];
  /** The x range to show (padded; a single session gets an hour either side). */
  xRange: [number, number];
}

const LABELS: Record<string, string> = {
  tpi: "TPI",
  stiffness_mapping: "Stiffness mapping",
  prescribed_performance: "Prescribed performance",
};
const COLORS: Record<string, string> = {
  tpi: "#1f6feb",
  stiffness_mapping: "#8e44ad",
  prescribed_performance: "#0f766e",
};
const SPARE_COLORS = ["#b45309", "#be185d", "#4d7c0f", "#334155", "#0369a1"];
const JOINTS_2DOF = ["shoulder", "elbow"];
const AXES = ["x", "y"];

/** The joint names of a session with `n` joints: the 1-DOF device is an elbow, the 2-DOF arms shoulder and elbow. */
export function jointNames(n: number): string[] {
  if (n <= 1) return ["elbow"];
  return Array.from({ length: n }, (_, i) => JOINTS_2DOF[i] ?? `joint ${i + 1}`);
}

export function controllerLabel(name: string): string {
  return LABELS[name] ?? name;
}

function num(v: unknown): number | null {
  return typeof v === "number" && Number.isFinite(v) ? v : null;
}

/** "#12 · Nov 02, 2026, 09:00:00 AM · TPI": which session a point stands for. */
export function pointLabel(s: ProgressSession): string {
  return `#${s.id} · ${formatDateTime(s.started_at)} · ${controllerLabel(s.controller)}`;
}

/** The y range of a chart: from 0 to a little above its largest value ([0, 1] without any). */
export function yRange(values: Iterable<number | null>): [number, number] {
  let max = -Infinity;
  let min = Infinity;
  for (const v of values) {
    if (v === null || !Number.isFinite(v)) continue;
    if (v > max) max = v;
    if (v < min) min = v;
  }
  if (max === -Infinity) return [0, 1];
  const lo = Math.min(0, min);
  const hi = max > lo ? max + (max - lo) * 0.12 : lo + 1;
  return [lo, hi];
}

/** The x range: the sessions' span with 5 % either side, at least an hour. */
export function xRange(x: readonly number[]): [number, number] {
  if (!x.length) {
    const now = Date.now() / 1000;
    return [now - 86400, now + 86400];
  }
  const lo = x[0];
  const hi = x[x.length - 1];
  const pad = Math.max((hi - lo) * 0.05, 3600);
  return [lo - pad, hi + pad];
}

interface SeriesSpec {
  key: string;
  label: string;
  controller: string;
  dash?: number[];
  hollow: boolean;
  /** A lighter shade of the controller's colour (the y axis of a 2-DOF stiffness). */
  light?: boolean;
}

/** `hex` (#rrggbb) mixed with white: the lighter shade of a controller's colour. */
export function lighter(hex: string, amount = 0.45): string {
  const m = /^#([0-9a-f]{6})$/i.exec(hex);
  if (!m) return hex;
  const n = parseInt(m[1], 16);
  const mix = (c: number) => Math.round(c + (255 - c) * amount).toString(16).padStart(2, "0");
  return `#${mix(n >> 16)}${mix((n >> 8) & 255)}${mix(n & 255)}`;
}

/** Collects one chart's series: `add` puts a session's value on the series `key` (made on first use). */
class ChartBuilder {
  private readonly specs: SeriesSpec[] = [];
  private readonly data = new Map<string, Array<number | null>>();
  private readonly ids = new Set<number>();

  constructor(
    private readonly n: number,
    private readonly colorOf: (controller: string) => string,
  ) {}

  add(spec: SeriesSpec, index: number, sessionId: number, value: number | null): void {
    let values = this.data.get(spec.key);
    if (!values) {
      values = new Array<number | null>(this.n).fill(null);
      this.data.set(spec.key, values);
      this.specs.push(spec);
    }
    values[index] = value;
    if (value !== null) this.ids.add(sessionId);
  }

  build(testid: string, title: string, unit: string, decimals: number, range?: [number, number]): ProgressChart | null {
    const series = this.specs
      .map((s) => {
        const color = this.colorOf(s.controller);
        return { label: s.label, controller: s.controller, color: s.light ? lighter(color) : color, dash: s.dash, hollow: s.hollow, values: this.data.get(s.key)! };
      })
      .filter((s) => s.values.some((v) => v !== null));
    if (!series.length) return null;
    return {
      testid,
      title,
      unit,
      decimals,
      series,
      range: range ?? yRange(series.flatMap((s) => s.values)),
      sessionIds: [...this.ids].sort((a, b) => a - b),
    };
  }
}

/**
 * The charts of a patient's ended sessions: mean deviation (° for a joint angle, mm for a 2-DOF handle), mean
 * stiffness per controller (applied K solid, reference K_d dashed and hollow, in the controller's unit), the share in
 * patient-in-charge (%) and the range of motion (°). Sessions without a start time are left out; a value that
 * is missing stays a gap; a chart without any value is left out.
 */
export function progressView(items: readonly ProgressSession[]): ProgressView {
  const dated = items
    .map((s) => ({ s, t: parseTimestamp(s.started_at)?.getTime() }))
    .filter((d): d is { s: ProgressSession; t: number } => typeof d.t === "number")
    .sort((a, b) => a.t - b.t || a.s.id - b.s.id);
  const sessions = dated.map((d) => d.s);
  const x = dated.map((d) => d.t / 1000);
  const n = sessions.length;

  const controllers: ControllerStyle[] = [];
  const colorOf = (name: string): string => {
    let c = controllers.find((k) => k.name === name);
    if (!c) {
      const spare = SPARE_COLORS[controllers.filter((k) => !(k.name in COLORS)).length % SPARE_COLORS.length];
      c = { name, label: controllerLabel(name), color: COLORS[name] ?? spare };
      controllers.push(c);
    }
    return c.color;
  };
  sessions.forEach((s) => colorOf(s.controller));

  const degrees = new ChartBuilder(n, colorOf);
  const mm = new ChartBuilder(n, colorOf);
  const pic = new ChartBuilder(n, colorOf);
  const rom = new ChartBuilder(n, colorOf);
  const stiffness = new Map<string, { unit: string; chart: ChartBuilder }>();

  sessions.forEach((s, i) => {
    const sum = s.summary;
    if (!sum) return;
    const ctl = s.controller;
    const label = controllerLabel(ctl);
    const xy = Array.isArray(sum.mean_abs_error_xy) ? sum.mean_abs_error_xy : null;
    if (xy) {
      xy.forEach((v, j) => {
        const value = num(v);
        mm.add({ key: `${ctl}:${j}`, label: `${label}, ${AXES[j] ?? j}`, controller: ctl, hollow: j > 0 }, i, s.id, value === null ? null : value * 1000);
      });
    } else {
      const joints = jointNames(sum.mean_abs_error?.length ?? 0);
      (sum.mean_abs_error ?? []).forEach((v, j) => {
        const value = num(v);
        degrees.add({ key: `${ctl}:${j}`, label: `${label}, ${joints[j]}`, controller: ctl, hollow: j > 0 }, i, s.id, value === null ? null : value * RAD_TO_DEG);
      });
    }
    let st = stiffness.get(ctl);
    if (!st) {
      st = { unit: s.stiffness_unit || "", chart: new ChartBuilder(n, colorOf) };
      stiffness.set(ctl, st);
    }
    const k = sum.mean_stiffness ?? [];
    const kd = sum.mean_stiffness_ref ?? [];
    const axes = Math.max(k.length, kd.length);
    const axisName = (j: number) => (axes > 1 ? ` ${AXES[j] ?? j}` : "");
    // applied: solid line, filled points; reference: dashed line, hollow points; the y axis in a lighter shade
    for (let j = 0; j < axes; j++) st.chart.add({ key: `K:${j}`, label: `K${axisName(j)} (applied)`, controller: ctl, hollow: false, light: j > 0 }, i, s.id, num(k[j]));
    for (let j = 0; j < axes; j++)
      st.chart.add({ key: `Kd:${j}`, label: `K_d${axisName(j)} (reference)`, controller: ctl, dash: [5, 4], hollow: true, light: j > 0 }, i, s.id, num(kd[j]));
    const share = num(sum.patient_in_charge_share);
    pic.add({ key: ctl, label, controller: ctl, hollow: false }, i, s.id, share === null ? null : share * 100);
    const joints = jointNames(sum.range_of_motion?.length ?? 0);
    (sum.range_of_motion ?? []).forEach((v, j) => {
      const value = num(v);
      rom.add({ key: `${ctl}:${j}`, label: `${label}, ${joints[j]}`, controller: ctl, hollow: j > 0 }, i, s.id, value === null ? null : value * RAD_TO_DEG);
    });
  });

  const charts = [
    degrees.build("progress-deviation-deg", "Mean deviation from the reference, joint angle", "°", 1),
    mm.build("progress-deviation-mm", "Mean deviation of the handle from its path", "mm", 1),
    ...[...stiffness.entries()].map(([ctl, st]) =>
      st.chart.build(`progress-stiffness-${ctl.replace(/[^a-z0-9_-]/gi, "")}`, `Mean stiffness, ${controllerLabel(ctl)}`, st.unit, 2),
    ),
    pic.build("progress-pic", "Share of the session in patient-in-charge", "%", 0, [0, 100]),
    rom.build("progress-rom", "Range of motion", "°", 1),
  ].filter((c): c is ProgressChart => c !== null);

  return { x, sessions, charts, controllers, xRange: xRange(x) };
}

/** A value with its unit ("12.3°", "4.5 mm", "40 %"), or "—". */
export function valueText(v: number | null | undefined, decimals: number, unit: string): string {
  const s = fmt(v ?? null, decimals);
  if (s === "—" || !unit) return s;
  return unit === "°" ? `${s}°` : `${s} ${unit}`;
}

/** Values per joint or axis (times `k`) joined with " / ", with the unit once ("—" without any). */
function joined(values: Array<number | null> | null | undefined, k: number, decimals: number, unit: string): string {
  const finite = (values ?? []).map(num);
  if (finite.every((v) => v === null)) return "—";
  const text = finite.map((v) => fmt(v === null ? null : v * k, decimals)).join(" / ");
  return unit === "°" ? `${text}°` : `${text} ${unit}`;
}

/** The table under the charts: one row per session (text cells; the page makes the first one a link). */
export function progressRows(sessions: readonly ProgressSession[]): string[][] {
  return sessions.map((s) => {
    const sum = s.summary;
    const deviation = !sum
      ? "—"
      : Array.isArray(sum.mean_abs_error_xy)
        ? joined(sum.mean_abs_error_xy, 1000, 1, "mm")
        : joined(sum.mean_abs_error, RAD_TO_DEG, 1, "°");
    const share = sum ? num(sum.patient_in_charge_share) : null;
    return [
      `#${s.id}`,
      formatDateTime(s.started_at),
      controllerLabel(s.controller),
      s.device_id,
      formatDuration(s.duration_s),
      s.status,
      sum ? deviation : "no summary",
      share === null ? "—" : `${fmt(share * 100, 0)} %`,
      sum ? joined(sum.range_of_motion, RAD_TO_DEG, 1, "°") : "—",
    ];
  });
}

export const PROGRESS_HEADERS = ["Session", "Started", "Controller", "Device", "Duration", "Status", "Mean deviation", "Patient in charge", "Range of motion"];
