"""``python -m devices.adapters.lsl``: an sEMG amplifier on Lab Streaming Layer as a device on the bus.

    python -m devices.adapters.lsl --id ID [--stream-type EMG] [--stream-name NAME] [--resolve-timeout 10]
        [--emg-rate HZ] [--channels NAME,NAME] [--unit V|mV|uV] [--kind emg_amplifier] [--still-angle RAD]
        [--rate 500] [--watchdog-periods 20] [--duration-s S] [--connect ENDPOINTS] [--listen ENDPOINTS]
        [--mode peer|client] [--log-level INFO]

The device is an EMG amplifier: its EmgBlocks carry the stream's samples in mV at the stream's own rate
(``--emg-rate`` resamples; required for an irregular stream). The bus contract needs a joint and a state
every control period (runtimes pace their loop on the states), so its joint state is a still elbow that
ignores commands (``devices.adapters.still``) — the honest minimum, rather than a made-up motion. A
device with real joints takes its sEMG from LSL by composition instead: ``WithEmg(its model,
LslEmgSource.open(...))``. No stream within ``--resolve-timeout`` s: the reason (and the visible streams)
is logged, exit code 2.
"""

from __future__ import annotations

import logging

from devices.node import cli
from devices.adapters.compose import WithEmg
from devices.adapters.lsl.source import LslEmgSource, LslError
from devices.adapters.still import STILL_ANGLE, StillArm

log = logging.getLogger("devices.adapters.lsl")


def parse_args(argv: list[str] | None = None):
    parser = cli.bus_parser("python -m devices.adapters.lsl", __doc__)
    parser.add_argument("--stream-type", default="EMG", help="LSL stream type to resolve (default EMG)")
    parser.add_argument("--stream-name", default=None, help="LSL stream name (default: any of that type)")
    parser.add_argument("--resolve-timeout", type=float, default=10.0, help="seconds to wait for the stream")
    parser.add_argument("--emg-rate", type=float, default=None, help="published sEMG rate, Hz (default the stream's)")
    parser.add_argument("--channels", default="", help="comma-separated channel names (default the stream's)")
    parser.add_argument("--unit", default=None, help="the stream's sample unit, V, mV or uV (default the stream's)")
    parser.add_argument("--kind", default="emg_amplifier", help="device kind to announce (default emg_amplifier)")
    parser.add_argument("--still-angle", type=float, default=STILL_ANGLE,
                        help=f"elbow angle reported, rad (default {STILL_ANGLE:.4f})")
    return parser.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    stop = cli.setup(args)
    channels = [name.strip() for name in args.channels.split(",") if name.strip()] or None
    try:
        source = LslEmgSource.open(args.stream_type, args.stream_name, args.resolve_timeout,
                                   rate_hz=args.emg_rate, channels=channels, unit=args.unit)
    except LslError as exc:
        log.error("cannot start LSL device %s: %s", args.id, exc)
        return 2
    try:
        arm = StillArm(args.kind, f"sEMG amplifier on LSL stream {source.stream.name()!r}; the joint is a still "
                                  f"elbow that ignores every command (no actuator)", args.still_angle)
        node = cli.make_node(WithEmg(arm, source), args)
    except ValueError as exc:
        log.error("cannot start LSL device %s: %s", args.id, exc)
        source.close()
        return 2
    lsl = source.extra["lsl"]
    try:
        return cli.run(node, args, stop, f"stream={lsl['name']!r} type={lsl['type']!r} "
                                         f"channels={','.join(source.channels)} mode={lsl['mode']}")
    finally:
        log.info("device %s: LSL blocks %s", args.id, dict(source.stats))
        source.close()
