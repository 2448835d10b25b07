"""Sliding-surface terms ``(theta, theta_dot)`` of the cascade controllers (compiled).

The sliding variable is ``s = e_dot + theta(e)`` (paper eq. 10), and the law
needs ``theta_dot``. Two surfaces (docs/model.md section 5):

- linear (NN):  ``theta = Lambda e``,  ``theta_dot = Lambda e_dot``;
- NFTSM (NN-NFTSM, eq. 9, 18-19)::

      theta     = beta1 sig^gamma1(e) + beta2 sig^gamma2(e)
      theta_dot = beta1 gamma1 |e|^(gamma1-1) e_dot + sat(beta2 gamma2 |e|^(gamma2-1) e_dot, w_bar)

  optionally with a boundary layer ``|e| < phi`` in which the terminal term
  is smooth (:func:`terminal_layer_terms`).

Every term has the form ``clip(c |x|^k d, -bound, bound)``, computed by
:func:`clipped_power_product`, which never returns inf or NaN for finite
arguments: ``0 * inf`` is resolved by its limit (``e = 0`` with ``e_dot != 0``
gives ``+-bound sign(e_dot)``), and overflow of ``|x|^k`` is resolved in log
space. The bounds are:

- ``w_bar`` for the saturated term (eq. 18, exact);
- a huge finite guard, default :data:`FTSM_BOUND`, for the same term when
  saturation is off (the plain FTSM derivative of eq. 8, an ablation): it is
  singular at ``e = 0`` and is clipped there instead of becoming inf;
- :data:`SURFACE_BOUND` for the other terms, which only matters when
  ``|e|^gamma1`` would overflow (``|e|`` beyond ~1e100): no physical input gets there.
"""

from __future__ import annotations

import math

import numba
import numpy as np

__all__ = ["FTSM_BOUND", "SURFACE_BOUND", "clipped_power_product", "terminal_layer_terms", "nftsm_terms",
           "nftsm_joint", "linear_terms", "linear_joint"]

#: Default clip (finite) of the unsaturated FTSM term ``beta2 gamma2 |e|^(gamma2-1) e_dot`` (1/s * rad/s).
FTSM_BOUND = 1e100
#: Clip (finite) of the other surface terms; reached only when ``|e|^gamma1`` would overflow.
SURFACE_BOUND = 1e100


@numba.njit(cache=True, error_model="numpy")
def clipped_power_product(c, x_abs, k, d, bound):
    """``clip(c * x_abs**k * d, -bound, bound)``, never inf or NaN (compiled, scalar).

    Parameters
    ----------
    c : float
        Coefficient, >= 0 and finite.
    x_abs : float
        Base, >= 0 and finite (``|e|``).
    k : float
        Exponent, finite (may be negative: the singular FTSM term).
    d : float
        Factor, finite (``e_dot``, or ``sign(e)``).
    bound : float
        Clip level, > 0 and finite.

    Returns
    -------
    float
        Exact product (same operation order as ``c * x_abs**k * d``) when it is
        within ``bound``; else ``+-bound``. ``c = 0`` or ``d = 0`` gives 0
        (the product is identically zero); ``x_abs = 0`` with ``k < 0`` gives
        the limit ``bound * sign(d)``.
    """
    if c == 0.0 or d == 0.0:
        return 0.0
    sgn = 1.0 if d > 0.0 else -1.0
    if x_abs == 0.0:
        if k > 0.0:
            return 0.0
        if k < 0.0:
            return sgn * bound  # lim_{x->0+} c x^k d = +-inf, clipped
        val = c * d  # x^0 = 1
    else:
        a = c * x_abs ** k
        if a == math.inf:
            # x^k (or c x^k) overflowed; the product may still be small if |d| is tiny.
            la = math.log(c) + k * math.log(x_abs) + math.log(abs(d))
            if la >= math.log(bound):
                return sgn * bound
            return sgn * math.exp(la)
        val = a * d
    if val > bound:
        return bound
    if val < -bound:
        return -bound
    return val


@numba.njit(cache=True, error_model="numpy")
def terminal_layer_terms(e, gamma2, phi):
    """The terminal term inside its boundary layer ``|e| < phi`` (compiled, scalar).

    Inside the layer ``sig^gamma2(e)`` is replaced by the odd quadratic that
    meets it with equal value and slope at ``|e| = phi`` (its C1 continuation)::

        sig_phi(e)  = phi^gamma2 r ((2 - gamma2) - (1 - gamma2) r) sign(e),     r = |e| / phi
        sig_phi'(e) = phi^(gamma2-1) ((2 - gamma2) - 2 (1 - gamma2) r)

    ``sig_phi'`` is the exact derivative of ``sig_phi``; it falls linearly
    from ``(2 - gamma2) phi^(gamma2-1)`` at ``e = 0`` to ``gamma2 phi^(gamma2-1)``
    at ``|e| = phi`` (always > 0, so ``sig_phi`` is increasing and ``e = 0`` is
    its only zero), where it equals ``gamma2 |e|^(gamma2-1)``.

    Parameters
    ----------
    e : float
        Joint error (rad), finite, ``|e| < phi``.
    gamma2 : float
        Exponent of the terminal term, in (0, 1).
    phi : float
        Width of the layer (rad), > 0 and finite.

    Returns
    -------
    sig : float
        ``sig_phi(e)`` (rad^gamma2).
    slope : float
        ``(2 - gamma2) - 2 (1 - gamma2) r`` in ``[gamma2, 2 - gamma2]``, so that
        ``sig_phi'(e) = slope * phi^(gamma2-1)`` (the power is left to
        :func:`clipped_power_product`, which guards its overflow for tiny ``phi``).
    """
    r = abs(e) / phi
    se = 1.0 if e > 0.0 else (-1.0 if e < 0.0 else 0.0)
    sig = se * phi ** gamma2 * r * ((2.0 - gamma2) - (1.0 - gamma2) * r)
    return sig, (2.0 - gamma2) - 2.0 * (1.0 - gamma2) * r


@numba.njit(cache=True, error_model="numpy")
def nftsm_terms(e, e_dot, beta1, beta2, gamma1, gamma2, clip2, phi):
    """NFTSM surface terms per joint (docs/model.md sec. 5, paper eq. 9 and 18-19).

    Parameters
    ----------
    e, e_dot : ndarray (n,)
        Joint error ``q_d - q`` (rad) and its rate (rad/s); finite.
    beta1, beta2 : ndarray (n,)
        Surface gains (>= 0).
    gamma1, gamma2 : ndarray (n,)
        Exponents, ``gamma1 >= 1``, ``0 < gamma2 < 1``.
    clip2 : ndarray (n,)
        Clip level of the terminal term (> 0): ``w_bar`` of eq. 18 for the
        nonsingular surface; a huge finite guard (default :data:`FTSM_BOUND`)
        for the plain FTSM derivative of eq. 8.
    phi : ndarray (n,)
        Boundary layer of the terminal term (rad), >= 0 and finite. Where
        ``|e| < phi``, ``sig^gamma2(e)`` and ``gamma2 |e|^(gamma2-1)`` are replaced
        by the C1 continuation of :func:`terminal_layer_terms` (the clip is
        kept); ``phi = 0`` is the surface of eq. 9 and 18 unchanged, bit for bit.

    Returns
    -------
    theta : ndarray (n,)
        ``beta1 sig^gamma1(e) + beta2 sig^gamma2(e)`` (rad/s).
    theta_dot : ndarray (n,)
        ``beta1 gamma1 |e|^(gamma1-1) e_dot + v_z`` (rad/s^2).
    v_z : ndarray (n,)
        ``sat(beta2 gamma2 |e|^(gamma2-1) e_dot, clip2)`` (eq. 18), ``|v_z| <= clip2``
        (inside the layer ``sat(beta2 sig_phi'(e) e_dot, clip2)``).
    """
    n = e.shape[0]
    theta = np.empty(n)
    theta_dot = np.empty(n)
    v_z = np.empty(n)
    for i in range(n):
        theta[i], theta_dot[i], v_z[i] = nftsm_joint(e[i], e_dot[i], beta1[i], beta2[i], gamma1[i], gamma2[i],
                                                     clip2[i], phi[i])
    return theta, theta_dot, v_z


@numba.njit(cache=True, error_model="numpy")
def nftsm_joint(e, e_dot, beta1, beta2, gamma1, gamma2, clip2, phi):
    """:func:`nftsm_terms` of one joint: ``(theta, theta_dot, v_z)`` from scalars (compiled)."""
    ea = abs(e)
    se = 1.0 if e > 0.0 else (-1.0 if e < 0.0 else 0.0)
    theta1 = clipped_power_product(beta1, ea, gamma1, se, SURFACE_BOUND)
    if ea < phi:
        # boundary layer: the C1 continuation of sig^gamma2 (never singular), clip kept
        sig, slope = terminal_layer_terms(e, gamma2, phi)
        theta = theta1 + beta2 * sig
        # v_z = sat(beta2 sig_phi'(e) e_dot, clip2), sig_phi' = slope phi^(gamma2-1)
        v_z = clipped_power_product(beta2 * slope, phi, gamma2 - 1.0, e_dot, clip2)
    else:
        # eq. 9: theta = beta1 sig^gamma1(e) + beta2 sig^gamma2(e)
        theta = theta1 + clipped_power_product(beta2, ea, gamma2, se, SURFACE_BOUND)
        # eq. 18: v_z = sat(beta2 gamma2 |e|^(gamma2-1) e_dot, w_bar)
        v_z = clipped_power_product(beta2 * gamma2, ea, gamma2 - 1.0, e_dot, clip2)
    # eq. 19: theta_dot = beta1 gamma1 |e|^(gamma1-1) e_dot + v_z
    theta_dot = clipped_power_product(beta1 * gamma1, ea, gamma1 - 1.0, e_dot, SURFACE_BOUND) + v_z
    return theta, theta_dot, v_z


@numba.njit(cache=True, error_model="numpy")
def linear_terms(e, e_dot, Lambda):
    """Linear surface (NN): ``theta = Lambda e``, ``theta_dot = Lambda e_dot``; arrays (n,)."""
    n = e.shape[0]
    theta = np.empty(n)
    theta_dot = np.empty(n)
    for i in range(n):
        theta[i], theta_dot[i] = linear_joint(e[i], e_dot[i], Lambda[i])
    return theta, theta_dot


@numba.njit(cache=True, error_model="numpy")
def linear_joint(e, e_dot, Lambda):
    """:func:`linear_terms` of one joint: ``(Lambda e, Lambda e_dot)`` from scalars (compiled)."""
    return Lambda * e, Lambda * e_dot
