"""The composite UVMS controller: station keeping on the vehicle, a paper controller on the arm (docs/model.md §10).

::

    ctrl = UVMSController(vehicle=StationKeeping(), arm=NFTSMController())
    bound = ctrl.bind(plant.layout)          # the floating layout: q (7 + n), v (6 + n), z
    u, state = bound.update(t, Measurement(q, v, z), (q_d, v_d, a_d), bound.initial_state(), T)
    # u = (arm motor voltages (n), thruster commands (n_t))

The arm controller runs unchanged, bound to a fixed-base **arm sub-layout**
(``StateLayout(arm, DCMotors().sized(n))`` on ``layout.description.arm.load()``), so it
builds its own nominal fixed-base arm model and sees only the arm's part of the
measurement (``q[7:]``, ``v[6:]``, the motor currents ``z[:n]``) and of the reference
(``q_d[7:]``, ``v_d[6:]``, ``a_d[6:]``): the vehicle's influence on the arm is its
disturbance, the paper's Delta. The station keeper is bound to the full floating layout.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
import pinocchio as pin

from ..errors import ParameterError, StateError
from ..physics.actuation import DCMotors
from ..plant.state import StateLayout
from ..plant.kernels import compiled_entry
from .base import Measurement, RunLoop, check_measurement, check_period, check_reference
from .kernels import STATUS_NAMES, STATUS_WRENCH, uvms_run_step
from .nominal import RIGID_TERMS
from .vehicle import StationKeeping

__all__ = ["UVMSController", "UVMSState"]


class UVMSState(NamedTuple):
    """Joint state of the composite controller: the arm controller's and the station keeper's."""

    arm: Any
    vehicle: Any


class UVMSController:
    """Station keeping plus an arm controller on a floating UVMS (docs/model.md §10).

    Parameters
    ----------
    vehicle : StationKeeping
        The station keeper (bound to the full floating layout).
    arm : controller
        ``NFTSMController()``, ``NNController()``, ``PDController(...)`` or any controller with
        ``bind(layout)``: bound to the fixed-base arm sub-layout.
    arm_actuation : DCMotors or DirectTorque, optional
        The arm's actuation in the sub-layout (default ``DCMotors()``, sized to the arm): its
        ``nu`` inputs lead the plant's input, its ``nz`` states lead the plant's ``z``.
    label : str, optional
        Default: the arm controller's label (tables compare arm controllers).

    Attributes (after bind)
    -----------------------
    arm : bound arm controller
    vehicle : bound StationKeeping
    arm_layout : StateLayout
        The fixed-base arm sub-layout.
    n : int
        ``layout.nv`` (6 + arm joints).
    nu : int
        Arm inputs + vehicle outputs.
    """

    def __init__(self, vehicle: StationKeeping | None = None, arm=None, *, arm_actuation=None,
                 label: str | None = None):
        vehicle = StationKeeping() if vehicle is None else vehicle
        if not isinstance(vehicle, StationKeeping):
            raise ParameterError(f"vehicle must be a uvms_pin.control.vehicle.StationKeeping, got "
                                 f"{type(vehicle).__name__}")
        if arm is None or not callable(getattr(arm, "bind", None)):
            raise ParameterError("arm must be an arm controller with bind(layout), e.g. NFTSMController(), "
                                 f"NNController() or PDController(); got {type(arm).__name__}")
        self.vehicle, self.arm = vehicle, arm
        self.arm_actuation = DCMotors() if arm_actuation is None else arm_actuation
        self.label = str(label) if label is not None else str(getattr(arm, "label", "UVMS"))
        self.layout = self.arm_layout = None
        self.n = self.nu = None

    @property
    def is_bound(self) -> bool:
        """True once :meth:`bind` made this object."""
        return self.layout is not None

    def bind(self, layout) -> "UVMSController":
        """A new composite, the station keeper bound to ``layout`` and the arm controller to its arm sub-layout.

        Raises
        ------
        ParameterError
            ``layout`` is not a floating UVMS with its arm after the free flyer; the arm controller
            does not fit the arm (the message names both sizes); or the plant's input size is not
            the arm's inputs plus the vehicle's outputs.
        """
        desc = getattr(layout, "description", None)
        if tuple(getattr(layout, "lie_v", ())) != (0,) or getattr(desc, "vehicle", None) is None:
            raise ParameterError("UVMSController needs a floating UVMS layout (a vehicle on a free-flyer root "
                                 "carrying an arm, uvms_pin.model.robot.load_uvms); for a fixed-base arm use the "
                                 "arm controller alone")
        nv = int(layout.nv)
        n = nv - 6
        if tuple(layout.arm_v) != tuple(range(6, nv)) or n < 1:
            raise ParameterError(f"UVMSController expects the arm's joints right after the free flyer (v[6:]), "
                                 f"got arm velocity indices {tuple(layout.arm_v)} of nv = {nv}")
        arm_robot = desc.arm.load()
        if (arm_robot.nv, arm_robot.nq) != (n, int(layout.nq) - 7):
            raise ParameterError(f"the arm description loads a robot of nq = {arm_robot.nq}, nv = {arm_robot.nv}, "
                                 f"but the floating layout carries nq = {int(layout.nq) - 7}, nv = {n} arm "
                                 "coordinates; build the UVMS from this arm")
        arm_layout = StateLayout(arm_robot, self.arm_actuation.sized(n))
        try:
            arm = self.arm.bind(arm_layout)
        except ParameterError as exc:
            raise ParameterError(f"the arm controller does not fit the UVMS's arm ({n} joints, the arm "
                                 f"sub-layout nq = {arm_layout.nq}, nv = {n}, nu = {arm_layout.nu}): {exc}") from exc
        vehicle = self.vehicle.bind(layout)
        nu = int(arm_layout.nu) + int(vehicle.nu)
        if int(layout.nu) != nu:
            raise ParameterError(f"the plant takes nu = {layout.nu} inputs, but {self.label} outputs {arm_layout.nu} "
                                 f"arm inputs + {vehicle.nu} vehicle outputs ({vehicle.output}) = {nu}; build the "
                                 "plant with the vehicle's actuation (its thrusters, or a body wrench with "
                                 "StationKeeping(output='wrench'))")
        if int(layout.nz) < int(arm_layout.nz):
            raise ParameterError(f"the plant has nz = {layout.nz} actuator states, fewer than the arm's "
                                 f"{arm_layout.nz} ({type(self.arm_actuation).__name__}); give the composite the "
                                 "plant's arm actuation (arm_actuation=...)")
        bound = UVMSController.__new__(UVMSController)
        bound.__dict__.update(self.__dict__)
        bound.arm, bound.vehicle, bound.layout, bound.arm_layout = arm, vehicle, layout, arm_layout
        bound.n, bound.nu = nv, nu
        bound._nza, bound._nua = int(arm_layout.nz), int(arm_layout.nu)
        return bound

    def _require_bound(self):
        if self.layout is None:
            raise StateError("UVMSController is not bound to a robot yet: use bound = controller.bind(plant.layout), "
                             "then bound.initial_state() and bound.update()")

    def initial_state(self) -> UVMSState:
        """Both controllers' initial states."""
        self._require_bound()
        return UVMSState(self.arm.initial_state(), self.vehicle.initial_state())

    def update(self, t, meas, ref, state, period):
        """One control step with every input checked (full-width ``meas`` and ``ref`` of the floating layout).

        Raises
        ------
        StateError
            Not bound, wrong shapes, non-finite entries, or a state that is not a :class:`UVMSState`.
        """
        self._require_bound()
        L = self.layout
        meas = check_measurement(meas, int(L.nq), int(L.nv), int(L.nz))
        ref = check_reference(ref, int(L.nq), int(L.nv))
        T = check_period(period)
        if not isinstance(state, UVMSState):
            raise StateError(f"state must be a UVMSState (from initial_state()), got {type(state).__name__}")
        q, v, z = meas
        q_d, v_d, a_d = ref
        u_arm, s_arm = self.arm.update(t, Measurement(q[7:], v[6:], z[:self._nza]), (q_d[7:], v_d[6:], a_d[6:]),
                                       state.arm, T)
        u_veh, s_veh = self.vehicle.update(t, meas, ref, state.vehicle, T)
        return np.concatenate([u_arm, u_veh]), UVMSState(s_arm, s_veh)

    def update_trusted(self, t, meas, ref, state, period):
        """One control step without input checks.

        Parameters
        ----------
        t : float
            Time (s).
        meas : Measurement
            ``(q (7 + n,), v (6 + n,), z (nz,))`` of the UVMS.
        ref : tuple of 3 ndarray
            ``(q_d (nq,), v_d (nv,), a_d (nv,))``: vehicle set-point (pose, twist) then the arm's joint references.
        state : UVMSState
        period : float
            Control period (s).

        Returns
        -------
        u : ndarray (nu,)
            ``(arm inputs (n), vehicle outputs (n_t or 6))``, a new array.
        new_state : UVMSState
        """
        q_d, v_d, a_d = ref
        cached = self.__dict__.get("_arm_view")
        if cached is not None and cached[0] is meas:       # simulate passes one Measurement of its state views
            arm_meas = cached[1]
        else:
            q, v, z = meas
            arm_meas = Measurement(q[7:], v[6:], z[:self._nza])
            self.__dict__["_arm_view"] = (meas, arm_meas)
        u_arm, s_arm = self.arm.update_trusted(t, arm_meas, (q_d[7:], v_d[6:], a_d[6:]), state.arm, period)
        u_veh, s_veh = self.vehicle.update_trusted(t, meas, ref, state.vehicle, period)
        return np.concatenate([u_arm, u_veh]), UVMSState(s_arm, s_veh)

    def run_loop(self, state, x, reference, period, steps):
        """The simulator's fast path: :meth:`update_trusted` for one run in one compiled call per control
        step (:class:`~uvms_pin.control.base.RunLoop`, :func:`~uvms_pin.control.kernels.uvms_run_step`), the
        Pinocchio calls of both nominal models made just before it.

        Returns None (the simulator then calls :meth:`update_trusted`) unless the arm controller is a
        cascade law with a compiled form (NN, NN-NFTSM on revolute joints with their own nominal) and the
        station keeper's is compiled too (no feed-forward, compiled thrust curves or a body wrench).
        """
        arm_parts = getattr(self.arm, "compiled_parts", lambda: None)()
        veh_parts = self.vehicle.compiled_parts()
        names = tuple(self.signals(state))
        if arm_parts is None or veh_parts is None or len(names) != 6:
            return None
        params, terms, rigid = arm_parts
        P, (mv, dv, buoyancy) = veh_parts
        gravity_v = pin.computeGeneralizedGravity
        arm, veh = state
        consts = np.concatenate([[len(params), self._nza, self._nua], params, P])
        run = RunLoop(consts, (arm.W1_hat, arm.W2_hat, veh.integral, veh.error, veh.wrench, [veh.scale]), self.nu,
                      names, reference, period, steps)
        buf, nq, nv = run.buffer, int(self.layout.nq), int(self.layout.nv)
        q, qa, va = x[:nq], x[7:nq], x[nq + 6:nq + nv]
        law = compiled_entry(uvms_run_step, buf, x, *terms(qa, va), gravity_v(mv, dv, q), buoyancy(q), 0)  # types
        wrench = run.state[4]

        if rigid is not None:         # the arm nominal's three Pinocchio calls made here (CascadeNNController.run_loop)
            m, d = rigid
            crba, coriolis, gravity = RIGID_TERMS

            def update(k):
                return law(buf, x, crba(m, d, qa), coriolis(m, d, qa, va), gravity(m, d, qa), gravity_v(mv, dv, q),
                           buoyancy(q), k)
        else:
            def update(k):
                M, C, g = terms(qa, va)
                return law(buf, x, M, C, g, gravity_v(mv, dv, q), buoyancy(q), k)

        run.update = update
        messages = {code: f"{self.arm.label}: non-finite entries in {text}" for code, text in STATUS_NAMES.items()}
        messages[STATUS_WRENCH] = lambda: (f"{self.vehicle.label}: non-finite desired wrench {wrench} "
                                           "(check meas and ref)")
        run.on_error(messages)
        return run

    def signals(self, state) -> dict:
        """The arm controller's signals and the station keeper's, merged (names do not collide)."""
        out = dict(self.arm.signals(state.arm))
        for k, val in self.vehicle.signals(state.vehicle).items():
            out[k if k not in out else f"vehicle.{k}"] = val
        return out

    def __repr__(self) -> str:
        return f"UVMSController(vehicle={self.vehicle!r}, arm={self.arm!r}, label={self.label!r})"
