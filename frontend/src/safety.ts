// The live page's safety line: the device's own status and the runtime's supervisor counts
// (GET /sessions/{id}/safety), in words and a level. Pure logic; the page polls and draws it.

import type { SafetyState } from "./types";

export type SafetyLevel = "ok" | "warn" | "stop";

export interface SafetyView {
  level: SafetyLevel;
  /** The device's state in a few words: what a therapist must know first. */
  device: string;
  /** The supervisor's counts and the links, one line. */
  details: string;
}

const DEVICE_WORDS: Record<string, string> = {
  active: "Device active",
  inactive: "Device inactive",
  protective_stop: "Device in protective stop",
  estop: "Device E-stopped",
  offline: "Device offline",
  unknown: "Device status unknown",
};

function count(n: number, one: string, many: string): string {
  return `${n} ${n === 1 ? one : many}`;
}

export function describeSafety(s: SafetyState): SafetyView {
  let level: SafetyLevel = "ok";
  let device = DEVICE_WORDS[s.device_status] ?? `Device ${s.device_status}`;
  if (s.device_status === "protective_stop" || s.device_status === "estop" || !s.device_online) level = "stop";
  else if (s.device_status !== "active") level = "warn";
  if (s.device_reason && level === "stop") device += `: ${s.device_reason}`;

  const parts: string[] = [];
  if (!s.runtime_online) {
    parts.push("control software offline");
    level = "stop";
  } else if (!s.runtime_answered) {
    parts.push("control software not answering");
    if (level === "ok") level = "warn";
  } else {
    parts.push(count(s.rate_limited, "tick slew-limited", "ticks slew-limited"));
    parts.push(count(s.saturated, "tick at the device's limits", "ticks at the device's limits"));
    if (s.states_missed) parts.push(count(s.states_missed, "device state missed", "device states missed"));
    if (s.backend_online === false) parts.push("the control software does not see this server");
    if (s.fault) {
      parts.push(`fault: ${s.fault}`);
      level = "stop";
    }
  }
  return { level, device, details: parts.join(" · ") };
}
