"""``python -m devices.sim``: run a simulated device node on the bus.

    python -m devices.sim KIND --id ID [--patient P] [--schedule S] [--rate HZ] [--physics-rate HZ]
        [--seed N] [--load-kg KG] [--set NAME=VALUE ...] [--device-set NAME=VALUE ...]
        [--hum-mv 0] [--mains-hz 50] [--watchdog-periods 20] [--duration-s S]
        [--connect tcp/127.0.0.1:7447] [--listen ENDPOINTS] [--mode peer|client] [--log-level INFO]

KIND is one of ``devices.sim.kinds.KINDS`` (pvsed, end_effector, cable_arm, mock). ``--set`` overrides a
field of the virtual patient's affected arm (e.g. ``--set delay_s=0.3``), ``--device-set`` a kind-specific
option (e.g. ``--device-set imu_rate_hz=100``). Endpoints and mode default to ``backend.settings.Settings()``
(REHAB_ZENOH_CONNECT, REHAB_ZENOH_MODE). Logs to stderr: one line on start, one per status change, one on
exit (clock and command statistics). SIGTERM / SIGINT end the loop, undeclare, close the session, exit 0.
SIGUSR1 presses the simulated device's E-stop button (the device latches ``estop``), SIGUSR2 releases it
(``reset`` is refused while it is pressed).
"""

from __future__ import annotations

import argparse
import ast
import logging

from devices.node import cli
from devices.sim.kinds import KINDS, SimOptions, build_model, kind

log = logging.getLogger("devices.sim")


def _assignment(text: str) -> tuple[str, object]:
    """``NAME=VALUE`` → (name, value); the value is a Python literal (number, tuple …) or else a string."""
    name, sep, value = text.partition("=")
    if not sep or not name.strip():
        raise argparse.ArgumentTypeError(f"expected NAME=VALUE, got {text!r}")
    try:
        parsed: object = ast.literal_eval(value.strip())
    except (ValueError, SyntaxError):
        parsed = value.strip()
    return name.strip(), parsed


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    from backend.settings import Settings
    from devices.sim.patient.profiles import PROFILES, SCHEDULES

    settings = Settings()
    parser = cli.bus_parser("python -m devices.sim", "Run a simulated device node.", rate_hz=None)
    parser.add_argument("kind", choices=list(KINDS), help="; ".join(f"{k}: {v.summary}" for k, v in KINDS.items()))
    parser.add_argument("--patient", default=settings.sim_patient, choices=list(PROFILES),
                        help="virtual patient profile (default REHAB_SIM_PATIENT)")
    parser.add_argument("--schedule", default="active", choices=list(SCHEDULES), help="behaviour schedule")
    parser.add_argument("--load-kg", type=float, default=0.0, help="load in the healthy hand (kg)")
    parser.add_argument("--set", dest="patient_params", type=_assignment, action="append", default=[],
                        metavar="NAME=VALUE", help="override a virtual-patient parameter")
    parser.add_argument("--device-set", dest="device_params", type=_assignment, action="append", default=[],
                        metavar="NAME=VALUE", help="override a kind-specific device option")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--physics-rate", type=float, default=None, help="physics rate, Hz (kind default)")
    parser.add_argument("--hum-mv", type=float, default=0.0, help="mains hum amplitude on the sEMG (mV)")
    parser.add_argument("--mains-hz", type=float, default=50.0)
    return parser.parse_args(argv)


def options_from(args: argparse.Namespace) -> SimOptions:
    return SimOptions(patient=args.patient, schedule=args.schedule, load_kg=args.load_kg, seed=args.seed,
                      hum_mV=args.hum_mv, mains_hz=args.mains_hz, patient_params=dict(args.patient_params),
                      device_params=dict(args.device_params))


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    stop = cli.setup(args)
    spec = kind(args.kind)
    try:
        model = build_model(args.kind, options_from(args))
        node = cli.make_node(model, args, physics_rate_hz=args.physics_rate or spec.physics_rate_hz,
                             rate_hz=args.rate or spec.rate_hz)
    except ValueError as exc:  # a bad option: say which, exit 2 like argparse
        log.error("cannot start %s device %s: %s", args.kind, args.id, exc)
        return 2
    cli.estop_button_signals(model)
    patient = (f"patient={args.patient} schedule={args.schedule} impairment={node.info.extra.get('impairment')} "
               f"load={args.load_kg:g} kg seed={args.seed}" if args.kind != "mock" else "")
    return cli.run(node, args, stop, patient)
