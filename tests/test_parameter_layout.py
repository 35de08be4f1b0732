"""The parameter layouts (models/_params.py): declared once, read by matrices, kernels, validation and YAML.

The reference matrices here are written out column by column in the order the models used before
the layouts existed (the independent reference: a layout that reorders a column fails).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import yaml

import wheelsim.models.differential as differential
import wheelsim.models.omni3 as omni3
from wheelsim.errors import ConfigError, ModelError
from wheelsim.models._params import Column, ParameterBoundError, ParameterLayout
from wheelsim.models.omni3 import DisturbanceEvent, Omni3EventPlant, Omni3Plant
from wheelsim.models.omni3_params import (
    N_DISTURBANCE_PARAMS,
    N_ROBOT_PARAMS,
    OMNI3_DISTURBANCE_LAYOUT,
    OMNI3_PLANT_LAYOUT,
    OMNI3_ROBOT_LAYOUT,
    REFERENCE_OMNI3_WITH_FRICTION,
    Omni3Disturbance,
)
from wheelsim.models.differential import DIFFDRIVE_LAYOUT, SEED001_ROBOT, DifferentialDrivePlant
from wheelsim.scenario import load_scenario, scenario_from_dict
from wheelsim.scenario.components import DifferentialDriveConfig, MotorConfig, Omni3RobotConfig
from wheelsim.scenario.runner import PerturbedComponent, perturbed_components
from wheelsim.scenario.schema import validate_section
from wheelsim.sim import run_generators

B = 4
RNG = np.random.default_rng(7)


def per_run(value, spread=0.1):
    return float(value) * (1.0 + spread * RNG.uniform(-1.0, 1.0, B))


# ---------------------------------------------------------------------------------------- the layout itself
def test_layout_matrix_index_and_bounds_on_a_toy():
    layout = ParameterLayout("toy", [Column("a", "kg", "the a", gt=0), Column("b.c", "m", "the c", ge=0, lt=1),
                                     Column("v", "N", "v x", component=0), Column("v", "N", "v y", component=1)])
    assert layout.names == ("a", "b.c", "v[0]", "v[1]") and layout.index("b.c") == 1 and layout.size == 4
    params = {"a": np.array([1.0, 2.0]), "b": {"c": 0.5}, "v": np.array([[1.0, 2.0], [3.0, 4.0]])}
    np.testing.assert_array_equal(layout.matrix(params, 2), [[1.0, 0.5, 1.0, 2.0], [2.0, 0.5, 3.0, 4.0]])
    layout.validate(params)
    with pytest.raises(ParameterBoundError) as info:
        layout.validate({"a": np.array([1.0, -2.0])})
    err = info.value
    assert (err.field, err.bound, err.value, err.run) == ("a", "finite and > 0", -2.0, 1)
    assert isinstance(err, ModelError) and "toy a must be finite and > 0; got -2.0 kg (run 1 of the batch)" in str(err)
    with pytest.raises(ParameterBoundError, match=r"b\.c must be finite and >= 0 and < 1; got 1\.0"):
        layout.validate({"b.c": 1.0})
    assert layout.schema("b.c") == {"ge": 0, "lt": 1, "description": "the c [m]"}
    with pytest.raises(KeyError, match="no column 'z'"):
        layout.index("z")


# ---------------------------------------------------------------------------------------- omni3
def old_omni3_robot_matrix(p, batch):
    """Omni3Params.vector as written before the layout: m, I_v, r, D_in, D_out, switching, R_a, K_t,
    K_e, B, J, V_max, b_w, tau_c, eps."""
    m = p.motor
    cols = [p.mass, p.yaw_inertia, p.wheel_radius, p.contact_radius_inner, p.contact_radius_outer,
            1.0 if p.contact_switching else 0.0, m.resistance, m.torque_constant, m.back_emf_constant,
            m.viscous_friction, m.inertia, m.voltage_limit, p.wheel_viscous_friction, p.wheel_coulomb_friction,
            p.coulomb_smoothing]
    return np.column_stack([np.broadcast_to(np.asarray(c, dtype=float), (batch,)) for c in cols])


def old_disturbance_matrix(d, batch):
    """Omni3Disturbance.vector before the layout: constant (3), step (3), step_time, amplitude, frequency, phase."""
    rows = lambda v: np.broadcast_to(np.asarray(v, dtype=float), (batch, 3))  # noqa: E731
    return np.column_stack([rows(d.constant), rows(d.step), np.broadcast_to(np.asarray(d.step_time, float), (batch,)),
                            rows(d.sine_amplitude), rows(d.sine_frequency), rows(d.sine_phase)])


def perturbed_omni3():
    p = REFERENCE_OMNI3_WITH_FRICTION
    motor = dataclasses.replace(p.motor, resistance=per_run(p.motor.resistance), inertia=per_run(p.motor.inertia))
    return dataclasses.replace(p, mass=per_run(p.mass), contact_radius_inner=per_run(p.contact_radius_inner, 0.01),
                               coulomb_smoothing=per_run(p.coulomb_smoothing), motor=motor)


DISTURBANCE = Omni3Disturbance(constant=(1.0, -2.0, 0.3), step=RNG.normal(size=(B, 3)), step_time=np.arange(B) * 0.5,
                               sine_amplitude=(0.5, 0.0, 0.2), sine_frequency=(2.0, 1.0, 0.5), sine_phase=(0.1, 0.2, 0.3))


@pytest.mark.parametrize("params", [REFERENCE_OMNI3_WITH_FRICTION, perturbed_omni3()], ids=["scalar", "per-run"])
def test_omni3_matrices_equal_the_old_column_order(params):
    np.testing.assert_array_equal(params.vector(B), old_omni3_robot_matrix(params, B))
    for dist in (Omni3Disturbance(), DISTURBANCE):
        np.testing.assert_array_equal(dist.vector(B), old_disturbance_matrix(dist, B))
        plant = Omni3Plant(params, dist).parameter_matrix(B)
        np.testing.assert_array_equal(plant, np.hstack([old_omni3_robot_matrix(params, B), old_disturbance_matrix(dist, B)]))


def test_omni3_kernel_constants_are_the_old_literal_columns():
    old = dict(_MASS=0, _YAW_INERTIA=1, _WHEEL_RADIUS=2, _D_IN=3, _D_OUT=4, _SWITCHING=5, _RESISTANCE=6,
               _TORQUE_CONSTANT=7, _BACK_EMF_CONSTANT=8, _MOTOR_VISCOUS=9, _ROTOR_INERTIA=10, _VOLTAGE_LIMIT=11,
               _WHEEL_VISCOUS=12, _WHEEL_COULOMB=13, _COULOMB_SMOOTHING=14, _CONST_X=15, _CONST_Y=16, _CONST_Z=17,
               _STEP_X=18, _STEP_Y=19, _STEP_Z=20, _STEP_TIME=21, _SINE_AMP_X=22, _SINE_AMP_Y=23, _SINE_AMP_Z=24,
               _SINE_FREQ_X=25, _SINE_FREQ_Y=26, _SINE_FREQ_Z=27, _SINE_PHASE_X=28, _SINE_PHASE_Y=29,
               _SINE_PHASE_Z=30, _EVENT_BASE=31, _EVENT_CONST=15)
    for name, column in old.items():
        value = getattr(omni3, name)
        assert type(value) is int and value == column, name  # a plain int: numba freezes it as a constant
    assert (OMNI3_ROBOT_LAYOUT.size, OMNI3_DISTURBANCE_LAYOUT.size, OMNI3_PLANT_LAYOUT.size) == (15, 16, 31)
    assert (N_ROBOT_PARAMS, N_DISTURBANCE_PARAMS) == (15, 16)


def test_omni3_event_matrix_keeps_its_layout():
    dist = Omni3Disturbance(constant=(1.0, -2.0, 0.3))
    plant = Omni3EventPlant(REFERENCE_OMNI3_WITH_FRICTION, dist, events=[DisturbanceEvent(1.0, 0.5, (2.0, 3.0), 0.4)])
    p = plant.event_parameter_matrix(2)
    base = np.hstack([old_omni3_robot_matrix(REFERENCE_OMNI3_WITH_FRICTION, 2), old_disturbance_matrix(dist, 2)])
    np.testing.assert_array_equal(p[:, :31], base)
    np.testing.assert_array_equal(p[:, 31:34], base[:, 15:18])
    np.testing.assert_array_equal(p[:, 34:40], np.broadcast_to([1.0, 1.0, 0.5, 2.0, 3.0, 0.4], (2, 6)))


@pytest.mark.parametrize(
    "change, field, bound",
    [(dict(mass=-1.0), "mass", "> 0"), (dict(coulomb_smoothing=np.array([0.01, 0.0])), "coulomb_smoothing", "> 0"),
     (dict(wheel_coulomb_friction=-0.1), "wheel_coulomb_friction", ">= 0"),
     (dict(contact_radius_inner=0.21), "contact_radius_outer", ">= contact_radius_inner")],
)
def test_omni3_bound_errors_name_the_field(change, field, bound):
    with pytest.raises(ParameterBoundError) as info:
        dataclasses.replace(REFERENCE_OMNI3_WITH_FRICTION, **change)
    assert info.value.field == field and bound in info.value.bound and field in str(info.value)
    with pytest.raises(ParameterBoundError) as info:
        Omni3Disturbance(sine_frequency=(0.0, -1.0, 0.0))
    assert info.value.field == "sine_frequency[1]" and ">= 0" in str(info.value)


def test_omni3_yaml_bounds_come_from_the_layout():
    for section, prefix in ((Omni3RobotConfig, ""), (Omni3RobotConfig.model_fields["motor"].annotation, "motor.")):
        for name, info in section.model_fields.items():
            if f"{prefix}{name}" not in OMNI3_ROBOT_LAYOUT.names or name == "contact_switching":
                continue
            column = OMNI3_ROBOT_LAYOUT.column(f"{prefix}{name}")
            assert schema_bounds(info) == column.bounds, f"{prefix}{name}"
            assert f"[{column.unit}]" in info.description
    with pytest.raises(ConfigError) as err:
        validate_section(Omni3RobotConfig, {"motor": {"inertia": -1e-3}}, path=("robot",))
    assert err.value.key_path == ("robot", "motor", "inertia") and "greater than 0" in err.value.message


def schema_bounds(info) -> dict:
    return {k: getattr(m, k) for m in info.metadata for k in ("gt", "ge", "lt", "le") if hasattr(m, k)}


# ---------------------------------------------------------------------------------------- differential drive
def old_diffdrive_matrix(p, batch):
    """DifferentialDriveParams.vector before the layout: mass, I, r_R, r_L, track, right motor
    [R_a, K_t, K_e, B, J, V_max], left motor, slip_right, slip_left."""
    motor = lambda m: [m.resistance, m.torque_constant, m.back_emf_constant, m.viscous_friction, m.inertia,  # noqa: E731
                       m.voltage_limit]
    cols = [p.mass, p.yaw_inertia, p.wheel_radius_right, p.wheel_radius_left, p.track, *motor(p.motor_right),
            *motor(p.motor_left), p.slip_right, p.slip_left]
    return np.column_stack([np.broadcast_to(np.asarray(c, dtype=float), (batch,)) for c in cols])


def perturbed_diffdrive():
    p = SEED001_ROBOT
    right = dataclasses.replace(p.motor_right, inertia=per_run(p.motor_right.inertia), back_emf_constant=per_run(3.49e-3))
    left = dataclasses.replace(p.motor_left, resistance=per_run(p.motor_left.resistance))
    return dataclasses.replace(p, mass=per_run(p.mass), wheel_radius_left=per_run(0.061, 0.01), motor_right=right,
                               motor_left=left, slip_right=np.linspace(0.0, 0.1, B), slip_left=0.02)


@pytest.mark.parametrize("params", [SEED001_ROBOT, perturbed_diffdrive()], ids=["scalar", "per-run"])
def test_diffdrive_matrix_equals_the_old_column_order(params):
    np.testing.assert_array_equal(params.vector(B), old_diffdrive_matrix(params, B))
    np.testing.assert_array_equal(DifferentialDrivePlant(params).parameter_matrix(B), old_diffdrive_matrix(params, B))


def test_diffdrive_kernel_constants_are_the_old_literal_columns():
    old = dict(_MASS=0, _YAW_INERTIA=1, _RADIUS_R=2, _RADIUS_L=3, _TRACK=4, _RESISTANCE_R=5, _TORQUE_CONSTANT_R=6,
               _BACK_EMF_R=7, _VISCOUS_R=8, _INERTIA_R=9, _VOLTAGE_LIMIT_R=10, _RESISTANCE_L=11, _TORQUE_CONSTANT_L=12,
               _BACK_EMF_L=13, _VISCOUS_L=14, _INERTIA_L=15, _VOLTAGE_LIMIT_L=16, _SLIP_R=17, _SLIP_L=18)
    for name, column in old.items():
        value = getattr(differential, name)
        assert type(value) is int and value == column, name
    assert DIFFDRIVE_LAYOUT.size == 19


@pytest.mark.parametrize(
    "change, field, bound",
    [(dict(mass=np.array([18.5, -1.0])), "mass", "> 0"), (dict(track=0.0), "track", "> 0"),
     (dict(slip_left=1.0), "slip_left", ">= 0 and < 1"), (dict(slip_right=-0.01), "slip_right", ">= 0 and < 1")],
)
def test_diffdrive_bound_errors_name_the_field(change, field, bound):
    with pytest.raises(ParameterBoundError) as info:
        dataclasses.replace(SEED001_ROBOT, **change)
    assert info.value.field == field and bound in info.value.bound and f"differential drive {field} must be" in str(info.value)


def test_diffdrive_yaml_bounds_come_from_the_layout():
    for name, info in DifferentialDriveConfig.model_fields.items():
        if name in DIFFDRIVE_LAYOUT.names:
            assert schema_bounds(info) == DIFFDRIVE_LAYOUT.column(name).bounds, name
    for name, info in MotorConfig.model_fields.items():
        for side in ("motor_right", "motor_left"):
            if f"{side}.{name}" in DIFFDRIVE_LAYOUT.names:
                assert schema_bounds(info) == DIFFDRIVE_LAYOUT.column(f"{side}.{name}").bounds, name
    with pytest.raises(ConfigError) as err:
        validate_section(DifferentialDriveConfig, {"slip_left": 1.0}, path=("robot",))
    assert err.value.key_path == ("robot", "slip_left") and "less than 1" in err.value.message


# ---------------------------------------------------------------------------------------- the DC motor
def test_motor_matrix_and_kernel_columns_keep_the_old_order():
    from wheelsim.models import motor
    from wheelsim.models.motor import MOTOR_LAYOUT, MOTOR_PLANT_LAYOUT, SEED001_LEFT_MOTOR, MotorPlant

    m = SEED001_LEFT_MOTOR
    old = np.column_stack([np.full(B, float(v)) for v in (m.resistance, m.torque_constant, m.back_emf_constant,
                                                         m.viscous_friction, m.inertia, m.voltage_limit)])
    np.testing.assert_array_equal(m.vector(B), old)
    np.testing.assert_array_equal(MotorPlant(m, load_torque=0.25).parameter_matrix(B), np.column_stack([old, np.full(B, 0.25)]))
    for name, column in dict(_R=0, _KT=1, _KE=2, _VISC=3, _J=4, _VMAX=5, _LOAD=6).items():
        value = getattr(motor, name)
        assert type(value) is int and value == column, name
    assert MOTOR_LAYOUT.size == 6 and MOTOR_PLANT_LAYOUT.size == 7
    assert "gear_ratio" not in MOTOR_LAYOUT.names and "gear_ratio" in MOTOR_LAYOUT.fields()


@pytest.mark.parametrize(
    "change, field, bound",
    [(dict(resistance=0.0), "resistance", "> 0"), (dict(back_emf_constant=-1e-3), "back_emf_constant", ">= 0"),
     (dict(gear_ratio=0.0), "gear_ratio", "> 0"), (dict(inertia=np.array([1e-3, np.nan])), "inertia", "finite")],
)
def test_motor_bound_errors_name_the_field(change, field, bound):
    from wheelsim.models.motor import SEED001_LEFT_MOTOR

    with pytest.raises(ParameterBoundError) as info:
        dataclasses.replace(SEED001_LEFT_MOTOR, **change)
    assert info.value.field == field and bound in info.value.bound and info.value.model == "dc_motor"


def test_robot_layouts_include_the_motor_layout_under_its_field():
    from wheelsim.models.motor import MOTOR_LAYOUT

    for layout, prefixes in ((DIFFDRIVE_LAYOUT, ("motor_right", "motor_left")), (OMNI3_ROBOT_LAYOUT, ("motor",))):
        for prefix in prefixes:
            for c in MOTOR_LAYOUT.columns + MOTOR_LAYOUT.extras:
                mine = [x for x in layout.columns + layout.extras if x.field == f"{prefix}.{c.field}"]
                assert len(mine) == 1 and mine[0].bounds == c.bounds and mine[0].unit == c.unit, (prefix, c.field)
    # a per-run gear ratio out of bounds is caught by the robot's layout too (extras are validated)
    with pytest.raises(ParameterBoundError) as info:
        DIFFDRIVE_LAYOUT.validate({"motor_left.gear_ratio": np.array([64.0, -2.0])})
    assert info.value.field == "motor_left.gear_ratio" and info.value.run == 1


def test_motor_yaml_bounds_come_from_the_motor_layout():
    from wheelsim.models.motor import MOTOR_LAYOUT
    from wheelsim.scenario.components import Omni3MotorSection

    for model in (MotorConfig, Omni3MotorSection):
        for name, info in model.model_fields.items():
            expected = {k: v for k, v in MOTOR_LAYOUT.schema(name).items() if k != "description"}
            assert schema_bounds(info) == expected, (model.__name__, name)
    with pytest.raises(ConfigError) as err:
        validate_section(MotorConfig, {"gear_ratio": 0.0}, path=("robot", "motor_left"))
    assert err.value.key_path == ("robot", "motor_left", "gear_ratio")


# ---------------------------------------------------------------------------------------- Monte Carlo
CONFIGS = Path(__file__).resolve().parents[1] / "configs"
RUNS = [0, 3, 5, 9]


def relative_normal(nominal: float, std: float, seed: int, key: str, runs=RUNS) -> np.ndarray:
    """The per-run draw of a ``{dist: normal, relative: true}`` perturbation, written out independently."""
    return nominal * (1.0 + np.array([0.0 + std * g.standard_normal() for g in run_generators(seed, runs, f"monte_carlo/{key}")]))


def test_perturbed_diffdrive_is_the_validated_params_with_the_same_draws():
    scenario = load_scenario(CONFIGS / "seed001_monte_carlo.yaml")
    nominal_cfg = scenario.components[("robot",)]
    robot = perturbed_components(scenario, RUNS)[("robot",)]
    assert isinstance(robot, PerturbedComponent) and not isinstance(robot, type(nominal_cfg))
    nominal = nominal_cfg.params()
    mass = relative_normal(18.5, 0.05, 7, "robot.mass")
    inertia_r = relative_normal(float(nominal.motor_right.inertia), 0.1, 7, "robot.motor_right.inertia")
    np.testing.assert_array_equal(robot.params().mass, mass)
    np.testing.assert_array_equal(robot.mass, mass)
    np.testing.assert_array_equal(robot.motor_right.inertia, inertia_r)
    assert robot.initial_pose == nominal_cfg.initial_pose and robot.preset == "seed001"
    expected = old_diffdrive_matrix(robot.params(), len(RUNS))
    assert expected[:, 9].tolist() == inertia_r.tolist() and expected[:, 0].tolist() == mass.tolist()
    np.testing.assert_array_equal(DifferentialDrivePlant(robot.params()).parameter_matrix(len(RUNS)), expected)
    # the nominal config is untouched: no field of a pydantic model was overwritten
    assert nominal_cfg.mass == 18.5 and np.ndim(nominal_cfg.motor_right.inertia) == 0


def test_perturbed_omni3_keeps_the_back_emf_with_the_torque_constant():
    scenario = load_scenario(CONFIGS / "seed000_comparison.yaml")
    robot = perturbed_components(scenario, RUNS)[("robot",)].params()
    kt = relative_normal(float(scenario.components[("robot",)].motor.torque_constant), 0.10, 2024,
                         "robot.motor.torque_constant")
    np.testing.assert_array_equal(robot.motor.torque_constant, kt)
    np.testing.assert_array_equal(robot.motor.back_emf_constant, kt)
    np.testing.assert_array_equal(robot.mass, relative_normal(10.0, 0.10, 2024, "robot.mass"))


@pytest.mark.parametrize(
    "config, key, field",
    [("seed001_monte_carlo.yaml", "robot.mass", "mass"),
     ("seed001_monte_carlo.yaml", "robot.motor_right.inertia", "motor_right.inertia"),
     ("seed000_comparison.yaml", "robot.mass", "mass"),
     ("seed000_comparison.yaml", "robot.motor.resistance", "motor.resistance")],
)
def test_a_perturbation_out_of_bounds_is_a_config_error_naming_its_key(config, key, field):
    data = yaml.safe_load((CONFIGS / config).read_text())
    data["monte_carlo"]["perturb"][key] = {"dist": "normal", "std": 3.0, "relative": True}
    scenario = scenario_from_dict(data)
    with pytest.raises(ConfigError) as info:
        perturbed_components(scenario, list(range(20)))
    err = info.value
    assert err.key_path == ("monte_carlo", "perturb", key), err
    assert "a perturbed run is not physical: in run " in err.message and f"{field} = -" in err.message
    assert f"{field} must be finite and > 0" in err.message


def test_a_perturbation_breaking_a_cross_field_bound_names_the_key():
    scenario = load_scenario(CONFIGS / "seed000_comparison.yaml",
                             ["monte_carlo.perturb={robot.contact_radius_inner: {dist: uniform, low: 0.3, high: 0.4}}"])
    with pytest.raises(ConfigError) as info:
        perturbed_components(scenario, [0, 1])
    assert info.value.key_path == ("monte_carlo", "perturb", "robot.contact_radius_inner")
    assert "contact_radius_outer must be >= contact_radius_inner" in info.value.message
