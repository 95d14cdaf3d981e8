// The session page once the session has ended: whole-session charts, events, summary, 3D replay, export, report.

import type { PageContext } from "../app";
import { ApiError, describeError } from "../api";
import { SessionCharts } from "../charts";
import { h, setChildren } from "../dom";
import { modeInfo, modeShares, MODES } from "../modes";
import { describeDefault, displayParam, fieldsFromSchema, withDefaults, type FieldSpec } from "../params";
import { formatReadout, paramUnits, sessionLayout, type ReadoutDef, type SessionLayout } from "../layouts";
import { viewerIframe, viewerUnavailable } from "../viewerFrame";
import { clampTime, formatReplayTime, KEY_STEP_S, keyTime, PAGE_STEP_S, PLAY_TICK_MS, ReplayClock, replayReadouts, ReplaySeeker, SPEEDS } from "../replay";
import { type ControllerInfo, type ReplayFrame, type Session, type Telemetry } from "../types";
import { facts, statusBadge, table } from "../ui";
import { formatDateTime, formatDuration, sessionDurationSeconds } from "../units";
import { EventList, exportButton, legend, sessionHeading, summaryCard, supervisionText, setModeDisplay } from "./sessionParts";

/** Width of the review's charts on paper (CSS px): A4 portrait inside the print stylesheet's 12 mm margins. */
const PRINT_CHART_WIDTH = 680;

export async function renderReview(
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
      setChildren(frameBox, viewerIframe(v.url, `3D replay of the arm, session ${session.id}`));
      seeker.seek(Number(slider.value)); // the readouts of the first sample, once the viewer is connected
    })
    .catch((e) => {
      if (ctx.signal.aborted) return;
      viewerUnavailable(frameBox, e);
    });
}
