"""The fixed-step simulation loop (docs/model.md §6): plant + digital controller + reference -> Results.

The plant is integrated with a fixed step ``dt`` (RK4 by default). The
controller is digital: it runs every ``control_period`` (a whole multiple of
``dt``), sees the measured state at that instant, and its voltage is held
until the next control instant. Runs are deterministic: no clock, no global
random state.

The controller is bound to the plant's state layout once (``controller.bind(
plant.layout)``: its sizes, joint names and the robot's nominal description --
never the plant object and its true parameters) and reads a
:class:`~uvms_pin.control.base.Measurement` ``(q, v, z)``. The disturbance
``Delta(t)`` is an input of the run: given here, or carried by the plant (one
of the two).

Row ``k`` of the Results is the instant ``t_k = k dt``: the state there, the
input the plant received from there on (``u``, after the drive's limits) and
the one commanded (``u_cmd``), the references there, and the controller's
signals after its update there.

A bound controller may offer ``run_loop``: its control step compiled for the run
(:class:`~uvms_pin.control.base.RunLoop`, one compiled call per control instant,
no per-step Python objects). The simulator takes it when the plant has a compiled
stepper and the drive has no current limit; the results are those of the
``update_trusted`` loop to the last bit.

A run that leaves the valid region (a non-finite state, or a state beyond the
stated bounds) stops; with ``on_divergence="raise"`` (default) a
:class:`~uvms_pin.errors.SimulationDiverged` carries the Results up to the
last valid sample, with ``"return"`` those Results are returned with
``status == "diverged"``. Ctrl-C raises
:class:`~uvms_pin.errors.SimulationInterrupted` with the Results so far.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..control.base import Measurement, all_finite
from ..errors import (ParameterError, SimulationDiverged, SimulationInterrupted, StateError,
                     caused_by_interrupt)
from ..disturbance import Sum
from ..plant.kernels import STATUS_OUT_OF_BOUNDS, STATUS_TEXT
from ..plant.plant import size_disturbance
from ..plant.stepper import compiled_stepper
from .drive import Drive
from .integrators import STEPPERS, TRUSTED_STEPPERS
from .results import Results, check_memory

__all__ = ["DivergenceBounds", "TabulatedDisturbance", "simulate", "compare"]


@dataclass(frozen=True)
class DivergenceBounds:
    """A run is stopped when a state leaves these bounds (or is not finite).

    Attributes
    ----------
    q : float
        Largest ``|q|`` entry (rad or m), default 100 (about 16 turns).
    v : float
        Largest ``|v|`` entry (rad/s or m/s), default 1000.
    I : float
        Largest actuator state ``|z|`` entry (A for motor currents), default 1e5.
    """

    q: float = 100.0
    v: float = 1000.0
    I: float = 1e5

    def __post_init__(self):
        for name in ("q", "v", "I"):
            val = getattr(self, name)
            if not (isinstance(val, (int, float)) and val > 0):
                raise ParameterError(f"DivergenceBounds.{name} must be > 0, got {val!r}")

    def vector(self, layout) -> np.ndarray:
        """The bound of every state entry (nx,) of a :class:`~uvms_pin.plant.state.StateLayout`."""
        b = np.empty(layout.nx)
        b[:layout.nq] = self.q
        b[layout.nq:layout.nq + layout.nv] = self.v
        b[layout.nq + layout.nv:] = self.I
        return b


@njit(cache=True)
def _store_checked(X, k, x, bound):
    """Store ``x`` as row k of X if every entry is finite and within its bound.

    Returns the index of the first offending entry (row k is then left as it
    was), or -1 when the row was stored.
    """
    for i in range(x.shape[0]):
        if not abs(x[i]) <= bound[i]:
            return i
    for i in range(x.shape[0]):
        X[k, i] = x[i]
    return -1


@njit(cache=True)
def _store_control(U, Ucmd, k, u, u_cmd):
    """Row k of the applied and the commanded inputs, in one compiled call."""
    for i in range(u.shape[0]):
        Ucmd[k, i] = u_cmd[i]
        U[k, i] = u[i]


def _quantity(i: int, layout, x: np.ndarray, bound: np.ndarray) -> str:
    zn = [f"I[{s[:-2]}]" if s.endswith(".I") else f"z[{s}]" for s in layout.z_names]
    names = [f"q[{s}]" for s in layout.q_names] + [f"v[{s}]" for s in layout.v_names] + zn
    val = x[i]
    what = "is not finite" if not math.isfinite(val) else f"= {val:.4g} exceeds the bound {bound[i]:.4g}"
    return f"{names[i]} {what}"


def _controller_failure(t: float, exc: BaseException) -> str:
    """The message of a controller that failed at ``t`` with ``exc``."""
    return f"the controller failed at t = {t:.6g} s: {type(exc).__name__}: {exc}"


def _step_failure(st: int, t_list, k: int, layout, xs: np.ndarray, bvec: np.ndarray) -> str:
    """The message of a compiled step's non-zero status ``st`` in the step from ``t_list[k]``."""
    if st >= STATUS_OUT_OF_BOUNDS:
        i = st - STATUS_OUT_OF_BOUNDS
        return f"diverged at t = {t_list[k + 1]:.6g} s: {_quantity(i, layout, xs, bvec)}"
    return f"diverged in the step from t = {t_list[k]:.6g} s: {STATUS_TEXT[st]}"


def _grid(duration: float, dt: float, control_period: float | None):
    for name, val in (("duration", duration), ("dt", dt)):
        if not (isinstance(val, (int, float, np.floating)) and math.isfinite(val) and val > 0):
            raise ParameterError(f"{name} must be a positive number of seconds, got {val!r}")
    steps = int(round(duration / dt))
    if abs(steps * dt - duration) > 1e-9 * max(1.0, duration):
        raise ParameterError(f"duration {duration} s is not a whole number of steps dt = {dt} s; "
                             f"use duration = {steps * dt:g} s or another dt")
    T = dt if control_period is None else control_period
    if not (isinstance(T, (int, float, np.floating)) and math.isfinite(T) and T > 0):
        raise ParameterError(f"control_period must be a positive number of seconds, got {T!r}")
    m = int(round(T / dt))
    if m < 1 or abs(m * dt - T) > 1e-9 * T:
        raise ParameterError(f"control_period {T} s must be a whole multiple of dt = {dt} s "
                             f"(e.g. {max(m, 1) * dt:g} s)")
    return steps, m, m * dt


class TabulatedDisturbance:
    """``Delta(t)`` precomputed on the half-step grid ``t = j dt / 2`` that RK4 visits.

    Off-grid times fall back to the profile itself, so the values are exact.
    """

    def __init__(self, profile, n: int, steps: int, dt: float):
        self.n = n
        self.profile = profile
        self.h = 0.5 * dt
        th = np.arange(2 * steps + 3) * self.h
        many = getattr(profile, "sample_many", None)
        table = np.asarray(many(th) if many is not None else [profile(t) for t in th], dtype=float)
        self.table = np.ascontiguousarray(table.reshape(len(th), n))

    def value_at(self, t):
        """``Delta(t)`` (n,), from the table on the half-step grid (not to be modified)."""
        return self(t)

    def __call__(self, t):
        j = int(round(t / self.h))
        if 0 <= j < self.table.shape[0] and abs(j * self.h - t) <= 1e-12 * max(1.0, t):
            return self.table[j]
        return np.asarray(self.profile(t), dtype=float)


def simulate(plant, controller, reference, *, disturbance=None, duration: float | None = None, dt: float = 1e-3,
             control_period: float | None = None, integrator: str = "rk4", x0=None, initial_offset=None,
             bounds: DivergenceBounds | None = None, on_divergence: str = "raise", progress=None,
             label: str | None = None, meta: dict | None = None) -> Results:
    """Run a closed loop with a fixed step.

    Parameters
    ----------
    plant : Plant
    controller : Controller
        ``bind(layout)`` gives the bound controller: ``initial_state()``,
        ``update(t, meas, ref, state, period)``, ``signals(state)``.
    reference : JointReference
        ``sample_many(ts) -> (Q_d (N, nq), V_d (N, nv), A_d (N, nv))``, ``path.position(ts)``, ``duration``.
    disturbance : profile t -> (nv,), optional
        ``Delta(t)`` of this run (docs/model.md §3); or carried by the plant (not both).
        An unsized profile (``Pulse(200, 1.7, 0.1)``) is sized to the robot.
    duration : float, optional
        Seconds; default the reference's duration.
    dt : float
        Integration step (s), default 1 ms.
    control_period : float, optional
        Control period (s), a whole multiple of dt; default dt.
    integrator : {"rk4", "semi_implicit_euler"}
    x0 : array (nx,), optional
        Initial state; default: at rest at ``q_d(0) (+) initial_offset`` with zero actuator state.
    initial_offset : array (nv,), optional
        Added to ``q_d(0)`` (rad), in the tangent space.
    bounds : DivergenceBounds, optional
    on_divergence : {"raise", "return"}
    progress : callable(fraction: float) or None
        Called about every 1 % of the run (and at the end).
    label : str, optional
        Controller label stored in the Results (default ``controller.label``).
    meta : dict, optional
        Extra JSON-serializable metadata stored in ``Results.meta``.

    Returns
    -------
    Results
        Time-major arrays with ``steps + 1`` rows.

    Raises
    ------
    SimulationDiverged
        (``on_divergence="raise"``) the state left the bounds; ``.results`` has the run so far.
    SimulationInterrupted
        Ctrl-C; ``.results`` has the run so far.
    ParameterError, StepSizeError
        Bad duration, dt, control period, integrator, a controller of another size, or two disturbances.
    """
    if integrator not in STEPPERS:
        raise ParameterError(f"integrator must be one of {sorted(STEPPERS)}, got {integrator!r}")
    if on_divergence not in ("raise", "return"):
        raise ParameterError(f"on_divergence must be 'raise' or 'return', got {on_divergence!r}")
    if disturbance is not None and plant.disturbance is not None:
        raise ParameterError("the disturbance is given twice (to the Plant and to simulate); give it once")
    step = TRUSTED_STEPPERS[integrator]       # dt, x0 and every input are checked here, once
    duration = float(reference.duration if duration is None else duration)
    steps, m, T = _grid(duration, dt, control_period)
    layout = plant.layout
    check_memory(steps * dt, dt, nq=layout.nq, nv=layout.nv, nz=layout.nz, nu=layout.nu, what="this run")
    plant.check_step(dt)
    nq, nv, nx, nu = layout.nq, layout.nv, layout.nx, layout.nu
    bounds = DivergenceBounds() if bounds is None else bounds
    bvec = bounds.vector(layout)
    bound = controller.bind(layout)

    ts = np.arange(steps + 1) * dt
    profile = plant.disturbance if disturbance is None else size_disturbance(disturbance, nv, layout.v_names)
    table, held = None, None
    if profile is not None:
        terms = profile.terms if isinstance(profile, Sum) else (profile,)
        sampled = [p for p in terms if not getattr(p, "held", False)]
        kept = [p for p in terms if getattr(p, "held", False)]
        if kept:                       # held over each step: passed to the integrator as a constant delta
            held = np.ascontiguousarray(sum(p.sample_many(ts) for p in kept))
        if sampled:                    # sampled at every stage: the same model, with the profile tabulated
            table = TabulatedDisturbance(sampled[0] if len(sampled) == 1 else Sum(tuple(sampled)), nv, steps, dt)
        plant = plant.replace(disturbance=table)
    Qd, Vd, Ad = reference.sample_many(ts)
    Pd = reference.path.position(ts)
    if np.shape(Qd) != (steps + 1, nq) or np.shape(Vd) != (steps + 1, nv):
        raise ParameterError(f"the reference gives q_d of shape {np.shape(Qd)[1:]} and v_d of shape "
                             f"{np.shape(Vd)[1:]} but the plant has nq={nq}, nv={nv}; build the reference "
                             "for this robot")
    if x0 is None:
        q0 = Qd[0].copy()
        if initial_offset is not None:
            off = np.asarray(initial_offset, float)
            if off.shape != (nv,) or not np.all(np.isfinite(off)):
                raise ParameterError(f"initial_offset must be {nv} finite angles (rad), got {initial_offset!r}")
            q0 = q0 + off if layout.euclidean else layout.q_from_tangent(layout.q_tangent(q0) + off)
        x = plant.state(q0)
    else:
        x = np.array(x0, dtype=float)
        if x.shape != (nx,) or not np.all(np.isfinite(x)):
            raise StateError(f"x0 must be {nx} finite numbers (q ({nq}), v ({nv}), z ({layout.nz})), got shape "
                             f"{x.shape}")

    fast = compiled_stepper(plant, integrator, x, steps, bvec, None if table is None else table.table, held)
    if fast is not None:
        X = fast.X                           # the stepper's buffer holds the stored states
    else:
        X = np.full((steps + 1, nx), np.nan)
        X[0] = x
    drive = Drive(plant, step, dt, m)
    passthrough = drive.unlimited and not drive.limits_current
    u_shape = (nu,)
    state = bound.initial_state()
    signal_names = tuple(bound.signals(state))
    run = None
    make_run = getattr(bound, "run_loop", None)
    if fast is not None and not drive.limits_current and make_run is not None:
        run = make_run(state, fast.x, (Qd, Vd, Ad), T, steps)   # the controller's compiled fast path
        if run is not None and (run.signal_names != signal_names or np.shape(drive.u_max) not in ((), u_shape)):
            run = None
        if run is not None:
            run.limit_voltage(drive.u_max)
    if run is not None:
        U, Ucmd, S = run.U, run.U_cmd, run.S
    else:
        U = np.full((steps + 1, nu), np.nan)
        Ucmd = np.full((steps + 1, nu), np.nan)
        S = np.zeros((steps + 1, len(signal_names)))
    sig_row = np.zeros(len(signal_names))
    status, message, last = "complete", "", steps
    info_cause = None
    every = max(1, (steps + 1) // 100)
    u = u_cmd = np.zeros(nu)
    t_list = ts.tolist()                     # Python floats: cheaper arithmetic in the hot loop
    refs = list(zip(Qd, Vd, Ad)) if run is None else None   # row views, made once (0.25 us a row)
    i_v, i_z = nq, nq + nv
    t0 = time.perf_counter()
    k = 0
    update = bound.update_trusted
    signals = bound.signals
    if fast is not None:
        x = fast.x                           # the stepper's state: overwritten in place by each step
        meas = Measurement(x[:i_v], x[i_v:i_z], x[i_z:])
        fast_step = fast.step
    try:
        if run is not None:
            # The compiled loop: each control step is the controller's run.update(k), which reads x and
            # the reference row k and writes u (the command within the drive's voltage limit), the rows
            # U[k], U_cmd[k] and S[k].
            run_update, u = run.update, run.u
            for k in range(steps + 1):
                if k % m == 0:
                    try:
                        code = run_update(k)
                        if code:
                            raise run.error(code)
                    except (ParameterError, KeyboardInterrupt):
                        raise
                    except Exception as exc:      # the controller failed: like a divergence, keep the run so far
                        if caused_by_interrupt(exc):
                            raise
                        status, last, info_cause = "diverged", k - 1, "controller"
                        message = _controller_failure(t_list[k], exc)
                        break
                else:
                    run.hold(k)
                if progress is not None and k % every == 0:
                    progress(k / steps if steps else 1.0)
                if k == steps:
                    break
                st = fast_step(k, dt, u)
                if st:
                    status, last = "diverged", k
                    message = _step_failure(st, t_list, k, layout, fast.xs, bvec)
                    break
        else:
            for k in range(steps + 1):
                t = t_list[k]
                if k % m == 0:
                    if fast is None:
                        meas = Measurement(x[:i_v], x[i_v:i_z], x[i_z:])
                    try:
                        u_cmd, state = update(t, meas, refs[k], state, T)
                        u_cmd = np.ascontiguousarray(u_cmd, dtype=float)
                        if u_cmd.shape == u_shape and not all_finite(u_cmd):
                            raise StateError(f"the command is not finite: {u_cmd.tolist()}")
                    except (ParameterError, KeyboardInterrupt):
                        raise
                    except Exception as exc:          # the controller failed: like a divergence, keep the run so far
                        if caused_by_interrupt(exc):
                            raise
                        status, last = "diverged", k - 1
                        message = _controller_failure(t, exc)
                        info_cause = "controller"
                        break
                    if u_cmd.shape != u_shape:
                        raise ParameterError(f"the controller returned an input of shape {u_cmd.shape}; the plant "
                                             f"takes {u_shape} ({', '.join(layout.u_names)})")
                    try:
                        u = u_cmd if passthrough else drive.applied(t, x, u_cmd, None if held is None else held[k])
                    except StateError as exc:
                        _store_control(U, Ucmd, k, drive.clip(u_cmd), u_cmd)
                        status, last = "diverged", k
                        message = f"diverged in the control period from t = {t:.6g} s: {str(exc).split('; x = ')[0]}"
                        break
                    if signal_names:
                        sig = signals(state)
                        sig_row = [sig[s] for s in signal_names]
                _store_control(U, Ucmd, k, u, u_cmd)
                if signal_names:
                    S[k] = sig_row
                if progress is not None and k % every == 0:
                    progress(k / steps if steps else 1.0)
                if k == steps:
                    break
                if fast is not None:
                    st = fast_step(k, dt, u)
                    if st:
                        status, last = "diverged", k
                        message = _step_failure(st, t_list, k, layout, fast.xs, bvec)
                        break
                    continue
                try:
                    xn = step(plant, t, x, u, dt) if held is None else step(plant, t, x, u, dt, held[k])
                except StateError as exc:
                    status, last = "diverged", k
                    message = f"diverged in the step from t = {t:.6g} s: {str(exc).split('; x = ')[0]}"
                    break
                i = _store_checked(X, k + 1, xn, bvec)
                if i >= 0:
                    status, last = "diverged", k
                    message = f"diverged at t = {t_list[k + 1]:.6g} s: {_quantity(i, layout, xn, bvec)}"
                    break
                x = xn
    except (KeyboardInterrupt, SystemError) as exc:
        # Ctrl-C that lands inside compiled code surfaces as a SystemError caused by KeyboardInterrupt
        if not caused_by_interrupt(exc):
            raise
        status, last = "interrupted", k - 1
        message = f"interrupted at t = {ts[max(k - 1, 0)]:.6g} s"
    if progress is not None and status == "complete":
        progress(1.0)
    K = last + 1
    info = {"status": status, "message": message, "dt": dt, "control_period": T, "integrator": integrator,
            "duration": duration, "wall_time": time.perf_counter() - t0, **dict(meta or {})}
    if info_cause is not None:
        info["cause"] = info_cause
    D = table.table[0:2 * K - 1:2].copy() if table is not None and K else np.zeros((K, nv))
    if held is not None:
        D = D + held[:K]
    # Results copies every array it is given: the records own their memory, not the run's buffers
    res = Results(t=ts[:K], q=X[:K, :nq], v=X[:K, nq:nq + nv], z=X[:K, nq + nv:], u=U[:K], u_cmd=Ucmd[:K],
                  q_d=Qd[:K], v_d=Vd[:K], p=plant.ee_positions(X[:K, :nq]) if K else np.zeros((0, 3)),
                  p_d=Pd[:K], delta=D, signals={s: S[:K, i] for i, s in enumerate(signal_names)},
                  controller=label or getattr(controller, "label", type(controller).__name__),
                  joint_names=layout.v_names, q_names=layout.q_names, z_names=layout.z_names,
                  u_names=layout.u_names, meta=info)
    if status == "diverged" and on_divergence == "raise":
        raise SimulationDiverged(message + "; the Results up to then are in .results",
                                 time=float(ts[last]), quantity=message.split(": ", 1)[-1], results=res)
    if status == "interrupted":
        raise SimulationInterrupted(message + "; the Results up to then are in .results",
                                    time=float(ts[max(last, 0)]), results=res)
    return res


def compare(plant, controllers, reference, **kwargs) -> dict:
    """Run several controllers on one plant and reference; returns ``{label: Results}``.

    ``controllers`` is a sequence of controllers (labels must be distinct) or
    a mapping label -> controller. Keyword arguments go to :func:`simulate`.
    """
    items = list(controllers.items()) if hasattr(controllers, "items") else [
        (getattr(c, "label", type(c).__name__), c) for c in controllers]
    labels = [k for k, _ in items]
    if len(set(labels)) != len(labels):
        raise ParameterError(f"controller labels must be distinct, got {labels}; pass a dict label -> controller")
    return {lab: simulate(plant, c, reference, label=lab, **kwargs) for lab, c in items}
