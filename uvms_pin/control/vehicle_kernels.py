"""The compiled arithmetic of station keeping (docs/model.md §10) and its parameter packing.

:func:`station_law` is one control step of
:class:`~uvms_pin.control.vehicle.StationKeeping` after the Pinocchio calls
(the nominal's gravity, the optional feed-forward): the pose error on
SO(3) x R^3, the PID wrench with the restoring compensation, the allocation
with its direction kept, and the clamped integral. The readable numpy
transcription it is tested against is in the tests (tests/_control_reference.py).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..physics.thrusters import poly_command
from ..plant.kernels import quat_rows

__all__ = ["log3", "log3_rows", "pose_error_into", "station_law", "pack_station"]


@njit(cache=True)
def log3_rows(r):
    """The rotation vector ``theta * axis`` (3 floats, rad, ``theta`` in [0, pi]) of a rotation matrix given
    row-major as 9 floats (:func:`~uvms_pin.plant.kernels.quat_rows`).

    ``theta = atan2(|vee(R - R^T)| / 2, (tr R - 1) / 2)``; near 0 the series ``(1 + theta^2 / 6) vee / 2``,
    near pi the axis from the symmetric part (the tests compare with ``pinocchio.log3`` to 1e-12).
    """
    a0 = 0.5 * (r[7] - r[5])
    a1 = 0.5 * (r[2] - r[6])
    a2 = 0.5 * (r[3] - r[1])
    s = math.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
    c = 0.5 * (r[0] + r[4] + r[8] - 1.0)
    theta = math.atan2(s, c)
    if s < 1e-5 and c > 0.0:                       # small angle: theta / sin(theta) = 1 + theta^2 / 6 + ...
        f = 1.0 + theta * theta / 6.0
        return f * a0, f * a1, f * a2
    if c > -0.99:                                   # away from pi: theta / sin(theta) * vee
        f = theta / s
        return f * a0, f * a1, f * a2
    # near pi: R + I = 2 (1 - cos) n n^T + ...: the axis from the largest diagonal of (R + R^T)/2 - cos I
    b = np.empty(3)
    for i in range(3):
        b[i] = max((r[4 * i] - c) / (1.0 - c), 0.0)
    i = 0
    if b[1] > b[i]:
        i = 1
    if b[2] > b[i]:
        i = 2
    n = np.empty(3)
    n[i] = math.sqrt(b[i])
    for j in range(3):
        if j != i:
            n[j] = 0.5 * (r[3 * i + j] + r[3 * j + i]) / ((1.0 - c) * n[i])
    nn = math.sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2])
    sign = 1.0 if n[0] * a0 + n[1] * a1 + n[2] * a2 >= 0.0 else -1.0
    return sign * theta * n[0] / nn, sign * theta * n[1] / nn, sign * theta * n[2] / nn


@njit(cache=True)
def log3(R):
    """The rotation vector (3,) of a rotation matrix ``R`` (3, 3) (rad): :func:`log3_rows`, as an array."""
    w = log3_rows((R[0, 0], R[0, 1], R[0, 2], R[1, 0], R[1, 1], R[1, 2], R[2, 0], R[2, 1], R[2, 2]))
    out = np.empty(3)
    out[0], out[1], out[2] = w[0], w[1], w[2]
    return out


@njit(cache=True)
def pose_error_into(q_b, q_bd, e):
    """``e = [R^T (p_d - p); log3(R^T R_d)]`` (6,) of free-flyer configurations ``(p, x y z w)`` (7,)."""
    R = quat_rows(q_b[3], q_b[4], q_b[5], q_b[6])
    Rd = quat_rows(q_bd[3], q_bd[4], q_bd[5], q_bd[6])
    for i in range(3):
        e[i] = (R[i] * (q_bd[0] - q_b[0]) + R[3 + i] * (q_bd[1] - q_b[1]) + R[6 + i] * (q_bd[2] - q_b[2]))
    Rr = (R[0] * Rd[0] + R[3] * Rd[3] + R[6] * Rd[6], R[0] * Rd[1] + R[3] * Rd[4] + R[6] * Rd[7],
          R[0] * Rd[2] + R[3] * Rd[5] + R[6] * Rd[8],
          R[1] * Rd[0] + R[4] * Rd[3] + R[7] * Rd[6], R[1] * Rd[1] + R[4] * Rd[4] + R[7] * Rd[7],
          R[1] * Rd[2] + R[4] * Rd[5] + R[7] * Rd[8],
          R[2] * Rd[0] + R[5] * Rd[3] + R[8] * Rd[6], R[2] * Rd[1] + R[5] * Rd[4] + R[8] * Rd[7],
          R[2] * Rd[2] + R[5] * Rd[5] + R[8] * Rd[8])          # R^T R_d, row-major
    w = log3_rows(Rr)
    e[3], e[4], e[5] = w[0], w[1], w[2]


def pack_station(Kp, Ki, Kd, integral_limit, freeze: bool, pinv=None, f_min=None, f_max=None,
                 curves=None) -> np.ndarray:
    """The flat parameter array of :func:`station_law`: ``[Kp, Ki, Kd, xi_max (6 each), freeze, n_t,
    pinv (n_t x 6), f_min (n_t), f_max (n_t), m, per thruster (m polynomial coefficients, c_lo, c_hi)]``
    (``n_t = 0``: the output is the wrench itself; ``m = 0``: the commands are left to the caller).

    ``curves``: one polynomial :class:`~uvms_pin.physics.thrusters.ThrustCurve` per thruster, or None.
    """
    n_t = 0 if pinv is None else int(np.shape(pinv)[0])
    parts = [np.asarray(Kp, float), np.asarray(Ki, float), np.asarray(Kd, float), np.asarray(integral_limit, float),
             [1.0 if freeze else 0.0, float(n_t)]]
    if n_t:
        parts += [np.asarray(pinv, float).ravel(), np.broadcast_to(np.asarray(f_min, float), (n_t,)),
                  np.broadcast_to(np.asarray(f_max, float), (n_t,))]
        m = 0 if curves is None else max(len(c.coefficients) for c in curves)
        parts.append([float(m)])
        for c in (curves or ()):       # leading zeros leave Horner's sums unchanged
            parts.append(np.concatenate([np.zeros(m - len(c.coefficients)), c.coefficients, [c.c_lo, c.c_hi]]))
    return np.ascontiguousarray(np.concatenate([np.ravel(p) for p in parts]))


@njit(cache=True)
def station_law(q, v, q_d, v_d, xi, G, G_B, w_ff, P, period, f, u, xi_new, e, w):
    """One step of station keeping (docs/model.md §10); returns the allocation scale ``s`` (-1: non-finite
    wrench).

    ``w = K_p e + K_i xi + K_d (v_d - v) + g_hat + w_ff`` on the vehicle's rows (6,), ``e`` the pose error,
    ``g_hat = G - G_B`` (6,) the restoring compensation (:func:`uvms_pin.control.vehicle.restoring_wrench`)
    from the generalized gravity ``G`` and buoyancy ``G_B`` (nv,) of the nominal;
    with thrusters (``n_t > 0`` in ``P``) ``f = s B^+ w`` with the largest ``s`` in [0, 1] that keeps
    every thrust within its limits (clipped to absorb the last rounding), else ``f = w``; the integral
    ``xi + T e`` clamped to ``xi_max`` (held when saturated and ``freeze``). With packed curves, ``u`` gets
    the commands ``F_k^-1(f_k)`` (:func:`~uvms_pin.physics.thrusters.poly_command`).
    """
    pose_error_into(q[:7], q_d[:7], e)
    for i in range(6):
        w[i] = P[i] * e[i] + P[6 + i] * xi[i] + P[12 + i] * (v_d[i] - v[i]) + (G[i] - G_B[i]) + w_ff[i]
        if not math.isfinite(w[i]):
            return -1.0
    freeze = P[24] != 0.0
    n_t = int(P[25])
    s = 1.0
    if n_t == 0:
        for i in range(6):
            f[i] = w[i]
    else:
        o = 26
        lo = P[o + 6 * n_t:o + 7 * n_t]
        hi = P[o + 7 * n_t:o + 8 * n_t]
        ratio = 1.0
        for k in range(n_t):
            acc = 0.0
            for j in range(6):
                acc += w[j] * P[o + 6 * k + j]
            f[k] = acc
            r = 1.0
            if acc > hi[k]:
                r = hi[k] / acc
            elif acc < lo[k]:
                r = lo[k] / acc
            ratio = min(ratio, r)
        s = min(max(ratio, 0.0), 1.0)
        for k in range(n_t):
            f[k] = min(max(f[k] * s, lo[k]), hi[k])
        m = int(P[o + 8 * n_t])
        if m > 0:
            oc = o + 8 * n_t + 1
            for k in range(n_t):
                a = oc + k * (m + 2)
                poly_command(P[a:a + m], f[k:k + 1], lo[k], hi[k], P[a + m], P[a + m + 1], u[k:k + 1])
    hold = freeze and s < 1.0
    for i in range(6):
        if hold:
            xi_new[i] = xi[i]
        else:
            lim = P[18 + i]
            xi_new[i] = min(max(xi[i] + period * e[i], -lim), lim)
    return s
