import { describe, expect, it } from "vitest";
import { describeSafety } from "../src/safety";
import type { SafetyState } from "../src/types";

const running: SafetyState = {
  device_online: true, device_status: "active", device_reason: "", runtime_online: true, runtime_answered: true,
  runtime_state: "running", backend_online: true, supervision: "remote", rate_limited: 0, saturated: 12,
  states_missed: 0, fault: "",
};

describe("the live page's safety line", () => {
  it("a running session on an active device is ok, with the supervisor's counts", () => {
    expect(describeSafety(running)).toEqual({
      level: "ok", device: "Device active", details: "0 ticks slew-limited · 12 ticks at the device's limits",
    });
    expect(describeSafety({ ...running, rate_limited: 1, states_missed: 1 }).details)
      .toBe("1 tick slew-limited · 12 ticks at the device's limits · 1 device state missed");
  });

  it("a stopped or vanished device is a stop, with its reason", () => {
    const stopped = describeSafety({ ...running, device_status: "protective_stop", device_reason: "watchdog: 20 periods without a command" });
    expect(stopped.level).toBe("stop");
    expect(stopped.device).toBe("Device in protective stop: watchdog: 20 periods without a command");
    expect(describeSafety({ ...running, device_status: "estop" }).device).toBe("Device E-stopped");
    expect(describeSafety({ ...running, device_online: false, device_status: "offline" }).level).toBe("stop");
  });

  it("the control software offline is a stop; not answering is a warning; its fault is a stop", () => {
    expect(describeSafety({ ...running, runtime_online: false })).toMatchObject({ level: "stop", details: "control software offline" });
    expect(describeSafety({ ...running, runtime_answered: false })).toMatchObject({ level: "warn", details: "control software not answering" });
    expect(describeSafety({ ...running, fault: "NaN in the command" })).toMatchObject({ level: "stop" });
    expect(describeSafety({ ...running, fault: "NaN in the command" }).details).toContain("fault: NaN in the command");
    expect(describeSafety({ ...running, backend_online: false }).details).toContain("does not see this server");
  });
});
