import { describe, expect, it } from "vitest";
import { DERIVED_KEYS, deriveColumns, thresholdsFromParams } from "../src/charts";

describe("chart columns", () => {
  it("converts angles to degrees and computes the tracking error", () => {
    const cols: Record<string, number[]> = {
      theta_ref: [0, Math.PI / 2],
      theta: [0, Math.PI / 4],
      theta_compliant: [Math.PI, NaN],
      stiffness: [20, 30],
      tpi: [1, 0.5],
    };
    const d = deriveColumns(2, (n) => cols[n]);
    const get = (k: (typeof DERIVED_KEYS)[number]) => Array.from(d[DERIVED_KEYS.indexOf(k)]);
    expect(get("theta_ref_deg")[1]).toBeCloseTo(90);
    expect(get("theta_deg")[1]).toBeCloseTo(45);
    expect(get("theta_compliant_deg")[0]).toBeCloseTo(180);
    expect(Number.isNaN(get("theta_compliant_deg")[1])).toBe(true);
    expect(get("error_deg")[1]).toBeCloseTo(45);
    expect(get("stiffness")).toEqual([20, 30]);
    expect(get("tpi")).toEqual([1, 0.5]);
    expect(get("K_d").every(Number.isNaN)).toBe(true); // absent series → gaps
    expect(d).toHaveLength(DERIVED_KEYS.length);
  });

  it("reuses scratch arrays when they are large enough", () => {
    const scratch = Array.from({ length: DERIVED_KEYS.length }, () => new Float64Array(8));
    const d = deriveColumns(3, (n) => (n === "tpi" ? [0.1, 0.2, 0.3] : undefined), scratch);
    const tpi = d[DERIVED_KEYS.indexOf("tpi")];
    expect(tpi.buffer).toBe(scratch[DERIVED_KEYS.indexOf("tpi")].buffer);
    expect(Array.from(tpi)).toEqual([0.1, 0.2, 0.3]);
    const big = deriveColumns(20, () => undefined, scratch);
    expect(big[0].length).toBe(20);
  });

  it("reads R_a / R_p from the session parameters", () => {
    expect(thresholdsFromParams({ R_a_deg: 5, R_p_deg: 15 })).toEqual({ rA: 5, rP: 15, tpiLow: 0.1, tpiHigh: 0.9 });
    const rad = thresholdsFromParams({ R_a: Math.PI / 36 });
    expect(rad.rA).toBeCloseTo(5);
    expect(rad.rP).toBeUndefined();
    expect(thresholdsFromParams(null)).toEqual({ rA: undefined, rP: undefined, tpiLow: 0.1, tpiHigh: 0.9 });
    expect(thresholdsFromParams({ patient_threshold: 0.8, robot_threshold: 0.2 })).toMatchObject({ tpiLow: 0.2, tpiHigh: 0.8 });
  });
});
