"""Seed 004 velocity control, the fairness fixes: one voltage envelope for both structures, commands inside it,
sequences per run, and the phase margin identified on the SIMULATED (quantised) loop."""

from __future__ import annotations

import numpy as np
import pytest

from wheelsim.control.ssl4_state_controller import VelocityStateController, phase_margin
from wheelsim.experiments.seed004_loop_margin import crossover_margin, model_loop_gain, simulated_margins
from wheelsim.experiments.seed004_velocity_loop import (
    LoopSettings,
    SequenceCommands,
    axis_loops,
    design_feedback,
    inside_envelope,
    random_commands,
    sample_hold,
    steady_voltages,
)
from wheelsim.models.ssl4_params import ERFORCE_ROBOT, effective_mass_matrix, force_feedforward_matrix, wheel_jacobian

P = ERFORCE_ROBOT
T = 1e-3


def _model_voltages(a, v):
    """Every motor's model voltage k_EMF n + R_A T / k_M for the acceleration a at the velocity v (eq. 10, numpy)."""
    m = P.mass
    q = effective_mass_matrix(P) @ a + m * v[2] * np.array([-v[1], v[0], 0.0])
    tau = P.wheel_radius * force_feedforward_matrix(P) @ q
    n = P.gear_ratio * wheel_jacobian(P) @ v / P.wheel_radius
    return P.motor.back_emf_constant * n + P.motor.resistance * tau / P.motor.torque_constant


def test_steady_voltages_are_the_back_emf_on_pure_translation_and_rotation():
    """With omega = 0 or v = 0 no Coriolis force acts: U = k_EMF R_G (G v) / r_w, the closed form."""
    for v in ([0.0, 2.0, 0.0], [1.2, -0.7, 0.0], [0.0, 0.0, 6.0]):
        expect = P.motor.back_emf_constant * P.gear_ratio * wheel_jacobian(P) @ v / P.wheel_radius
        np.testing.assert_allclose(steady_voltages(P, [v])[0], expect, rtol=1e-12)
    v = np.array([1.0, 1.5, 4.0])  # turning while driving: the Coriolis torque adds R_A T / k_M
    np.testing.assert_allclose(steady_voltages(P, [v])[0], _model_voltages(np.zeros(3), v), rtol=1e-12)


def test_inside_envelope_keeps_feasible_commands_and_scales_the_rest_to_its_edge():
    rng = np.random.default_rng(3)
    values = rng.normal(size=(400, 3)) * [1.5, 1.5, 6.0]
    out = inside_envelope(values, P, 0.8)
    u_in, u_out = (np.abs(steady_voltages(P, x)).max(axis=1) for x in (values, out))
    fits = u_in <= 0.8 * 24.0
    assert 0 < fits.sum() < len(values)  # both kinds are present
    np.testing.assert_array_equal(out[fits], values[fits])
    assert np.all(u_out <= 0.8 * 24.0 * (1 + 1e-12))
    np.testing.assert_allclose(u_out[~fits], 0.8 * 24.0, rtol=1e-9)  # scaled to the edge, not below it
    # scaled, not turned: the direction is kept
    cos = np.sum(out[~fits] * values[~fits], axis=1) / np.linalg.norm(out[~fits], axis=1) / np.linalg.norm(values[~fits], axis=1)
    np.testing.assert_allclose(cos, 1.0, rtol=1e-12)


def _controller(envelope: bool) -> VelocityStateController:
    extra = dict(model=P, voltage_fraction=0.8) if envelope else {}
    return VelocityStateController(T, (24.0, 28.0, 26.0), (140.0, 200.0, 170.0), (4.0, 4.0, 40.0),
                                   reference="velocity_command", feedforward=None, **extra)


def test_feedback_only_output_is_held_in_the_voltage_envelope():
    """At 3.15 m/s forward the budget's 4 m/s^2 would need more than 0.8 U_max: the envelope scales it to the edge."""
    v = np.array([0.0, 3.15, 0.0])
    cmd = np.array([[0.0, 4.0, 0.0]])
    outs = {}
    for envelope in (False, True):
        c = _controller(envelope)
        c.reset(1)
        outs[envelope] = c.update(0.0, None, {"velocity_command": cmd, "velocity_estimate": v[None]})["accel_command"][0]
    assert outs[False][1] == pytest.approx(4.0)  # the budget alone
    assert np.abs(_model_voltages(outs[False], v)).max() > 0.8 * 24.0
    assert 0 < outs[True][1] < 4.0
    assert np.abs(_model_voltages(outs[True], v)).max() == pytest.approx(0.8 * 24.0, rel=1e-9)


def test_envelope_never_blocks_braking_beyond_it():
    """Faster than the envelope allows (a stronger robot than modelled): braking passes, accelerating is 0."""
    v = np.array([0.0, 3.6, 0.0])
    assert np.abs(steady_voltages(P, [v])).max() > 0.8 * 24.0
    c = _controller(True)
    for target, sign in ((0.0, -1.0), (4.5, 0.0)):
        c.reset(1)
        a = c.update(0.0, None, {"velocity_command": np.array([[0.0, target, 0.0]]),
                                 "velocity_estimate": v[None]})["accel_command"][0]
        assert np.sign(a[1]) == sign
    # the integral does not wind up while the envelope holds the output
    c.reset(1)
    for k in range(50):
        c.update(k * T, None, {"velocity_command": np.array([[0.0, 4.5, 0.0]]), "velocity_estimate": v[None]})
    np.testing.assert_array_equal(c._kstate[0, :3], 0.0)


def test_sequence_commands_give_each_run_its_own_sequence():
    rng = np.random.default_rng(1)
    seqs = [random_commands(rng, 0.5, (50.0, 100.0), 0.5, (1.0, 1.0, 3.0)) for _ in range(3)]
    which = np.array([2, 0, 1, 2])
    block = SequenceCommands(seqs, which, T)
    block.reset(which.size)
    times = np.arange(0, 0.5, T)
    got = np.stack([block.update(t, None, {})["velocity_command"] for t in times], axis=1)
    for r, s in enumerate(which):
        np.testing.assert_array_equal(got[r], sample_hold(*seqs[s], times))
    with pytest.raises(ValueError, match="index"):
        SequenceCommands(seqs, [3], T)


def test_crossover_margin_of_the_model_response_is_the_models_phase_margin():
    """The identification's arithmetic (interpolation to |L| = 1) on the linear model's own L(e^{jwT})."""
    s = LoopSettings(command_period=T)
    loops, _ = axis_loops(P, s)
    bw = design_feedback(P, s).bandwidth
    for loop, b in zip(loops, bw):
        w = b * np.geomspace(1.0, 3.0, 40)
        _, pm = crossover_margin(w, model_loop_gain(loop, b, w))
        assert pm == pytest.approx(phase_margin(loop, b), abs=0.2)


def test_simulated_loop_keeps_the_margin_and_loses_it_beyond_the_limit():
    """Phase margin identified by sine injection on the simulated, Hall-quantised, filtered loop (encoders):
    within 5 deg of the linear model at the tuned bandwidth and at 1.5 times it, and falling with the
    bandwidth as the model predicts (45 -> 35 deg there)."""
    s = LoopSettings(command_period=T)
    found = simulated_margins(P, s, factors=(1.0, 1.5), points=8)
    for axis in ("x", "y", "omega"):
        tuned, wide = found[f"x1.simulated.phase_margin_{axis}"], found[f"x1p5.simulated.phase_margin_{axis}"]
        for key in ("x1", "x1p5"):
            sim, mod = found[f"{key}.simulated.phase_margin_{axis}"], found[f"{key}.model.phase_margin_{axis}"]
            assert abs(sim - mod) < 5.0, (key, axis, sim, mod)
            wc_sim, wc_mod = found[f"{key}.simulated.crossover_{axis}"], found[f"{key}.model.crossover_{axis}"]
            assert wc_sim == pytest.approx(wc_mod, rel=0.1)
        model_drop = found[f"x1.model.phase_margin_{axis}"] - found[f"x1p5.model.phase_margin_{axis}"]
        assert tuned - wide == pytest.approx(model_drop, abs=3.0)
        assert wide < tuned - 5.0


def test_swept_sequence_claims_equal_the_run_of_that_seed():
    """A sequence checked inside the batched sweep (SequenceCommands, 5 x S runs) gives the same claims as a
    run whose own seed is that sequence (Setpoint, 5 runs): the sweep's batching changes no number."""
    from wheelsim.scenario import load_scenario, resolve_config_path, run_scenario

    short = ["sensing.fusions=[encoders]", "margin.bandwidth_factors=[]", "profiles.duration=2.2",
             "sim.duration=2.2", "profiles.random_sequences=[4, 5]"]
    scenario = load_scenario(resolve_config_path("seed004_velocity_control"), short)
    swept = run_scenario(scenario, seed=5).metrics
    own = run_scenario(scenario, seed=4).metrics
    for name in ("rotation_rmse_reduction", "translation_rmse_reduction", "worst_corner_ratio", "max_corner_ratio"):
        assert float(swept[f"encoders.sequence.4.{name}"][0]) == pytest.approx(
            float(own[f"encoders.run_sequence.{name}"][0]), rel=1e-12, abs=1e-15)
    # and the claims are the worst over both sequences
    both = [float(swept["encoders.run_sequence.rotation_rmse_reduction"][0]),
            float(swept["encoders.sequence.4.rotation_rmse_reduction"][0])]
    assert float(swept["claims.encoders.rotation_rmse_reduction"][0]) == min(both)
