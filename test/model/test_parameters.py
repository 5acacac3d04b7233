"""Parameters: the paper's numbers converted once to SI, loading and validation."""

import math
from dataclasses import fields

import pytest
import yaml

from umlm_ros.model import ParameterError, load_parameters, parameters_from_dict
from umlm_ros.model.parameters import (
    ArmGeometry,
    default_config_path,
    flatten,
    spec_of,
)

MM = 1e-3
N_MM = 1e-3  # N mm -> N m, and N mm/rad -> N m/rad

# (dotted parameter, the paper's value, factor from the paper's unit to SI, where it is printed)
PAPER_VALUES = [
    ("arm.l0", 397, MM, "Table 1"),
    ("arm.l1", 181, MM, "Table 1"),
    ("arm.l2", 130, MM, "Table 1"),
    ("arm.l3", 180, MM, "Table 1"),
    ("arm.l4", 160, MM, "Table 1"),
    ("arm.l5", 58, MM, "Table 1"),
    ("dynamics.slider_spring_stiffness", 4.2, 1e3, "Table 1 (N/mm)"),
    ("dynamics.motor_power", 120, 1.0, "Table 1 (W)"),
    ("dynamics.system_mass", 44.5, 1.0, "Table 1 (kg)"),
    ("dynamics.static_friction", 0.2, 1.0, "Table 1"),
    ("dynamics.dynamic_friction", 0.1, 1.0, "Table 1"),
    ("dynamics.contact_force_exponent", 1.5, 1.0, "Table 1"),
    ("dynamics.slider_compression_torque", 12.6, 1.0, "Table 1 (N m)"),
    ("dynamics.lift_torque", 30.5, 1.0, "Table 1 (N m)"),
    ("objects.sphere_diameter", 100, MM, "Table 1"),
    ("objects.sphere_mass", 0.52, 1.0, "Table 1"),
    ("objects.cylinder_diameter", 100, MM, "Table 1"),
    ("objects.cylinder_length", 600, MM, "Sec. 6"),
    ("objects.cylinder_mass", 4.94, 1.0, "Table 1"),
    ("objects.prism_side", 64, MM, "Table 1"),
    ("objects.prism_mass", 0.95, 1.0, "Table 1"),
    ("objects.irregular_mass", 0.65, 1.0, "Table 1"),
    ("finger.l18", 38.3, MM, "Sec. 5"),
    ("finger.l19", 30, MM, "Sec. 5"),
    ("finger.l24", 20.5, MM, "Sec. 5"),
    # Table 1's spring stiffnesses are group B's.
    ("gripper_groups.B.k1", 346.5, N_MM, "Table 1 and Table 2"),
    ("gripper_groups.B.k2", 794.1, N_MM, "Table 1 and Table 2"),
]
GROUPS = {
    "A": (26.78, 15.00, 13.35, 12.1, 525.6, 186.56, 199.43),
    "B": (28.02, 15.00, 13.58, 346.5, 794.1, 184.43, 196.29),
}
GROUP_FIELDS = ("l16", "l21", "l22", "k1", "k2", "tau_s1", "tau_s2")
GROUP_FACTORS = (MM, MM, MM, N_MM, N_MM, N_MM, N_MM)
for _name, _values in GROUPS.items():
    for _field, _value, _factor in zip(GROUP_FIELDS, _values, GROUP_FACTORS, strict=True):
        PAPER_VALUES.append((f"gripper_groups.{_name}.{_field}", _value, _factor, "Table 2"))


@pytest.fixture(scope="module")
def flat(params):
    """Every parameter by its dotted ROS name."""
    return flatten(params)


@pytest.mark.parametrize(("name", "paper_value", "factor", "where"), PAPER_VALUES)
def test_paper_value_is_converted_to_si(flat, name, paper_value, factor, where):
    assert flat[name] == pytest.approx(paper_value * factor, rel=1e-12), where


def test_default_group_is_b_and_a_can_be_selected(params):
    assert params.gripper_group == "B"
    assert params.group.l16 == pytest.approx(0.02802)
    assert params.with_group("A").group.k1 == pytest.approx(0.0121)
    assert load_parameters(gripper_group="A").group.l22 == pytest.approx(0.01335)


def test_unknown_group_is_refused_with_the_known_names(params):
    with pytest.raises(ParameterError, match=r"gripper_group = 'C' is not one of \['A', 'B'\]"):
        params.with_group("C")


def test_every_field_has_a_spec_with_unit_and_source():
    for item in fields(ArmGeometry):
        spec = spec_of(ArmGeometry, item.name)
        assert spec.unit and spec.source and spec.low <= spec.high


def test_assumed_values_are_marked_as_assumptions():
    assert spec_of(ArmGeometry, "l7").source.startswith("assumption")
    assert spec_of(ArmGeometry, "l0").source.startswith("Table 1")


def _raw():
    document = yaml.safe_load(default_config_path().read_text())
    return document["/**"]["ros__parameters"]


def test_the_raw_file_loads_through_parameters_from_dict(params):
    assert parameters_from_dict(_raw()) == params


@pytest.mark.parametrize(
    ("section", "name", "value", "message"),
    [
        ("arm", "l2", 5.0, r"arm\.l2 = 5\.0 m is outside the allowed range \[0\.01, 1\] m"),
        ("arm", "l2", float("nan"), r"arm\.l2 = nan m is outside the allowed range"),
        ("arm", "l2", "long", r"arm\.l2 must be a number in m, got 'long'"),
        ("arm", "l2", True, r"arm\.l2 must be a number in m, got True"),
        ("dynamics", "static_friction", -0.1, r"dynamics\.static_friction = -0\.1 1 is outside"),
    ],
)
def test_out_of_range_values_are_refused_naming_parameter_and_range(
    section, name, value, message
):
    raw = _raw()
    raw[section][name] = value
    with pytest.raises(ParameterError, match=message):
        parameters_from_dict(raw)


def test_missing_and_unknown_parameters_are_named():
    raw = _raw()
    del raw["arm"]["l7"]
    with pytest.raises(ParameterError, match=r"missing parameter\(s\) arm\.l7"):
        parameters_from_dict(raw)
    raw = _raw()
    raw["arm"]["l9"] = 0.1
    with pytest.raises(ParameterError, match=r"unknown parameter\(s\) arm\.l9"):
        parameters_from_dict(raw)
    raw = _raw()
    del raw["objects"]
    with pytest.raises(ParameterError, match=r"missing parameter section\(s\): objects"):
        parameters_from_dict(raw)


def test_slider_stops_must_be_ordered():
    raw = _raw()
    raw["arm"]["theta4_right_stop"] = raw["arm"]["theta4_left_stop"] + 0.1
    with pytest.raises(ParameterError, match=r"arm\.theta4_right_stop = .* must be smaller"):
        parameters_from_dict(raw)


def test_a_file_that_is_not_a_params_file_is_refused(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("arm: {l0: 1}\n")
    with pytest.raises(ParameterError, match="has no 'ros__parameters'"):
        load_parameters(path)
    with pytest.raises(ParameterError, match="cannot read parameters"):
        load_parameters(tmp_path / "missing.yaml")


def test_node_specific_sections_override_the_wildcard(tmp_path):
    raw = _raw()
    document = {"/**": {"ros__parameters": raw}, "hardware_sim": {"ros__parameters": {}}}
    document["hardware_sim"]["ros__parameters"]["gripper_group"] = "A"
    path = tmp_path / "params.yaml"
    path.write_text(yaml.safe_dump(document))
    assert load_parameters(path).gripper_group == "A"


def test_angles_in_the_file_are_radians(params):
    assert math.degrees(params.arm.theta4_left_stop) == pytest.approx(35.0)
    assert math.degrees(params.arm.theta4_right_stop) == pytest.approx(27.0)


def test_vehicle_offsets_are_loaded_and_range_checked(params):
    assert params.vehicle.h_base == pytest.approx(0.30)
    raw = _raw()
    raw["vehicle"]["h_base"] = -1.0
    with pytest.raises(ParameterError, match=r"vehicle\.h_base = -1\.0 m is outside"):
        parameters_from_dict(raw)


def test_vehicle_travel_is_loaded_and_must_be_ordered(params):
    assert (params.vehicle.travel_min, params.vehicle.travel_max) == (-2.5, 2.5)
    raw = _raw()
    raw["vehicle"]["travel_min"] = 3.0
    with pytest.raises(ParameterError, match=r"vehicle\.travel_min = 3 m must be smaller"):
        parameters_from_dict(raw)


def test_several_params_files_merge_parameter_by_parameter(tmp_path):
    """Like repeated --params-file: a later file adds a group and overrides one value."""
    extra = tmp_path / "pso.yaml"
    extra.write_text(yaml.safe_dump({"/**": {"ros__parameters": {
        "gripper_groups": {"pso_robust": {"l16": 0.025, "l21": 0.012, "l22": 0.011,
                                          "k1": 0.05, "k2": 0.06, "tau_s1": 0.01,
                                          "tau_s2": 0.02}},
        "arm": {"l7": 0.21},
    }}}))
    params = load_parameters([default_config_path(), extra], gripper_group="pso_robust")
    assert sorted(params.gripper_groups) == ["A", "B", "pso_robust"]
    assert params.group.k2 == pytest.approx(0.06)
    assert params.arm.l7 == pytest.approx(0.21)
    assert params.arm.l8 == pytest.approx(0.200)  # untouched parameters of the section stay
