import { describe, expect, it } from "vitest";
import { checkParam, fieldsFromSchema, type ParamRaw } from "../src/params";
import { inputText, MAY_EDIT_PRESETS, presetInputs, presetLabel, sameInput, sendsParam, versionLine } from "../src/presets";
import type { ParamsSchema, Preset } from "../src/types";

const SCHEMA: ParamsSchema = {
  type: "object",
  properties: {
    R_a: { type: "number", default: 5, minimum: 0.1, maximum: 30, unit: "deg" },
    theta_max: { type: "number", default: 2.0943951, minimum: 0, maximum: 2.35619449, unit: "rad" },
    K_d: { type: "array", default: [35, 10], minimum: 0.01, maximum: 1000, unit: "N·m", minItems: 2, maxItems: 2,
           "x-axes": ["x", "y"], items: { type: "number", minimum: 0.01, maximum: 1000 } },
    bilateral: { type: "boolean", default: true },
    forced_mode: { type: ["string", "null"], enum: [null, "robot_in_charge"], default: null },
  },
};
const fields = fieldsFromSchema(SCHEMA);
const by = (n: string) => fields.find((f) => f.name === n)!;

const preset = (params: Record<string, unknown>): Preset => ({
  id: 3, patient_id: 1, name: "Gentle start", controller: "tpi", archived: false, created_by: "clinician",
  created_at: "2026-12-14T09:00:00Z", version_count: 2,
  latest: { id: 7, preset_id: 3, version: 2, params, note: "wider range", created_by: "clinician",
            created_at: "2026-12-14T10:00:00Z" },
});

describe("a preset's values in the form", () => {
  it("shows stored values in display units (radians in degrees), pairs per axis", () => {
    expect(inputText(by("R_a"), 8)).toBe("8");
    expect(inputText(by("theta_max"), Math.PI / 2)).toBe("90");
    expect(inputText(by("K_d"), [40, 12.5])).toEqual(["40", "12.5"]);
    expect(inputText(by("K_d"), 20)).toEqual(["20", "20"]); // one number: both axes
    expect(inputText(by("bilateral"), false)).toBe(false);
    expect(inputText(by("forced_mode"), null)).toBe("");
  });

  it("fills every field: the preset's values, the defaults for the others", () => {
    const inputs = presetInputs(fields, { R_a: 8, bilateral: false });
    expect(inputs).toEqual({ R_a: "8", theta_max: "120", K_d: ["35", "10"], bilateral: false, forced_mode: "" });
  });

  it("reads back as the stored values (up to the display's rounding)", () => {
    const r = checkParam(by("theta_max"), inputText(by("theta_max"), 1.2345));
    expect(r.ok && (r.value as number)).toBeCloseTo(1.2345, 6);
    const pair = checkParam(by("K_d"), inputText(by("K_d"), [40, 12.5]));
    expect(pair.ok && pair.value).toEqual([40, 12.5]);
  });
});

describe("what a session from a preset sends", () => {
  const params = { R_a: 8, theta_max: 1.5, K_d: [40, 12] };

  it("sends nothing for values left as the preset has them", () => {
    const inputs = presetInputs(fields, params);
    expect(fields.filter((f) => sendsParam(f, inputs[f.name], params)).map((f) => f.name)).toEqual([]);
  });

  it("sends what differs from the preset's version, including a value put back to its default", () => {
    const inputs: Record<string, ParamRaw> = { ...presetInputs(fields, params), R_a: "5", K_d: ["40", "13"], bilateral: false };
    expect(fields.filter((f) => sendsParam(f, inputs[f.name], params)).map((f) => f.name)).toEqual(["R_a", "K_d", "bilateral"]);
  });

  it("without a preset sends what is not the default", () => {
    const inputs: Record<string, ParamRaw> = { ...presetInputs(fields, {}), R_a: "8" };
    expect(fields.filter((f) => sendsParam(f, inputs[f.name], null)).map((f) => f.name)).toEqual(["R_a"]);
  });

  it("compares inputs as numbers where the field is a number", () => {
    expect(sameInput(by("R_a"), "8", " 8.0 ")).toBe(true);
    expect(sameInput(by("R_a"), "8", "8.5")).toBe(false);
    expect(sameInput(by("R_a"), "", "0")).toBe(false);
    expect(sameInput(by("K_d"), ["20", "20"], "20")).toBe(true);
    expect(sameInput(by("forced_mode"), "", "")).toBe(true);
    expect(sameInput(by("bilateral"), true, false)).toBe(false);
  });
});

describe("the picker's text", () => {
  it("names the preset and its newest version", () => {
    const p = preset({});
    expect(presetLabel(p)).toBe("Gentle start — v2");
    expect(versionLine(p, () => "14 Dec")).toBe("version 2 · saved 14 Dec by clinician · wider range");
    expect(versionLine({ ...p, latest: { ...p.latest, note: "" } }, () => "14 Dec")).toBe("version 2 · saved 14 Dec by clinician");
  });

  it("offers changes to admins and clinicians only", () => {
    expect([...MAY_EDIT_PRESETS].sort()).toEqual(["admin", "clinician"]);
  });
});
