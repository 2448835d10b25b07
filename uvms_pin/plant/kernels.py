"""Compiled kernels of the plant's hot path (numba, cached on disk).

The equations are those of docs/model.md §2 and §2.1, written once more in loops so
that one call does the kinematics of the tree, the hydrodynamic sums, the
Cholesky solve and the motor equations. ``uvms_pin.physics.hydro.reference_terms`` is
the same model written with Pinocchio's kinematics; the tests check the two
against each other to 1e-9, and the rigid-body part against ``pin.aba``.

Conventions: Pinocchio's. Twists and wrenches are ``[linear; angular]`` in the
joint frame ("LOCAL"). A joint is revolute (kind 0), prismatic (kind 1) or continuous
(kind 2: an unbounded revolute joint with ``q = (cos th, sin th)``) about/along a
unit axis in its own frame, placed at ``(R0, p0)`` in its parent's frame (the
URDF joint origin). Joints are visited in Pinocchio's order, so a joint's parent
(``parent[k] < k``, -1 for the base) is always done before it, and its own
velocity index ``idx_v[k]`` is larger than those of all its ancestors.

Packed constants
----------------
``IC`` (int64): ``[n, nb, N, flags, nq, nu, kind[0:n], parent[0:n], idx_q[0:n],
idx_v[0:n], act_v[0:nu], body_joint[0:nb]]`` (``n`` joints, one velocity each:
``nv = n``) with flags bits 1 buoyancy, 2 added mass, 4 drag, 8 motors,
16 current-per-point, 32 uniform current.
``F`` (float64): ``[rho, gx, gy, gz, axis (3n), R0 (9n), p0 (3n), center (3nb),
axis_b (3nb), prm (8nb: L, D, V, Cdn, Cdt, dn, dt, ds), A (36nb), Le (nu),
Re (nu), Ke (nu), Kme (nu), u_max (nu), i_max (nu), hulls (84 nh: M_A (36), D_l (36),
D_q (6), r_B (3), B, V, unused)]``; actuator ``i`` drives velocity ``act_v[i]``. A
hull is a rigid hydrodynamic body with a constant 6x6 added mass, linear and
quadratic damping and buoyancy ``B`` at ``r_B`` (docs/model.md §8), on its joint's frame.
``uc`` (nb + nh, N + 2, 3): with flag 16, the current velocity in world axes at each
strip (rows 0..N-1), at the body centre (row N) and its local time derivative
at the centre (row N + 1), then for each hull ``nb + h`` the current at the hull
frame's origin (row 0) and its time derivative (row 1); with flag 32, ``uc[0, 0]``
is the uniform current and ``uc[0, 1]`` its time derivative.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..physics.actuation import dc_motor_current_rate

FLAG_BUOYANCY = 1
FLAG_ADDED_MASS = 2
FLAG_DRAG = 4
FLAG_MOTORS = 8
FLAG_CURRENT_FIELD = 16
FLAG_CURRENT_UNIFORM = 32
FLAG_FROUDE_KRYLOV = 64
FLAG_HULL_MUNK = 128

#: Floats per hull body in ``F``.
HULL_SIZE = 84

STATUS_OK = 0
STATUS_BAD_STATE = 1
STATUS_NOT_PD = 2
STATUS_BAD_RESULT = 3
STATUS_BAD_INPUT = 4

#: What each status code of the kernels means, for messages.
STATUS_TEXT = {
    STATUS_BAD_STATE: "the state x has non-finite entries",
    STATUS_BAD_INPUT: "the input u or the disturbance has non-finite entries",
    STATUS_NOT_PD: "M + M_A is not positive definite (check link masses and added-mass coefficients)",
    STATUS_BAD_RESULT: "the state derivative overflowed (the run is diverging: reduce dt or the gains)",
}


@njit(cache=True)
def _layout(n, nb):
    o_axis = 4
    o_R0 = o_axis + 3 * n
    o_p0 = o_R0 + 9 * n
    o_c = o_p0 + 3 * n
    o_e = o_c + 3 * nb
    o_prm = o_e + 3 * nb
    o_A = o_prm + 8 * nb
    o_mot = o_A + 36 * nb
    return o_axis, o_R0, o_p0, o_c, o_e, o_prm, o_A, o_mot


def pack(rho, gravity, kind, axis, R0, p0, center, axis_b, prm, A, Le, Re, Ke, Kme, u_max, i_max):
    """Concatenate the float constants into the layout above (Python side, once)."""
    parts = [np.array([rho, *gravity], float), axis.ravel(), R0.ravel(), p0.ravel(), center.ravel(),
             axis_b.ravel(), prm.ravel(), A.ravel(), Le, Re, Ke, Kme, u_max, i_max]
    return np.ascontiguousarray(np.concatenate([np.asarray(p, float).ravel() for p in parts]))


def pack_ints(n, nb, strips, flags, nq, kind, parent, idx_q, idx_v, act_v, body_joint, nv=None, hull_joint=()):
    """Concatenate the integer constants into the ``IC`` layout above (Python side, once)."""
    nv = n if nv is None else nv
    parts = [np.array([n, nb, strips, flags, nq, len(act_v), nv, len(hull_joint)], np.int64), kind, parent, idx_q,
             idx_v, act_v, body_joint, np.asarray(hull_joint, np.int64)]
    return np.concatenate([np.asarray(p, np.int64).ravel() for p in parts])


def pack_hulls(hulls) -> np.ndarray:
    """The float block of the hull bodies: each ``(M_A (6,6), D_l (6,6), D_q (6,), r_B (3,), B, V)``."""
    out = []
    for MA, Dl, Dq, rB, B, V in hulls:
        out.append(np.concatenate([np.asarray(MA, float).ravel(), np.asarray(Dl, float).ravel(),
                                   np.asarray(Dq, float).ravel(), np.asarray(rB, float).ravel(),
                                   [float(B), float(V), 0.0]]))
    return np.concatenate(out) if out else np.zeros(0)


# ----------------------------------------------------------------------------- small algebra
#: Offsets of the integer arrays in ``IC``.
_IC_HEADER = 8


@njit(cache=True)
def _ic_offsets(n, nu):
    o_kind = _IC_HEADER
    o_par = o_kind + n
    o_iq = o_par + n
    o_iv = o_iq + n
    o_act = o_iv + n
    o_bj = o_act + nu
    return o_kind, o_par, o_iq, o_iv, o_act, o_bj


@njit(cache=True)
def quat_to_matrix(x, y, z, w, R):
    """Rotation matrix of a unit quaternion (x, y, z, w) (Pinocchio's order)."""
    R[0, 0] = 1.0 - 2.0 * (y * y + z * z)
    R[0, 1] = 2.0 * (x * y - z * w)
    R[0, 2] = 2.0 * (x * z + y * w)
    R[1, 0] = 2.0 * (x * y + z * w)
    R[1, 1] = 1.0 - 2.0 * (x * x + z * z)
    R[1, 2] = 2.0 * (y * z - x * w)
    R[2, 0] = 2.0 * (x * z - y * w)
    R[2, 1] = 2.0 * (y * z + x * w)
    R[2, 2] = 1.0 - 2.0 * (x * x + y * y)


@njit(cache=True)
def _rot(a0, a1, a2, c, s, R):
    """Rodrigues: R = rotation about unit axis a by the angle whose cosine and sine are (c, s)."""
    C = 1.0 - c
    R[0, 0] = c + a0 * a0 * C
    R[0, 1] = a0 * a1 * C - a2 * s
    R[0, 2] = a0 * a2 * C + a1 * s
    R[1, 0] = a1 * a0 * C + a2 * s
    R[1, 1] = c + a1 * a1 * C
    R[1, 2] = a1 * a2 * C - a0 * s
    R[2, 0] = a2 * a0 * C - a1 * s
    R[2, 1] = a2 * a1 * C + a0 * s
    R[2, 2] = c + a2 * a2 * C


@njit(cache=True)
def _act_inv(R, p, m, out):
    """Motion ``m = (nu, w)`` of the parent frame seen in the child frame placed at (R, p).

    ``w' = R^T w``, ``nu' = R^T (nu + w x p)`` (Pinocchio's ``SE3.actInv`` on a Motion).
    """
    w0, w1, w2 = m[3], m[4], m[5]
    n0 = m[0] + w1 * p[2] - w2 * p[1]
    n1 = m[1] + w2 * p[0] - w0 * p[2]
    n2 = m[2] + w0 * p[1] - w1 * p[0]
    for i in range(3):
        out[i] = R[0, i] * n0 + R[1, i] * n1 + R[2, i] * n2
        out[3 + i] = R[0, i] * w0 + R[1, i] * w1 + R[2, i] * w2


@njit(cache=True)
def kinematics(q, v, kind, parent, idx_q, idx_v, axis, R0, p0):
    """Forward kinematics of a tree of 1-DoF joints with local twists, bias accelerations and Jacobians.

    Returns
    -------
    oR : (n, 3, 3) joint-frame rotations in the base frame
    op : (n, 3) joint-frame origins in the base frame
    J : (n, 6, nv) LOCAL joint Jacobians (``v_k = J[k] @ v``; a free flyer's motion subspace is I6)
    V : (n, 6) LOCAL twists
    Ab : (n, 6) LOCAL spatial bias accelerations ``dJ[k]/dt @ v`` (q'' = 0)
    """
    n = kind.shape[0]
    nv = v.shape[0]
    oR = np.empty((n, 3, 3))
    op = np.empty((n, 3))
    J = np.zeros((n, 6, nv))
    V = np.zeros((n, 6))
    Ab = np.zeros((n, 6))
    Rj = np.empty((3, 3))
    Rrel = np.empty((3, 3))
    prel = np.empty(3)
    tmp = np.empty(6)
    for k in range(n):
        a0, a1, a2 = axis[k, 0], axis[k, 1], axis[k, 2]
        iq = idx_q[k]
        iv = idx_v[k]
        if kind[k] == 3:
            quat_to_matrix(q[iq + 3], q[iq + 4], q[iq + 5], q[iq + 6], Rj)
            for i in range(3):
                for j in range(3):
                    Rrel[i, j] = R0[k, i, 0] * Rj[0, j] + R0[k, i, 1] * Rj[1, j] + R0[k, i, 2] * Rj[2, j]
                prel[i] = p0[k, i] + R0[k, i, 0] * q[iq] + R0[k, i, 1] * q[iq + 1] + R0[k, i, 2] * q[iq + 2]
        elif kind[k] != 1:
            if kind[k] == 0:
                _rot(a0, a1, a2, math.cos(q[iq]), math.sin(q[iq]), Rj)
            else:
                _rot(a0, a1, a2, q[iq], q[iq + 1], Rj)
            for i in range(3):
                for j in range(3):
                    Rrel[i, j] = R0[k, i, 0] * Rj[0, j] + R0[k, i, 1] * Rj[1, j] + R0[k, i, 2] * Rj[2, j]
                prel[i] = p0[k, i]
        else:
            for i in range(3):
                for j in range(3):
                    Rrel[i, j] = R0[k, i, j]
                prel[i] = p0[k, i] + (R0[k, i, 0] * a0 + R0[k, i, 1] * a1 + R0[k, i, 2] * a2) * q[iq]
        p = parent[k]
        if p < 0:
            for i in range(3):
                for j in range(3):
                    oR[k, i, j] = Rrel[i, j]
                op[k, i] = prel[i]
        else:
            for i in range(3):
                for j in range(3):
                    oR[k, i, j] = (oR[p, i, 0] * Rrel[0, j] + oR[p, i, 1] * Rrel[1, j]
                                   + oR[p, i, 2] * Rrel[2, j])
                op[k, i] = op[p, i] + (oR[p, i, 0] * prel[0] + oR[p, i, 1] * prel[1]
                                       + oR[p, i, 2] * prel[2])
            for c in range(iv):
                _act_inv(Rrel, prel, J[p, :, c], tmp)
                for i in range(6):
                    J[k, i, c] = tmp[i]
            _act_inv(Rrel, prel, V[p], tmp)
            for i in range(6):
                V[k, i] = tmp[i]
            _act_inv(Rrel, prel, Ab[p], tmp)
            for i in range(6):
                Ab[k, i] = tmp[i]
        # motion subspace S_k and joint velocity vJ = S_k v_k
        vJ0 = vJ1 = vJ2 = vJ3 = vJ4 = vJ5 = 0.0
        if kind[k] == 3:
            for i in range(6):
                J[k, i, iv + i] = 1.0
            vJ0, vJ1, vJ2 = v[iv], v[iv + 1], v[iv + 2]
            vJ3, vJ4, vJ5 = v[iv + 3], v[iv + 4], v[iv + 5]
        elif kind[k] != 1:
            J[k, 3, iv] = a0
            J[k, 4, iv] = a1
            J[k, 5, iv] = a2
            vJ3, vJ4, vJ5 = a0 * v[iv], a1 * v[iv], a2 * v[iv]
        else:
            J[k, 0, iv] = a0
            J[k, 1, iv] = a1
            J[k, 2, iv] = a2
            vJ0, vJ1, vJ2 = a0 * v[iv], a1 * v[iv], a2 * v[iv]
        V[k, 0] += vJ0
        V[k, 1] += vJ1
        V[k, 2] += vJ2
        V[k, 3] += vJ3
        V[k, 4] += vJ4
        V[k, 5] += vJ5
        # a_k += v_k x vJ  (motion cross product: [w x nu2 + nu x w2 ; w x w2])
        nu0, nu1, nu2, w0, w1, w2 = V[k, 0], V[k, 1], V[k, 2], V[k, 3], V[k, 4], V[k, 5]
        Ab[k, 0] += w1 * vJ2 - w2 * vJ1 + nu1 * vJ5 - nu2 * vJ4
        Ab[k, 1] += w2 * vJ0 - w0 * vJ2 + nu2 * vJ3 - nu0 * vJ5
        Ab[k, 2] += w0 * vJ1 - w1 * vJ0 + nu0 * vJ4 - nu1 * vJ3
        Ab[k, 3] += w1 * vJ5 - w2 * vJ4
        Ab[k, 4] += w2 * vJ3 - w0 * vJ5
        Ab[k, 5] += w0 * vJ4 - w1 * vJ3
    return oR, op, J, V, Ab


@njit(cache=True)
def unpack_kinematics(F, IC):
    """The joint arrays ``(kind, parent, idx_q, idx_v, axis, R0, p0)`` of the packed constants."""
    n = IC[0]
    nb = IC[1]
    nu = IC[5]
    o_axis, o_R0, o_p0, o_c, o_e, o_prm, o_A, o_mot = _layout(n, nb)
    o_kind, o_par, o_iq, o_iv, o_act, o_bj = _ic_offsets(n, nu)
    kind = IC[o_kind:o_kind + n]
    parent = IC[o_par:o_par + n]
    idx_q = IC[o_iq:o_iq + n]
    idx_v = IC[o_iv:o_iv + n]
    axis = F[o_axis:o_R0].reshape((n, 3))
    R0 = F[o_R0:o_p0].reshape((n, 3, 3))
    p0 = F[o_p0:o_c].reshape((n, 3))
    return kind, parent, idx_q, idx_v, axis, R0, p0


@njit(cache=True)
def _kin(q, v, F, IC):
    kind, parent, idx_q, idx_v, axis, R0, p0 = unpack_kinematics(F, IC)
    return kinematics(q, v, kind, parent, idx_q, idx_v, axis, R0, p0)


@njit(cache=True)
def _body_joints(IC):
    n, nb, nu = IC[0], IC[1], IC[5]
    o_bj = _ic_offsets(n, nu)[5]
    return IC[o_bj:o_bj + nb]


@njit(cache=True)
def strip_points_world(q, F, IC):
    """World positions (nb, N + 1, 3) of every strip midpoint and (last row) every body centre."""
    n, nb, N = IC[0], IC[1], IC[2]
    o_axis, o_R0, o_p0, o_c, o_e, o_prm, o_A, o_mot = _layout(n, nb)
    oR, op, J, V, Ab = _kin(q, np.zeros(IC[6]), F, IC)
    bj = _body_joints(IC)
    out = np.empty((nb, N + 1, 3))
    for b in range(nb):
        k = bj[b]
        L = F[o_prm + 8 * b]
        for s in range(N + 1):
            sk = (-0.5 * L + (s + 0.5) * L / N) if s < N else 0.0
            for i in range(3):
                pl = F[o_c + 3 * b + i] + sk * F[o_e + 3 * b + i]
                out[b, s, i] = pl
            x0, x1, x2 = out[b, s, 0], out[b, s, 1], out[b, s, 2]
            for i in range(3):
                out[b, s, i] = op[k, i] + oR[k, i, 0] * x0 + oR[k, i, 1] * x1 + oR[k, i, 2] * x2
    return out


@njit(cache=True, inline="always")
def _support(IC, k):
    """How many leading columns of joint ``k``'s Jacobian can be non-zero: its own velocity indices end
    there, and a joint's ancestors all have smaller ones (Pinocchio's order)."""
    n, nu = IC[0], IC[5]
    o_kind, o_par, o_iq, o_iv, o_act, o_bj = _ic_offsets(n, nu)
    return IC[o_iv + k] + (6 if IC[o_kind + k] == 3 else 1)


@njit(cache=True, inline="always")
def _add_JT_w(J, k, w, out, nc):
    """``out += J[k]^T w``: the generalized force of a wrench w on body k (docs/model.md §2.1).

    Only the first ``nc`` columns of ``J[k]`` can be non-zero (:func:`_support`); the others add exact zeros.
    """
    for r in range(nc):
        s = 0.0
        for i in range(6):
            s += J[k, i, r] * w[i]
        out[r] += s


@njit(cache=True, inline="always")
def _add_JT_A_J(J, k, A, AJ, MA, nc):
    """``MA += J[k]^T A J[k]`` (``AJ`` (6, nv) is scratch): a body's added mass in joint space (2.1e), over the
    first ``nc`` columns of ``J[k]`` (the rest are zero)."""
    n = nc
    for i in range(6):
        for c in range(n):
            s = 0.0
            for j in range(6):
                s += A[i, j] * J[k, j, c]
            AJ[i, c] = s
    for r in range(n):
        for c in range(n):
            s = 0.0
            for i in range(6):
                s += J[k, i, r] * AJ[i, c]
            MA[r, c] += s


@njit(cache=True, inline="always")
def _added_mass_wrench(A, ab, vr, munk, h, m):
    """``h = A a_r (+ v_r x* (A v_r))``, ``m = A v_r``: a body's added-mass velocity wrench (2.1g)."""
    for i in range(6):
        sa = 0.0
        sv = 0.0
        for j in range(6):
            sa += A[i, j] * ab[j]
            sv += A[i, j] * vr[j]
        h[i] = sa
        m[i] = sv
    if munk:
        r0, r1, r2, rw0, rw1, rw2 = vr[0], vr[1], vr[2], vr[3], vr[4], vr[5]
        h[0] += rw1 * m[2] - rw2 * m[1]
        h[1] += rw2 * m[0] - rw0 * m[2]
        h[2] += rw0 * m[1] - rw1 * m[0]
        h[3] += rw1 * m[5] - rw2 * m[4] + r1 * m[2] - r2 * m[1]
        h[4] += rw2 * m[3] - rw0 * m[5] + r2 * m[0] - r0 * m[2]
        h[5] += rw0 * m[4] - rw1 * m[3] + r0 * m[1] - r1 * m[0]


@njit(cache=True)
def hydro_terms(q, v, F, IC, uc):
    """``M_A (nv, nv), h_A (nv,), tau_D (nv,), G_B (nv,)``, drag wrenches (nb, 6), ``tau_FK (nv,)``.

    docs/model.md §2.1: in a current, the added-mass bias acceleration is
    ``a + [w x u_c,i - R^T du_c/dt ; 0]`` (the current's body-frame components
    turn with the link) and the Froude-Krylov force ``rho V R^T du_c/dt`` acts
    at the centre; both vanish in still water.
    """
    nj, nb, N, flags, nu, n, nh = IC[0], IC[1], IC[2], IC[3], IC[5], IC[6], IC[7]
    o_axis, o_R0, o_p0, o_c, o_e, o_prm, o_A, o_mot = _layout(nj, nb)
    bj = _body_joints(IC)
    rho = F[0]
    g0, g1, g2 = F[1], F[2], F[3]
    oR, op, J, V, Ab = _kin(q, v, F, IC)
    MA = np.zeros((n, n))
    hA = np.zeros(n)
    tD = np.zeros(n)
    GB = np.zeros(n)
    wD = np.zeros((nb, 6))
    tFK = np.zeros(n)
    per_point = (flags & FLAG_CURRENT_FIELD) != 0
    uniform = (flags & FLAG_CURRENT_UNIFORM) != 0
    current = per_point or uniform
    AJ = np.empty((6, n))
    vr = np.empty(6)
    f6 = np.empty(6)
    ucl = np.zeros(3)
    ucd = np.zeros(3)
    ab = np.empty(6)
    h = np.empty(6)
    m = np.empty(6)
    for b in range(nb):
        k = bj[b]
        nc = _support(IC, k)
        L = F[o_prm + 8 * b]
        D = F[o_prm + 8 * b + 1]
        Vol = F[o_prm + 8 * b + 2]
        Cdn = F[o_prm + 8 * b + 3]
        Cdt = F[o_prm + 8 * b + 4]
        dn = F[o_prm + 8 * b + 5]
        dt = F[o_prm + 8 * b + 6]
        ds = F[o_prm + 8 * b + 7]
        c0, c1, c2 = F[o_c + 3 * b], F[o_c + 3 * b + 1], F[o_c + 3 * b + 2]
        e0, e1, e2 = F[o_e + 3 * b], F[o_e + 3 * b + 1], F[o_e + 3 * b + 2]
        nu0, nu1, nu2, w0, w1, w2 = V[k, 0], V[k, 1], V[k, 2], V[k, 3], V[k, 4], V[k, 5]
        for i in range(6):
            f6[i] = 0.0
        # ---- the current at the centre and its time derivative, in frame k: R^T u_c, R^T du_c/dt
        if current:
            rc, rd, bc = (N, N + 1, b) if per_point else (0, 1, 0)
            for i in range(3):
                ucl[i] = oR[k, 0, i] * uc[bc, rc, 0] + oR[k, 1, i] * uc[bc, rc, 1] + oR[k, 2, i] * uc[bc, rc, 2]
                ucd[i] = oR[k, 0, i] * uc[bc, rd, 0] + oR[k, 1, i] * uc[bc, rd, 1] + oR[k, 2, i] * uc[bc, rd, 2]
        # ---- added mass: M_A += J^T A J ; h_A += J^T (A a_r + v_r x* (A v_r))   (2.1d)
        if flags & FLAG_ADDED_MASS:
            A = F[o_A + 36 * b:o_A + 36 * (b + 1)].reshape((6, 6))
            for i in range(3):
                vr[i] = V[k, i] - ucl[i]
                vr[3 + i] = V[k, 3 + i]
            for i in range(6):
                ab[i] = Ab[k, i]
            if current:          # a_r = a + [w x u_c,i - R^T du_c/dt ; 0]
                ab[0] += w1 * ucl[2] - w2 * ucl[1] - ucd[0]
                ab[1] += w2 * ucl[0] - w0 * ucl[2] - ucd[1]
                ab[2] += w0 * ucl[1] - w1 * ucl[0] - ucd[2]
            _add_JT_A_J(J, k, A, AJ, MA, nc)
            # m = A v_r ; h = A a + v_r x* m
            _added_mass_wrench(A, ab, vr, True, h, m)
            _add_JT_w(J, k, h, hA, nc)
        # ---- buoyancy: f = R^T (-rho V g) at c
        if flags & FLAG_BUOYANCY:
            fb0 = -rho * Vol * (oR[k, 0, 0] * g0 + oR[k, 1, 0] * g1 + oR[k, 2, 0] * g2)
            fb1 = -rho * Vol * (oR[k, 0, 1] * g0 + oR[k, 1, 1] * g1 + oR[k, 2, 1] * g2)
            fb2 = -rho * Vol * (oR[k, 0, 2] * g0 + oR[k, 1, 2] * g1 + oR[k, 2, 2] * g2)
            wb = np.array((fb0, fb1, fb2, c1 * fb2 - c2 * fb1, c2 * fb0 - c0 * fb2, c0 * fb1 - c1 * fb0))
            _add_JT_w(J, k, wb, GB, nc)
        # ---- Froude-Krylov: the pressure gradient of an accelerating flow, rho V R^T du_c/dt at c   (2.1h)
        if current and (flags & FLAG_FROUDE_KRYLOV):
            ff0, ff1, ff2 = rho * Vol * ucd[0], rho * Vol * ucd[1], rho * Vol * ucd[2]
            wf = np.array((ff0, ff1, ff2, c1 * ff2 - c2 * ff1, c2 * ff0 - c0 * ff2, c0 * ff1 - c1 * ff0))
            _add_JT_w(J, k, wf, tFK, nc)
        # ---- strip drag on the velocity relative to the current
        if flags & FLAG_DRAG:
            kn = 0.5 * rho * Cdn * D
            kt = 0.5 * rho * Cdt * math.pi * D
            if uniform and not per_point:
                for i in range(3):
                    ucl[i] = oR[k, 0, i] * uc[0, 0, 0] + oR[k, 1, i] * uc[0, 0, 1] + oR[k, 2, i] * uc[0, 0, 2]
            elif not per_point:
                ucl[0] = 0.0
                ucl[1] = 0.0
                ucl[2] = 0.0
            for sidx in range(N):
                sk = -0.5 * L + (sidx + 0.5) * ds
                p0_ = c0 + sk * e0
                p1_ = c1 + sk * e1
                p2_ = c2 + sk * e2
                if per_point:
                    for i in range(3):
                        ucl[i] = (oR[k, 0, i] * uc[b, sidx, 0] + oR[k, 1, i] * uc[b, sidx, 1]
                                  + oR[k, 2, i] * uc[b, sidx, 2])
                u0 = nu0 + w1 * p2_ - w2 * p1_ - ucl[0]
                u1 = nu1 + w2 * p0_ - w0 * p2_ - ucl[1]
                u2 = nu2 + w0 * p1_ - w1 * p0_ - ucl[2]
                ue = u0 * e0 + u1 * e1 + u2 * e2
                t0, t1, t2 = ue * e0, ue * e1, ue * e2
                n0, n1, n2 = u0 - t0, u1 - t1, u2 - t2
                un = math.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
                ut = abs(ue)
                an = -ds * (kn * un + dn)
                at = -ds * (kt * ut + dt)
                fx = an * n0 + at * t0
                fy = an * n1 + at * t1
                fz = an * n2 + at * t2
                f6[0] += fx
                f6[1] += fy
                f6[2] += fz
                f6[3] += p1_ * fz - p2_ * fy
                f6[4] += p2_ * fx - p0_ * fz
                f6[5] += p0_ * fy - p1_ * fx
            for i in range(6):
                wD[b, i] = f6[i]
            _add_JT_w(J, k, f6, tD, nc)
    if nh > 0:
        _hull_terms(q, V, Ab, J, oR, F, IC, uc, flags, o_mot + 6 * nu, MA, hA, tD, GB, tFK)
    for r in range(n):
        for c in range(r):
            mm = 0.5 * (MA[r, c] + MA[c, r])
            MA[r, c] = mm
            MA[c, r] = mm
    return MA, hA, tD, GB, wD, tFK


@njit(cache=True)
def _hull_terms(q, V, Ab, J, oR, F, IC, uc, flags, o_h, MA, hA, tD, GB, tFK):
    """Add the hull bodies' terms (docs/model.md §8): added mass inside the mass matrix with its velocity
    term at the relative twist, linear + quadratic damping, buoyancy and Froude-Krylov at ``r_B``."""
    nj, nb, n, nh = IC[0], IC[1], IC[6], IC[7]
    per_point = (flags & FLAG_CURRENT_FIELD) != 0
    uniform = (flags & FLAG_CURRENT_UNIFORM) != 0
    munk = (flags & FLAG_HULL_MUNK) != 0
    o_hj = _ic_offsets(nj, IC[5])[5] + nb
    g0, g1, g2 = F[1], F[2], F[3]
    rho = F[0]
    vr = np.empty(6)
    ab = np.empty(6)
    ucl = np.zeros(3)
    ucd = np.zeros(3)
    AJ = np.empty((6, n))
    w = np.empty(6)
    for hb in range(nh):
        k = IC[o_hj + hb]
        nc = _support(IC, k)
        o = o_h + HULL_SIZE * hb
        A = F[o:o + 36].reshape((6, 6))
        Dl = F[o + 36:o + 72].reshape((6, 6))
        Dq = F[o + 72:o + 78]
        rB0, rB1, rB2 = F[o + 78], F[o + 79], F[o + 80]
        B = F[o + 81]
        Vol = F[o + 82]
        w0, w1, w2 = V[k, 3], V[k, 4], V[k, 5]
        if uniform or per_point:       # the current at the hull's frame origin and its time derivative
            bc = 0 if uniform else nb + hb
            rc, rd = 0, 1
            for i in range(3):
                ucl[i] = oR[k, 0, i] * uc[bc, rc, 0] + oR[k, 1, i] * uc[bc, rc, 1] + oR[k, 2, i] * uc[bc, rc, 2]
                ucd[i] = oR[k, 0, i] * uc[bc, rd, 0] + oR[k, 1, i] * uc[bc, rd, 1] + oR[k, 2, i] * uc[bc, rd, 2]
        for i in range(3):
            vr[i] = V[k, i] - ucl[i]
            vr[3 + i] = V[k, 3 + i]
            ab[i] = Ab[k, i]
            ab[3 + i] = Ab[k, 3 + i]
        ab[0] += w1 * ucl[2] - w2 * ucl[1] - ucd[0]
        ab[1] += w2 * ucl[0] - w0 * ucl[2] - ucd[1]
        ab[2] += w0 * ucl[1] - w1 * ucl[0] - ucd[2]
        if flags & FLAG_ADDED_MASS:
            _add_JT_A_J(J, k, A, AJ, MA, nc)
            m = np.zeros(6)
            _added_mass_wrench(A, ab, vr, munk, w, m)
            _add_JT_w(J, k, w, hA, nc)
        if flags & FLAG_DRAG:            # w_D = -(D_l v_r + D_q |v_r| v_r)
            for i in range(6):
                s = 0.0
                for j in range(6):
                    s += Dl[i, j] * vr[j]
                w[i] = -(s + Dq[i] * abs(vr[i]) * vr[i])
            _add_JT_w(J, k, w, tD, nc)
        if flags & FLAG_BUOYANCY:        # f_B = R^T (B up) at r_B, up = -g / |g|
            gn = math.sqrt(g0 * g0 + g1 * g1 + g2 * g2)
            if gn > 0.0:
                fb0 = -B * (oR[k, 0, 0] * g0 + oR[k, 1, 0] * g1 + oR[k, 2, 0] * g2) / gn
                fb1 = -B * (oR[k, 0, 1] * g0 + oR[k, 1, 1] * g1 + oR[k, 2, 1] * g2) / gn
                fb2 = -B * (oR[k, 0, 2] * g0 + oR[k, 1, 2] * g1 + oR[k, 2, 2] * g2) / gn
                w[0], w[1], w[2] = fb0, fb1, fb2
                w[3] = rB1 * fb2 - rB2 * fb1
                w[4] = rB2 * fb0 - rB0 * fb2
                w[5] = rB0 * fb1 - rB1 * fb0
                _add_JT_w(J, k, w, GB, nc)
        if (flags & FLAG_FROUDE_KRYLOV) and (uniform or per_point):
            f0, f1, f2 = rho * Vol * ucd[0], rho * Vol * ucd[1], rho * Vol * ucd[2]
            w[0], w[1], w[2] = f0, f1, f2
            w[3] = rB1 * f2 - rB2 * f1
            w[4] = rB2 * f0 - rB0 * f2
            w[5] = rB0 * f1 - rB1 * f0
            _add_JT_w(J, k, w, tFK, nc)


@njit(cache=True)
def _cholesky_solve(Mt, rhs, out):
    """Solve ``Mt x = rhs`` in place by Cholesky (Mt symmetric); False if not positive definite."""
    n = rhs.shape[0]
    Lc = np.zeros((n, n))
    for j in range(n):
        s = Mt[j, j]
        for k in range(j):
            s -= Lc[j, k] * Lc[j, k]
        if not s > 0.0:
            return False
        d = math.sqrt(s)
        Lc[j, j] = d
        for i in range(j + 1, n):
            s = Mt[i, j]
            for k in range(j):
                s -= Lc[i, k] * Lc[j, k]
            Lc[i, j] = s / d
    for i in range(n):
        s = rhs[i]
        for k in range(i):
            s -= Lc[i, k] * out[k]
        out[i] = s / Lc[i, i]
    for i in range(n - 1, -1, -1):
        s = out[i]
        for k in range(i + 1, n):
            s -= Lc[k, i] * out[k]
        out[i] = s / Lc[i, i]
    return True


@njit(cache=True)
def xdot(x, u, Mu, nle, delta, F, IC, uc):
    """Tangent state derivative ``(v, v_dot, z_dot)`` of the plant (docs/model.md §2) and a status code.

    ``x = (q (nq), v (nv), z)``; ``Mu`` is CRBA's output (upper triangle is
    read), ``nle = C v + G``. With the motor flag, ``z`` holds the motor
    currents and ``u`` the voltages; without it, ``z`` is empty and ``u`` is the
    joint torque (clipped to ``u_max``). Actuator ``i`` drives velocity ``act_v[i]``.
    """
    nb, flags, nq, nu, n, nh = IC[1], IC[3], IC[4], IC[5], IC[6], IC[7]
    nj = IC[0]
    motors = (flags & FLAG_MOTORS) != 0
    nx = x.shape[0]
    nz = nx - nq - n
    out = np.empty(2 * n + nz)
    for i in range(nx):
        if not math.isfinite(x[i]):
            out[:] = np.nan
            return out, STATUS_BAD_STATE
    for i in range(nu):
        if not math.isfinite(u[i]):
            out[:] = np.nan
            return out, STATUS_BAD_INPUT
    for i in range(n):
        if not math.isfinite(delta[i]):
            out[:] = np.nan
            return out, STATUS_BAD_INPUT
    Mt = np.empty((n, n))
    for i in range(n):
        for j in range(i, n):
            Mt[i, j] = Mu[i, j]
            Mt[j, i] = Mu[i, j]
    rhs = np.empty(n)
    o_mot = _layout(nj, nb)[7]
    o_act = _ic_offsets(nj, nu)[4]
    for i in range(n):
        rhs[i] = -nle[i] - delta[i]
    for i in range(nu):
        j = IC[o_act + i]
        if motors:
            rhs[j] += F[o_mot + 3 * nu + i] * x[nq + n + i]          # tau = K_me I
        else:
            umax = F[o_mot + 4 * nu + i]
            rhs[j] += min(max(u[i], -umax), umax)
    if nb + nh > 0 and (flags & (FLAG_BUOYANCY | FLAG_ADDED_MASS | FLAG_DRAG)) != 0:
        MA, hA, tD, GB, wD, tFK = hydro_terms(x[:nq], x[nq:nq + n], F, IC, uc)
        for i in range(n):
            rhs[i] += GB[i] + tD[i] - hA[i] + tFK[i]
            for j in range(n):
                Mt[i, j] += MA[i, j]
    qdd = np.empty(n)
    if not _cholesky_solve(Mt, rhs, qdd):
        out[:] = np.nan
        return out, STATUS_NOT_PD
    for i in range(n):
        out[i] = x[nq + i]
        out[n + i] = qdd[i]
    if motors:
        for i in range(nu):
            out[2 * n + i] = dc_motor_current_rate(u[i], x[nq + n + i], x[nq + IC[o_act + i]], F[o_mot + i],
                                                   F[o_mot + nu + i], F[o_mot + 2 * nu + i],
                                                   F[o_mot + 4 * nu + i])
    for i in range(out.shape[0]):
        if not math.isfinite(out[i]):
            return out, STATUS_BAD_RESULT
    return out, STATUS_OK


@njit(cache=True)
def xdot_vehicle(x, u, s, Mu, nle, delta, F, IC, uc, Bv, tau, i_z):
    """:func:`xdot` of a floating vehicle's model whose vehicle actuation is ``B f`` on the free flyer's
    rows (docs/model.md §8): ``x = (q, v, z_arm, z_vehicle)``, ``u`` the arm's inputs, ``s`` (k,) the
    vehicle actuation's input of the held command (steady thrusts, or the applied body wrench), ``Bv``
    (6, k), ``tau`` the thrust time constants (nz_vehicle,: the thrusts are then the state, lagged by
    ``f' = (s - f) / tau``), ``i_z`` the index of the vehicle's first state in ``x``."""
    nzv = x.shape[0] - i_z
    k = Bv.shape[1]
    n = IC[6]
    d = delta.copy()
    for c in range(k):
        if not math.isfinite(s[c]):
            out = np.full(2 * n + x.shape[0] - IC[4] - n, np.nan)
            return out, STATUS_BAD_INPUT
    for r in range(6):
        acc = 0.0
        for c in range(k):
            acc += Bv[r, c] * (x[i_z + c] if nzv > 0 else s[c])
        d[r] -= acc                                  # Delta is on the left-hand side
    arm, status = xdot(x[:i_z], u, Mu, nle, d, F, IC, uc)
    na = arm.shape[0]
    out = np.empty(na + nzv)
    for i in range(na):
        out[i] = arm[i]
    for c in range(nzv):
        out[na + c] = (s[c] - x[i_z + c]) / tau[c]
        if not math.isfinite(out[na + c]) and status == STATUS_OK:
            status = STATUS_BAD_STATE if not math.isfinite(x[i_z + c]) else STATUS_BAD_RESULT
    return out, status


@njit(cache=True)
def frame_positions(Q, F, IC, joint, p_frame):
    """World positions (N, 3) of a point fixed in a joint frame, for N configurations (N, nq).

    ``joint`` is the 0-based carrying joint, ``p_frame`` (3,) the point in its frame
    (the end-effector frame's origin); one compiled loop instead of N Pinocchio calls.
    """
    N = Q.shape[0]
    out = np.empty((N, 3))
    zero = np.zeros(IC[6])
    for s in range(N):
        oR, op, J, V, Ab = _kin(Q[s], zero, F, IC)
        for i in range(3):
            out[s, i] = op[joint, i] + (oR[joint, i, 0] * p_frame[0] + oR[joint, i, 1] * p_frame[1]
                                        + oR[joint, i, 2] * p_frame[2])
    return out


# ----------------------------------------------------------------------------- compiled steps
# A run's buffers live in one float array ``W`` owned by its stepper (uvms_pin.plant.stepper):
# ``[x (nx) | stage state (nx) | k1..k4 (4 ndx) | |x| bounds (nx) | Delta (nv) | increment (ndx) | F | uc |
# D | H | Bv | tau | X]``: the plant's constants, the sampled disturbance ``D`` (2 steps + 3, nv) on the
# half-step grid and the held one ``H`` (steps + 1, nv) (0 rows: none), a vehicle's ``B`` (6, k) and thrust
# time constants, and the run's stored states ``X`` (steps + 1, nx). ``IC2`` is the plant's ``IC``, then the
# free flyers' velocity indices, then :data:`RUN_HEADER` integers that locate the parts.

#: Status of a step whose new state left its bounds: ``STATUS_OUT_OF_BOUNDS + i`` for entry i.
STATUS_OUT_OF_BOUNDS = 1000
#: Integers at the end of ``IC2``.
RUN_HEADER = 21


@njit(cache=True)
def run_views(IC2, W):
    """The parts of a run's buffer: ``(F, uc, D, H, X, Bv, tau, i_zv, lie, nx, ndx)`` (views, no copies)."""
    h = IC2.shape[0] - RUN_HEADER
    nx, ndx, oF, nF, o_uc = IC2[h], IC2[h + 1], IC2[h + 2], IC2[h + 3], IC2[h + 4]
    u0, u1, u2 = IC2[h + 5], IC2[h + 6], IC2[h + 7]
    oD, nD, oH, nH, oB, kB, oT, nT = IC2[h + 8], IC2[h + 9], IC2[h + 10], IC2[h + 11], IC2[h + 12], \
        IC2[h + 13], IC2[h + 14], IC2[h + 15]
    i_zv, oX, nX, nIC, nlie = IC2[h + 16], IC2[h + 17], IC2[h + 18], IC2[h + 19], IC2[h + 20]
    nv = IC2[6]
    F = W[oF:oF + nF]
    uc = W[o_uc:o_uc + u0 * u1 * u2].reshape((u0, u1, u2))
    D = W[oD:oD + nD * nv].reshape((nD, nv))
    H = W[oH:oH + nH * nv].reshape((nH, nv))
    Bv = W[oB:oB + 6 * kB].reshape((6, kB))
    tau = W[oT:oT + nT]
    X = W[oX:oX + nX * nx].reshape((nX, nx))
    lie = IC2[nIC:nIC + nlie]
    return F, uc, D, H, X, Bv, tau, i_zv, lie, nx, ndx


@njit(cache=True)
def stage_buffers(W, nx, ndx, n):
    """The step's parts at the head of a run's buffer: ``(x, stage state, offset of k1..k4, bounds, Delta,
    increment)``."""
    o_k = 2 * nx
    o_b = o_k + 4 * ndx
    return (W[0:nx], W[nx:2 * nx], o_k, W[o_b:o_b + nx], W[o_b + nx:o_b + nx + n],
            W[o_b + nx + n:o_b + nx + n + ndx])


@njit(cache=True)
def _stage_delta(d, D, H, row, k):
    n = d.shape[0]
    if D.shape[0] > 0 and H.shape[0] > 0:
        for i in range(n):
            d[i] = D[row, i] + H[k, i]
    elif D.shape[0] > 0:
        for i in range(n):
            d[i] = D[row, i]
    elif H.shape[0] > 0:
        for i in range(n):
            d[i] = H[k, i]
    else:
        for i in range(n):
            d[i] = 0.0


@njit(cache=True)
def _accept(x0, xs, bnd, X, row):
    """Store the candidate ``xs`` as the new state (and row ``row`` of X) if it is within its bounds."""
    nx = x0.shape[0]
    for i in range(nx):
        if not abs(xs[i]) <= bnd[i]:
            return STATUS_OUT_OF_BOUNDS + i
    for i in range(nx):
        x0[i] = xs[i]
        X[row, i] = xs[i]
    return STATUS_OK


@njit(cache=True)
def euler_stage(k, dt, u, Mu, nle, IC2, W):
    """The semi-implicit Euler step ``k`` (the arithmetic of
    :func:`uvms_pin.sim.integrators.semi_implicit_euler_step`): ``v+, z+`` from ``x``, then ``q+ = q + dt v+``."""
    F, uc, D, H, X, Bv, tau, i_zv, lie, nx, ndx = run_views(IC2, W)
    n = IC2[6]
    x0, xs, o_k, bnd, d, inc = stage_buffers(W, nx, ndx, n)
    _stage_delta(d, D, H, 2 * k, k)
    out, status = xdot(x0, u, Mu, nle, d, F, IC2, uc)
    if status:
        return status
    for i in range(nx):
        dx = dt * out[i]
        if i < n:
            dx = dt * (x0[i + n] + dt * out[i + n])
        xs[i] = x0[i] + dx
    return _accept(x0, xs, bnd, X, k + 1)


# ----------------------------------------------------------------------------- steps on the manifold
@njit(cache=True)
def integrate_config(q, dq, IC, out):
    """``q (+) dq`` (nq,) joint by joint, as ``pinocchio.integrate``: revolute and prismatic joints add,
    a continuous joint turns its ``(cos, sin)`` pair by ``dq``, a free flyer composes its placement with
    ``exp6(dq)`` (body twist ``[linear; angular]``); unit complex numbers and quaternions are renormalized
    to first order, ``z (3 - |z|^2) / 2``, as Pinocchio does. The tests compare with ``pinocchio.integrate``."""
    n, nu = IC[0], IC[5]
    o_kind, o_par, o_iq, o_iv, o_act, o_bj = _ic_offsets(n, nu)
    for j in range(n):
        kd = IC[o_kind + j]
        iq = IC[o_iq + j]
        iv = IC[o_iv + j]
        if kd == 0 or kd == 1:
            out[iq] = q[iq] + dq[iv]
        elif kd == 2:
            ca, sa = q[iq], q[iq + 1]
            co, so = math.cos(dq[iv]), math.sin(dq[iv])
            c, s = co * ca - so * sa, so * ca + co * sa
            f = 0.5 * (3.0 - (c * c + s * s))
            out[iq], out[iq + 1] = c * f, s * f
        else:
            _ff_integrate(q, dq, iq, iv, out)


@njit(cache=True)
def _ff_integrate(q, dq, iq, iv, out):
    v0, v1, v2 = dq[iv], dq[iv + 1], dq[iv + 2]
    w0, w1, w2 = dq[iv + 3], dq[iv + 4], dq[iv + 5]
    t2 = w0 * w0 + w1 * w1 + w2 * w2
    t = math.sqrt(t2)
    if t > 1e-4:
        ct, st = math.cos(t), math.sin(t)
        a_v = st / t                          # exp6: p = a_v v + a_w (w.v) w + a_x (w x v)
        a_w = (1.0 - a_v) / t2
        a_x = (1.0 - ct) / t2
        sh = math.sin(0.5 * t) / t            # the quaternion of exp3(w): (sh w, cos(t/2))
        ch = math.cos(0.5 * t)
    else:                                     # Taylor series, exact to double precision here
        a_v = 1.0 - t2 / 6.0 + t2 * t2 / 120.0
        a_w = 1.0 / 6.0 - t2 / 120.0
        a_x = 0.5 - t2 / 24.0 + t2 * t2 / 720.0
        sh = 0.5 - t2 / 48.0 + t2 * t2 / 3840.0
        ch = 1.0 - t2 / 8.0 + t2 * t2 / 384.0
    wv = w0 * v0 + w1 * v1 + w2 * v2
    p0 = a_v * v0 + a_w * wv * w0 + a_x * (w1 * v2 - w2 * v1)
    p1 = a_v * v1 + a_w * wv * w1 + a_x * (w2 * v0 - w0 * v2)
    p2 = a_v * v2 + a_w * wv * w2 + a_x * (w0 * v1 - w1 * v0)
    x, y, z, w = q[iq + 3], q[iq + 4], q[iq + 5], q[iq + 6]
    R = np.empty((3, 3))
    quat_to_matrix(x, y, z, w, R)
    for i in range(3):
        out[iq + i] = q[iq + i] + R[i, 0] * p0 + R[i, 1] * p1 + R[i, 2] * p2
    bx, by, bz, bw = sh * w0, sh * w1, sh * w2, ch          # q0 (x) q_exp (Hamilton product)
    nx_ = w * bx + x * bw + y * bz - z * by
    ny_ = w * by - x * bz + y * bw + z * bx
    nz_ = w * bz + x * by - y * bx + z * bw
    nw_ = w * bw - x * bx - y * by - z * bz
    f = 0.5 * (3.0 - (nx_ * nx_ + ny_ * ny_ + nz_ * nz_ + nw_ * nw_))
    out[iq + 3], out[iq + 4], out[iq + 5], out[iq + 6] = nx_ * f, ny_ * f, nz_ * f, nw_ * f


@njit(cache=True)
def dexp_inv_into(k, inc, i):
    """``k[i:i+6] <- k + 1/2 ad_inc k + 1/12 ad_inc^2 k`` (body twists ``[linear; angular]``, docs/model.md §8)."""
    a = np.empty(6)
    b = np.empty(6)
    for r in range(2):
        src = k[i:i + 6] if r == 0 else a
        dst = a if r == 0 else b
        l0, l1, l2, w0, w1, w2 = inc[i], inc[i + 1], inc[i + 2], inc[i + 3], inc[i + 4], inc[i + 5]
        b0, b1, b2, c0, c1, c2 = src[0], src[1], src[2], src[3], src[4], src[5]
        dst[0] = (w1 * b2 - w2 * b1) + (l1 * c2 - l2 * c1)
        dst[1] = (w2 * b0 - w0 * b2) + (l2 * c0 - l0 * c2)
        dst[2] = (w0 * b1 - w1 * b0) + (l0 * c1 - l1 * c0)
        dst[3] = w1 * c2 - w2 * c1
        dst[4] = w2 * c0 - w0 * c2
        dst[5] = w0 * c1 - w1 * c0
    for r in range(6):
        k[i + r] = k[i + r] + 0.5 * a[r] + b[r] / 12.0


@njit(cache=True)
def _step_state(x0, inc, IC, xs):
    """``xs = x0 (+) inc``: the configuration on its manifold, velocities and actuator states added."""
    nq, nv = IC[4], IC[6]
    integrate_config(x0[:nq], inc[:nv], IC, xs)
    for i in range(nq, x0.shape[0]):
        xs[i] = x0[i] + inc[i - nq + nv]


@njit(cache=True)
def rk4_stage(s, k, dt, u, Mu, nle, IC2, W, veh_in):
    """Stage ``s`` (0..3) of the RK4 step ``k``: the derivative ``k_s`` at the stage state, then the next
    stage state ``x (+) c dt k_s`` for the caller's Pinocchio calls; after stage 3 the new state
    ``x (+) dt/6 (k1 + 2 (k2 + k3) + k4)`` replaces ``x`` and is stored as row ``k + 1`` of ``X``.

    The arithmetic of :func:`uvms_pin.sim.integrators.rk4_step`, with ``(+)`` done by
    :func:`integrate_config`: on revolute and prismatic joints plain addition, so the step is
    ``rk4_step``'s bit for bit; RKMK4 on the free flyers (their stage twists corrected by ``dexp^-1`` of
    the stage increment, docs/model.md §8). A vehicle's actuation (``veh_in``: its kernel input of the
    held command, empty without one; ``B`` and the time constants in the run's buffer) as
    :func:`xdot_vehicle`. Returns a status (0: ok; the codes of :func:`xdot`;
    :data:`STATUS_OUT_OF_BOUNDS` + entry).
    """
    F, uc, D, H, X, Bv, tau, i_zv, lie, nx, ndx = run_views(IC2, W)
    n = IC2[6]
    x0, xs, o_k, bnd, d, inc = stage_buffers(W, nx, ndx, n)
    _stage_delta(d, D, H, 2 * k + (s + 1) // 2, k)
    if Bv.shape[1] > 0:
        out, status = xdot_vehicle(xs, u, veh_in, Mu, nle, d, F, IC2, uc, Bv, tau, i_zv)
    else:
        out, status = xdot(xs, u, Mu, nle, d, F, IC2, uc)
    if status:
        return status
    if s > 0:
        for i in lie:
            dexp_inv_into(out, inc, i)
    o = o_k + s * ndx
    for i in range(ndx):
        W[o + i] = out[i]
    if s < 3:
        c = 0.5 * dt if s < 2 else dt
        for i in range(ndx):
            inc[i] = c * out[i]
    else:
        c = dt / 6.0
        for i in range(ndx):
            inc[i] = c * (W[o_k + i] + 2.0 * (W[o_k + ndx + i] + W[o_k + 2 * ndx + i]) + W[o_k + 3 * ndx + i])
    _step_state(x0, inc, IC2, xs)
    if s < 3:
        return STATUS_OK
    return _accept(x0, xs, bnd, X, k + 1)
