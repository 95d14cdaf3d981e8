import { describe, expect, it } from "vitest";
import {
  auditApiQuery,
  auditFiltersFromQuery,
  auditFiltersToQuery,
  deviceState,
  diffRows,
  diffSummary,
  EMPTY_AUDIT_FILTERS,
  entityHref,
  formatValue,
  isAdmin,
  isLocked,
  parseDay,
  registerPrefill,
  type AuditFilters,
} from "../src/admin";
import type { Device } from "../src/types";
import { formatDateTime } from "../src/units";

describe("roles and lockouts", () => {
  it("knows an administrator", () => {
    expect(isAdmin({ role: "admin" })).toBe(true);
    expect(isAdmin({ role: "clinician" })).toBe(false);
    expect(isAdmin(null)).toBe(false);
  });
  it("reads a lockout as over once its time has passed (naive times are UTC)", () => {
    const now = Date.parse("2024-05-01T10:00:00Z");
    expect(isLocked({ locked_until: "2024-05-01T10:15:00" }, now)).toBe(true);
    expect(isLocked({ locked_until: "2024-05-01T09:59:59Z" }, now)).toBe(false);
    expect(isLocked({ locked_until: null }, now)).toBe(false);
  });
});

describe("devices", () => {
  const bus: Device = {
    device_id: "pvsed-9", kind: "pvsed", registered: false, name: "", location: "", serial_number: "", notes: "",
    retired: false, online: true, status: "active", info: { description: "PVSED simulator" },
  };
  it("tells registered, retired and bus-only devices apart", () => {
    expect(deviceState(bus)).toBe("unregistered");
    expect(deviceState({ registered: true, retired: false })).toBe("registered");
    expect(deviceState({ registered: true, retired: true })).toBe("retired");
  });
  it("prefills the register form with what the bus says", () => {
    expect(registerPrefill(bus)).toEqual({
      device_id: "pvsed-9", kind: "pvsed", name: "PVSED simulator", location: "", serial_number: "", notes: "",
    });
    expect(registerPrefill({ ...bus, info: null }).name).toBe("");
  });
});

describe("audit filters ↔ URL query", () => {
  const full: AuditFilters = {
    action: "user.", user: "3", entity: "user", entityId: "7", from: "2024-05-01", to: "2024-05-31", offset: 50,
  };
  it("round-trips through the page's query", () => {
    const q = auditFiltersToQuery(full);
    expect(q.toString()).toBe("action=user.&user=3&entity=user&entity_id=7&from=2024-05-01&to=2024-05-31&offset=50");
    expect(auditFiltersFromQuery(q)).toEqual(full);
  });
  it("leaves empty filters out of the query", () => {
    expect(auditFiltersToQuery(EMPTY_AUDIT_FILTERS).toString()).toBe("");
    expect(auditFiltersToQuery({ ...EMPTY_AUDIT_FILTERS, action: "  session. " }).toString()).toBe("action=session.");
  });
  it("drops malformed values from a hand-edited address", () => {
    const f = auditFiltersFromQuery(new URLSearchParams("user=bob&from=2024-02-30&to=yesterday&offset=-5&action=%20x%20"));
    expect(f).toEqual({ ...EMPTY_AUDIT_FILTERS, action: "x" });
    expect(auditFiltersFromQuery(new URLSearchParams("offset=2.5")).offset).toBe(0);
  });
  it("validates calendar days", () => {
    expect(parseDay("2024-02-29")?.getDate()).toBe(29);
    expect(parseDay("2023-02-29")).toBeNull();
    expect(parseDay("2024-5-1")).toBeNull();
  });
});

describe("audit filters → API query", () => {
  it("turns local days into zoned instants, the last day included", () => {
    const q = auditApiQuery({ ...EMPTY_AUDIT_FILTERS, from: "2024-05-01", to: "2024-05-31" }, 50);
    expect(q.since).toBe(new Date(2024, 4, 1).toISOString());
    expect(q.until).toBe(new Date(2024, 5, 1).toISOString()); // exclusive: the midnight after May 31
    expect(String(q.since)).toMatch(/Z$/);
  });
  it("names the API's parameters and leaves empty ones out", () => {
    expect(auditApiQuery({ ...EMPTY_AUDIT_FILTERS, action: "user.", user: "3", entityId: "x1", offset: 100 }, 25)).toEqual({
      action: "user.", user_id: "3", entity: undefined, entity_id: "x1", since: undefined, until: undefined, offset: 100, limit: 25,
    });
    expect(auditApiQuery(EMPTY_AUDIT_FILTERS, 50).offset).toBeUndefined();
  });
});

describe("before → after", () => {
  it("formats values compactly", () => {
    expect(formatValue("therapist")).toBe("therapist");
    expect(formatValue("")).toBe("“”");
    expect(formatValue(null)).toBe("—");
    expect(formatValue(false)).toBe("false");
    expect(formatValue({ a: [1, 2] })).toBe('{"a":[1,2]}');
    // instants (e.g. a lockout's end) in local time, not as ISO text
    expect(formatValue("2026-12-13T17:28:51.030674Z")).toBe(formatDateTime("2026-12-13T17:28:51.030674Z"));
    expect(formatValue("2026-12-13T17:28:51")).not.toContain("T17");
    expect(formatValue("2026-12-13 is a date")).toBe("2026-12-13 is a date");
  });
  it("lists an update's fields in the server's order, then the ones only before had", () => {
    expect(diffRows({ role: "clinician", gone: 1 }, { role: "therapist", is_active: false })).toEqual([
      { key: "role", before: "clinician", after: "therapist" },
      { key: "is_active", before: null, after: "false" },
      { key: "gone", before: "1", after: null },
    ]);
    expect(diffRows(null, null)).toEqual([]);
  });
  it("summarises a change on one line, cut to length", () => {
    expect(diffSummary({ before: { role: "clinician" }, after: { role: "therapist" } })).toBe("role: clinician → therapist");
    expect(diffSummary({ before: null, after: { username: "bob", role: "clinician" } })).toBe("username: bob; role: clinician");
    expect(diffSummary({ before: { locked_until: "x" }, after: null })).toBe("locked_until: x → (removed)");
    const long = diffSummary({ before: null, after: { notes: "n".repeat(200) } }, 40);
    expect(long).toHaveLength(40);
    expect(long.endsWith("…")).toBe(true);
  });
  it("links entities the dashboard has pages for", () => {
    expect(entityHref("patient", "4")).toBe("/patients/4");
    expect(entityHref("session", "12")).toBe("/sessions/12");
    expect(entityHref("device", "pvsed-1")).toBeNull();
    expect(entityHref("user", "3")).toBeNull();
  });
});
