// The live WebSocket of a running session: message validation, URL, and a
// connection that reconnects with back-off and reports its state.

import { CLOSE_BAD_TOKEN, CLOSE_UNKNOWN_SESSION, type LiveMessage } from "./types";
import { API_PREFIX } from "./api";

function socketUrl(loc: { protocol: string; host: string }, path: string, token: string): string {
  const scheme = loc.protocol === "https:" ? "wss:" : "ws:";
  return `${scheme}//${loc.host}${API_PREFIX}${path}?token=${encodeURIComponent(token)}`;
}

export function liveUrl(loc: { protocol: string; host: string }, sessionId: number, token: string): string {
  return socketUrl(loc, `/sessions/${encodeURIComponent(sessionId)}/live`, token);
}

/** The live sEMG envelopes of an MVC trial. */
export function calibrationLiveUrl(loc: { protocol: string; host: string }, patientId: number, calibrationId: number,
                                   token: string): string {
  return socketUrl(loc, `/patients/${encodeURIComponent(patientId)}/calibrations/${encodeURIComponent(calibrationId)}/live`, token);
}

function isNumArray(a: unknown): a is number[] {
  return Array.isArray(a) && a.every((v) => typeof v === "number" || v === null);
}

/** Parse and validate one server message; null for anything malformed or unknown. */
export function parseLiveMessage(raw: unknown): LiveMessage | null {
  let msg: unknown = raw;
  if (typeof raw === "string") {
    try {
      msg = JSON.parse(raw);
    } catch {
      return null;
    }
  }
  if (!msg || typeof msg !== "object") return null;
  const m = msg as Record<string, unknown>;
  switch (m.type) {
    case "telemetry": {
      if (!isNumArray(m.t) || !m.series || typeof m.series !== "object") return null;
      const series: Record<string, number[]> = {};
      for (const [k, v] of Object.entries(m.series as Record<string, unknown>)) {
        if (!isNumArray(v)) return null;
        // null (JSON has no NaN) → NaN
        series[k] = v.map((x) => (x === null ? NaN : x));
      }
      const wallTime = typeof m.wall_time === "number" && Number.isFinite(m.wall_time) && m.wall_time > 0 ? m.wall_time : 0;
      return { type: "telemetry", seq: typeof m.seq === "number" ? m.seq : -1, t: m.t as number[], series, wallTime };
    }
    case "event":
      if (typeof m.kind !== "string") return null;
      return {
        type: "event",
        seq: typeof m.seq === "number" ? m.seq : -1,
        t: typeof m.t === "number" ? m.t : NaN,
        kind: m.kind,
        message: typeof m.message === "string" ? m.message : "",
        data: m.data && typeof m.data === "object" ? (m.data as Record<string, unknown>) : null,
      };
    case "status":
      if (typeof m.status !== "string") return null;
      return { type: "status", status: m.status };
    default:
      return null;
  }
}

export type ConnectionState = "connecting" | "open" | "reconnecting" | "closed" | "unauthorized" | "not_found";

export const CONNECTION_LABELS: Record<ConnectionState, string> = {
  connecting: "Connecting…",
  open: "Live",
  reconnecting: "Connection lost — reconnecting…",
  closed: "Disconnected",
  unauthorized: "Not authorised — log in again",
  not_found: "Session not found on the live stream",
};

/** Back-off delay (ms) before reconnect attempt `attempt` (1-based): 0.5, 1, 2, 4, 8, 10, 10 … s. */
export function backoffMs(attempt: number, baseMs = 500, maxMs = 10000): number {
  return Math.min(maxMs, baseMs * 2 ** Math.max(0, attempt - 1));
}

export interface WebSocketLike {
  onopen: ((ev: unknown) => void) | null;
  onmessage: ((ev: { data: unknown }) => void) | null;
  onclose: ((ev: { code: number; reason?: string }) => void) | null;
  onerror: ((ev: unknown) => void) | null;
  close(code?: number, reason?: string): void;
}

export interface LiveHandlers {
  onMessage(msg: LiveMessage): void;
  onState?(state: ConnectionState, detail: { attempt: number; retryInMs?: number; code?: number }): void;
  /** Called for each malformed message (counted, then ignored). */
  onMalformed?(raw: unknown): void;
}

export interface LiveOptions {
  createSocket?: (url: string) => WebSocketLike;
  schedule?: (cb: () => void, ms: number) => unknown;
  cancel?: (h: unknown) => void;
  /** Give up after this many consecutive failed attempts (default: never). */
  maxAttempts?: number;
}

export class LiveConnection {
  private ws: WebSocketLike | null = null;
  private attempt = 0;
  private timer: unknown = null;
  private stopped = false;
  private readonly createSocket: (url: string) => WebSocketLike;
  private readonly schedule: (cb: () => void, ms: number) => unknown;
  private readonly cancel: (h: unknown) => void;
  state: ConnectionState = "closed";
  malformed = 0;

  constructor(
    private readonly url: () => string | null,
    private readonly handlers: LiveHandlers,
    private readonly opts: LiveOptions = {},
  ) {
    this.createSocket = opts.createSocket ?? ((u) => new WebSocket(u) as unknown as WebSocketLike);
    this.schedule = opts.schedule ?? ((cb, ms) => setTimeout(cb, ms));
    this.cancel = opts.cancel ?? ((h) => clearTimeout(h as ReturnType<typeof setTimeout>));
  }

  start(): void {
    this.stopped = false;
    this.connect();
  }

  /** Close for good (page left, or the session ended). */
  stop(): void {
    this.stopped = true;
    if (this.timer !== null) this.cancel(this.timer);
    this.timer = null;
    const ws = this.ws;
    this.ws = null;
    if (ws) {
      ws.onclose = null;
      ws.onmessage = null;
      ws.onerror = null;
      ws.onopen = null;
      try {
        ws.close(1000, "client done");
      } catch {
        /* already closed */
      }
    }
    this.setState("closed");
  }

  private setState(s: ConnectionState, extra: { retryInMs?: number; code?: number } = {}): void {
    this.state = s;
    this.handlers.onState?.(s, { attempt: this.attempt, ...extra });
  }

  private connect(): void {
    if (this.stopped) return;
    const url = this.url();
    if (!url) {
      this.stopped = true;
      this.setState("unauthorized");
      return;
    }
    this.setState(this.attempt === 0 ? "connecting" : "reconnecting");
    let ws: WebSocketLike;
    try {
      ws = this.createSocket(url);
    } catch {
      this.retry();
      return;
    }
    this.ws = ws;
    ws.onopen = () => {
      this.attempt = 0;
      this.setState("open");
    };
    ws.onmessage = (ev) => {
      const msg = parseLiveMessage(ev.data);
      if (!msg) {
        this.malformed++;
        this.handlers.onMalformed?.(ev.data);
        return;
      }
      this.handlers.onMessage(msg);
    };
    ws.onerror = () => {
      /* a close event follows; handled there */
    };
    ws.onclose = (ev) => {
      this.ws = null;
      if (this.stopped) return;
      if (ev.code === CLOSE_BAD_TOKEN) {
        this.stopped = true;
        this.setState("unauthorized", { code: ev.code });
        return;
      }
      if (ev.code === CLOSE_UNKNOWN_SESSION) {
        this.stopped = true;
        this.setState("not_found", { code: ev.code });
        return;
      }
      this.retry(ev.code);
    };
  }

  private retry(code?: number): void {
    this.attempt++;
    if (this.opts.maxAttempts !== undefined && this.attempt > this.opts.maxAttempts) {
      this.stopped = true;
      this.setState("closed", { code });
      return;
    }
    const wait = backoffMs(this.attempt);
    this.setState("reconnecting", { retryInMs: wait, code });
    this.timer = this.schedule(() => {
      this.timer = null;
      this.connect();
    }, wait);
  }
}
