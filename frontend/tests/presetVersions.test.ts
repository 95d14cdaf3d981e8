import { describe, expect, it } from "vitest";
import { diffParams, historyOf, sameValue, sessionsByVersion } from "../src/presetVersions";
import type { ParamsSchema, PresetVersion, Session } from "../src/types";

const SCHEMA: ParamsSchema = {
  type: "object",
  properties: {
    R_a: { type: "number", default: 5, minimum: 0.1, maximum: 30, unit: "deg", title: "Active radius" },
    theta_max: { type: "number", default: 2.0943951, minimum: 0, maximum: 2.35619449, unit: "rad" },
    k_max: { type: "number", default: 119.49, minimum: 0, maximum: 500, unit: "N·m/rad" },
    K_d: { type: "array", default: [35, 10], minimum: 0.01, maximum: 1000, unit: "N·m", minItems: 2, maxItems: 2,
           "x-axes": ["x", "y"], items: { type: "number", minimum: 0.01, maximum: 1000 } },
    bilateral: { type: "boolean", default: true },
    forced_mode: { type: ["string", "null"], enum: [null, "robot_in_charge"], default: null },
  },
};

describe("diffParams: what a version changed", () => {
  it("lists only the changed parameters, old → new, in display units (radians in degrees)", () => {
    const prev = { R_a: 5, k_max: 80, theta_max: Math.PI / 2 };
    const next = { R_a: 8, k_max: 80, theta_max: Math.PI / 3 };
    expect(diffParams(prev, next, SCHEMA)).toEqual([
      { name: "R_a", label: "Active radius", before: "5°", after: "8°" },
      { name: "theta_max", label: "Theta max", before: "90°", after: "60°" },
    ]);
  });

  it("reads a left-out parameter as its default: leaving it out or giving the default is no change", () => {
    expect(diffParams({ R_a: 5 }, {}, SCHEMA)).toEqual([]);
    expect(diffParams({ k_max: 100 }, {}, SCHEMA)).toEqual([
      { name: "k_max", label: "k_max", before: "100 N·m/rad", after: "119.49 N·m/rad" },
    ]);
  });

  it("compares pairs per axis (one number stands for both), booleans and enums", () => {
    expect(diffParams({ K_d: 20 }, { K_d: [20, 20] }, SCHEMA)).toEqual([]);
    expect(diffParams({}, { K_d: [40, 10], bilateral: false, forced_mode: "robot_in_charge" }, SCHEMA)).toEqual([
      { name: "K_d", label: "K_d", before: "x 35, y 10 N·m", after: "x 40, y 10 N·m" },
      { name: "bilateral", label: "Bilateral", before: "true", after: "false" },
      { name: "forced_mode", label: "Forced mode", before: "—", after: "robot_in_charge" },
    ]);
  });

  it("compares the first version with the defaults", () => {
    expect(diffParams(null, { R_a: 7 }, SCHEMA).map((c) => [c.name, c.before, c.after])).toEqual([["R_a", "5°", "7°"]]);
  });

  it("keeps parameters the schema no longer has, after the others, as stored", () => {
    expect(diffParams({ old_gain: 2 }, { R_a: 6 }, SCHEMA)).toEqual([
      { name: "R_a", label: "Active radius", before: "5°", after: "6°" },
      { name: "old_gain", label: "old_gain", before: "2", after: "—" },
    ]);
  });

  it("without a schema shows the stored values", () => {
    expect(diffParams({ a: 1 }, { a: 2, b: "x" }, null)).toEqual([
      { name: "a", label: "a", before: "1", after: "2" },
      { name: "b", label: "b", before: "—", after: "x" },
    ]);
  });
});

describe("sameValue", () => {
  it("treats null and missing alike, and lists element by element", () => {
    expect(sameValue(null, undefined)).toBe(true);
    expect(sameValue(0, null)).toBe(false);
    expect(sameValue([1, 2], [1, 2])).toBe(true);
    expect(sameValue([1, 2], [1, 3])).toBe(false);
    expect(sameValue("a", "a")).toBe(true);
  });
});

const version = (n: number): PresetVersion => ({
  id: 10 + n, preset_id: 3, version: n, params: {}, note: "", created_by: "clinician", created_at: "2026-12-14T09:00:00Z",
});

describe("the history", () => {
  it("lists the versions newest first, each with the one before", () => {
    const h = historyOf([version(2), version(1), version(3)]);
    expect(h.map((x) => [x.version.version, x.previous?.version ?? null])).toEqual([[3, 2], [2, 1], [1, null]]);
  });

  it("groups a patient's sessions by the version of this preset they ran", () => {
    const s = (id: number, preset_id: number | null, preset_version: number | null) =>
      ({ id, preset_id, preset_version }) as Session;
    const by = sessionsByVersion([s(9, 3, 2), s(8, 4, 2), s(7, 3, 1), s(6, null, null), s(5, 3, 2)], 3);
    expect([...by.entries()].map(([v, list]) => [v, list.map((x) => x.id)])).toEqual([[2, [9, 5]], [1, [7]]]);
  });
});
