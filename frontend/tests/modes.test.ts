import { describe, expect, it } from "vitest";
import { computeModeSegments, layoutModeBand, modeByKey, modeInfo, modeShares, MODES } from "../src/modes";

describe("modes", () => {
  it("names and colours the three modes", () => {
    expect(modeInfo(0)).toMatchObject({ key: "patient_in_charge", label: "Patient in charge" });
    expect(modeInfo(1)).toMatchObject({ key: "cooperation" });
    expect(modeInfo(2)).toMatchObject({ key: "robot_in_charge" });
    expect(modeInfo(1.0000001).key).toBe("cooperation");
    expect(modeInfo(NaN).key).toBe("unknown");
    expect(modeInfo(7).key).toBe("unknown");
    expect(modeByKey("robot_in_charge").value).toBe(2);
    expect(modeByKey(0).key).toBe("patient_in_charge");
    expect(new Set(MODES.map((m) => m.color)).size).toBe(3);
  });
});

describe("computeModeSegments", () => {
  it("merges runs and makes consecutive segments touch", () => {
    const t = [0, 1, 2, 3, 4, 5, 6];
    const m = [0, 0, 1, 1, 1, 2, 0];
    expect(computeModeSegments(t, m)).toEqual([
      { mode: 0, start: 0, end: 2 },
      { mode: 1, start: 2, end: 5 },
      { mode: 2, start: 5, end: 6 },
      { mode: 0, start: 6, end: 6 },
    ]);
  });

  it("lets missing values continue the current mode", () => {
    const t = [0, 1, 2, 3];
    expect(computeModeSegments(t, [NaN, 1, NaN, 1])).toEqual([{ mode: 1, start: 1, end: 3 }]);
    expect(computeModeSegments([], [])).toEqual([]);
  });
});

describe("layoutModeBand", () => {
  const segs = [
    { mode: 0, start: 0, end: 10 },
    { mode: 1, start: 10, end: 12 },
    { mode: 2, start: 12, end: 20 },
  ];

  it("places blocks in pixels and labels each transition", () => {
    const blocks = layoutModeBand(segs, 0, 20, 1000);
    expect(blocks.map((b) => [b.mode.key, Math.round(b.left), Math.round(b.width), b.transition])).toEqual([
      ["patient_in_charge", 0, 500, false],
      ["cooperation", 500, 100, true],
      ["robot_in_charge", 600, 400, true],
    ]);
    expect(blocks.map((b) => b.label)).toEqual(["Patient in charge", "Cooperation", "Robot in charge"]);
  });

  it("uses the short label, then none, when a block is narrow", () => {
    const blocks = layoutModeBand(segs, 0, 20, 200);
    expect(blocks[1].width).toBeCloseTo(20);
    expect(blocks[1].label).toBe("");
    const mid = layoutModeBand(segs, 0, 20, 600); // cooperation 60 px wide
    expect(mid[1].label).toBe("Coop.");
  });

  it("clips to the visible window (live rolling view)", () => {
    const blocks = layoutModeBand(segs, 11, 20, 900);
    expect(blocks.map((b) => b.mode.key)).toEqual(["cooperation", "robot_in_charge"]);
    expect(blocks[0].left).toBe(0);
    expect(blocks[0].transition).toBe(false); // its change happened before the view
    expect(blocks[1].left).toBeCloseTo(100);
    expect(blocks[1].transition).toBe(true);
  });

  it("returns nothing for an empty view", () => {
    expect(layoutModeBand(segs, 5, 5, 100)).toEqual([]);
    expect(layoutModeBand(segs, 0, 10, 0)).toEqual([]);
  });
});

describe("modeShares", () => {
  it("gives the fraction of time per mode", () => {
    const s = modeShares([
      { mode: 0, start: 0, end: 5 },
      { mode: 1, start: 5, end: 8 },
      { mode: 0, start: 8, end: 10 },
    ]);
    expect(s.get(0)).toBeCloseTo(0.7);
    expect(s.get(1)).toBeCloseTo(0.3);
    expect(s.has(2)).toBe(false);
  });
});
