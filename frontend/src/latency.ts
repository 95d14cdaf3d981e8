// End-to-end latency of the live charts: from a device sample to the chart
// that shows it being drawn. Pure logic (clocks are passed in): no DOM.
//
// A telemetry message carries the device times `t` of its samples and the
// runtime's `wall_time` (unix s) when it published the batch, i.e. when it had
// the last sample t[n-1]. Sample i left the device at about
// wall_time − (t[n-1] − t[i]); the oldest, t[0], waited longest. Its latency is
// the wall time at which the charts finished drawing it minus that. The
// runtime and the browser read different clocks: on one machine they agree,
// across machines the figure includes their offset.

/** Unix time (ms) at which the oldest sample of a batch left the device; NaN when unknown (`wallTimeS` ≤ 0). */
export function oldestSampleWallMs(wallTimeS: number, t: ArrayLike<number>): number {
  const n = t.length;
  if (!n || !(wallTimeS > 0) || !Number.isFinite(wallTimeS)) return NaN;
  const span = t[n - 1] - t[0];
  if (!Number.isFinite(span)) return NaN;
  return (wallTimeS - Math.max(0, span)) * 1000;
}

/**
 * Percentile `p` (0…100) of ascending `sorted` values, interpolating linearly
 * between the closest ranks (numpy's default). NaN when empty.
 */
export function percentile(sorted: ArrayLike<number>, p: number): number {
  const n = sorted.length;
  if (!n) return NaN;
  const rank = (Math.min(100, Math.max(0, p)) / 100) * (n - 1);
  const lo = Math.floor(rank);
  const hi = Math.min(n - 1, lo + 1);
  return sorted[lo] + (sorted[hi] - sorted[lo]) * (rank - lo);
}

export interface LatencySummary {
  /** Median and 95th percentile over the window (ms; NaN before any value). */
  p50: number;
  p95: number;
  /** Largest value in the window (ms). */
  max: number;
  /** Newest value (ms). */
  last: number;
  /** Values in the window (at most its capacity). */
  n: number;
  /** Values ever added. */
  count: number;
}

/** The last `capacity` values (ms) and their percentiles. */
export class RollingStats {
  private readonly values: Float64Array;
  private next = 0;
  private filled = 0;
  private total = 0;
  private newest = NaN;

  constructor(readonly capacity = 500) {
    if (!(capacity >= 1)) throw new Error("capacity must be at least 1");
    this.values = new Float64Array(Math.floor(capacity));
  }

  add(v: number): void {
    if (!Number.isFinite(v)) return;
    this.values[this.next] = v;
    this.next = (this.next + 1) % this.values.length;
    if (this.filled < this.values.length) this.filled++;
    this.total++;
    this.newest = v;
  }

  get count(): number {
    return this.total;
  }

  /** The window's values, oldest first. */
  recent(): number[] {
    const out: number[] = [];
    const start = this.filled < this.values.length ? 0 : this.next;
    for (let k = 0; k < this.filled; k++) out.push(this.values[(start + k) % this.values.length]);
    return out;
  }

  summary(): LatencySummary {
    const sorted = Float64Array.from(this.values.subarray(0, this.filled)).sort();
    return {
      p50: percentile(sorted, 50),
      p95: percentile(sorted, 95),
      max: this.filled ? sorted[this.filled - 1] : NaN,
      last: this.newest,
      n: this.filled,
      count: this.total,
    };
  }

  clear(): void {
    this.next = 0;
    this.filled = 0;
    this.newest = NaN;
  }
}

/**
 * Batches from arrival to drawn. `received` when a batch enters the chart
 * buffer; `updating` when the charts take the buffer's data (the batches
 * received so far are in that update); `drawn` when that update has been
 * drawn: each of those batches gets its latency. A draw without an update
 * before it (a resize, the pointer) resolves nothing.
 */
export class DrawLatency {
  private pending: number[] = [];
  private inFlight: number[] = [];
  readonly stats: RollingStats;

  constructor(capacity = 500) {
    this.stats = new RollingStats(capacity);
  }

  /** A batch whose oldest sample left the device at `oldestWallMs` (NaN: unknown, not counted). */
  received(oldestWallMs: number): void {
    if (Number.isFinite(oldestWallMs)) this.pending.push(oldestWallMs);
  }

  updating(): void {
    if (!this.pending.length) return;
    for (const v of this.pending) this.inFlight.push(v);
    this.pending = [];
  }

  /** The update was drawn at unix time `nowMs`; returns how many batches it resolved. */
  drawn(nowMs: number): number {
    const k = this.inFlight.length;
    for (const v of this.inFlight) this.stats.add(nowMs - v);
    this.inFlight = [];
    return k;
  }

  /** Forget batches not drawn yet (the window was refilled from the recording). */
  drop(): void {
    this.pending = [];
    this.inFlight = [];
  }
}

/** "42 ms", "1.3 s"; "—" when unknown. */
export function formatLatency(ms: number): string {
  if (!Number.isFinite(ms)) return "—";
  if (Math.abs(ms) < 1000) return `${Math.round(ms)} ms`;
  return `${(ms / 1000).toFixed(1)} s`;
}
