import { afterEach, describe, expect, it, vi } from "vitest";
import { sessionLayout } from "../src/layouts";
import { clampTime, formatReplayTime, keyTime, ReplayClock, replayReadouts, ReplaySeeker } from "../src/replay";
import { viewLegend } from "../src/view3d";

describe("replay time", () => {
  it("is shown in seconds", () => {
    expect(formatReplayTime(12.345, 60)).toBe("12.3 s of 60.0 s");
    expect(formatReplayTime(-1, NaN)).toBe("0.0 s of 0.0 s");
    expect(clampTime(70, 60)).toBe(60);
    expect(clampTime(-3, 60)).toBe(0);
  });

  it("moves by whole steps with the keys and reaches both ends", () => {
    expect(keyTime("ArrowRight", 0, 60)).toBe(0.1);
    expect(keyTime("ArrowRight", 0.05, 60)).toBe(0.1);
    expect(keyTime("ArrowLeft", 0.05, 60)).toBe(0);
    expect(keyTime("ArrowUp", 0.3, 60)).toBe(0.4);
    expect(keyTime("ArrowDown", 0.3, 60)).toBe(0.2);
    expect(keyTime("PageUp", 3, 60)).toBe(5);
    expect(keyTime("PageDown", 10, 60)).toBe(5);
    expect(keyTime("PageUp", 58, 59.96)).toBe(59.96);
    expect(keyTime("End", 3, 59.96)).toBe(59.96);
    expect(keyTime("Home", 30, 59.96)).toBe(0);
    expect(keyTime("ArrowLeft", 0, 60)).toBe(0);
    expect(keyTime("Tab", 3, 60)).toBeNull();
    let t = 0;
    for (let i = 0; i < 30; i++) t = keyTime("ArrowRight", t, 60)!;
    expect(t).toBe(3); // no drift
  });
});

describe("replay readouts", () => {
  it("read the 2-DOF joint angles in degrees, then the law's own readouts", () => {
    const columns = ["q_ref_0", "q_ref_1", "q_0", "q_1", "err_0", "err_1", "bound_0", "bound_1", "jsi_0", "stiffness_0", "stiffness_1", "tank", "mode"];
    const defs = replayReadouts(sessionLayout("prescribed_performance", {}, columns), columns);
    expect(defs.slice(0, 4).map((d) => d.label)).toEqual(["shoulder θ", "shoulder θ ref", "elbow θ", "elbow θ ref"]);
    expect(defs[0]).toMatchObject({ testid: "replay-q_0", unit: "°", decimals: 1 });
    expect(defs.map((d) => d.testid)).toContain("replay-bound_0");
    expect(defs.every((d) => d.testid.startsWith("replay-"))).toBe(true);
  });

  it("name the elbow of the 1-DOF exoskeleton and do not repeat its angles", () => {
    const columns = ["q_ref_0", "q_0", "stiffness_measured_0", "tpi", "mode"];
    const defs = replayReadouts(sessionLayout("tpi", {}, columns), columns);
    expect(defs.map((d) => d.label).slice(0, 2)).toEqual(["elbow θ", "elbow θ ref"]);
    expect(defs.filter((d) => "col" in d.value && d.value.col === "q_0")).toHaveLength(1);
    expect(defs.map((d) => d.testid)).toContain("replay-tpi");
  });
});

describe("ReplaySeeker", () => {
  afterEach(() => vi.useRealTimers());

  it("keeps one request in flight and sends the newest position next", async () => {
    const sent: number[] = [];
    const resolvers: Array<() => void> = [];
    const shown: number[] = [];
    const seeker = new ReplaySeeker<number>(
      (t) => {
        sent.push(t);
        return new Promise<number>((resolve) => resolvers.push(() => resolve(t)));
      },
      (r) => shown.push(r),
      () => null,
    );
    seeker.seek(1);
    seeker.seek(2);
    seeker.seek(3);
    expect(sent).toEqual([1]);
    resolvers.shift()!();
    await Promise.resolve();
    await Promise.resolve();
    expect(shown).toEqual([1]);
    expect(sent).toEqual([1, 3]); // 2 was overtaken
    resolvers.shift()!();
    await Promise.resolve();
    await Promise.resolve();
    expect(shown).toEqual([1, 3]);
    expect(seeker.active).toBe(false);
  });

  it("retries a refused position after the delay onError asks for, with the newest one", async () => {
    vi.useFakeTimers();
    const sent: number[] = [];
    let fail = true;
    const shown: number[] = [];
    const seeker = new ReplaySeeker<number>(
      (t) => {
        sent.push(t);
        return fail ? Promise.reject(new Error("not connected")) : Promise.resolve(t);
      },
      (r) => shown.push(r),
      () => 700,
    );
    seeker.seek(0);
    await vi.advanceTimersByTimeAsync(0);
    seeker.seek(4); // while waiting to retry
    expect(sent).toEqual([0]);
    fail = false;
    await vi.advanceTimersByTimeAsync(700);
    expect(sent).toEqual([0, 4]);
    expect(shown).toEqual([4]);
    seeker.dispose();
  });
});

describe("ReplayClock", () => {
  it("plays at its speed from where it was and stops at the end", () => {
    let now = 0;
    const clock = new ReplayClock(10, () => now);
    clock.play(2);
    now = 1500;
    expect(clock.position()).toBeCloseTo(3.5);
    clock.setSpeed(2, 3.5);
    now = 2500;
    expect(clock.position()).toBeCloseTo(5.5);
    now = 10_000;
    expect(clock.position()).toBe(10);
    expect(clock.playing).toBe(false);
    clock.play(10); // at the end: from the start again
    now = 10_500;
    expect(clock.position()).toBeCloseTo(1);
    clock.pause();
    expect(clock.playing).toBe(false);
  });
});

describe("the 3D view's legend", () => {
  it("says what each device's view draws", () => {
    expect(viewLegend("prescribed_performance").join(" ")).toMatch(/bound/);
    expect(viewLegend("prescribed_performance").join(" ")).toMatch(/right side/);
    expect(viewLegend("stiffness_mapping").join(" ")).toMatch(/table top/);
    expect(viewLegend("stiffness_mapping").join(" ")).not.toMatch(/bound/);
    expect(viewLegend("tpi").join(" ")).toMatch(/exoskeleton link/);
  });
});
