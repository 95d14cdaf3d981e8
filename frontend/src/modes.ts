// Assistance modes and the mode band (coloured strip of modes over time). Pure logic.

export interface ModeInfo {
  value: number;
  key: string;
  label: string;
  short: string;
  color: string;
  /** Text drawn on `color`: a contrast of at least 4.5:1 (WCAG 2.1 AA, normal text). */
  text: string;
}

export const MODES: readonly ModeInfo[] = [
  { value: 0, key: "patient_in_charge", label: "Patient in charge", short: "Patient", color: "#237a35", text: "#ffffff" },
  { value: 1, key: "cooperation", label: "Cooperation", short: "Coop.", color: "#f0a202", text: "#1f2933" },
  { value: 2, key: "robot_in_charge", label: "Robot in charge", short: "Robot", color: "#d63b3b", text: "#ffffff" },
];

export const UNKNOWN_MODE: ModeInfo = { value: -1, key: "unknown", label: "Unknown", short: "?", color: "#9aa5b1", text: "#1f2933" };

/** Mode for a telemetry value (0/1/2, rounded); Unknown for anything else. */
export function modeInfo(value: number | null | undefined): ModeInfo {
  if (value === null || value === undefined || !Number.isFinite(value)) return UNKNOWN_MODE;
  return MODES[Math.round(value)] ?? UNKNOWN_MODE;
}

/** Mode by its name as events carry it ("patient_in_charge", ...). */
export function modeByKey(key: unknown): ModeInfo {
  if (typeof key === "number") return modeInfo(key);
  return MODES.find((m) => m.key === key) ?? UNKNOWN_MODE;
}

export interface ModeSegment {
  mode: number;
  /** Time the mode began (s). */
  start: number;
  /** Time the next mode began, or the last sample time for the final segment (s). */
  end: number;
}

/**
 * Runs of equal mode over time. Non-finite mode values continue the current run
 * (they carry no information); consecutive segments touch (end = next start).
 */
export function computeModeSegments(t: ArrayLike<number>, mode: ArrayLike<number | null>): ModeSegment[] {
  const segs: ModeSegment[] = [];
  const n = Math.min(t.length, mode.length);
  let cur: ModeSegment | null = null;
  for (let i = 0; i < n; i++) {
    const ti = t[i];
    if (!Number.isFinite(ti)) continue;
    const raw = mode[i];
    if (raw === null || raw === undefined || !Number.isFinite(raw)) {
      if (cur) cur.end = ti;
      continue;
    }
    const m = Math.round(raw);
    if (!cur) {
      cur = { mode: m, start: ti, end: ti };
      segs.push(cur);
    } else if (m !== cur.mode) {
      cur.end = ti;
      cur = { mode: m, start: ti, end: ti };
      segs.push(cur);
    } else {
      cur.end = ti;
    }
  }
  return segs;
}

export interface BandBlock {
  mode: ModeInfo;
  start: number;
  end: number;
  /** Pixel position within the band. */
  left: number;
  width: number;
  /** Text to print at the block's start (the transition label), "" when there is no room. */
  label: string;
  /** Full description for a tooltip / screen readers. */
  title: string;
  /** True when this block begins with a mode change inside the view. */
  transition: boolean;
}

/**
 * Lay out segments on a band `widthPx` wide showing times [xMin, xMax].
 * Segments are clipped to the view; each block gets its mode's label, the
 * short form when the long one does not fit, nothing when neither does
 * (`charPx` is the approximate width of one character).
 */
export function layoutModeBand(
  segments: readonly ModeSegment[],
  xMin: number,
  xMax: number,
  widthPx: number,
  charPx = 7,
): BandBlock[] {
  const span = xMax - xMin;
  if (!(span > 0) || !(widthPx > 0)) return [];
  const toPx = (x: number) => ((x - xMin) / span) * widthPx;
  const blocks: BandBlock[] = [];
  segments.forEach((seg, i) => {
    const s = Math.max(seg.start, xMin);
    const e = Math.min(seg.end, xMax);
    if (e < s || (e === s && seg.end !== seg.start)) return;
    if (seg.end < xMin || seg.start > xMax) return;
    const left = toPx(s);
    const width = Math.max(1, toPx(e) - left);
    const info = modeInfo(seg.mode);
    const room = width - 6;
    let label = "";
    if (room >= info.label.length * charPx) label = info.label;
    else if (room >= info.short.length * charPx) label = info.short;
    const transition = i > 0 && seg.start >= xMin;
    blocks.push({
      mode: info,
      start: seg.start,
      end: seg.end,
      left,
      width,
      label,
      title: `${info.label} from ${seg.start.toFixed(1)} s to ${seg.end.toFixed(1)} s`,
      transition,
    });
  });
  return blocks;
}

/** Share of time spent in each mode over the segments (for session review). */
export function modeShares(segments: readonly ModeSegment[]): Map<number, number> {
  const total = segments.reduce((a, s) => a + (s.end - s.start), 0);
  const out = new Map<number, number>();
  for (const s of segments) out.set(s.mode, (out.get(s.mode) ?? 0) + (s.end - s.start));
  if (total > 0) for (const [k, v] of out) out.set(k, v / total);
  return out;
}
