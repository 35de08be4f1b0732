"""Exact linearisation in the global frame and a linear position controller (seed 004 sec. 3.2, eqs. 14-18).

The robot with its on-board velocity loop is, in its own frame, approximately linear (eq. 14),

    v_R' = A v_R + B u,      here A = -I / tau, B = I / tau,

u the velocity command sent by radio and tau the velocity loop's time constant (the feed-forward's
1 / K_ff: the robot follows v_d, which follows u at that rate). With v_R = T(phi) v_G (eqs. 15-16)
the global-frame model (eq. 17) is nonlinear; the input (eq. 18)

    u = B^-1 T(phi) [u_bar - T^-1(phi) (A T(phi) - T'(phi)) v_G],   T' = phi' dT/dphi,

turns it into v_G' = u_bar: three decoupled double integrators (Fig. 10), u_bar the global
accelerations. The position controller on them, per global axis j,

    u_bar_j = a_ref,j + k_p,j (p_ref,j - p_j) + k_d,j (v_ref,j - v_G,j)

(the heading error wrapped to (-pi, pi]), with k_p = omega^2, k_d = 2 zeta omega from pole
placement on the double integrator (python-control ``acker``).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..sim.kernel_block import KernelBlockMixin
from ..sim.protocols import KernelSetup, SignalSpec
from ..sim.views import vector_view

__all__ = ["position_gains", "exact_linearisation_input", "linearising_command_run", "ExactLinearisationController",
           "exact_linearisation_kernel"]


def position_gains(bandwidth: float, damping: float = 1.0) -> tuple[float, float]:
    """(k_p, k_d) placing the double integrator's poles at omega (-zeta +- j sqrt(1 - zeta^2)) (python-control)."""
    if not bandwidth > 0 or not damping > 0:
        raise ValueError("bandwidth and damping must be > 0")
    a = np.array([[0.0, 1.0], [0.0, 0.0]])
    b = np.array([[0.0], [1.0]])
    w, z = bandwidth, damping
    poles = np.roots([1.0, 2 * z * w, w * w])
    import control  # python-control loads matplotlib: imported where it is used, not on `wheelsim validate`

    k = np.asarray(control.acker(a, b, poles)).ravel()
    return float(np.real(k[0])), float(np.real(k[1]))


def exact_linearisation_input(phi: float, v_global, u_bar, tau: float) -> np.ndarray:
    """Eq. (18) with A = -I / tau, B = I / tau, written with the matrices (the numpy reference)."""
    c, s = np.cos(phi), np.sin(phi)
    T = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
    w = float(np.asarray(v_global)[2])
    Tdot = w * np.array([[-s, c, 0.0], [-c, -s, 0.0], [0.0, 0.0, 0.0]])
    A = -np.eye(3) / tau
    B = np.eye(3) / tau
    inner = np.asarray(u_bar) - np.linalg.solve(T, (A @ T - Tdot) @ np.asarray(v_global))
    return np.linalg.solve(B, T @ inner)


@njit(cache=True, inline="always")
def linearising_command_run(phi, vx, vy, w, ux, uy, uw, tau, out):
    """Eq. (18) for A = -I/tau, B = I/tau, simplified: u = tau T u_bar + T v_G + tau T' v_G, into out (3,)."""
    c = np.cos(phi)
    s = np.sin(phi)
    out[0] = tau * (c * ux + s * uy) + (c * vx + s * vy) + tau * w * (-s * vx + c * vy)
    out[1] = tau * (-s * ux + c * uy) + (-s * vx + c * vy) + tau * w * (-c * vx - s * vy)
    out[2] = tau * uw + w


#: controller ticks of model positions kept for the command-aided pose (1.28 s at 8 ms: past the tracker's 1 s timeout)
MODEL_HISTORY = 160
_RING = 12  # state: scratch (3), v_m (3), started, P_m (3), ring head, ring count, then the ring (t, P_m (3)) x N


@njit(cache=True, inline="always")
def _model_position_at(state, n, tq, out):
    """P_m at time tq, linear between the kept ticks, into out (3,); False if tq is older than the ring."""
    head = int(state[10])
    count = int(state[11])
    newer = -1
    for i in range(count):  # newest first
        k = (head - i) % n
        b = _RING + 4 * k
        if state[b] <= tq:
            if newer < 0:
                for j in range(3):
                    out[j] = state[b + 1 + j]
            else:
                nb = _RING + 4 * newer
                w = (tq - state[b]) / (state[nb] - state[b])
                for j in range(3):
                    out[j] = state[b + 1 + j] + w * (state[nb + 1 + j] - state[b + 1 + j])
            return True
        newer = k
    return False


@njit(cache=True, inline="always")
def exact_linearisation_kernel(tick, t, state, params, noise, table, reference, pose, velocity, capture, command):
    """Kernel of :class:`ExactLinearisationController`.

    params = [tau, k_p (3), k_d (3), u_max (3), offset, model in eq. 18 (1/0), model in the damping
    term (1/0), 1 - exp(-period / tau), period, ring size N, use ``capture`` (1/0)]; state: see ``_RING``.
    ``reference`` = [p_ref (3), v_ref (3), a_ref (3)], ``pose`` = [x, y, phi], ``velocity`` the global
    velocity [x', y', phi'] from index ``offset`` on (3 when it is the plant state, else 0); writes
    the robot-frame velocity command, clipped per axis to u_max. With the model flags, v_m (eq. 14's
    velocity state run on the commands sent, see the class) replaces the measured velocity in eq. 18
    and/or in the k_d term. ``capture`` (optional, [x, y, phi, t_c]: the tracker's pose at its last
    fused capture): the pose fed back is then capture + P_m(t) - P_m(t_c), P_m the integral of v_m
    (the ``pose`` input when t_c is older than the kept ticks).
    """
    tau = params[0]
    o = int(params[10])
    n = int(params[15])
    if state[6] < 0.5:  # first tick: the model starts at the measured velocity
        for j in range(3):
            state[3 + j] = velocity[o + j]
        state[6] = 1.0
    # this tick's model position into the ring
    head = (int(state[10]) + 1) % n
    b = _RING + 4 * head
    state[b] = t
    for j in range(3):
        state[b + 1 + j] = state[7 + j]
    state[10] = head
    state[11] = min(state[11] + 1.0, float(n))
    px = pose[0]
    py = pose[1]
    pphi = pose[2]
    if capture.shape[0] >= 4 and params[16] > 0.5:
        if _model_position_at(state, n, capture[3], vector_view(state, 0, 3)):
            px = capture[0] + state[7] - state[0]
            py = capture[1] + state[8] - state[1]
            pphi = capture[2] + state[9] - state[2]
    lin_model = params[11] > 0.5
    damp_model = params[12] > 0.5
    for j in range(3):
        e = reference[j] - (px if j == 0 else (py if j == 1 else pphi))
        if j == 2:
            e = np.pi - (np.pi - e) % (2.0 * np.pi)
        vd = state[3 + j] if damp_model else velocity[o + j]
        state[j] = reference[6 + j] + params[1 + j] * e + params[4 + j] * (reference[3 + j] - vd)
    if lin_model:
        linearising_command_run(pphi, state[3], state[4], state[5], state[0], state[1], state[2], tau, command)
    else:
        linearising_command_run(pphi, velocity[o], velocity[o + 1], velocity[o + 2], state[0], state[1], state[2],
                                tau, command)
    for j in range(3):
        lim = params[7 + j]
        command[j] = min(max(command[j], -lim), lim)
    # eq. (14) over one period with the command held (exact for A = -I/tau), in the global frame at phi;
    # P_m advances by the exact integral of v_m over the period
    c = np.cos(pphi)
    s = np.sin(pphi)
    g = params[13]
    h = params[14]
    ug0 = c * command[0] - s * command[1]
    ug1 = s * command[0] + c * command[1]
    ug2 = command[2]
    state[7] += h * ug0 + tau * g * (state[3] - ug0)
    state[8] += h * ug1 + tau * g * (state[4] - ug1)
    state[9] += h * ug2 + tau * g * (state[5] - ug2)
    state[3] += g * (ug0 - state[3])
    state[4] += g * (ug1 - state[4])
    state[5] += g * (ug2 - state[5])


class ExactLinearisationController(KernelBlockMixin):
    """Position controller on the exactly linearised robot (module docstring); writes the velocity command.

    Parameters
    ----------
    period
        [s].
    tau
        Velocity loop time constant of eq. (14)'s model [s].
    kp, kd
        (3,) gains [1/s^2], [1/s] (e.g. :func:`position_gains`).
    command_limit
        (3,) clip of the robot-frame command [m/s, m/s, rad/s].
    reference, pose, velocity, output
        Bus signals; ``pose`` and ``velocity`` may be the plant state (``"state"``: x, y, phi then the rates).
    linearise, damp
        Which velocity enters eq. (18)'s compensation (``linearise``) and the k_d term (``damp``):
        ``"measured"`` (the ``velocity`` input, default: the paper's eq. 18 on the state as measured)
        or ``"model"``: v_m, eq. (14)'s velocity state computed from the commands this controller
        sent (v_m <- v_m + (1 - exp(-T/tau)) (T^-1(phi) u - v_m) per period T, starting at the
        measured velocity). Not in the paper (it does not say where v_G comes from): with vision,
        the measured velocity is tens of ms old and eq. (18) weights it by 1 (against tau k_d for
        the k_d term), so its lag and noise go straight into the command; v_m is the velocity the
        robot's own feed-forward model (eq. 3, the on-board v_d) is at now. Measured in
        docs/seed004_tracking.md.
    capture
        Optional bus signal [x, y, phi, t_c], the tracker's pose at its last fused capture
        (:class:`~wheelsim.estimation.vision_tracker.VisionTrackerBlock`'s ``capture``): the pose fed
        back is then that pose moved on by the integral of v_m since t_c (command-aided prediction to
        now, not in the 2012 paper; ER-Force's later tracker predicts with its radio commands),
        instead of the ``pose`` input (the tracker's constant-velocity prediction).
    use_capture
        Whether ``capture``, when wired, replaces ``pose`` (a parameter, not a wiring: a loop that
        wires it but feeds back ``pose`` shares its compiled code with one that uses it).
    """

    kernel = staticmethod(exact_linearisation_kernel)

    def __init__(self, period: float, tau: float, kp, kd, command_limit=(3.0, 3.0, 10.0), reference: str = "trajectory",
                 pose: str = "pose_estimate", velocity: str = "velocity_global_estimate",
                 output: str = "velocity_command", name: str = "position_controller", linearise: str = "measured",
                 damp: str = "measured", capture: str | None = None, use_capture: bool = True) -> None:
        if not tau > 0:
            raise ValueError("tau must be > 0")
        if linearise not in ("measured", "model") or damp not in ("measured", "model"):
            raise ValueError("linearise and damp must be 'measured' or 'model'")
        self.linearise, self.damp, self.use_capture = linearise, damp, bool(use_capture)
        self.name, self.period, self.latency, self.tau = name, float(period), 0.0, float(tau)
        self.kp = np.broadcast_to(np.asarray(kp, float), (3,)).copy()
        self.kd = np.broadcast_to(np.asarray(kd, float), (3,)).copy()
        self.limit = np.broadcast_to(np.asarray(command_limit, float), (3,)).copy()
        self.inputs = tuple(dict.fromkeys(n for n in (reference, pose, velocity, capture) if n is not None))
        self._kernel_inputs = (reference, pose, velocity, capture)
        self.input_shapes = {reference: (9,)} if capture is None else {reference: (9,), capture: (4,)}
        self.output = output
        self.outputs = {output: SignalSpec((3,), "m/s, m/s, rad/s", ("v_x", "v_y", "omega"))}

    @property
    def kernel_inputs(self):
        return self._kernel_inputs

    def kernel_setup(self, batch: int) -> KernelSetup:
        offset = 3.0 if self._kernel_inputs[2] == "state" else 0.0
        flags = [1.0 if self.linearise == "model" else 0.0, 1.0 if self.damp == "model" else 0.0,
                 -np.expm1(-self.period / self.tau), self.period, float(MODEL_HISTORY), 1.0 if self.use_capture else 0.0]
        row = np.concatenate([[self.tau], self.kp, self.kd, self.limit, [offset], flags])
        size = _RING + 4 * MODEL_HISTORY
        return KernelSetup(np.zeros((batch, size)), np.tile(row, (batch, 1)), {self.output: np.zeros((batch, 3))})
