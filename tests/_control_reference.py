"""Pure-numpy reference of the controllers' law (docs/model.md section 5), shared by the controller tests.

Written from the equations, term by term, on a concatenated revolute state
``x = (q, v, I)`` sliced as the controllers did before they read a Measurement.
"""

import numpy as np

from uvms_pin.control import NFTSMController
from uvms_pin.control.nftsm import FTSM_BOUND


def ref_nftsm(e, e_dot, beta1, beta2, gamma1, gamma2, w_bar, saturate=True):
    """theta, theta_dot, v_z of the NFTSM surface, straight from the formulas (eq. 9, 18, 19)."""
    e, e_dot = np.asarray(e, float), np.asarray(e_dot, float)
    bound = w_bar if saturate else FTSM_BOUND
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        theta = beta1 * np.abs(e) ** gamma1 * np.sign(e) + beta2 * np.abs(e) ** gamma2 * np.sign(e)
        arg = beta2 * gamma2 * np.abs(e) ** (gamma2 - 1.0) * e_dot
        # at e = 0 the argument's limit is +-inf sign(e_dot) (0 if e_dot = 0): sat gives +-bound
        arg = np.where(e == 0.0, np.where(e_dot == 0.0, 0.0, np.sign(e_dot) * np.inf), arg)
        arg = np.where(beta2 == 0.0, 0.0, arg)
    v_z = np.clip(arg, -bound, bound)
    theta_dot = beta1 * gamma1 * np.abs(e) ** (gamma1 - 1.0) * e_dot + v_z
    return theta, theta_dot, v_z


def ref_rbf(X, layer):
    return np.exp(-np.sum((X[None, :] - layer.centers) ** 2, axis=1) / (2.0 * layer.widths ** 2))


def ref_cascade(ctrl, x, ref, W1, W2, M, C, g, T):
    """One step of the cascade law and its ZOH weight update, numpy only, term by term."""
    n = ctrl.n
    q, v, I = x[:n], x[n:2 * n], x[2 * n:]
    q_d, v_d, a_d = ref
    e, e_dot = q_d - q, v_d - v
    if isinstance(ctrl, NFTSMController):
        theta, theta_dot, _ = ref_nftsm(e, e_dot, ctrl.beta1, ctrl.beta2, ctrl.gamma1, ctrl.gamma2,
                                        ctrl.w_bar, ctrl.saturate)
    else:
        theta, theta_dot = ctrl.Lambda * e, ctrl.Lambda * e_dot
    s = e_dot + theta
    sig = dict(q=q, v=v, I=I, e=e, e_dot=e_dot, q_d=q_d, v_d=v_d, a_d=a_d)
    h1 = ref_rbf(np.concatenate([sig[k] for k in ctrl.inputs1]), ctrl.rbf1)
    h2 = ref_rbf(np.concatenate([sig[k] for k in ctrl.inputs2]), ctrl.rbf2)
    tau_d = M @ (a_d + theta_dot) + C @ (v_d + theta) + g + W1.T @ h1 + ctrl.alpha1 * M @ s
    I_d = tau_d / ctrl.K_me
    eta = I_d - I
    u = ctrl.R_e * I_d + ctrl.K_e * v + W2.T @ h2 + ctrl.alpha2 * ctrl.L_e * eta
    k1, k2 = ctrl.k1, ctrl.k2
    phi = T if k2 == 0.0 else (1.0 - np.exp(-k2 * T)) / k2
    W1n = np.exp(-k2 * T) * W1 + phi * k1 * np.outer(h1, s)
    W2n = np.exp(-k2 * T) * W2 + phi * k1 * np.outer(h2, eta)
    scale = 1.0 + np.abs(M).sum() * np.abs(a_d + theta_dot + ctrl.alpha1 * s).max() \
        + np.abs(C).sum() * np.abs(v_d + theta).max() + np.abs(g).max() + np.abs(W1).sum() \
        + np.abs(W2).sum() + np.abs(ctrl.R_e * I_d).max() + np.abs(ctrl.alpha2 * ctrl.L_e * eta).max()
    return u, W1n, W2n, dict(h1=h1, h2=h2, s=s, eta=eta, scale=scale)


def ref_station_law(sk, q, v, q_d, v_d, integral, a_arm, period):
    """Station keeping (docs/model.md §10) in numpy and Pinocchio, term by term: pose error by
    ``XYZQUATToSE3`` and ``log3``, PID + restoring (+ feed-forward), pseudo-inverse allocation scaled as a
    whole into the limits, commands by bisection on each curve, integral clamped. Returns
    ``(u, integral, e, w, s)``."""
    import pinocchio as pin
    M, Md = pin.XYZQUATToSE3(q[:7]), pin.XYZQUATToSE3(q_d[:7])
    e = np.concatenate([M.rotation.T @ (Md.translation - M.translation), pin.log3(M.rotation.T @ Md.rotation)])
    g = sk.gains
    G = pin.computeGeneralizedGravity(sk.robot.model, sk.robot.model.createData(), q)[:6]
    g_hat = G - sk.nominal.hydro_terms(q, np.zeros(sk.robot.nv)).G_B[:6]
    w = np.asarray(g.Kp) * e + np.asarray(g.Ki) * integral + np.asarray(g.Kd) * (v_d[:6] - v[:6]) + g_hat
    if sk.feedforward:
        w = w + sk.feedforward_wrench(q, v, a_arm)
    f = sk.allocator.pinv @ w
    lo = np.array([c.limits[0] for c in sk.curves])
    hi = np.array([c.limits[1] for c in sk.curves])
    ratio = np.where(f > hi, hi / np.where(f == 0, 1, f), np.where(f < lo, lo / np.where(f == 0, 1, f), 1.0))
    s = float(np.clip(ratio.min(), 0.0, 1.0))
    f = np.clip(s * f, lo, hi)
    u = np.empty_like(f)
    for k, c in enumerate(sk.curves):
        a, b = c.c_lo, c.c_hi
        for _ in range(80):
            mid = 0.5 * (a + b)
            a, b = (mid, b) if np.polyval(c.coefficients, mid) < f[k] else (a, mid)
        u[k] = c.c_hi if f[k] >= hi[k] else c.c_lo if f[k] <= lo[k] else 0.5 * (a + b)
    lim = np.asarray(g.integral_limit)
    xi = integral if (sk.freeze_when_saturated and s < 1.0) else np.clip(integral + period * e, -lim, lim)
    return u, xi, e, w, s
