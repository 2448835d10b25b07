"""The compiled kernels of the controllers' laws (docs/model.md section 5): PD, the cascade RBF-NN law and its
parameter packing, and the steps of the simulator's compiled loop.

:func:`pd_law` is ``u = K_p e + K_d e_dot`` (:class:`~uvms_pin.control.pd.PDController`).

:func:`cascade_law` is the whole arithmetic of one control step of the NN and
NN-NFTSM controllers (the law, the surfaces, the two networks and the exact
ZOH weight update); :class:`~uvms_pin.control.cascade.CascadeNNController`
prepares its inputs. It is tested against a pure-numpy transcription of the
equations (tests/test_controllers.py).

The simulator's fast path keeps a run's constants, state, reference and records in
one float buffer (:func:`run_layout`, :class:`~uvms_pin.control.base.RunLoop`);
:func:`cascade_run_step` and :func:`pd_run_step` make one control step there (in
this file, with the buffer's layout: numba's cache keys a kernel on its own file,
so a step cached elsewhere could keep an old layout). The cascade law is written
with scalars and offsets into one scratch array rather than with array views: in
compiled code each view costs two atomic reference counts, which were a third of
the law's time.

Numba's on-disk cache (``cache=True``) keys a kernel on its own file only: after
editing ``surfaces.py`` or ``rbf.py`` (which the kernel inlines), delete the
``*.nbi``/``*.nbc`` files in ``uvms_pin/**/__pycache__`` or touch this file.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ..plant.kernels import compiled_entry, unowned
from .rbf import gaussian_rbf_flat
from .surfaces import linear_joint, nftsm_joint
from .vehicle_kernels import station_law

__all__ = ["SIGNALS", "SURFACE_LINEAR", "SURFACE_NFTSM", "STATUS_NAMES", "P_ROWS", "cascade_law",
           "frobenius_norms", "pack_params", "zoh_weight_factors", "all_finite_values", "RUN_HEADER",
           "compiled_entry", "run_layout", "run_measurement", "run_constants", "run_held", "run_record", "run_hold",
           "cascade_run_step", "pd_law", "pd_run_step"]

#: Signals an RBF input can be built from, each (n,), in the order of the kernel's stack
#: (``q`` and ``q_d`` in tangent coordinates ``difference(neutral, q)``; ``I`` is the motor current ``z``).
SIGNALS = ("q", "v", "I", "e", "e_dot", "q_d", "v_d", "a_d")

#: Surface kinds (kernel codes).
SURFACE_LINEAR = 0
SURFACE_NFTSM = 1

# The kernel reads every constant from one flat float array (one argument keeps the
# call cheap): a header, then P (10, n) per joint (beta1 or Lambda, beta2, gamma1,
# gamma2, clip level of the terminal term, boundary layer phi, R_e, L_e, K_e, K_me),
# then per layer the centres (p, m), 1/(2 b^2) (p,) and the input indices into Z (m,).
_H_N, _H_P1, _H_M1, _H_P2, _H_M2, _H_MODE, _H_ALPHA1, _H_ALPHA2, _H_K1, _H_K2, _H_FREEZE = range(11)
_HEADER = 11
#: Rows of the per-joint parameter matrix P: the surface rows, then the motor constants.
P_ROWS = 10
_R_E, _L_E, _K_E, _K_ME = 6, 7, 8, 9

#: Status codes of the kernel (0: ok).
STATUS_NAMES = {1: "meas (the measured q, v, z)", 2: "ref (q_d, q_dot_d, q_ddot_d)",
                3: "the nominal model terms (M_hat, C_hat, g_hat)",
                4: "the controller state (W1_hat, W2_hat)",
                5: "its output (the voltage or the new weights overflowed: the measured state is beyond the "
                   "range of the law)"}


def pack_params(n, P, layer1, idx1, layer2, idx2, mode, alpha1, alpha2, k1, k2, freeze=math.inf):
    """The flat parameter array :func:`cascade_law` reads (private layout, see the comment above).

    ``P`` is (:data:`P_ROWS`, n); ``freeze`` is the voltage level (V) above which a joint's
    weights are held for the period (``inf``: never).
    """
    header = np.array([n, layer1.p, layer1.m, layer2.p, layer2.m, mode, alpha1, alpha2, k1, k2, freeze],
                      dtype=np.float64)
    return np.concatenate([header, np.asarray(P, float).ravel(),
                           layer1.centers.ravel(), layer1.inv_two_b2, np.asarray(idx1, float),
                           layer2.centers.ravel(), layer2.inv_two_b2, np.asarray(idx2, float)])


@numba.njit(cache=True, error_model="numpy")
def zoh_weight_factors(k1, k2, T):
    """``(exp(-k2 T), k1 (1 - exp(-k2 T)) / k2)`` of the exact ZOH step of eq. 17 (``k1 T`` if k2 = 0)."""
    if k2 == 0.0:
        return 1.0, k1 * T
    return math.exp(-k2 * T), k1 * (-math.expm1(-k2 * T) / k2)


@numba.njit(cache=True, error_model="numpy")
def all_finite_values(a):
    """True if every entry of ``a`` (any shape) is finite (compiled; shared with the controllers' checks)."""
    for v in a.flat:
        if not math.isfinite(v):
            return False
    return True


@numba.njit(cache=True, error_model="numpy")
def frobenius_norms(W1, W2):
    """``(||W1||_F, ||W2||_F)`` (compiled: one call per control step in the simulator)."""
    a = 0.0
    for w in W1.flat:
        a += w * w
    b = 0.0
    for w in W2.flat:
        b += w * w
    return math.sqrt(a), math.sqrt(b)


@numba.njit(cache=True, error_model="numpy")
def pd_law(q, v, z, q_d, v_d, e, K):
    """``u = Kp e + Kd e_dot`` (n,) with ``e_dot = q_dot_d - q_dot`` (compiled).

    ``e`` is the joint error (n,), or empty: then ``e = q_d - q`` is formed here
    (revolute and prismatic joints). ``K`` (2, n) holds the rows ``Kp`` and ``Kd``.

    Returns ``(u, status)``: status 0 ok, 1 non-finite measurement, 2 non-finite reference.
    """
    n = v.shape[0]
    if not (all_finite_values(q) and all_finite_values(v) and all_finite_values(z) and all_finite_values(e)):
        return np.empty(0), 1
    if not (all_finite_values(q_d) and all_finite_values(v_d)):
        return np.empty(0), 2
    u = np.empty(n)
    if e.shape[0] == 0:
        for i in range(n):
            u[i] = K[0, i] * (q_d[i] - q[i]) + K[1, i] * (v_d[i] - v[i])  # u = Kp e + Kd e_dot
    else:
        for i in range(n):
            u[i] = K[0, i] * e[i] + K[1, i] * (v_d[i] - v[i])
    return u, 0


@numba.njit(cache=True, error_model="numpy")
def _layer_output(w, params, o, p, m, xo, ho):
    """``w[ho:ho + p]`` := the layer stored at ``params[o:]`` at the input ``X = Z[idx]`` (written at
    ``w[xo:xo + m]``; ``Z`` is ``w[:8n]``); returns the next offset."""
    oc = o
    o += p * m
    oi = o
    o += p
    for i in range(m):
        w[xo + i] = w[int(params[o + i])]
    gaussian_rbf_flat(w, xo, params, oc, params, oi, p, m, w, ho)
    return o + m


@numba.njit(cache=True, error_model="numpy")
def cascade_law(q, v, z, q_d, v_d, a_d, e_in, M, C, g, W1, W2, params, T, u, W1n, W2n):
    """One step of the cascade law and the ZOH weight update (compiled).

    Parameters
    ----------
    q : ndarray (n,)
        Joint positions in tangent coordinates (``q`` itself on revolute joints).
    v : ndarray (n,)
        Joint velocities.
    z : ndarray (n,)
        Motor currents ``I``.
    q_d, v_d, a_d : ndarray (n,)
        Reference position (tangent coordinates, like ``q``), velocity, acceleration.
    e_in : ndarray (n,) or (0,)
        Joint error ``difference(q, q_d)``; empty: ``e = q_d - q`` is formed here.
    M : ndarray (n, n)
        ``M_hat``; only its upper triangle is read (it is symmetric).
    C : ndarray (n, n)
        ``C_hat``.
    g : ndarray (n,)
        ``g_hat``.
    W1, W2 : ndarray (p1, n), (p2, n)
        Weights at the start of the period (not written).
    params : ndarray
        Gains, motor constants and RBF layers, packed by :func:`pack_params`.
        The RBF inputs are ``X = Z[idx]`` with ``Z = [q, v, I, e, e_dot, q_d, v_d, a_d]`` (8n,).
    T : float
        Control period (s).
    u : ndarray (n,)
        Output: voltages (V).
    W1n, W2n : ndarray (p1, n), (p2, n)
        Output: weights at the end of the period; column ``i`` equals that of
        ``W1``, ``W2`` where ``|u_i|`` exceeds the freeze level packed in ``params``.
        They may be ``W1``, ``W2`` themselves (an update in place, same result: each
        weight is read before it is written).

    Returns
    -------
    status : int
        0 ok; 1, 2, 3, 4: non-finite measurement, reference, nominal terms, weights
        (the outputs are then not written).
    """
    n = q_d.shape[0]
    if not (all_finite_values(q) and all_finite_values(v) and all_finite_values(z) and all_finite_values(e_in)):
        return 1
    if not (all_finite_values(q_d) and all_finite_values(v_d) and all_finite_values(a_d)):
        return 2
    if not (all_finite_values(M) and all_finite_values(C) and all_finite_values(g)):
        return 3
    if not (all_finite_values(W1) and all_finite_values(W2)):
        return 4
    p1 = int(params[_H_P1])
    m1 = int(params[_H_M1])
    p2 = int(params[_H_P2])
    m2 = int(params[_H_M2])
    oP = _HEADER                       # P[r, i] = params[oP + r * n + i]
    # One scratch array, by offsets (few views: each costs two atomic reference counts):
    # Z = [q, v, I, e, e_dot, q_d, v_d, a_d] (8n), theta, theta_dot, s, eta (n each), h1 (p1), h2 (p2), X.
    w = np.empty(12 * n + p1 + p2 + max(m1, m2))
    TH, THD, S, ETA, H1, H2 = 8 * n, 9 * n, 10 * n, 11 * n, 12 * n, 12 * n + p1
    euclidean = e_in.shape[0] == 0
    for i in range(n):
        w[i] = q[i]
        w[n + i] = v[i]
        w[2 * n + i] = z[i]
        w[3 * n + i] = q_d[i] - q[i] if euclidean else e_in[i]   # e = difference(q, q_d) (= q_d - q)
        w[4 * n + i] = v_d[i] - v[i]                              # e_dot = q_dot_d - q_dot
        w[5 * n + i] = q_d[i]
        w[6 * n + i] = v_d[i]
        w[7 * n + i] = a_d[i]

    # Sliding surface s = e_dot + theta (eq. 10), theta and theta_dot of the chosen surface.
    linear = params[_H_MODE] == 0.0
    for i in range(n):
        e, e_dot = w[3 * n + i], w[4 * n + i]
        if linear:
            th, th_dot = linear_joint(e, e_dot, params[oP + i])
        else:
            th, th_dot, _v_z = nftsm_joint(e, e_dot, params[oP + i], params[oP + n + i], params[oP + 2 * n + i],
                                           params[oP + 3 * n + i], params[oP + 4 * n + i], params[oP + 5 * n + i])
        w[TH + i] = th
        w[THD + i] = th_dot
        w[S + i] = e_dot + th

    o = _HEADER + P_ROWS * n
    o = _layer_output(w, params, o, p1, m1, H2 + p2, H1)   # h1(X1)
    o = _layer_output(w, params, o, p2, m2, H2 + p2, H2)   # h2(X2)

    alpha1 = params[_H_ALPHA1]
    alpha2 = params[_H_ALPHA2]
    # tau_d = M_hat (a_d + theta_dot) + C_hat (v_d + theta) + g_hat + W1^T h1 + alpha1 M_hat s  (eq. 4, 16/24)
    # I_d = K_me^-1 tau_d, eta = I_d - I                                                       (eq. 4, 12)
    # u = R_e I_d + K_e q_dot + W2^T h2 + alpha2 L_e eta                                       (eq. 5, 16)
    for i in range(n):
        tau = g[i]
        for j in range(n):
            Mij = M[i, j] if i <= j else M[j, i]  # symmetric M_hat from its upper triangle
            tau += Mij * (a_d[j] + w[THD + j] + alpha1 * w[S + j]) + C[i, j] * (v_d[j] + w[TH + j])
        for k in range(p1):
            tau += W1[k, i] * w[H1 + k]
        I_d = tau / params[oP + _K_ME * n + i]
        w[ETA + i] = I_d - w[2 * n + i]
        wh = 0.0
        for k in range(p2):
            wh += W2[k, i] * w[H2 + k]
        u[i] = (params[oP + _R_E * n + i] * I_d + params[oP + _K_E * n + i] * w[n + i] + wh
                + alpha2 * params[oP + _L_E * n + i] * w[ETA + i])

    # Exact ZOH step of eq. 17 over the period T, h and s (eta) held; a joint whose
    # commanded |u| exceeds the freeze level keeps its columns (conditional integration).
    decay, gain = zoh_weight_factors(params[_H_K1], params[_H_K2], T)
    freeze = params[_H_FREEZE]
    for i in range(n):
        if abs(u[i]) > freeze:
            for k in range(p1):
                W1n[k, i] = W1[k, i]
            for k in range(p2):
                W2n[k, i] = W2[k, i]
        else:
            for k in range(p1):
                W1n[k, i] = decay * W1[k, i] + gain * (w[H1 + k] * w[S + i])
            for k in range(p2):
                W2n[k, i] = decay * W2[k, i] + gain * (w[H2 + k] * w[ETA + i])
    if not (all_finite_values(u) and all_finite_values(W1n) and all_finite_values(W2n)):
        return 5
    return 0


# -- the run buffer of a controller's compiled loop (uvms_pin.control.base.RunLoop) -----------------
# One float array per run: this header, the law's constants, its state (e.g. W1_hat then W2_hat,
# updated in place), the held input u (nu,), the drive's voltage limit u_max (nu,; inf: none), the
# reference rows [q_d, v_d, a_d] (steps + 1, nq + 2 nv) and the records U, U_cmd (steps + 1, nu) and
# S (steps + 1, ns). Offsets are stored as floats (exact).
_R_NQ, _R_NV, _R_NU, _R_NS, _R_CONST, _R_STATE, _R_U, _R_UMAX, _R_REF, _R_UREC, _R_UCMD, _R_SREC, _R_T = range(13)
#: Entries of the run buffer's header.
RUN_HEADER = 13


def run_layout(nq, nv, nu, ns, n_const, n_state, steps, period):
    """``(header (RUN_HEADER,), total size)`` of a run buffer (the layout in the comment above)."""
    rows = steps + 1
    sizes = (n_const, n_state, nu, nu, rows * (nq + 2 * nv), rows * nu, rows * nu, rows * ns)
    offsets, o = [], RUN_HEADER
    for size in sizes:
        offsets.append(o)
        o += size
    header = np.array([nq, nv, nu, ns, *offsets, period], dtype=np.float64)
    return header, o


@numba.njit(cache=True, error_model="numpy")
def run_measurement(buf, x, k):
    """``(q, v, z, q_d, v_d, a_d)``: views of the measured state ``x = [q, v, z]`` and of reference row ``k``."""
    nq = int(buf[_R_NQ])
    nv = int(buf[_R_NV])
    o = int(buf[_R_REF]) + k * (nq + 2 * nv)
    return (x[0:nq], x[nq:nq + nv], x[nq + nv:], buf[o:o + nq], buf[o + nq:o + nq + nv],
            buf[o + nq + nv:o + nq + 2 * nv])


@numba.njit(cache=True, error_model="numpy")
def run_constants(buf):
    """The law's constants in a run buffer (a view)."""
    return buf[int(buf[_R_CONST]):int(buf[_R_STATE])]


@numba.njit(cache=True, error_model="numpy")
def run_held(buf):
    """The held command ``u`` (nu,) in a run buffer (a view)."""
    o = int(buf[_R_U])
    return buf[o:o + int(buf[_R_NU])]


@numba.njit(cache=True, error_model="numpy")
def run_record(buf, k, u_cmd):
    """Row ``k`` of ``U_cmd`` := the command ``u_cmd``; the held input and row ``k`` of ``U`` := what the drive
    applies, ``clip(u_cmd, -u_max, u_max)`` (``u_cmd`` itself where ``u_max`` is inf). ``u_cmd`` may be
    the held input itself."""
    nu = int(buf[_R_NU])
    o_u = int(buf[_R_U])
    o_max = int(buf[_R_UMAX])
    o_rec = int(buf[_R_UREC]) + k * nu
    o_cmd = int(buf[_R_UCMD]) + k * nu
    for i in range(nu):
        ui = u_cmd[i]
        buf[o_cmd + i] = ui
        hi = buf[o_max + i]
        if ui > hi:             # the drive's voltage limit (uvms_pin.sim.drive.Drive.clip)
            ui = hi
        elif ui < -hi:
            ui = -hi
        buf[o_u + i] = ui
        buf[o_rec + i] = ui


@numba.njit(cache=True, error_model="numpy")
def run_hold(buf, k):
    """Rows ``k`` of ``U``, ``U_cmd`` and ``S`` := rows ``k - 1`` (between control instants the input is held)."""
    nu = int(buf[_R_NU])
    ns = int(buf[_R_NS])
    for o, w in ((int(buf[_R_UREC]), nu), (int(buf[_R_UCMD]), nu), (int(buf[_R_SREC]), ns)):
        for i in range(w):
            buf[o + k * w + i] = buf[o + (k - 1) * w + i]


@numba.njit(cache=True, error_model="numpy")
def pd_run_step(buf, x, k):
    """One control step of :func:`pd_law` in a run buffer at row ``k`` (revolute/prismatic joints).

    The gains ``K`` (2, n) are the buffer's constants. Returns pd_law's status, or 3 when the
    command is not finite (its value is then the buffer's held ``u``); row ``k`` is written on 0.
    """
    buf, x = unowned(buf), unowned(x)
    q, v, z, q_d, v_d, _ = run_measurement(buf, x, k)
    n = v.shape[0]
    u, status = pd_law(q, v, z, q_d, v_d, buf[0:0], run_constants(buf).reshape((2, n)))
    if status:
        return status
    if not all_finite_values(u):
        held = run_held(buf)
        for i in range(u.shape[0]):     # a loop, not a slice assignment: that one compiles numba's shape-error formatting
            held[i] = u[i]
        return 3
    run_record(buf, k, u)
    return 0


@numba.njit(cache=True, error_model="numpy")
def cascade_run_step(buf, x, M, C, g, k):
    """One control step of :func:`cascade_law` in a run buffer, at row ``k`` (revolute/prismatic joints).

    Reads the measurement from ``x = [q, v, z]`` and the reference from row ``k``, advances the
    weights in place (the law reads every old weight before it writes it), stores the command
    and the weight norms (the signals ``w1_norm``, ``w2_norm``) as row ``k``; the same arithmetic
    as :meth:`~uvms_pin.control.cascade.CascadeNNController.update_trusted`, bit for bit.

    Returns :func:`cascade_law`'s status (on a non-zero status row ``k`` is not written).
    """
    buf, x, M, C, g = unowned(buf), unowned(x), unowned(M), unowned(C), unowned(g)
    q, v, z, q_d, v_d, a_d = run_measurement(buf, x, k)
    n = q_d.shape[0]
    params = run_constants(buf)
    p1 = int(params[_H_P1])
    p2 = int(params[_H_P2])
    o = int(buf[_R_STATE])
    W1 = buf[o:o + p1 * n].reshape((p1, n))
    W2 = buf[o + p1 * n:o + (p1 + p2) * n].reshape((p2, n))
    u = run_held(buf)
    status = cascade_law(q, v, z, q_d, v_d, a_d, buf[0:0], M, C, g, W1, W2, params, buf[_R_T], u, W1, W2)
    if status:
        return status
    run_record(buf, k, u)
    n1, n2 = frobenius_norms(W1, W2)
    o = int(buf[_R_SREC]) + 2 * k
    buf[o] = n1
    buf[o + 1] = n2
    return 0


#: Status of :func:`uvms_run_step` when the station keeper's desired wrench is not finite.
STATUS_WRENCH = 10


@numba.njit(cache=True, error_model="numpy")
def uvms_run_step(buf, x, M, C, g, G, G_B, k):
    """One control step of a UVMS (station keeping + the cascade law on the arm) in a run buffer, row ``k``.

    The arithmetic of :meth:`~uvms_pin.control.uvms.UVMSController.update_trusted` with a cascade arm
    controller, bit for bit: :func:`cascade_law` on the arm's part of the measurement and the reference
    (``q[7:]``, ``v[6:]``, the arm's actuator states ``z[:nz_arm]``) with the arm's nominal terms ``M, C, g``,
    then :func:`~uvms_pin.control.vehicle_kernels.station_law` with the nominal's generalized gravity ``G``
    and buoyancy ``G_B`` (nv,). The buffer's constants are ``[len(arm params), nz_arm, nu_arm, arm params,
    station params]``, its state ``[W1_hat, W2_hat, integral (6), error (6), wrench (6), scale]``; the
    signals are the arm's weight norms, then ``|w|``, the scale, ``|e_p|``, ``|e_R|``.

    Returns the cascade law's status, or :data:`STATUS_WRENCH`; row ``k`` is written on 0.
    """
    buf, x, M, C, g = unowned(buf), unowned(x), unowned(M), unowned(C), unowned(g)
    G, G_B = unowned(G), unowned(G_B)
    q, v, z, q_d, v_d, a_d = run_measurement(buf, x, k)
    c = run_constants(buf)
    na, nza, nua = int(c[0]), int(c[1]), int(c[2])
    params = c[3:3 + na]
    P = c[3 + na:]
    n = v.shape[0] - 6
    p1 = int(params[_H_P1])
    p2 = int(params[_H_P2])
    o = int(buf[_R_STATE])
    W1 = buf[o:o + p1 * n].reshape((p1, n))
    W2 = buf[o + p1 * n:o + (p1 + p2) * n].reshape((p2, n))
    o += (p1 + p2) * n
    xi, e, w = buf[o:o + 6], buf[o + 6:o + 12], buf[o + 12:o + 18]
    u = run_held(buf)
    nuv = u.shape[0] - nua
    T = buf[_R_T]
    status = cascade_law(q[7:], v[6:], z[:nza], q_d[7:], v_d[6:], a_d[6:], buf[0:0], M, C, g, W1, W2, params, T,
                         u[:nua], W1, W2)
    if status:
        return status
    f = np.empty(nuv)
    uv = u[nua:]
    s = station_law(q, v, q_d, v_d, xi, G, G_B, np.zeros(6), P, T, f, uv, xi, e, w)
    if s < 0.0:
        return STATUS_WRENCH
    if int(P[25]) == 0:
        for i in range(nuv):
            uv[i] = f[i]
    buf[o + 18] = s
    run_record(buf, k, u)
    n1, n2 = frobenius_norms(W1, W2)
    o = int(buf[_R_SREC]) + 6 * k
    buf[o] = n1
    buf[o + 1] = n2
    buf[o + 2] = math.sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2] + w[3] * w[3] + w[4] * w[4] + w[5] * w[5])
    buf[o + 3] = s
    buf[o + 4] = math.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2])
    buf[o + 5] = math.sqrt(e[3] * e[3] + e[4] * e[4] + e[5] * e[5])
    return 0
