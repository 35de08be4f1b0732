"""The paper scenarios run closed_loop compositions, and nothing moved when they did.

Seed 000's target tracking, seed 001's trajectory tracking and the displacement tests build their
loops from ``closed_loop`` documents (:func:`wheelsim.scenario.closed_loop.compose`). Each is
checked three ways, with ``np.array_equal`` on every recorded signal:

1. against the loop wired by hand here from the library's block classes, as the experiments wired
   it before the move (the independent reference: different code building the same loop);
2. against its own ``loop_<case>.yaml`` (written to the run folder), run as a ``loop: closed_loop``
   file by ``wheelsim``'s runner: the YAML is the loop, not a picture of it;
3. the runs take the fused path (``Result.meta["path"]``), and the forced Python path equals it.

Horizons are cut short (one to a few seconds) and batches kept small: the loops compile once for
the suite, and the encoders' floors make any difference in the last bit show as a different pulse
count within a few samples.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from wheelsim.control.disturbance_rejection import DisturbanceRejectionController
from wheelsim.control.kinematic import MartinsTanhController, WheelSpeedReference
from wheelsim.control.open_loop import OpenLoopVelocity
from wheelsim.control.pi import PIController
from wheelsim.errors import ConfigError
from wheelsim.estimation.cv_kalman import ConstantVelocityKalmanBlock
from wheelsim.estimation.eso import ExtendedStateObserver
from wheelsim.estimation.odometry import Odometry
from wheelsim.experiments.seed000_closed_loop import (
    nominal_input_gain,
    simulate_tracking,
)
from wheelsim.experiments.seed000_target_tracking import case_inputs
from wheelsim.models.differential import DifferentialDrivePlant
from wheelsim.models.omni3 import MAX_EVENTS, Omni3EventPlant
from wheelsim.planning.delayed import Delayed
from wheelsim.planning.paths import Line
from wheelsim.planning.target_reference import TargetReference
from wheelsim.scenario import load_scenario, run_scenario
from wheelsim.scenario.closed_loop import compose
from wheelsim.scenario.components import pi_gains
from wheelsim.scenario.runner import perturbed_components
from wheelsim.sensors.encoder import HallEncoder
from wheelsim.sensors.pose import POSE_CHANNELS, NoisyPoseSensor, TargetSensor
from wheelsim.sim import Simulator

CONFIGS = Path(__file__).resolve().parents[1] / "configs"


def _assert_same(ours, reference, skip=()):
    """Every signal of ``reference`` is in ``ours``, bit for bit, on the same time grid."""
    assert np.array_equal(ours.time, reference.time)
    names = [n for n in reference.signals if n not in skip]
    assert names
    for name in names:
        assert name in ours.signals, name
        assert ours[name].shape == reference[name].shape, name
        assert np.array_equal(ours[name], reference[name]), name


def _sim(plant, blocks, cfg_sim, duration, path="auto"):
    return Simulator(plant, blocks, dt=cfg_sim.dt, duration=duration, integrator=cfg_sim.integrator,
                     record_period=cfg_sim.record_period, divergence_bound=cfg_sim.divergence_bound, path=path)


def _yaml_run(file: Path, runs: list[int]):
    """A written ``loop_<case>.yaml`` run by the scenario runner as any closed_loop file."""
    overrides = [f"monte_carlo={{runs: {max(runs) + 1}}}"]
    outcome = run_scenario(load_scenario(file, overrides), run_indices=runs)
    return outcome.results["loop"]


# ---------------------------------------------------------------------------------------- seed 001 tracking
FLAGSHIP_SHORT = ["cases.line.duration=4.0", "cases.circle.duration=3.0"]


def _tracking_by_hand(scenario, robot_section, case: str, runs: list[int], seed: int):
    """Seed 001 Fig. 5 wired by hand: encoder -> odometry -> Martins tanh -> wheel references -> PI."""
    cfg = scenario.config
    nominal = scenario.components[("robot",)]
    enc, pi_cfg, traj = (scenario.components[(k,)] for k in ("encoder", "speed_controller", "trajectory_controller"))
    ref = cfg.cases[case].reference
    path = Line(tuple(ref.model_extra["start"]), tuple(ref.model_extra["end"]), ref.model_extra["speed"],
                ref.model_extra["acceleration"])
    r_nom, track = nominal.nominal_wheel_radius, float(nominal.track)
    kp, ti, _, _ = pi_gains(pi_cfg, nominal)
    blocks = [
        HallEncoder(enc.period, [nominal.motor_right.gear_ratio, nominal.motor_left.gear_ratio], enc.pulses_per_rev),
        Odometry(r_nom, track, enc.period, initial_pose=nominal.initial_pose),
        MartinsTanhController(path, traj.handle_distance, traj.gains, traj.saturation, traj.period),
        WheelSpeedReference(r_nom, track, traj.period),
        PIController(kp, ti, pi_cfg.period, limit=[nominal.motor_right.voltage_limit, nominal.motor_left.voltage_limit]),
    ]
    plant = DifferentialDrivePlant(robot_section.params(), initial_pose=nominal.initial_pose)
    sim = _sim(plant, blocks, cfg.sim, cfg.cases[case].duration)
    return sim.run(batch=len(runs), seed=seed, run_indices=runs)


def test_seed001_tracking_equals_the_loop_wired_by_hand_and_its_yaml(tmp_path):
    scenario = load_scenario(CONFIGS / "seed001_trajectory_tracking.yaml", FLAGSHIP_SHORT)
    outcome = run_scenario(scenario)
    line = outcome.results["line"]
    assert line.meta["path"] == "fused"
    by_hand = _tracking_by_hand(scenario, scenario.components[("robot",)], "line", [0], scenario.config.seed)
    _assert_same(line, by_hand)
    assert np.abs(line["voltage"]).max() > 1.0  # the loop really drove the robot
    files = scenario.loop.artifacts(outcome, tmp_path)
    assert sorted(f.name for f in files) == ["loop_circle.yaml", "loop_line.yaml"]
    _assert_same(line, _yaml_run(tmp_path / "loop_line.yaml", [0]))
    _assert_same(outcome.results["circle"], _yaml_run(tmp_path / "loop_circle.yaml", [0]))


def test_seed001_monte_carlo_robots_equal_the_loop_wired_by_hand():
    """Perturbed robots (per-run parameters in the plant, controllers on the nominal one), repeated run."""
    scenario = load_scenario(CONFIGS / "seed001_monte_carlo.yaml", ["cases.line.duration=3.0"])
    runs = [5, 0, 5]
    outcome = run_scenario(scenario, run_indices=runs)
    robot = perturbed_components(scenario, runs)[("robot",)]
    _assert_same(outcome.results["line"], _tracking_by_hand(scenario, robot, "line", runs, scenario.config.seed))
    state = outcome.results["line"]["state"]
    assert np.array_equal(state[0], state[2]) and not np.array_equal(state[0], state[1])


# ---------------------------------------------------------------------------------------- displacement tests
DISPLACEMENT_SHORT = ["tests={test1: {displacement: [0.2, 0.0], speed: 0.0675}}", "monitoring.rest_after=1.0"]


@pytest.mark.parametrize("with_controller", [True, False], ids=["with_controller", "open_loop"])
def test_displacement_test_loops_equal_the_loops_wired_by_hand(with_controller, tmp_path):
    scenario = load_scenario(CONFIGS / "seed001_displacement_tests.yaml", DISPLACEMENT_SHORT)
    cfg, loop = scenario.config, scenario.loop
    result = loop.simulate(cfg, "test1", with_controller, 1, [0], cfg.seed)
    assert result.meta["path"] == "fused"
    # by hand: the delayed line of the point h, the test's heading, the robot's firmware geometry
    robot, enc, traj = cfg.robot, cfg.encoder, cfg.trajectory_controller
    a, (x0, y0) = traj.handle_distance, robot.initial_pose[:2]
    start = (x0 + a, y0)  # heading 0: along +x
    timeline = loop.timeline(cfg, "test1")
    path = Delayed(Line(start, (start[0] + 0.2, start[1]), 0.0675, cfg.monitoring.acceleration), timeline.start)
    r_nom, track = robot.nominal_wheel_radius, float(robot.track)
    kp, ti, _, _ = pi_gains(cfg.speed_controller, robot)
    command = (MartinsTanhController(path, a, traj.gains, traj.saturation, traj.period) if with_controller
               else OpenLoopVelocity(path, traj.period))
    blocks = [HallEncoder(enc.period, [robot.motor_right.gear_ratio, robot.motor_left.gear_ratio], enc.pulses_per_rev),
              Odometry(r_nom, track, enc.period, initial_pose=(x0, y0, 0.0)), command,
              WheelSpeedReference(r_nom, track, traj.period),
              PIController(kp, ti, cfg.speed_controller.period,
                           limit=[robot.motor_right.voltage_limit, robot.motor_left.voltage_limit])]
    plant = DifferentialDrivePlant(robot.params(), initial_pose=(x0, y0, 0.0))
    by_hand = _sim(plant, blocks, cfg.sim, timeline.duration).run(batch=1, seed=cfg.seed, run_indices=[0])
    _assert_same(result, by_hand)
    assert result["state"][0, -1, 0] - x0 > 0.1  # the robot moved most of the 0.2 m
    mode = "with_controller" if with_controller else "open_loop"
    loop.composition(cfg, "test1", with_controller).write(tmp_path / "loop.yaml", seed=cfg.seed)
    _assert_same(result, _yaml_run(tmp_path / "loop.yaml", [0]))
    python = loop.simulate(cfg.model_copy(update={"path": "python"}), "test1", with_controller, 1, [0], cfg.seed)
    assert python.meta["path"] == "python", mode
    _assert_same(result, python)


# ---------------------------------------------------------------------------------------- seed 000
def _seed000_by_hand(robot, settings, setup, runs, seed, path="auto"):
    """Seed 000 sec. 4 wired by hand: pose sensor, target sensor, target filter, observer, compensated law."""
    g = nominal_input_gain(setup.nominal, setup.heading_reference)
    T = setup.control_period
    limit = float(setup.nominal.motor.voltage_limit)
    blocks = [
        NoisyPoseSensor(setup.pose_period, setup.pose_position_std, setup.pose_heading_std),
        TargetSensor(setup.target, setup.target_period, setup.target_std),
        TargetReference(setup.target, T, setup.heading_reference, setup.reference_mode,
                        measurement_period=setup.target_period, acceleration_noise=setup.target_acceleration_noise,
                        measurement_std=setup.target_filter_std, noise_model=setup.target_noise_model,
                        initial_velocity_std=setup.target_initial_velocity_std),
    ]
    if settings.kind == "lkf":
        blocks += [
            ConstantVelocityKalmanBlock("pose_measured", T, settings.acceleration_noise, settings.measurement_std,
                                        axes=POSE_CHANNELS, measurement_period=setup.pose_period,
                                        noise_model=settings.noise_model, output="lkf", name="observer"),
            DisturbanceRejectionController(settings.kp, settings.kd, g, T, limit=limit, error_source="measured", observer=None,
                                           measurement="lkf_position", measurement_velocity="lkf_velocity", name="controller"),
        ]
    elif settings.observer_input == "pose":
        blocks += [
            ExtendedStateObserver(settings.order, settings.bandwidth, g, T, reference=None, reference_acceleration=None,
                                  name="observer"),
            DisturbanceRejectionController(settings.kp, settings.kd, g, T, limit=limit, error_source="measured",
                                           measurement="eso_error", measurement_velocity="eso_error_rate", name="controller"),
        ]
    else:
        blocks += [ExtendedStateObserver(settings.order, settings.bandwidth, g, T, name="observer"),
                   DisturbanceRejectionController(settings.kp, settings.kd, g, T, limit=limit, name="controller")]
    plant = Omni3EventPlant(robot, setup.disturbance, setup.events, initial_pose=setup.initial_pose)
    sim = Simulator(plant, blocks, dt=setup.dt, duration=setup.duration, record_period=setup.record_period,
                    divergence_bound=setup.divergence_bound, path=path)
    return sim.run(batch=len(runs), seed=seed, run_indices=runs)


@pytest.mark.parametrize("case", ["proposed", "lkf", "proposed_error"])
def test_seed000_variants_equal_the_loop_wired_by_hand(case):
    """The pose observer (bat-tuned gains file), the LKF baseline and the error observer, on two perturbed robots."""
    scenario = load_scenario(CONFIGS / "seed000_comparison.yaml", ["sim.duration=1.0"])
    runs = [3, 1]
    robot, setup, settings = case_inputs(scenario, case, runs)
    ours = simulate_tracking(robot, settings, setup, runs, seed=7)
    assert ours.meta["path"] == "fused"
    _assert_same(ours, _seed000_by_hand(robot, settings, setup, runs, seed=7))
    assert np.abs(ours["voltage"]).max() > 0.1


def test_seed000_case_equals_its_yaml_and_the_python_path(tmp_path):
    """Case nonparametric (nominal robot; noise, pulses, contact switching): its loop_<case>.yaml reruns it."""
    scenario = load_scenario(CONFIGS / "seed000_target_tracking.yaml",
                             ["sim.duration=4.5", "cases={nonparametric: {controller: proposed, parametric_uncertainty: false}}",
                              "ratios=[]", "expect=[]"])
    outcome = run_scenario(scenario, run_indices=[0, 2])
    result = outcome.results["nonparametric"]
    assert result.meta["path"] == "fused"
    assert np.abs(result["external_force"]).max() == 10.0  # the 10 N pulse at 4 s is in the loop
    (file,) = scenario.loop.artifacts(outcome, tmp_path)
    dropped = ("eso_state", "voltage_command", "target_velocity")  # the experiment keeps none in its results
    _assert_same(result, _yaml_run(file, [0, 2]), skip=dropped)
    robot, setup, settings = case_inputs(scenario, "nonparametric", [0, 2])
    python = simulate_tracking(robot, settings, setup, [0, 2], seed=scenario.config.seed, path="python")
    assert python.meta["path"] == "python"
    _assert_same(result, python, skip=dropped)


def test_per_run_gains_of_a_population_equal_each_run_alone():
    """Per-run (B, 3) gains go through the composition's schema; run i equals run i simulated alone."""
    scenario = load_scenario(CONFIGS / "seed000_target_tracking.yaml", ["sim.duration=0.5"])
    robot, setup, settings = case_inputs(scenario, "nominal", [0])
    kp = np.array([[600.0, 610.0, 620.0], [500.0, 500.0, 500.0]])
    kd = np.array([[40.0, 41.0, 42.0], [35.0, 35.0, 35.0]])
    bandwidth = np.array([[40.0, 40.0, 40.0], [30.0, 35.0, 45.0]])
    both = simulate_tracking(robot, dataclasses.replace(settings, kp=kp, kd=kd, bandwidth=bandwidth), setup, [0, 1])
    for i in range(2):
        alone = simulate_tracking(robot, dataclasses.replace(settings, kp=kp[i], kd=kd[i], bandwidth=bandwidth[i]), setup, [i])
        assert np.array_equal(both["state"][i], alone["state"][0])
        assert np.array_equal(both["voltage"][i], alone["voltage"][0])
    assert not np.array_equal(both["state"][0], both["state"][1])


# ---------------------------------------------------------------------------------------- the new blocks' checks
def _doc(blocks, plant=None):
    return {"name": "t", "sim": {"dt": 0.001, "duration": 0.1},
            "plant": plant or {"type": "differential_drive", "preset": "seed001"}, "blocks": blocks}


PI = {"type": "pi", "period": 0.01, "kp": 1.0, "ti": 1.0}
ENC = {"type": "hall_encoder", "period": 0.01}


@pytest.mark.parametrize("blocks, key, words", [
    ([ENC, {"type": "martins_tanh", "period": 0.01, "path": {"type": "lin"}}, PI], ("blocks", 1), ["path.type", "'line'"]),
    ([ENC, {"type": "martins_tanh", "period": 0.01, "path": {"type": "line", "speed": -1}}, PI], ("blocks", 1), ["path.speed"]),
    ([ENC, {"type": "odometry", "period": 0.01, "wheel_radius": 0.06, "track": 0.6, "measurement": "wheel_speed"}, PI],
     ("blocks", 1, "measurement"), ["'wheel_speed'", "no block writes"]),
    ([ENC, {"type": "wheel_speed_reference", "period": 0.01, "wheel_radius": 0.06, "track": 0.6}, PI],
     ("blocks", 1, "command"), ["'velocity_command'"]),
    ([ENC, {"type": "odometry", "period": 0.01, "wheel_radius": -0.06, "track": 0.6}, PI], ("blocks", 1, "wheel_radius"), ["0"]),
])
def test_new_blocks_name_the_key_of_a_mistake(blocks, key, words):
    with pytest.raises(ConfigError) as info:
        compose(_doc(blocks), file="loop.yaml")
    assert tuple(info.value.key_path[: len(key)]) == key, info.value.key_path
    for word in words:
        assert word in str(info.value), str(info.value)


SETPOINT = {"type": "setpoint", "period": 0.01, "values": [1.0, 1.0], "output": "wheel_speed_reference"}
SEVEN = {"type": "static_gain", "period": 0.01, "gain": 1.0, "size": 7, "input": "state", "output": "seven"}
POSE3 = {"type": "pose_sensor", "name": "true_pose", "period": 0.01, "output": "pose3"}


@pytest.mark.parametrize("extra, fix, key", [
    ({"type": "martins_tanh", "period": 0.01, "path": {"type": "line"}, "pose": "voltage", "output": "cmd"},
     {"pose": "pose3"}, "pose"),  # the PI's 2 voltages read as a pose
    ({"type": "odometry", "period": 0.01, "wheel_radius": 0.06, "track": 0.6, "measurement": "seven"},
     {"measurement": "wheel_speed_measured"}, "measurement"),
    ({"type": "wheel_speed_reference", "period": 0.01, "wheel_radius": 0.06, "track": 0.6, "command": "seven", "output": "w"},
     {"command": "wheel_speed_measured"}, "command"),
    ({"type": "target_reference", "period": 0.01, "measurement": "seven"}, {"measurement": "wheel_speed_measured"},
     "measurement"),
    ({"type": "pose_sensor", "period": 0.01, "pose_states": [0, 1, 9], "output": "p"}, {"pose_states": [0, 1, 2]}, None),
])
def test_new_blocks_refuse_a_signal_of_the_wrong_shape(extra, fix, key):
    """The same block reading a right-sized signal composes; the wrong size is refused at its key."""
    blocks = [ENC, SETPOINT, PI, SEVEN, POSE3]
    compose(_doc([*blocks, {**extra, **fix}]))
    with pytest.raises(ConfigError) as info:
        compose(_doc([*blocks, extra]))
    expected = ("blocks", 5) if key is None else ("blocks", 5, key)
    assert tuple(info.value.key_path) == expected, (info.value.key_path, str(info.value))


def test_target_and_plant_sections_refuse_what_they_cannot_mean():
    target_ref = {"type": "target_reference", "period": 0.001, "mode": "exact",
                  "target": {"waypoints": [[1, 0], [0, 1], [-1, 0]], "radius": 2.0}}
    omni = {"type": "omni3", "disturbance": {"events": [{"start": 0.0, "duration": 1.0}] * (MAX_EVENTS + 1)}}
    with pytest.raises(ConfigError, match="waypoints or the zig-zag"):
        compose(_doc([target_ref], plant={"type": "omni3"}))
    with pytest.raises(ConfigError) as info:
        compose(_doc([{"type": "static_gain", "period": 0.001, "gain": 0.0, "size": 3, "input": "state", "output": "voltage"}],
                     plant=omni))
    assert info.value.key_path[:3] == ("plant", "disturbance", "events")
    # the exact target reference reads no signal: it composes with the omni robot as it stands
    fine = compose(_doc([target_ref | {"target": {"leg_time": 2.0}},
                         {"type": "static_gain", "period": 0.001, "gain": 0.0, "size": 3, "input": "reference",
                          "output": "voltage"}], plant={"type": "omni3"}))
    _, blocks = fine.build()
    assert blocks[0].inputs == () and set(blocks[0].outputs) == {"reference", "reference_velocity", "reference_acceleration"}
