"""Station keeping of a floating vehicle: PID on the SO(3) x R^3 pose error, restoring compensation, allocation.

The law (docs/model.md §10), in the vehicle frame (FLU, body axes, moments about the vehicle origin)::

    e_p = R^T (p_d - p),      e_R = log3(R^T R_d),      e = [e_p; e_R]                   (6,)
    w_d = K_p e + K_i xi + K_d (nu_d - nu) + g_hat(q) + w_ff                             (6,)
    f, s = allocate(B_T, w_d, f_min, f_max),     c_k = F_k^-1(f_k)                       (n_t,)

with ``(p, R)`` the measured vehicle pose (``q[:7]``, position and quaternion x y z w),
``nu = v[:6]`` its body twist, ``(p_d, R_d)`` and ``nu_d = v_d[:6]`` the set-point.
The errors are taken on SO(3) x R^3, not with ``pinocchio.difference`` on the free
flyer: its SE(3) log mixes the rotation into the position error (its linear part is
``V(theta)^-1 R^T (p_d - p)``, not ``R^T (p_d - p)``).

- ``g_hat(q)``: the base rows of ``G(q) - G_B(q)`` of the nominal floating tree (the
  vehicle's and the arm's weights minus hull and link buoyancy; Fossen's ``g(eta)``
  with its left-hand-side sign): ``+g_hat`` is what the thrusters must add to hold the
  system still (:func:`restoring_wrench`).
- ``w_ff`` (optional, ``feedforward=True``): the arm's reaction on the vehicle, the first
  six entries of ``rnea(q, v, [0_6; q_ddot_d])`` on the nominal floating model with
  gravity zero (the weights are already in ``g_hat``); ``feedforward_hydro=True`` adds
  the base rows of ``M_A [0; q_ddot_d] + h_A - tau_D`` of the nominal plant.
- ``xi = int e dt`` is explicit controller state (:class:`StationState`), advanced by
  the control period ``T`` with the error held (zero-order hold, as the adaptive weights):
  ``xi+ = clip(xi + T e, -xi_max, xi_max)``. Anti-windup: the clamp ``xi_max`` bounds the
  integral wrench (:class:`StationGains`), and the integral is frozen over a period in
  which the allocation had to scale the wrench down (``s < 1``, conditional integration).

Default gains (:meth:`StationGains.design`), per axis ``i`` from the base block of
``M + M_A`` of the nominal (arm included) at the neutral pose and the hull's ``D_l``::

    K_p = m_ii omega^2,   K_d = max(2 omega m_ii - D_l,ii, 0),   K_i = kappa omega K_p,
    xi_max = e_I K_p / K_i                           (omega = 0.8 rad/s, kappa = 0.1, e_I = 0.5)

The linearised closed loop of axis ``i`` (restoring terms cancelled by ``g_hat``) is then
``m (s^3 + 2 omega s^2 + omega^2 s + kappa omega^3) = 0``: poles ``omega lambda`` with
``lambda^3 + 2 lambda^2 + lambda + kappa = 0``, for kappa = 0.1 ``lambda = -1.280, -0.587,
-0.133`` (all real; the integral's slow pole ``0.133 omega``). The integral can add at most
what the proportional term gives for an error of ``e_I`` = 0.5 m (0.5 rad).
The thruster lag, if any, is not compensated.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from ..errors import ParameterError, StateError
from ..physics.thrusters import Allocator, ThrustCurve, as_curve
from ..plant.plant import Plant
from .base import ControllerBase, gain_scalar, gain_vector
from .vehicle_kernels import pack_station, station_law

__all__ = ["StationKeeping", "StationGains", "StationState", "pose_error", "attitude_error", "position_error",
           "restoring_wrench", "DEFAULT_OMEGA", "DEFAULT_KAPPA", "DEFAULT_INTEGRAL_ERROR"]

#: Default closed-loop bandwidth of station keeping (rad/s).
DEFAULT_OMEGA = 0.8
#: Default integral ratio ``kappa = K_i / (omega K_p)``.
DEFAULT_KAPPA = 0.1
#: Default anti-windup level: the integral wrench is at most ``K_p`` times this error (m; rad).
DEFAULT_INTEGRAL_ERROR = 0.5


# -- errors on SO(3) x R^3 ---------------------------------------------------------------------------

def position_error(p, R, p_d) -> np.ndarray:
    """``e_p = R^T (p_d - p)`` (3,): the position error in the vehicle frame (m).

    Parameters
    ----------
    p, p_d : array (3,)
        Measured and desired positions (m, world frame).
    R : array (3, 3)
        Measured attitude (vehicle to world).
    """
    return np.asarray(R).T @ (np.asarray(p_d, float) - np.asarray(p, float))


def attitude_error(R, R_d) -> np.ndarray:
    """``e_R = log3(R^T R_d)`` (3,): the rotation vector from the measured to the desired attitude (rad, body axes).

    Parameters
    ----------
    R, R_d : array (3, 3)
        Measured and desired attitudes (vehicle to world).
    """
    return np.array(pin.log3(np.asarray(R).T @ np.asarray(R_d)))


def pose_error(q_b, q_bd) -> np.ndarray:
    """``e = [R^T (p_d - p); log3(R^T R_d)]`` (6,) between two free-flyer configurations (docs/model.md §10).

    Parameters
    ----------
    q_b, q_bd : array (7,)
        Measured and desired ``(p (m, world), quaternion x y z w)``.
    """
    M, M_d = pin.XYZQUATToSE3(np.asarray(q_b, float)), pin.XYZQUATToSE3(np.asarray(q_bd, float))
    return np.concatenate([position_error(M.translation, M.rotation, M_d.translation),
                           attitude_error(M.rotation, M_d.rotation)])


def restoring_wrench(robot, plant, q, data=None) -> np.ndarray:
    """``g_hat(q)`` (6,): the base rows of ``G(q) - G_B(q)`` of a floating tree (N; N m, body axes).

    ``G`` from ``pinocchio.computeGeneralizedGravity`` of ``robot.model`` (the vehicle's and
    the arm's weights), ``G_B`` from ``plant.buoyancy_forces(q)`` (hull and link buoyancy, equal to
    ``plant.hydro_terms(q, 0).G_B``). ``+g_hat`` is the body wrench that holds the tree still (with the
    arm rows held by its joints).

    Parameters
    ----------
    robot : RobotModel
        The floating robot (free-flyer root).
    plant : Plant
        A plant on the same robot, whose water gives ``G_B``.
    q : array (nq,)
    data : pinocchio.Data, optional
        Scratch space of ``robot.model`` (default: a new one).
    """
    data = robot.model.createData() if data is None else data
    q = np.asarray(q, float)
    G = pin.computeGeneralizedGravity(robot.model, data, q)
    return G[:6] - plant.buoyancy_forces(q)[:6]


# -- gains ----------------------------------------------------------------------------------------

def _six(name: str, value, what: str) -> tuple:
    return tuple(float(x) for x in gain_vector(name, value, 6, what=what))


@dataclass(frozen=True)
class StationGains:
    """Per-axis gains of station keeping, ``[x, y, z, roll, pitch, yaw]`` of the body frame.

    Each field is a scalar (every axis) or 6 values; stored as a tuple of 6 floats.

    Attributes
    ----------
    Kp : float or tuple (6,)
        Proportional gain (N/m on the 3 linear axes, N m/rad on the 3 angular), >= 0.
    Ki : float or tuple (6,)
        Integral gain (N/(m s), N m/(rad s)), >= 0.
    Kd : float or tuple (6,)
        Derivative gain on ``nu_d - nu`` (N s/m, N m s/rad), >= 0.
    integral_limit : float or tuple (6,)
        Anti-windup clamp ``xi_max`` of the integral state ``xi = int e dt`` (m s, rad s), >= 0:
        the integral wrench is at most ``K_i xi_max`` per axis.
    """

    Kp: float | tuple = 0.0   # N/m, N m/rad
    Ki: float | tuple = 0.0   # N/(m s), N m/(rad s)
    Kd: float | tuple = 0.0   # N s/m, N m s/rad
    integral_limit: float | tuple = 0.0   # m s, rad s

    def __post_init__(self):
        for name, what in (("Kp", "proportional gain"), ("Ki", "integral gain"), ("Kd", "derivative gain"),
                           ("integral_limit", "anti-windup clamp of the integral, m s / rad s")):
            object.__setattr__(self, name, _six(name, getattr(self, name), what))

    @classmethod
    def design(cls, m, d_l, omega: float = DEFAULT_OMEGA, kappa: float = DEFAULT_KAPPA,
               integral_error: float = DEFAULT_INTEGRAL_ERROR) -> "StationGains":
        """The documented default gains for per-axis inertias ``m`` and linear damping ``d_l``.

        ``K_p = m omega^2``, ``K_d = max(2 omega m - d_l, 0)``, ``K_i = kappa omega K_p``,
        ``integral_limit = integral_error K_p / K_i`` (0 where ``K_i = 0``).

        Parameters
        ----------
        m : array (6,)
            Diagonal of the base block of ``M + M_A`` (kg; kg m^2), > 0.
        d_l : array (6,)
            Diagonal of the hull's linear damping (N s/m; N m s/rad), >= 0.
        omega : float
            Closed-loop bandwidth (rad/s), > 0.
        kappa : float
            ``K_i / (omega K_p)``, >= 0 (0: no integral action).
        integral_error : float
            Anti-windup level (m; rad), >= 0.
        """
        m = gain_vector("m", m, 6, strict=True, what="base-block inertia, kg / kg m^2")
        d = gain_vector("d_l", d_l, 6, what="linear damping")
        w = gain_scalar("omega", omega, strict=True, what="bandwidth, rad/s")
        k = gain_scalar("kappa", kappa, what="K_i / (omega K_p)")
        e_i = gain_scalar("integral_error", integral_error, what="anti-windup level, m or rad")
        Kp = m * w * w
        Ki = k * w * Kp
        with np.errstate(divide="ignore", invalid="ignore"):
            lim = np.where(Ki > 0, e_i * Kp / np.where(Ki > 0, Ki, 1.0), 0.0)
        return cls(Kp=Kp, Ki=Ki, Kd=np.maximum(2.0 * w * m - d, 0.0), integral_limit=lim)

    def poles(self, m, d_l) -> np.ndarray:
        """Closed-loop poles (6, 3) of each axis ``m s^3 + (K_d + d_l) s^2 + K_p s + K_i`` (1/s), sorted.

        The linearisation about the set-point with the restoring terms cancelled by
        ``g_hat`` and the axes decoupled (``m``, ``d_l``: diagonals, as :meth:`design`).
        """
        m = gain_vector("m", m, 6, strict=True)
        d = gain_vector("d_l", d_l, 6)
        out = np.empty((6, 3), dtype=complex)
        for i in range(6):
            r = np.roots([m[i], self.Kd[i] + d[i], self.Kp[i], self.Ki[i]])
            out[i] = np.sort_complex(np.pad(r, (3 - r.size, 0)))
        return out


class StationState(NamedTuple):
    """State of station keeping at a control instant. Immutable (new arrays at every step).

    Attributes
    ----------
    integral : ndarray (6,)
        ``xi = int e dt`` (m s, rad s), the only state of the law.
    error : ndarray (6,)
        The pose error ``e`` of the last update (m, rad), for the signals.
    wrench : ndarray (6,)
        The desired wrench ``w_d`` of the last update (N, N m).
    scale : float
        The allocation scale ``s`` of the last update (1: within the thrust limits).
    """

    integral: np.ndarray
    error: np.ndarray
    wrench: np.ndarray
    scale: float


# -- the controller -------------------------------------------------------------------------------

class StationKeeping(ControllerBase):
    """Station keeping of the vehicle of a floating UVMS (docs/model.md §10); see the module docstring.

    Bound to the full floating layout (``plant.layout``: free-flyer root, then the arm); it reads
    the whole measurement and reference, and outputs the vehicle's part of the input.

    Parameters
    ----------
    omega : float, optional
        Closed-loop bandwidth of the default gains (rad/s); default :data:`DEFAULT_OMEGA` (0.8).
    gains : StationGains, optional
        Explicit gains (then leave ``omega``, ``kappa`` and ``integral_error`` unset).
    kappa, integral_error : float, optional
        Integral ratio and anti-windup level of the default gains (:meth:`StationGains.design`);
        defaults 0.1 and 0.5 (m; rad).
    feedforward : bool
        Add ``w_ff``, the arm's reaction from the nominal floating model (default False).
    feedforward_hydro : bool
        With ``feedforward``, also the base rows of ``M_A [0; q_ddot_d] + h_A - tau_D`` of the nominal plant.
    nominal : Plant, optional
        The plant the controller believes in (its robot must be floating, of the layout's sizes):
        its robot gives ``M``, ``G`` and the feed-forward, its water ``M_A`` and ``G_B``. Default:
        ``Plant(layout.description.load())`` -- the nominal description in still water of the
        default density (never the simulated plant's parameters).
    pose : array (nq,), optional
        Configuration at which the default gains read ``M + M_A``; default: neutral.
    output : {"thrusters", "wrench"}
        ``"thrusters"`` (default): the commands ``c`` (n_t,) of the vehicle's thrusters (from the
        nominal description), allocated within their limits. ``"wrench"``: the desired wrench
        ``w_d`` (6,) itself, for an ideal body-wrench actuator.
    freeze_when_saturated : bool
        Conditional integration: keep ``xi`` over a period whose allocation scale is below 1 (default True).
    label : str

    Attributes (after bind)
    -----------------------
    gains : StationGains
    nu : int
        Outputs (n_t or 6).
    B : ndarray (6, n_t)
        Allocation matrix (``output="thrusters"``).
    """

    label = "station keeping"

    def __init__(self, omega: float | None = None, *, gains: StationGains | None = None, kappa: float | None = None,
                 integral_error: float | None = None, feedforward: bool = False, feedforward_hydro: bool = False,
                 nominal=None, pose=None, output: str = "thrusters", freeze_when_saturated: bool = True,
                 label: str | None = None):
        if gains is not None:
            if not isinstance(gains, StationGains):
                raise ParameterError(f"gains must be a uvms_pin.control.vehicle.StationGains, got "
                                     f"{type(gains).__name__}")
            given = [k for k, v in (("omega", omega), ("kappa", kappa), ("integral_error", integral_error))
                     if v is not None]
            if given:
                raise ParameterError(f"{', '.join(given)} given together with gains=StationGains(...): they only "
                                     "shape the default gains; give one or the other")
        self.gains = self._gains_arg = gains
        self.omega = gain_scalar("omega", DEFAULT_OMEGA if omega is None else omega, strict=True,
                                 what="bandwidth, rad/s")
        self.kappa = gain_scalar("kappa", DEFAULT_KAPPA if kappa is None else kappa, what="K_i / (omega K_p)")
        self.integral_error = gain_scalar("integral_error", DEFAULT_INTEGRAL_ERROR if integral_error is None
                                          else integral_error, what="anti-windup level, m or rad")
        for name, flag in (("feedforward", feedforward), ("feedforward_hydro", feedforward_hydro),
                           ("freeze_when_saturated", freeze_when_saturated)):
            if not isinstance(flag, (bool, np.bool_)):
                raise ParameterError(f"{name} must be True or False, got {flag!r}")
        if feedforward_hydro and not feedforward:
            raise ParameterError("feedforward_hydro=True adds to the rigid feed-forward: set feedforward=True too")
        if output not in ("thrusters", "wrench"):
            raise ParameterError(f"output must be 'thrusters' (thruster commands) or 'wrench' (the body wrench, for "
                                 f"an ideal body-wrench actuator), got {output!r}")
        self.feedforward, self.feedforward_hydro = bool(feedforward), bool(feedforward_hydro)
        self.freeze_when_saturated = bool(freeze_when_saturated)
        self.output = output
        self._nominal_arg = nominal
        self._pose_arg = None if pose is None else np.array(pose, dtype=float)
        self.nu = None
        if label is not None:
            self.label = str(label)

    # -- binding ----------------------------------------------------------------------------------
    def _setup(self, layout):
        desc = getattr(layout, "description", None)
        if tuple(getattr(layout, "lie_v", ())) != (0,) or desc is None or getattr(desc, "vehicle", None) is None:
            raise ParameterError(f"{self.label} needs a floating robot (a vehicle on a free-flyer root, "
                                 "uvms_pin.model.robot.load_uvms) and its description; this layout has "
                                 f"lie_v = {tuple(getattr(layout, 'lie_v', ()))}")
        nominal = self._nominal_arg
        if nominal is None:
            nominal = Plant(desc.load())               # the controller's own plant: built once, at bind
        robot = getattr(nominal, "robot", None)
        if robot is None or not callable(getattr(nominal, "hydro_terms", None)):
            raise ParameterError(f"nominal must be a uvms_pin.plant.Plant built for the controller, got "
                                 f"{type(nominal).__name__}")
        if (robot.nq, robot.nv) != (layout.nq, layout.nv) or not robot.floating:
            raise ParameterError(f"{self.label}: the nominal plant's robot has nq = {robot.nq}, nv = {robot.nv} "
                                 f"(floating: {robot.floating}) but the layout has nq = {layout.nq}, nv = "
                                 f"{layout.nv}; build the nominal from the same floating robot")
        self.nominal, self.robot = nominal, robot
        self._data = robot.model.createData()
        self._model, self._buoyancy = robot.model, nominal.buoyancy_forces
        dry = robot.with_gravity((0.0, 0.0, 0.0))     # weights are compensated once, in g_hat
        self._ff_model, self._ff_data = dry.model, dry.model.createData()
        pose = pin.neutral(robot.model) if self._pose_arg is None else self._pose_arg
        if np.shape(pose) != (layout.nq,) or not np.all(np.isfinite(pose)):
            raise ParameterError(f"pose must be {layout.nq} finite configuration values (nq), got shape "
                                 f"{np.shape(pose)}")
        self.m_diag = np.diag(nominal.mass_matrix(pose))[:6].copy()
        self.d_diag = sum((np.diag(h.linear_damping) for h in robot.hulls if h.joint == 0), np.zeros(6))
        self.gains = self._gains_arg
        if self.gains is None:
            self.gains = StationGains.design(self.m_diag, self.d_diag, self.omega, self.kappa, self.integral_error)
        g = self.gains
        self._lim = np.array(g.integral_limit)
        self._arm = slice(6, layout.nv)
        self._zero6 = np.zeros(6)
        if self.output == "wrench":
            self.nu, self.B, self.allocator, self.curves = 6, np.eye(6), None, ()
            self._P = pack_station(g.Kp, g.Ki, g.Kd, g.integral_limit, self.freeze_when_saturated)
            return
        thrusters = tuple(getattr(desc.vehicle, "thrusters", ()))
        if not thrusters:
            raise ParameterError(f"the vehicle {getattr(desc.vehicle, 'name', '')!r} has no thrusters: use "
                                 "StationKeeping(output='wrench') with an ideal body-wrench actuator")
        self.curves = tuple(as_curve(t.curve) for t in thrusters)
        groups = {}                          # thrusters sharing a curve: one (vectorized) inverse per step
        for k, t in enumerate(thrusters):
            groups.setdefault(tuple(np.ravel(t.curve)) if np.ndim(t.curve) else id(t.curve), []).append(k)
        self._curve_groups = tuple((self.curves[ks[0]], np.array(ks)) for ks in groups.values())
        self.B = np.asarray(desc.vehicle.allocation_matrix(), dtype=float)
        lims = np.array([c.limits for c in self.curves], dtype=float)
        self.allocator = Allocator(self.B, lims[:, 0], lims[:, 1])
        self.nu = len(thrusters)
        compiled = all(isinstance(c, ThrustCurve) for c in self.curves)     # else the curves invert in Python
        self._commands_in_kernel = compiled
        self._P = pack_station(g.Kp, g.Ki, g.Kd, g.integral_limit, self.freeze_when_saturated, self.allocator.pinv,
                               lims[:, 0], lims[:, 1], self.curves if compiled else None)

    # -- the law ----------------------------------------------------------------------------------
    def restoring(self, q) -> np.ndarray:
        """``g_hat(q)`` (6,) of the nominal (N, N m): see :func:`restoring_wrench`."""
        self._require_bound()
        return restoring_wrench(self.robot, self.nominal, q, self._data)

    def feedforward_wrench(self, q, v, a_arm) -> np.ndarray:
        """``w_ff`` (6,): first six entries of ``rnea(q, v, [0_6; a_arm])`` of the nominal with gravity zero.

        With ``feedforward_hydro`` the base rows of ``M_A [0; a_arm] + h_A - tau_D`` are added.

        Parameters
        ----------
        q : array (nq,)
        v : array (nv,)
        a_arm : array (nv - 6,)
            The arm's desired joint accelerations (rad/s^2).
        """
        self._require_bound()
        a = np.zeros(self.robot.nv)
        a[self._arm] = a_arm
        w = np.array(pin.rnea(self._ff_model, self._ff_data, q, v, a)[:6])
        if self.feedforward_hydro:
            H = self.nominal.hydro_terms(q, v)
            w += (np.asarray(H.M_A) @ a)[:6] + np.asarray(H.h_A)[:6] - np.asarray(H.tau_D)[:6]
        return w

    def initial_state(self, integral=None) -> StationState:
        """Zero integral (or the given one, (6,), clamped), zero error and wrench, scale 1."""
        self._require_bound()
        xi = np.zeros(6) if integral is None else np.array(integral, dtype=float)
        if xi.shape != (6,) or not np.all(np.isfinite(xi)):
            raise StateError(f"integral must be 6 finite numbers (m s, rad s), got {integral!r}")
        return StationState(np.clip(xi, -self._lim, self._lim), np.zeros(6), np.zeros(6), 1.0)

    def _check_state(self, state):
        xi = getattr(state, "integral", None)
        if not isinstance(xi, np.ndarray) or xi.shape != (6,) or not np.all(np.isfinite(xi)):
            raise StateError(f"state must be a StationState (from initial_state()), got {type(state).__name__}")

    def update_trusted(self, t, meas, ref, state, period):
        """One control step without input checks.

        Parameters
        ----------
        t : float
            Time (s), unused (the law is time-invariant).
        meas : Measurement
            ``(q (nq,), v (nv,), z (nz,))`` of the whole UVMS; ``z`` is not used.
        ref : tuple of 3 ndarray
            ``(q_d (nq,), v_d (nv,), a_d (nv,))``: the vehicle's set-point ``q_d[:7]``, body twist
            ``v_d[:6]``; the arm's accelerations ``a_d[6:]`` feed the feed-forward.
        state : StationState
        period : float
            Control period T (s): the integral advances by ``T e``.

        Returns
        -------
        u : ndarray (nu,)
            Thruster commands in [-1, 1] (n_t,), or the wrench (6,) with ``output="wrench"``.
        new_state : StationState
        """
        q, v, _ = meas
        q_d, v_d, a_d = ref
        w_ff = self.feedforward_wrench(q, v, a_d[self._arm]) if self.feedforward else self._zero6
        f, u, xi, e, w = np.empty(self.nu), np.empty(self.nu), np.empty(6), np.empty(6), np.empty(6)
        G, G_B = self._restoring_terms(q)
        s = station_law(q, v, q_d, v_d, state.integral, G, G_B, w_ff, self._P, float(period), f, u, xi, e, w)
        if s < 0.0:
            raise StateError(f"{self.label}: non-finite desired wrench {w} (check meas and ref)")
        if self.allocator is None:
            u = f
        elif not self._commands_in_kernel:
            for curve, ks in self._curve_groups:
                u[ks] = curve.command(f[ks])                 # c = F^-1(f) on the monotone part
        return u, StationState(xi, e, w, s)

    def compiled_parts(self):
        """``(P, (model, data, buoyancy))`` for a compiled loop -- the law's packed constants, and the nominal's
        generalized gravity ``G = computeGeneralizedGravity(model, data, q)`` and buoyancy ``G_B = buoyancy(q)``
        (g_hat = G - G_B; ``data`` is the run's own) -- or None when the loop must call :meth:`update_trusted`
        (the arm's feed-forward is on, or the thrust curves invert in Python)."""
        self._require_bound()
        if self.feedforward or not (self.allocator is None or self._commands_in_kernel):
            return None
        fast = getattr(self.nominal, "buoyancy_function", None)       # a Plant's; else its buoyancy_forces
        buoyancy = fast() if callable(fast) else self._buoyancy
        return self._P, (self._model, self._model.createData(), buoyancy)

    def _restoring_terms(self, q):
        """``(G, G_B)`` (nv,): the nominal's generalized gravity and buoyancy at ``q``, whose base rows give
        ``g_hat = G - G_B`` (:func:`restoring_wrench`; the compiled law subtracts them)."""
        return pin.computeGeneralizedGravity(self._model, self._data, q), self._buoyancy(q)

    def signals(self, state) -> dict:
        """``{"wrench_norm" (N-ish), "thrust_scale", "position_error" (m), "attitude_error" (rad)}`` of a state.

        From the last update: ``|w_d|``, the allocation scale ``s`` (1: within the limits), ``|e_p|``, ``|e_R|``.
        """
        e, w = state.error, state.wrench      # squares as products (numpy's scalar ** 2 can be 1 ulp off)
        return {"wrench_norm": math.sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2] + w[3] * w[3] + w[4] * w[4]
                                         + w[5] * w[5]),
                "thrust_scale": float(state.scale),
                "position_error": math.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]),
                "attitude_error": math.sqrt(e[3] * e[3] + e[4] * e[4] + e[5] * e[5])}

    def __repr__(self) -> str:
        g = "default" if self.gains is None else f"Kp={list(self.gains.Kp)}, Ki={list(self.gains.Ki)}, " \
                                                 f"Kd={list(self.gains.Kd)}"
        return (f"StationKeeping(omega={self.omega:g}, gains={g}, feedforward={self.feedforward}, "
                f"output={self.output!r})")
