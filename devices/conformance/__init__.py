"""The device conformance suite: checks a device node (simulator or hardware adapter) against the bus
contract of ``devices.protocol`` over the real Zenoh bus.

``python -m devices.conformance DEVICE_ID`` (see ``cli``) runs every check in ``suite.CHECKS`` and exits 0
only when all pass. From Python (e.g. pytest)::

    probe = Probe(session, "pvsed-1")
    results = run_suite(Context(probe))          # [CheckResult(name, passed, detail, measured), ...]

Modules: ``probe`` (the bus side), ``analysis`` (pure judgements over recorded streams), ``checks_*`` (one
small function per check), ``steps`` (shared lifecycle steps), ``suite`` (order and deadlines), ``result``
(result type, table, JSON report).
"""

from devices.conformance.context import Config, Context
from devices.conformance.probe import Probe
from devices.conformance.result import CheckResult
from devices.conformance.suite import CHECKS, run_check, run_suite

__all__ = ["CHECKS", "CheckResult", "Config", "Context", "Probe", "run_check", "run_suite"]
