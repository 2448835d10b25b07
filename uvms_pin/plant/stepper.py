"""A run's compiled stepper: the integrator's stages in the plant's kernel, one call per stage.

:func:`~uvms_pin.sim.simulate.simulate` steps a plant in a steady current (or
still water) with a stepper from :func:`compiled_stepper`: per RK4 stage the
Python side makes the two Pinocchio calls (``crba``, ``nonLinearEffects``) at
the stage state and one compiled call does the rest (the disturbance from its
table, the plant's derivative, a floating vehicle's thrusters, the next stage
state, and after the last stage the bounds check and the stored row).

- :class:`CompiledStepper`: revolute and prismatic joints (a vector space), RK4 or
  semi-implicit Euler, the arithmetic of
  :func:`~uvms_pin.sim.integrators.rk4_step` and
  :func:`~uvms_pin.sim.integrators.semi_implicit_euler_step` bit for bit (the tests
  compare whole runs).
- :class:`ManifoldStepper`: RK4 on a configuration manifold (continuous joints, a
  free-flyer vehicle: RKMK4), the configuration moved by the kernel's own
  ``integrate_config`` (checked against ``pinocchio.integrate`` to 1e-14).

A stepper owns one float buffer for its run: the state and stage state, the
stage derivatives, the bounds, the plant's constants, the disturbance tables and
the stored states ``X`` (which :func:`simulate` returns as the results), so that
each stage call passes a few arrays only; and its own Pinocchio ``Data``: two
runs never share scratch space.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..physics.thrusters import poly_thrusts
from . import kernels as K

__all__ = ["CompiledStepper", "ManifoldStepper", "compiled_stepper"]


def compiled_stepper(plant, integrator: str, x0: np.ndarray, steps: int, bounds: np.ndarray, table=None,
                     held=None):
    """A stepper for a run of ``steps`` steps from ``x0`` (:class:`CompiledStepper`, or
    :class:`ManifoldStepper` for RK4 on a configuration manifold), or None when the plant needs the
    general integrators (a time-varying current; semi-implicit Euler on a manifold).

    Parameters
    ----------
    plant : Plant
    integrator : {"rk4", "semi_implicit_euler"}
    x0 : ndarray (nx,)
        The initial state (row 0 of the stepper's ``X``).
    steps : int
        Steps of the run (``X`` has ``steps + 1`` rows, NaN until written).
    bounds : ndarray (nx,)
        ``|x_i| <= bounds[i]`` for a stored state (inf: no bound).
    table : ndarray (2 steps + 3, nv), optional
        ``Delta`` on the half-step grid ``j dt / 2``.
    held : ndarray (steps + 1, nv), optional
        ``Delta`` held over step k.
    """
    if not plant.compiled_dynamics:
        return None
    if plant.layout.euclidean and plant.vehicle_actuation is None:
        if integrator in ("rk4", "semi_implicit_euler"):
            return CompiledStepper(plant, integrator, x0, steps, bounds, table, held)
        return None
    if integrator == "rk4":
        return ManifoldStepper(plant, x0, steps, bounds, table, held)
    return None


def _stage_entry(kernel, args, nu, *extra):
    """A stage kernel's compiled function for the argument types of every call of this run
    (:func:`~uvms_pin.plant.kernels.compiled_entry`): the stage and step numbers (int), dt (float), the
    input (float vector), Pinocchio's ``crba`` and ``nonLinearEffects`` outputs (their types are those of
    this model's every call), the run's integers and buffer, and ``extra`` (e.g. the plant's kernel switches:
    the kernel is compiled without the code they switch off)."""
    m, d, qs, vs, IC2, W = args
    return K.compiled_entry(kernel, 0, 0, 0.0, np.zeros(nu), pin.crba(m, d, qs), pin.nonLinearEffects(m, d, qs, vs),
                            IC2, W, *extra)


def _rk4_stages(stepper, k: int, dt: float, u: np.ndarray) -> int:
    """An RK4 step of a stepper (its ``_stage`` kernel on ``_args``): step k with ``u`` held; 0, or the kernel's
    status (the state is then left as it was). The four stages are written out: one Python loop less a step."""
    crba, nle, stage = pin.crba, pin.nonLinearEffects, stepper._stage
    m, d, qs, vs, IC2, W = stepper._args
    h, f, g = stepper._sw
    return (stage(0, k, dt, u, crba(m, d, qs), nle(m, d, qs, vs), IC2, W, h, f, g)
            or stage(1, k, dt, u, crba(m, d, qs), nle(m, d, qs, vs), IC2, W, h, f, g)
            or stage(2, k, dt, u, crba(m, d, qs), nle(m, d, qs, vs), IC2, W, h, f, g)
            or stage(3, k, dt, u, crba(m, d, qs), nle(m, d, qs, vs), IC2, W, h, f, g))


class _RunBuffer:
    """The buffer ``W`` of one run and the integer constants ``IC2`` that locate its parts
    (its header: the ``HDR_*`` indices of :mod:`uvms_pin.plant.kernels`)."""

    def __init__(self, plant, x0, steps, bounds, table, held, vehicle=None):
        layout = plant.layout
        nx, nv, ndx = layout.nx, layout.nv, layout.ndx
        F, IC, uc = plant.kernel_constants()
        D = np.zeros((0, nv)) if table is None else np.ascontiguousarray(table, dtype=float)
        H = np.zeros((0, nv)) if held is None else np.ascontiguousarray(held, dtype=float)
        Bv, tau, i_zv = (np.zeros((6, 0)), np.zeros(0), nx) if vehicle is None else vehicle
        lie = np.array(layout.lie_v, dtype=np.int64)
        sizes = [("x", nx), ("xs", nx), ("k", 4 * ndx), ("bounds", nx), ("delta", nv), ("inc", ndx),
                 ("F", F.size), ("uc", uc.size), ("D", D.size), ("H", H.size), ("Bv", Bv.size), ("tau", tau.size),
                 ("ws", K.ws_size(IC)), ("X", (steps + 1) * nx)]
        off, o = {}, 0
        for name, size in sizes:
            off[name] = o
            o += size
        W = np.empty(o)
        W[:off["X"]] = 0.0
        W[off["F"]:off["F"] + F.size] = F
        W[off["uc"]:off["uc"] + uc.size] = uc.ravel()
        W[off["D"]:off["D"] + D.size] = D.ravel()
        W[off["H"]:off["H"] + H.size] = H.ravel()
        W[off["Bv"]:off["Bv"] + Bv.size] = np.asarray(Bv, float).ravel()
        W[off["tau"]:off["tau"] + tau.size] = tau
        W[off["bounds"]:off["bounds"] + nx] = bounds
        hdr = [nx, ndx, off["F"], F.size, off["uc"], *uc.shape, off["D"], D.shape[0], off["H"], H.shape[0],
               off["Bv"], Bv.shape[1], off["tau"], tau.size, i_zv, off["X"], steps + 1, IC.size, lie.size,
               off["ws"]]
        assert len(hdr) == K.RUN_HEADER
        self.IC2 = np.ascontiguousarray(np.concatenate([IC, lie, np.array(hdr, dtype=np.int64)]))
        self.W = W
        self.X = W[off["X"]:].reshape(steps + 1, nx)
        self.X[:] = np.nan
        self.X[0] = x0
        self.x = W[0:nx]
        self.xs = W[nx:2 * nx]
        self.x[:] = x0
        self.xs[:] = x0


class CompiledStepper:
    """The stages of one run's steps in the plant's kernel, on a vector-space configuration.

    Parameters
    ----------
    plant : Plant
        Its ``compiled_dynamics`` must be true (a steady current), without a vehicle's actuation.
    integrator : {"rk4", "semi_implicit_euler"}
    x0, steps, bounds, table, held
        As :func:`compiled_stepper`.

    Attributes
    ----------
    X : ndarray (steps + 1, nx)
        The run's states: row 0 is ``x0``, row ``k + 1`` is written by step k.
    x : ndarray (nx,)
        The current state (a view of the buffer: overwritten by every step).
    xs : ndarray (nx,)
        After a failed step: the candidate state that failed.
    """

    def __init__(self, plant, integrator, x0, steps, bounds, table=None, held=None):
        buf = _RunBuffer(plant, x0, steps, bounds, table, held)
        nq, nv = plant.layout.nq, plant.layout.nv
        self._model = plant.model
        self._pd = plant.create_data().pin_data
        self._IC2, self.W, self.X, self.x, self.xs = buf.IC2, buf.W, buf.X, buf.x, buf.xs
        self._qs, self._vs = self.xs[:nq], self.xs[nq:nq + nv]
        self._q, self._v = self.x[:nq], self.x[nq:nq + nv]
        self._args = (self._model, self._pd, self._qs, self._vs, self._IC2, self.W)
        self._sw = plant.kernel_switches
        self._euler_sw = self._sw[:2]
        if integrator == "rk4":
            self._stage = _stage_entry(K.rk4_stage, self._args, plant.layout.nu, *self._sw)
        self.step = self._rk4 if integrator == "rk4" else self._euler

    _rk4 = _rk4_stages

    def _euler(self, k: int, dt: float, u: np.ndarray) -> int:
        m, d, q, v = self._model, self._pd, self._q, self._v
        return K.euler_stage(k, dt, u, pin.crba(m, d, q), pin.nonLinearEffects(m, d, q, v), self._IC2, self.W,
                             *self._euler_sw)


class ManifoldStepper:
    """RK4 steps of a plant whose configuration is a manifold, in compiled stages (RKMK4 on free flyers).

    As :class:`CompiledStepper` (same parameters and attributes; RK4 only); a floating vehicle's thrusters
    or body-wrench actuator are evaluated in the same kernel call, given their held command's input
    (``vehicle_actuation.kernel_input``) once per step.
    """

    def __init__(self, plant, x0, steps, bounds, table=None, held=None):
        layout = plant.layout
        veh = plant.vehicle_actuation
        vehicle = None
        if veh is not None:
            Bv, tau = veh.kernel_arrays()
            vehicle = (Bv, tau, layout.nx - veh.nz)
        buf = _RunBuffer(plant, x0, steps, bounds, table, held, vehicle)
        nq, nv = layout.nq, layout.nv
        self._model = plant.model
        self._pd = plant.create_data().pin_data
        self._IC2, self.W, self.X, self.x, self.xs = buf.IC2, buf.W, buf.X, buf.x, buf.xs
        self._qs, self._vs = self.xs[:nq], self.xs[nq:nq + nv]
        self._veh = veh
        self._n_u = layout.nu - (0 if veh is None else veh.nu)
        self._args = (self._model, self._pd, self._qs, self._vs, self._IC2, self.W)
        self._sw = plant.kernel_switches
        if veh is None:
            self._stage = _stage_entry(K.rk4_stage, self._args, self._n_u, *self._sw)
            self.step = self._step
        else:
            self._thrusts = _thrust_writer(veh)
            self._stage = _stage_entry(K.rk4_stage_vehicle, self._args, self._n_u, self._thrusts(np.zeros(veh.nu)))
            self._u = None
            self.step = self._step_vehicle

    _step = _rk4_stages

    def _step_vehicle(self, k: int, dt: float, u: np.ndarray) -> int:
        """:func:`_rk4_stages` with ``u = (the arm's inputs, the vehicle's commands)``; the commands' steady thrusts are
        evaluated once for the four stages."""
        if u is not self._u:                 # views of the input, made once per array (a run holds one)
            self._u, self._ua, self._uv = u, u[:self._n_u], u[self._n_u:]
        crba, nle, stage = pin.crba, pin.nonLinearEffects, self._stage
        m, d, qs, vs, IC2, W = self._args
        ua, vin = self._ua, self._thrusts(self._uv)
        return (stage(0, k, dt, ua, crba(m, d, qs), nle(m, d, qs, vs), IC2, W, vin)
                or stage(1, k, dt, ua, crba(m, d, qs), nle(m, d, qs, vs), IC2, W, vin)
                or stage(2, k, dt, ua, crba(m, d, qs), nle(m, d, qs, vs), IC2, W, vin)
                or stage(3, k, dt, ua, crba(m, d, qs), nle(m, d, qs, vs), IC2, W, vin))


def _thrust_writer(veh):
    """``write(u) -> f``: the vehicle actuation's ``kernel_input`` of the held commands ``u`` (a contiguous float
    vector), into one array it returns each time (overwritten by the next call); thrusters' polynomial curves
    are evaluated by the compiled :func:`~uvms_pin.physics.thrusters.poly_thrusts` without type dispatch."""
    polynomials = getattr(veh, "polynomial_table", None)      # thrusters have one; a body wrench has not
    table = np.zeros((0, 0)) if polynomials is None else polynomials()
    out = np.empty(veh.kernel_input(np.zeros(veh.nu)).shape[0])
    if not table.shape[0]:
        def write(u):
            out[:] = veh.kernel_input(u)
            return out
        return write
    poly = K.compiled_entry(poly_thrusts, table, out, out)

    def write(u):
        poly(table, u, out)                  # clips each command to [-1, 1] itself
        return out
    return write
