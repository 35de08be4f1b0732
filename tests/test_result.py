"""Result: named access, selection, exact save/load, CSV export with units, plotting."""

from __future__ import annotations

import csv

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from wheelsim.models.differential import SEED001_ROBOT, DifferentialDrivePlant  # noqa: E402
from wheelsim.sensors.encoder import HallEncoder  # noqa: E402
from wheelsim.sim import Result, Simulator  # noqa: E402
from wheelsim.sim.protocols import SignalSpec  # noqa: E402


class Volts:
    name, period, latency, inputs = "volts", 0.05, 0.0, ()
    outputs = {"voltage": SignalSpec((2,), "V", ("right", "left"))}

    def reset(self, batch, rngs=None):
        self.rngs = rngs
        return {"voltage": np.zeros((batch, 2))}

    def update(self, t, state, bus):
        # a different random voltage for every run and tick, so values are not trivial to match
        return {"voltage": np.array([g.uniform(-8, 8, size=2) for g in self.rngs])}


@pytest.fixture(scope="module")
def result():
    sim = Simulator(DifferentialDrivePlant(SEED001_ROBOT), [Volts(), HallEncoder(0.05)], dt=1e-3, duration=1.0,
                    record_period=0.01)
    return sim.run(batch=3, seed=11)


def test_shapes_and_time(result):
    assert result.batch_size == 3
    assert result["state"].shape == (3, 101, 7)
    assert result["voltage"].shape == (3, 101, 2)
    np.testing.assert_allclose(result.time, np.arange(101) * 0.01, rtol=0, atol=1e-15)
    assert result.units["voltage"] == "V"


def test_component_access(result):
    for i, name in enumerate(("x", "y", "theta", "v", "omega", "phi_right", "phi_left")):
        np.testing.assert_array_equal(result[f"state.{name}"], result.signals["state"][:, :, i])
    np.testing.assert_array_equal(result["voltage.left"], result.signals["voltage"][:, :, 1])
    assert "state.omega" in result and "state.z" not in result and "nothing" not in result
    with pytest.raises(KeyError, match="state.z"):
        result["state.z"]
    # physical sanity of the picked components: omega integrates to theta (trapezoid, 10 ms)
    theta = result["state.theta"][0]
    omega = result["state.omega"][0]
    integ = np.concatenate([[0.0], np.cumsum(0.5 * (omega[1:] + omega[:-1]) * 0.01)])
    np.testing.assert_allclose(theta, integ, atol=1e-4)


def test_select(result):
    sub = result.select([2, 0])
    assert sub.batch_size == 2
    np.testing.assert_array_equal(sub["state"][0], result["state"][2])
    np.testing.assert_array_equal(sub["voltage"][1], result["voltage"][0])
    assert result.select(1).batch_size == 1


def test_equals_detects_a_single_bit(result):
    copy = Result(result.time.copy(), {k: v.copy() for k, v in result.signals.items()}, dict(result.units),
                  dict(result.labels), dict(result.meta))
    assert copy.equals(result)
    copy.signals["state"][1, 50, 3] = np.nextafter(copy.signals["state"][1, 50, 3], np.inf)
    assert not copy.equals(result)
    assert not result.select([0, 1]).equals(result)


def test_save_load_round_trip_is_exact(result, tmp_path):
    path = result.save(tmp_path / "run.npz")
    back = Result.load(path)
    assert back.equals(result)
    assert set(back.signals) == set(result.signals)
    for name, data in result.signals.items():
        assert back.signals[name].dtype == data.dtype
        np.testing.assert_array_equal(back.signals[name], data)
    np.testing.assert_array_equal(back.time, result.time)
    assert back.units == result.units
    assert back.labels == result.labels
    assert back.meta == result.meta
    np.testing.assert_array_equal(back["state.v"], result["state.v"])


def read_csv(path):
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    return rows[0], np.array(rows[1:], dtype=float)


def test_to_csv_rows_and_values(result, tmp_path):
    header, body = read_csv(result.to_csv(tmp_path / "run.csv"))
    n_cols = 2 + 7 + 2 + 2 + 2  # run, time, state(7), voltage(2), speed(2), counts(2)
    assert len(header) == n_cols
    assert body.shape == (3 * 101, n_cols)
    assert header[0] == "run" and header[1] == "time [s]"
    col = {name.split(" [")[0]: i for i, name in enumerate(header)}
    for b in range(3):
        rows = body[body[:, 0] == b]
        assert len(rows) == 101
        np.testing.assert_array_equal(rows[:, 1], result.time)  # repr() round-trips exactly
        np.testing.assert_array_equal(rows[:, col["state.x"]], result["state.x"][b])
        np.testing.assert_array_equal(rows[:, col["voltage.right"]], result["voltage.right"][b])
        np.testing.assert_array_equal(rows[:, col["wheel_speed_measured.left"]], result["wheel_speed_measured"][b, :, 1])


def test_to_csv_header_units_of_bus_signals(result, tmp_path):
    header, _ = read_csv(result.to_csv(tmp_path / "run.csv"))
    assert "voltage.right [V]" in header
    assert "wheel_speed_measured.left [rad/s]" in header
    assert "wheel_speed_measured_counts.right [pulses]" in header


def test_to_csv_header_units_of_state_components(result, tmp_path):
    header, _ = read_csv(result.to_csv(tmp_path / "run.csv"))
    for name, unit in [("x", "m"), ("y", "m"), ("theta", "rad"), ("v", "m/s"), ("phi_left", "rad")]:
        assert f"state.{name} [{unit}]" in header
        assert result.unit(f"state.{name}") == unit
    assert result.unit("voltage.left") == "V"  # one unit shared by all components


def test_plot_returns_a_figure(result):
    import matplotlib.pyplot as plt

    fig = result.plot(["state.x", "voltage"], batch=[0, 2])
    assert fig.get_axes()[0].get_ylabel() == "state.x [m]"
    assert isinstance(fig, Figure)
    axes = fig.get_axes()
    assert len(axes) == 2
    # the drawn data are the signals: first axis, first line is run 0's x
    line = axes[0].get_lines()[0]
    np.testing.assert_array_equal(line.get_ydata(), result["state.x"][0])
    assert len(axes[1].get_lines()) == 4  # two components x two runs
    assert "[V]" in axes[1].get_ylabel()
    plt.close(fig)
    fig = result.plot()
    assert len(fig.get_axes()) == len(result.signals)
    plt.close(fig)


def test_load_reads_a_run_folder_by_case(result, tmp_path):
    from wheelsim.scenario import load_results, save_results

    other = result.select([1, 0])
    save_results(tmp_path / "timeseries.npz", {"line": result, "circle": other})
    assert Result.load(tmp_path, case="circle").equals(other)
    assert Result.load(tmp_path / "timeseries.npz", case="line").equals(result)
    with pytest.raises(KeyError, match="line, circle"):
        Result.load(tmp_path)  # two cases: which one must be said
    with pytest.raises(KeyError, match="no case 'lien'"):
        Result.load(tmp_path, case="lien")
    assert list(load_results(tmp_path)) == ["line", "circle"]
    single = tmp_path / "one"
    single.mkdir()
    save_results(single / "timeseries.npz", {"only": result})
    assert Result.load(single).equals(result)
    (tmp_path / "empty").mkdir()
    with pytest.raises(FileNotFoundError, match="not a run folder"):
        Result.load(tmp_path / "empty")


def test_repr_is_one_short_line(result):
    text = repr(result)
    assert "\n" not in text and len(text) < 300
    assert f"{result.batch_size} run(s) x {len(result.time)} samples" in text
    assert "voltage[right, left] V" in text
    assert "array(" not in text


def test_to_xarray_labels_every_axis_and_keeps_values(result):
    ds = result.to_xarray()
    assert list(ds["run"].values) == list(range(result.batch_size))
    np.testing.assert_array_equal(ds["time"].values, result.time)
    np.testing.assert_array_equal(ds["voltage"].sel(voltage_component="left").values, result["voltage.left"])
    np.testing.assert_array_equal(ds["state"].sel(state_component="x").values, result["state.x"])
    assert ds["voltage"].attrs["units"] == "V"


def test_to_xarray_without_xarray_says_how_to_install(result, monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "xarray", None)  # import xarray now fails
    with pytest.raises(ImportError, match=r"wheelsim\[xarray\]"):
        result.to_xarray()
