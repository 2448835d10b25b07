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

import numba
import numpy as np
from numba import njit
from numba.core import cgutils, types
from numba.extending import intrinsic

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


@njit(cache=True, error_model="numpy")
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


#: The switches of a model that has everything (:func:`switches`): every branch compiled.
ALL_CODE = (True, True, True)


def switches(IC) -> tuple:
    """``(hull, ff, manifold)``: the compile-time switches of a model's kernels, from its ``IC``.

    Each is True where the model has hull bodies, free-flyer joints, a configuration that is not a vector
    space (``nq != nv``), and None where it has not. The kernels take them as trailing arguments (True by
    default) and numba leaves a branch on ``switch is not None`` out of the kernel it compiles for None:
    a fixed arm's run compiles neither the hull's nor the free flyers' nor the manifold's code, and a run
    only ever meets one set of switches. On a model with a part the switch is a run-time True, and the part
    still runs only where the integers say so (the arithmetic is the same either way).
    """
    IC = np.asarray(IC)
    n, nq, nv, nh = int(IC[0]), int(IC[4]), int(IC[6]), int(IC[7])
    kinds = IC[_IC_HEADER:_IC_HEADER + n]     # the joint kinds
    return (True if nh > 0 else None, True if bool(np.any(kinds == 3)) else None, True if nq != nv else None)


def compiled_entry(kernel, *args):
    """``kernel``'s compiled function for the types of ``args`` (``Dispatcher.compile``, from numba's cache
    when it is there), to be called without the dispatcher's per-call type resolution (~25 ns per
    argument); only ever with arguments of exactly these types (it does not check them). With
    ``NUMBA_DISABLE_JIT=1`` the kernel is a Python function and is returned as it is."""
    compile_for = getattr(kernel, "compile", None)
    if compile_for is None:
        return kernel
    return compile_for(tuple(numba.typeof(a) for a in args))


# ----------------------------------------------------------------------------- unowned views
@intrinsic
def _as_voidptr(typingctx, addr):
    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], cgutils.voidptr_t)
    return types.voidptr(addr), codegen


@njit(cache=True, error_model="numpy")
def unowned(a):
    """A view of the C-contiguous array ``a`` that numba does not reference-count (no meminfo).

    Every array a kernel passes to a helper or slices is reference-counted with an atomic increment and
    decrement; on the views of a run's buffer, which the caller keeps alive through the call, they are
    pure cost (about 15 % of a paper step).

    Only on a kernel's own arguments (its caller holds them for the whole call), and only for views that
    do not outlive that call: numba frees a local array after its last use, so an unowned view of an
    array the kernel allocates would dangle.
    """
    if not a.flags.c_contiguous:
        raise ValueError("unowned: the array is not C-contiguous")
    return numba.carray(_as_voidptr(a.ctypes.data), a.shape, a.dtype)


# ----------------------------------------------------------------------------- small algebra
#: Offsets of the integer arrays in ``IC``.
_IC_HEADER = 8


@njit(cache=True, error_model="numpy")
def _ic_offsets(n, nu):
    o_kind = _IC_HEADER
    o_par = o_kind + n
    o_iq = o_par + n
    o_iv = o_iq + n
    o_act = o_iv + n
    o_bj = o_act + nu
    return o_kind, o_par, o_iq, o_iv, o_act, o_bj


@njit(cache=True, error_model="numpy")
def quat_rows(x, y, z, w):
    """The rotation matrix of a unit quaternion (x, y, z, w) (Pinocchio's order), row-major as 9 floats."""
    return (1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - z * w), 2.0 * (x * z + y * w),
            2.0 * (x * y + z * w), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - x * w),
            2.0 * (x * z - y * w), 2.0 * (y * z + x * w), 1.0 - 2.0 * (x * x + y * y))


@njit(cache=True, error_model="numpy")
def _rot_into(a0, a1, a2, c, s, S, o):
    """Rodrigues: ``S[o:o+9]`` (row-major) = rotation about unit axis a by the angle whose cosine and sine
    are (c, s)."""
    C = 1.0 - c
    S[o] = c + a0 * a0 * C
    S[o + 1] = a0 * a1 * C - a2 * s
    S[o + 2] = a0 * a2 * C + a1 * s
    S[o + 3] = a1 * a0 * C + a2 * s
    S[o + 4] = c + a1 * a1 * C
    S[o + 5] = a1 * a2 * C - a0 * s
    S[o + 6] = a2 * a0 * C - a1 * s
    S[o + 7] = a2 * a1 * C + a0 * s
    S[o + 8] = c + a2 * a2 * C


@njit(cache=True, error_model="numpy")
def _act_inv_into(S, r, pr, src, ss, dst, ds):
    """Motion ``m = (nu, w)`` of the parent frame seen in the child frame placed at (R, p):
    ``w' = R^T w``, ``nu' = R^T (nu + w x p)`` (Pinocchio's ``SE3.actInv`` on a Motion).

    All in the workspace ``S``: R row-major at ``r``, p at ``pr``, m's entries at ``src + i ss``, the
    result's at ``dst + i ds`` (the two do not overlap)."""
    w0, w1, w2 = S[src + 3 * ss], S[src + 4 * ss], S[src + 5 * ss]
    p0, p1, p2 = S[pr], S[pr + 1], S[pr + 2]
    n0 = S[src] + w1 * p2 - w2 * p1
    n1 = S[src + ss] + w2 * p0 - w0 * p2
    n2 = S[src + 2 * ss] + w0 * p1 - w1 * p0
    for i in range(3):
        S[dst + i * ds] = S[r + i] * n0 + S[r + 3 + i] * n1 + S[r + 6 + i] * n2
        S[dst + (3 + i) * ds] = S[r + i] * w0 + S[r + 3 + i] * w1 + S[r + 6 + i] * w2


# ----------------------------------------------------------------------------- the workspace
# The kernels below work in one float array ``S`` (a run's buffer, or one allocated by the public
# wrappers), from an offset ``o``: no array is allocated or reshaped on the hot path. Its parts, for n
# joints, nv velocities and nb strip bodies, are those of :func:`ws_offsets`, in this order:
# kinematics ``oR (n, 3, 3) | op (n, 3) | J (n, 6, nv) | V (n, 6) | Ab (n, 6) | scratch (21)``, the
# hydrodynamic sums ``M_A (nv, nv) | h_A | tau_D | G_B | tau_FK (nv each) | wrenches (nb, 6) | A J (6, nv)
# | 6-vectors (5 x 6)``, then the solve ``M + M_A (nv, nv) | rhs (nv) | Delta (nv)``; all row-major.

@njit(cache=True, error_model="numpy")
def ws_offsets(IC, o):
    """Offsets in the workspace from ``o``: ``(oR, op, J, V, Ab, scratch, M_A, h_A, tau_D, G_B, tau_FK,
    wrenches, A J, vectors, M + M_A, rhs, Delta, end)``."""
    n, nb, nv = IC[0], IC[1], IC[6]
    oR = o
    op = oR + 9 * n
    oJ = op + 3 * n
    oV = oJ + 6 * n * nv
    oA = oV + 6 * n
    oT = oA + 6 * n
    oMA = oT + 21
    ohA = oMA + nv * nv
    otD = ohA + nv
    oGB = otD + nv
    oFK = oGB + nv
    owD = oFK + nv
    oAJ = owD + 6 * nb
    ovec = oAJ + 6 * nv
    oMt = ovec + 30
    orhs = oMt + nv * nv
    odl = orhs + nv
    return oR, op, oJ, oV, oA, oT, oMA, ohA, otD, oGB, oFK, owD, oAJ, ovec, oMt, orhs, odl, odl + nv


def ws_size(IC) -> int:
    """Floats of the workspace of a model's packed integers ``IC``."""
    return int(ws_offsets(np.asarray(IC, np.int64), 0)[-1])


@njit(cache=True, error_model="numpy")
def kinematics_into(q, v, F, IC, S, o, ff=True):
    """Forward kinematics of a tree of 1-DoF joints (and free flyers) with local twists, bias
    accelerations and Jacobians, into the workspace ``S`` at ``o`` (:func:`ws_offsets`):

    - ``oR`` (n, 3, 3) joint-frame rotations in the base frame, ``op`` (n, 3) their origins;
    - ``J`` (n, 6, nv) LOCAL joint Jacobians (``v_k = J[k] @ v``; a free flyer's motion subspace is I6);
    - ``V`` (n, 6) LOCAL twists; ``Ab`` (n, 6) LOCAL spatial bias accelerations ``dJ[k]/dt @ v`` (q'' = 0).

    An empty ``v`` (size 0): the placements ``oR``, ``op`` only (the same arithmetic). ``ff``: the
    free flyers' switch of :func:`switches` (None: the model has none, and their code is not compiled).
    """
    n, nu, nv = IC[0], IC[5], IC[6]
    o_axis, o_R0, o_p0 = _layout(n, IC[1])[:3]
    o_kind, o_par, o_iq, o_iv, o_act, o_bj = _ic_offsets(n, nu)
    oR, op, oJ, oV, oA, oT = ws_offsets(IC, o)[:6]
    rj, rr, pr = oT, oT + 9, oT + 18
    motion = v.shape[0] > 0
    one = nv // nv       # 1 as a run-time value: numba compiles a callee again for each constant argument
    if motion:
        for i in range(oJ, oV):
            S[i] = 0.0
    for k in range(n):
        a0, a1, a2 = F[o_axis + 3 * k], F[o_axis + 3 * k + 1], F[o_axis + 3 * k + 2]
        kd = IC[o_kind + k]
        iq = IC[o_iq + k]
        iv = IC[o_iv + k]
        b = o_R0 + 9 * k
        bp = o_p0 + 3 * k
        if ff is not None and kd == 3:
            Rq = quat_rows(q[iq + 3], q[iq + 4], q[iq + 5], q[iq + 6])
            for i in range(3):
                for j in range(3):
                    S[rr + 3 * i + j] = F[b + 3 * i] * Rq[j] + F[b + 3 * i + 1] * Rq[3 + j] + F[b + 3 * i + 2] * Rq[6 + j]
                S[pr + i] = F[bp + i] + F[b + 3 * i] * q[iq] + F[b + 3 * i + 1] * q[iq + 1] + F[b + 3 * i + 2] * q[iq + 2]
        elif kd != 1:
            if kd == 0:
                _rot_into(a0, a1, a2, math.cos(q[iq]), math.sin(q[iq]), S, rj)
            else:
                _rot_into(a0, a1, a2, q[iq], q[iq + 1], S, rj)
            for i in range(3):
                for j in range(3):
                    S[rr + 3 * i + j] = (F[b + 3 * i] * S[rj + j] + F[b + 3 * i + 1] * S[rj + 3 + j]
                                         + F[b + 3 * i + 2] * S[rj + 6 + j])
                S[pr + i] = F[bp + i]
        else:
            for i in range(3):
                for j in range(3):
                    S[rr + 3 * i + j] = F[b + 3 * i + j]
                S[pr + i] = F[bp + i] + (F[b + 3 * i] * a0 + F[b + 3 * i + 1] * a1 + F[b + 3 * i + 2] * a2) * q[iq]
        p = IC[o_par + k]
        ck = oR + 9 * k
        vk = oV + 6 * k
        ak = oA + 6 * k
        if p < 0:
            for i in range(3):
                for j in range(3):
                    S[ck + 3 * i + j] = S[rr + 3 * i + j]
                S[op + 3 * k + i] = S[pr + i]
            if not motion:
                continue
            for i in range(6):
                S[vk + i] = 0.0
                S[ak + i] = 0.0
        else:
            cp = oR + 9 * p
            for i in range(3):
                for j in range(3):
                    S[ck + 3 * i + j] = (S[cp + 3 * i] * S[rr + j] + S[cp + 3 * i + 1] * S[rr + 3 + j]
                                         + S[cp + 3 * i + 2] * S[rr + 6 + j])
                S[op + 3 * k + i] = S[op + 3 * p + i] + (S[cp + 3 * i] * S[pr] + S[cp + 3 * i + 1] * S[pr + 1]
                                                         + S[cp + 3 * i + 2] * S[pr + 2])
            if not motion:
                continue
            for c in range(iv):
                _act_inv_into(S, rr, pr, oJ + 6 * p * nv + c, nv, oJ + 6 * k * nv + c, nv)
            _act_inv_into(S, rr, pr, oV + 6 * p, one, vk, one)
            _act_inv_into(S, rr, pr, oA + 6 * p, one, ak, one)
        # motion subspace S_k and joint velocity vJ = S_k v_k
        jk = oJ + 6 * k * nv
        vJ0 = vJ1 = vJ2 = vJ3 = vJ4 = vJ5 = 0.0
        if ff is not None and kd == 3:
            for i in range(6):
                S[jk + i * nv + iv + i] = 1.0
            vJ0, vJ1, vJ2 = v[iv], v[iv + 1], v[iv + 2]
            vJ3, vJ4, vJ5 = v[iv + 3], v[iv + 4], v[iv + 5]
        elif kd != 1:
            S[jk + 3 * nv + iv] = a0
            S[jk + 4 * nv + iv] = a1
            S[jk + 5 * nv + iv] = a2
            vJ3, vJ4, vJ5 = a0 * v[iv], a1 * v[iv], a2 * v[iv]
        else:
            S[jk + iv] = a0
            S[jk + nv + iv] = a1
            S[jk + 2 * nv + iv] = a2
            vJ0, vJ1, vJ2 = a0 * v[iv], a1 * v[iv], a2 * v[iv]
        S[vk] += vJ0
        S[vk + 1] += vJ1
        S[vk + 2] += vJ2
        S[vk + 3] += vJ3
        S[vk + 4] += vJ4
        S[vk + 5] += vJ5
        # a_k += v_k x vJ  (motion cross product: [w x nu2 + nu x w2 ; w x w2])
        nu0, nu1, nu2, w0, w1, w2 = S[vk], S[vk + 1], S[vk + 2], S[vk + 3], S[vk + 4], S[vk + 5]
        S[ak] += w1 * vJ2 - w2 * vJ1 + nu1 * vJ5 - nu2 * vJ4
        S[ak + 1] += w2 * vJ0 - w0 * vJ2 + nu2 * vJ3 - nu0 * vJ5
        S[ak + 2] += w0 * vJ1 - w1 * vJ0 + nu0 * vJ4 - nu1 * vJ3
        S[ak + 3] += w1 * vJ5 - w2 * vJ4
        S[ak + 4] += w2 * vJ3 - w0 * vJ5
        S[ak + 5] += w0 * vJ4 - w1 * vJ3


@njit(cache=True, error_model="numpy")
def _body_joints(IC):
    n, nb, nu = IC[0], IC[1], IC[5]
    o_bj = _ic_offsets(n, nu)[5]
    return IC[o_bj:o_bj + nb]


@njit(cache=True, error_model="numpy")
def strip_points_world(q, F, IC, ff=True):
    """World positions (nb, N + 1, 3) of every strip midpoint and (last row) every body centre (``ff``: as
    :func:`kinematics_into`)."""
    n, nb, N = IC[0], IC[1], IC[2]
    o_axis, o_R0, o_p0, o_c, o_e, o_prm, o_A, o_mot = _layout(n, nb)
    o = IC.shape[0] - IC.shape[0]   # 0 as a run-time value: one compiled copy of the callees
    offs = ws_offsets(IC, o)
    S = np.empty(offs[6])
    kinematics_into(q, q[:0], F, IC, S, o, ff)
    bj = _body_joints(IC)
    out = np.empty((nb, N + 1, 3))
    for b in range(nb):
        k = bj[b]
        ck = offs[0] + 9 * k
        pk = offs[1] + 3 * k
        L = F[o_prm + 8 * b]
        for s in range(N + 1):
            sk = (-0.5 * L + (s + 0.5) * L / N) if s < N else 0.0
            for i in range(3):
                pl = F[o_c + 3 * b + i] + sk * F[o_e + 3 * b + i]
                out[b, s, i] = pl
            x0, x1, x2 = out[b, s, 0], out[b, s, 1], out[b, s, 2]
            for i in range(3):
                out[b, s, i] = S[pk + i] + S[ck + 3 * i] * x0 + S[ck + 3 * i + 1] * x1 + S[ck + 3 * i + 2] * x2
    return out


@njit(cache=True, inline="always", error_model="numpy")
def _support(IC, k):
    """``(nc, eye)`` of joint ``k``'s Jacobian: only its ``nc`` leading columns can be non-zero (its own
    velocity indices end there, and a joint's ancestors all have smaller ones, Pinocchio's order); ``eye``
    is the first velocity index of a free flyer on the root, whose Jacobian is exactly ``[0 | I6]``
    (the kinematics writes ones and zeros), else -1."""
    n, nu = IC[0], IC[5]
    o_kind, o_par, o_iq, o_iv, o_act, o_bj = _ic_offsets(n, nu)
    iv = IC[o_iv + k]
    ff = IC[o_kind + k] == 3
    return iv + (6 if ff else 1), (iv if ff and IC[o_par + k] < 0 else -1)


@njit(cache=True, error_model="numpy")
def _add_JT_w(S, oJ, nv, k, w, out, nc, eye):
    """``S[out:] += J[k]^T S[w:w+6]``: the generalized force of a wrench on body k (docs/model.md §2.1).

    Only the first ``nc`` columns of ``J[k]`` can be non-zero (:func:`_support`); the others add exact zeros.
    ``eye >= 0``: ``J[k] = [0 | I6]`` from column ``eye``, and the sum is the wrench itself. That is the
    same number, bit for bit: every other product is a zero, and a sum that starts at +0.0 is never -0.0
    (round-to-nearest), so adding a zero leaves it unchanged (see :func:`_added_mass_wrench`).
    """
    if eye >= 0:
        for r in range(6):
            S[out + eye + r] += S[w + r]
        return
    jk = oJ + 6 * k * nv
    for r in range(nc):
        s = 0.0
        for i in range(6):
            s += S[jk + i * nv + r] * S[w + i]
        S[out + r] += s


@njit(cache=True, error_model="numpy")
def _add_JT_A_J(S, oJ, nv, k, F, a, aj, ma, nc, eye):
    """``M_A += J[k]^T A J[k]`` (``A`` (6, 6) at ``F[a:]``, ``A J`` (6, nv) scratch at ``S[aj:]``, ``M_A``
    (nv, nv) at ``S[ma:]``): a body's added mass in joint space (2.1e), over the first ``nc`` columns;
    ``eye >= 0``: ``A`` itself from row and column ``eye`` (as :func:`_add_JT_w`, bit for bit)."""
    if eye >= 0:
        for r in range(6):
            for c in range(6):
                S[ma + (eye + r) * nv + eye + c] += F[a + 6 * r + c]
        return
    jk = oJ + 6 * k * nv
    for i in range(6):
        ai = aj + i * nv
        for c in range(nc):
            S[ai + c] = 0.0
        for j in range(6):
            aij = F[a + 6 * i + j]
            if aij != 0.0:       # an exact zero of A adds nothing (see _added_mass_wrench)
                jj = jk + j * nv
                for c in range(nc):
                    S[ai + c] += aij * S[jj + c]
    a0, a1, a2, a3, a4, a5 = aj, aj + nv, aj + 2 * nv, aj + 3 * nv, aj + 4 * nv, aj + 5 * nv
    for r in range(nc):          # column r of J in registers, the sum over its rows in order
        j0, j1, j2 = S[jk + r], S[jk + nv + r], S[jk + 2 * nv + r]
        j3, j4, j5 = S[jk + 3 * nv + r], S[jk + 4 * nv + r], S[jk + 5 * nv + r]
        mr = ma + r * nv
        for c in range(nc):
            s = 0.0
            s += j0 * S[a0 + c]
            s += j1 * S[a1 + c]
            s += j2 * S[a2 + c]
            s += j3 * S[a3 + c]
            s += j4 * S[a4 + c]
            s += j5 * S[a5 + c]
            S[mr + c] += s


@njit(cache=True, error_model="numpy")
def _added_mass_wrench(F, a, S, ab, vr, munk, h, m):
    """``h = A a_r (+ v_r x* (A v_r))``, ``m = A v_r``: a body's added-mass velocity wrench (2.1g); ``A`` at
    ``F[a:]``, the 6-vectors ``a_r, v_r, h, m`` at their offsets in ``S``.

    The products skip the exact zeros of ``A`` (most of a link's entries): a sum that starts at +0.0 is
    never -0.0 (round-to-nearest), so adding a zero product leaves it unchanged, bit for bit, as long as
    the other factor is finite."""
    for i in range(6):
        sa = 0.0
        sv = 0.0
        for j in range(6):
            aij = F[a + 6 * i + j]
            if aij != 0.0:
                sa += aij * S[ab + j]
                sv += aij * S[vr + j]
        S[h + i] = sa
        S[m + i] = sv
    if munk:
        r0, r1, r2, rw0, rw1, rw2 = S[vr], S[vr + 1], S[vr + 2], S[vr + 3], S[vr + 4], S[vr + 5]
        m0, m1, m2, m3, m4, m5 = S[m], S[m + 1], S[m + 2], S[m + 3], S[m + 4], S[m + 5]
        S[h] += rw1 * m2 - rw2 * m1
        S[h + 1] += rw2 * m0 - rw0 * m2
        S[h + 2] += rw0 * m1 - rw1 * m0
        S[h + 3] += rw1 * m5 - rw2 * m4 + r1 * m2 - r2 * m1
        S[h + 4] += rw2 * m3 - rw0 * m5 + r2 * m0 - r0 * m2
        S[h + 5] += rw0 * m4 - rw1 * m3 + r0 * m1 - r1 * m0


@njit(cache=True, inline="always", error_model="numpy")
def _rt(S, ck, x, y, z):
    """``R^T (x, y, z)`` (3 floats): a world vector in the frame whose rotation ``R`` is at ``S[ck:ck+9]``
    (row-major)."""
    return (S[ck] * x + S[ck + 3] * y + S[ck + 6] * z, S[ck + 1] * x + S[ck + 4] * y + S[ck + 7] * z,
            S[ck + 2] * x + S[ck + 5] * y + S[ck + 8] * z)


@njit(cache=True, error_model="numpy")
def _in_frame(S, ck, uc, b, r):
    """``R^T uc[b, r]`` (3 floats): a world vector of the current buffer in the frame at ``S[ck:]`` (:func:`_rt`)."""
    return _rt(S, ck, uc[b, r, 0], uc[b, r, 1], uc[b, r, 2])


@njit(cache=True, error_model="numpy")
def _put_wrench(S, w, f0, f1, f2, r0, r1, r2):
    """``S[w:w+6] = (f, r x f)``: the wrench of a force f applied at the point r."""
    S[w], S[w + 1], S[w + 2] = f0, f1, f2
    S[w + 3] = r1 * f2 - r2 * f1
    S[w + 4] = r2 * f0 - r0 * f2
    S[w + 5] = r0 * f1 - r1 * f0


@njit(cache=True, error_model="numpy")
def hydro_into(q, v, F, IC, uc, S, o, hull=True, ff=True):
    """The hydrodynamic sums into the workspace ``S`` at ``o`` (:func:`ws_offsets`): ``M_A (nv, nv), h_A,
    tau_D, G_B, tau_FK`` (nv each) and the strip bodies' drag wrenches (nb, 6), after the kinematics.

    docs/model.md §2.1: in a current, the added-mass bias acceleration is
    ``a + [w x u_c,i - R^T du_c/dt ; 0]`` (the current's body-frame components
    turn with the link) and the Froude-Krylov force ``rho V R^T du_c/dt`` acts
    at the centre; both vanish in still water. ``hull``, ``ff``: the switches of :func:`switches`.
    """
    nj, nb, N, flags, nu, n, nh = IC[0], IC[1], IC[2], IC[3], IC[5], IC[6], IC[7]
    o_axis, o_R0, o_p0, o_c, o_e, o_prm, o_A, o_mot = _layout(nj, nb)
    o_bj = _ic_offsets(nj, nu)[5]
    oR, op, oJ, oV, oA, oT, oMA, ohA, otD, oGB, oFK, owD, oAJ, ovec = ws_offsets(IC, o)[:14]
    kinematics_into(q, v, F, IC, S, o, ff)
    for i in range(oMA, oAJ):
        S[i] = 0.0
    vr, ab, h, m, w = ovec, ovec + 6, ovec + 12, ovec + 18, ovec + 24
    rho = F[0]
    g0, g1, g2 = F[1], F[2], F[3]
    per_point = (flags & FLAG_CURRENT_FIELD) != 0
    uniform = (flags & FLAG_CURRENT_UNIFORM) != 0
    current = per_point or uniform
    munk = (flags & FLAG_ADDED_MASS) != 0   # True where it is used (a run-time value, as in _hull_into)
    for b in range(nb):
        k = IC[o_bj + b]
        nc, eye = _support(IC, k)
        pb = o_prm + 8 * b
        L, D, Vol, Cdn, Cdt = F[pb], F[pb + 1], F[pb + 2], F[pb + 3], F[pb + 4]
        dn, dt, ds = F[pb + 5], F[pb + 6], F[pb + 7]
        c0, c1, c2 = F[o_c + 3 * b], F[o_c + 3 * b + 1], F[o_c + 3 * b + 2]
        e0, e1, e2 = F[o_e + 3 * b], F[o_e + 3 * b + 1], F[o_e + 3 * b + 2]
        vk = oV + 6 * k
        ck = oR + 9 * k                   # oR[k, r, i] = S[ck + 3 r + i]
        nu0, nu1, nu2, w0, w1, w2 = S[vk], S[vk + 1], S[vk + 2], S[vk + 3], S[vk + 4], S[vk + 5]
        # ---- the current at the centre and its time derivative, in frame k: R^T u_c, R^T du_c/dt
        ul0 = ul1 = ul2 = ud0 = ud1 = ud2 = 0.0
        if current:
            rc, rd, bc = (N, N + 1, b) if per_point else (0, 1, 0)
            ul0, ul1, ul2 = _in_frame(S, ck, uc, bc, rc)
            ud0, ud1, ud2 = _in_frame(S, ck, uc, bc, rd)
        # ---- added mass: M_A += J^T A J ; h_A += J^T (A a_r + v_r x* (A v_r))   (2.1d)
        if flags & FLAG_ADDED_MASS:
            a = o_A + 36 * b
            S[vr], S[vr + 1], S[vr + 2] = nu0 - ul0, nu1 - ul1, nu2 - ul2
            S[vr + 3], S[vr + 4], S[vr + 5] = w0, w1, w2
            for i in range(6):
                S[ab + i] = S[oA + 6 * k + i]
            if current:          # a_r = a + [w x u_c,i - R^T du_c/dt ; 0]
                S[ab] += w1 * ul2 - w2 * ul1 - ud0
                S[ab + 1] += w2 * ul0 - w0 * ul2 - ud1
                S[ab + 2] += w0 * ul1 - w1 * ul0 - ud2
            _add_JT_A_J(S, oJ, n, k, F, a, oAJ, oMA, nc, eye)
            _added_mass_wrench(F, a, S, ab, vr, munk, h, m)
            _add_JT_w(S, oJ, n, k, h, ohA, nc, eye)
        # ---- buoyancy: f = R^T (-rho V g) at c
        if flags & FLAG_BUOYANCY:
            t0, t1, t2 = _rt(S, ck, g0, g1, g2)
            fb0, fb1, fb2 = -rho * Vol * t0, -rho * Vol * t1, -rho * Vol * t2
            _put_wrench(S, w, fb0, fb1, fb2, c0, c1, c2)
            _add_JT_w(S, oJ, n, k, w, oGB, nc, eye)
        # ---- Froude-Krylov: the pressure gradient of an accelerating flow, rho V R^T du_c/dt at c   (2.1h)
        if current and (flags & FLAG_FROUDE_KRYLOV):
            _put_wrench(S, w, rho * Vol * ud0, rho * Vol * ud1, rho * Vol * ud2, c0, c1, c2)
            _add_JT_w(S, oJ, n, k, w, oFK, nc, eye)
        # ---- strip drag on the velocity relative to the current (uniform: the centre's, R^T u_c)
        if flags & FLAG_DRAG:
            kn = 0.5 * rho * Cdn * D
            kt = 0.5 * rho * Cdt * math.pi * D
            us0, us1, us2 = (ul0, ul1, ul2) if uniform and not per_point else (0.0, 0.0, 0.0)
            s0 = s1 = s2 = s3 = s4 = s5 = 0.0
            for sidx in range(N):
                sk = -0.5 * L + (sidx + 0.5) * ds
                p0_ = c0 + sk * e0
                p1_ = c1 + sk * e1
                p2_ = c2 + sk * e2
                if per_point:
                    us0, us1, us2 = _in_frame(S, ck, uc, b, sidx)
                u0 = nu0 + w1 * p2_ - w2 * p1_ - us0
                u1 = nu1 + w2 * p0_ - w0 * p2_ - us1
                u2 = nu2 + w0 * p1_ - w1 * p0_ - us2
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
                s0 += fx
                s1 += fy
                s2 += fz
                s3 += p1_ * fz - p2_ * fy
                s4 += p2_ * fx - p0_ * fz
                s5 += p0_ * fy - p1_ * fx
            S[w], S[w + 1], S[w + 2], S[w + 3], S[w + 4], S[w + 5] = s0, s1, s2, s3, s4, s5
            for i in range(6):
                S[owD + 6 * b + i] = S[w + i]
            _add_JT_w(S, oJ, n, k, w, otD, nc, eye)
    if hull is not None and nh > 0:
        _hull_into(S, o, F, IC, uc, flags, o_mot + 6 * nu)
    for r in range(n):
        for c in range(r):
            mm = 0.5 * (S[oMA + r * n + c] + S[oMA + c * n + r])
            S[oMA + r * n + c] = mm
            S[oMA + c * n + r] = mm


def hydro_terms(q, v, F, IC, uc, S=None, sw=ALL_CODE):
    """``M_A (nv, nv), h_A (nv,), tau_D (nv,), G_B (nv,)``, drag wrenches (nb, 6), ``tau_FK (nv,)``:
    :func:`hydro_into` in the workspace ``S`` (a new one if None), the results copied out (``sw``: the
    model's :func:`switches`)."""
    IC = np.asarray(IC)
    n, nb = int(IC[6]), int(IC[1])
    offs = ws_offsets(IC, 0)
    S = np.empty(offs[-1]) if S is None else S
    hydro_into(q, v, F, IC, uc, S, 0, sw[0], sw[1])
    oMA, ohA, otD, oGB, oFK, owD, oAJ = offs[6:13]
    return (S[oMA:ohA].reshape(n, n).copy(), S[ohA:otD].copy(), S[otD:oGB].copy(), S[oGB:oFK].copy(),
            S[owD:oAJ].reshape(nb, 6).copy(), S[oFK:owD].copy())


@njit(cache=True, error_model="numpy")
def _hull_into(S, o, F, IC, uc, flags, o_h):
    """Add the hull bodies' terms (docs/model.md §8) to the workspace's sums: added mass inside the mass
    matrix with its velocity term at the relative twist, linear + quadratic damping, buoyancy and
    Froude-Krylov at ``r_B``."""
    nj, nb, n, nh = IC[0], IC[1], IC[6], IC[7]
    per_point = (flags & FLAG_CURRENT_FIELD) != 0
    uniform = (flags & FLAG_CURRENT_UNIFORM) != 0
    munk = (flags & FLAG_HULL_MUNK) != 0
    o_hj = _ic_offsets(nj, IC[5])[5] + nb
    oR, op, oJ, oV, oA, oT, oMA, ohA, otD, oGB, oFK, owD, oAJ, ovec = ws_offsets(IC, o)[:14]
    vr, ab, m, w = ovec, ovec + 6, ovec + 18, ovec + 24
    g0, g1, g2 = F[1], F[2], F[3]
    rho = F[0]
    for hb in range(nh):
        k = IC[o_hj + hb]
        nc, eye = _support(IC, k)
        oh = o_h + HULL_SIZE * hb
        rB0, rB1, rB2 = F[oh + 78], F[oh + 79], F[oh + 80]
        B = F[oh + 81]
        Vol = F[oh + 82]
        vk = oV + 6 * k
        ck = oR + 9 * k
        w0, w1, w2 = S[vk + 3], S[vk + 4], S[vk + 5]
        ul0 = ul1 = ul2 = ud0 = ud1 = ud2 = 0.0
        if uniform or per_point:       # the current at the hull's frame origin and its time derivative
            bc = 0 if uniform else nb + hb
            ul0, ul1, ul2 = _in_frame(S, ck, uc, bc, 0)
            ud0, ud1, ud2 = _in_frame(S, ck, uc, bc, 1)
        S[vr], S[vr + 1], S[vr + 2] = S[vk] - ul0, S[vk + 1] - ul1, S[vk + 2] - ul2
        S[vr + 3], S[vr + 4], S[vr + 5] = w0, w1, w2
        for i in range(6):
            S[ab + i] = S[oA + 6 * k + i]
        S[ab] += w1 * ul2 - w2 * ul1 - ud0
        S[ab + 1] += w2 * ul0 - w0 * ul2 - ud1
        S[ab + 2] += w0 * ul1 - w1 * ul0 - ud2
        if flags & FLAG_ADDED_MASS:
            _add_JT_A_J(S, oJ, n, k, F, oh, oAJ, oMA, nc, eye)
            _added_mass_wrench(F, oh, S, ab, vr, munk, w, m)
            _add_JT_w(S, oJ, n, k, w, ohA, nc, eye)
        if flags & FLAG_DRAG:            # w_D = -(D_l v_r + D_q |v_r| v_r)
            for i in range(6):
                s = 0.0
                for j in range(6):
                    s += F[oh + 36 + 6 * i + j] * S[vr + j]
                S[w + i] = -(s + F[oh + 72 + i] * abs(S[vr + i]) * S[vr + i])
            _add_JT_w(S, oJ, n, k, w, otD, nc, eye)
        if flags & FLAG_BUOYANCY:        # f_B = R^T (B up) at r_B, up = -g / |g|
            gn = math.sqrt(g0 * g0 + g1 * g1 + g2 * g2)
            if gn > 0.0:
                t0, t1, t2 = _rt(S, ck, g0, g1, g2)
                fb0, fb1, fb2 = -B * t0 / gn, -B * t1 / gn, -B * t2 / gn
                _put_wrench(S, w, fb0, fb1, fb2, rB0, rB1, rB2)
                _add_JT_w(S, oJ, n, k, w, oGB, nc, eye)
        if (flags & FLAG_FROUDE_KRYLOV) and (uniform or per_point):
            _put_wrench(S, w, rho * Vol * ud0, rho * Vol * ud1, rho * Vol * ud2, rB0, rB1, rB2)
            _add_JT_w(S, oJ, n, k, w, oFK, nc, eye)


@njit(cache=True, error_model="numpy")
def _cholesky_solve_into(S, oM, orhs, n, out, oq):
    """Solve ``M x = rhs`` by Cholesky, ``M`` (n, n) symmetric at ``S[oM:]`` (overwritten by its factor),
    ``rhs`` at ``S[orhs:]``, ``x`` into ``out[oq:oq+n]``; False if ``M`` is not positive definite."""
    for j in range(n):
        s = S[oM + j * n + j]
        for k in range(j):
            s -= S[oM + j * n + k] * S[oM + j * n + k]
        if not s > 0.0:
            return False
        d = math.sqrt(s)
        S[oM + j * n + j] = d
        for i in range(j + 1, n):
            s = S[oM + i * n + j]
            for k in range(j):
                s -= S[oM + i * n + k] * S[oM + j * n + k]
            S[oM + i * n + j] = s / d
    for i in range(n):
        s = S[orhs + i]
        for k in range(i):
            s -= S[oM + i * n + k] * out[oq + k]
        out[oq + i] = s / S[oM + i * n + i]
    for i in range(n - 1, -1, -1):
        s = out[oq + i]
        for k in range(i + 1, n):
            s -= S[oM + k * n + i] * out[oq + k]
        out[oq + i] = s / S[oM + i * n + i]
    return True


@njit(cache=True, error_model="numpy")
def _fill_nan(out, oo, m):
    for i in range(m):
        out[oo + i] = np.nan


@njit(cache=True, inline="always", error_model="numpy")
def xdot_into(x, u, Mu, nle, delta, F, IC, uc, S, o, out, oo, hull=True, ff=True):
    """:func:`xdot` with the workspace ``S`` at ``o`` and the derivative written into ``out[oo:]``;
    returns the status (``hull``, ``ff``: the switches of :func:`switches`)."""
    nb, flags, nq, nu, n, nh = IC[1], IC[3], IC[4], IC[5], IC[6], IC[7]
    nj = IC[0]
    motors = (flags & FLAG_MOTORS) != 0
    nx = x.shape[0]
    nz = nx - nq - n
    m = 2 * n + nz
    for i in range(nx):
        if not math.isfinite(x[i]):
            _fill_nan(out, oo, m)
            return STATUS_BAD_STATE
    for i in range(nu):
        if not math.isfinite(u[i]):
            _fill_nan(out, oo, m)
            return STATUS_BAD_INPUT
    for i in range(n):
        if not math.isfinite(delta[i]):
            _fill_nan(out, oo, m)
            return STATUS_BAD_INPUT
    offs = ws_offsets(IC, o)
    oMA, ohA, otD, oGB, oFK = offs[6], offs[7], offs[8], offs[9], offs[10]
    oMt, orhs = offs[14], offs[15]
    for i in range(n):
        for j in range(i, n):
            S[oMt + i * n + j] = Mu[i, j]
            S[oMt + j * n + i] = Mu[i, j]
    o_mot = _layout(nj, nb)[7]
    o_act = _ic_offsets(nj, nu)[4]
    for i in range(n):
        S[orhs + i] = -nle[i] - delta[i]
    for i in range(nu):
        j = IC[o_act + i]
        if motors:
            S[orhs + j] += F[o_mot + 3 * nu + i] * x[nq + n + i]          # tau = K_me I
        else:
            umax = F[o_mot + 4 * nu + i]
            S[orhs + j] += min(max(u[i], -umax), umax)
    if nb + nh > 0 and (flags & (FLAG_BUOYANCY | FLAG_ADDED_MASS | FLAG_DRAG)) != 0:
        hydro_into(x[:nq], x[nq:nq + n], F, IC, uc, S, o, hull, ff)
        for i in range(n):
            S[orhs + i] += S[oGB + i] + S[otD + i] - S[ohA + i] + S[oFK + i]
            for j in range(n):
                S[oMt + i * n + j] += S[oMA + i * n + j]
    if not _cholesky_solve_into(S, oMt, orhs, n, out, oo + n):
        _fill_nan(out, oo, m)
        return STATUS_NOT_PD
    for i in range(n):
        out[oo + i] = x[nq + i]
    if motors:
        for i in range(nu):
            out[oo + 2 * n + i] = dc_motor_current_rate(u[i], x[nq + n + i], x[nq + IC[o_act + i]], F[o_mot + i],
                                                        F[o_mot + nu + i], F[o_mot + 2 * nu + i],
                                                        F[o_mot + 4 * nu + i])
    for i in range(m):
        if not math.isfinite(out[oo + i]):
            return STATUS_BAD_RESULT
    return STATUS_OK


def xdot(x, u, Mu, nle, delta, F, IC, uc, S=None, sw=ALL_CODE):
    """Tangent state derivative ``(v, v_dot, z_dot)`` of the plant (docs/model.md §2) and a status code.

    ``x = (q (nq), v (nv), z)``; ``Mu`` is CRBA's output (upper triangle is
    read), ``nle = C v + G``. With the motor flag, ``z`` holds the motor
    currents and ``u`` the voltages; without it, ``z`` is empty and ``u`` is the
    joint torque (clipped to ``u_max``). Actuator ``i`` drives velocity ``act_v[i]``.
    ``S``: the workspace (:func:`ws_size` floats; a new one if None); ``sw``: the model's :func:`switches`.
    The derivative is a new array.
    """
    S = np.empty(ws_size(IC)) if S is None else S
    out = np.empty(x.shape[0] - IC[4] + IC[6])
    return out, xdot_into(x, u, Mu, nle, delta, F, IC, uc, S, 0, out, 0, sw[0], sw[1])


@njit(cache=True, error_model="numpy")
def xdot_vehicle_into(x, u, s, Mu, nle, delta, F, IC, uc, Bv, tau, i_z, S, o, out, oo):
    """:func:`xdot_vehicle` with the workspace ``S`` at ``o`` and the derivative written into ``out[oo:]``;
    returns the status."""
    nzv = x.shape[0] - i_z
    k = Bv.shape[1]
    n = IC[6]
    for c in range(k):
        if not math.isfinite(s[c]):
            _fill_nan(out, oo, 2 * n + x.shape[0] - IC[4] - n)
            return STATUS_BAD_INPUT
    odl = ws_offsets(IC, o)[16]
    for r in range(n):
        S[odl + r] = delta[r]
    for r in range(6):
        acc = 0.0
        for c in range(k):
            acc += Bv[r, c] * (x[i_z + c] if nzv > 0 else s[c])
        S[odl + r] -= acc                                  # Delta is on the left-hand side
    status = xdot_into(x[:i_z], u, Mu, nle, S[odl:odl + n], F, IC, uc, S, o, out, oo)
    na = 2 * n + i_z - IC[4] - n
    for c in range(nzv):
        r = (s[c] - x[i_z + c]) / tau[c]
        out[oo + na + c] = r
        if not math.isfinite(r) and status == STATUS_OK:
            status = STATUS_BAD_STATE if not math.isfinite(x[i_z + c]) else STATUS_BAD_RESULT
    return status


def xdot_vehicle(x, u, s, Mu, nle, delta, F, IC, uc, Bv, tau, i_z, S=None):
    """:func:`xdot` of a floating vehicle's model whose vehicle actuation is ``B f`` on the free flyer's
    rows (docs/model.md §8): ``x = (q, v, z_arm, z_vehicle)``, ``u`` the arm's inputs, ``s`` (k,) the
    vehicle actuation's input of the held command (steady thrusts, or the applied body wrench), ``Bv``
    (6, k), ``tau`` the thrust time constants (nz_vehicle,: the thrusts are then the state, lagged by
    ``f' = (s - f) / tau``), ``i_z`` the index of the vehicle's first state in ``x``."""
    S = np.empty(ws_size(IC)) if S is None else S
    out = np.empty(x.shape[0] - IC[4] + IC[6])
    return out, xdot_vehicle_into(x, u, s, Mu, nle, delta, F, IC, uc, Bv, tau, i_z, S, 0, out, 0)


@njit(cache=True, error_model="numpy")
def frame_positions(Q, F, IC, joint, p_frame, ff=True):
    """World positions (N, 3) of a point fixed in a joint frame, for N configurations ``Q`` (N, nq), C-contiguous.

    ``joint`` is the 0-based carrying joint, ``p_frame`` (3,) the point in its frame
    (the end-effector frame's origin); one compiled loop instead of N Pinocchio calls. ``ff``: as
    :func:`kinematics_into`.
    """
    N = Q.shape[0]
    o = IC.shape[0] - IC.shape[0]   # 0 as a run-time value: one compiled copy of the callees
    offs = ws_offsets(IC, o)
    buf = np.empty(3 * N + offs[6])
    out = buf[:3 * N].reshape((N, 3))        # the result; it keeps buf alive, so S may be an unowned view
    S = unowned(buf)[3 * N:]
    Q, F, IC = unowned(Q), unowned(F), unowned(IC)
    cj = offs[0] + 9 * joint
    pj = offs[1] + 3 * joint
    for s in range(N):
        kinematics_into(Q[s], Q[s][:0], F, IC, S, o, ff)
        for i in range(3):
            out[s, i] = S[pj + i] + (S[cj + 3 * i] * p_frame[0] + S[cj + 3 * i + 1] * p_frame[1]
                                     + S[cj + 3 * i + 2] * p_frame[2])
    return out


# ----------------------------------------------------------------------------- compiled steps
# A run's buffers live in one float array ``W`` owned by its stepper (uvms_pin.plant.stepper):
# ``[x (nx) | stage state (nx) | k1..k4 (4 ndx) | |x| bounds (nx) | Delta (nv) | increment (ndx) | F | uc |
# D | H | Bv | tau | workspace | X]``: the plant's constants, the sampled disturbance ``D`` (2 steps + 3, nv)
# on the half-step grid and the held one ``H`` (steps + 1, nv) (0 rows: none), a vehicle's ``B`` (6, k) and
# thrust time constants, the kernels' workspace (:func:`ws_offsets`) and the run's stored states ``X``
# (steps + 1, nx). ``IC2`` is the plant's ``IC``, then the free flyers' velocity indices, then
# :data:`RUN_HEADER` integers that locate the parts: ``IC2[h + HDR_...]`` with ``h = IC2.shape[0] - RUN_HEADER``.

#: Status of a step whose new state left its bounds: ``STATUS_OUT_OF_BOUNDS + i`` for entry i.
STATUS_OUT_OF_BOUNDS = 1000
#: Integers at the end of ``IC2``.
RUN_HEADER = 22
#: Their order: the state's and the tangent state's sizes, the offset and size of ``F``, the offset and
#: shape (3) of ``uc``, the offsets and row counts of ``D``, ``H``, the offset of ``Bv`` and its columns, the
#: offset and size of ``tau``, the vehicle's first state, the offset and rows of ``X``, the size of the
#: plant's ``IC``, the number of free flyers, the workspace's offset.
(HDR_NX, HDR_NDX, HDR_OF, HDR_NF, HDR_OUC, HDR_UC0, HDR_UC1, HDR_UC2, HDR_OD, HDR_ND, HDR_OH, HDR_NH, HDR_OB,
 HDR_KB, HDR_OT, HDR_NT, HDR_IZV, HDR_OX, HDR_NROWS, HDR_NIC, HDR_NLIE, HDR_OWS) = range(RUN_HEADER)


@njit(cache=True, inline="always", error_model="numpy")
def _current_view(W, IC2, h):
    """The run's (steady) current buffer ``uc``: a view of ``W`` (``h``: where the header starts in ``IC2``)."""
    o, u0, u1, u2 = IC2[h + HDR_OUC], IC2[h + HDR_UC0], IC2[h + HDR_UC1], IC2[h + HDR_UC2]
    return W[o:o + u0 * u1 * u2].reshape((u0, u1, u2))


@njit(cache=True, inline="always", error_model="numpy")
def _stage_delta(W, od, n, IC2, h, row, k):
    """``Delta`` of a stage into ``W[od:od+n]``: the sampled table's row ``row`` plus the held row ``k``
    (``h``: where the header starts in ``IC2``)."""
    oD, nD, oH, nH = IC2[h + HDR_OD], IC2[h + HDR_ND], IC2[h + HDR_OH], IC2[h + HDR_NH]
    if nD > 0 and nH > 0:
        for i in range(n):
            W[od + i] = W[oD + row * n + i] + W[oH + k * n + i]
    elif nD > 0:
        for i in range(n):
            W[od + i] = W[oD + row * n + i]
    elif nH > 0:
        for i in range(n):
            W[od + i] = W[oH + k * n + i]
    else:
        for i in range(n):
            W[od + i] = 0.0


@njit(cache=True, inline="always", error_model="numpy")
def _accept(W, nx, ob, oX, row):
    """Take the candidate state ``W[nx:2nx]`` as the new state ``W[:nx]`` (and row ``row`` of X) if it is
    within its bounds."""
    for i in range(nx):
        if not abs(W[nx + i]) <= W[ob + i]:
            return STATUS_OUT_OF_BOUNDS + i
    for i in range(nx):
        W[i] = W[nx + i]
        W[oX + row * nx + i] = W[nx + i]
    return STATUS_OK


@njit(cache=True, inline="always", error_model="numpy")
def _stage_inputs(s, k, IC2, W):
    """Stage ``s`` of step ``k``: its ``Delta`` written into the buffer; ``(nx, ndx, nv, offset of Delta,
    offset of the workspace, F, uc)``."""
    h = IC2.shape[0] - RUN_HEADER
    nx, ndx, oF, nF, o_ws = IC2[h + HDR_NX], IC2[h + HDR_NDX], IC2[h + HDR_OF], IC2[h + HDR_NF], IC2[h + HDR_OWS]
    n = IC2[6]
    o_d = 2 * nx + 4 * ndx + nx
    _stage_delta(W, o_d, n, IC2, h, 2 * k + (s + 1) // 2, k)
    return nx, ndx, n, o_d, o_ws, W[oF:oF + nF], _current_view(W, IC2, h)


@njit(cache=True, error_model="numpy")
def euler_stage(k, dt, u, Mu, nle, IC2, W, hull=True, ff=True):
    """The semi-implicit Euler step ``k`` (the arithmetic of
    :func:`uvms_pin.sim.integrators.semi_implicit_euler_step`): ``v+, z+`` from ``x``, then ``q+ = q + dt v+``
    (``hull``, ``ff``: the switches of :func:`switches`)."""
    W, IC2, u, Mu, nle = unowned(W), unowned(IC2), unowned(u), unowned(Mu), unowned(nle)
    nx, ndx, n, o_d, o_ws, F, uc = _stage_inputs(0, k, IC2, W)      # stage 0: Delta at t_k
    oX = IC2[IC2.shape[0] - RUN_HEADER + HDR_OX]
    o_k = 2 * nx
    o_b = o_k + 4 * ndx
    status = xdot_into(W[0:nx], u, Mu, nle, W[o_d:o_d + n], F, IC2, uc, W, o_ws, W, o_k, hull, ff)
    if status:
        return status
    for i in range(nx):
        dx = dt * W[o_k + i]
        if i < n:
            dx = dt * (W[i + n] + dt * W[o_k + i + n])
        W[nx + i] = W[i] + dx
    return _accept(W, nx, o_b, oX, k + 1)


# ----------------------------------------------------------------------------- steps on the manifold
@njit(cache=True, error_model="numpy")
def integrate_config(q, dq, IC, out, ff=True):
    """``q (+) dq`` (nq,) joint by joint, as ``pinocchio.integrate``: revolute and prismatic joints add,
    a continuous joint turns its ``(cos, sin)`` pair by ``dq``, a free flyer composes its placement with
    ``exp6(dq)`` (body twist ``[linear; angular]``); unit complex numbers and quaternions are renormalized
    to first order, ``z (3 - |z|^2) / 2``, as Pinocchio does. The tests compare with ``pinocchio.integrate``.
    ``ff``: as :func:`kinematics_into`."""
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
        elif ff is not None:
            _ff_integrate(q, dq, iq, iv, out)


@njit(cache=True, error_model="numpy")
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
    R = quat_rows(x, y, z, w)
    for i in range(3):
        out[iq + i] = q[iq + i] + R[3 * i] * p0 + R[3 * i + 1] * p1 + R[3 * i + 2] * p2
    bx, by, bz, bw = sh * w0, sh * w1, sh * w2, ch          # q0 (x) q_exp (Hamilton product)
    nx_ = w * bx + x * bw + y * bz - z * by
    ny_ = w * by - x * bz + y * bw + z * bx
    nz_ = w * bz + x * by - y * bx + z * bw
    nw_ = w * bw - x * bx - y * by - z * bz
    f = 0.5 * (3.0 - (nx_ * nx_ + ny_ * ny_ + nz_ * nz_ + nw_ * nw_))
    out[iq + 3], out[iq + 4], out[iq + 5], out[iq + 6] = nx_ * f, ny_ * f, nz_ * f, nw_ * f


@njit(cache=True, error_model="numpy")
def dexp_inv_into(k, inc, i):
    """``k[i:i+6] <- k + 1/2 ad_inc k + 1/12 ad_inc^2 k`` (body twists ``[linear; angular]``, docs/model.md §8)."""
    l0, l1, l2, w0, w1, w2 = inc[i], inc[i + 1], inc[i + 2], inc[i + 3], inc[i + 4], inc[i + 5]
    b0, b1, b2, c0, c1, c2 = k[i], k[i + 1], k[i + 2], k[i + 3], k[i + 4], k[i + 5]
    a0 = (w1 * b2 - w2 * b1) + (l1 * c2 - l2 * c1)         # a = ad_inc k
    a1 = (w2 * b0 - w0 * b2) + (l2 * c0 - l0 * c2)
    a2 = (w0 * b1 - w1 * b0) + (l0 * c1 - l1 * c0)
    a3 = w1 * c2 - w2 * c1
    a4 = w2 * c0 - w0 * c2
    a5 = w0 * c1 - w1 * c0
    e0 = (w1 * a2 - w2 * a1) + (l1 * a5 - l2 * a4)         # ad_inc a
    e1 = (w2 * a0 - w0 * a2) + (l2 * a3 - l0 * a5)
    e2 = (w0 * a1 - w1 * a0) + (l0 * a4 - l1 * a3)
    e3 = w1 * a5 - w2 * a4
    e4 = w2 * a3 - w0 * a5
    e5 = w0 * a4 - w1 * a3
    k[i] = b0 + 0.5 * a0 + e0 / 12.0
    k[i + 1] = b1 + 0.5 * a1 + e1 / 12.0
    k[i + 2] = b2 + 0.5 * a2 + e2 / 12.0
    k[i + 3] = c0 + 0.5 * a3 + e3 / 12.0
    k[i + 4] = c1 + 0.5 * a4 + e4 / 12.0
    k[i + 5] = c2 + 0.5 * a5 + e5 / 12.0


@njit(cache=True, error_model="numpy")
def _step_state(x0, inc, IC, xs, ff):
    """``xs = x0 (+) inc``: the configuration on its manifold, velocities and actuator states added."""
    nq, nv = IC[4], IC[6]
    integrate_config(x0[:nq], inc[:nv], IC, xs, ff)
    for i in range(nq, x0.shape[0]):
        xs[i] = x0[i] + inc[i - nq + nv]


@njit(cache=True, error_model="numpy")
def rk4_stage(s, k, dt, u, Mu, nle, IC2, W, hull=True, ff=True, manifold=True):
    """Stage ``s`` (0..3) of the RK4 step ``k``: the derivative ``k_s`` at the stage state, then the next
    stage state ``x (+) c dt k_s`` for the caller's Pinocchio calls; after stage 3 the new state
    ``x (+) dt/6 (k1 + 2 (k2 + k3) + k4)`` replaces ``x`` and is stored as row ``k + 1`` of ``X``.

    The arithmetic of :func:`uvms_pin.sim.integrators.rk4_step`, with ``(+)`` done by
    :func:`integrate_config`: on revolute and prismatic joints plain addition, so the step is
    ``rk4_step``'s bit for bit; RKMK4 on the free flyers (their stage twists corrected by ``dexp^-1`` of
    the stage increment, docs/model.md §8). Returns a status (0: ok; the codes of :func:`xdot`;
    :data:`STATUS_OUT_OF_BOUNDS` + entry). ``hull``, ``ff``, ``manifold``: the model's :func:`switches`.
    """
    W, IC2, u, Mu, nle = unowned(W), unowned(IC2), unowned(u), unowned(Mu), unowned(nle)
    nx, ndx, n, o_d, o_ws, F, uc = _stage_inputs(s, k, IC2, W)
    status = xdot_into(W[nx:2 * nx], u, Mu, nle, W[o_d:o_d + n], F, IC2, uc, W, o_ws, W, 2 * nx + s * ndx,
                       hull, ff)
    if status:
        return status
    return _rk4_advance(s, k, dt, IC2, W, ff, manifold)


@njit(cache=True, error_model="numpy")
def rk4_stage_vehicle(s, k, dt, u, Mu, nle, IC2, W, veh_in):
    """:func:`rk4_stage` of a floating vehicle's model, its actuation as :func:`xdot_vehicle` (``veh_in``:
    the vehicle actuation's kernel input of the held command; ``B`` and the time constants in the run's
    buffer)."""
    W, IC2, u, Mu, nle = unowned(W), unowned(IC2), unowned(u), unowned(Mu), unowned(nle)
    veh_in = unowned(veh_in)
    nx, ndx, n, o_d, o_ws, F, uc = _stage_inputs(s, k, IC2, W)
    h = IC2.shape[0] - RUN_HEADER
    oB, kB, oT, nT, i_zv = IC2[h + HDR_OB], IC2[h + HDR_KB], IC2[h + HDR_OT], IC2[h + HDR_NT], IC2[h + HDR_IZV]
    status = xdot_vehicle_into(W[nx:2 * nx], u, veh_in, Mu, nle, W[o_d:o_d + n], F, IC2, uc,
                               W[oB:oB + 6 * kB].reshape((6, kB)), W[oT:oT + nT], i_zv, W, o_ws, W,
                               2 * nx + s * ndx)
    if status:
        return status
    return _rk4_advance(s, k, dt, IC2, W, True, True)


@njit(cache=True, inline="always", error_model="numpy")
def _rk4_advance(s, k, dt, IC2, W, ff, manifold):
    """After stage ``s``'s derivative ``k_s``: ``dexp^-1`` on the free flyers' twists, the increment, the
    next stage state; after stage 3 the new state (if within its bounds)."""
    h = IC2.shape[0] - RUN_HEADER
    nx, ndx, oX = IC2[h + HDR_NX], IC2[h + HDR_NDX], IC2[h + HDR_OX]
    nIC, nlie = IC2[h + HDR_NIC], IC2[h + HDR_NLIE]
    n = IC2[6]
    o_k = 2 * nx
    o_b = o_k + 4 * ndx
    o_inc = o_b + nx + n
    o = o_k + s * ndx
    if ff is not None and s > 0 and nlie > 0:
        ks = W[o:o + ndx]
        inc = W[o_inc:o_inc + ndx]
        for j in range(nlie):
            dexp_inv_into(ks, inc, IC2[nIC + j])
    if s < 3:
        c = 0.5 * dt if s < 2 else dt
        for i in range(ndx):
            W[o_inc + i] = c * W[o + i]
    else:
        c = dt / 6.0
        for i in range(ndx):
            W[o_inc + i] = c * (W[o_k + i] + 2.0 * (W[o_k + ndx + i] + W[o_k + 2 * ndx + i]) + W[o_k + 3 * ndx + i])
    if manifold is None or IC2[4] == n:     # revolute and prismatic joints: (+) is addition
        for i in range(nx):
            W[nx + i] = W[i] + W[o_inc + i]
    else:
        _step_state(W[0:nx], W[o_inc:o_inc + ndx], IC2, W[nx:2 * nx], ff)
    if s < 3:
        return STATUS_OK
    return _accept(W, nx, o_b, oX, k + 1)
