"""A run's compiled stepper: the integrator's stages in the plant's kernel, one call per stage.

:func:`~uvms_pin.sim.simulate.simulate` steps a plant whose configuration is a
vector space (revolute and prismatic joints), whose current is steady and
whose actuators are all in the kernel (arm motors or direct torque) with a
:class:`CompiledStepper`: per RK4 stage the Python side makes the two
Pinocchio calls (``crba``, ``nonLinearEffects``) at the stage state and one
compiled call does the rest (the disturbance from its table, the plant's
derivative, the next stage state, and after the last stage the bounds check
and the stored row). The arithmetic is that of
:func:`~uvms_pin.sim.integrators.rk4_step` and
:func:`~uvms_pin.sim.integrators.semi_implicit_euler_step` bit for bit (the tests
compare whole runs). Other plants step through those functions.

The stepper owns its buffers and its Pinocchio ``Data``: two runs never share
scratch space.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from . import kernels as K

__all__ = ["CompiledStepper", "ManifoldStepper", "compiled_stepper"]


def compiled_stepper(plant, integrator: str, X: np.ndarray, bounds: np.ndarray, table=None, held=None):
    """A stepper for this run (:class:`CompiledStepper`, or :class:`ManifoldStepper` for RK4 on a
    configuration manifold: continuous joints, a floating vehicle), or None when the plant needs the
    general integrators (a time-varying current; semi-implicit Euler on a manifold)."""
    if not plant.compiled_dynamics:
        return None
    if plant.layout.euclidean and plant.vehicle_actuation is None:
        if integrator in ("rk4", "semi_implicit_euler"):
            return CompiledStepper(plant, integrator, X, bounds, table, held)
        return None
    if integrator == "rk4":
        return ManifoldStepper(plant, X, bounds, table, held)
    return None


class CompiledStepper:
    """The stages of one run's steps in the plant's kernel (see the module docstring).

    Parameters
    ----------
    plant : Plant
        Its ``compiled_dynamics`` must be true (steady current, actuators in the kernel).
    integrator : {"rk4", "semi_implicit_euler"}
    X : ndarray (steps + 1, nx)
        The run's state rows; row 0 is the initial state, row ``k + 1`` is written by :meth:`step`.
    bounds : ndarray (nx,)
        ``|x_i| <= bounds[i]`` for a stored state (inf: no bound).
    table : ndarray (2 steps + 3, nv), optional
        ``Delta`` on the half-step grid ``j dt / 2``.
    held : ndarray (steps + 1, nv), optional
        ``Delta`` held over step k.

    Attributes
    ----------
    x : ndarray (nx,)
        The current state (a view of the buffers: overwritten by every step).
    xs : ndarray (nx,)
        After a failed step: the candidate state that failed.
    """

    def __init__(self, plant, integrator, X, bounds, table=None, held=None):
        layout = plant.layout
        nx, nq, nv = layout.nx, layout.nq, layout.nv
        self._model = plant.model
        self._pd = plant.create_data().pin_data
        self._F, self._IC, self._uc = plant.kernel_constants()
        self.W = np.zeros(5 * nx + 2 * nx + nv)
        self.x = self.W[0:nx]
        self.xs = self.W[nx:2 * nx]
        self.x[:] = X[0]
        self.xs[:] = X[0]
        self.W[6 * nx:7 * nx] = bounds
        self._qs, self._vs = self.xs[:nq], self.xs[nq:nq + nv]
        self._q, self._v = self.x[:nq], self.x[nq:nq + nv]
        self._X = X
        self._D = np.zeros((0, nv)) if table is None else np.ascontiguousarray(table, dtype=float)
        self._H = np.zeros((0, nv)) if held is None else np.ascontiguousarray(held, dtype=float)
        self.step = self._rk4 if integrator == "rk4" else self._euler

    def _rk4(self, k: int, dt: float, u: np.ndarray) -> int:
        """Step k with ``u`` held: 0, or the kernel's status (the state is then left as it was)."""
        crba, nle, stage = pin.crba, pin.nonLinearEffects, K.rk4_stage
        m, d, qs, vs = self._model, self._pd, self._qs, self._vs
        D, H, F, IC, uc, W, X = self._D, self._H, self._F, self._IC, self._uc, self.W, self._X
        for s in range(4):
            st = stage(s, k, dt, u, crba(m, d, qs), nle(m, d, qs, vs), D, H, F, IC, uc, W, X)
            if st:
                return st
        return 0

    def _euler(self, k: int, dt: float, u: np.ndarray) -> int:
        m, d, q, v = self._model, self._pd, self._q, self._v
        return K.euler_stage(k, dt, u, pin.crba(m, d, q), pin.nonLinearEffects(m, d, q, v), self._D, self._H,
                             self._F, self._IC, self._uc, self.W, self._X)


class ManifoldStepper:
    """RK4 steps of a plant whose configuration is a manifold, in compiled stages (RKMK4 on free flyers).

    As :class:`CompiledStepper` (same parameters and attributes; RK4 only); a floating vehicle's thrusters
    or body-wrench actuator are evaluated in the same kernel call, given their held command's input
    (``vehicle_actuation.kernel_input``) once per step.
    """

    def __init__(self, plant, X, bounds, table=None, held=None):
        layout = plant.layout
        nx, nq, nv, ndx = layout.nx, layout.nq, layout.nv, layout.ndx
        self._model = plant.model
        self._pd = plant.create_data().pin_data
        self._F, self._IC, self._uc = plant.kernel_constants()
        self.W = np.zeros(2 * nx + 4 * ndx + nx + nv + ndx)
        self.x = self.W[0:nx]
        self.xs = self.W[nx:2 * nx]
        self.x[:] = X[0]
        self.xs[:] = X[0]
        o = 2 * nx + 4 * ndx
        self.W[o:o + nx] = bounds
        self._qs, self._vs = self.xs[:nq], self.xs[nq:nq + nv]
        self._X = X
        self._D = np.zeros((0, nv)) if table is None else np.ascontiguousarray(table, dtype=float)
        self._H = np.zeros((0, nv)) if held is None else np.ascontiguousarray(held, dtype=float)
        self._lie = np.array(layout.lie_v, dtype=np.int64)
        veh = plant.vehicle_actuation
        self._veh = veh
        if veh is None:
            self._Bv, self._tau, self._n_u, self._i_zv = np.zeros((6, 0)), np.zeros(0), layout.nu, nx
        else:
            self._Bv, self._tau = veh.kernel_arrays()
            self._n_u = layout.nu - veh.nu
            self._i_zv = nx - veh.nz
        self._none = np.zeros(0)

    def step(self, k: int, dt: float, u: np.ndarray) -> int:
        """Step k with ``u`` held: 0, or the kernel's status (the state is then left as it was)."""
        crba, nle, stage = pin.crba, pin.nonLinearEffects, K.rk4_stage_manifold
        m, d, qs, vs = self._model, self._pd, self._qs, self._vs
        D, H, F, IC, uc, W, X = self._D, self._H, self._F, self._IC, self._uc, self.W, self._X
        if self._veh is None:
            ua, vin = u, self._none
        else:
            ua, vin = u[:self._n_u], self._veh.kernel_input(u[self._n_u:])
        Bv, tau, i_zv, lie = self._Bv, self._tau, self._i_zv, self._lie
        for s in range(4):
            st = stage(s, k, dt, ua, crba(m, d, qs), nle(m, d, qs, vs), D, H, F, IC, uc, W, X, vin, Bv, tau, i_zv,
                       lie)
            if st:
                return st
        return 0
