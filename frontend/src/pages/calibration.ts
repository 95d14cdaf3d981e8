// The patient page's sEMG calibration: run an MVC trial on an online device, follow it, list past trials.
// The trial runs in the device's control runtime; the values of the newest one on a device's channels
// normalise the next session's sEMG there.

import type { PageContext } from "../app";
import { describeError } from "../api";
import { h, messageBox, setChildren } from "../dom";
import { calibrationLiveUrl } from "../live";
import { table } from "../ui";
import type { Calibration, Device, Patient } from "../types";
import { fmt, formatDateTime } from "../units";

const POLL_MS = 300;
const MAY_CALIBRATE = new Set(["clinician", "therapist"]);

function channelsOf(d: Device): string[] {
  const ch = d.info?.["emg_channels"];
  return Array.isArray(ch) ? ch.map(String) : [];
}

function valuesText(c: Calibration): string {
  if (c.status === "failed") return c.error || "failed";
  if (!c.mvc_mV) return "running…";
  return c.channels.map((name, i) => `${name} ${fmt(c.mvc_mV![i], 3)} mV`).join(", ");
}

export function calibrationSection(patient: Patient, ctx: PageContext): HTMLElement {
  const api = ctx.app.api;
  const msg = messageBox("calibration-error");
  const list = h("div", { class: "list-area" }, h("p", { class: "loading" }, "Loading calibrations…"));
  const deviceSel = h("select", { id: "cal-device", testid: "calibration-device" });
  const duration = h("input", { id: "cal-duration", type: "number", min: "1", max: "60", step: "1", value: "5", testid: "calibration-duration" });
  const runBtn = h("button", { type: "button", class: "btn", testid: "calibration-run" }, "Run MVC trial");
  const progress = h("progress", { max: "1", value: "0", hidden: true, testid: "calibration-progress" });
  const status = h("p", { class: "muted", "aria-live": "polite", testid: "calibration-status" });
  // live effort: one meter per channel, the envelope (mV) against the largest seen in this trial
  const meters = h("div", { class: "effort", testid: "calibration-live" });
  const mayRun = MAY_CALIBRATE.has(ctx.app.user?.role ?? "");

  const form = mayRun
    ? h(
        "div",
        { class: "calibration-form" },
        h("div", { class: "field" }, h("label", { for: "cal-device" }, "Device"), deviceSel),
        h("div", { class: "field" }, h("label", { for: "cal-duration" }, "Trial length (s)"), duration),
        h("div", { class: "actions" }, runBtn),
        progress,
        meters,
        status,
      )
    : h("p", { class: "muted" }, "Clinicians and therapists run calibrations.");

  const loadList = async () => {
    try {
      const rows = await api.listCalibrations(patient.id, ctx.signal);
      setChildren(
        list,
        table(
          "calibrations-table",
          `MVC calibrations of ${patient.code}`,
          ["When", "Device", "Result"],
          rows.map((c) => [formatDateTime(c.created_at), c.device_id, valuesText(c)]),
          "No calibration yet: sessions use the device's nominal sEMG normalisation.",
        ),
      );
    } catch (e) {
      if (ctx.signal.aborted) return;
      msg.error(`Could not load the calibrations. ${describeError(e)}`);
    }
  };

  const loadDevices = async () => {
    try {
      const devices = (await api.listDevices(ctx.signal)).filter((d) => d.online && channelsOf(d).length);
      setChildren(
        deviceSel,
        devices.length
          ? devices.map((d) => h("option", { value: d.device_id }, `${d.device_id} (${channelsOf(d).join(", ")})`))
          : h("option", { value: "" }, "— no online device with sEMG —"),
      );
    } catch (e) {
      if (!ctx.signal.aborted) msg.error(`Could not load the devices. ${describeError(e)}`);
    }
  };

  runBtn.addEventListener("click", async () => {
    msg.clear();
    const seconds = Number(duration.value);
    if (!deviceSel.value) return msg.error("Choose an online device with sEMG first.");
    if (!(seconds >= 1 && seconds <= 60)) return msg.error("The trial lasts 1 to 60 s: correct its length.");
    runBtn.disabled = true;
    try {
      let c = await api.startCalibration(patient.id, deviceSel.value, seconds);
      const live = watchEffort(c);
      const t0 = performance.now();
      progress.hidden = false;
      status.textContent = "Ask the patient to contract as hard as they can, and hold it…";
      while (c.status === "running" && !ctx.signal.aborted) {
        await new Promise((r) => setTimeout(r, POLL_MS));
        progress.value = Math.min(1, (performance.now() - t0) / 1000 / seconds);
        c = await api.getCalibration(patient.id, c.id, ctx.signal);
      }
      live?.close();
      progress.hidden = true;
      if (c.status === "done") status.textContent = `Calibrated: ${valuesText(c)}. The next session on ${c.device_id} uses it.`;
      else msg.error(`The trial failed: ${c.error}. Check the electrodes and try again.`);
      await loadList();
    } catch (e) {
      if (!ctx.signal.aborted) msg.error(`The trial did not start. ${describeError(e)}`);
      progress.hidden = true;
    } finally {
      runBtn.disabled = false;
    }
  });

  /** Open the trial's live socket and move one meter per channel with its envelope. */
  function watchEffort(c: Calibration): WebSocket | null {
    const token = api.tokens.get();
    if (!token) return null;
    const rows = c.channels.map((name) => {
      const meter = h("meter", { min: "0", max: "1", value: "0", testid: `effort-${name}` });
      const value = h("span", { class: "effort-value" }, "—");
      return { name, meter, value, peak: 1e-6, row: h("div", { class: "effort-row" }, h("span", null, name), meter, value) };
    });
    setChildren(meters, rows.map((r) => r.row));
    const ws = new WebSocket(calibrationLiveUrl(window.location, patient.id, c.id, token));
    ws.onmessage = (ev) => {
      let msg: { type?: string; series?: Record<string, Array<number | null>> };
      try {
        msg = JSON.parse(String(ev.data));
      } catch {
        return;
      }
      if (msg.type !== "telemetry" || !msg.series) return;
      for (const r of rows) {
        const values = (msg.series[`mvc_envelope_${r.name}`] ?? []).filter((v): v is number => typeof v === "number");
        if (!values.length) continue;
        const latest = values[values.length - 1];
        r.peak = Math.max(r.peak, ...values);
        r.meter.max = r.peak;
        r.meter.value = latest;
        r.value.textContent = `${fmt(latest, 3)} mV`;
      }
    };
    return ws;
  }

  void loadList();
  if (mayRun) void loadDevices();
  return h(
    "section",
    { class: "card", "aria-labelledby": "pt-calibration", testid: "calibration" },
    h("h2", { id: "pt-calibration" }, "sEMG calibration (MVC)"),
    form,
    msg.el,
    list,
  );
}
