import { describe, expect, it } from "vitest";
import { ColumnDecimator, decimateMinMax, FrameThrottle, RollingBuffer } from "../src/buffer";

const range = (a: number, b: number, step = 1) => {
  const out: number[] = [];
  for (let x = a; x < b - 1e-12; x += step) out.push(+x.toFixed(9));
  return out;
};

describe("RollingBuffer", () => {
  it("appends batches column by column", () => {
    const b = new RollingBuffer(["q_0", "tpi"], 20, 16);
    expect(b.length).toBe(0);
    expect(Number.isNaN(b.lastT)).toBe(true);
    b.push([0, 0.1, 0.2], { q_0: [1, 2, 3], tpi: [0.5, 0.6, 0.7] });
    expect(b.length).toBe(3);
    expect(Array.from(b.times())).toEqual([0, 0.1, 0.2]);
    expect(Array.from(b.column("q_0")!)).toEqual([1, 2, 3]);
    expect(b.latest("tpi")).toBe(0.7);
    expect(b.column("nope")).toBeUndefined();
  });

  it("keeps only the last window of seconds", () => {
    const b = new RollingBuffer(["x"], 20, 16);
    // 30 s at 10 Hz, in batches of 20 samples (like the live stream)
    const t = range(0, 30, 0.1);
    for (let i = 0; i < t.length; i += 20) {
      const tt = t.slice(i, i + 20);
      b.push(tt, { x: tt.map((v) => v * 2) });
    }
    expect(b.lastT).toBeCloseTo(29.9);
    expect(b.firstT).toBeGreaterThanOrEqual(29.9 - 20 - 1e-9);
    expect(b.firstT).toBeLessThan(29.9 - 20 + 0.1 + 1e-9);
    expect(b.length).toBe(201);
    // data stayed aligned through compaction/growth
    const ts = b.times();
    const xs = b.column("x")!;
    for (let i = 0; i < ts.length; i++) expect(xs[i]).toBeCloseTo(ts[i] * 2);
  });

  it("stays bounded over a long stream", () => {
    const b = new RollingBuffer(["x"], 20, 1024);
    let t = 0;
    for (let batch = 0; batch < 50 * 120; batch++) {
      const tt: number[] = [];
      for (let k = 0; k < 20; k++) tt.push((t += 0.001));
      b.push(tt, { x: tt });
    }
    expect(b.length).toBeLessThanOrEqual(20001);
    expect(b.capacity).toBeLessThanOrEqual(32768);
  });

  it("drops duplicate or older samples (overlap after backfill or reconnect)", () => {
    const b = new RollingBuffer(["x"], 20);
    b.push([1, 2, 3], { x: [10, 20, 30] });
    const r = b.push([2, 3, 4, 5], { x: [20, 30, 40, 50] });
    expect(r).toEqual({ appended: 2, dropped: 2, reset: false });
    expect(Array.from(b.times())).toEqual([1, 2, 3, 4, 5]);
    expect(Array.from(b.column("x")!)).toEqual([10, 20, 30, 40, 50]);
  });

  it("starts over when the device clock jumps back (device restarted)", () => {
    const b = new RollingBuffer(["x"], 20);
    b.push([30, 31, 32], { x: [1, 2, 3] });
    const r = b.push([0.5, 0.6], { x: [7, 8] });
    expect(r).toEqual({ appended: 2, dropped: 0, reset: true });
    expect(Array.from(b.times())).toEqual([0.5, 0.6]);
    expect(Array.from(b.column("x")!)).toEqual([7, 8]);
  });

  it("fills missing series and short arrays with NaN, skips non-finite times", () => {
    const b = new RollingBuffer(["a", "b"], 20);
    b.push([0, 1, NaN, 2], { a: [1, 2] });
    expect(Array.from(b.times())).toEqual([0, 1, 2]);
    expect(Array.from(b.column("a")!).map((v) => (Number.isNaN(v) ? "nan" : v))).toEqual([1, 2, "nan"]);
    expect(Number.isNaN(b.column("b")![0])).toBe(true);
  });

  it("handles a batch longer than the window", () => {
    const b = new RollingBuffer(["x"], 1, 16);
    const t = range(0, 5, 0.01);
    b.push(t, { x: t });
    expect(b.lastT).toBeCloseTo(4.99);
    expect(b.firstT).toBeCloseTo(3.99);
  });

  it("rejects a non-positive window", () => {
    expect(() => new RollingBuffer(["x"], 0)).toThrow();
  });
});

describe("decimateMinMax", () => {
  it("passes short data through, non-finite → null", () => {
    const d = decimateMinMax([0, 1, 2], [[1, NaN, 3]], 10);
    expect(d.x).toEqual([0, 1, 2]);
    expect(d.ys).toEqual([[1, null, 3]]);
  });

  it("reduces to two points per bucket and keeps the peaks", () => {
    const n = 10000;
    const x = range(0, n);
    const y = x.map((v) => Math.sin(v / 300));
    y[5123] = 50; // a spike
    y[7777] = -40; // a dip
    const d = decimateMinMax(x, [y], 500);
    expect(d.x.length).toBe(1000);
    expect(d.ys[0].length).toBe(1000);
    expect(Math.max(...(d.ys[0] as number[]))).toBe(50);
    expect(Math.min(...(d.ys[0] as number[]))).toBe(-40);
    // x stays increasing
    for (let i = 1; i < d.x.length; i++) expect(d.x[i]).toBeGreaterThanOrEqual(d.x[i - 1]);
    expect(d.x[0]).toBe(0);
    expect(d.x[d.x.length - 1]).toBe(n - 1);
  });

  it("keeps min/max in the order they occur", () => {
    const x = range(0, 8);
    const up = [0, 1, 2, 3, 4, 5, 6, 7];
    const down = [7, 6, 5, 4, 3, 2, 1, 0];
    const d = decimateMinMax(x, [up, down], 2);
    expect(d.x).toEqual([0, 3, 4, 7]);
    expect(d.ys[0]).toEqual([0, 3, 4, 7]);
    expect(d.ys[1]).toEqual([7, 4, 3, 0]);
  });

  it("gives null for a bucket with no finite value", () => {
    const x = range(0, 8);
    const y = [NaN, NaN, NaN, NaN, 1, 2, 3, 4];
    const d = decimateMinMax(x, [y], 2);
    expect(d.ys[0]).toEqual([null, null, 1, 4]);
  });
});

describe("FrameThrottle", () => {
  /** A display refreshing every `periodMs`: frame callbacks run at its ticks. */
  const display = (periodMs: number) => {
    let now = 0;
    let queued: Array<(ts: number) => void> = [];
    return {
      frame: (cb: (ts: number) => void) => {
        queued.push(cb);
        return cb;
      },
      cancel: (h: unknown) => {
        queued = queued.filter((cb) => cb !== h);
      },
      get queued() {
        return queued.length;
      },
      /** Advance `ms`, calling `each` every `everyMs` (new data) and the frame callbacks at each tick. */
      run(ms: number, everyMs: number, each: () => void) {
        const end = now + ms;
        let nextData = now;
        let nextTick = Math.floor(now / periodMs) * periodMs + periodMs;
        while (Math.min(nextData, nextTick) <= end) {
          if (nextData <= nextTick) {
            now = nextData;
            each();
            nextData += everyMs;
          } else {
            now = nextTick;
            const due = queued;
            queued = [];
            for (const cb of due) cb(now);
            nextTick += periodMs;
          }
        }
        now = end;
      },
    };
  };

  it("draws every frame that has new data, once however many batches came", () => {
    const d = display(1000 / 60);
    let runs = 0;
    const th = new FrameThrottle(() => runs++, 15, d.frame, d.cancel);
    d.run(1000, 20, () => th.request()); // 50 batches a second
    expect(runs).toBeGreaterThanOrEqual(48); // ~one draw per batch: ≥ 30 fps with room
    expect(runs).toBeLessThanOrEqual(50);
    runs = 0;
    d.run(1000, 2, () => th.request()); // a request every 2 ms: at most one draw per frame
    expect(runs).toBeGreaterThanOrEqual(58);
    expect(runs).toBeLessThanOrEqual(60);
  });

  it("keeps the minimum interval on a fast display", () => {
    const d = display(1000 / 144);
    let runs = 0;
    const th = new FrameThrottle(() => runs++, 15, d.frame, d.cancel);
    d.run(1000, 2, () => th.request());
    expect(runs).toBeGreaterThanOrEqual(45); // every third 144 Hz frame (20.8 ms)
    expect(runs).toBeLessThanOrEqual(67);
  });

  it("does nothing once disposed", () => {
    const d = display(1000 / 60);
    let runs = 0;
    const th = new FrameThrottle(() => runs++, 15, d.frame, d.cancel);
    th.request();
    th.dispose();
    expect(d.queued).toBe(0);
    d.run(100, 20, () => th.request());
    expect(runs).toBe(0);
  });
});

describe("ColumnDecimator", () => {
  // 1 kHz for 25 s: a slow sine, a one-sample spike and a series with a gap
  const rate = 1000;
  const t = Array.from({ length: 25 * rate }, (_, i) => i / rate);
  const sine = t.map((x) => Math.sin(2 * Math.PI * 0.5 * x));
  const spike = t.map((_, i) => (i === 23_456 ? 9 : 0));
  const gappy = t.map((x, i) => (x > 21 && x < 22 ? NaN : i % 7));

  const feed = (d: ColumnDecimator, batch: number) => {
    for (let i = 0; i < t.length; i += batch) {
      const j = Math.min(t.length, i + batch);
      d.push(t.slice(i, j), [sine.slice(i, j), spike.slice(i, j), gappy.slice(i, j)]);
    }
  };

  it("keeps each pixel column's min and max, in order, over the last window", () => {
    const d = new ColumnDecimator(3, 10, 1000); // 10 s across 1000 columns: 10 ms each
    feed(d, 20);
    const out = d.output();
    expect(d.length).toBeLessThanOrEqual(1001);
    expect(out.x[0]).toBeGreaterThanOrEqual(25 - 0.001 - 10 - 0.01);
    expect(out.x[out.x.length - 1]).toBeCloseTo(24.999, 9);
    for (let k = 1; k < out.x.length; k++) expect(out.x[k]).toBeGreaterThanOrEqual(out.x[k - 1]);
    // the brute force: every sample of the window in its 10 ms column
    const cols = new Map<number, number[]>();
    for (let i = 0; i < t.length; i++) {
      const key = Math.floor(t[i] / 0.01);
      if (t[i] >= out.x[0]) (cols.get(key) ?? cols.set(key, []).get(key)!).push(i);
    }
    expect(out.x.length).toBe(2 * cols.size);
    let p = 0;
    for (const idx of cols.values()) {
      const vals = idx.map((i) => sine[i]);
      const lo = Math.min(...vals);
      const hi = Math.max(...vals);
      const pair = [out.ys[0][p], out.ys[0][p + 1]];
      const loFirst = vals.indexOf(lo) <= vals.indexOf(hi);
      expect(pair).toEqual(loFirst ? [lo, hi] : [hi, lo]);
      expect(out.x[p]).toBe(t[idx[0]]);
      expect(out.x[p + 1]).toBe(t[idx[idx.length - 1]]);
      p += 2;
    }
    expect(Math.max(...(out.ys[1] as number[]))).toBe(9); // the one-sample spike survives
    // the gap shows as nulls, not as a line across it
    const inGap = out.x.map((x, k) => (x > 21.01 && x < 21.99 ? out.ys[2][k] : 0));
    expect(inGap.filter((v) => v === null).length).toBeGreaterThan(150);
  });

  it("gives the same columns however the samples are batched", () => {
    const a = new ColumnDecimator(3, 20, 700);
    const b = new ColumnDecimator(3, 20, 700);
    feed(a, 20);
    feed(b, 997);
    expect(a.output(3)).toEqual(b.output(3));
    expect(a.output(3).x[0]).toBeCloseTo(a.output().x[0] - 3, 9); // times relative to the origin
  });

  it("matches decimateMinMax when the columns are the buckets", () => {
    // 8 samples per column of 1/128 s, exact in binary: equal-count buckets are the same groups
    const d = new ColumnDecimator(1, 1, 128);
    const tt = Array.from({ length: 1024 }, (_, i) => i / 1024);
    const yy = tt.map((x, i) => Math.cos(40 * x) + (i % 3));
    d.push(tt, [yy]);
    const ref = decimateMinMax(tt, [yy], 128);
    const out = d.output();
    expect(out.x).toEqual(ref.x);
    expect(out.ys[0]).toEqual(ref.ys[0]);
  });

  it("skips stale samples, and starts again on reset with a new width", () => {
    const d = new ColumnDecimator(1, 10, 10);
    d.push([1, 2, 3], [[1, 2, 3]]);
    d.push([2.5, 3, 4], [[9, 9, 4]]); // 2.5 and 3 are not after 3: skipped
    expect(d.output().ys[0]).toEqual([1, 2, 3, 4]);
    d.reset(20);
    expect(d.columns).toBe(20);
    expect(d.output().x).toEqual([]);
    d.push([0.1, 0.2], [[5, 6]]);
    expect(d.output()).toEqual({ x: [0.1, 0.2], ys: [[5, 6]] });
  });

  it("makes room when the plot gets wider", () => {
    const d = new ColumnDecimator(1, 10, 10);
    d.push([1, 2], [[1, 2]]);
    d.reset(500);
    const tt = Array.from({ length: 2000 }, (_, i) => i / 200); // 10 s at 200 Hz: 4 samples per 20 ms column
    d.push(tt, [tt.map((_, i) => i)]);
    const out = d.output();
    expect(d.length).toBe(500);
    expect(out.x.length).toBe(1000);
    expect(out.ys[0].slice(0, 4)).toEqual([0, 3, 4, 7]);
    expect(out.ys[0][999]).toBe(1999);
  });
});
