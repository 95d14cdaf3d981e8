import { describe, expect, it } from "vitest";
import {
  arrayRadToDeg,
  degToRad,
  fmt,
  formatDuration,
  formatSessionTime,
  parseTimestamp,
  radToDeg,
  sessionDurationSeconds,
} from "../src/units";

describe("degree conversion", () => {
  it("converts radians to degrees and back", () => {
    expect(radToDeg(Math.PI)).toBeCloseTo(180);
    expect(radToDeg(Math.PI / 2)).toBeCloseTo(90);
    expect(radToDeg(-0.0872664626)).toBeCloseTo(-5, 6);
    expect(degToRad(180)).toBeCloseTo(Math.PI);
    expect(radToDeg(degToRad(37.5))).toBeCloseTo(37.5, 10);
  });
  it("turns non-finite samples into gaps", () => {
    expect(arrayRadToDeg([0, Math.PI, NaN, Infinity, null])).toEqual([0, 180, null, null, null]);
  });
});

describe("formatting", () => {
  it("formats numbers and missing values", () => {
    expect(fmt(1.234)).toBe("1.2");
    expect(fmt(1.236, 2)).toBe("1.24");
    expect(fmt(NaN)).toBe("—");
    expect(fmt(null)).toBe("—");
  });
  it("formats time into a session", () => {
    expect(formatSessionTime(12.34)).toBe("12.3 s");
    expect(formatSessionTime(125.3)).toBe("2:05.3");
    expect(formatSessionTime(3725)).toBe("1:02:05");
    expect(formatSessionTime(-0.5)).toBe("−0.5 s");
    expect(formatSessionTime(null)).toBe("—");
  });
  it("formats durations", () => {
    expect(formatDuration(12.7)).toBe("12 s");
    expect(formatDuration(185)).toBe("3 min 05 s");
    expect(formatDuration(3720)).toBe("1 h 02 min");
    expect(formatDuration(null)).toBe("—");
    expect(formatDuration(-1)).toBe("—");
  });
  it("reads naive timestamps as UTC", () => {
    expect(parseTimestamp("2024-05-01T10:00:00")!.toISOString()).toBe("2024-05-01T10:00:00.000Z");
    expect(parseTimestamp("2024-05-01T10:00:00+02:00")!.toISOString()).toBe("2024-05-01T08:00:00.000Z");
    expect(parseTimestamp("2024-05-01T10:00:00.5Z")!.toISOString()).toBe("2024-05-01T10:00:00.500Z");
    expect(parseTimestamp("garbage")).toBeNull();
    expect(parseTimestamp(null)).toBeNull();
  });
  it("computes session durations, running ones up to now", () => {
    expect(sessionDurationSeconds("2024-05-01T10:00:00Z", "2024-05-01T10:30:00Z")).toBe(1800);
    expect(sessionDurationSeconds("2024-05-01T10:00:00Z", null, new Date("2024-05-01T10:00:42Z"))).toBe(42);
    expect(sessionDurationSeconds(null, null)).toBeNull();
  });
});
