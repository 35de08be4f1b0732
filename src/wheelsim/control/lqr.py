"""Per-channel LQR on the double-integrator error dynamics (seed 000 eqs. 23-24).

Once the lumped disturbance is compensated, each channel's tracking error obeys e'' = v
(seed 000 eq. 23), a double integrator

    x = [e, e'],   x' = A x + B v,   A = [[0, 1], [0, 0]],   B = [[0], [1]],

and the "LQR" gains of the seed's eq. 24, v = -K_p e - K_d e', minimise

    J = integral( q_p e^2 + q_d e'^2 + r v^2 ) dt,   Q = diag(q_p, q_d),  R = r,

computed with python-control's :func:`control.lqr` (DESIGN.md principle 5).

Closed form. With P = [[p1, p2], [p2, p3]] the Riccati equation A^T P + P A - P B R^-1 B^T P + Q = 0
reads, entry by entry,

    (1,1):  q_p - p2^2 / r = 0               ->  p2 = sqrt(q_p r)
    (1,2):  p1 - p2 p3 / r = 0               ->  p1 = p2 p3 / r
    (2,2):  2 p2 + q_d - p3^2 / r = 0        ->  p3 = sqrt(r (q_d + 2 p2))

(positive roots: P must be positive definite), and K = R^-1 B^T P = [p2, p3] / r, so

    K_p = sqrt(q_p / r),     K_d = sqrt(q_d / r + 2 sqrt(q_p / r)).

The closed loop e'' + K_d e' + K_p e = 0 has natural frequency omega_n = sqrt(K_p) = (q_p/r)^(1/4)
and damping ratio zeta = K_d / (2 omega_n) = sqrt(1/2 + q_d / (4 r omega_n^2)) >= 1/sqrt(2): an LQR
double integrator is never less damped than 45 degrees. It is stable for every q_p > 0, q_d >= 0,
r > 0 (q_p > 0 is needed for the pair (A, Q^1/2) to be detectable).

The gains are those of the continuous problem; with the controller sampled at T they are used
as they are, which is accurate when omega_n T << 1 (DESIGN: dt = 1 ms).
"""

from __future__ import annotations

import numpy as np

__all__ = ["double_integrator", "lqr_gains", "double_integrator_gains", "closed_loop_poles"]


def double_integrator() -> tuple[np.ndarray, np.ndarray]:
    """(A, B) of one channel's error dynamics e'' = v (seed 000 eq. 23)."""
    return np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [1.0]])


def _weights(position_weight, velocity_weight, input_weight):
    qp, qd, r = np.broadcast_arrays(
        np.asarray(position_weight, dtype=float),
        np.asarray(velocity_weight, dtype=float),
        np.asarray(input_weight, dtype=float),
    )
    if not (np.all(np.isfinite(qp)) and np.all(np.isfinite(qd)) and np.all(np.isfinite(r))):
        raise ValueError("LQR weights must be finite")
    if not np.all(qp > 0):
        raise ValueError("LQR position weight q_p must be positive (else the error is not detectable)")
    if not np.all(qd >= 0):
        raise ValueError("LQR velocity weight q_d must be non-negative")
    if not np.all(r > 0):
        raise ValueError("LQR input weight r must be positive")
    return qp, qd, r


def _shaped(kp: np.ndarray, kd: np.ndarray):
    if kp.ndim == 0:
        return float(kp), float(kd)
    return kp, kd


def lqr_gains(position_weight, velocity_weight=0.0, input_weight=1.0):
    """(K_p, K_d) of the double-integrator LQR via :func:`control.lqr`, element by element.

    The weights q_p, q_d, r broadcast against each other (e.g. per channel (C,) or per run and
    channel (B, C)); the gains have the broadcast shape (floats for scalar weights). One
    python-control call per element: meant for setup time. For many candidates (a tuner's
    population) :func:`double_integrator_gains` gives the same numbers in closed form.
    """
    import control  # on demand: python-control takes ~1 s to import and only this set-up path needs it

    qp, qd, r = _weights(position_weight, velocity_weight, input_weight)
    A, B = double_integrator()
    kp = np.empty(qp.shape)
    kd = np.empty(qp.shape)
    for idx in np.ndindex(qp.shape):
        K, _, _ = control.lqr(A, B, np.diag([qp[idx], qd[idx]]), np.array([[r[idx]]]))
        kp[idx], kd[idx] = K[0, 0], K[0, 1]
    return _shaped(kp, kd)


def double_integrator_gains(position_weight, velocity_weight=0.0, input_weight=1.0):
    """Closed-form LQR gains K_p = sqrt(q_p/r), K_d = sqrt(q_d/r + 2 sqrt(q_p/r)) (module docstring)."""
    qp, qd, r = _weights(position_weight, velocity_weight, input_weight)
    kp = np.sqrt(qp / r)
    kd = np.sqrt(qd / r + 2.0 * kp)
    return _shaped(kp, kd)


def closed_loop_poles(kp, kd) -> np.ndarray:
    """Roots of s^2 + K_d s + K_p (seed 000 eq. 26 without disturbance), shape ``kp.shape + (2,)``."""
    kp, kd = np.broadcast_arrays(np.asarray(kp, dtype=float), np.asarray(kd, dtype=float))
    disc = np.sqrt((kd * kd - 4.0 * kp).astype(complex))
    return np.stack([(-kd + disc) / 2.0, (-kd - disc) / 2.0], axis=-1)
