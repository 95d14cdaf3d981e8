"""``python -m devices.adapters.template``: the template device on its loopback link, on the bus.

    python -m devices.adapters.template --id ID [--dof 1] [--hardware-timeout-ms 50] [--rate 500]
        [--watchdog-periods 20] [--duration-s S] [--connect ENDPOINTS] [--listen ENDPOINTS]
        [--mode peer|client] [--log-level INFO]

For real hardware replace ``LoopbackLink(...)`` in ``build`` with your link and its connection options
(port, bus id, …). SIGUSR1 presses the loopback's E-stop button, SIGUSR2 releases it (as for the
simulators); a real link reads its button in ``read``. Keep the hardware timeout longer than the node's watchdog (``--watchdog-periods`` ×
the control period: 40 ms at the defaults) so that the node's protective stop normally acts first and the
hardware's own fallback is the net under it.
"""

from __future__ import annotations

import logging
import signal
import time

from devices.node import cli
from devices.adapters.template.device import TemplateDevice
from devices.adapters.template.link import LoopbackLink

log = logging.getLogger("devices.adapters.template")


def parse_args(argv: list[str] | None = None):
    parser = cli.bus_parser("python -m devices.adapters.template", __doc__)
    parser.add_argument("--dof", type=int, default=1, help="joints of the loopback link")
    parser.add_argument("--hardware-timeout-ms", type=float, default=50.0,
                        help="the link's own fallback timeout, ms (default 50)")
    return parser.parse_args(argv)


def build(args) -> TemplateDevice:
    if args.dof < 1:
        raise ValueError(f"--dof must be at least 1, got {args.dof}")
    link = LoopbackLink(dof=args.dof, hardware_timeout_s=args.hardware_timeout_ms / 1e3, clock=time.monotonic)
    return TemplateDevice(link)


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    stop = cli.setup(args)
    try:
        model = build(args)
    except (ValueError, OSError, RuntimeError) as exc:  # real links fail to open with these
        log.error("cannot start template device %s: %s", args.id, exc)
        return 2
    try:
        node = cli.make_node(model, args)
    except ValueError as exc:  # a bad rate or id
        model.close()
        log.error("cannot start template device %s: %s", args.id, exc)
        return 2
    model.attach(node.control)
    if isinstance(model.link, LoopbackLink):  # its stand-in for the button: USR1 presses, USR2 releases
        signal.signal(signal.SIGUSR1, lambda signum, frame: model.link.press_estop())
        signal.signal(signal.SIGUSR2, lambda signum, frame: model.link.release_estop())
    try:
        return cli.run(node, args, stop, f"link={type(model.link).__name__} "
                                         f"hardware timeout={args.hardware_timeout_ms:g} ms")
    finally:
        model.close()  # whatever happened: drives compliant, link released
