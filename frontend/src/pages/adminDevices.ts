import type { PageContext } from "../app";
import { deviceState, registerPrefill } from "../admin";
import { describeError } from "../api";
import { badge, h, messageBox, setChildren } from "../dom";
import type { Device, DeviceRecord, DeviceRegister } from "../types";
import { confirmAsk, field, formCard, showSaveError, table, type Field } from "../ui";

const STATE_LABEL = { registered: "registered", retired: "retired", unregistered: "not registered" } as const;
const RECORD_FIELDS: Array<{ name: keyof DeviceRecord; label: string; hint?: string; max: number }> = [
  { name: "name", label: "Name", hint: "What the staff call it, e.g. “Elbow exoskeleton, bay 1”.", max: 200 },
  { name: "location", label: "Location", max: 200 },
  { name: "serial_number", label: "Serial number", max: 100 },
  { name: "notes", label: "Notes", max: 5000 },
];

export async function adminDevicesPage(root: HTMLElement, ctx: PageContext): Promise<void> {
  ctx.setTitle("Devices");
  const api = ctx.app.api;
  let showRetired = ctx.query.get("retired") === "1";

  const msg = messageBox("devices-msg");
  const panel = h("div", { id: "device-panel" });
  const listArea = h("div", { class: "list-area admin-list", "aria-busy": "true" }, h("p", { class: "loading" }, "Loading devices…"));
  const newBtn = h(
    "button",
    { type: "button", class: "btn btn-primary", "aria-controls": "device-panel", testid: "register-device-toggle" },
    "Register a device",
  );
  const retiredBox = h("input", { type: "checkbox", id: "devices-show-retired", checked: showRetired, testid: "devices-show-retired" });
  const refresh = h("button", { type: "button", class: "btn btn-small", onclick: () => void load() }, "Refresh");

  const closePanel = (focus?: HTMLElement | null) => {
    setChildren(panel);
    focus?.focus();
  };
  const openForm = (mode: "register" | "edit", initial: DeviceRegister, opener: HTMLElement) => {
    setChildren(
      panel,
      deviceForm(ctx, mode, initial, () => closePanel(opener), async (d) => {
        closePanel();
        await load();
        msg.info(mode === "register" ? `Device ${d.device_id} is registered.` : `Device ${d.device_id} is saved.`);
      }),
    );
    (panel.querySelector("input:not([disabled])") as HTMLElement | null)?.focus();
  };
  newBtn.addEventListener("click", () =>
    openForm("register", { device_id: "", kind: "", name: "", location: "", serial_number: "", notes: "" }, newBtn),
  );

  setChildren(
    root,
    h("div", { class: "page-head" }, h("h1", null, "Devices"), newBtn),
    h(
      "p",
      { class: "muted" },
      "The clinic's register merged with the devices on the bus. A retired device stays on record but cannot start sessions.",
    ),
    panel,
    h("div", { class: "toolbar" }, h("label", { for: "devices-show-retired", class: "check" }, retiredBox, " Show retired devices"), refresh),
    msg.el,
    listArea,
  );

  const setRetired = async (d: Device, retired: boolean) => {
    msg.clear();
    try {
      await api.updateDevice(d.device_id, { retired });
      closePanel();
      await load();
      msg.info(retired ? `Device ${d.device_id} is retired${showRetired ? "" : " (tick “Show retired devices” to see it)"}.` : `Device ${d.device_id} is back in service.`);
    } catch (e) {
      closePanel();
      msg.error(describeError(e));
    }
  };

  const actions = (d: Device): HTMLElement => {
    const btn = (label: string, testid: string, onclick: (ev: Event) => void, primary = false) =>
      h("button", { type: "button", class: primary ? "btn btn-small btn-primary" : "btn btn-small", testid: `${testid}-${d.device_id}`, onclick }, label);
    const state = deviceState(d);
    if (state === "unregistered") {
      return btn("Register", "device-register", (ev) => openForm("register", registerPrefill(d), ev.currentTarget as HTMLElement), true);
    }
    if (state === "retired") return btn("Bring back", "device-unretire", () => void setRetired(d, false));
    const retire = btn("Retire…", "device-retire", () => {
      const ask = confirmAsk({
        text: `Retire ${d.name || d.device_id}? It stays on record but can no longer start sessions.${d.online ? " It is online now." : ""}`,
        confirmLabel: "Retire device",
        testid: "retire-ask",
        onConfirm: () => setRetired(d, true),
        onCancel: () => closePanel(retire),
      });
      setChildren(panel, ask.el);
      ask.focus();
    });
    return h("span", { class: "inline-controls" }, btn("Edit", "device-edit", (ev) => openForm("edit", d, ev.currentTarget as HTMLElement)), retire);
  };

  let seq = 0;
  const load = async () => {
    const mine = ++seq;
    listArea.setAttribute("aria-busy", "true");
    try {
      const devices = await api.listDevices(ctx.signal, { includeRetired: showRetired });
      if (mine !== seq) return;
      setChildren(
        listArea,
        table(
          "devices-table",
          "Devices",
          ["Device", "Online", "Kind", "Name", "Location", "Serial number", "Record", "Actions"],
          devices.map((d) => [
            h("span", { class: "code" }, d.device_id),
            d.online ? badge("online", "online", `device-online-${d.device_id}`) : badge("offline", "offline", `device-online-${d.device_id}`),
            d.kind || "—",
            d.name || "—",
            d.location || "—",
            d.serial_number || "—",
            badge(STATE_LABEL[deviceState(d)], deviceState(d), `device-state-${d.device_id}`),
            actions(d),
          ]),
          showRetired ? "No devices registered or on the bus." : "No devices in service or on the bus.",
        ),
      );
    } catch (e) {
      if (mine !== seq || ctx.signal.aborted) return;
      msg.error(`Could not load the devices. ${describeError(e)}`);
    } finally {
      if (mine === seq) listArea.setAttribute("aria-busy", "false");
    }
  };

  retiredBox.addEventListener("change", () => {
    showRetired = retiredBox.checked;
    msg.clear();
    ctx.app.router.updateQuery(new URLSearchParams(showRetired ? { retired: "1" } : {}));
    void load();
  });
  await load();
}

/** Register a device (id and kind as it says on the bus) or edit a registered one's record (id and kind fixed). */
function deviceForm(
  ctx: PageContext,
  mode: "register" | "edit",
  initial: DeviceRegister,
  cancel: () => void,
  saved: (d: Device) => Promise<void>,
): HTMLElement {
  const msg = messageBox("device-form-error");
  const editing = mode === "edit";
  const text = (name: string, value: string, max: number, testid: string) =>
    h("input", { type: "text", name, value, maxlength: String(max), autocomplete: "off", disabled: editing && (name === "device_id" || name === "kind"), testid });
  const fields: Record<string, Field<HTMLInputElement | HTMLTextAreaElement>> = {
    device_id: field("Device id", text("device_id", initial.device_id, 64, "device-form-id"), { hint: editing ? "Fixed: its id on the bus." : "Its id on the bus, e.g. pvsed-2." }),
    kind: field("Kind", text("kind", initial.kind, 32, "device-form-kind"), { hint: "pvsed, end_effector, cable_arm, …" }),
  };
  for (const f of RECORD_FIELDS) {
    const input =
      f.name === "notes"
        ? h("textarea", { name: f.name, rows: "2", maxlength: String(f.max), testid: "device-form-notes" })
        : text(f.name, initial[f.name], f.max, `device-form-${f.name.replace(/_/g, "-")}`);
    input.value = initial[f.name];
    fields[f.name] = field(f.label, input, { hint: f.hint ?? "Optional." });
  }
  const val = (k: string) => fields[k].input.value.trim();

  return formCard({
    title: editing ? `Edit ${initial.device_id}` : "Register a device",
    fields,
    msg,
    submitLabel: editing ? "Save" : "Register device",
    testid: "device-form",
    onCancel: cancel,
    onSubmit: async () => {
      const record: DeviceRecord = { name: val("name"), location: val("location"), serial_number: val("serial_number"), notes: val("notes") };
      if (!editing) {
        const missing = (["device_id", "kind"] as const).filter((k) => !val(k));
        for (const k of missing) fields[k].setError(k === "device_id" ? "Enter the device's id on the bus." : "Enter the device's kind.");
        if (missing.length) return fields[missing[0]].input.focus();
      }
      try {
        const d = editing
          ? await ctx.app.api.updateDevice(initial.device_id, record)
          : await ctx.app.api.registerDevice({ device_id: val("device_id"), kind: val("kind"), ...record });
        await saved(d);
      } catch (e) {
        showSaveError(e, fields, msg, { 409: "Edit the registered device instead, or choose another id." });
      }
    },
  });
}
