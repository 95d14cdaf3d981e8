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
 * Min/max decimation per pixel column, kept up to date as samples arrive
 * (the live charts). The time axis is cut into columns `windowSec / columns`
 * seconds wide, aligned on multiples of that width, so that a column never
 * changes once time has moved past it: a push touches only the newest columns,
 * and columns older than the window are dropped. Each column holds, per
 * series, its min and max in the order they occurred; `output()` gives two
 * points per column (its first and last sample times), one for a column of a
 * single sample, null where a series has no finite value — the shape of
 * `decimateMinMax`, at the cost of the columns instead of the samples.
 */
export class ColumnDecimator {
  private width: number;
  private cap = 0;
  private head = 0; // ring index of the oldest column
  private count = 0;
  private key!: Float64Array; // column number (floor(t / width))
  private tFirst!: Float64Array;
  private tLast!: Float64Array;
  private samples!: Uint32Array;
  private minV!: Float64Array[];
  private maxV!: Float64Array[];
  private minAt!: Uint32Array[]; // sample ordinal in the column of the first min / max
  private maxAt!: Uint32Array[];

  constructor(
    readonly series: number,
    readonly windowSec: number,
    private cols: number,
  ) {
    if (!(windowSec > 0)) throw new Error("windowSec must be positive");
    this.width = windowSec / Math.max(1, Math.floor(cols));
    this.allocate(Math.max(16, Math.floor(cols) + 4));
  }

  /** Columns across the window. */
  get columns(): number {
    return this.cols;
  }

  /** Columns held (≤ columns + 1). */
  get length(): number {
    return this.count;
  }

  /** Forget everything; with `columns`, change their number (the plot's width changed). */
  reset(columns?: number): void {
    if (columns !== undefined && columns !== this.cols) {
      this.cols = Math.max(1, Math.floor(columns));
      this.width = this.windowSec / this.cols;
      if (this.cols + 4 > this.cap) this.allocate(this.cols + 4);
    }
    this.head = 0;
    this.count = 0;
  }

  private allocate(cap: number): void {
    this.cap = cap;
    this.key = new Float64Array(cap);
    this.tFirst = new Float64Array(cap);
    this.tLast = new Float64Array(cap);
    this.samples = new Uint32Array(cap);
    this.minV = Array.from({ length: this.series }, () => new Float64Array(cap));
    this.maxV = Array.from({ length: this.series }, () => new Float64Array(cap));
    this.minAt = Array.from({ length: this.series }, () => new Uint32Array(cap));
    this.maxAt = Array.from({ length: this.series }, () => new Uint32Array(cap));
    this.head = 0;
    this.count = 0;
  }

  /**
   * Add samples: times `t` (s, increasing, after those pushed before; others are
   * skipped) and one array per series. Columns that end before the newest time
   * minus the window are dropped.
   */
  push(t: ArrayLike<number>, ys: ReadonlyArray<ArrayLike<number>>): void {
    const n = t.length;
    for (let i = 0; i < n; i++) {
      const ti = t[i];
      if (!Number.isFinite(ti)) continue;
      let last = this.count ? (this.head + this.count - 1) % this.cap : -1;
      if (last >= 0 && ti <= this.tLast[last]) continue;
      const k = Math.floor(ti / this.width);
      if (last < 0 || k !== this.key[last]) {
        if (this.count === this.cap) {
          // full: the window holds at most columns + 1 of the cap's columns + 4, so the oldest is outside it
          this.head = (this.head + 1) % this.cap;
          this.count--;
        }
        last = (this.head + this.count) % this.cap;
        this.count++;
        this.key[last] = k;
        this.tFirst[last] = ti;
        this.samples[last] = 0;
        for (let s = 0; s < this.series; s++) {
          this.minV[s][last] = Infinity;
          this.maxV[s][last] = -Infinity;
        }
      }
      const ord = this.samples[last]++;
      this.tLast[last] = ti;
      for (let s = 0; s < this.series; s++) {
        const y = ys[s];
        const v = y && i < y.length ? y[i] : NaN;
        if (!Number.isFinite(v)) continue;
        if (v < this.minV[s][last]) {
          this.minV[s][last] = v;
          this.minAt[s][last] = ord;
        }
        if (v > this.maxV[s][last]) {
          this.maxV[s][last] = v;
          this.maxAt[s][last] = ord;
        }
      }
    }
    this.trim();
  }

  private trim(): void {
    if (!this.count) return;
    const newest = this.tLast[(this.head + this.count - 1) % this.cap];
    const cutoff = newest - this.windowSec;
    while (this.count > 1 && this.tLast[this.head] < cutoff) {
      this.head = (this.head + 1) % this.cap;
      this.count--;
    }
  }

  /** The columns as plot points, times minus `origin`. */
  output(origin = 0): Decimated {
    const x: number[] = [];
    const ys: (number | null)[][] = Array.from({ length: this.series }, () => []);
    for (let c = 0; c < this.count; c++) {
      const i = (this.head + c) % this.cap;
      const single = this.samples[i] === 1;
      x.push(this.tFirst[i] - origin);
      if (!single) x.push(this.tLast[i] - origin);
      for (let s = 0; s < this.series; s++) {
        const out = ys[s];
        const lo = this.minV[s][i];
        const hi = this.maxV[s][i];
        if (lo === Infinity) {
          out.push(null);
          if (!single) out.push(null);
        } else if (single) {
          out.push(lo);
        } else if (this.minAt[s][i] <= this.maxAt[s][i]) {
          out.push(lo, hi);
        } else {
          out.push(hi, lo);
        }
      }
    }
    return { x, ys };
  }
}

/**
 * Redraws in animation frames: after `request()`, `fn` runs in the next
 * animation frame — once however many requests came before it, and not
 * sooner than `minIntervalMs` after the last run (frame timestamps; a frame
 * too early waits for the next one). The default, 15 ms, draws every frame of
 * a 60 Hz display and caps faster displays near 60 fps; new data arriving at
 * the runtimes' 50 batches a second then gives ~50 fps. (A timer before the
 * frame, as this was first written, left the frame rate at the timer's
 * interval plus up to one frame: 50 ms gave 12–20 fps.) `frame` and `cancel`
 * are injectable for tests.
 */
export class FrameThrottle {
  private last = -Infinity;
  private pending = false;
  private handle: unknown = null;
  private stopped = false;

  constructor(
    private readonly fn: () => void,
    private readonly minIntervalMs = 15,
    private readonly frame: (cb: (ts: number) => void) => unknown = (cb) => requestAnimationFrame(cb),
    private readonly cancel: (h: unknown) => void = (h) => cancelAnimationFrame(h as number),
  ) {}

  request(): void {
    if (this.pending || this.stopped) return;
    this.pending = true;
    this.handle = this.frame(this.onFrame);
  }

  private readonly onFrame = (ts: number): void => {
    this.handle = null;
    if (this.stopped) return;
    if (ts - this.last < this.minIntervalMs) {
      this.handle = this.frame(this.onFrame); // too soon after the last run: the next frame
      return;
    }
    this.pending = false;
    this.last = ts;
    this.fn();
  };

  dispose(): void {
    this.stopped = true;
    if (this.handle !== null) this.cancel(this.handle);
    this.handle = null;
    this.pending = false;
  }
}
