"""``loop: closed_loop``: loops written in YAML alone run fused, equal the Python path, and every
wiring mistake is a ConfigError that names its key."""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest
import yaml

from wheelsim.errors import ConfigError
from wheelsim.scenario import run_scenario, scenario_from_dict
from wheelsim.scenario.closed_loop import signal_slice

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
OMNI = yaml.safe_load((CONFIGS / "compose_omni3_wheel_speed_pi.yaml").read_text())
DIFF = yaml.safe_load((CONFIGS / "compose_seed001_eso_speed_pi.yaml").read_text())


def _short(data, duration):
    data = copy.deepcopy(data)
    data["sim"]["duration"] = duration
    for m in data.get("metrics", []):
        m["start"] = min(m.get("start", 0.0), duration / 2)
    return data


def _run(data, **changes):
    data = copy.deepcopy(data)
    data.update(changes)
    return run_scenario(scenario_from_dict(data, file="test.yaml"))


@pytest.mark.parametrize("config", [OMNI, DIFF], ids=["omni3_pi", "seed001_eso_pi"])
def test_shipped_compositions_run_fused_and_equal_the_python_path(config):
    data = _short(config, 2.0)
    fused = _run(data)
    python = _run(data, path="python")
    a, b = fused.results["loop"], python.results["loop"]
    assert a.meta["path"] == "fused" and b.meta["path"] == "python"
    for name in a.signals:
        assert np.array_equal(a[name], b[name], equal_nan=True), name
    assert fused.metrics.keys() == python.metrics.keys() and fused.metrics
    for name in fused.metrics:
        assert np.array_equal(fused.metrics[name], python.metrics[name])


def test_omni3_pi_loops_hold_the_wheel_speeds_at_their_setpoints():
    """Integral action: after the last step the wheel speeds settle to the setpoints within the
    Hall encoder's speed quantum 2 pi / (pulses per wheel rev * T_s)."""
    out = _run(OMNI)
    res = out.results["loop"]
    quantum = 2 * np.pi / (64 * 19.0 * 0.01)
    late = res.time >= 3.0
    true_speed = np.gradient(res["state"][0][:, 6:9], res.time, axis=0)[late]
    ref = res["wheel_speed_reference"][0][late]
    assert np.max(np.abs(np.mean(true_speed, axis=0) - ref[-1])) < quantum
    assert out.metrics["voltage_peak"][0] <= 12.0


def test_observer_speed_beats_the_quantised_hall_speed():
    """The LESO on the wheel angles estimates the true wheel speed far better than the Hall speed,
    whose error is of the order of its quantum (1.6 rad/s at 10 ms)."""
    out = _run(_short(DIFF, 4.0))
    assert out.metrics["observer_speed_error_rmse"][0] < 0.1 * out.metrics["hall_speed_error_rmse"][0]


def test_metrics_match_their_definitions():
    data = _short(OMNI, 1.0)
    data["metrics"] = [
        {"name": "rmse", "kind": "rmse", "signal": "wheel_speed[0:2]", "reference": "wheel_speed_reference[0:2]", "start": 0.5},
        {"name": "max_abs", "kind": "max_abs", "signal": "voltage[1]"},
        {"name": "mean_abs", "kind": "mean_abs", "signal": "state[3:5]"},
        {"name": "final", "kind": "final_abs", "signal": "wheel_speed", "reference": "wheel_speed_reference"},
    ]
    out = _run(data)
    res = out.results["loop"]
    keep = res.time >= 0.5 - 1e-12
    err = res["wheel_speed"][0, keep, 0:2] - res["wheel_speed_reference"][0, keep, 0:2]
    assert out.metrics["rmse"][0] == pytest.approx(np.sqrt(np.mean(np.sum(err**2, axis=-1))), rel=1e-12)
    assert out.metrics["max_abs"][0] == pytest.approx(np.max(np.abs(res["voltage"][0, :, 1])))
    assert out.metrics["mean_abs"][0] == pytest.approx(np.mean(np.abs(res["state"][0, :, 3:5])))
    assert out.metrics["final"][0] == pytest.approx(np.sum(np.abs(res["wheel_speed"][0, -1] - res["wheel_speed_reference"][0, -1])))


def test_monte_carlo_runs_are_batch_independent():
    data = _short(OMNI, 1.0)
    data["monte_carlo"] = {"runs": 3, "perturb": {"plant.mass": {"dist": "normal", "std": 0.2}}}
    batch = run_scenario(scenario_from_dict(data))
    alone = run_scenario(scenario_from_dict(data), run_indices=[2])
    assert np.array_equal(batch.results["loop"]["state"][2], alone.results["loop"]["state"][0])
    assert not np.array_equal(batch.results["loop"]["state"][0], batch.results["loop"]["state"][1])


def test_signal_slice():
    assert signal_slice("state[0:2]") == ("state", slice(0, 2))
    assert signal_slice("voltage[1]") == ("voltage", slice(1, 2))
    assert signal_slice("voltage[-1]") == ("voltage", slice(-1, None))
    assert signal_slice("a_b") == ("a_b", slice(None))
    with pytest.raises(ValueError):
        signal_slice("x[1:2")


def _bad(mutate):
    data = copy.deepcopy(OMNI)
    mutate(data)
    with pytest.raises(ConfigError) as err:
        scenario_from_dict(data, file="bad.yaml")
    return err.value


def test_a_block_reading_an_unwritten_signal_names_the_key():
    err = _bad(lambda d: d["blocks"][2].update(measurement="wheel_sped"))
    assert err.key_path == ("blocks", 2, "measurement")
    assert "'wheel_sped'" in err.message and "no block writes" in err.message and "wheel_speed" in err.message


def test_a_signal_written_twice_names_the_key():
    err = _bad(lambda d: d["blocks"][1].update(output="wheel_speed"))
    assert err.key_path == ("blocks", 1, "output")
    assert "already written by blocks[0]" in err.message


def test_the_plant_input_must_be_written_with_its_size():
    err = _bad(lambda d: d["blocks"][2].update(output="volts"))
    assert err.key_path == ("plant",) and "'voltage'" in err.message

    def two_volts(d):
        d["blocks"][2]["output"] = "volts"
        d["blocks"].append({"type": "setpoint", "name": "volts2", "period": 0.01, "values": [0.0, 0.0], "output": "voltage"})

    err = _bad(two_volts)
    assert err.key_path == ("blocks", 3, "output") and "shape (3,)" in err.message and "(2,)" in err.message


def test_unknown_block_types_keys_names_and_periods():
    err = _bad(lambda d: d["blocks"][0].update(type="hall_encodr"))
    assert err.key_path == ("blocks", 0, "type") and "did you mean 'hall_encoder'" in err.message
    err = _bad(lambda d: d["blocks"][0].update(pulses=6))
    assert err.key_path[:2] == ("blocks", 0) and "pulses" in str(err)
    err = _bad(lambda d: d["blocks"][1].update(name="wheel_encoders"))
    assert err.key_path == ("blocks", 1, "name") and "unique" in err.message
    err = _bad(lambda d: d["blocks"][2].update(period=0.0105))
    assert err.key_path == ("blocks", 2, "period") and "whole multiple" in err.message
    err = _bad(lambda d: d["metrics"][0].update(signal="wheel_speeed"))
    assert err.key_path == ("metrics", 0, "signal") and "no signal" in err.message


def test_an_input_of_the_wrong_shape_names_the_key():
    # the PI has three channels; give it a two-component setpoint
    err = _bad(lambda d: d["blocks"][1].update(values=[[0.0, 0.0], [5.0, -5.0], [5.0, 5.0]]))
    assert err.key_path == ("blocks", 2, "reference")
    assert "shape (3,)" in err.message and "(2,)" in err.message
    # the encoder reads wheel angle state 9; the omni3 plant has 9 states (0..8)
    err = _bad(lambda d: d["blocks"][0].update(angle_states=[6, 7, 9]))
    assert err.key_path == ("blocks", 0) and "10 plant states" in err.message and "has 9" in err.message


def test_engine_checks_input_shapes_for_python_built_loops():
    from wheelsim.control.pi import PIController
    from wheelsim.models.omni3 import Omni3Plant
    from wheelsim.planning.setpoints import Setpoint
    from wheelsim.sensors.encoder import HallEncoder
    from wheelsim.sim import Simulator

    blocks = [HallEncoder(0.01, 19.0, 64, (6, 7, 8), output="w"), Setpoint([1.0, 2.0], 0.01, output="r"),
              PIController(0.3, 0.1, 0.01, reference="r", measurement="w", channels=("a", "b", "c"))]
    with pytest.raises(ValueError, match="block 'speed_pi': expects 'r' of shape \\(3,\\), it has shape \\(2,\\)"):
        Simulator(Omni3Plant(), blocks, dt=0.001, duration=0.1)


def test_a_metric_starting_after_the_last_recorded_sample_names_its_key():
    def late(d):
        d["sim"]["duration"] = 1.0
        d["metrics"][0]["start"] = 1.5

    err = _bad(late)
    assert err.key_path == ("metrics", 0, "start")
    assert "after the last recorded sample (1 s)" in err.message
    ok = copy.deepcopy(OMNI)
    ok["sim"]["duration"], ok["metrics"][0]["start"] = 1.0, 1.0  # the sample at t = 1 s is recorded: valid
    scenario_from_dict(ok, file="ok.yaml")
