// The session page while the session runs: live charts, 3D view, mode, readouts and the therapist's controls.

import type { PageContext } from "../app";
import { describeError } from "../api";
import { FrameThrottle, RollingBuffer } from "../buffer";
import { SessionCharts } from "../charts";
import { h, messageBox, setChildren } from "../dom";
import { CONNECTION_LABELS, LiveConnection, liveUrl, type ConnectionState } from "../live";
import { DrawLatency, formatLatency, oldestSampleWallMs, RollingStats } from "../latency";
import { modeByKey, modeInfo } from "../modes";
import { withDefaults } from "../params";
import { formatReadout, isKnownController, paramUnits, sessionLayout, type ReadoutDef, type SessionLayout } from "../layouts";
import { describeSafety, type SafetyView } from "../safety";
import { pausableViewer } from "../viewerFrame";
import { FORCED_MODES, LIVE_STATUSES, type ControllerInfo, type ForcedMode, type LiveMessage, type LiveTelemetry, type Session, type SessionEvent } from "../types";
import { statusBadge } from "../ui";
import { formatDuration, sessionDurationSeconds } from "../units";
import { EventList, legend, sessionHeading, setModeDisplay } from "./sessionParts";
import { liveParamsPanel } from "./sessionLiveParams";
import { renderReview } from "./sessionReview";

export const LIVE_WINDOW_S = 20;
/** How often the safety line asks the backend (each ask is a query to the device's runtime). */
const SAFETY_POLL_MS = 2000;
/** Batches the live latency figure is taken over (about 10 s at the runtimes' 50 batches a second). */
const LATENCY_WINDOW = 500;

export async function renderLive(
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
  const pauseBtn = h("button", { type: "button", class: "btn btn-large", testid: "pause-session" }, "Pause");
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
  const viewer = pausableViewer({
    title: `3D view of the arm, session ${session.id}`,
    load: () => api.getViewer(session.id, ctx.signal),
    isGone: () => ended || ctx.signal.aborted,
  });
  const events = new EventList(true);
  // the device's status (announced when it changes) and the supervisor's counts, polled
  const safetyDevice = h("span", { class: "safety-device", testid: "safety-device", role: "status" }, "Device status…");
  const safetyDetails = h("span", { class: "safety-details muted", testid: "safety-details" });
  const safetyEl = h("div", { class: "safety safety-unknown", testid: "safety", "data-level": "" },
    h("span", { class: "label" }, "Safety"), safetyDevice, safetyDetails);
  const role = ctx.app.user?.role;
  const canForce = !role || role === "clinician" || role === "therapist"; // the backend's session runners
  const paramsPanel = liveParamsPanel(session, ctl, ctx, canForce);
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
          h("div", { class: "live-buttons" }, pauseBtn, stopBtn, estopBtn),
          stopMsg.el,
        ),
        safetyEl,
      ),
      h(
        "div",
        { class: "live-grid" },
        h("section", { class: "card viewer-card", "aria-label": "3D view" },
          h("div", { class: "card-head" }, h("h2", null, "3D view"), viewer.toggle), viewer.box, legend(session.controller)),
        h("section", { class: "card charts-card", "aria-label": `Live charts, last ${LIVE_WINDOW_S} s` }, h("h2", null, `Live — last ${LIVE_WINDOW_S} s`), chartsSlot),
      ),
      paramsPanel.el,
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
  if (!canForce) {
    modeSelect.disabled = true;
    modeSelect.title = "Clinicians and therapists may force a mode";
    pauseBtn.disabled = true;
    pauseBtn.title = "Clinicians and therapists may pause a session";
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
      paramsPanel.event(msg);
      // a pause or resume from another browser (or the backend-loss policy) reaches this page as its event
      if (msg.kind === "paused" || msg.kind === "resumed") setStatus(msg.kind === "paused" ? "paused" : "running");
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

  const showSafety = (view: SafetyView) => {
    safetyEl.className = `safety safety-${view.level}`;
    safetyEl.dataset.level = view.level;
    if (safetyDevice.textContent !== view.device) safetyDevice.textContent = view.device;
    safetyDetails.textContent = view.details;
  };
  let safetyBusy = false;
  const pollSafety = () => {
    if (ended || safetyBusy) return;
    safetyBusy = true;
    api
      .getSafety(session.id, ctx.signal)
      .then((s) => {
        if (!ended) showSafety(describeSafety(s));
      })
      .catch((e) => {
        if (!ended && !ctx.signal.aborted) showSafety({ level: "warn", device: "Device status unknown", details: describeError(e) });
      })
      .finally(() => (safetyBusy = false));
  };
  pollSafety();
  const safetyTimer = window.setInterval(pollSafety, SAFETY_POLL_MS);
  liveCleanups.push(() => window.clearInterval(safetyTimer));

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
  let pauseRequest = false; // a pause or resume in flight: its answer sets the button
  function setStatus(status: string): void {
    statusEl.textContent = status;
    statusEl.className = `badge badge-${status.replace(/[^a-z0-9_-]/gi, "")}`;
    statusEl.dataset.status = status;
    if (!pauseRequest) pauseBtn.textContent = status === "paused" ? "Resume" : "Pause";
  }
  setStatus(session.status);

  // ---- pause / resume: the device holds the arm while paused; the runtime acknowledges either ----
  pauseBtn.addEventListener("click", async () => {
    const resume = statusEl.dataset.status === "paused";
    pauseRequest = true;
    pauseBtn.disabled = true;
    pauseBtn.textContent = resume ? "Resuming…" : "Pausing…";
    stopMsg.clear();
    try {
      const s = await (resume ? api.resumeSession(session.id) : api.pauseSession(session.id));
      if (ended) return;
      pauseRequest = false;
      setStatus(s.status);
    } catch (e) {
      if (ended) return;
      pauseRequest = false;
      setStatus(statusEl.dataset.status ?? session.status);
      stopMsg.error(
        `${resume ? "Not resumed" : "Not paused"}. ` +
          describeError(e, {
            409: "The session is no longer running: reload the page to see its final state.",
            504: "The runtime did not answer in time: check the status above before trying again; Stop and E-stop still work.",
          }),
      );
    } finally {
      pauseRequest = false;
      if (!ended) pauseBtn.disabled = !canForce || estopBtn.disabled;
    }
  });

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
    pauseBtn.disabled = true;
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
      pauseBtn.disabled = !canForce;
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
