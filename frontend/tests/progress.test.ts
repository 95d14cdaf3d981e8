import { describe, expect, it } from "vitest";
import { jointNames, lighter, pointLabel, progressRows, progressView, valueText, xRange, yRange } from "../src/progress";
import type { ProgressSession, ProgressSummary } from "../src/types";

const DEG = Math.PI / 180;

function summary(over: Partial<ProgressSummary> = {}): ProgressSummary {
  return {
    mean_abs_error: [2 * DEG],
    mean_abs_error_xy: null,
    mean_stiffness: [12],
    mean_stiffness_ref: [10],
    patient_in_charge_share: 0.4,
    range_of_motion: [60 * DEG],
    ...over,
  };
}

function session(id: number, day: number, over: Partial<ProgressSession> = {}): ProgressSession {
  return {
    id,
    started_at: `2026-11-${String(day).padStart(2, "0")}T09:00:00`,
    stopped_at: null,
    duration_s: 65,
    status: "stopped",
    controller: "tpi",
    device_id: "pvsed-1",
    stiffness_unit: "N·m/rad",
    summary: summary(),
    ...over,
  };
}

const PPC = {
  controller: "prescribed_performance",
  device_id: "cable-arm-1",
  stiffness_unit: "N·m",
  summary: summary({
    mean_abs_error: [0.01, 0.02],
    mean_abs_error_xy: [0.004, 0.0065],
    mean_stiffness: [40, 42],
    mean_stiffness_ref: [35, 35],
    patient_in_charge_share: 0.1,
    range_of_motion: [20 * DEG, 45 * DEG],
  }),
};

function chart(view: ReturnType<typeof progressView>, testid: string) {
  const c = view.charts.find((k) => k.testid === testid);
  if (!c) throw new Error(`no ${testid}: ${view.charts.map((k) => k.testid).join(", ")}`);
  return c;
}

describe("progressView", () => {
  it("puts one point per session at its start, in time order, with the elbow's deviation in degrees", () => {
    const view = progressView([session(2, 5), session(1, 3, { summary: summary({ mean_abs_error: [4 * DEG] }) })]);
    expect(view.sessions.map((s) => s.id)).toEqual([1, 2]);
    expect(view.x).toEqual([Date.UTC(2026, 10, 3, 9) / 1000, Date.UTC(2026, 10, 5, 9) / 1000]); // zone-less: UTC
    const dev = chart(view, "progress-deviation-deg");
    expect(dev.unit).toBe("°");
    expect(dev.series).toHaveLength(1);
    expect(dev.series[0].label).toBe("TPI, elbow");
    expect(dev.series[0].values.map((v) => +v!.toFixed(6))).toEqual([4, 2]);
    expect(dev.sessionIds).toEqual([1, 2]);
    expect(view.charts.find((c) => c.testid === "progress-deviation-mm")).toBeUndefined(); // no 2-DOF session
  });

  it("gives 2-DOF sessions the handle's deviation in mm per axis, and keeps controllers apart with gaps", () => {
    const view = progressView([session(1, 1), session(2, 2, PPC), session(3, 3)]);
    const mm = chart(view, "progress-deviation-mm");
    expect(mm.series.map((s) => s.label)).toEqual(["Prescribed performance, x", "Prescribed performance, y"]);
    expect(mm.series[0].values).toEqual([null, 4, null]);
    expect(mm.series[1].values[1]).toBeCloseTo(6.5);
    expect(mm.series[1].hollow).toBe(true);
    expect(mm.sessionIds).toEqual([2]);
    const deg = chart(view, "progress-deviation-deg");
    expect(deg.series[0].values.map((v) => (v === null ? null : Math.round(v)))).toEqual([2, null, 2]);
    // each controller its own colour, in every chart
    const colours = new Map(view.controllers.map((c) => [c.name, c.color]));
    expect(colours.size).toBe(2);
    expect(colours.get("tpi")).not.toBe(colours.get("prescribed_performance"));
    expect(mm.series[0].color).toBe(colours.get("prescribed_performance"));
    expect(deg.series[0].color).toBe(colours.get("tpi"));
  });

  it("draws stiffness per controller in its unit: applied solid, reference dashed, per axis on 2-DOF", () => {
    const view = progressView([session(1, 1), session(2, 2, PPC)]);
    const tpi = chart(view, "progress-stiffness-tpi");
    expect(tpi.unit).toBe("N·m/rad");
    expect(tpi.series.map((s) => [s.label, s.values, !!s.dash])).toEqual([
      ["K (applied)", [12, null], false],
      ["K_d (reference)", [10, null], true],
    ]);
    const ppc = chart(view, "progress-stiffness-prescribed_performance");
    expect(ppc.unit).toBe("N·m");
    expect(ppc.series.map((s) => s.label)).toEqual(["K x (applied)", "K y (applied)", "K_d x (reference)", "K_d y (reference)"]);
    expect(ppc.series[1].values).toEqual([null, 42]);
    expect(ppc.series.map((s) => [s.hollow, s.color === ppc.series[0].color])).toEqual([
      [false, true],
      [false, false], // y: a lighter shade
      [true, true],
      [true, false],
    ]);
    expect(ppc.series[1].color).toBe(lighter(ppc.series[0].color));
  });

  it("shows patient-in-charge in % on a fixed 0–100 scale and the range of motion per joint in degrees", () => {
    const view = progressView([session(1, 1), session(2, 2, PPC)]);
    const pic = chart(view, "progress-pic");
    expect(pic.range).toEqual([0, 100]);
    expect(pic.series.map((s) => [s.label, s.values])).toEqual([
      ["TPI", [40, null]],
      ["Prescribed performance", [null, 10]],
    ]);
    const rom = chart(view, "progress-rom");
    expect(rom.series.map((s) => s.label)).toEqual(["TPI, elbow", "Prescribed performance, shoulder", "Prescribed performance, elbow"]);
    expect(rom.series.map((s) => s.values.map((v) => (v === null ? null : Math.round(v))))).toEqual([
      [60, null],
      [null, 20],
      [null, 45],
    ]);
  });

  it("leaves gaps for what was not measured and leaves out charts with nothing to show", () => {
    const view = progressView([
      session(1, 1, { summary: null, status: "faulted" }),
      session(2, 2, { summary: summary({ mean_abs_error: [null], mean_stiffness: [], mean_stiffness_ref: [], patient_in_charge_share: null }) }),
      session(3, 3, { started_at: "not a date" }),
    ]);
    expect(view.sessions.map((s) => s.id)).toEqual([1, 2]); // no start: no place on the time axis
    expect(view.charts.map((c) => c.testid)).toEqual(["progress-rom"]);
    expect(chart(view, "progress-rom").series[0].values.map((v) => v && Math.round(v))).toEqual([null, 60]);
    expect(progressView([]).charts).toEqual([]);
  });

  it("gives another controller a colour of its own and its own name", () => {
    const view = progressView([session(1, 1), session(2, 2, { controller: "new_law", stiffness_unit: "" })]);
    expect(view.controllers.map((c) => c.label)).toEqual(["TPI", "new_law"]);
    expect(new Set(view.controllers.map((c) => c.color)).size).toBe(2);
    expect(chart(view, "progress-stiffness-new_law").unit).toBe("");
  });
});

describe("ranges and labels", () => {
  it("pads the time axis, a single session by an hour either side", () => {
    expect(xRange([1000])).toEqual([1000 - 3600, 1000 + 3600]);
    const [lo, hi] = xRange([0, 100 * 86400]);
    expect(lo).toBeCloseTo(-5 * 86400);
    expect(hi).toBeCloseTo(105 * 86400);
  });

  it("starts the y axis at zero with room above the largest value", () => {
    expect(yRange([2, 5, null])).toEqual([0, 5.6]);
    expect(yRange([null])).toEqual([0, 1]);
    expect(yRange([0])).toEqual([0, 1]);
    expect(yRange([-2, 2])[0]).toBe(-2);
  });

  it("names joints, formats values and labels a point with its session", () => {
    expect(jointNames(1)).toEqual(["elbow"]);
    expect(jointNames(2)).toEqual(["shoulder", "elbow"]);
    expect(valueText(12.345, 1, "°")).toBe("12.3°");
    expect(valueText(4, 1, "mm")).toBe("4.0 mm");
    expect(valueText(null, 1, "mm")).toBe("—");
    expect(lighter("#000000", 0.5)).toBe("#808080");
    expect(lighter("not a colour")).toBe("not a colour");
    expect(pointLabel(session(12, 2))).toMatch(/^#12 · .*2026.* · TPI$/);
  });

  it("tabulates every session, in degrees or mm, with 'no summary' where there is none", () => {
    const rows = progressRows([session(1, 1), { ...session(2, 2), ...PPC }, session(3, 3, { summary: null, status: "faulted" })]);
    expect(rows[0][0]).toBe("#1");
    expect(rows[0].slice(2)).toEqual(["TPI", "pvsed-1", "1 min 05 s", "stopped", "2.0°", "40 %", "60.0°"]);
    expect(rows[1].slice(6)).toEqual(["4.0 / 6.5 mm", "10 %", "20.0 / 45.0°"]);
    expect(rows[2].slice(5)).toEqual(["faulted", "no summary", "—", "—"]);
  });
});
