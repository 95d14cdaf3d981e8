import { describe, expect, it } from "vitest";
import { backoffMs, LiveConnection, liveUrl, parseLiveMessage, type ConnectionState, type WebSocketLike } from "../src/live";
import type { LiveMessage } from "../src/types";

describe("liveUrl", () => {
  it("follows the page protocol and encodes the token", () => {
    expect(liveUrl({ protocol: "http:", host: "localhost:8000" }, 12, "a b+c")).toBe(
      "ws://localhost:8000/api/v1/sessions/12/live?token=a%20b%2Bc",
    );
    expect(liveUrl({ protocol: "https:", host: "clinic.example" }, 3, "t")).toBe("wss://clinic.example/api/v1/sessions/3/live?token=t");
  });
});

describe("parseLiveMessage", () => {
  it("parses telemetry, null samples become NaN", () => {
    const m = parseLiveMessage(JSON.stringify({ type: "telemetry", seq: 4, t: [1, 2], series: { q_0: [0.1, null] } }));
    expect(m).toMatchObject({ type: "telemetry", seq: 4, t: [1, 2] });
    const s = (m as { series: Record<string, number[]> }).series.q_0;
    expect(s[0]).toBe(0.1);
    expect(Number.isNaN(s[1])).toBe(true);
  });
  it("takes the batch's wall time, 0 when a runtime does not send it", () => {
    const stamped = parseLiveMessage({ type: "telemetry", seq: 1, t: [1], series: {}, wall_time: 1.7e9 });
    expect(stamped).toMatchObject({ wallTime: 1.7e9 });
    expect(parseLiveMessage({ type: "telemetry", seq: 1, t: [1], series: {} })).toMatchObject({ wallTime: 0 });
    expect(parseLiveMessage({ type: "telemetry", seq: 1, t: [1], series: {}, wall_time: "x" })).toMatchObject({ wallTime: 0 });
  });
  it("parses events and status", () => {
    expect(parseLiveMessage({ type: "event", seq: 1, t: 3.5, kind: "mode_changed", message: "to cooperation", data: { to: "cooperation" } })).toEqual({
      type: "event",
      seq: 1,
      t: 3.5,
      kind: "mode_changed",
      message: "to cooperation",
      data: { to: "cooperation" },
    });
    expect(parseLiveMessage('{"type":"status","status":"stopped"}')).toEqual({ type: "status", status: "stopped" });
  });
  it("rejects malformed or foreign messages", () => {
    expect(parseLiveMessage("not json")).toBeNull();
    expect(parseLiveMessage('{"type":"telemetry","t":"x","series":{}}')).toBeNull();
    expect(parseLiveMessage('{"type":"telemetry","t":[1],"series":{"a":["x"]}}')).toBeNull();
    expect(parseLiveMessage('{"type":"hello"}')).toBeNull();
    expect(parseLiveMessage('{"type":"status"}')).toBeNull();
    expect(parseLiveMessage("42")).toBeNull();
  });
});

describe("backoffMs", () => {
  it("doubles up to a ceiling", () => {
    expect([1, 2, 3, 4, 5, 6, 10].map((a) => backoffMs(a))).toEqual([500, 1000, 2000, 4000, 8000, 10000, 10000]);
  });
});

class FakeSocket implements WebSocketLike {
  onopen: ((ev: unknown) => void) | null = null;
  onmessage: ((ev: { data: unknown }) => void) | null = null;
  onclose: ((ev: { code: number; reason?: string }) => void) | null = null;
  onerror: ((ev: unknown) => void) | null = null;
  closed = false;
  constructor(readonly url: string) {}
  close(): void {
    this.closed = true;
  }
  open() {
    this.onopen?.({});
  }
  send(data: unknown) {
    this.onmessage?.({ data: typeof data === "string" ? data : JSON.stringify(data) });
  }
  drop(code = 1006) {
    this.onclose?.({ code });
  }
}

function setup(opts: { token?: string | null; maxAttempts?: number } = {}) {
  const sockets: FakeSocket[] = [];
  const timers: Array<{ cb: () => void; ms: number }> = [];
  const states: ConnectionState[] = [];
  const msgs: LiveMessage[] = [];
  const token = opts.token === undefined ? "tok" : opts.token;
  const conn = new LiveConnection(
    () => (token ? `ws://h/api/v1/sessions/1/live?token=${token}` : null),
    { onMessage: (m) => msgs.push(m), onState: (s) => states.push(s) },
    {
      createSocket: (u) => {
        const s = new FakeSocket(u);
        sockets.push(s);
        return s;
      },
      schedule: (cb, ms) => {
        const t = { cb, ms };
        timers.push(t);
        return t;
      },
      cancel: (h) => timers.splice(timers.indexOf(h as { cb: () => void; ms: number }), 1),
      maxAttempts: opts.maxAttempts,
    },
  );
  return { conn, sockets, timers, states, msgs };
}

describe("LiveConnection", () => {
  it("connects, delivers valid messages and counts malformed ones", () => {
    const { conn, sockets, states, msgs } = setup();
    conn.start();
    expect(sockets[0].url).toBe("ws://h/api/v1/sessions/1/live?token=tok");
    sockets[0].open();
    sockets[0].send({ type: "telemetry", seq: 1, t: [0], series: { q_0: [0] } });
    sockets[0].send("garbage");
    expect(msgs).toHaveLength(1);
    expect(conn.malformed).toBe(1);
    expect(states).toEqual(["connecting", "open"]);
  });

  it("reconnects with back-off after a drop, then resets the attempt count", () => {
    const { conn, sockets, timers, states } = setup();
    conn.start();
    sockets[0].open();
    sockets[0].drop();
    expect(states.at(-1)).toBe("reconnecting");
    expect(timers[0].ms).toBe(500);
    timers.shift()!.cb();
    expect(sockets).toHaveLength(2);
    sockets[1].drop();
    expect(timers[0].ms).toBe(1000);
    timers.shift()!.cb();
    sockets[2].open();
    expect(conn.state).toBe("open");
    sockets[2].drop();
    expect(timers[0].ms).toBe(500);
  });

  it("stops for good on a bad token or an unknown session", () => {
    const a = setup();
    a.conn.start();
    a.sockets[0].drop(4401);
    expect(a.conn.state).toBe("unauthorized");
    expect(a.timers).toHaveLength(0);

    const b = setup();
    b.conn.start();
    b.sockets[0].open();
    b.sockets[0].drop(4404);
    expect(b.conn.state).toBe("not_found");
    expect(b.timers).toHaveLength(0);
  });

  it("does not connect without a token", () => {
    const { conn, sockets } = setup({ token: null });
    conn.start();
    expect(sockets).toHaveLength(0);
    expect(conn.state).toBe("unauthorized");
  });

  it("stop() closes the socket and cancels a pending retry", () => {
    const { conn, sockets, timers } = setup();
    conn.start();
    sockets[0].drop();
    expect(timers).toHaveLength(1);
    conn.stop();
    expect(timers).toHaveLength(0);
    expect(conn.state).toBe("closed");

    const s2 = setup();
    s2.conn.start();
    s2.sockets[0].open();
    s2.conn.stop();
    expect(s2.sockets[0].closed).toBe(true);
    expect(s2.sockets[0].onclose).toBeNull();
  });

  it("gives up after maxAttempts", () => {
    const { conn, sockets, timers } = setup({ maxAttempts: 2 });
    conn.start();
    sockets[0].drop();
    timers.shift()!.cb();
    sockets[1].drop();
    timers.shift()!.cb();
    sockets[2].drop();
    expect(timers).toHaveLength(0);
    expect(conn.state).toBe("closed");
  });
});
