"""Parameter files: strict overrides of the paper's robot, and a schema that matches the loader."""

from __future__ import annotations

import dataclasses
import json
import math

import jsonschema
import pytest

from aersom_twin._cli_common import json_safe
from aersom_twin.cli import main
from aersom_twin.params import PAPER_ROBOT, RobotParams
from aersom_twin.params_file import (
    SECTIONS,
    ParamsFileError,
    load_params,
    overrides_of,
    params_schema,
    parse_params,
    robot_from_dict,
    robot_to_dict,
)


def test_sections_are_the_bundle_fields_and_no_module_constant_shadows_them():
    from aersom_twin import params

    assert SECTIONS == tuple(f.name for f in dataclasses.fields(RobotParams))
    for name in SECTIONS:
        assert not hasattr(params, name.upper())  # a robot's numbers are only reached through a RobotParams


def test_overrides_change_only_the_named_fields(tmp_path):
    f = tmp_path / "robot.yaml"
    f.write_text("vehicle: {total_mass_kg: 9.3, motor_time_constant_s: 0.055}\nmocap: {latency_s: 0.02}\n")
    robot = load_params(f)
    assert robot.vehicle.total_mass_kg == 9.3 and robot.vehicle.motor_time_constant_s == 0.055
    assert robot.mocap.latency_s == 0.02
    assert robot.vehicle.weight_n == pytest.approx(9.3 * 9.81)  # derived values follow
    assert robot.soft_arm == PAPER_ROBOT.soft_arm
    assert overrides_of(robot) == {
        "vehicle": {"total_mass_kg": 9.3, "motor_time_constant_s": 0.055},
        "mocap": {"latency_s": 0.02},
    }


def test_nested_sections_and_tuples():
    robot = parse_params("sim_arm: {jammed: {bend_straight_Nm_rad: 30.0}}\nvehicle: {inertia_B_kgm2: [0.2, 0.2, 0.3]}")
    assert robot.sim_arm.jammed.bend_straight_Nm_rad == 30.0
    assert robot.sim_arm.jammed.axial_N_m == PAPER_ROBOT.sim_arm.jammed.axial_N_m
    assert robot.vehicle.inertia_B_kgm2 == (0.2, 0.2, 0.3)


def test_full_bundle_round_trips_through_plain_values():
    plain = robot_to_dict(PAPER_ROBOT)
    assert set(plain) == set(SECTIONS)
    assert robot_from_dict(json.loads(json.dumps(plain)), source="rec") == PAPER_ROBOT
    assert overrides_of(PAPER_ROBOT) == {}


def test_every_paper_value_lies_inside_its_declared_range():
    # the loader applies the ranges: loading the full paper bundle refuses any default outside its own
    assert robot_from_dict(robot_to_dict(PAPER_ROBOT), source="paper") == PAPER_ROBOT
    jsonschema.validate(json_safe(robot_to_dict(PAPER_ROBOT)), params_schema())


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("vehicles: {total_mass_kg: 9}", "vehicles: unknown section"),
        ("vehicle: {mass_kg: 9}", "vehicle.mass_kg: unknown field"),
        ("vehicle: {total_mass_kg: heavy}", "vehicle.total_mass_kg: must be a number, got 'heavy'"),
        ("aero: {ceiling_k1: 1.0e9}", "aero.ceiling_k1: must be a number, got '1.0e9' (YAML reads an exponent "
                                      "without its sign as text: write 1.0e+9"),
        ("vehicle: {total_mass_kg: -1}", "vehicle.total_mass_kg: -1 is outside the allowed range [0.5, 100]"),
        ("vehicle: {motor_time_constant_s: 0}",
         "vehicle.motor_time_constant_s: 0 is outside the allowed range (0, inf]"),
        ("vehicle: {total_mass_kg: .nan}", "vehicle.total_mass_kg: nan is outside"),
        ("vehicle: {inertia_B_kgm2: [1, 2]}", "vehicle.inertia_B_kgm2: must have 3 elements, got 2"),
        ("vehicle: {inertia_B_kgm2: [1, 2, -3]}", "vehicle.inertia_B_kgm2[2]: -3 is outside"),
        ("task: {blade_contact_points: 2.5}", "task.blade_contact_points: must be an integer"),
        ("battery: {cells: true}", "battery.cells: must be an integer"),
        ("vehicle: 9", "vehicle: must be a mapping"),
        ("- 1\n- 2", "must be a mapping of section"),
        ("vehicle: {total_mass_kg: 1", "not valid YAML"),
        ("vehicle: {total_mass_kg: " + "9" * 5000 + "}", "an integer of 5000 digits at line 1"),
    ],
)
def test_bad_files_are_refused_with_the_key_path(text, needle):
    with pytest.raises(ParamsFileError) as err:
        parse_params(text, source="robot.yaml")
    message = str(err.value)
    assert message.startswith("robot.yaml")
    assert needle in message
    assert "\n" not in message and len(message) < 400


def test_aliased_values_give_a_short_message():
    bomb = "a: &a [1, 1, 1, 1, 1, 1, 1, 1, 1]\n"
    for i in range(1, 12):
        bomb += f"{chr(97 + i)}: &{chr(97 + i)} [" + ", ".join([f"*{chr(96 + i)}"] * 9) + "]\n"
    text = "vehicle: {total_mass_kg: *l}\n" + bomb
    with pytest.raises(ParamsFileError) as err:
        parse_params(text, source="bomb.yaml")
    assert len(str(err.value)) < 400


def test_missing_file_is_named(tmp_path):
    with pytest.raises(ParamsFileError, match="no such parameter file"):
        load_params(tmp_path / "nope.yaml")


def test_params_command_prints_the_effective_bundle(tmp_path, capsys):
    f = tmp_path / "heavy.yaml"
    f.write_text("vehicle: {total_mass_kg: 9.5}\n")
    assert main(["params", "--params", str(f), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["params"]["vehicle"]["total_mass_kg"] == 9.5
    assert out["overrides"] == {"vehicle": {"total_mass_kg": 9.5}}
    # the printed bundle is itself a valid parameter file for the same robot
    assert robot_from_dict(out["params"], source="out") == load_params(f)


def test_params_command_refuses_a_bad_file(tmp_path, capsys):
    f = tmp_path / "bad.yaml"
    f.write_text("vehicle: {total_mass_kg: -1}\n")
    assert main(["params", "--params", str(f)]) == 1
    err = capsys.readouterr().err
    assert "vehicle.total_mass_kg" in err and "[0.5, 100]" in err


def test_schema_matches_the_loader():
    schema = params_schema()
    assert main(["params", "--schema"]) == 0
    assert set(schema["properties"]) == set(SECTIONS)
    mass = schema["properties"]["vehicle"]["properties"]["total_mass_kg"]
    assert (mass["minimum"], mass["maximum"], mass["default"]) == (0.5, 100.0, PAPER_ROBOT.vehicle.total_mass_kg)
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate({"vehicle": {"total_mass_kg": -1}}, schema)
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate({"vehicle": {"mass": 1}}, schema)
    jsonschema.validate({"vehicle": {"total_mass_kg": 9.5}}, schema)


def test_robot_params_is_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        PAPER_ROBOT.vehicle = None  # type: ignore[misc]
    assert RobotParams() == PAPER_ROBOT
    assert math.isinf(PAPER_ROBOT.sim_arm.none.hardening_rad)
