import { describe, expect, it } from "vitest";
import {
  checkParam,
  checkParams,
  defaultText,
  describeBounds,
  displayParam,
  fieldsFromSchema,
  groupFields,
  groupOpenByDefault,
  humanize,
  isDefaultInput,
} from "../src/params";
import type { ParamsSchema } from "../src/types";

const TPI_SCHEMA: ParamsSchema = {
  type: "object",
  properties: {
    R_a_deg: { type: "number", default: 5, minimum: 0.1, maximum: 50, description: "Active region radius", unit: "deg" },
    R_p_deg: { type: "number", default: 15, minimum: 0.2, maximum: 100, unit: "deg", title: "Passive radius" },
    K_max: { type: "number", default: 119.49, minimum: 16.95, maximum: 119.49, unit: "N·m/rad" },
    theta_max: { type: "number", default: 2.0943951, minimum: 0, maximum: 2.35619449, unit: "rad" },
    window: { type: "integer", default: 100, minimum: 1, maximum: 1000 },
    bilateral: { type: "boolean", default: true },
    side: { type: "string", enum: ["left", "right"], default: "left" },
    gain: { type: "number", exclusiveMinimum: 0 },
  },
  required: ["R_a_deg"],
};

describe("fieldsFromSchema", () => {
  const fields = fieldsFromSchema(TPI_SCHEMA);
  const by = (n: string) => fields.find((f) => f.name === n)!;

  it("builds one field per property with label, unit, default and bounds", () => {
    expect(fields.map((f) => f.name)).toEqual(["R_a_deg", "R_p_deg", "K_max", "theta_max", "window", "bilateral", "side", "gain"]);
    expect(by("R_a_deg")).toMatchObject({
      kind: "number",
      label: "R_a",
      unit: "°",
      dataUnit: "deg",
      default: 5,
      minimum: 0.1,
      maximum: 50,
      required: true,
      description: "Active region radius",
    });
    expect(by("R_p_deg").label).toBe("Passive radius");
    expect(by("window")).toMatchObject({ kind: "integer", default: 100 });
    expect(by("bilateral")).toMatchObject({ kind: "boolean", default: true });
    expect(by("side")).toMatchObject({ kind: "enum", options: ["left", "right"], default: "left" });
    expect(by("gain")).toMatchObject({ exclusiveMinimum: 0, default: null });
  });

  it("shows radians as degrees", () => {
    expect(by("theta_max")).toMatchObject({ unit: "°", dataUnit: "rad", default: 120, minimum: 0, maximum: 135 });
  });

  it("copes with no schema", () => {
    expect(fieldsFromSchema(undefined)).toEqual([]);
    expect(fieldsFromSchema({})).toEqual([]);
  });

  it("humanizes names", () => {
    expect(humanize("stiffness_max")).toBe("Stiffness max");
    expect(humanize("R_p_deg")).toBe("R_p");
    expect(humanize("K_d_min")).toBe("K_d_min");
    expect(humanize("patient_threshold")).toBe("Patient threshold");
  });

  it("describes bounds", () => {
    expect(describeBounds(by("R_a_deg"))).toBe("0.1–50°");
    expect(describeBounds(by("theta_max"))).toBe("0–135°");
    expect(describeBounds(by("gain"))).toBe("above 0");
    expect(describeBounds(by("bilateral"))).toBe("");
  });
});

describe("checkParam", () => {
  const fields = fieldsFromSchema(TPI_SCHEMA);
  const by = (n: string) => fields.find((f) => f.name === n)!;

  it("accepts in-range values", () => {
    expect(checkParam(by("R_a_deg"), "7.5")).toEqual({ ok: true, value: 7.5 });
    expect(checkParam(by("R_a_deg"), "50")).toEqual({ ok: true, value: 50 });
    expect(checkParam(by("R_a_deg"), "7,5")).toEqual({ ok: true, value: 7.5 });
  });

  it("refuses out-of-range values naming the bound", () => {
    expect(checkParam(by("R_a_deg"), "60")).toEqual({ ok: false, error: "R_a must be at most 50° (maximum)." });
    expect(checkParam(by("R_a_deg"), "0")).toEqual({ ok: false, error: "R_a must be at least 0.1° (minimum)." });
    expect(checkParam(by("K_max"), "200")).toEqual({ ok: false, error: "K_max must be at most 119.49 N·m/rad (maximum)." });
    expect(checkParam(by("gain"), "0")).toEqual({ ok: false, error: "Gain must be greater than 0." });
    expect(checkParam(by("theta_max"), "140")).toEqual({ ok: false, error: "Theta max must be at most 135° (maximum)." });
  });

  it("refuses non-numbers, fractions for integers, missing required values", () => {
    expect(checkParam(by("R_a_deg"), "abc")).toMatchObject({ ok: false, error: "R_a must be a number." });
    expect(checkParam(by("window"), "2.5")).toMatchObject({ ok: false, error: "Window must be a whole number." });
    expect(checkParam(by("R_a_deg"), "  ")).toMatchObject({ ok: false, error: "R_a is required." });
    expect(checkParam(by("gain"), "")).toEqual({ ok: true, value: undefined, omit: true });
  });

  it("sends radians for degree inputs of rad parameters", () => {
    const r = checkParam(by("theta_max"), "90");
    expect(r.ok).toBe(true);
    expect((r as { value: number }).value).toBeCloseTo(Math.PI / 2, 10);
  });

  it("handles booleans and enums", () => {
    expect(checkParam(by("bilateral"), false)).toEqual({ ok: true, value: false });
    expect(checkParam(by("side"), "right")).toEqual({ ok: true, value: "right" });
    expect(checkParam(by("side"), "up")).toMatchObject({ ok: false });
  });

  it("checks a whole form", () => {
    const r = checkParams(fields, { R_a_deg: "5", R_p_deg: "500", K_max: "100", theta_max: "", window: "10", bilateral: true, side: "left", gain: "" });
    expect(r.errors).toEqual({ R_p_deg: "Passive radius must be at most 100° (maximum)." });
    expect(r.values).toEqual({ R_a_deg: 5, K_max: 100, window: 10, bilateral: true, side: "left" });
  });

  it("displays stored values in display units", () => {
    expect(displayParam(by("theta_max"), Math.PI / 2)).toBe("90°");
    expect(displayParam(by("K_max"), 50)).toBe("50 N·m/rad");
    expect(displayParam(undefined, 0.1 + 0.2)).toBe("0.3");
    expect(displayParam(undefined, true)).toBe("true");
    expect(displayParam(undefined, null)).toBe("—");
  });
});

describe("groups, nullable enums and sending only what changed", () => {
  const schema: ParamsSchema = {
    properties: {
      k1: { type: "number", default: 30, minimum: 0.01, maximum: 1000, unit: "1/s", "x-group": "advanced" },
      R_a_deg: { type: "number", default: 5, minimum: 0.1, maximum: 30, unit: "deg", "x-group": "therapy" },
      body_mass_kg: { type: "number", default: 70, minimum: 20, maximum: 250, unit: "kg", "x-group": "model" },
      forced_mode: {
        type: ["string", "null"],
        enum: [null, "patient_in_charge", "cooperation", "robot_in_charge"],
        default: null,
        "x-group": "therapy",
      },
      bilateral: { type: "boolean", default: true, "x-group": "therapy" },
      theta_max: { type: "number", default: 2.0943951, minimum: 0, maximum: 2.35619449, unit: "rad" },
    },
  };
  const fields = fieldsFromSchema(schema);
  const by = (n: string) => fields.find((f) => f.name === n)!;

  it("orders groups: main, therapy, advanced, model", () => {
    expect(groupFields(fields).map((g) => [g.group, g.fields.map((f) => f.name)])).toEqual([
      ["", ["theta_max"]],
      ["therapy", ["R_a_deg", "forced_mode", "bilateral"]],
      ["advanced", ["k1"]],
      ["model", ["body_mass_kg"]],
    ]);
    expect(groupOpenByDefault("therapy", 3)).toBe(true);
    expect(groupOpenByDefault("advanced", 3)).toBe(false);
    expect(groupOpenByDefault("advanced", 1)).toBe(true);
  });

  it("treats null in an enum as the empty choice", () => {
    const f = by("forced_mode");
    expect(f.kind).toBe("enum");
    expect(f.default).toBeNull();
    expect(defaultText(f)).toBe("");
    expect(checkParam(f, "")).toEqual({ ok: true, value: null });
    expect(checkParam(f, "cooperation")).toEqual({ ok: true, value: "cooperation" });
    expect(checkParam(f, "null")).toMatchObject({ ok: false, error: "Forced mode must be one of: patient_in_charge, cooperation, robot_in_charge." });
  });

  it("knows when an input is still the default", () => {
    expect(isDefaultInput(by("k1"), "30")).toBe(true);
    expect(isDefaultInput(by("k1"), " 30.0 ")).toBe(true);
    expect(isDefaultInput(by("k1"), "31")).toBe(false);
    expect(isDefaultInput(by("k1"), "")).toBe(false);
    expect(isDefaultInput(by("theta_max"), "120")).toBe(true); // shown in degrees
    expect(isDefaultInput(by("bilateral"), true)).toBe(true);
    expect(isDefaultInput(by("forced_mode"), "")).toBe(true);
    expect(isDefaultInput(by("forced_mode"), "robot_in_charge")).toBe(false);
  });

  it("sends only changed values (model parameters stay with the patient's record)", () => {
    const raw = {
      k1: "30",
      R_a_deg: "8",
      body_mass_kg: "70",
      forced_mode: "robot_in_charge",
      bilateral: true,
      theta_max: "120",
    };
    expect(checkParams(fields, raw, { onlyChanged: true })).toEqual({
      values: { R_a_deg: 8, forced_mode: "robot_in_charge" },
      errors: {},
    });
    const all = checkParams(fields, raw);
    expect(Object.keys(all.values).sort()).toEqual(["R_a_deg", "bilateral", "body_mass_kg", "forced_mode", "k1", "theta_max"]);
  });
});
