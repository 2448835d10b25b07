"""The plant: robot + water + actuation, as a continuous-time system ``dx = f(t, x, u)`` (docs/model.md §2).

    (M + M_A) v' + C v + h_A + G - G_B - tau_D + Delta = tau(z, u)           (2.1)
    L_e I' + R_e I + K_e v = u        (DC motors: z = I, tau = K_me I)      (2.2), (2.3)

The state ``x = (q, v, z)`` and its tangent derivative ``(v, v', z')`` of size
``2 nv + nz`` are described by :class:`~uvms_pin.plant.state.StateLayout`
(``plant.layout``); ``derivative`` never mutates its inputs and never
integrates (the step functions live in :mod:`uvms_pin.sim.integrators`).

A Plant is immutable: its parameters cannot be reassigned (``plant.replace(
hydro=..., actuation=...)`` gives a variant sharing the loaded robot). Scratch
space is the caller's: ``plant.create_data()`` gives Pinocchio ``Data`` for one
caller, and without it each thread gets its own, so two threads or two
simulations never share scratch space.

The rigid-body terms come from Pinocchio (``crba``, ``nonLinearEffects``); the
hydrodynamics, the Cholesky solve of ``M + M_A`` and the actuator equations run
in one compiled kernel (:mod:`uvms_pin.plant.kernels`). Added mass is always
inside the mass matrix, never a force from a past acceleration.
"""

from __future__ import annotations

import math
import threading

import numpy as np
import pinocchio as pin

from . import kernels as K
from ..errors import ParameterError, StateError, StepSizeError
from ..model.robot import KIND_CODES, RobotModel, load_robot
from ..physics.actuation import ACTUATION_DC, ArmAndVehicle, DCMotors, DirectTorque
from ..physics.hydro import HydroModel, HydroParams, HydroTerms, NoCurrent
from .state import StateLayout

__all__ = ["Plant"]

_F64 = np.dtype(np.float64)


class PlantData:
    """Scratch space of one caller of a :class:`Plant`: Pinocchio's ``Data`` and the compiled kernels'
    workspace.

    Attributes
    ----------
    pin_data : pinocchio.Data
    workspace : ndarray
        The kernels' scratch floats (:func:`uvms_pin.plant.kernels.ws_size`).
    """

    __slots__ = ("pin_data", "workspace")

    def __init__(self, model: pin.Model, workspace_size: int = 0):
        self.pin_data = model.createData()
        self.workspace = np.empty(workspace_size)


class Plant:
    """Underwater robot with its actuation, immutable.

    Parameters
    ----------
    robot : RobotModel, optional
        Default: the packaged 3-link arm.
    actuation : DCMotors, DirectTorque or None, optional
        Default: Table I DC motors on every joint. ``None``: direct torque.
        An unsized model (``DCMotors()``) is sized to the robot.
    hydro : HydroParams, optional
        Default: still water with the coefficients of docs/model.md §2.1; ``HydroParams.dry()`` for air.
    disturbance : profile t -> (nv,), optional
        ``Delta(t)``, added at every derivative call. :func:`~uvms_pin.sim.simulate.simulate` can take it
        instead (one of the two, not both). An unsized profile is sized to the robot.
    motors : MotorParams or None or "default", optional
        The former name of ``actuation`` (``None``: direct torque).
    vehicle_actuation : Thrusters, BodyWrench, None or "default", optional
        A floating robot's vehicle actuation: ``"default"``, its parameter set's thrusters (none when it
        has none); inputs ``u = (arm inputs, vehicle inputs)``, states ``z = (arm states, vehicle states)``.

    Attributes
    ----------
    robot : RobotModel
    layout : StateLayout
        ``nq, nv, nz, nu``, names, ``split``/``join``/``integrate``/``difference``.
    n : int
        Joints (``nv``).
    nx, ndx : int
        State size ``nq + nv + nz`` and derivative size ``2 nv + nz``.
    """

    def __init__(self, robot: RobotModel | None = None, *, actuation="default", hydro: HydroParams | None = None,
                 disturbance=None, motors="default", arm: RobotModel | None = None, vehicle_actuation="default"):
        if arm is not None:
            robot = arm
        robot = load_robot() if robot is None else robot
        if not isinstance(robot, RobotModel):
            raise ParameterError("robot must be a RobotModel (use uvms_pin.load_robot(path))")
        if not (isinstance(motors, str) and motors == "default"):
            if not (isinstance(actuation, str) and actuation == "default"):
                raise ParameterError("give the actuation once: actuation=... (motors= is its former name)")
            actuation = motors
        n = robot.nv
        n_act = len(robot.arm_v)
        if isinstance(actuation, ArmAndVehicle):          # a variant of a UVMS plant: its two parts
            if not (isinstance(vehicle_actuation, str) and vehicle_actuation == "default"):
                raise ParameterError("give the vehicle's actuation once: vehicle_actuation=... or an ArmAndVehicle")
            actuation, vehicle_actuation = actuation.arm, actuation.vehicle
        if isinstance(actuation, str) and actuation == "default":
            actuation = DCMotors()
        if actuation is None or (n_act == 0 and isinstance(actuation, DCMotors) and actuation.n is None):
            actuation = DirectTorque()          # nothing to drive (a vehicle alone): no inputs
        if not isinstance(actuation, (DCMotors, DirectTorque, ArmAndVehicle)):
            raise ParameterError("actuation must be DCMotors(...) (alias MotorParams), DirectTorque(...) or None "
                                 f"(direct torque), got {type(actuation).__name__}")
        actuation = actuation.sized(n_act)
        if robot.floating:
            if isinstance(vehicle_actuation, str) and vehicle_actuation == "default":
                from ..physics.vehicle_actuation import Thrusters

                thr = getattr(robot.vehicle, "thrusters", ())
                vehicle_actuation = Thrusters.from_vehicle(robot.vehicle) if thr else None
            if vehicle_actuation is not None:
                actuation = ArmAndVehicle(actuation, vehicle_actuation.sized(n))
        elif not (isinstance(vehicle_actuation, str) or vehicle_actuation is None):
            raise ParameterError("vehicle_actuation needs a floating robot (uvms_pin.load_uvms(vehicle, arm))")
        hydro = HydroParams() if hydro is None else hydro
        if not isinstance(hydro, HydroParams):
            raise ParameterError(f"hydro must be a HydroParams, got {type(hydro).__name__}")
        if disturbance is not None:
            disturbance = size_disturbance(disturbance, n, robot.v_names)
        s = object.__setattr__
        s(self, "robot", robot)
        s(self, "actuation", actuation)
        s(self, "hydro_params", hydro)
        s(self, "disturbance", disturbance)
        s(self, "n", n)
        s(self, "layout", StateLayout(robot, actuation))
        s(self, "nx", self.layout.nx)
        s(self, "ndx", self.layout.ndx)
        s(self, "hydro", HydroModel(robot, hydro))
        s(self, "_model", robot.model)
        s(self, "_tls", threading.local())
        s(self, "_zero_n", np.zeros(n))
        s(self, "_shape_n", (n,))
        s(self, "_dist_at", None if disturbance is None else getattr(disturbance, "value_at", disturbance))
        self._pack()
        M0 = self.mass_matrix(pin.neutral(self._model))
        self._check_inertia(M0)
        s(self, "_max_step", self._estimate_max_step(M0))

    def __setattr__(self, name, value):
        raise AttributeError(f"Plant is immutable: {name!r} cannot be set; build a variant with "
                             f"plant.replace({name}=...)")

    def replace(self, **changes) -> "Plant":
        """A variant with some parts replaced (``robot``, ``actuation``, ``hydro``, ``disturbance``).

        The loaded robot is shared unless ``robot=`` is given.
        """
        allowed = {"robot", "actuation", "hydro", "disturbance", "motors"}
        unknown = sorted(set(changes) - allowed)
        if unknown:
            raise ParameterError(f"Plant.replace got unknown parts {unknown}; it takes {sorted(allowed)}")
        if "motors" in changes:
            if "actuation" in changes:
                raise ParameterError("give the actuation once: actuation=... (motors= is its former name)")
            changes["actuation"] = changes.pop("motors")
        if set(changes) == {"disturbance"}:      # the same model: share its packed constants, new scratch
            dist = changes["disturbance"]
            if dist is not None:
                dist = size_disturbance(dist, self.n, self.robot.v_names)
            new = object.__new__(Plant)
            new.__dict__.update(self.__dict__, disturbance=dist, _tls=threading.local(),
                                _dist_at=None if dist is None else getattr(dist, "value_at", dist))
            return new
        kw = {"robot": self.robot, "actuation": self.actuation, "hydro": self.hydro_params,
              "disturbance": self.disturbance}
        kw.update(changes)
        return Plant(kw["robot"], actuation=kw["actuation"], hydro=kw["hydro"], disturbance=kw["disturbance"])

    # ------------------------------------------------------------------ parts and aliases
    @property
    def arm(self) -> RobotModel:
        """The robot (the former name)."""
        return self.robot

    @property
    def motors(self):
        """The DC motors, or None when the input is the joint torque."""
        act = self.actuation.arm if isinstance(self.actuation, ArmAndVehicle) else self.actuation
        return act if isinstance(act, DCMotors) else None

    def create_data(self) -> PlantData:
        """Scratch space for one caller (pass it as ``data=`` to :meth:`derivative`)."""
        return PlantData(self._model, self._ws_n)

    def _thread_data(self) -> PlantData:
        d = getattr(self._tls, "data", None)
        if d is None:
            d = self._tls.data = self.create_data()
        return d

    # ------------------------------------------------------------------ constants for the kernel
    def _pack(self):
        s = object.__setattr__
        robot, hm, hp = self.robot, self.hydro, self.hydro_params
        model, nv = robot.model, robot.nv
        nj = model.njoints - 1
        kind = np.zeros(nj, np.int64)
        parent = np.array(robot.parents, np.int64)
        idx_q = np.zeros(nj, np.int64)
        idx_v = np.zeros(nj, np.int64)
        axis = np.zeros((nj, 3))
        R0 = np.zeros((nj, 3, 3))
        p0 = np.zeros((nj, 3))
        for j in range(1, model.njoints):
            jm = model.joints[j]
            kind[j - 1] = KIND_CODES[robot.joint_kinds[j - 1]]
            axis[j - 1] = robot.joint_axes[j - 1]
            idx_q[j - 1] = jm.idx_q
            idx_v[j - 1] = jm.idx_v
            pl = model.jointPlacements[j]
            R0[j - 1] = pl.rotation
            p0[j - 1] = pl.translation
        nb = hm.nb
        prm = np.zeros((nb, 8))
        if nb:
            prm[:, 0] = hm.length
            prm[:, 1] = hm.diameter
            prm[:, 2] = hm.volume
            prm[:, 3] = hm.Cdn
            prm[:, 4] = hm.Cdt
            prm[:, 5] = hm.dn
            prm[:, 6] = hm.dt
            prm[:, 7] = hm.length / hm.strips
        act_v = np.array(robot.arm_v, dtype=np.int64)
        g = float(np.linalg.norm(robot.gravity_vector))
        hulls = [(h.added_mass, h.linear_damping, h.quadratic_damping, h.r_B, h.buoyancy_at(hm.rho, g),
                  h.buoyancy_at(hm.rho, g) / (hm.rho * g) if g > 0 else h.volume()) for h in robot.hulls]
        s(self, "hull_buoyancy", tuple(hh[4] for hh in hulls))
        hull_block = K.pack_hulls(hulls)
        geometry = (hm.rho, robot.gravity_vector, kind, axis, R0, p0, hm.center, hm.axis, prm, hm.A)
        s(self, "_F", np.concatenate([K.pack(*geometry, *self.actuation.kernel_arrays()), hull_block]))
        vehicle = self.actuation.vehicle if isinstance(self.actuation, ArmAndVehicle) else None
        s(self, "_vehicle_act", vehicle)
        s(self, "_vehicle_kernel", None if vehicle is None else vehicle.kernel_arrays())
        s(self, "_n_arm_u", len(act_v))
        s(self, "_n_arm_z", len(act_v) if self.actuation.code == ACTUATION_DC else 0)
        s(self, "_F_direct", np.concatenate([K.pack(*geometry, *DirectTorque(n=len(act_v)).kernel_arrays()),
                                             hull_block]))
        flags = 0
        wet = hp.enabled and (nb or robot.hulls)
        if wet:
            flags |= (K.FLAG_BUOYANCY * hp.buoyancy) | (K.FLAG_ADDED_MASS * hp.added_mass) | (
                K.FLAG_DRAG * hp.drag) | (K.FLAG_FROUDE_KRYLOV * hp.froude_krylov)
            if any(h.munk for h in robot.hulls):
                flags |= K.FLAG_HULL_MUNK
        cur = hp.current
        mode = "none"
        if wet and not isinstance(cur, NoCurrent):
            if cur.uniform:
                flags |= K.FLAG_CURRENT_UNIFORM
                mode = "uniform_steady" if cur.steady else "uniform"
            else:
                flags |= K.FLAG_CURRENT_FIELD
                mode = "field"
        s(self, "_current_mode", mode)
        s(self, "_static_current", mode in ("none", "uniform_steady"))
        s(self, "_hull_joints", np.array([h.joint for h in robot.hulls], dtype=np.int64))
        ints = (nj, nb, hm.strips)
        joints = (robot.nq, kind, parent, idx_q, idx_v, act_v, hm.joint)
        extra = {"nv": nv, "hull_joint": self._hull_joints}
        motor_flag = K.FLAG_MOTORS if self.actuation.code == ACTUATION_DC else 0
        s(self, "_IC", K.pack_ints(*ints, flags | motor_flag, *joints, **extra))
        s(self, "_IC_direct", K.pack_ints(*ints, flags, *joints, **extra))
        s(self, "_ws_n", K.ws_size(self._IC))
        s(self, "_sw", K.switches(self._IC))
        uc = np.zeros((max(nb + len(robot.hulls), 1), hm.strips + 2, 3))
        if mode == "uniform_steady":
            uc[0, 0] = cur.at(0.0)
        s(self, "_uc", uc)

    @property
    def compiled_dynamics(self) -> bool:
        """True when the kernels alone give the derivative from ``(x, u, Delta)`` and Pinocchio's
        ``crba`` / ``nonLinearEffects`` (a steady current); :mod:`uvms_pin.plant.stepper` then steps
        the plant in compiled stages."""
        return self._static_current

    @property
    def vehicle_actuation(self):
        """The floating vehicle's actuation model (thrusters or a body wrench), or None."""
        return self._vehicle_act

    @property
    def model(self) -> pin.Model:
        """The Pinocchio model of the plant's robot (shared with ``plant.arm``; do not modify)."""
        return self._model

    def buoyancy_forces(self, q) -> np.ndarray:
        """``G_B(q)`` (nv,): the generalized forces of buoyancy alone (hull and links; N, N m), equal to
        ``hydro_terms(q, 0).G_B``. Computed as Pinocchio's generalized gravity of the robot's tree with
        each body's inertia replaced by its displaced water (``rho V`` at each cylinder centre, ``B / g``
        at each hull's centre of buoyancy): a buoyancy force is the weight of that water, reversed, and
        ``computeGeneralizedGravity`` gives ``-J^T m g`` (docs/model.md §2.1 (buoyancy), §8).
        No checks on ``q`` (nq,) (a float array)."""
        model = self._buoyancy_model()
        if model is False:
            return np.zeros(self.n)
        tls = self._tls
        d = getattr(tls, "buoyancy_data", None)
        if d is None:
            d = tls.buoyancy_data = model.createData()
        return pin.computeGeneralizedGravity(model, d, q)

    def buoyancy_function(self):
        """``f(q) -> G_B``: :meth:`buoyancy_forces` with its own Pinocchio data, for one loop in one thread
        (no per-call lookups; each call's result may be the same array, overwritten by the next)."""
        model = self._buoyancy_model()
        if model is False:
            zeros = np.zeros(self.n)
            return lambda q: zeros
        data, gravity = model.createData(), pin.computeGeneralizedGravity
        return lambda q: gravity(model, data, q)

    def _buoyancy_model(self):
        """The displaced-water model of :meth:`buoyancy_forces` (built once), or False without buoyancy."""
        model = self.__dict__.get("_buoyancy_cache")
        if model is not None:
            return model
        if not (self._IC[3] & K.FLAG_BUOYANCY):
            model = False
        else:
            model = pin.Model(self._model)
            for j in range(model.njoints):
                model.inertias[j] = pin.Inertia.Zero()
            hm, rho = self.hydro, self.hydro_params.rho
            for b in range(hm.nb):
                j = int(hm.joint[b]) + 1
                model.inertias[j] = model.inertias[j] + pin.Inertia(rho * float(hm.volume[b]), hm.center[b],
                                                                    np.zeros((3, 3)))
            g = float(np.linalg.norm(self.robot.gravity_vector))
            for h, B in zip(self.robot.hulls, self.hull_buoyancy):
                j = int(h.joint) + 1
                model.inertias[j] = model.inertias[j] + pin.Inertia(B / g, np.asarray(h.r_B, float),
                                                                    np.zeros((3, 3)))
        object.__setattr__(self, "_buoyancy_cache", model)
        return model

    def kernel_constants(self):
        """``(F, IC, uc)``: the packed float and integer constants and the (steady) current buffer the
        compiled kernels read (layout in :mod:`uvms_pin.plant.kernels`; read-only)."""
        return self._F, self._IC, self._uc

    @property
    def kernel_switches(self) -> tuple:
        """``(hull, ff, manifold)``: the compile-time switches of this plant's kernels
        (:func:`uvms_pin.plant.kernels.switches`; None: that code is not compiled)."""
        return self._sw

    def _current_buffer(self, q, t):
        mode = self._current_mode
        cur = self.hydro_params.current
        if mode == "uniform":
            uc = np.zeros_like(self._uc)
            uc[0, 0] = cur.at(t)
            uc[0, 1] = cur.acceleration_at(t)
            return uc
        if mode == "field":
            pts = K.strip_points_world(np.ascontiguousarray(q), self._F, self._IC, self._sw[1])
            nb, m = pts.shape[0], pts.shape[1]
            uc = np.zeros((nb + len(self._hull_joints), m + 1, 3))
            if nb:
                uc[:nb, :m] = cur.velocity(pts.reshape(nb * m, 3), t).reshape(nb, m, 3)
                uc[:nb, m] = cur.acceleration(pts[:, m - 1], t)          # at the body centres
            q2 = np.ascontiguousarray(np.atleast_2d(q))
            for h, j in enumerate(self._hull_joints):                     # at the hull frames' origins
                p = K.frame_positions(q2, self._F, self._IC, int(j), np.zeros(3), self._sw[1])
                uc[nb + h, 0] = cur.velocity(p, t)[0]
                uc[nb + h, 1] = cur.acceleration(p, t)[0]
            return uc
        return self._uc

    def _check_inertia(self, M: np.ndarray) -> None:
        """Raise ParameterError if ``M + M_A`` is singular at the neutral pose (a joint moves no mass)."""
        if np.linalg.eigvalsh(M).min() > 1e-12 * max(1.0, np.abs(M).max()):
            return
        dead = [self.robot.v_names[j] for j in range(self.n) if M[j, j] <= 1e-12]
        raise ParameterError(
            f"the mass matrix M + M_A is singular: joints {dead or list(self.robot.v_names)} move no "
            "inertia; give the links they carry a mass and inertia in the URDF (or lock the joint)")

    def _estimate_max_step(self, M: np.ndarray) -> float:
        """Largest RK4 step kept stable by the stiffest linear mode at the neutral pose (s).

        The motors' electrical pole ``R/L`` and the back-EMF coupling between
        ``I`` and ``v`` set the fastest mode; RK4's real-axis stability limit
        is ``|lambda| dt < 2.78``; half of it is allowed.
        """
        mot = self.motors
        if mot is None:
            return math.inf
        arm = list(self.robot.arm_v)
        n = len(arm)
        A = np.zeros((2 * n, 2 * n))
        A[:n, n:] = np.linalg.inv(M)[np.ix_(arm, arm)] @ np.diag(mot.Kme)
        A[n:, :n] = -np.diag(mot.Ke / mot.L)
        A[n:, n:] = -np.diag(mot.R / mot.L)
        lam = np.max(np.abs(np.linalg.eigvals(A)))
        return 0.5 * 2.785 / lam

    @property
    def max_step(self) -> float:
        """Largest fixed step (s) the integrators accept for this plant."""
        return self._max_step

    def check_step(self, dt) -> float:
        """Return dt as a float or raise :class:`StepSizeError` naming the problem and the fix."""
        if type(dt) is float and 0.0 < dt <= self._max_step:   # the common case, checked fast
            return dt
        try:
            dt = float(dt)
        except (TypeError, ValueError):
            raise StepSizeError(f"time step must be a number of seconds, got {dt!r}") from None
        if not math.isfinite(dt) or dt <= 0.0:
            raise StepSizeError(f"time step must be positive and finite, got dt = {dt!r} s")
        if dt > self._max_step:
            raise StepSizeError(f"time step dt = {dt:g} s is too large for this plant: its fastest mode "
                                f"needs dt <= {self._max_step:.3g} s for a stable fixed step; use a smaller dt")
        return dt

    # ------------------------------------------------------------------ state helpers
    def split(self, x):
        """``(q, v, z)`` views of a state (z: the motor currents; empty without state)."""
        return self.layout.split(x)

    def state(self, q, v=None, I=None) -> np.ndarray:
        """Assemble a state from its parts (``v`` and the actuator state ``I`` default to zero)."""
        return self.layout.join(q, v, I)

    def check_state_input(self, x, u):
        """``(x, u)`` as contiguous float arrays of the plant's sizes, or StateError (the integrators' one check
        per step before :meth:`derivative_unchecked`)."""
        return self.layout.check(x), self._check_u(u)

    def _check_u(self, u) -> np.ndarray:
        if type(u) is not np.ndarray or u.dtype != np.float64:
            u = np.ascontiguousarray(u, dtype=float)
        if u.shape != (self.layout.nu,):
            raise StateError(f"input u must have shape ({self.layout.nu},) (one per actuator), got {u.shape}")
        return u

    def _delta(self, t, delta):
        d = self._dist_at
        if d is not None:
            d = d(t)
            if delta is None and type(d) is np.ndarray and d.dtype is _F64 and d.shape == self._shape_n:
                return d                           # the common case, checked fast (identity of the dtype)
            d = np.asarray(d, dtype=float)
            if delta is not None:
                d = d + np.asarray(delta, dtype=float)
        elif delta is not None:
            d = np.ascontiguousarray(delta, dtype=float)
        else:
            return self._zero_n
        if d.shape != (self.n,):
            raise StateError(f"disturbance must have shape ({self.n},) (one per joint), got {d.shape}")
        return d

    # ------------------------------------------------------------------ dynamics
    def derivative(self, t: float, x, u, delta=None, data: PlantData | None = None) -> np.ndarray:
        """Tangent state derivative ``(v, v', z')`` (ndx,), a new array.

        Parameters
        ----------
        t : float
            Time (s).
        x : array (nx,)
            ``(q, v, z)``: q (rad, m; ``cos, sin`` for a continuous joint), v (rad/s, m/s), z (A).
        u : array (nu,)
            Motor voltages (V), or joint torques (N m) with direct torque.
        delta : array (nv,), optional
            Extra disturbance generalized force, added to ``self.disturbance(t)``.
        data : PlantData, optional
            Scratch space (``create_data()``); default: one per thread.

        Raises
        ------
        StateError
            Wrong shapes, non-finite state or input, or a derivative that overflows.
        """
        x = self.layout.check(x)
        u = self._check_u(u)
        return self.derivative_unchecked(t, x, u, delta, data)

    def derivative_unchecked(self, t: float, x, u, delta=None, data: PlantData | None = None) -> np.ndarray:
        """:meth:`derivative` for ``x`` (nx,) and ``u`` (nu,) already checked (:meth:`check_state_input`):
        contiguous float arrays; the disturbance is still evaluated at ``t``.

        The integrators of :mod:`uvms_pin.sim.integrators` call it after one check per step.
        """
        d = self._delta(t, delta)
        nq, nv = self.layout.nq, self.n
        q = x[:nq]
        v = x[nq:nq + nv]
        model = self._model
        data = data or self._thread_data()
        pd = data.pin_data
        if data.workspace.shape[0] < self._ws_n:
            raise ParameterError("data= is not scratch space of this plant; make it with plant.create_data()")
        Mu = pin.crba(model, pd, q)
        nle = pin.nonLinearEffects(model, pd, q, v)
        uc = self._uc if self._static_current else self._current_buffer(q, t)
        veh = self._vehicle_act
        if veh is not None:          # thrusters or a body wrench: on the vehicle's rows, in the same kernel call
            Bv, tau_v = self._vehicle_kernel
            out, status = K.xdot_vehicle(x, u[:self._n_arm_u], veh.kernel_input(u[self._n_arm_u:]), Mu, nle, d,
                                         self._F, self._IC, uc, Bv, tau_v, nq + nv + self._n_arm_z, data.workspace)
        else:                        # K.xdot's kernel, called directly (a Python call less)
            out = np.empty(self.ndx)
            sw = self._sw
            status = K.xdot_into(x, u, Mu, nle, d, self._F, self._IC, uc, data.workspace, 0, out, 0, sw[0], sw[1])
        if status:
            raise StateError(f"t = {t:.6g} s: {K.STATUS_TEXT[status]}; x = {x}, u = {u}")
        return out

    def disturbance_at(self, t: float, delta=None) -> np.ndarray:
        """``Delta(t)`` (nv,) the plant applies at time t (its profile plus ``delta``)."""
        return np.array(self._delta(t, delta), dtype=float)

    def acceleration(self, q, v, tau, t: float = 0.0, delta=None) -> np.ndarray:
        """Joint acceleration ``v'`` (nv,) for a given joint torque (the actuators bypassed)."""
        q = self.robot.check_q(q)
        v = self.robot.check_v(v)
        tau = self.robot.check_v(tau, "tau")
        d = self._delta(t, None if delta is None else self.robot.check_v(delta, "delta"))
        pd = self._thread_data().pin_data
        Mu = pin.crba(self._model, pd, q)
        nle = pin.nonLinearEffects(self._model, pd, q, v)
        x = np.concatenate([q, v])
        # the torque enters as a negative disturbance on every velocity (the actuators' inputs are zero)
        out, status = K.xdot(x, np.zeros(self._n_arm_u), Mu, nle, d - tau, self._F_direct, self._IC_direct,
                             self._current_buffer(q, t), self._thread_data().workspace, self._sw)
        if status:
            raise StateError(f"{K.STATUS_TEXT[status]}; q = {q}, v = {v}, tau = {tau}")
        return out[self.n:2 * self.n]

    def ee_positions(self, Q) -> np.ndarray:
        """End-effector positions (N, 3) for configurations (N, nq), by the compiled kinematics.

        Same result as ``robot.ee_positions`` (checked to 1e-12), about ten times faster.
        """
        Q = np.ascontiguousarray(np.atleast_2d(np.asarray(Q, dtype=float)))
        if Q.ndim != 2 or Q.shape[1] != self.layout.nq:
            raise StateError(f"Q must have shape (N, {self.layout.nq}), got {Q.shape}")
        fr = self._model.frames[self.robot.ee_frame_id]
        j = int(fr.parentJoint) - 1
        if j < 0:
            return np.broadcast_to(np.asarray(fr.placement.translation), (Q.shape[0], 3)).copy()
        return K.frame_positions(Q, self._F, self._IC, j, np.asarray(fr.placement.translation, float), self._sw[1])

    def hydro_terms(self, q, v, t: float = 0.0) -> HydroTerms:
        """``HydroTerms(M_A, h_A, tau_D, G_B)`` at (q, v, t) from the compiled kernel."""
        q = np.ascontiguousarray(self.robot.check_q(q))
        v = np.ascontiguousarray(self.robot.check_v(v))
        n = self.n
        if not ((self.hydro.nb or self.robot.hulls) and self.hydro_params.enabled):
            z = np.zeros(n)
            return HydroTerms(np.zeros((n, n)), z, z.copy(), z.copy(), z.copy())
        MA, hA, tD, GB, _, tFK = K.hydro_terms(q, v, self._F, self._IC, self._current_buffer(q, t),
                                               self._thread_data().workspace, self._sw)
        return HydroTerms(MA, hA, tD, GB, tFK)

    def drag_wrenches(self, q, v, t: float = 0.0) -> np.ndarray:
        """Drag wrench ``[f; tau]`` (nb, 6) on each hydrodynamic body, in its joint frame."""
        q = np.ascontiguousarray(self.robot.check_q(q))
        v = np.ascontiguousarray(self.robot.check_v(v))
        if not self.hydro.nb:
            return np.zeros((0, 6))
        return K.hydro_terms(q, v, self._F, self._IC, self._current_buffer(q, t), self._thread_data().workspace,
                             self._sw)[4]

    def mass_matrix(self, q) -> np.ndarray:
        """``M(q) + M_A(q)`` (nv, nv): the total inertia the solver factorizes."""
        q = self.robot.check_q(q)
        return self.robot.mass_matrix(q) + self.hydro_terms(q, np.zeros(self.n)).M_A

    # ------------------------------------------------------------------ energy
    def potential_energy(self, q) -> float:
        """Weight minus buoyancy potential (J): ``sum m g z_com - sum rho V g z_c``."""
        q = self.robot.check_q(q)
        U = self.robot.potential_energy(q)
        if self.hydro_params.enabled and self.hydro_params.buoyancy and (self.hydro.nb or self.robot.hulls):
            g = self.robot.gravity_vector
            oMi = self.robot.joint_placements(q)
            for b in range(self.hydro.nb):
                c_world = oMi[int(self.hydro.joint[b])].act(self.hydro.center[b])
                U += self.hydro.rho * self.hydro.volume[b] * float(g @ c_world)
            gn = float(np.linalg.norm(g))
            for h, B in zip(self.robot.hulls, self.hull_buoyancy):
                if gn > 0:
                    U += B / gn * float(g @ oMi[h.joint].act(h.r_B))
        return float(U)

    def kinetic_energy(self, q, v) -> float:
        """``1/2 v^T (M + M_A) v`` (J)."""
        v = self.robot.check_v(v)
        return float(0.5 * v @ self.mass_matrix(q) @ v)

    def mechanical_energy(self, x) -> float:
        """Kinetic (with added mass) plus potential (weight minus buoyancy) energy (J)."""
        q, v, _ = self.split(self.layout.check(x))
        return self.kinetic_energy(q, v) + self.potential_energy(q)

    def magnetic_energy(self, x) -> float:
        """``1/2 I^T L_e I`` stored in the motor windings (J)."""
        if self.motors is None:
            return 0.0
        I = self.split(self.layout.check(x))[2]
        return float(0.5 * np.sum(self.motors.L * I * I))

    def __repr__(self) -> str:
        h = "dry" if not (self.hydro_params.enabled and self.hydro.nb) else f"water rho={self.hydro.rho:g}"
        m = "DC motors" if self.motors is not None else "direct torque"
        return f"Plant({self.robot!r}, {m}, {h}, nx={self.nx})"


def size_disturbance(profile, nv: int, joint_names=()):
    """A disturbance profile sized to an ``nv``-joint robot, or ParameterError naming both sizes."""
    if not callable(profile):
        raise ParameterError("disturbance must be callable t -> array (nv,), e.g. uvms_pin.Pulse(...)")
    sized = getattr(profile, "sized", None)
    if sized is not None:
        return sized(nv, joint_names)
    return profile
