import type { PageContext } from "../app";
import { ApiError, describeError } from "../api";
import { h, messageBox, setChildren } from "../dom";
import { errorItems, errorMessages, paramForm, problemList } from "../paramForm";
import { MAY_EDIT_PRESETS, presetInputs, presetLabel, sendsParam, versionLine } from "../presets";
import type { ControllerInfo, Device, Patient, Preset } from "../types";
import { debounce, field } from "../ui";
import { formatDateTime } from "../units";

/** Device statuses that latch until reset. */
const STOPPED_STATUSES = ["protective_stop", "estop"];

export async function sessionNewPage(root: HTMLElement, ctx: PageContext): Promise<void> {
  ctx.setTitle("New session");
  const api = ctx.app.api;
  const wantedPatient = Number(ctx.query.get("patient_id")) || null;

  const patientSearch = h("input", { type: "search", id: "ns-patient-search", placeholder: "Filter by code or name", autocomplete: "off" });
  const patientSel = h("select", { id: "ns-patient", testid: "new-session-patient", required: true });
  const patientField = field("Patient", patientSel);
  const patientMsg = messageBox();

  const deviceSel = h("select", { id: "ns-device", testid: "new-session-device", required: true });
  const deviceField = field("Device", deviceSel, { hint: "Only online devices can be used." });
  const deviceInfo = h("div", { class: "device-info muted", testid: "new-session-device-info", "aria-live": "polite" });
  const deviceRefresh = h("button", { type: "button", class: "btn btn-small" }, "Refresh devices");
  const deviceMsg = messageBox("new-session-device-error");
  // Leaving a latched protective stop is a deliberate, two-step action.
  const resetBtn = h("button", { type: "button", class: "btn btn-small", testid: "device-reset" }, "Reset protective stop…");
  const resetConfirm = h("button", { type: "button", class: "btn btn-small btn-danger", testid: "device-reset-confirm" }, "Confirm reset");
  const resetCancel = h("button", { type: "button", class: "btn btn-small" }, "Cancel");
  const resetAsk = h(
    "div",
    { class: "msg msg-info reset-ask", role: "group", "aria-label": "Confirm device reset" },
    h("p", null, "Reset only once the cause of the stop is understood and the patient and device are safe."),
    h("div", { class: "actions" }, resetConfirm, resetCancel),
  );
  resetAsk.hidden = true;
  resetBtn.hidden = true;

  const controllerSel = h("select", { id: "ns-controller", testid: "new-session-controller", required: true });
  const controllerField = field("Controller", controllerSel);
  const controllerDesc = h("div", { class: "muted" });
  const controllerMsg = messageBox();

  // A preset of the chosen patient for the chosen controller fills the parameters; the session records its version.
  const presetSel = h("select", { id: "ns-preset", testid: "new-session-preset" });
  const presetField = field("Preset", presetSel, {
    hint: "The patient's saved parameters for this controller. Choosing one fills the parameters below; what you change there is sent on top of it.",
  });
  const presetInfo = h("div", { class: "muted", testid: "new-session-preset-info", "aria-live": "polite" });
  const presetMsg = messageBox("new-session-preset-error");

  // Clinicians save the form's parameters as a new preset of the patient (only values that differ from the defaults).
  const mayEditPresets = MAY_EDIT_PRESETS.has(ctx.app.user?.role ?? "");
  const saveName = h("input", { type: "text", id: "ns-save-name", maxlength: "100", autocomplete: "off", testid: "preset-save-name" });
  const saveNote = h("input", { type: "text", id: "ns-save-note", maxlength: "2000", autocomplete: "off", testid: "preset-save-note" });
  const saveNameField = field("Preset name", saveName);
  const saveNoteField = field("Note", saveNote, { hint: "Why these values; shown with the preset's version." });
  const saveBtn = h("button", { type: "button", class: "btn", testid: "preset-save" }, "Save as preset");
  const saveMsg = messageBox("preset-save-msg");
  const saveBox = mayEditPresets
    ? h(
        "details",
        { class: "ns-step preset-save", testid: "preset-save-box" },
        h("summary", null, "Save these parameters as a preset…"),
        h("div", { class: "grid-2" }, saveNameField.wrap, saveNoteField.wrap),
        h("div", { class: "actions" }, saveBtn),
        saveMsg.el,
      )
    : null;

  // Who watches the patient decides what the device does if the dashboard's server goes away (docs/safety.md).
  const supervisionRadio = (value: "remote" | "local", label: string, checked: boolean) =>
    h("label", { class: "radio" },
      h("input", { type: "radio", name: "ns-supervision", value, checked, testid: `supervision-${value}` }), " ", label);
  const supervisionBox = h(
    "fieldset",
    { class: "ns-step supervision", testid: "supervision" },
    h("legend", null, "Supervision"),
    supervisionRadio("remote", "From this dashboard only: pause the session if the server is unreachable for 5 s", true),
    supervisionRadio("local", "A therapist stays at the device (E-stop in reach): keep the session running", false),
  );
  const selectedSupervision = (): "remote" | "local" =>
    (supervisionBox.querySelector("input:checked") as HTMLInputElement | null)?.value === "local" ? "local" : "remote";

  const taskInput = h("textarea", { id: "ns-task", rows: 2, maxlength: 500, testid: "new-session-task",
    placeholder: "e.g. elbow flexion-extension with the healthy arm leading, 20 repetitions" });
  const taskField = field("Task", taskInput, { hint: "What the patient is asked to do; kept with the session's record." });

  const paramsBox = h("fieldset", { class: "params", testid: "params-form" }, h("legend", null, "Parameters"));
  const startBtn = h("button", { type: "submit", class: "btn btn-primary btn-large", testid: "start-session" }, "Start session");
  const startMsg = messageBox("start-session-error");

  const form = h(
    "form",
    { class: "card new-session", novalidate: true, "aria-labelledby": "ns-title" },
    h("h1", { id: "ns-title" }, "New therapy session"),
    h(
      "section",
      { class: "ns-step", "aria-label": "Patient" },
      h("div", { class: "field" }, h("label", { for: "ns-patient-search" }, "Find patient"), patientSearch),
      patientField.wrap,
      patientMsg.el,
    ),
    h(
      "section",
      { class: "ns-step", "aria-label": "Device" },
      deviceField.wrap,
      deviceInfo,
      h("div", { class: "actions" }, deviceRefresh, resetBtn),
      resetAsk,
      deviceMsg.el,
    ),
    h("section", { class: "ns-step", "aria-label": "Controller" }, controllerField.wrap, controllerDesc, controllerMsg.el),
    h("section", { class: "ns-step", "aria-label": "Preset" }, presetField.wrap, presetInfo, presetMsg.el),
    supervisionBox,
    h("section", { class: "ns-step", "aria-label": "Task" }, taskField.wrap),
    paramsBox,
    saveBox,
    startMsg.el,
    h("div", { class: "actions" }, startBtn),
  );
  setChildren(root, form);

  // ---- state ----
  let patients: Patient[] = [];
  let devices: Device[] = [];
  let controllers: ControllerInfo[] = [];
  const paramsForm = paramForm(ctx.onCleanup);
  let presets: Preset[] = [];
  let preset: Preset | null = null; // the one chosen: its newest version fills the form and is sent

  // ---- patients ----
  const fillPatients = (keep: string) => {
    setChildren(
      patientSel,
      h("option", { value: "" }, patients.length ? "— choose a patient —" : "— no patient found —"),
      patients.map((p) => h("option", { value: String(p.id) }, `${p.code} — ${p.full_name}`)),
    );
    if (keep && patients.some((p) => String(p.id) === keep)) patientSel.value = keep;
  };
  const loadPatients = async (q: string) => {
    try {
      const page = await api.listPatients({ q: q || undefined, limit: 200 }, ctx.signal);
      patients = page.items;
      const keep = patientSel.value || (wantedPatient ? String(wantedPatient) : "");
      if (wantedPatient && !q && !patients.some((p) => p.id === wantedPatient)) {
        try {
          patients.unshift(await api.getPatient(wantedPatient, ctx.signal));
        } catch {
          /* not found: just not preselected */
        }
      }
      fillPatients(keep);
      patientMsg.clear();
      if (page.total > page.items.length) patientMsg.info(`Showing ${page.items.length} of ${page.total} patients; type to filter.`);
    } catch (e) {
      if (ctx.signal.aborted) return;
      patientMsg.error(`Could not load the patients. ${describeError(e)}`);
    }
  };
  const onPatientSearch = debounce(() => void loadPatients(patientSearch.value.trim()), 250);
  patientSearch.addEventListener("input", onPatientSearch);
  ctx.onCleanup(onPatientSearch.cancel);

  // ---- devices ----
  const selectedDevice = () => devices.find((d) => d.device_id === deviceSel.value) ?? null;
  const showDeviceInfo = () => {
    const d = selectedDevice();
    const stopped = !!d && d.online && STOPPED_STATUSES.includes(d.status);
    resetBtn.hidden = !stopped;
    if (!stopped) resetAsk.hidden = true;
    if (!d) {
      deviceInfo.textContent = devices.length ? "" : "No device is registered. Start a device (simulator or hardware) and refresh.";
      return;
    }
    deviceInfo.textContent = describeDevice(d);
  };
  const fillDevices = () => {
    const keep = deviceSel.value;
    const online = devices.filter((d) => d.online);
    setChildren(
      deviceSel,
      h("option", { value: "" }, online.length ? "— choose a device —" : "— no device online —"),
      devices.map((d) => {
        const state = !d.online ? "offline" : d.runtime_online === false ? `${d.status}, no control runtime` : d.status;
        const label = d.name ? `${d.name}, ${d.device_id}` : `${d.device_id} (${d.kind}, not registered)`;
        const where = d.location ? ` · ${d.location}` : "";
        const o = h("option", { value: d.device_id }, `${label}${where} — ${state}`);
        o.disabled = !d.online;
        return o;
      }),
    );
    if (keep && online.some((d) => d.device_id === keep)) deviceSel.value = keep;
    else if (online.length === 1 || (!keep && online.length)) deviceSel.value = online[0].device_id;
    showDeviceInfo();
  };
  const loadDevices = async () => {
    deviceRefresh.disabled = true;
    try {
      devices = await api.listDevices(ctx.signal);
      deviceMsg.clear();
      fillDevices();
      if (!devices.some((d) => d.online)) deviceMsg.info("No device is online. Start a device (simulator or hardware), then refresh.");
    } catch (e) {
      if (ctx.signal.aborted) return;
      deviceMsg.error(`Could not load the devices. ${describeError(e)}`);
    } finally {
      deviceRefresh.disabled = false;
    }
  };
  deviceRefresh.addEventListener("click", () => void loadDevices().then(fillControllers));
  resetBtn.addEventListener("click", () => {
    resetAsk.hidden = false;
    resetConfirm.focus();
  });
  resetCancel.addEventListener("click", () => {
    resetAsk.hidden = true;
    resetBtn.focus();
  });
  resetConfirm.addEventListener("click", async () => {
    const d = selectedDevice();
    if (!d) return;
    resetConfirm.disabled = true;
    deviceMsg.clear();
    try {
      await api.resetDevice(d.device_id);
      resetAsk.hidden = true;
      await loadDevices();
      fillControllers();
      const now = selectedDevice();
      if (now && STOPPED_STATUSES.includes(now.status)) deviceMsg.info("Reset sent; the device has not reported it yet. Refresh in a moment.");
      else deviceMsg.info(`Device ${d.device_id} was reset.`);
    } catch (e) {
      deviceMsg.error(
        `The device was not reset. ${describeError(e, {
          409: "A session may still be running on it, or its runtime refused: stop the session or check the runtime, then try again.",
          504: "Its control runtime did not answer: check that it is running, then try again.",
        })}`,
      );
    } finally {
      resetConfirm.disabled = false;
    }
  });

  // ---- controllers & params ----
  const fillControllers = () => {
    const d = selectedDevice();
    const keep = controllerSel.value;
    const usable = d ? controllers.filter((c) => !c.device_kinds?.length || c.device_kinds.includes(d.kind)) : controllers;
    setChildren(
      controllerSel,
      usable.length ? null : h("option", { value: "" }, d ? `— no controller for ${d.kind} —` : "— no controller —"),
      usable.map((c) => h("option", { value: c.name }, c.title ? `${c.title} (${c.name})` : c.name)),
    );
    if (keep && usable.some((c) => c.name === keep)) controllerSel.value = keep;
    buildParams();
    if (controllerSel.value !== keep) void loadPresets(null);
  };

  const buildParams = () => {
    const c = controllers.find((x) => x.name === controllerSel.value);
    controllerDesc.textContent = c
      ? c.device_kinds?.length
        ? `For devices: ${c.device_kinds.join(", ")}.`
        : ""
      : "";
    // keep values the user typed when switching back and forth between controllers (same name and kind)
    const groups = paramsForm.build(c?.params_schema, { keepTyped: true });
    setChildren(
      paramsBox,
      h("legend", null, "Parameters"),
      groups ?? h("p", { class: "muted" }, c ? "This controller has no parameters." : "Choose a controller to see its parameters."),
      groups
        ? h(
            "div",
            { class: "actions" },
            h("button", { type: "button", class: "btn btn-small", onclick: () => paramsForm.resetDefaults() }, "Reset to defaults"),
            h("span", { class: "hint" }, "Only values you change are sent; the others keep their defaults."),
          )
        : null,
    );
  };

  // ---- presets ----
  /** Fill the parameter form with the preset's version: its values, the defaults for the others. */
  const applyPreset = (p: Preset) => paramsForm.fill(presetInputs(paramsForm.specs, p.latest.params));
  const choosePreset = (p: Preset | null) => {
    const changed = (p?.id ?? null) !== (preset?.id ?? null);
    preset = p;
    presetField.setError(null);
    presetInfo.textContent = p ? versionLine(p, formatDateTime) : "";
    if (p && changed) applyPreset(p);
  };
  const fillPresets = (select: number | null) => {
    setChildren(
      presetSel,
      h("option", { value: "" }, presets.length ? "— none: start from the defaults —" : "— no preset for this patient and controller —"),
      presets.map((p) => h("option", { value: String(p.id) }, presetLabel(p))),
    );
    presetSel.disabled = !presets.length;
    const found = presets.find((p) => p.id === select) ?? null;
    presetSel.value = found ? String(found.id) : "";
    choosePreset(found);
  };
  let presetsAsked = 0;
  /** The chosen patient's presets for the chosen controller; `select` keeps (or picks) one of them. */
  const loadPresets = async (select: number | null = preset?.id ?? null) => {
    const pid = Number(patientSel.value);
    const controller = controllerSel.value;
    const asked = ++presetsAsked;
    let rows: Preset[] = [];
    if (pid && controller) {
      try {
        rows = await api.listPresets(pid, { controller }, ctx.signal);
        presetMsg.clear();
      } catch (e) {
        if (ctx.signal.aborted) return;
        presetMsg.error(`Could not load the presets. ${describeError(e)}`);
      }
    } else presetMsg.clear();
    if (asked !== presetsAsked) return; // the patient or controller changed meanwhile
    presets = rows;
    fillPresets(select);
  };
  presetSel.addEventListener("change", () => choosePreset(presets.find((p) => String(p.id) === presetSel.value) ?? null));


  deviceSel.addEventListener("change", () => {
    showDeviceInfo();
    fillControllers();
    deviceField.setError(null);
  });
  controllerSel.addEventListener("change", () => {
    buildParams();
    controllerField.setError(null);
    void loadPresets(null);
  });
  patientSel.addEventListener("change", () => {
    patientField.setError(null);
    void loadPresets(null);
  });

  const loadControllers = async () => {
    try {
      controllers = await api.listControllers(ctx.signal);
      controllerMsg.clear();
    } catch (e) {
      if (ctx.signal.aborted) return;
      controllerMsg.error(`Could not load the controllers. ${describeError(e)}`);
    }
  };

  /**
   * Check every parameter field (refusals go to `bad`) and return the values to send: those that differ from
   * the preset's version when one is given, else from the defaults (the server applies those; model values
   * come from the patient and the device). A pair changed on any axis is sent whole, as a list.
   */
  const readParams = (presetParams: Record<string, unknown> | null, bad: (el: HTMLElement, text: string) => void) =>
    paramsForm.read((spec, raw) => sendsParam(spec, raw, presetParams), bad);

  // ---- save as preset ----
  saveBtn.addEventListener("click", async () => {
    paramsForm.cancelPending();
    saveMsg.clear();
    saveNameField.setError(null);
    const pid = Number(patientSel.value);
    const ctl = controllers.find((c) => c.name === controllerSel.value);
    const name = saveName.value.trim();
    if (!pid || !ctl) {
      saveMsg.error("Choose the patient and the controller first.");
      return;
    }
    if (!name) {
      saveNameField.setError("Name the preset.");
      saveName.focus();
      return;
    }
    const problems = problemList();
    const params = readParams(null, problems.bad);
    if (problems.texts.length) {
      saveMsg.error(`Not saved: ${problems.texts.join("; ")}. Correct the highlighted fields, then save again.`);
      problems.focusFirst();
      return;
    }
    saveBtn.disabled = true;
    try {
      const created = await api.createPreset(pid, { name, controller: ctl.name, params, note: saveNote.value.trim() });
      saveName.value = "";
      saveNote.value = "";
      await loadPresets(created.id);
      saveMsg.info(`Saved as preset “${created.name}” (version 1); the session will start from it.`);
    } catch (e) {
      if (ctx.signal.aborted) return;
      if (e instanceof ApiError && e.status === 409) {
        saveNameField.setError(e.message);
        saveName.focus();
      } else if (e instanceof ApiError && e.status === 422 && placeFieldErrors(e).placed) {
        saveMsg.error(`Not saved: the server refused a value (${errorMessages(e)}). Correct the highlighted field and save again.`);
        (form.querySelector("[aria-invalid=true]") as HTMLElement | null)?.focus();
      } else saveMsg.error(describeError(e));
    } finally {
      saveBtn.disabled = false;
    }
  });

  // ---- start ----
  form.addEventListener("submit", async (ev) => {
    ev.preventDefault();
    paramsForm.cancelPending();
    startMsg.clear();
    const problems = problemList();
    const bad = problems.bad;
    const pid = Number(patientSel.value);
    if (!pid) {
      patientField.setError("Choose the patient.");
      bad(patientSel, "choose a patient");
    }
    const dev = selectedDevice();
    if (!dev) {
      deviceField.setError("Choose an online device.");
      bad(deviceSel, "choose a device");
    } else if (!dev.online) {
      deviceField.setError("This device is offline: start it or choose another one.");
      bad(deviceSel, "the device is offline");
    }
    const ctl = controllers.find((c) => c.name === controllerSel.value);
    if (!ctl) {
      controllerField.setError("Choose a controller.");
      bad(controllerSel, "choose a controller");
    }
    const chosen = preset;
    const params = readParams(chosen ? chosen.latest.params : null, bad);
    if (problems.texts.length) {
      startMsg.error(`Not started: ${problems.texts.join("; ")}. Correct the highlighted fields, then press Start again.`);
      problems.focusFirst();
      return;
    }

    startBtn.disabled = true;
    startBtn.textContent = "Starting…";
    startMsg.info("Starting the session on the device…");
    try {
      const s = await api.createSession({
        patient_id: pid, device_id: dev!.device_id, controller: ctl!.name, params, supervision: selectedSupervision(),
        task: taskInput.value.trim(),
        ...(chosen ? { preset_version_id: chosen.latest.id } : {}),
      });
      ctx.app.navigate(`/sessions/${s.id}`);
    } catch (e) {
      if (ctx.signal.aborted) return;
      startMsg.clear();
      if (e instanceof ApiError) handleStartError(e);
      else startMsg.error(describeError(e));
    } finally {
      startBtn.disabled = false;
      startBtn.textContent = "Start session";
    }
  });

  /** Put each of a 422's messages next to its field (a parameter, the patient, device, controller or preset). */
  function placeFieldErrors(e: ApiError): { placed: number } {
    const pageFields: Record<string, { setError(text: string | null): void }> = {
      patient_id: patientField, device_id: deviceField, controller: controllerField,
      preset_id: presetField, preset_version_id: presetField,
    };
    let placed = 0;
    for (const fe of errorItems(e)) {
      const pageField = fe.field !== null && Object.hasOwn(pageFields, fe.field) ? pageFields[fe.field] : null;
      if (pageField) {
        pageField.setError(fe.message);
        placed++;
      } else placed += paramsForm.placeError(fe);
    }
    return { placed };
  }

  function handleStartError(e: ApiError): void {
    if (e.status === 422) {
      const { placed } = placeFieldErrors(e);
      const first = form.querySelector("[aria-invalid=true]") as HTMLElement | null;
      first?.focus();
      startMsg.error(
        placed
          ? `Not started: the server refused a value (${errorMessages(e)}). Correct the highlighted field and press Start again.`
          : describeError(e, { 422: "Check the parameters and press Start again." }),
      );
      return;
    }
    const hints: Record<number, string> = {
      404: "The patient or device no longer exists: reload the page and choose again.",
      409: "Once that is resolved (stop the other session, reset the device, or choose another one), press Start again.",
      504: "The device's control runtime did not answer in time: check that it is running, then press Start again.",
    };
    startMsg.error(describeError(e, hints));
    if (e.status === 404 || e.status === 409) void loadDevices().then(fillControllers).then(() => loadPresets());
  }

  await Promise.all([loadPatients(""), loadDevices(), loadControllers()]);
  if (ctx.signal.aborted) return;
  fillControllers();
  await loadPresets(null);
}


/** One line about a device: kind, state, and the useful parts of its info. */
export function describeDevice(d: Device): string {
  const info = d.info ?? {};
  const parts: string[] = [d.kind, d.online ? "online" : "offline", `status: ${d.status.replace(/_/g, " ")}`];
  if (d.runtime_online === false) parts.push("no control runtime: start it before starting a session");
  if (typeof info.dof === "number") parts.push(`${info.dof} DOF`);
  if (typeof info.rate_hz === "number") parts.push(`${info.rate_hz} Hz`);
  if (Array.isArray(info.emg_channels) && info.emg_channels.length) parts.push(`sEMG: ${info.emg_channels.join(", ")}`);
  if (typeof info.description === "string" && info.description) parts.push(info.description);
  return parts.join(" · ");
}
