import { describe, expect, it } from "vitest";
import { DrawLatency, formatLatency, oldestSampleWallMs, percentile, RollingStats } from "../src/latency";

describe("oldestSampleWallMs", () => {
  it("goes back from the batch's wall time by the span of its samples", () => {
    // published at 1000.100 s with its last sample at device time 5.020: the first (5.000) is 20 ms older
    expect(oldestSampleWallMs(1000.1, [5.0, 5.01, 5.02])).toBeCloseTo(1000.08 * 1000, 6);
    expect(oldestSampleWallMs(1000.1, [5.02])).toBeCloseTo(1000100, 6);
  });
  it("is unknown without a wall time or samples", () => {
    expect(oldestSampleWallMs(0, [1, 2])).toBeNaN(); // an older runtime: 0
    expect(oldestSampleWallMs(NaN, [1, 2])).toBeNaN();
    expect(oldestSampleWallMs(1000, [])).toBeNaN();
    expect(oldestSampleWallMs(1000, [1, NaN])).toBeNaN();
  });
});

describe("percentile", () => {
  it("interpolates between ranks like numpy", () => {
    const v = [10, 20, 30, 40, 50];
    expect(percentile(v, 0)).toBe(10);
    expect(percentile(v, 50)).toBe(30);
    expect(percentile(v, 100)).toBe(50);
    expect(percentile(v, 95)).toBeCloseTo(48, 10); // numpy.percentile([10..50], 95) = 48.0
    expect(percentile([1, 2, 3, 4], 50)).toBe(2.5);
    expect(percentile([7], 95)).toBe(7);
    expect(percentile([], 50)).toBeNaN();
  });
});

describe("RollingStats", () => {
  it("keeps the last values and their percentiles", () => {
    const s = new RollingStats(4);
    for (const v of [100, 1, 2, 3, 4]) s.add(v);
    expect(s.recent()).toEqual([1, 2, 3, 4]); // 100 rolled out
    const sum = s.summary();
    expect(sum.p50).toBe(2.5);
    expect(sum.max).toBe(4);
    expect(sum.last).toBe(4);
    expect(sum.n).toBe(4);
    expect(sum.count).toBe(5);
  });
  it("ignores non-finite values and is NaN when empty", () => {
    const s = new RollingStats(3);
    s.add(NaN);
    s.add(Infinity);
    expect(s.summary()).toMatchObject({ n: 0, count: 0 });
    expect(s.summary().p95).toBeNaN();
    s.add(5);
    expect(s.summary()).toMatchObject({ p50: 5, p95: 5, n: 1 });
  });
  it("sorts numerically, not as text", () => {
    const s = new RollingStats(10);
    for (const v of [9, 100, 20]) s.add(v);
    expect(s.summary().p50).toBe(20);
  });
});

describe("DrawLatency", () => {
  it("counts a batch once the update that took it has been drawn", () => {
    const d = new DrawLatency();
    d.received(1000);
    d.received(1020);
    expect(d.drawn(1050)).toBe(0); // a draw before the update (a resize) resolves nothing
    d.updating();
    d.received(1040); // arrives after the update started: not in that frame
    expect(d.drawn(1060)).toBe(2);
    expect(d.stats.recent()).toEqual([60, 40]);
    d.updating();
    expect(d.drawn(1100)).toBe(1);
    expect(d.stats.recent()).toEqual([60, 40, 60]);
  });
  it("skips batches without a wall time and forgets on drop", () => {
    const d = new DrawLatency();
    d.received(NaN);
    d.received(10);
    d.drop();
    d.updating();
    expect(d.drawn(20)).toBe(0);
    expect(d.stats.count).toBe(0);
  });
});

describe("formatLatency", () => {
  it("reads in ms below a second", () => {
    expect(formatLatency(41.6)).toBe("42 ms");
    expect(formatLatency(1340)).toBe("1.3 s");
    expect(formatLatency(NaN)).toBe("—");
  });
});
