"""A recording drawn as one figure: what a researcher looks at before reading numbers.

``draw(controller, t, series, title)`` returns a matplotlib figure of any recording in the canonical format
(``devices.protocol.columns``; a ``controllers.simulate`` run, a backend export), one panel per kind of
quantity, time on a shared axis:

- tracking: each joint's reference, measured angle and commanded angle (deg); for the task-space laws the
  handle's x, y against the target (mm), and for prescribed performance the error inside its ±bound (mm);
- stiffness: applied and reference, in the column's own unit;
- torque: commanded motor torque and the patient's torque (N·m);
- the law's index (TPI, φ, the mapping's share of assistance) over a strip of the assistance mode shown,
  coloured as on the dashboard;
- the normalised sEMG envelopes.

Only the columns the recording holds with data are drawn, so a panel never shows an empty axis.
``python -m controllers.simulate.plot REC.csv [-o FIG.png]`` draws a recording file;
``python -m controllers.simulate … --plot FIG.png`` draws the run it has just made.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Mapping

import numpy as np

from devices.protocol.columns import COLUMNS_BY_CONTROLLER, MODE, mode_name, units as column_units
from devices.protocol.recording import RecordingError, read_csv

# the dashboard's mode colours (frontend/src/modes.ts), so that a figure and the live view agree
MODE_COLOURS = {"patient_in_charge": "#237a35", "cooperation": "#f0a202", "robot_in_charge": "#d63b3b"}
MODE_LABELS = {"patient_in_charge": "patient in charge", "cooperation": "cooperation",
               "robot_in_charge": "robot in charge"}
INDEX_COLUMNS = ("tpi", "jsi_0", "share")  # the law's 0…1 index, one per law


def _pyplot():
    try:
        import matplotlib
    except ImportError:  # a runtime-only install: say what to add
        raise RuntimeError("drawing a recording needs matplotlib: pip install matplotlib "
                           "(make install includes it)") from None
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _has(series: Mapping[str, np.ndarray], name: str) -> bool:
    values = series.get(name)
    return values is not None and len(values) > 0 and bool(np.isfinite(values).any())


def _joints(series: Mapping[str, np.ndarray]) -> list[int]:
    return [i for i in range(8) if _has(series, f"q_{i}")]


def mode_spans(t: np.ndarray, codes: np.ndarray) -> list[tuple[float, float, str]]:
    """(start s, end s, mode name) of each stretch of one recorded mode; NaN (no mode yet) gives no span.
    A span ends where the next starts (the last at the last sample)."""
    spans: list[tuple[float, float, str]] = []
    if len(t) == 0:
        return spans
    start = 0
    for k in range(1, len(t) + 1):
        if k < len(t) and (codes[k] == codes[start] or (math.isnan(codes[k]) and math.isnan(codes[start]))):
            continue
        mode = mode_name(float(codes[start]))
        if mode:
            spans.append((float(t[start]), float(t[min(k, len(t) - 1)]), mode))
        start = k
    return spans


def draw(controller: str, t: np.ndarray, series: Mapping[str, np.ndarray], title: str = ""):
    """The figure of one recording (see the module docstring). ``series``: column name → (n,) values, as
    ``controllers.simulate.run`` or :func:`devices.protocol.recording.read_csv` give them."""
    if controller not in COLUMNS_BY_CONTROLLER:
        raise ValueError(f"unknown controller {controller!r}; expected one of {', '.join(COLUMNS_BY_CONTROLLER)}")
    plt = _pyplot()
    t = np.asarray(t, dtype=float)
    series = {name: np.asarray(values, dtype=float) for name, values in series.items()}
    units = column_units(controller)
    joints = _joints(series)
    emg = [name for name in units if name.startswith("emg_") and _has(series, name)]
    index = [name for name in INDEX_COLUMNS if _has(series, name)]
    panels = ["tracking"]
    if _has(series, "x") and _has(series, "x_ref"):
        panels.append("handle")
    if _has(series, "err_0") and _has(series, "bound_0"):
        panels.append("error")
    panels += [p for p, present in (("stiffness", _has(series, "stiffness_0")),
                                    ("torque", _has(series, "tau_cmd_0")),
                                    ("index", bool(index) or _has(series, MODE.name)),
                                    ("emg", bool(emg))) if present]
    heights = [0.8 if p == "emg" else 1.0 for p in panels]
    fig, axes = plt.subplots(len(panels), 1, figsize=(11, 2.1 * len(panels) + 0.8), sharex=True,
                             gridspec_kw={"height_ratios": heights}, squeeze=False)
    axes = {name: ax for name, ax in zip(panels, axes[:, 0])}
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]

    ax = axes["tracking"]
    for i in joints:
        c = colours[i % len(colours)]
        if _has(series, f"q_ref_{i}"):
            ax.plot(t, np.degrees(series[f"q_ref_{i}"]), color=c, lw=1.0, ls="--", label=f"q_ref_{i}")
        ax.plot(t, np.degrees(series[f"q_{i}"]), color=c, lw=1.3, label=f"q_{i}")
        if _has(series, f"q_cmd_{i}") and not np.array_equal(series[f"q_cmd_{i}"], series.get(f"q_ref_{i}")):
            ax.plot(t, np.degrees(series[f"q_cmd_{i}"]), color=c, lw=0.8, ls=":", label=f"q_cmd_{i}")
    ax.set_ylabel("joint angle (deg)")
    ax.set_title(title or f"{controller}: {len(t)} control periods, {t[-1] - t[0] if len(t) else 0:.1f} s",
                 fontsize=10)

    if "handle" in axes:
        ax = axes["handle"]
        for axis, c in (("x", colours[0]), ("y", colours[1])):
            ax.plot(t, 1e3 * series[f"{axis}_ref"], color=c, lw=1.0, ls="--", label=f"{axis}_ref")
            ax.plot(t, 1e3 * series[axis], color=c, lw=1.3, label=axis)
        ax.set_ylabel("handle (mm)")

    if "error" in axes:
        ax = axes["error"]
        largest = 0.0
        for i in range(2):
            if not (_has(series, f"err_{i}") and _has(series, f"bound_{i}")):
                continue
            c = colours[i]
            bound, err = 1e3 * series[f"bound_{i}"], 1e3 * series[f"err_{i}"]
            ax.fill_between(t, -bound, bound, color=c, alpha=0.12, lw=0, label=f"±bound_{i}")
            ax.plot(t, err, color=c, lw=1.1, label=f"err_{i}")
            finite = np.isfinite(bound)
            largest = max(largest, float(np.nanmax(np.abs(err))), float(bound[finite][-1]) if finite.any() else 0.0)
        if largest > 0:  # the bound's wide start (ρ_0) leaves the axis: the errors and the settled bound stay
            ax.set_ylim(-1.2 * largest, 1.2 * largest)
        ax.set_ylabel("error (mm)")

    if "stiffness" in axes:
        ax = axes["stiffness"]
        for i in range(8):
            if not _has(series, f"stiffness_{i}"):
                continue
            c = colours[i % len(colours)]
            ax.plot(t, series[f"stiffness_{i}"], color=c, lw=1.3, label=f"stiffness_{i}")
            if _has(series, f"stiffness_ref_{i}"):
                ax.plot(t, series[f"stiffness_ref_{i}"], color=c, lw=0.9, ls="--", label=f"stiffness_ref_{i}")
        ax.set_ylabel(f"stiffness ({units.get('stiffness_0', '')})")

    if "torque" in axes:
        ax = axes["torque"]
        for i in joints:
            c = colours[i % len(colours)]
            if _has(series, f"tau_cmd_{i}"):
                ax.plot(t, series[f"tau_cmd_{i}"], color=c, lw=1.1, label=f"tau_cmd_{i}")
            if _has(series, f"tau_h_{i}"):
                ax.plot(t, series[f"tau_h_{i}"], color=c, lw=0.9, ls="--", label=f"tau_h_{i}")
        ax.set_ylabel("torque (N·m)")

    if "index" in axes:
        ax = axes["index"]
        spans = mode_spans(t, series.get(MODE.name, np.full(len(t), np.nan)))
        for span_start, span_end, mode in spans:
            ax.axvspan(span_start, span_end, ymin=0.0, ymax=0.12, color=MODE_COLOURS[mode], lw=0)
        for name in index:
            ax.plot(t, series[name], color="k", lw=1.1, label=name)
        ax.set_ylim(-0.15, 1.05)
        ax.set_ylabel("index (0…1)")
        seen = {mode for _, _, mode in spans}
        for mode in MODE_COLOURS:
            if mode in seen:  # a legend entry per mode the strip shows
                ax.plot([], [], color=MODE_COLOURS[mode], lw=6, label=MODE_LABELS[mode])

    if "emg" in axes:
        ax = axes["emg"]
        for k, name in enumerate(emg):
            ax.plot(t, series[name], color=colours[k % len(colours)], lw=0.9, label=name[len("emg_"):])
        ax.set_ylabel("sEMG (norm.)")

    for ax in axes.values():
        ax.grid(True, lw=0.3, alpha=0.6)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=8, frameon=False)
    axes[panels[-1]].set_xlabel("device time (s)")
    fig.tight_layout()
    return fig


def check_target(path: str | Path) -> None:
    """ValueError unless matplotlib can write a figure to ``path`` (by its suffix): asked before a run, so
    that a long simulation does not end in a figure that cannot be written."""
    _pyplot()
    from matplotlib.backend_bases import FigureCanvasBase

    suffix = Path(path).suffix.lstrip(".").lower()
    formats = FigureCanvasBase.get_supported_filetypes()
    if suffix not in formats:
        raise ValueError(f"cannot write a figure as {suffix or 'a file without a suffix'!r}; name it .png, .svg "
                         f"or .pdf (or one of {', '.join(sorted(formats))})")


def save(path: str | Path, controller: str, t: np.ndarray, series: Mapping[str, np.ndarray], title: str = "",
         dpi: int = 110) -> Path:
    """Draw a recording and write the figure (PNG, SVG or PDF by the file's suffix); returns the path."""
    path = Path(path)
    fig = draw(controller, t, series, title)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    _pyplot().close(fig)
    return path


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m controllers.simulate.plot",
                                description="draw a recording (CSV, docs/recording-format.md) as one figure")
    p.add_argument("recording", type=Path, help="a recording file (controllers.simulate --out, a session export)")
    p.add_argument("-o", "--out", type=Path, help="the figure (PNG, SVG or PDF; default: the recording's name .png)")
    args = p.parse_args(argv)
    try:
        with args.recording.open(encoding="utf-8-sig") as stream:
            recording = read_csv(stream, source=str(args.recording))
    except OSError as exc:
        print(f"error: cannot read {args.recording}: {exc.strerror}", file=sys.stderr)
        return 2
    except RecordingError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if len(recording.t) == 0:
        print(f"error: {args.recording} holds no samples", file=sys.stderr)
        return 2
    out = args.out or args.recording.with_suffix(".png")
    try:
        check_target(out)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    meta = recording.metadata
    title = " · ".join(str(v) for v in (recording.controller, meta.get("device"), meta.get("patient"),
                                        meta.get("mode")) if v)
    save(out, recording.controller, recording.t, recording.series, title)
    print(out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
