"""What every binding shares: the binding protocol, its outputs, the sEMG conditioner and the filling of a
law's parameters from the device's ``info`` and the patient's record."""

from __future__ import annotations

import dataclasses
from typing import Any, Iterable, Mapping, NamedTuple, Protocol

import numpy as np

from controllers.emg import EnvelopeFilter, activation, normalise
from controllers.limits import check_device_limits
from controllers.params import ParameterError
from devices.protocol import DeviceInfo, DeviceState, ReferenceState

NEUTRAL_A = 0.0  # activation shape factor: the linear limit unless the patient's profile sets one


class BindingOutputs(NamedTuple):
    setpoints: dict[str, list[float]]  # Command fields
    row: dict[str, float]  # telemetry columns (devices.protocol.columns)
    mode: str


class Conditioner:
    """Raw sEMG blocks → latest activation per channel: envelope, MVC normalisation, shape factor A.
    ``envelope`` is the EnvelopeFilter configuration (default: the PPC paper's pipeline)."""

    def __init__(self, fs: float, mvc: list[float], shape_a: float = NEUTRAL_A, **envelope: Any):
        self.filter = EnvelopeFilter(fs, **envelope)
        self.mvc = np.asarray(mvc, dtype=float)
        self.shape_a = shape_a

    def step(self, block: np.ndarray) -> np.ndarray:
        envelope = self.filter.step(block)
        return activation(normalise(envelope[:, -1], self.mvc), self.shape_a)


class Binding(Protocol):
    name: str
    column_names: list[str]

    def make_params(self, user_params: dict[str, Any], info: DeviceInfo, patient: dict[str, Any]) -> Any: ...
    def initial_state(self, params: Any) -> Any: ...
    def make_conditioner(self, info: DeviceInfo, patient: dict[str, Any]) -> Conditioner: ...
    def step(self, params: Any, state: Any, device: DeviceState, reference: ReferenceState,
             activation: np.ndarray, dt: float) -> tuple[BindingOutputs, Any]: ...
    def hold_command(self, params: Any, device: DeviceState) -> dict[str, list[float]]: ...
    def compliant_setpoints(self, info: DeviceInfo) -> dict[str, list[float]]: ...
    def force_mode(self, params: Any, mode: str) -> Any: ...
    def carry_forced_mode(self, old: Any, new: Any) -> Any: ...


class ForcedModeField:
    """Forced modes for laws whose params carry ``forced_mode`` (None: the law decides)."""

    def force_mode(self, params: Any, mode: str) -> Any:
        return dataclasses.replace(params, forced_mode=None if mode == "auto" else mode)

    def carry_forced_mode(self, old: Any, new: Any) -> Any:
        return dataclasses.replace(new, forced_mode=old.forced_mode)


def mvc_for(info: DeviceInfo, patient: Mapping[str, Any], key: str = "emg_mvc_mV") -> list[float]:
    """The patient's MVC calibration, else the device's nominal one (``info.extra[key]``), one per channel."""
    mvc = patient.get("mvc") or info.extra.get(key)
    if not mvc or len(mvc) != len(info.emg_channels):
        raise ParameterError(f"no MVC calibration for the channels {info.emg_channels}: "
                             f"run the MVC calibration step first")
    return [float(v) for v in mvc]


def check_emg_channels(info: DeviceInfo, needed: int, controller: str) -> None:
    if len(info.emg_channels) < needed:
        raise ParameterError(f"controller {controller!r} needs {needed} sEMG channels; device {info.device_id} "
                             f"has {len(info.emg_channels)} ({', '.join(info.emg_channels) or 'none'})")


def fill_device_limits(values: dict[str, Any], info: DeviceInfo, controller: str) -> None:
    """The parameters the device bounds (``controllers.limits``): a user value beyond the device's limit is
    refused; one not given is the device's own."""
    for name, bound in check_device_limits(controller, values, info).items():
        values.setdefault(name, bound)


def fill_model(values: dict[str, Any], source: Mapping[str, Any], names: Iterable[str]) -> None:
    """Defaults for ``names`` from a mapping (the device's nominal model); values the user gave stay."""
    for name in names:
        if name in source:
            values.setdefault(name, float(source[name]))
