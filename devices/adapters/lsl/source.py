"""``LslEmgSource``: raw sEMG from an amplifier that publishes on Lab Streaming Layer (``pylsl``).

Opening (:meth:`LslEmgSource.open`): resolve one stream by type (and name) within a timeout — or fail
with a message listing the streams that are visible — then open an inlet with clock synchronisation
(timestamps on this host's LSL clock), dejittering for regular streams and monotonic timestamps, and
read the full description. Channel names are the ``desc/channels/channel/label`` entries of the stream
(the XDF convention most amplifier apps follow), else ``ch0``, ``ch1`` …; ``channels=`` overrides them.
Units: the ``unit`` entries (V, mV, µV spelled as symbols or words) scale the samples to mV; a stream
that declares none is taken as mV (logged); ``unit=`` overrides for every channel.

Reading (:meth:`read`, once per control period): pull every chunk that has arrived (never waits), map
the timestamps to the device clock and return the complete blocks — ``devices.adapters.lsl.blocks`` has
the clock mapping, the passthrough of regular streams at their own rate and the resampling of the others.

Any :class:`devices.node.model.DeviceModel` can use it: ``WithEmg(model, source)``
(``devices.adapters.compose``) takes the model's sEMG from the source.
"""

from __future__ import annotations

import logging
import math
import unicodedata

import numpy as np
import pylsl
from pylsl.util import TimeoutError as LslTimeout

from devices.adapters.lsl.blocks import BlockAssembler, ClockOffset

log = logging.getLogger("devices.adapters.lsl")

MV_PER_UNIT = {"v": 1e3, "volt": 1e3, "volts": 1e3, "mv": 1.0, "millivolt": 1.0, "millivolts": 1.0,
               "uv": 1e-3, "microvolt": 1e-3, "microvolts": 1e-3}
CHUNK = 4096  # samples per pull: 4 s at 1 kHz, more than one period ever brings


class LslError(RuntimeError):
    """The stream cannot be found or used; the message says why."""


def mv_per(unit: str) -> float:
    """mV per one ``unit`` ("V", "mV", "µV", "uV", "microvolts" …); LslError for anything else."""
    key = unicodedata.normalize("NFKC", unit).strip().lower().replace("µ", "u").replace("μ", "u")
    if key not in MV_PER_UNIT:
        raise LslError(f"unknown sEMG unit {unit!r}; expected V, mV or µV (or give the unit explicitly)")
    return MV_PER_UNIT[key]


def _describe(info) -> str:
    return (f"{info.name()!r} (type {info.type()!r}, {info.channel_count()} channels at {info.nominal_srate():g} Hz,"
            f" source_id {info.source_id()!r}, host {info.hostname()!r})")


def resolve(stream_type: str = "EMG", name: str | None = None, timeout: float = 5.0):
    """The StreamInfo of the first stream of ``stream_type`` (named ``name``) seen within ``timeout`` s."""
    for label, value in (("stream type", stream_type), ("stream name", name or "")):
        if "'" in value:
            raise LslError(f"{label} {value!r} cannot contain a quote")
    predicate = f"type='{stream_type}'" + (f" and name='{name}'" if name else "")
    wanted = f"type {stream_type!r}" + (f" named {name!r}" if name else "")
    found = pylsl.resolve_bypred(predicate, 1, timeout)
    if not found:
        visible = pylsl.resolve_streams(wait_time=min(1.0, timeout))
        listing = "; ".join(_describe(info) for info in visible) or "none"
        raise LslError(f"no LSL stream of {wanted} found within {timeout:g} s (visible streams: {listing})")
    if len(found) > 1:
        log.warning("%d LSL streams of %s; using the first, %s", len(found), wanted, _describe(found[0]))
    return found[0]


def channel_entries(info) -> list[tuple[str, str]]:
    """(label, unit) of each channel from the stream description ("" where absent)."""
    entries = []
    channel = info.desc().child("channels").child("channel")
    while not channel.empty() and len(entries) < info.channel_count():
        entries.append((channel.child_value("label").strip(), channel.child_value("unit").strip()))
        channel = channel.next_sibling("channel")
    return entries


class LslEmgSource:
    """sEMG blocks on the device clock from an opened LSL inlet (or any object with ``info()`` and
    ``pull_chunk(timeout, max_samples, as_numpy=True)`` like ``pylsl.StreamInlet``).

    rate_hz: published rate, Hz (default the stream's nominal rate; required for an irregular stream).
    channels: names overriding the stream's. unit: the samples' unit overriding the stream's.
    clock: the LSL clock (``pylsl.local_clock``). max_drift_s / jump_s / max_gap_s: see ``blocks``.
    """

    def __init__(self, inlet, *, rate_hz: float | None = None, channels: list[str] | None = None,
                 unit: str | None = None, clock=None, max_drift_s: float = 0.01, jump_s: float = 0.005,
                 max_gap_s: float = 0.05):
        self.inlet, self.clock = inlet, clock or pylsl.local_clock
        info = inlet.info()
        self.stream = info
        if info.channel_format() in (pylsl.cf_string, pylsl.cf_undefined):
            raise LslError(f"stream {info.name()!r} carries text, not sEMG samples")
        n = info.channel_count()
        nominal = float(info.nominal_srate())
        if rate_hz is None and nominal <= 0:
            raise LslError(f"stream {info.name()!r} is irregular (nominal rate 0): give the rate to resample to")
        self.rate_hz = float(rate_hz if rate_hz is not None else nominal)
        if not self.rate_hz > 0 or not math.isfinite(self.rate_hz):
            raise LslError(f"sEMG rate must be a positive number of Hz, got {self.rate_hz:g}")
        entries = channel_entries(info)
        labels = [label for label, _ in entries]
        if channels:
            if len(channels) != n:
                raise LslError(f"{len(channels)} channel names ({', '.join(channels)}) for the {n} channels of "
                               f"stream {info.name()!r}")
            self.channels = list(channels)
        elif len(labels) == n and all(labels) and len(set(labels)) == n:
            self.channels = labels
        else:
            self.channels = [f"ch{i}" for i in range(n)]
        units = [unit] * n if unit else [u for _, u in entries] + [""] * (n - len(entries))
        if not unit and not any(units):
            log.warning("stream %r declares no unit: taking its samples as mV", info.name())
        self.units = [u or "mV" for u in units]
        self.scale = np.array([mv_per(u) for u in self.units])
        self.passthrough = nominal > 0 and math.isclose(self.rate_hz, nominal, rel_tol=1e-9)
        self.offset = ClockOffset()
        self.lost = False
        self.assembler = BlockAssembler(n, self.rate_hz, self.passthrough, max_drift_s, jump_s, max_gap_s)
        self.extra = {"lsl": {"name": info.name(), "type": info.type(), "source_id": info.source_id(),
                              "hostname": info.hostname(), "nominal_rate_hz": nominal,
                              "units": self.units, "mode": "passthrough" if self.passthrough else "resampled"}}

    @classmethod
    def open(cls, stream_type: str = "EMG", name: str | None = None, timeout: float = 5.0,
             buffer_s: float = 10.0, **options) -> "LslEmgSource":
        """Resolve, open and describe a stream (see the module docstring); ``options`` as for the class."""
        info = resolve(stream_type, name, timeout)
        flags = pylsl.proc_clocksync | pylsl.proc_monotonize
        if info.nominal_srate() > 0:
            flags |= pylsl.proc_dejitter
        inlet = pylsl.StreamInlet(info, max_buflen=max(1, int(math.ceil(buffer_s))), processing_flags=flags)
        try:
            inlet.open_stream(timeout)  # connect now: samples sent from here on are kept
            full = inlet.info(timeout)
            # the first clock-offset estimate takes ~0.6 s; with clocksync the first pull would wait for it
            # in the middle of the device loop (a 0.6 s stall), so it is taken here, before the loop starts
            inlet.time_correction(timeout)
        except LslTimeout:
            inlet.close_stream()
            raise LslError(f"LSL stream {_describe(info)} did not answer within {timeout:g} s") from None
        source = cls(_Described(inlet, full), **options)
        log.info("sEMG from LSL stream %s: channels %s, units %s, published at %g Hz (%s)", _describe(full),
                 ",".join(source.channels), ",".join(source.units), source.rate_hz, source.extra["lsl"]["mode"])
        return source

    def read(self, block: int, now: float) -> list[tuple[float, np.ndarray]]:
        """Complete blocks [(t0 s, samples (channels, block) mV)]; ``now`` = device time of the present
        period's start (its deadline on the wall clock)."""
        offset = self.offset.observe(now, self.clock())
        while not self.lost:
            try:
                samples, stamps = self.inlet.pull_chunk(timeout=0.0, max_samples=CHUNK, as_numpy=True)
            except RuntimeError as exc:  # pylsl's LostError: a stream without a source_id cannot recover
                self.lost = True
                log.error("LSL stream %r lost (%s: %s): no more sEMG from it", self.stream.name(),
                          type(exc).__name__, exc)
                break
            if len(stamps) == 0:
                break
            self.assembler.push(np.asarray(samples, dtype=float) * self.scale, np.asarray(stamps) + offset)
            if len(stamps) < CHUNK:
                break
        return self.assembler.pop(block)

    @property
    def stats(self):
        return self.assembler.stats

    def close(self) -> None:
        self.inlet.close_stream()


class _Described:
    """An inlet whose ``info()`` is the full description read once at opening (``StreamInlet.info`` asks
    the outlet every time)."""

    def __init__(self, inlet, info):
        self._inlet, self._info = inlet, info

    def info(self):
        return self._info

    def pull_chunk(self, **kwargs):
        return self._inlet.pull_chunk(**kwargs)

    def close_stream(self) -> None:
        self._inlet.close_stream()
