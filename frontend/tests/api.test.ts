import { describe, expect, it, vi } from "vitest";
import {
  ApiClient,
  ApiError,
  buildQuery,
  describeError,
  memoryTokenStore,
  NETWORK_ERROR,
  parseErrorBody,
  renewDelayMs,
  tokenExpiryMs,
} from "../src/api";

type Call = { url: string; init: RequestInit };

function fakeFetch(responses: Array<{ status: number; body?: unknown; raw?: string } | Error>) {
  const calls: Call[] = [];
  const fn = vi.fn(async (url: string, init: RequestInit) => {
    calls.push({ url, init });
    const r = responses.shift();
    if (!r) throw new Error("no more responses");
    if (r instanceof Error) throw r;
    const text = r.raw ?? (r.body === undefined ? "" : JSON.stringify(r.body));
    return new Response(text, { status: r.status, headers: { "Content-Type": "application/json" } });
  });
  return { fn: fn as unknown as typeof fetch, calls };
}

describe("parseErrorBody", () => {
  it("takes a string detail as the message", () => {
    expect(parseErrorBody(401, { detail: "Incorrect username or password" })).toEqual({
      message: "Incorrect username or password",
      fieldErrors: [],
    });
  });

  it("turns a FastAPI 422 list into field errors without the body/query root", () => {
    const r = parseErrorBody(422, {
      detail: [
        { loc: ["body", "params", "R_a"], msg: "Input should be less than or equal to 50", type: "x" },
        { loc: ["body", "patient_id"], msg: "Field required", type: "missing" },
      ],
    });
    expect(r.fieldErrors).toEqual([
      { path: ["params", "R_a"], field: "R_a", message: "Input should be less than or equal to 50" },
      { path: ["patient_id"], field: "patient_id", message: "Field required" },
    ]);
    expect(r.message).toBe("params.R_a: Input should be less than or equal to 50; patient_id: Field required");
  });

  it("also reads a flattened error list beside a string detail", () => {
    const r = parseErrorBody(422, {
      detail: "notes: Input should be a valid string",
      errors: [
        { field: "notes", message: "Input should be a valid string", type: "string_type" },
        { field: "params.R_a", message: "must be at most 50" },
      ],
    });
    expect(r.message).toBe("notes: Input should be a valid string");
    expect(r.fieldErrors).toEqual([
      { path: ["notes"], field: "notes", message: "Input should be a valid string" },
      { path: ["params", "R_a"], field: "R_a", message: "must be at most 50" },
    ]);
  });

  it("uses the last string element of a loc with indexes", () => {
    const r = parseErrorBody(422, { detail: [{ loc: ["body", "items", 2, "code"], msg: "bad" }] });
    expect(r.fieldErrors[0].field).toBe("code");
  });

  it("falls back to a status message for empty or foreign bodies", () => {
    expect(parseErrorBody(504, null).message).toBe("The device runtime did not answer in time");
    expect(parseErrorBody(500, "<html>oops</html>").message).toBe("<html>oops</html>");
    expect(parseErrorBody(503, { detail: [] }).message).toBe("The service is temporarily unavailable");
    expect(parseErrorBody(418, {}).message).toBe("The request failed (HTTP 418)");
  });
});

describe("describeError", () => {
  it("says what went wrong and what to do next", () => {
    expect(describeError(new ApiError(409, "Device pvsed-1 is busy"))).toBe(
      "Device pvsed-1 is busy. Reload to see the current state, then try again.",
    );
    expect(describeError(new ApiError(409, "Device busy."), { 409: "Choose another device." })).toBe(
      "Device busy. Choose another device.",
    );
    expect(describeError(new ApiError(NETWORK_ERROR, "The server could not be reached"))).toMatch(
      /could not be reached\. Check that the backend is running/,
    );
    expect(describeError(new Error("boom"))).toMatch(/Something went wrong: boom/);
  });
});

describe("buildQuery", () => {
  it("skips empty values and encodes the rest", () => {
    expect(buildQuery({ q: "a b", offset: 0, limit: 50, status: "", x: undefined, y: null })).toBe("?q=a+b&offset=0&limit=50");
    expect(buildQuery({})).toBe("");
    expect(buildQuery(undefined)).toBe("");
  });
});

/** A JWT-shaped token (unsigned: only its payload is read here). */
function jwtWith(payload: object): string {
  const b64 = btoa(JSON.stringify(payload)).replace(/\+/g, "-").replace(/\//g, "_").replace(/=+$/, "");
  return `e30.${b64}.sig`;
}

describe("token renewal", () => {
  it("reads the expiry of a JWT", () => {
    expect(tokenExpiryMs(jwtWith({ sub: "1", exp: 1_800_000_000 }))).toBe(1_800_000_000_000);
    expect(tokenExpiryMs("garbage")).toBeNull();
    expect(tokenExpiryMs(jwtWith({ sub: "1" }))).toBeNull();
    expect(tokenExpiryMs("a.!!!.c")).toBeNull();
  });

  it("renews halfway to the expiry, never sooner than in 5 s", () => {
    const now = 1_000_000_000_000;
    expect(renewDelayMs(jwtWith({ exp: now / 1000 + 1800 }), now)).toBe(900_000);
    expect(renewDelayMs(jwtWith({ exp: now / 1000 + 2 }), now)).toBe(5_000);
    expect(renewDelayMs(jwtWith({ exp: now / 1000 - 60 }), now)).toBe(5_000);
    expect(renewDelayMs("garbage", now)).toBeNull();
  });

  it("refresh swaps the stored token; logout signs it out on the server and forgets it", async () => {
    const { fn, calls } = fakeFetch([
      { status: 200, body: { access_token: "fresh", token_type: "bearer", expires_in: 1800 } },
      { status: 204 },
    ]);
    const tokens = memoryTokenStore("old");
    const api = new ApiClient({ tokens, fetch: fn });
    await api.refresh();
    expect(calls[0].url).toBe("/api/v1/auth/refresh");
    expect((calls[0].init.headers as Record<string, string>)["Authorization"]).toBe("Bearer old");
    expect(tokens.get()).toBe("fresh");
    await api.logout();
    expect(calls[1].url).toBe("/api/v1/auth/logout");
    expect(calls[1].init.method).toBe("POST");
    expect((calls[1].init.headers as Record<string, string>)["Authorization"]).toBe("Bearer fresh");
    expect(tokens.get()).toBeNull();
  });

  it("logout forgets the token even when the server is out of reach", async () => {
    const { fn } = fakeFetch([new TypeError("Failed to fetch")]);
    const tokens = memoryTokenStore("tok");
    await new ApiClient({ tokens, fetch: fn }).logout();
    expect(tokens.get()).toBeNull();
  });
});

describe("ApiClient", () => {
  it("logs in with an OAuth2 password form and stores the token", async () => {
    const { fn, calls } = fakeFetch([{ status: 200, body: { access_token: "tok123", token_type: "bearer" } }]);
    const tokens = memoryTokenStore();
    const api = new ApiClient({ tokens, fetch: fn });
    await api.login("anna", "s3cret&x");
    expect(calls[0].url).toBe("/api/v1/auth/login");
    expect(calls[0].init.method).toBe("POST");
    const headers = calls[0].init.headers as Record<string, string>;
    expect(headers["Content-Type"]).toBe("application/x-www-form-urlencoded");
    expect(headers["Authorization"]).toBeUndefined();
    expect(new URLSearchParams(calls[0].init.body as string).get("password")).toBe("s3cret&x");
    expect(tokens.get()).toBe("tok123");
  });

  it("reports wrong credentials without treating them as an expired login", async () => {
    const { fn } = fakeFetch([{ status: 401, body: { detail: "Incorrect username or password" } }]);
    const onUnauthorized = vi.fn();
    const api = new ApiClient({ tokens: memoryTokenStore(), fetch: fn, onUnauthorized });
    const err = await api.login("a", "b").catch((e) => e);
    expect(err).toBeInstanceOf(ApiError);
    expect(err.status).toBe(401);
    expect(err.message).toBe("Incorrect username or password");
    expect(onUnauthorized).not.toHaveBeenCalled();
  });

  it("sends the bearer token and JSON bodies", async () => {
    const { fn, calls } = fakeFetch([{ status: 201, body: { id: 7 } }]);
    const api = new ApiClient({ tokens: memoryTokenStore("abc"), fetch: fn });
    await api.createSession({ patient_id: 1, device_id: "pvsed-1", controller: "tpi", params: { R_a: 5 } });
    const headers = calls[0].init.headers as Record<string, string>;
    expect(headers["Authorization"]).toBe("Bearer abc");
    expect(headers["Content-Type"]).toBe("application/json");
    expect(JSON.parse(calls[0].init.body as string)).toEqual({
      patient_id: 1,
      device_id: "pvsed-1",
      controller: "tpi",
      params: { R_a: 5 },
    });
  });

  it("builds list queries", async () => {
    const { fn, calls } = fakeFetch([{ status: 200, body: { items: [], total: 0 } }, { status: 200, body: { t: [], series: {} } }, { status: 200, body: { t: [], series: {} } }]);
    const api = new ApiClient({ tokens: memoryTokenStore("abc"), fetch: fn });
    await api.listSessions({ patient_id: 3, status: "running", offset: 0, limit: 20 });
    await api.getTelemetry(12, { maxPoints: 2000 });
    await api.getTelemetry(12, { maxPoints: 400, start: 1.5, end: 21.5 });
    expect(calls[0].url).toBe("/api/v1/sessions?patient_id=3&status=running&offset=0&limit=20");
    expect(calls[1].url).toBe("/api/v1/sessions/12/telemetry?max_points=2000");
    expect(calls[2].url).toBe("/api/v1/sessions/12/telemetry?max_points=400&start=1.5&end=21.5");
  });

  it("on 401 clears the token and calls onUnauthorized", async () => {
    const { fn } = fakeFetch([{ status: 401, body: { detail: "Not authenticated" } }]);
    const tokens = memoryTokenStore("old");
    const onUnauthorized = vi.fn();
    const api = new ApiClient({ tokens, fetch: fn, onUnauthorized });
    await expect(api.me()).rejects.toMatchObject({ status: 401, message: "Not authenticated" });
    expect(tokens.get()).toBeNull();
    expect(onUnauthorized).toHaveBeenCalledOnce();
  });

  it("keeps 422 field errors for the form", async () => {
    const { fn } = fakeFetch([
      { status: 422, body: { detail: [{ loc: ["body", "params", "K_max"], msg: "must be <= 119.49", type: "v" }] } },
    ]);
    const api = new ApiClient({ tokens: memoryTokenStore("t"), fetch: fn });
    const err: ApiError = await api.createSession({ patient_id: 1, device_id: "d", controller: "c", params: {} }).catch((e) => e);
    expect(err.status).toBe(422);
    expect(err.fieldMessage("K_max")).toBe("must be <= 119.49");
    expect(err.fieldMessage("R_a")).toBeNull();
  });

  it("maps a network failure to status 0", async () => {
    const { fn } = fakeFetch([new TypeError("Failed to fetch")]);
    const api = new ApiClient({ tokens: memoryTokenStore("t"), fetch: fn });
    await expect(api.listDevices()).rejects.toMatchObject({ status: NETWORK_ERROR });
  });

  it("passes aborts through unchanged", async () => {
    const abort = new DOMException("aborted", "AbortError");
    const { fn } = fakeFetch([abort]);
    const api = new ApiClient({ tokens: memoryTokenStore("t"), fetch: fn });
    await expect(api.listDevices()).rejects.toBe(abort);
  });

  it("keeps a non-JSON error body as the message", async () => {
    const { fn } = fakeFetch([{ status: 502, raw: "Bad Gateway" }]);
    const api = new ApiClient({ tokens: memoryTokenStore("t"), fetch: fn });
    await expect(api.listControllers()).rejects.toMatchObject({ status: 502, message: "Bad Gateway" });
  });

  it("handles an empty 2xx body", async () => {
    const { fn } = fakeFetch([{ status: 200 }]);
    const api = new ApiClient({ tokens: memoryTokenStore("t"), fetch: fn });
    await expect(api.stopSession(4)).resolves.toBeNull();
  });
});
