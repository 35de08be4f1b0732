"""The loop compiler: a generated numba loop equals the Python engine bit for bit, whatever the loop.

The toy blocks (tests/kernel_toys.py) cover what a loop can hold: a noisy sensor, a latent sensor,
a table of a known function of time, a stateful controller with an optional input, a block with
no kernel, mixed periods, Euler and RK4. Each loop is run both ways and compared with
``np.array_equal`` (bitwise, NaN-free), and against a closed form where there is one.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from kernel_toys import KernelOffset, NoisyPosition, Oscillator, PlainOffset, PythonOscillator, Schedule, ToyPI
from wheelsim.errors import SimulationDiverged
from wheelsim.sim import FusedLoop, Simulator

DT = 1e-3


def _loop(path, plant=None, latency=0.0, offset=None, integrator="rk4", std=0.01, kp=2.0, duration=0.5):
    blocks = [NoisyPosition(3 * DT, std, latency=latency), Schedule(5 * DT), ToyPI(10 * DT, kp=kp, offset=offset and "offset")]
    if offset is not None:
        blocks.insert(0, offset)
    return Simulator(plant or Oscillator(), blocks, dt=DT, duration=duration, integrator=integrator,
                     record_period=2 * DT, path=path)


def _assert_same(a, b):
    assert a.signals.keys() == b.signals.keys()
    for name in a.signals:
        assert np.array_equal(a[name], b[name], equal_nan=True), name
    assert np.array_equal(a.time, b.time)


@pytest.mark.parametrize("batch", [1, 7, 64])
def test_fused_equals_python_at_mixed_periods_with_noise(batch):
    fused = _loop("auto").run(batch=batch, seed=3)
    python = _loop("python").run(batch=batch, seed=3)
    assert fused.meta["path"] == "fused" and python.meta["path"] == "python"
    _assert_same(fused, python)
    assert not np.isnan(fused["state"]).any()


@pytest.mark.parametrize("latency_steps", [1, 3, 7, 20])
def test_fused_equals_python_with_latency(latency_steps):
    runs = [0, 4, 2]
    fused = _loop("fused", latency=latency_steps * DT).run(batch=3, seed=1, run_indices=runs)
    python = _loop("python", latency=latency_steps * DT).run(batch=3, seed=1, run_indices=runs)
    _assert_same(fused, python)


def test_latency_delays_the_measurement_by_exactly_its_steps():
    """With no noise the latent sensor's bus value at step k is x0 sampled at its last tick <= k - L."""
    res = Simulator(Oscillator(), [NoisyPosition(3 * DT, 0.0, latency=4 * DT), Schedule(5 * DT), ToyPI(10 * DT)],
                    dt=DT, duration=0.2, path="fused").run()
    x0, meas = res["state"][0, :, 0], res["position_measured"][0, :, 0]
    for k in range(len(res.time)):
        if k < 4:
            assert meas[k] == 0.0  # the initial held value
        else:
            tick_step = ((k - 4) // 3) * 3
            assert meas[k] == x0[tick_step]


def test_table_rows_are_the_function_at_each_tick():
    res = _loop("fused").run()
    sp = res["setpoint"][0]
    t = res.time
    ticks = np.floor(np.round(t / DT) / 5) * 5 * DT
    assert np.array_equal(sp[:, 0], 0.2 * np.sin(ticks))
    assert np.array_equal(sp[:, 1], np.round(ticks / (5 * DT)))


def test_euler_fused_equals_python():
    _assert_same(_loop("fused", integrator="euler").run(batch=2), _loop("python", integrator="euler").run(batch=2))


def test_repeated_run_indices_give_repeated_runs():
    res = _loop("fused").run(batch=4, seed=5, run_indices=[2, 9, 2, 9])
    alone = _loop("fused").run(batch=1, seed=5, run_indices=[9])
    assert np.array_equal(res["state"][0], res["state"][2])
    assert np.array_equal(res["state"][1], alone["state"][0])
    assert not np.array_equal(res["state"][0], res["state"][1])


def test_a_plain_python_block_takes_the_python_path_and_says_why():
    sim = _loop("auto", offset=PlainOffset(10 * DT))
    assert sim.path == "python"
    assert "offset" in sim.fuse_reason and "no kernel" in sim.fuse_reason
    with pytest.raises(ValueError, match="cannot be fused: block 'offset'"):
        _loop("fused", offset=PlainOffset(10 * DT))
    with pytest.raises(ValueError, match="no compiled right-hand side"):
        _loop("fused", plant=PythonOscillator())
    # the same loop with the offset as a kernel block fuses, and the optional input is wired
    res_plain = _loop("auto", offset=PlainOffset(10 * DT)).run(batch=2)
    res_kernel = _loop("auto", offset=KernelOffset(10 * DT)).run(batch=2)
    assert res_kernel.meta["path"] == "fused"
    _assert_same(res_plain, res_kernel)
    assert not np.array_equal(res_kernel["force"], _loop("auto").run(batch=2)["force"])


def test_pi_matches_its_difference_equation():
    """Closed form of the toy PI on the recorded signals: I_{j+1} = I_j + T e_j, u_j = kp e_j + ki I_j."""
    res = Simulator(Oscillator(), [NoisyPosition(10 * DT, 0.0), Schedule(10 * DT), ToyPI(10 * DT)],
                    dt=DT, duration=0.3, record_period=10 * DT, path="fused").run()
    e = res["setpoint"][0, :, 0] - res["position_measured"][0, :, 0]
    integral = np.concatenate([[0.0], np.cumsum(0.01 * e)])[:-1]
    np.testing.assert_allclose(res["force"][0, :, 0], 2.0 * e + 1.0 * integral, rtol=1e-12, atol=1e-15)


def test_record_selects_signals():
    sim = Simulator(Oscillator(), [NoisyPosition(3 * DT, 0.01), Schedule(5 * DT), ToyPI(10 * DT)], dt=DT,
                    duration=0.1, record=["force"])
    res = sim.run(batch=2)
    assert set(res.signals) == {"state", "force"}
    full = _loop("fused", duration=0.1).run(batch=2)
    assert np.array_equal(res["force"], Simulator(Oscillator(), [NoisyPosition(3 * DT, 0.01), Schedule(5 * DT), ToyPI(10 * DT)],
                                                  dt=DT, duration=0.1).run(batch=2)["force"])
    with pytest.raises(ValueError, match="record names signals no block writes"):
        Simulator(Oscillator(), [NoisyPosition(3 * DT, 0.01), Schedule(5 * DT), ToyPI(10 * DT)], dt=DT,
                  duration=0.1, record=["nope"])
    assert full.signals.keys() >= {"force", "integral", "setpoint", "position_measured"}


@pytest.mark.parametrize("path", ["fused", "python"])
def test_divergence_names_time_run_and_variable(path):
    # a negative stiffness makes x0 grow like exp(sqrt(k) t); run 1 is unstable, run 0 is not
    plant = Oscillator(stiffness=np.array([4.0, -400.0]), damping=0.0)
    sim = Simulator(plant, [NoisyPosition(3 * DT, 0.0), Schedule(5 * DT), ToyPI(10 * DT)], dt=DT, duration=2.0,
                    divergence_bound={"position": 10.0}, path=path)
    with pytest.raises(SimulationDiverged) as err:
        sim.run(batch=2)
    assert err.value.batch_index == 1
    assert err.value.variable == "position"
    # |x0| = cosh(20 t) exceeds 10 at t = acosh(10) / 20 = 0.1497 s
    assert err.value.time == pytest.approx(np.arccosh(10.0) / 20.0, abs=2e-3)


def test_both_paths_diverge_at_the_same_step():
    plant = Oscillator(stiffness=np.array([4.0, -400.0, -900.0]), damping=0.0)
    errors = []
    for path in ("fused", "python"):
        sim = Simulator(plant, [NoisyPosition(3 * DT, 0.0), Schedule(5 * DT), ToyPI(10 * DT)], dt=DT, duration=2.0,
                        divergence_bound=10.0, path=path)
        with pytest.raises(SimulationDiverged) as err:
            sim.run(batch=3)
        errors.append((err.value.time, err.value.batch_index, err.value.variable, err.value.value))
    assert errors[0] == errors[1]


def test_changed_gain_or_period_reuses_the_compiled_loop():
    """Values are arguments, never part of the generated source: nothing recompiles."""
    _loop("fused").run(batch=2)
    before = dict(FusedLoop._loaded)
    fn = next(iter(m for m in before.values())).fused
    n_sigs = len(fn.signatures)
    _loop("fused", kp=7.5, std=0.3).run(batch=3)
    Simulator(Oscillator(stiffness=9.0), [NoisyPosition(4 * DT, 0.0), Schedule(6 * DT), ToyPI(12 * DT, kp=1.0)],
              dt=DT, duration=0.3).run(batch=5)
    assert FusedLoop._loaded.keys() == before.keys()
    assert len(fn.signatures) == n_sigs
    # a changed structure (here: what is recorded) is a new generated module
    Simulator(Oscillator(), [NoisyPosition(3 * DT, 0.0), Schedule(5 * DT), ToyPI(10 * DT)], dt=DT, duration=0.1,
              record=["integral", "setpoint"]).run()
    assert len(FusedLoop._loaded) == len(before) + 1


def test_a_second_process_loads_the_loop_from_the_cache(tmp_path):
    """Fresh cache dir: the first process compiles, the second loads (numba cache hit, no miss)."""
    script = textwrap.dedent(
        """
        import sys
        sys.path.insert(0, %r)
        from test_fused_loop import _loop
        from wheelsim.sim import FusedLoop
        _loop("fused").run(batch=2)
        fn = next(iter(FusedLoop._loaded.values())).fused
        print(sum(fn.stats.cache_hits.values()), sum(fn.stats.cache_misses.values()))
        """
    ) % str(Path(__file__).parent)
    env = dict(os.environ, WHEELSIM_CACHE_DIR=str(tmp_path))
    outs = [subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True, check=True).stdout.split()
            for _ in range(2)]
    assert outs[0] == ["0", "1"]  # compiled
    assert outs[1] == ["1", "0"]  # loaded from the disk cache
    assert len(list(tmp_path.rglob("wheelsim_loop_*.py"))) == 1


def test_the_cache_key_follows_every_kernel_and_intrinsic_it_inlines():
    """Editing a kernel, a numba function it calls, or an intrinsic it uses changes the fingerprint."""
    from wheelsim.estimation.eso import eso_block_kernel, eso_step_run
    from wheelsim.sim import codegen, views

    base = codegen.kernel_fingerprint(eso_block_kernel)
    assert base == codegen.kernel_fingerprint(eso_block_kernel)  # deterministic
    original_getsource = codegen.inspect.getsource

    def edited(obj):
        text = original_getsource(obj)
        return text + "# edited\n" if obj in (target,) else text

    for target in (eso_step_run.py_func, views.matrix_view._defn):  # noqa: B007  (read by edited())
        codegen.inspect.getsource = edited
        try:
            assert codegen.kernel_fingerprint(eso_block_kernel) != base
        finally:
            codegen.inspect.getsource = original_getsource


class _ReadOnlyNoisyPosition(NoisyPosition):
    """The same block handing the engine read-only arrays (what np.broadcast_to gives)."""

    def kernel_setup(self, batch):
        setup = super().kernel_setup(batch)
        setup.params = np.broadcast_to(setup.params, setup.params.shape)
        setup.state = np.broadcast_to(setup.state, setup.state.shape)
        return setup


def test_read_only_setup_arrays_do_not_compile_the_loop_again():
    sims = [_loop("fused"), Simulator(Oscillator(), [_ReadOnlyNoisyPosition(3 * DT, 0.01), Schedule(5 * DT), ToyPI(10 * DT)],
                                      dt=DT, duration=0.5, record_period=2 * DT, path="fused")]
    results = [s.run(batch=2, seed=3) for s in sims]
    assert np.array_equal(results[0]["state"], results[1]["state"])
    loaded = [m.fused for m in FusedLoop._loaded.values()]
    assert all(len(f.signatures) == 1 for f in loaded), [f.signatures for f in loaded]
