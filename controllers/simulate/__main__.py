"""``python -m controllers.simulate``: one closed-loop session offline; recording to --out, figure to --plot,
JSON summary on stdout, progress on stderr. Exit status 0 when the session ran to its end, 1 when it faulted
(the summary says why), 2 for a bad option or parameter (the message names it and its bound)."""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from controllers.modes import MODE_CHOICES
from controllers.params import ParameterError, parse_assignment
from controllers.registry import REGISTRY
from devices.protocol.recording import write_csv
from devices.sim.kinds import KINDS
from devices.sim.patient.profiles import PROFILES, SCHEDULES

from .loop import DEVICE_FOR, run
from .summary import rounded, summarise



def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m controllers.simulate", description=__doc__.split(";")[0])
    p.add_argument("--controller", choices=sorted(REGISTRY), default="tpi")
    p.add_argument("--device", choices=[k for k in KINDS if k != "mock"],
                   help="device simulator (default: the controller's own)")
    p.add_argument("--patient", choices=list(PROFILES), default="moderate", help="impairment profile")
    p.add_argument("--schedule", choices=list(SCHEDULES), help="behaviour schedule (default: ppc on the cable "
                                                              "arm, active elsewhere)")
    p.add_argument("--load-kg", type=float, default=0.0, help="load in the healthy hand (kg; PVSED curls)")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="a controller parameter (repeatable; names, units and bounds: docs/parameters.md)")
    p.add_argument("--mode", choices=MODE_CHOICES, default="auto", help="force an assistance mode (auto: the law decides)")
    p.add_argument("--duration", type=float, default=30.0, help="simulated session length (s)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--rate", type=float, help="control rate (Hz; default: the device's)")
    p.add_argument("--delay-periods", type=int, default=0, help="extra command latency (control periods)")
    p.add_argument("--through-codec", action="store_true",
                   help="encode and decode every message as on the bus (slower; the same record)")
    p.add_argument("--out", type=Path, help="write the recording (CSV, docs/recording-format.md)")
    p.add_argument("--plot", type=Path, metavar="FIG",
                   help="draw the recording as one figure (PNG, SVG or PDF by the suffix)")
    p.add_argument("--progress-every", type=float, default=2.0, metavar="S",
                   help="wall-clock seconds between progress lines on stderr")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    return p


class Progress:
    def __init__(self, quiet: bool, every_s: float):
        self.quiet, self.every_s = quiet, every_s
        self.t0 = self.last = time.perf_counter()

    def __call__(self, done_s: float, total_s: float) -> None:
        now = time.perf_counter()
        if self.quiet or now - self.last < self.every_s:
            return
        self.last = now
        rtf = done_s / (now - self.t0)
        print(f"simulate: {done_s:.0f} / {total_s:g} s simulated, {rtf:.1f}× real time, "
              f"about {(total_s - done_s) / rtf:.0f} s left", file=sys.stderr, flush=True)


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    device = args.device or DEVICE_FOR[args.controller]
    if args.duration <= 0:
        print("error: --duration must be positive (s)", file=sys.stderr)
        return 2
    if args.plot:  # asked before the run: a long simulation must not end in a figure that cannot be written
        from .plot import check_target  # matplotlib only when drawing

        try:
            check_target(args.plot)
        except (ValueError, RuntimeError) as exc:  # a suffix matplotlib cannot write, or no matplotlib
            print(f"error: --plot {args.plot}: {exc}", file=sys.stderr)
            return 2
    try:
        params = dict(parse_assignment(text, REGISTRY[args.controller].params_schema,
                                       what=f"controller {args.controller!r}") for text in args.set)
        record = run(args.controller, device, patient=args.patient, schedule=args.schedule, seconds=args.duration,
                     params=params, load_kg=args.load_kg, seed=args.seed, rate_hz=args.rate,
                     delay_periods=args.delay_periods, through_codec=args.through_codec,
                     mode=None if args.mode == "auto" else args.mode,
                     progress=Progress(args.quiet, args.progress_every))
    except (ParameterError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    summary = summarise(record.series, record.modes, record.duration_s)
    summary["realtime_factor"] = record.duration_s / record.wall_s if record.wall_s > 0 else None
    summary["fault"] = record.fault or None
    summary["supervision"] = record.supervision
    summary["settings"] = record.settings
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        with args.out.open("w", encoding="utf-8", newline="") as stream:
            write_csv(stream, args.controller, record.t, record.series,
                      {**record.settings, "device_id": record.info.device_id, "fault": record.fault or "none"})
        summary["out"] = str(args.out)
    if args.plot:
        from .plot import save as save_plot

        title = " · ".join((args.controller, device, args.patient, args.mode) + ((f"fault: {record.fault}",)
                                                                               if record.fault else ()))
        summary["plot"] = str(save_plot(args.plot, args.controller, record.t, record.series, title))
    print(json.dumps(rounded(summary), indent=2))
    return 1 if record.fault else 0


if __name__ == "__main__":
    sys.exit(main())
