import type { PageContext } from "../app";
import { ApiError, describeError } from "../api";
import { FrameThrottle, RollingBuffer } from "../buffer";
import { SessionCharts } from "../charts";
import { h, messageBox, setChildren } from "../dom";
import { summaryRows } from "../summary";
import { CONNECTION_LABELS, LiveConnection, liveUrl, type ConnectionState } from "../live";
import { DrawLatency, formatLatency, oldestSampleWallMs, RollingStats } from "../latency";
import { modeByKey, modeInfo, modeShares, MODES, type ModeInfo } from "../modes";
import { describeDefault, displayParam, fieldsFromSchema, withDefaults, type FieldSpec } from "../params";
import { formatReadout, isKnownController, paramUnits, sessionLayout, type ReadoutDef, type SessionLayout } from "../layouts";
import { viewLegend } from "../view3d";
import { clampTime, formatReplayTime, KEY_STEP_S, keyTime, PAGE_STEP_S, PLAY_TICK_MS, ReplayClock, replayReadouts, ReplaySeeker, SPEEDS } from "../replay";
import { FORCED_MODES, LIVE_STATUSES, type ControllerInfo, type ForcedMode, type LiveMessage, type LiveTelemetry, type ReplayFrame, type Session, type SessionEvent, type Telemetry } from "../types";
import { facts, statusBadge, table } from "../ui";
import { formatDateTime, formatDuration, formatSessionTime, sessionDurationSeconds } from "../units";

export const LIVE_WINDOW_S = 20;
/** Width of the review's charts on paper (CSS px): A4 portrait inside the print stylesheet's 12 mm margins. */
const PRINT_CHART_WIDTH = 680;
/** Batches the live latency figure is taken over (about 10 s at the runtimes' 50 batches a second). */
const LATENCY_WINDOW = 500;
const MAX_EVENTS_SHOWN = 200;

export async function sessionPage(root: HTMLElement, ctx: PageContext): Promise<void> {
  const id = Number(ctx.params.id);
  ctx.setTitle(`Session ${id}`);
  setChildren(root, h("p", { class: "loading" }, "Loading session…"));

  let session: Session;
  try {
    session = await ctx.app.api.getSession(id, ctx.signal);
  } catch (e) {
    if (ctx.signal.aborted) return;
    setChildren(
      root,
      h("h1", null, `Session #${id}`),
      h(
        "div",
        { class: "msg msg-error", role: "alert" },
        e instanceof ApiError && e.status === 404
          ? "This session does not exist. Open it from the session list."
          : `Could not load the session. ${describeError(e)}`,
      ),
      h("p", null, h("a", { href: "/sessions" }, "Back to sessions")),
    );
    return;
  }

  // Controller titles and parameter units (optional: the page works without them).
  const controllerP: Promise<ControllerInfo | null> = ctx.app.api
    .listControllers(ctx.signal)
    .then((cs) => cs.find((c) => c.name === session.controller) ?? null)
    .catch(() => null);

  if (LIVE_STATUSES.includes(session.status)) await renderLive(root, ctx, session, controllerP);
  else await renderReview(root, ctx, session, controllerP);
}

// ---------------------------------------------------------------- shared parts

function sessionHeading(s: Session, ctl: ControllerInfo | null, statusEl: HTMLElement): HTMLElement {
  return h(
    "div",
    { class: "session-head" },
    h("p", { class: "crumbs" }, h("a", { href: "/sessions" }, "Sessions"), " / ", `#${s.id}`),
    h(
      "div",
      { class: "page-head" },
      h("h1", null, `Session #${s.id} `, statusEl),
    ),
    h(
      "p",
      { class: "session-sub" },
      "Patient ",
      h("a", { href: `/patients/${s.patient_id}` }, s.patient_code || `#${s.patient_id}`),
      " · device ",
      h("strong", null, s.device_id),
      " · controller ",
      h("strong", null, ctl?.title ? `${ctl.title} (${s.controller})` : s.controller),
      " · ",
      h("span", { testid: "session-supervision" }, supervisionText(s.supervision)),
    ),
    s.task ? h("p", { class: "session-task", testid: "session-task" }, "Task: ", s.task) : null,
  );
}

/** The session's summary, filled in when the backend has it (computed at the end of the session). */
function summaryCard(ctx: PageContext, session: Session, ctl: ControllerInfo | null): HTMLElement {
  const body = h("div", { testid: "session-summary" }, h("p", { class: "loading" }, "Loading the summary…"));
  const load = async () => {
    // computed by the backend once the recording is complete: a just-stopped session has it within seconds
    for (let attempt = 0; attempt < 20 && !ctx.signal.aborted; attempt++) {
      try {
        const summary = await ctx.app.api.getSessionSummary(session.id, ctx.signal);
        setChildren(body, table("session-summary-table", "Session summary", ["Measure", "Value"], summaryRows(summary, ctl)));
        return;
      } catch (e) {
        if (ctx.signal.aborted) return;
        if (!(e instanceof ApiError && e.status === 409)) {
          setChildren(body, h("p", { class: "msg msg-error", role: "alert" }, `Could not load the summary. ${describeError(e)}`));
          return;
        }
        setChildren(body, h("p", { class: "muted" }, "The summary is being computed…"));
        await new Promise((r) => setTimeout(r, 1000));
      }
    }
  };
  void load();
  return h("section", { class: "card", "aria-labelledby": "summary-title" }, h("h2", { id: "summary-title" }, "Summary"), body);
}

/** Download the recording (the API needs the bearer token, so a plain link would not do). */
function exportButton(ctx: PageContext, id: number, filename: string): HTMLElement {
  const btn = h("button", { type: "button", class: "btn", testid: "session-export" }, "Export CSV");
  btn.addEventListener("click", async () => {
    btn.disabled = true;
    btn.textContent = "Exporting…";
    try {
      const text = await ctx.app.api.exportSessionCsv(id, ctx.signal);
      const url = URL.createObjectURL(new Blob([text], { type: "text/csv" }));
      const a = h("a", { href: url, download: filename });
      document.body.append(a);
      a.click();
      a.remove();
      setTimeout(() => URL.revokeObjectURL(url), 10_000);
      btn.textContent = "Export CSV";
    } catch (e) {
      btn.textContent = `Export failed: ${describeError(e)} Try again.`;
    } finally {
      btn.disabled = false;
    }
  });
  return btn;
}

/** Who watched the patient, as the clinician reads it. */
function supervisionText(supervision: string | undefined): string {
  return supervision === "local" ? "therapist at the device" : "supervised from the dashboard";
}

function eventTime(t: number | null, origin: number): string {
  if (typeof t !== "number" || !Number.isFinite(t)) return "—";
  return formatSessionTime(t - (Number.isFinite(origin) ? origin : 0));
}

function eventRow(e: SessionEvent, origin: number): HTMLElement {
  const severe = e.kind === "safety_stop" || e.kind === "faulted" || e.kind === "watchdog";
  let detail = e.message || "";
  if (e.kind === "mode_changed" && e.data) {
    const to = e.data["to"] ?? e.data["mode"] ?? e.data["new"];
    if (to !== undefined && !detail) detail = `→ ${modeByKey(to).label}`;
  }
  return h(
    "li",
    { class: `event event-${e.kind}${severe ? " event-severe" : ""}`, "data-seq": String(e.seq) },
    h("span", { class: "event-t", "data-t": typeof e.t === "number" ? String(e.t) : "" }, eventTime(e.t, origin)),
    h("span", { class: `event-kind kind-${e.kind}` }, e.kind.replace(/_/g, " ")),
    h("span", { class: "event-msg" }, detail),
  );
}

class EventList {
  readonly el: HTMLOListElement;
  private seen = new Set<number>();
  private count = 0;
  private origin = NaN;

  /** Show event times relative to the session's first sample. */
  setOrigin(t0: number): void {
    if (!Number.isFinite(t0) || t0 === this.origin) return;
    this.origin = t0;
    this.el.querySelectorAll<HTMLElement>(".event-t").forEach((span) => {
      const raw = span.dataset.t;
      span.textContent = eventTime(raw ? Number(raw) : null, t0);
    });
  }

  constructor(private readonly newestFirst: boolean) {
    this.el = h("ol", { class: "events", testid: "events-list", "aria-live": newestFirst ? "polite" : null });
  }

  add(e: SessionEvent): void {
    if (e.seq >= 0) {
      if (this.seen.has(e.seq)) return;
      this.seen.add(e.seq);
    }
    const row = eventRow(e, this.origin);
    if (this.newestFirst) this.el.prepend(row);
    else this.el.append(row);
    this.count++;
    while (this.el.children.length > MAX_EVENTS_SHOWN) {
      (this.newestFirst ? this.el.lastElementChild : this.el.firstElementChild)?.remove();
    }
  }

  get size(): number {
    return this.count;
  }
}

/** What the 3D view's colours and shapes mean for this controller. */
function legend(controller: string): HTMLElement {
  return h("ul", { class: "hint view-legend", testid: "view-legend" }, viewLegend(controller).map((line) => h("li", null, line)));
}

function setModeDisplay(el: HTMLElement, m: ModeInfo): void {
  if (el.dataset.mode === m.key) return;
  el.dataset.mode = m.key;
  el.style.setProperty("--mode-color", m.color);
  el.style.setProperty("--mode-text", m.text);
  el.textContent = m.label;
}

// ---------------------------------------------------------------- live

async function renderLive(
  root: HTMLElement,
  ctx: PageContext,
  session: Session,
  controllerP: Promise<ControllerInfo | null>,
): Promise<void> {
  const api = ctx.app.api;
  // The session's first recorded sample (device time) is time zero on the charts and in the events.
  // Its column names also choose the charts of a controller without a chart table.
  const [ctl, probe] = await Promise.all([
    controllerP,
    api
      .getTelemetry(session.id, { maxPoints: 2 }, ctx.signal)
      .then((tel) => ({ t0: tel?.t?.length ? tel.t[0] : NaN, names: tel?.t?.length ? Object.keys(tel.series ?? {}) : [] }))
      .catch(() => ({ t0: NaN, names: [] as string[] })),
  ]);
  if (ctx.signal.aborted) return;

  const liveCleanups: Array<() => void> = [];
  let ended = false;
  const endLive = () => {
    ended = true;
    while (liveCleanups.length) {
      try {
        liveCleanups.pop()!();
      } catch (e) {
        console.error(e);
      }
    }
  };
  ctx.onCleanup(endLive);

  const statusEl = statusBadge(session.status, "session-status");
  const connEl = h("span", { class: "conn conn-connecting", testid: "connection-state", "data-state": "connecting", role: "status" }, CONNECTION_LABELS.connecting);
  const stopBtn = h("button", { type: "button", class: "btn btn-danger btn-large", testid: "stop-session" }, "Stop session");
  const stopMsg = messageBox("stop-session-error");
  const modeEl = h("div", { class: "current-mode", testid: "current-mode", "aria-live": "polite", "data-mode": "" }, "Waiting for data…");
  const latencyEl = h("span", { class: "latency", testid: "live-latency" });
  latencyEl.hidden = true;
  const modeSelect = h(
    "select",
    { id: "mode-select", testid: "mode-select" },
    FORCED_MODES.map((m) => h("option", { value: m }, m === "auto" ? "Auto (the controller decides)" : modeByKey(m).label)),
  );
  const estopBtn = h("button", { type: "button", class: "btn btn-estop btn-large", testid: "estop-session", title: "Emergency stop: the device stops at once and the session ends faulted" }, "E-stop");
  const elapsedEl = h("span", { testid: "session-elapsed" }, "—");
  const samplesEl = h("span", { testid: "session-samples" }, "0");
  const readoutsEl = h("dl", { class: "readouts" });
  const fixedReadouts = [
    h("div", null, h("dt", null, "Elapsed"), h("dd", null, elapsedEl)),
    h("div", null, h("dt", null, "Samples"), h("dd", null, samplesEl)),
  ];
  setChildren(readoutsEl, fixedReadouts);
  const chartsSlot = h("div", null, h("p", { class: "muted" }, "Waiting for data…"));
  const viewerBox = h("div", { class: "viewer" }, h("p", { class: "muted" }, "Loading the 3D view…"));
  const events = new EventList(true);
  const params = withDefaults(ctl?.params_schema, session.params);

  setChildren(
    root,
    h(
      "div",
      { class: "session-live" },
      sessionHeading(session, ctl, statusEl),
      h(
        "div",
        { class: "live-bar card" },
        h(
          "div",
          { class: "mode-box" },
          h("div", { class: "label" }, "Current mode"),
          modeEl,
          h("div", { class: "mode-force" }, h("label", { for: "mode-select" }, "Force"), modeSelect),
        ),
        readoutsEl,
        h(
          "div",
          { class: "live-controls" },
          h("div", { class: "conn-wrap" }, "Stream: ", connEl, latencyEl),
          h("div", { class: "live-buttons" }, stopBtn, estopBtn),
          stopMsg.el,
        ),
      ),
      h(
        "div",
        { class: "live-grid" },
        h("section", { class: "card viewer-card", "aria-label": "3D view" }, h("h2", null, "3D view"), viewerBox, legend(session.controller)),
        h("section", { class: "card charts-card", "aria-label": `Live charts, last ${LIVE_WINDOW_S} s` }, h("h2", null, `Live — last ${LIVE_WINDOW_S} s`), chartsSlot),
      ),
      h("section", { class: "card", "aria-labelledby": "ev-title" }, h("h2", { id: "ev-title" }, "Events"), events.el),
    ),
  );

  // End-to-end latency: each live batch from its oldest sample's wall time (the runtime's stamp) to the
  // moment the charts showing it have been drawn; and what one redraw costs.
  const latency = new DrawLatency(LATENCY_WINDOW);
  const drawCost = new RollingStats(300);
  let updateStartedAt = NaN;
  window.__rehab.chartDraws = 0;
  // read on demand by tests; once the page leaves live, the last figures stay
  const liveFigures = {
    latency: () => ({ ...latency.stats.summary(), recent: latency.stats.recent() }),
    drawMs: () => drawCost.summary(),
  };
  for (const [name, read] of Object.entries(liveFigures)) {
    Object.defineProperty(window.__rehab, name, { configurable: true, enumerable: true, get: read });
  }
  liveCleanups.push(() => {
    for (const [name, read] of Object.entries(liveFigures)) {
      Object.defineProperty(window.__rehab, name, { configurable: true, enumerable: true, writable: true, value: read() });
    }
  });
  const onChartsDrawn = () => {
    window.__rehab.chartDraws = (window.__rehab.chartDraws ?? 0) + 1;
    latency.drawn(Date.now());
    if (Number.isFinite(updateStartedAt)) drawCost.add(performance.now() - updateStartedAt);
    updateStartedAt = NaN;
  };

  // The forced mode, as the last forced_mode event set it (from this page or another one).
  let modeRequest: ForcedMode | null = null;
  const showForcedMode = (e: SessionEvent) => {
    const to = e.kind === "forced_mode" ? e.data?.["to"] : undefined;
    if (typeof to === "string" && (FORCED_MODES as readonly string[]).includes(to) && modeRequest === null) {
      modeSelect.value = to;
      modeSelect.dataset.mode = to;
    }
  };
  modeSelect.value = "auto";
  modeSelect.dataset.mode = "auto";
  const role = ctx.app.user?.role;
  const canForce = !role || role === "clinician" || role === "therapist";
  if (!canForce) {
    modeSelect.disabled = true;
    modeSelect.title = "Clinicians and therapists may force a mode";
  }

  // Charts, readouts and the rolling buffer of the session's layout. A controller
  // with a chart table gets them at once; any other once its column names are known.
  interface LiveView {
    layout: SessionLayout;
    charts: SessionCharts;
    buffer: RollingBuffer;
    readouts: Array<[ReadoutDef, HTMLElement]>;
  }
  let view: LiveView | null = null;
  let origin = NaN;
  const createView = (layout: SessionLayout): LiveView => {
    const charts = new SessionCharts({ live: true, windowSec: LIVE_WINDOW_S, layout, onDraw: onChartsDrawn });
    liveCleanups.push(() => charts.destroy());
    const readouts = layout.readouts.map((r): [ReadoutDef, HTMLElement] => [r, h("dd", { testid: r.testid }, "—")]);
    setChildren(
      readoutsEl,
      readouts.map(([r, dd]) => h("div", null, h("dt", null, r.label), dd)),
      fixedReadouts,
    );
    setChildren(chartsSlot, charts.el);
    charts.mount();
    if (Number.isFinite(origin)) charts.setOrigin(origin);
    const buffer = new RollingBuffer(layout.columns, LIVE_WINDOW_S, 32768);
    charts.attach(buffer);
    view = { layout, charts, buffer, readouts };
    return view;
  };
  const units = paramUnits(ctl?.params_schema);
  const viewFor = (names: readonly string[]): LiveView => view ?? createView(sessionLayout(session.controller, params, names, units));
  /** Into the rolling window, and the charts' per-column decimation. */
  const pushTo = (v: LiveView, t: ArrayLike<number>, series: Record<string, ArrayLike<number | null>>) => {
    const pushed = v.buffer.push(t, series);
    if (pushed.appended || pushed.reset) v.charts.appended(pushed.appended, pushed.reset);
    return pushed;
  };
  const setOrigin = (t0: number) => {
    if (!Number.isFinite(t0)) return;
    origin = t0;
    view?.charts.setOrigin(t0);
    events.setOrigin(t0);
  };
  setOrigin(probe.t0);
  if (isKnownController(session.controller) || probe.names.length) viewFor(probe.names);

  // ---- 3D viewer ----
  api
    .getViewer(session.id, ctx.signal)
    .then((v) => {
      if (ended) return;
      const frame = h("iframe", {
        src: v.url,
        title: `3D view of the arm, session ${session.id}`,
        testid: "viewer-frame",
        class: "viewer-frame",
        loading: "eager",
        referrerpolicy: "same-origin",
      });
      setChildren(viewerBox, frame);
    })
    .catch((e) => {
      if (ended || ctx.signal.aborted) return;
      setChildren(
        viewerBox,
        h("div", { class: "msg msg-error", role: "alert" }, `The 3D view is not available. ${describeError(e)}`),
      );
    });

  // ---- events so far ----
  api
    .getEvents(session.id, ctx.signal)
    .then((list) => {
      if (ended) return;
      for (const e of list) {
        events.add(e);
        showForcedMode(e);
      }
    })
    .catch(() => {
      /* live events still arrive; the list is best-effort */
    });

  // ---- data: backfill from the recording, then live ----
  let lastSeq = -1;
  let missedBatches = 0;
  let lastDataAt = 0;
  let liveSamples = 0;
  let connState: ConnectionState = "connecting";
  let connDetail = "";

  const draw = () => {
    if (ended || !view) return;
    const { buffer, charts } = view;
    const t = buffer.times();
    if (!t.length) return;
    // The window fills from the left at the start of a session, then scrolls.
    const x0 = Math.max(buffer.firstT, buffer.lastT - LIVE_WINDOW_S);
    latency.updating();
    updateStartedAt = performance.now();
    charts.drawLive([x0, x0 + LIVE_WINDOW_S]);
    setModeDisplay(modeEl, modeInfo(buffer.latest("mode")));
    const latest = (name: string) => buffer.latest(name);
    for (const [r, dd] of view.readouts) {
      const text = formatReadout(r, latest);
      if (dd.textContent !== text) dd.textContent = text;
    }
    samplesEl.textContent = String(liveSamples);
  };
  const throttle = new FrameThrottle(draw);
  liveCleanups.push(() => throttle.dispose());

  let backfilled = false;
  const queue: LiveTelemetry[] = [];

  const onMessage = (msg: LiveMessage) => {
    if (ended) return;
    if (msg.type === "telemetry") {
      window.__rehab.samplesReceived += msg.t.length;
      liveSamples += msg.t.length;
      lastDataAt = performance.now();
      if (msg.seq >= 0) {
        if (lastSeq >= 0 && msg.seq > lastSeq + 1) missedBatches += msg.seq - lastSeq - 1;
        if (msg.seq > lastSeq) lastSeq = msg.seq;
      }
      if (Number.isNaN(origin) && msg.t.length) setOrigin(msg.t[0]);
      const live = viewFor(Object.keys(msg.series ?? {}));
      if (!backfilled) {
        if (!queue.length && msg.t.length) backfill(msg.t[0]);
        queue.push(msg);
        return;
      }
      const pushed = pushTo(live, msg.t, msg.series);
      if (pushed.reset && msg.t.length) setOrigin(msg.t[0]); // device clock restarted
      if (pushed.appended) latency.received(oldestSampleWallMs(msg.wallTime, msg.t));
      throttle.request();
    } else if (msg.type === "event") {
      events.add(msg);
      showForcedMode(msg);
      if (msg.kind === "mode_changed" && msg.data) {
        const to = msg.data["to"] ?? msg.data["mode"];
        if (to !== undefined && !view?.buffer.length) setModeDisplay(modeEl, modeByKey(to));
      }
    } else if (msg.type === "status") {
      setStatus(msg.status);
      if (!LIVE_STATUSES.includes(msg.status)) void toReview(msg.status);
    }
  };

  const showConn = () => {
    let text = CONNECTION_LABELS[connState];
    if (connState === "open") {
      const quiet = lastDataAt ? (performance.now() - lastDataAt) / 1000 : Infinity;
      if (quiet > 2) text = lastDataAt ? `Live — no data for ${Math.round(quiet)} s` : "Live — waiting for data";
      if (missedBatches) text += ` (${missedBatches} batch${missedBatches > 1 ? "es" : ""} missed)`;
    } else if (connDetail) {
      text += ` ${connDetail}`;
    }
    if (connEl.textContent !== text) connEl.textContent = text;
    connEl.dataset.state = connState;
    connEl.className = `conn conn-${connState}`;
    const lat = latency.stats.summary();
    const fresh = connState === "open" && lastDataAt && performance.now() - lastDataAt <= 2000;
    latencyEl.hidden = !(fresh && lat.n);
    if (!latencyEl.hidden) {
      latencyEl.textContent = ` · ${formatLatency(lat.p95)}`;
      latencyEl.title =
        `Device sample → drawn on the chart, 95th percentile of the last ${lat.n} batches ` +
        `(median ${formatLatency(lat.p50)}, longest ${formatLatency(lat.max)})`;
    }
  };

  const conn = new LiveConnection(
    () => {
      const token = api.tokens.get();
      return token ? liveUrl(window.location, session.id, token) : null;
    },
    {
      onMessage,
      onState: (state, d) => {
        connState = state;
        connDetail = state === "reconnecting" && d.retryInMs ? `(next try in ${Math.ceil(d.retryInMs / 1000)} s)` : "";
        showConn();
        if (state === "unauthorized") {
          api.tokens.clear();
          ctx.app.sessionExpired();
        } else if (state === "not_found") {
          stopMsg.error("The live stream does not know this session. Reload the page; if it persists, the session may have ended.");
        }
      },
    },
  );
  liveCleanups.push(() => conn.stop());
  conn.start();

  const tick = window.setInterval(() => {
    elapsedEl.textContent = formatDuration(sessionDurationSeconds(session.started_at ?? session.created_at, null));
    showConn();
  }, 1000);
  elapsedEl.textContent = formatDuration(sessionDurationSeconds(session.started_at ?? session.created_at, null));
  liveCleanups.push(() => window.clearInterval(tick));

  // Fill the window with what was recorded just before the first live batch
  // (the page may open mid-session); live batches wait in `queue` meanwhile.
  function backfill(tNow: number): void {
    api
      .getTelemetry(session.id, { maxPoints: 4000, start: tNow - LIVE_WINDOW_S, end: tNow }, ctx.signal)
      .then((tel) => {
        if (ended || !tel?.t?.length) return;
        let i0 = 0;
        while (i0 < tel.t.length && tel.t[i0] < tNow - LIVE_WINDOW_S) i0++;
        const series: Record<string, Array<number | null>> = {};
        for (const [k, v] of Object.entries(tel.series ?? {})) series[k] = v.slice(i0);
        pushTo(viewFor(Object.keys(series)), tel.t.slice(i0), series);
      })
      .catch(() => {
        /* no backfill: the live stream fills the window */
      })
      .finally(() => {
        if (ended) return;
        backfilled = true;
        for (const m of queue.splice(0)) pushTo(viewFor(Object.keys(m.series ?? {})), m.t, m.series);
        throttle.request();
      });
  }

  // ---- stop ----
  function setStatus(status: string): void {
    statusEl.textContent = status;
    statusEl.className = `badge badge-${status.replace(/[^a-z0-9_-]/gi, "")}`;
    statusEl.dataset.status = status;
  }

  stopBtn.addEventListener("click", async () => {
    stopBtn.disabled = true;
    stopBtn.textContent = "Stopping…";
    stopMsg.clear();
    try {
      const s = await api.stopSession(session.id);
      if (ended) return;
      setStatus(s.status);
      if (!LIVE_STATUSES.includes(s.status)) void toReview(s.status, s);
      else stopMsg.info("Stop requested; waiting for the device to confirm…");
    } catch (e) {
      if (ended) return;
      stopBtn.disabled = false;
      stopBtn.textContent = "Stop session";
      stopMsg.error(
        describeError(e, {
          409: "The session is no longer running: reload the page to see its final state.",
          504: "The runtime did not confirm the stop: press Stop again; if it still fails, use the device's emergency stop.",
        }),
      );
    }
  });

  modeSelect.addEventListener("change", async () => {
    const mode = modeSelect.value as ForcedMode;
    const before = modeSelect.dataset.mode ?? "auto";
    modeRequest = mode;
    modeSelect.disabled = true;
    stopMsg.clear();
    try {
      await api.setSessionMode(session.id, mode);
      if (ended) return;
      modeSelect.dataset.mode = mode; // the forced_mode event follows on the live stream
    } catch (e) {
      if (ended) return;
      modeSelect.value = before;
      stopMsg.error(
        describeError(e, {
          403: "Only clinicians and therapists may force a mode.",
          409: "The session is no longer running: reload the page to see its final state.",
        }),
      );
    } finally {
      modeRequest = null;
      if (!ended) modeSelect.disabled = !canForce || estopBtn.disabled;
    }
  });

  estopBtn.addEventListener("click", async () => {
    estopBtn.disabled = true;
    stopBtn.disabled = true;
    modeSelect.disabled = true;
    estopBtn.textContent = "Stopping…";
    stopMsg.clear();
    try {
      const s = await api.estopSession(session.id);
      if (ended) return;
      setStatus(s.status);
      if (!LIVE_STATUSES.includes(s.status)) void toReview(s.status, s);
    } catch (e) {
      if (ended) return;
      estopBtn.disabled = false;
      stopBtn.disabled = false;
      modeSelect.disabled = !canForce;
      estopBtn.textContent = "E-stop";
      stopMsg.error(
        describeError(e, {
          409: "The session is no longer running: reload the page to see its final state.",
          504: "The runtime did not confirm the E-stop: use the device's own emergency stop button now.",
        }),
      );
    }
  });

  async function toReview(status: string, known?: Session): Promise<void> {
    if (ended) return;
    endLive();
    let s: Session = known ?? { ...session, status };
    if (!known) {
      // The record may lag the stream by a moment: a few short tries for the final state.
      for (let i = 0; i < 5; i++) {
        try {
          const fresh = await api.getSession(session.id, ctx.signal);
          s = fresh;
          if (!LIVE_STATUSES.includes(fresh.status)) break;
        } catch {
          break;
        }
        await new Promise((r) => setTimeout(r, 400));
        if (ctx.signal.aborted) return;
      }
      if (LIVE_STATUSES.includes(s.status)) s = { ...s, status };
    }
    if (ctx.signal.aborted) return;
    await renderReview(root, ctx, s, Promise.resolve(ctl));
  }
}

// ---------------------------------------------------------------- review

async function renderReview(
  root: HTMLElement,
  ctx: PageContext,
  session: Session,
  controllerP: Promise<ControllerInfo | null>,
): Promise<void> {
  const api = ctx.app.api;
  const [ctl, telemetry, eventsRes] = await Promise.all([
    controllerP,
    api.getTelemetry(session.id, { maxPoints: 2000 }, ctx.signal).then(
      (t) => ({ ok: true as const, t }),
      (e: unknown) => ({ ok: false as const, e }),
    ),
    api.getEvents(session.id, ctx.signal).then(
      (list) => ({ ok: true as const, list }),
      (e: unknown) => ({ ok: false as const, e }),
    ),
  ]);
  if (ctx.signal.aborted) return;

  const specs: FieldSpec[] = fieldsFromSchema(ctl?.params_schema);
  const specBy = new Map(specs.map((s) => [s.name, s]));
  const statusEl = statusBadge(session.status, "session-status");

  const given = session.params ?? {};
  const paramLabel = (k: string) => {
    const spec = specBy.get(k);
    return spec && spec.label !== k ? `${spec.label} (${k})` : k;
  };
  const paramRows = Object.entries(given).map(([k, v]) => [paramLabel(k), displayParam(specBy.get(k), v)] as [string, string]);
  const defaultRows = specs
    .filter((s) => !(s.name in given) && s.default !== null)
    .map((s) => [paramLabel(s.name), describeDefault(s)] as [string, string]);

  const events = new EventList(false);
  if (telemetry.ok && telemetry.t?.t?.length) events.setOrigin(telemetry.t.t[0]);
  let eventsBlock: HTMLElement;
  if (eventsRes.ok) {
    for (const e of eventsRes.list) events.add(e);
    eventsBlock = eventsRes.list.length ? events.el : h("p", { class: "muted" }, "No events were recorded.");
  } else {
    eventsBlock = h("div", { class: "msg msg-error", role: "alert" }, `Could not load the events. ${describeError(eventsRes.e)}`);
  }

  const severe = eventsRes.ok
    ? [...eventsRes.list].reverse().find((e) => e.kind === "faulted" || e.kind === "safety_stop" || e.kind === "watchdog")
    : undefined;
  const banner =
    session.status === "faulted"
      ? h(
          "div",
          { class: "msg msg-error", role: "alert" },
          `This session ended with a fault${session.fault_reason ? `: ${session.fault_reason}` : severe?.message ? `: ${severe.message}` : ""}. Check the device and the patient before starting a new session.`,
        )
      : session.status === "interrupted"
        ? h(
            "div",
            { class: "msg msg-error", role: "alert", testid: "interrupted-banner" },
            `This session was interrupted${session.fault_reason ? `: ${session.fault_reason}` : ""}. Everything recorded until then is kept below. Check the device, then reset it from the new-session page before starting again.`,
          )
        : null;

  const chartsBox = h("div", null);
  const printedAt = h("span", null);
  const reportHead = h(
    "div",
    { class: "print-only report-head", testid: "report-head" },
    h("strong", null, "Therapy session report"),
    " · ",
    printedAt,
  );
  const replayBox = h("div", { class: "replay", testid: "replay" }, h("p", { class: "muted" }, "Loading the recording…"));
  const modeSummary = h("dl", { class: "facts mode-shares", testid: "mode-shares" });
  const modeEl = h("div", { class: "current-mode", testid: "current-mode", "data-mode": "" }, "—");

  setChildren(
    root,
    h(
      "div",
      { class: "session-review" },
      reportHead,
      sessionHeading(session, ctl, statusEl),
      banner,
      h(
        "div",
        { class: "review-grid" },
        h(
          "section",
          { class: "card", "aria-labelledby": "facts-title" },
          h("h2", { id: "facts-title" }, "Session facts"),
          facts(
            [
              ["Status", session.status],
              ["Patient", h("a", { href: `/patients/${session.patient_id}` }, session.patient_code || `#${session.patient_id}`)],
              ["Device", session.device_id],
              ["Controller", ctl?.title ? `${ctl.title} (${session.controller})` : session.controller],
              ["Supervision", supervisionText(session.supervision)],
              ["Task", session.task || "—"],
              ["Preset", session.preset_version_id ? `preset ${session.preset_id}, version ${session.preset_version}` : "none"],
              ["Started", formatDateTime(session.started_at ?? session.created_at)],
              ["Stopped", formatDateTime(session.stopped_at)],
              ["Duration", formatDuration(sessionDurationSeconds(session.started_at ?? session.created_at, session.stopped_at))],
              ["Samples", String(session.sample_count ?? 0)],
            ],
            "session-facts",
          ),
          h(
            "div",
            { class: "actions" },
            h("a", { class: "btn", href: `/sessions/new?patient_id=${session.patient_id}` }, "New session for this patient"),
            exportButton(ctx, session.id, `session-${session.id}-${session.patient_code}.csv`),
            h("button", { type: "button", class: "btn", testid: "session-print", onclick: () => window.print() }, "Print report"),
          ),
        ),
        summaryCard(ctx, session, ctl),
        h(
          "section",
          { class: "card", "aria-labelledby": "params-title" },
          h("h2", { id: "params-title" }, "Parameters"),
          paramRows.length
            ? table("session-params", "Parameters set for this session", ["Parameter", "Value"], paramRows)
            : h("p", { class: "muted" }, "No parameter was set: the controller's defaults were used."),
          defaultRows.length
            ? h(
                "details",
                { class: "defaults" },
                h("summary", null, `${defaultRows.length} parameters not set for this session`),
                h("p", { class: "hint" }, "They ran with the controller's defaults; model parameters were filled from the patient's record and the device."),
                table("session-param-defaults", "Controller defaults", ["Parameter", "Schema default"], defaultRows),
              )
            : null,
          h("h3", null, "Time in each mode"),
          modeSummary,
          h("div", { class: "mode-box mode-box-small" }, h("div", { class: "label" }, "Last mode"), modeEl),
        ),
      ),
      h("section", { class: "card replay-card", "aria-labelledby": "replay-title" }, h("h2", { id: "replay-title" }, "3D replay"), replayBox),
      h("section", { class: "card charts-card", "aria-labelledby": "rec-title" }, h("h2", { id: "rec-title" }, "Recorded data"), chartsBox),
      h("section", { class: "card", "aria-labelledby": "ev-title" }, h("h2", { id: "ev-title" }, "Events"), eventsBlock),
    ),
  );

  // Printing: the report says when it was printed, and the charts are drawn at the paper's width.
  let charts: SessionCharts | null = null;
  const forPrint = (printing: boolean) => {
    if (printing) printedAt.textContent = `printed ${formatDateTime(new Date().toISOString())}`;
    charts?.setFixedWidth(printing ? PRINT_CHART_WIDTH : null);
  };
  const beforePrint = () => forPrint(true);
  const afterPrint = () => forPrint(false);
  window.addEventListener("beforeprint", beforePrint);
  window.addEventListener("afterprint", afterPrint);
  const printMedia = typeof window.matchMedia === "function" ? window.matchMedia("print") : null;
  const onPrintMedia = (e: MediaQueryListEvent) => forPrint(e.matches);
  printMedia?.addEventListener("change", onPrintMedia);
  ctx.onCleanup(() => {
    window.removeEventListener("beforeprint", beforePrint);
    window.removeEventListener("afterprint", afterPrint);
    printMedia?.removeEventListener("change", onPrintMedia);
  });
  printedAt.textContent = `printed ${formatDateTime(new Date().toISOString())}`;

  if (!telemetry.ok) {
    setChildren(chartsBox, h("div", { class: "msg msg-error", role: "alert" }, `Could not load the recorded data. ${describeError(telemetry.e)}`));
    setChildren(replayBox, h("p", { class: "muted" }, "Without the recorded data there is nothing to replay."));
    return;
  }
  const tel = telemetry.t;
  if (!tel?.t?.length) {
    setChildren(chartsBox, h("p", { class: "muted" }, "No telemetry was recorded for this session."));
    setChildren(replayBox, h("p", { class: "muted" }, "No telemetry was recorded: there is nothing to replay."));
    return;
  }
  const layout = sessionLayout(
    session.controller,
    withDefaults(ctl?.params_schema, session.params),
    Object.keys(tel.series ?? {}),
    paramUnits(ctl?.params_schema),
  );
  replay3d(ctx, session, tel, layout, replayBox);
  const review = new SessionCharts({ live: false, layout });
  charts = review;
  ctx.onCleanup(() => review.destroy());
  setChildren(chartsBox, review.el);
  review.setOrigin(tel.t[0]);
  if (printMedia?.matches) review.setFixedWidth(PRINT_CHART_WIDTH);
  review.mount();
  review.update(tel.t, (name) => tel.series?.[name]);
  const mode = tel.series?.mode;
  if (mode?.length) setModeDisplay(modeEl, modeInfo(mode[mode.length - 1]));
  const shares = modeShares(review.modeSegments);
  setChildren(
    modeSummary,
    MODES.map((m) =>
      h(
        "div",
        { class: "fact" },
        h("dt", null, h("span", { class: "swatch", style: `background:${m.color}` }), ` ${m.label}`),
        h("dd", null, shares.has(m.value) ? `${Math.round((shares.get(m.value) ?? 0) * 100)} %` : "0 %"),
      ),
    ),
  );
}

// ---------------------------------------------------------------- 3D replay

/**
 * The ended session's 3D view with a time slider: the backend's viewer draws the recorded state at the
 * slider's time (the arm, its reference, stiffness and mode, the hand's trail up to then); the readouts
 * next to the slider are that very sample's. Play moves the slider in real time (or faster).
 */
function replay3d(ctx: PageContext, session: Session, tel: Telemetry, layout: SessionLayout, box: HTMLElement): void {
  const api = ctx.app.api;
  let duration = Math.max(0, tel.t[tel.t.length - 1] - tel.t[0]);
  const frameBox = h("div", { class: "viewer replay-viewer" }, h("p", { class: "muted" }, "Loading the 3D view…"));
  const slider = h("input", {
    type: "range",
    id: "replay-time",
    testid: "replay-slider",
    min: "0",
    max: String(duration),
    step: "any",
    value: "0",
    "aria-valuetext": formatReplayTime(0, duration),
    "aria-describedby": "replay-keys",
  }) as HTMLInputElement;
  const timeText = h("output", { for: "replay-time", testid: "replay-time-text", class: "replay-time" }, formatReplayTime(0, duration));
  const playBtn = h("button", { type: "button", class: "btn", testid: "replay-play", "aria-pressed": "false" }, "Play") as HTMLButtonElement;
  const speed = h(
    "select",
    { testid: "replay-speed", "aria-label": "Replay speed" },
    SPEEDS.map((v) => h("option", { value: String(v), ...(v === 1 ? { selected: "" } : {}) }, `${v}×`)),
  ) as HTMLSelectElement;
  const modeEl = h("div", { class: "current-mode", testid: "replay-mode", "data-mode": "" }, "—");
  const defs = replayReadouts(layout, Object.keys(tel.series ?? {}));
  const readouts = defs.map((r): [ReadoutDef, HTMLElement] => [r, h("dd", { testid: r.testid }, "—")]);
  const status = h("p", { class: "hint", testid: "replay-status", role: "status" }, "");
  setChildren(
    box,
    frameBox,
    h(
      "div",
      { class: "replay-side" },
      h(
        "div",
        { class: "replay-controls" },
        playBtn,
        h("label", { for: "replay-time", class: "replay-label" }, "Time"),
        slider,
        timeText,
        h("label", { class: "replay-speed" }, "Speed ", speed),
      ),
      h(
        "p",
        { class: "hint", id: "replay-keys" },
        `Arrow keys step ${KEY_STEP_S} s, Page Up / Page Down ${PAGE_STEP_S} s, Home and End go to the start and the end.`,
      ),
      h("div", { class: "mode-box mode-box-small" }, h("div", { class: "label" }, "Mode at this time"), modeEl),
      h("dl", { class: "readouts replay-readouts", testid: "replay-readouts" }, readouts.map(([r, dd]) => h("div", null, h("dt", null, r.label), dd))),
      status,
      legend(session.controller),
    ),
  );

  let viewerKey = "";
  const showTime = (t: number) => {
    const text = formatReplayTime(t, duration);
    slider.setAttribute("aria-valuetext", text);
    timeText.textContent = text;
  };
  const shown = (frame: ReplayFrame) => {
    if (Math.abs(frame.duration - duration) > 1e-6) {
      duration = frame.duration;
      slider.max = String(duration);
      clock.duration = duration;
    }
    const value = (name: string) => {
      const v = frame.values[name];
      return typeof v === "number" ? v : NaN;
    };
    for (const [r, dd] of readouts) dd.textContent = formatReadout(r, value);
    setModeDisplay(modeEl, modeInfo(frame.values["mode"] ?? null));
    box.dataset.shownT = String(frame.t);
    box.dataset.ready = "true";
    if (status.textContent) status.textContent = "";
  };
  let waits = 0; // the viewer connects a few seconds after its page loads: 404 until then
  const seeker = new ReplaySeeker<ReplayFrame>(
    (t) => api.replayViewer(session.id, viewerKey, t, ctx.signal),
    (frame) => {
      waits = 0;
      shown(frame);
    },
    (e) => {
      if (ctx.signal.aborted) return null;
      if (e instanceof ApiError && e.status === 404 && waits < 60) {
        waits++;
        status.textContent = "The 3D view is still loading…";
        return 700;
      }
      if (e instanceof ApiError && e.status === 404) {
        status.textContent = "The 3D view did not connect: reload the page to try again.";
        return null;
      }
      status.textContent = `The 3D view could not move. ${describeError(e)}`;
      return null;
    },
  );
  const clock = new ReplayClock(duration);
  const setPlaying = (playing: boolean) => {
    playBtn.textContent = playing ? "Pause" : "Play";
    playBtn.setAttribute("aria-pressed", String(playing));
  };
  const moveTo = (t: number, fromUser: boolean) => {
    t = clampTime(t, duration);
    slider.value = String(t);
    showTime(t);
    if (viewerKey) seeker.seek(t);
    if (fromUser && clock.playing) clock.play(t);
  };

  slider.addEventListener("input", () => moveTo(Number(slider.value), true));
  slider.addEventListener("keydown", (e) => {
    const t = keyTime(e.key, Number(slider.value), duration);
    if (t === null) return;
    e.preventDefault();
    moveTo(t, true);
  });
  playBtn.addEventListener("click", () => {
    if (clock.playing) clock.pause();
    else clock.play(Number(slider.value));
    setPlaying(clock.playing);
  });
  speed.addEventListener("change", () => clock.setSpeed(Number(speed.value), Number(slider.value)));
  const tick = window.setInterval(() => {
    if (!clock.playing) return;
    moveTo(clock.position(), false);
    if (!clock.playing) setPlaying(false);
  }, PLAY_TICK_MS);
  ctx.onCleanup(() => {
    window.clearInterval(tick);
    seeker.dispose();
  });

  api
    .getViewer(session.id, ctx.signal)
    .then((v) => {
      if (ctx.signal.aborted) return;
      viewerKey = v.viewer;
      const frame = h("iframe", {
        src: v.url,
        title: `3D replay of the arm, session ${session.id}`,
        testid: "viewer-frame",
        class: "viewer-frame",
        loading: "eager",
        referrerpolicy: "same-origin",
      });
      setChildren(frameBox, frame);
      seeker.seek(Number(slider.value)); // the readouts of the first sample, once the viewer is connected
    })
    .catch((e) => {
      if (ctx.signal.aborted) return;
      setChildren(frameBox, h("div", { class: "msg msg-error", role: "alert" }, `The 3D view is not available. ${describeError(e)}`));
    });
}
