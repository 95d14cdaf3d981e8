// Bounded rolling window of live telemetry, stored columnar in typed arrays,
// plus min/max decimation for drawing. Pure logic: no DOM.

export interface PushResult {
  /** Samples appended. */
  appended: number;
  /** Samples dropped because their time was not after the last one kept (duplicates, replays). */
  dropped: number;
  /** The window was cleared first because time jumped back (device clock restarted). */
  reset?: boolean;
}

export class RollingBuffer {
  readonly names: readonly string[];
  readonly windowSec: number;
  private cap: number;
  private start = 0;
  private end = 0;
  private tCol: Float64Array;
  private cols: Float64Array[];
  private readonly index: Map<string, number>;

  /**
   * @param resetAfterBackwardsS a batch starting more than this many seconds
   *   before the newest sample means the device clock restarted: the window is
   *   cleared instead of ignoring the new data as stale.
   */
  constructor(
    names: readonly string[],
    windowSec = 20,
    initialCapacity = 4096,
    private readonly resetAfterBackwardsS = 2,
  ) {
    if (!(windowSec > 0)) throw new Error("windowSec must be positive");
    this.names = names.slice();
    this.windowSec = windowSec;
    this.cap = Math.max(16, initialCapacity | 0);
    this.tCol = new Float64Array(this.cap);
    this.cols = this.names.map(() => new Float64Array(this.cap));
    this.index = new Map(this.names.map((n, i) => [n, i]));
  }

  get length(): number {
    return this.end - this.start;
  }

  get capacity(): number {
    return this.cap;
  }

  /** Time of the newest sample, or NaN when empty. */
  get lastT(): number {
    return this.length ? this.tCol[this.end - 1] : NaN;
  }

  get firstT(): number {
    return this.length ? this.tCol[this.start] : NaN;
  }

  clear(): void {
    this.start = 0;
    this.end = 0;
  }

  /**
   * Append a batch: `t` sample times (s) and one array per series. Missing
   * series or short arrays give NaN. Samples whose time is not strictly after
   * the newest kept sample are dropped, so overlapping batches (backfill + live,
   * a resent batch after a reconnect) do not duplicate points.
   */
  push(t: ArrayLike<number>, series: Record<string, ArrayLike<number | null> | undefined>): PushResult {
    const n = t.length;
    if (!n) return { appended: 0, dropped: 0, reset: false };
    let reset = false;
    if (this.length && Number.isFinite(t[0]) && t[0] < this.lastT - this.resetAfterBackwardsS) {
      this.clear();
      reset = true;
    }
    let last = this.lastT;
    // Which input rows survive (monotonic filter)?
    const keep: number[] = [];
    for (let i = 0; i < n; i++) {
      const ti = t[i];
      if (!Number.isFinite(ti)) continue;
      if (Number.isNaN(last) || ti > last) {
        keep.push(i);
        last = ti;
      }
    }
    const k = keep.length;
    if (k) {
      this.ensureRoom(k);
      const srcs = this.names.map((name) => series[name]);
      for (let j = 0; j < k; j++) {
        const i = keep[j];
        const at = this.end + j;
        this.tCol[at] = t[i];
        for (let c = 0; c < this.cols.length; c++) {
          const src = srcs[c];
          const v = src && i < src.length ? src[i] : NaN;
          this.cols[c][at] = typeof v === "number" ? v : NaN;
        }
      }
      this.end += k;
      this.trim();
    }
    return { appended: k, dropped: n - k, reset };
  }

  /** Drop samples older than lastT - windowSec. */
  private trim(): void {
    if (!this.length) return;
    const cutoff = this.lastT - this.windowSec;
    // first index with t >= cutoff (binary search; times are increasing)
    let lo = this.start;
    let hi = this.end - 1;
    while (lo < hi) {
      const mid = (lo + hi) >> 1;
      if (this.tCol[mid] < cutoff) lo = mid + 1;
      else hi = mid;
    }
    this.start = lo;
  }

  private ensureRoom(k: number): void {
    if (this.end + k <= this.cap) return;
    const len = this.length;
    if (len + k <= this.cap && this.start > 0) {
      this.compact();
      return;
    }
    let cap = this.cap;
    while (len + k > cap) cap *= 2;
    const grow = (a: Float64Array) => {
      const b = new Float64Array(cap);
      b.set(a.subarray(this.start, this.end), 0);
      return b;
    };
    this.tCol = grow(this.tCol);
    this.cols = this.cols.map(grow);
    this.cap = cap;
    this.end = len;
    this.start = 0;
  }

  private compact(): void {
    const len = this.length;
    this.tCol.copyWithin(0, this.start, this.end);
    for (const c of this.cols) c.copyWithin(0, this.start, this.end);
    this.start = 0;
    this.end = len;
  }

  /** View of the sample times (valid until the next push). */
  times(): Float64Array {
    return this.tCol.subarray(this.start, this.end);
  }

  /** View of one series (valid until the next push); undefined for an unknown name. */
  column(name: string): Float64Array | undefined {
    const i = this.index.get(name);
    return i === undefined ? undefined : this.cols[i].subarray(this.start, this.end);
  }

  /** Newest value of a series (NaN when empty or unknown). */
  latest(name: string): number {
    const i = this.index.get(name);
    if (i === undefined || !this.length) return NaN;
    return this.cols[i][this.end - 1];
  }
}

export interface Decimated {
  x: number[];
  ys: (number | null)[][];
}

/**
 * Min/max decimation of aligned series for plotting. The x range is cut into
 * `buckets` equal-count groups; each group becomes two points (its first and
 * last time) carrying each series' min and max in the order they occur, so
 * peaks survive. Non-finite values are skipped; a group with none gives null.
 * When there are no more than 2·buckets samples the data pass through
 * (non-finite → null).
 */
export function decimateMinMax(
  x: ArrayLike<number>,
  ys: ReadonlyArray<ArrayLike<number>>,
  buckets: number,
): Decimated {
  const n = x.length;
  const nb = Math.max(1, Math.floor(buckets));
  const clean = (v: number) => (Number.isFinite(v) ? v : null);
  if (n <= 2 * nb) {
    const xo = new Array<number>(n);
    for (let i = 0; i < n; i++) xo[i] = x[i];
    return {
      x: xo,
      ys: ys.map((y) => {
        const o = new Array<number | null>(n);
        for (let i = 0; i < n; i++) o[i] = i < y.length ? clean(y[i]) : null;
        return o;
      }),
    };
  }
  const xo: number[] = [];
  const yo: (number | null)[][] = ys.map(() => []);
  for (let b = 0; b < nb; b++) {
    const i0 = Math.floor((b * n) / nb);
    const i1 = Math.floor(((b + 1) * n) / nb); // exclusive
    if (i1 <= i0) continue;
    const xa = x[i0];
    const xb = x[i1 - 1];
    const single = i1 - i0 === 1;
    xo.push(xa);
    if (!single) xo.push(xb);
    for (let s = 0; s < ys.length; s++) {
      const y = ys[s];
      let minV = Infinity;
      let maxV = -Infinity;
      let minI = -1;
      let maxI = -1;
      for (let i = i0; i < i1 && i < y.length; i++) {
        const v = y[i];
        if (!Number.isFinite(v)) continue;
        if (v < minV) {
          minV = v;
          minI = i;
        }
        if (v > maxV) {
          maxV = v;
          maxI = i;
        }
      }
      const out = yo[s];
      if (minI < 0) {
        out.push(null);
        if (!single) out.push(null);
      } else if (single) {
        out.push(minV);
      } else if (minI <= maxI) {
        out.push(minV, maxV);
      } else {
        out.push(maxV, minV);
      }
    }
  }
  return { x: xo, ys: yo };
}

/**
 * Limit how often a redraw runs: `request()` schedules `fn` at most once per
 * `minIntervalMs` (20 fps → 50 ms). `clock` and `schedule` are injectable for tests.
 */
export class FrameThrottle {
  private last = -Infinity;
  private pending = false;
  private handle: unknown = null;
  private stopped = false;

  constructor(
    private readonly fn: () => void,
    private readonly minIntervalMs = 50,
    private readonly clock: () => number = () => performance.now(),
    private readonly schedule: (cb: () => void, ms: number) => unknown = (cb, ms) => setTimeout(cb, ms),
    private readonly cancel: (h: unknown) => void = (h) => clearTimeout(h as ReturnType<typeof setTimeout>),
  ) {}

  request(): void {
    if (this.pending || this.stopped) return;
    this.pending = true;
    const wait = Math.max(0, this.last + this.minIntervalMs - this.clock());
    this.handle = this.schedule(() => {
      this.pending = false;
      this.handle = null;
      if (this.stopped) return;
      this.last = this.clock();
      this.fn();
    }, wait);
  }

  dispose(): void {
    this.stopped = true;
    if (this.handle !== null) this.cancel(this.handle);
    this.handle = null;
    this.pending = false;
  }
}
