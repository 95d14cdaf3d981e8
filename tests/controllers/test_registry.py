"""Controller registry: schema shape, defaults, and the exact refusal messages."""

import json
import math

import pytest

from controllers.params import ParameterError, fmt
from controllers.registry import REGISTRY, get, list_controllers
from controllers.tpi import TpiParams

SPEC = REGISTRY["tpi"]
PROPS = SPEC.params_schema["properties"]


def test_tpi_is_registered_for_the_pvsed():
    assert SPEC.name == "tpi" and "pvsed" in SPEC.device_kinds
    assert get("tpi") is SPEC
    with pytest.raises(ParameterError, match="unknown controller 'nope'"):
        get("nope")


def test_schema_shape():
    schema = SPEC.params_schema
    assert schema["type"] == "object" and schema["additionalProperties"] is False
    assert isinstance(PROPS, dict) and PROPS
    for name, p in PROPS.items():
        assert {"type", "unit", "default", "description"} <= set(p), name
        assert p["description"]
        if p["type"] == "number":
            assert p["minimum"] < p["maximum"], name
            assert p["minimum"] <= p["default"] <= p["maximum"], name
    assert PROPS["forced_mode"]["enum"] == [None, "patient_in_charge", "cooperation", "robot_in_charge"]


def test_list_controllers_is_json():
    listed = list_controllers()
    assert json.loads(json.dumps(listed)) == listed
    assert [c["name"] for c in listed] == ["tpi"]
    assert list_controllers("pvsed") == listed and list_controllers("end_effector") == []
    listed[0]["params_schema"]["properties"].clear()  # a copy: the registry is not mutated
    assert PROPS


def test_defaults_pass_and_match_the_dataclass():
    defaults = {k: p["default"] for k, p in PROPS.items()}
    params = SPEC.make_params(defaults)
    base = TpiParams()
    for name in PROPS:
        if hasattr(base, name):
            assert getattr(params, name) == pytest.approx(getattr(base, name)) if PROPS[name]["type"] == "number" \
                else getattr(params, name) == getattr(base, name)
    assert SPEC.make_params({}) == base
    assert SPEC.make_params(None) == base


def test_paper_examples_of_refusal():
    with pytest.raises(ParameterError) as exc:
        SPEC.make_params({"R_a_deg": 40})
    assert str(exc.value) == "R_a_deg = 40 is above its maximum 30 (deg)"
    with pytest.raises(ParameterError) as exc:
        SPEC.make_params({"R_a_deg": 0.05})
    assert str(exc.value) == "R_a_deg = 0.05 is below its minimum 0.1 (deg)"
    with pytest.raises(ParameterError) as exc:
        SPEC.make_params({"stiffness_rate_limit": 5000})
    assert str(exc.value) == "stiffness_rate_limit = 5000 is above its maximum 2000 (N·m/rad/s)"
    with pytest.raises(ParameterError) as exc:
        SPEC.make_params({"patient_threshold": 0.2})
    assert str(exc.value) == "patient_threshold = 0.2 is below its minimum 0.5"


@pytest.mark.parametrize("name", [n for n, p in PROPS.items() if p["type"] == "number"])
def test_every_bound_is_refused_with_its_message(name):
    p = PROPS[name]
    unit = f" ({p['unit']})" if p["unit"] else ""
    hi = p["maximum"] * 1.5 + 1
    with pytest.raises(ParameterError) as exc:
        SPEC.make_params({name: hi})
    assert str(exc.value) == f"{name} = {fmt(hi)} is above its maximum {fmt(p['maximum'])}{unit}"
    lo = p["minimum"] - 0.5 * abs(p["minimum"]) - 1e-3
    with pytest.raises(ParameterError) as exc:
        SPEC.make_params({name: lo})
    assert str(exc.value) == f"{name} = {fmt(lo)} is below its minimum {fmt(p['minimum'])}{unit}"
    # the bounds themselves are accepted unless an ordering rule between two parameters forbids them
    for edge in (p["minimum"], p["maximum"]):
        try:
            SPEC.make_params({name: edge})
        except ParameterError as e:
            assert "must be above" in str(e)


@pytest.mark.parametrize("values, message", [
    ({"foo": 1}, "unknown parameter 'foo' for controller 'tpi'"),
    ({"R_a_deg": "five"}, "R_a_deg must be a number, got 'five'"),
    ({"k1": True}, "k1 must be a number, got true"),
    ({"k1": None}, "k1 must not be null"),
    ({"R_a_deg": math.nan}, "R_a_deg = nan is not a finite number"),
    ({"forced_mode": "manual"},
     "forced_mode = 'manual' is not one of null, 'patient_in_charge', 'cooperation', 'robot_in_charge'"),
    ({"R_a_deg": 10, "R_p_deg": 8}, "R_p_deg = 8 must be above R_a_deg = 10 (deg)"),
    ({"sigma_min": 150}, "k_max = 119.49 must be above sigma_min = 150 (N·m/rad)"),
    ({"robot_threshold": 0.5, "patient_threshold": 0.5},
     "patient_threshold = 0.5 must be above robot_threshold = 0.5"),
])
def test_other_refusals(values, message):
    with pytest.raises(ParameterError) as exc:
        SPEC.make_params(values)
    assert str(exc.value) == message
    assert isinstance(exc.value, ValueError)


def test_subject_keys_scale_the_model_and_explicit_values_win():
    p = SPEC.make_params({"body_mass_kg": 80, "forearm_hand_length_m": 0.5, "forced_mode": "robot_in_charge"})
    assert p.m_f == pytest.approx(0.022 * 80) and p.l_f == pytest.approx(0.682 * 0.5)
    assert p.forced_mode == "robot_in_charge"
    q = SPEC.make_params({"body_mass_kg": 80, "m_f": 2.0})
    assert q.m_f == 2.0
    state = SPEC.initial_state(p)
    assert state.stiffness_setpoint == p.sigma_min
