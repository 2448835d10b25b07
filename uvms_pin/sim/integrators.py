"""Fixed-step integrators over any system with a state layout and ``derivative(t, x, u)`` (docs/model.md §6).

Dynamics never integrate; these step functions do. Each returns a new state
and leaves its inputs untouched. ``u`` is held constant over the step (the
digital controller's zero-order hold). The derivative is a tangent vector
``(v, v', z')``; states are advanced through ``system.layout.integrate``
(``pinocchio.integrate`` on the configuration), so continuous joints stay on
their circle. Where the configuration is a vector space (revolute and
prismatic joints only) this is plain addition, bit for bit.

- :func:`rk4_step`: classical explicit Runge-Kutta of order 4 (the default). On a
  free flyer (a floating vehicle) it is the Runge-Kutta-Munthe-Kaas method
  RKMK4: each stage's body twist is corrected by ``dexp^-1`` of the stage's
  increment before the increments are combined (docs/model.md §8), which keeps
  order 4 on a spinning body (plain tangent RK4 is only of order 2 there).
- :func:`semi_implicit_euler_step`: symplectic Euler, velocities first, then
  the configuration with the new velocities (one derivative call, order 1).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..plant.kernels import dexp_inv_into

__all__ = ["rk4_step", "semi_implicit_euler_step", "rk4_trusted", "semi_implicit_euler_trusted", "dexp_inv_body",
           "STEPPERS", "TRUSTED_STEPPERS"]


@njit(cache=True)
def _axpy(x, a, k):
    """``x + a k`` as a new array (one compiled call instead of two numpy temporaries)."""
    return x + a * k


@njit(cache=True)
def _rk4_increment(dt, k1, k2, k3, k4):
    """``dt/6 (k1 + 2 k2 + 2 k3 + k4)``."""
    out = np.empty_like(k1)
    c = dt / 6.0
    for i in range(k1.shape[0]):
        out[i] = c * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i])
    return out


@njit(cache=True)
def _rk4_combine(x, dt, k1, k2, k3, k4):
    """``x + dt/6 (k1 + 2 k2 + 2 k3 + k4)``."""
    out = np.empty_like(x)
    c = dt / 6.0
    for i in range(x.shape[0]):
        out[i] = x[i] + c * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i])
    return out


def rk4_step(system, t: float, x: np.ndarray, u: np.ndarray, dt: float, delta=None) -> np.ndarray:
    """One RK4 step of ``dx = system.derivative(t, x, u, delta)`` on the state manifold.

    Stage states are ``x (+) c dt k`` and the new state ``x (+) dt/6 (k1 + 2 k2 + 2 k3 + k4)``
    (``(+)`` is ``system.layout.integrate``).

    Parameters
    ----------
    system : Plant, or any object with ``layout``, ``derivative(t, x, u, delta)`` and ``check_step(dt)``
    t : float
        Time at the start of the step (s).
    x : array (nx,)
    u : array (nu,)
        Held over the step.
    dt : float
        Step (s); checked by ``system.check_step`` (non-positive or too large raises StepSizeError).
    delta : array (nv,), optional
        Extra disturbance passed to every derivative call (added to the plant's own profile).

    Returns
    -------
    array (nx,)
        State at ``t + dt``.
    """
    dt = system.check_step(dt)
    check = getattr(system, "check_state_input", None)
    if check is None:                     # any system with derivative(): checked at every stage
        return rk4_trusted(system, t, np.ascontiguousarray(x, dtype=float), u, dt, delta, f=system.derivative)
    x, u = check(x, u)                    # one check per step; the stages are the integrator's own arrays
    return rk4_trusted(system, t, x, u, dt, delta)


def rk4_trusted(system, t: float, x: np.ndarray, u: np.ndarray, dt: float, delta=None, *, f=None) -> np.ndarray:
    """:func:`rk4_step` for a step size, state and input already checked (what :func:`simulate` calls).

    ``f`` defaults to ``system.derivative_unchecked``.
    """
    f = system.derivative_unchecked if f is None else f
    h = 0.5 * dt
    layout = system.layout
    if layout.euclidean:
        k1 = f(t, x, u, delta)
        k2 = f(t + h, _axpy(x, h, k1), u, delta)
        k3 = f(t + h, _axpy(x, h, k2), u, delta)
        k4 = f(t + dt, _axpy(x, dt, k3), u, delta)
        return _rk4_combine(x, dt, k1, k2, k3, k4)
    step = layout.integrate
    if layout.lie_v:
        return _rkmk4(f, step, layout.lie_v, t, x, u, dt, delta)
    k1 = f(t, x, u, delta)
    k2 = f(t + h, step(x, h * k1), u, delta)
    k3 = f(t + h, step(x, h * k2), u, delta)
    k4 = f(t + dt, step(x, dt * k3), u, delta)
    return step(x, _rk4_increment(dt, k1, k2, k3, k4))


@njit(cache=True)
def dexp_inv_body(xi: np.ndarray, w: np.ndarray) -> np.ndarray:
    """``w + 1/2 ad_xi w + 1/12 ad_xi^2 w`` for twists (6,) ``[linear; angular]`` (the body-twist ``dexp^-1``
    truncated after the terms that order 4 needs); ``ad_xi w = [w_xi x w_l + nu_xi x w_a ; w_xi x w_a]``."""
    out = w.copy()
    dexp_inv_into(out, xi, 0)
    return out


@njit(cache=True)
def _corrected(k, inc, lie_v):
    """``k`` with the twist of every free flyer (velocity index in ``lie_v``) corrected by ``dexp^-1_inc``."""
    out = k.copy()
    for i in lie_v:
        dexp_inv_into(out, inc, i)
    return out


_LIE: dict = {}     # the free flyers' velocity indices as arrays, by layout.lie_v


def _rkmk4(f, step, lie_v, t, x, u, dt, delta):
    """RKMK4 (docs/model.md §8): stage increments ``xi_k = c_k dt v~_{k-1}``, corrected twists
    ``v~_k = dexp^-1_{xi_k}(v_k)`` on every free flyer, then ``x (+) dt/6 (k~1 + 2 k~2 + 2 k~3 + k~4)``."""
    h = 0.5 * dt
    lie = _LIE.get(lie_v)
    if lie is None:
        lie = _LIE[lie_v] = np.array(lie_v, dtype=np.int64)

    def corrected(k, inc):
        return _corrected(k, inc, lie)

    k1 = f(t, x, u, delta)
    inc2 = h * k1
    k2 = corrected(f(t + h, step(x, inc2), u, delta), inc2)
    inc3 = h * k2
    k3 = corrected(f(t + h, step(x, inc3), u, delta), inc3)
    inc4 = dt * k3
    k4 = corrected(f(t + dt, step(x, inc4), u, delta), inc4)
    return step(x, _rk4_increment(dt, k1, k2, k3, k4))


def semi_implicit_euler_step(system, t: float, x: np.ndarray, u: np.ndarray, dt: float,
                             delta=None) -> np.ndarray:
    """One semi-implicit (symplectic) Euler step: ``v+, z+`` from ``x``, then ``q+ = q (+) dt v+``.

    Parameters and return as :func:`rk4_step`.
    """
    dt = system.check_step(dt)
    return semi_implicit_euler_trusted(system, t, np.ascontiguousarray(x, dtype=float), u, dt, delta,
                                       f=system.derivative)


def semi_implicit_euler_trusted(system, t: float, x: np.ndarray, u: np.ndarray, dt: float, delta=None, *,
                                f=None) -> np.ndarray:
    """:func:`semi_implicit_euler_step` for a step size, state and input already checked."""
    layout = system.layout
    xd = (system.derivative_unchecked if f is None else f)(t, x, u, delta)
    nv = layout.nv
    dx = dt * xd
    dx[:nv] = dt * (x[layout.nq:layout.nq + nv] + dx[nv:2 * nv])
    if layout.euclidean:
        return x + dx
    return layout.integrate(x, dx)


#: Integrators by name, for scenario files and the command line.
STEPPERS = {"rk4": rk4_step, "semi_implicit_euler": semi_implicit_euler_step}
#: The same, for inputs checked once at set-up (:func:`~uvms_pin.sim.simulate.simulate`).
TRUSTED_STEPPERS = {"rk4": rk4_trusted, "semi_implicit_euler": semi_implicit_euler_trusted}
