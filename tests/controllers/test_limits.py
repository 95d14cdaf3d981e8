"""The device's limits on the laws' parameters (controllers.limits): the one check the runtime and the backend
share, its exact messages, and the runtime refusing through it."""

import pytest

from controllers.limits import DEVICE_LIMITS, check_device_limits
from controllers.params import ParameterError
from controllers.registry import REGISTRY
from controllers.runtime.bindings import binding_for
from devices.protocol import DeviceInfo
from devices.sim.kinds import nominal_info


def _info(**overrides) -> DeviceInfo:
    values = dict(device_id="dev-1", kind="pvsed", dof=1, joint_names=["elbow"], rate_hz=500.0,
                  physics_rate_hz=1000.0, joint_min=[0.0], joint_max=[2.0], velocity_max=[5.0], torque_max=[40.0],
                  stiffness_min=[16.95], stiffness_max=[119.49])
    values.update(overrides)
    return DeviceInfo(**values)


def test_every_limited_parameter_is_a_parameter_of_its_law():
    assert set(DEVICE_LIMITS) == set(REGISTRY)
    for controller, limits in DEVICE_LIMITS.items():
        assert {limit.parameter for limit in limits} <= set(REGISTRY[controller].params_schema["properties"])


@pytest.mark.parametrize(("params", "message"), [
    ({"k_max": 400}, "k_max = 400 is above the device's maximum stiffness 119.49 (N·m/rad)"),
    ({"sigma_min": 5}, "sigma_min = 5 is below the device's minimum stiffness 16.95 (N·m/rad)"),
    ({"torque_max": 60.5}, "torque_max = 60.5 is above the device's torque limit 40 (N·m) of elbow"),
])
def test_a_value_beyond_the_device_is_refused_naming_the_parameter_and_bound(params, message):
    with pytest.raises(ParameterError) as caught:
        check_device_limits("tpi", params, _info())
    assert str(caught.value) == message and caught.value.parameter == next(iter(params))


def test_within_the_limits_the_device_values_are_returned_and_params_unchanged():
    params = {"k_max": 119.49, "sigma_min": 20.0}
    assert check_device_limits("tpi", params, _info()) == {"k_max": 119.49, "sigma_min": 16.95, "torque_max": 40.0}
    assert params == {"k_max": 119.49, "sigma_min": 20.0}


def test_a_limit_the_device_does_not_state_bounds_nothing():
    info = _info(stiffness_min=[], stiffness_max=[], torque_max=[0.0])
    assert check_device_limits("tpi", {"k_max": 499, "torque_max": 300}, info) == {}
    assert check_device_limits("unknown_law", {"k_max": 1e9}, info) == {}


def test_two_joint_torque_limits_name_their_joint():
    info = nominal_info("cable_arm")
    assert check_device_limits("prescribed_performance", {}, info) == {"torque_max_1": 40.0, "torque_max_2": 20.0}
    with pytest.raises(ParameterError, match=r"^torque_max_2 = 25 is above the device's torque limit 20 \(N·m\) "
                                             r"of elbow$"):
        check_device_limits("prescribed_performance", {"torque_max_2": 25}, info)


def test_the_runtime_refuses_through_the_same_check():
    info = nominal_info("pvsed")
    binding = binding_for("tpi", info)
    with pytest.raises(ParameterError) as caught:
        binding.make_params({"torque_max": 45.0}, info, {})
    assert str(caught.value) == "torque_max = 45 is above the device's torque limit 40 (N·m) of elbow"
    params = binding.make_params({}, info, {})
    assert (params.k_max, params.sigma_min, params.torque_max) == (119.49, 16.95, 40.0)


def test_nominal_info_is_the_simulators_and_cached():
    info = nominal_info("end_effector")
    assert info.kind == "end_effector" and info.torque_max == [12.0, 4.8]
    assert nominal_info("end_effector") is info
