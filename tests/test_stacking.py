"""Stacked simulators (sim/stacking.py): one fused call of several candidates equals each run alone, bit for bit.

The toy loop of tests/kernel_toys.py (noisy sensor, table, stateful PI, latency) with different
gains per simulator; each stacked result is compared with ``np.array_equal`` against that
simulator's own :meth:`Simulator.run` (and with the Python path, an independent engine).
"""

from __future__ import annotations

import numpy as np
import pytest

from kernel_toys import NoisyPosition, Oscillator, Schedule, ToyPI
from wheelsim.errors import SimulationDiverged
from wheelsim.sim import Simulator
from wheelsim.sim.stacking import StackingError, run_stacked, stack_problem

DT = 1e-3


def _sim(kp=2.0, stiffness=4.0, std=0.01, latency=0.0, sensor_period=3, duration=0.5, path="auto", bound=1e6):
    blocks = [NoisyPosition(sensor_period * DT, std, latency=latency), Schedule(5 * DT), ToyPI(10 * DT, kp=kp)]
    return Simulator(Oscillator(stiffness=stiffness), blocks, dt=DT, duration=duration, record_period=2 * DT,
                     path=path, divergence_bound=bound)


def _same(a, b):
    assert a.signals.keys() == b.signals.keys()
    for name in a.signals:
        assert np.array_equal(a[name], b[name], equal_nan=True), name


@pytest.mark.parametrize("latency", [0.0, 4 * DT])
def test_stacked_candidates_equal_each_run_alone(latency):
    kps = [0.5, 2.0, 7.0]
    stiff = [4.0, 9.0, 1.0]
    runs = [0, 3, 5]  # common random numbers: every candidate on the same run indices
    sims = [_sim(kp, k, latency=latency) for kp, k in zip(kps, stiff)]
    stacked = run_stacked(sims, [runs] * 3, seed=11)
    for kp, k, res, div in zip(kps, stiff, stacked.results, stacked.diverged):
        alone = _sim(kp, k, latency=latency).run(batch=3, seed=11, run_indices=runs)
        python = _sim(kp, k, latency=latency, path="python").run(batch=3, seed=11, run_indices=runs)
        _same(res, alone)
        _same(res, python)
        assert not div.any()
    # candidates really differ (the test would pass trivially if the stack repeated one)
    assert not np.array_equal(stacked.results[0]["force"], stacked.results[1]["force"])


def test_unequal_batches_and_chunked_noise(monkeypatch):
    import wheelsim.sim.engine as engine

    monkeypatch.setattr(engine, "NOISE_BUDGET", 8 * 170 * 3)  # about 3 runs of noise per call: chunks across simulators
    sims = [_sim(1.0), _sim(3.0), _sim(5.0)]
    runs = [[0], [1, 2, 3, 4], [7, 2]]
    stacked = run_stacked(sims, runs, seed=2)
    for kp, r, res in zip([1.0, 3.0, 5.0], runs, stacked.results):
        _same(res, _sim(kp).run(batch=len(r), seed=2, run_indices=r))


def test_a_diverging_candidate_is_marked_and_the_others_are_unchanged():
    # stiffness -400 grows like cosh(20 t): its velocity 20 sinh(20 t) leaves |v| <= 10 near t = asinh(0.5) / 20
    sims = [_sim(2.0, 4.0, bound=10.0), _sim(2.0, -400.0, bound=10.0, std=0.0)]
    stacked = run_stacked(sims, [[0, 1], [0, 1]], seed=0)
    assert not stacked.diverged[0].any() and stacked.diverged[1].all()
    assert stacked.fail_time[1] == pytest.approx(np.arcsinh(0.5) / 20.0, abs=3e-3)
    _same(stacked.results[0], _sim(2.0, 4.0, bound=10.0).run(batch=2, seed=0))
    with pytest.raises(SimulationDiverged):  # alone, the same candidate raises
        _sim(2.0, -400.0, bound=10.0, std=0.0).run(batch=2, seed=0)
    assert np.isnan(stacked.results[1]["state"][:, -1]).all()


def test_different_structures_are_refused_with_the_reason():
    assert "block periods" in stack_problem([_sim(), _sim(sensor_period=4)])
    assert "number of steps" in stack_problem([_sim(), _sim(duration=0.3)])
    assert "does not run fused" in stack_problem([_sim(), _sim(path="python")])
    assert stack_problem([_sim(1.0), _sim(2.0)]) == ""
    with pytest.raises(StackingError, match="block periods"):
        run_stacked([_sim(), _sim(sensor_period=4)], [[0], [0]], seed=0)
