import { describe, expect, it } from "vitest";
import { summaryRows } from "../src/summary";

describe("summaryRows", () => {
  it("shows angles in degrees, stiffness in the controller's column unit and shares in percent", () => {
    const ctl = { name: "tpi", title: "TPI", device_kinds: ["pvsed"], params_schema: { properties: {} },
      columns: [{ name: "stiffness_0", unit: "N·m/rad" }, { name: "stiffness_ref_0", unit: "N·m/rad" }] };
    const rows = Object.fromEntries(summaryRows({
      mean_abs_error: [Math.PI / 180], range_of_motion: [Math.PI / 2], mean_stiffness: [20.5],
      mean_stiffness_ref: [null], patient_in_charge_share: 0.25, mean_tpi: 0.8,
    }, ctl as never));
    expect(rows["Mean tracking error"]).toBe("1.0 °");
    expect(rows["Range of motion"]).toBe("90.0 °");
    expect(rows["Mean applied stiffness"]).toBe("20.50 N·m/rad");
    expect(rows["Mean reference stiffness (K_d)"]).toBe("—");
    expect(rows["Share in patient-in-charge"]).toBe("25.0 %");
    expect(rows["Mean TPI"]).toBe("0.80");
  });

  it("says when the prescribed-performance error stayed inside its bound", () => {
    const rows = Object.fromEntries(summaryRows({ max_bound_violation: -0.002, mean_abs_error_xy: [0.0021, 0.003] }, null));
    expect(rows["Largest bound excess"]).toBe("none: the error stayed inside");
    expect(rows["Mean handle error x / y"]).toBe("2.1 / 3.0 mm");
  });
});
