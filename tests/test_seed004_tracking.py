"""Seed 004 sec. 2: the vision simulator and the Kalman tracker of late, lossy detections."""

from __future__ import annotations

import numpy as np
import pytest
from filterpy.common import Q_continuous_white_noise, Q_discrete_white_noise
from filterpy.kalman import KalmanFilter

from wheelsim.estimation.vision_tracker import TrackerSettings, VisionPacket, VisionTracker, VisionTrackerBlock
from wheelsim.experiments.seed004_tracking import late_fraction, replay
from wheelsim.models.ssl4 import SSL4Plant
from wheelsim.planning.setpoints import Setpoint
from wheelsim.sensors.vision import Camera, VisionSimulator
from wheelsim.sim import Simulator

S = TrackerSettings()


def _truth(t):
    """A curving, accelerating path: x, y, phi."""
    return np.array([0.5 * t + 0.4 * t * t, np.sin(1.3 * t), 0.8 * t])


def _packets(n=120, seed=1, noise=(0.004, 0.01)):
    rng = np.random.default_rng(seed)
    times = np.cumsum(rng.uniform(0.005, 0.02, size=n))
    out = []
    for i, t in enumerate(times):
        x, y, phi = _truth(t) + rng.normal(size=3) * [noise[0], noise[0], noise[1]]
        out.append(VisionPacket(float(t), float(x), float(y), float(np.angle(np.exp(1j * phi))), camera=i % 2))
    return out


def _filterpy_reference(packets, settings: TrackerSettings):
    kf = KalmanFilter(dim_x=6, dim_z=3)
    kf.H = np.hstack([np.eye(3), np.zeros((3, 3))])
    def r_of(p):  # the packet's own noise where it carries one, else the settings'
        ps = settings.position_std if p.position_std is None else p.position_std
        an = settings.angle_std if p.angle_std is None else p.angle_std
        return np.diag([ps**2, ps**2, an**2])

    p0 = packets[0]
    r0 = r_of(p0)
    kf.x = np.array([[p0.x], [p0.y], [p0.phi], [0.0], [0.0], [0.0]])
    kf.P = np.diag([r0[0, 0], r0[1, 1], r0[2, 2],
                    settings.initial_velocity_std**2, settings.initial_velocity_std**2,
                    settings.initial_angular_velocity_std**2])
    t_prev = p0.t_capture
    for p in packets[1:]:
        dt = p.t_capture - t_prev
        F = np.eye(6)
        F[0:3, 3:6] = dt * np.eye(3)
        Q = np.zeros((6, 6))
        for j, q in enumerate([settings.accel_std**2, settings.accel_std**2, settings.angular_accel_std**2]):
            if settings.process_noise == "discrete":  # ER-Force's G G^T, G = (dt^2/2, dt) sigma
                block = Q_discrete_white_noise(dim=2, dt=dt, var=q)
            else:
                block = Q_continuous_white_noise(dim=2, dt=dt, spectral_density=q)
            Q[np.ix_([j, 3 + j], [j, 3 + j])] = block
        kf.predict(F=F, Q=Q)
        z = np.array([[p.x], [p.y], [p.phi]])
        # wrap the angle measurement next to the prediction (the innovation in (-pi, pi])
        z[2, 0] = kf.x[2, 0] + np.angle(np.exp(1j * (z[2, 0] - kf.x[2, 0])))
        kf.update(z, R=r_of(p))
        t_prev = p.t_capture
    return kf.x.ravel(), kf.P


@pytest.mark.parametrize("process_noise", ["discrete", "continuous"])
def test_in_order_fusion_equals_filterpy(process_noise):
    packets = _packets()
    settings = TrackerSettings(process_noise=process_noise)
    tr = VisionTracker(settings)
    for p in packets:
        assert tr.feed(p) == "in_order"
    mean, cov = tr.estimate(packets[-1].t_capture)
    x_ref, p_ref = _filterpy_reference(packets, settings)
    np.testing.assert_allclose(mean, x_ref, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(cov, p_ref, rtol=1e-8, atol=1e-14)


def test_in_order_fusion_with_per_camera_and_per_packet_noise_equals_filterpy():
    """R per packet: camera 1's packets carry 6 mm / 0.015 rad, every fifth packet 20 mm / 0.05 rad, the rest the default."""
    packets = []
    for i, p in enumerate(_packets(90, seed=6)):
        ps, an = (0.006, 0.015) if p.camera == 1 else (None, None)
        if i % 5 == 3:
            ps, an = 0.02, 0.05
        packets.append(VisionPacket(p.t_capture, p.x, p.y, p.phi, p.camera, ps, an))
    tr = VisionTracker(S)
    for p in packets:
        tr.feed(p)
    mean, cov = tr.estimate(packets[-1].t_capture)
    x_ref, p_ref = _filterpy_reference(packets, S)
    np.testing.assert_allclose(mean, x_ref, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(cov, p_ref, rtol=1e-8, atol=1e-14)
    # and it matters: the settings' R everywhere gives another covariance
    _, p_default = _filterpy_reference([VisionPacket(p.t_capture, p.x, p.y, p.phi, p.camera) for p in packets], S)
    assert not np.allclose(cov, p_default, rtol=1e-3)


def test_estimate_does_not_change_the_filter():
    tr = VisionTracker(S)
    for p in _packets(30):
        tr.feed(p)
    before = tr.state.copy()
    m1, _ = tr.estimate(5.0)
    m2, _ = tr.estimate(0.1)
    np.testing.assert_array_equal(tr.state, before)
    assert not np.allclose(m1, m2)
    again, _ = tr.estimate(5.0)
    np.testing.assert_array_equal(m1, again)


def test_late_packets_refiltered_equal_in_order_fusion():
    """Out-of-order arrival within the history: re-filtering gives what in-order fusion gives, to rounding."""
    packets = _packets(80, seed=3)
    order = np.arange(len(packets))
    for i in range(2, len(order) - 3, 4):  # swap neighbours: every fourth packet arrives late
        order[i], order[i + 1] = order[i + 1], order[i]
    shuffled = [packets[i] for i in order]
    tr, ref = VisionTracker(S), VisionTracker(S)
    codes = [tr.feed(p) for p in shuffled]
    for p in packets:
        ref.feed(p)
    assert codes.count("refiltered") >= 15
    t_end = max(p.t_capture for p in packets)
    np.testing.assert_allclose(tr.estimate(t_end)[0], ref.estimate(t_end)[0], rtol=1e-9, atol=1e-12)
    # dropping them instead: the same packets are the late ones, and the result is not the in-order one
    # (what that costs against the truth is measured in the closed loop: seed004_tracking's replay.*)
    drop = VisionTracker(TrackerSettings(late="drop"))
    assert [drop.feed(p) for p in shuffled].count("dropped") == codes.count("refiltered")
    assert drop.dropped > 0 and tr.late_refiltered == codes.count("refiltered")
    assert not np.allclose(drop.estimate(t_end)[1], ref.estimate(t_end)[1], rtol=1e-3)


def test_late_packet_older_than_the_history_is_dropped():
    tr = VisionTracker(TrackerSettings(history=4))
    packets = _packets(10)
    for p in packets[1:]:
        tr.feed(p)
    assert tr.feed(packets[0]) == "dropped"


def test_out_of_order_data_tracks_the_truth():
    packets = _packets(200, seed=8)
    rng = np.random.default_rng(9)
    arrival = np.array([p.t_capture for p in packets]) + rng.uniform(0.0, 0.04, size=len(packets))
    tr = VisionTracker(S)
    for i in np.argsort(arrival, kind="stable"):
        tr.feed(packets[i])
    t = packets[-1].t_capture
    mean, cov = tr.estimate(t)
    err = mean[:3] - _truth(t)
    assert np.hypot(err[0], err[1]) < 0.01 and abs(np.angle(np.exp(1j * err[2]))) < 0.03
    assert tr.late_refiltered > 20


def test_angle_innovation_wraps_across_pi():
    tr = VisionTracker(S)
    for k in range(60):
        t = 0.01 * k
        phi = np.pi - 0.3 + 1.0 * t  # crosses +pi at t = 0.3; reported wrapped to (-pi, pi]
        tr.feed(VisionPacket(t, 0.0, 0.0, float(np.angle(np.exp(1j * phi)))))
    mean, _ = tr.estimate(0.59)
    assert mean[2] == pytest.approx(np.pi - 0.3 + 0.59, abs=0.02)  # continuous, not 2 pi off
    assert mean[5] == pytest.approx(1.0, abs=0.2)


def test_track_dropped_after_timeout_and_restarted():
    tr = VisionTracker(S)
    tr.feed(VisionPacket(0.0, 1.0, 2.0, 0.0))
    tr.expire(0.99)
    assert tr.estimate(0.99) is not None
    tr.expire(1.01)
    assert tr.estimate(1.01) is None
    tr.feed(VisionPacket(1.2, 3.0, 4.0, 0.5))
    np.testing.assert_allclose(tr.estimate(1.2)[0][:3], [3.0, 4.0, 0.5])


def _vision_loop(cams, occlusions, duration=1.5):
    plant = SSL4Plant(initial_velocity=(0.8, -0.3, 1.5))
    volts = Setpoint([[0.0, 0.0, 0.0, 0.0]], 0.001, [0.0], output="voltage")
    vision = VisionSimulator(cams, 0.001, occlusions, capacity=16)
    tracker = VisionTrackerBlock(S, 0.008, capacity=16)
    return Simulator(plant, [volts, vision, tracker], dt=0.001, duration=duration, record_period=0.008)


@pytest.mark.slow
def test_vision_simulator_and_tracker_block_in_a_loop():
    cams = [Camera(0.017, 0.0, 0.03, 0.01, 0.004, 0.01, 0.1), Camera(0.016, 0.005, 0.015, 0.02, 0.006, 0.015, 0.1)]
    occlusions = [(0.6, 0.8)]
    res = _vision_loop(cams, occlusions).run(1, seed=3)
    out = res["vision_packets"][0].reshape(res.time.size, 16, 9)
    seen = {int(p[0]): p for row in out for p in row if p[0] > 0}
    pk = np.array([seen[k] for k in sorted(seen)])
    # every capture on its camera's grid, none inside the occlusion, latency within [base, base + jitter]
    for c, cam in enumerate(cams):
        mine = pk[pk[:, 1] == c]
        ticks = np.round(mine[:, 2] / 0.001).astype(int)
        assert np.all((ticks - round(cam.phase / 0.001)) % round(cam.period / 0.001) == 0)
        lat = mine[:, 3] - mine[:, 2]
        assert lat.min() >= cam.latency - 1e-12 and lat.max() <= cam.latency + cam.jitter + 1e-12
        assert np.all(mine[:, 7] == cam.position_std)
        expected = 1.5 / cam.period * (1 - 0.2 / 1.5)
        assert 0.75 * expected < len(mine) < 1.0 * expected + 2  # about 10 % lost
    assert not np.any((pk[:, 2] >= 0.6) & (pk[:, 2] < 0.8))
    assert late_fraction(res.time, res["vision_packets"][0], 16) > 0.05
    # the block and the stand-alone tracker replayed on the same packets agree
    est, counts = replay(res.time, res["vision_packets"][0], 16, S)
    valid = res["track_valid"][0, :, 0] > 0.5
    np.testing.assert_allclose(res["pose_estimate"][0][valid], est[valid], rtol=1e-10, atol=1e-12)
    assert counts["refiltered"] > 0
    # an estimate on every tick once the first detection has arrived, through the occlusion too
    first = np.argmax(valid)
    assert valid[first:].all()
    # the robot, braked by its shorted motors, comes to rest: the estimate stays near it. Not closer than
    # a few cm: with ER-Force's sigma_a = 4 m/s^2 the velocity estimate's noise is ~0.3 m/s, and the
    # prediction over the 15-40 ms since the last capture carries it (docs/seed004_tracking.md)
    err = np.linalg.norm(res["pose_estimate"][0, -20:, 0:2] - res["state"][0, -20:, 0:2], axis=1)
    assert err.max() < 0.05


def test_delayed_truth_is_the_truth_late_and_predicted_at_constant_velocity():
    """The diagnostic stand-in for vision + tracker: at constant velocity its prediction is exact once the latency has passed."""
    from wheelsim.sensors.vision import DelayedTruth

    plant = SSL4Plant(initial_velocity=(0.8, -0.3, 0.0))
    volts = Setpoint([[0.0, 0.0, 0.0, 0.0]], 0.001, [0.0], output="voltage")
    truth = DelayedTruth(0.001, 0.03)
    late = DelayedTruth(0.001, 0.03, horizon=0.0, pose="late_pose", velocity="late_vel", name="late", capture="late_cap")
    res = Simulator(plant, [volts, truth, late], dt=0.001, duration=0.2, record_period=0.001,
                    record=["pose_estimate", "late_pose", "track_capture"]).run(1, seed=0)
    k = 100  # t = 0.1 s
    x = res["state"][0]
    np.testing.assert_allclose(res["late_pose"][0, k], x[k - 30, 0:3], rtol=0, atol=1e-15)
    np.testing.assert_allclose(res["pose_estimate"][0, k], x[k - 30, 0:3] + 0.03 * x[k - 30, 3:6], rtol=0, atol=1e-15)
    np.testing.assert_allclose(res["track_capture"][0, k], [*x[k - 30, 0:3], res.time[k - 30]], rtol=0, atol=1e-12)


def test_composed_yaml_of_the_tracking_loop_validates():
    """examples/seed004_compose_tracking.yaml: every seed 004 block registered for closed_loop, wired correctly."""
    from pathlib import Path

    from wheelsim.scenario.runner import load_scenario

    config = Path(__file__).resolve().parents[1] / "examples" / "seed004_compose_tracking.yaml"
    scenario = load_scenario(config)
    types = [b.type for b in scenario.config.blocks]
    assert {"ssl_vision", "vision_tracker", "waypoint_trajectory", "exact_linearisation", "ssl4_feedforward",
            "ssl4_state_controller", "ssl4_acceleration_to_torque", "ssl4_torque_control"} <= set(types)


@pytest.mark.slow
def test_tracking_loop_fused_equals_python_path_bitwise():
    """The whole seed 004 loop (vision, tracker, planner, exact linearisation, velocity loop, noise) on both paths."""
    from pathlib import Path

    from wheelsim.experiments.seed004_tracking import Loop
    from wheelsim.scenario.runner import load_scenario

    cfg = load_scenario(Path(__file__).resolve().parents[1] / "configs" / "seed004_tracking.yaml").config
    out = {}
    for path in ("fused", "python"):
        plant, blocks, _ = Loop().build_tracking(cfg, "refilter")
        sim = Simulator(plant, blocks, dt=0.001, duration=0.4, record_period=0.008, path=path,
                        record=["pose_estimate", "voltage", "velocity_estimate"])
        out[path] = sim.run(2, seed=5, run_indices=[3, 7])
    for name in ("state", "pose_estimate", "voltage", "velocity_estimate"):
        np.testing.assert_array_equal(out["fused"][name], out["python"][name])
    assert np.abs(out["fused"]["state"][:, -1, 3:5]).max() > 0.3  # it moved
