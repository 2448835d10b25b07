"""The controller protocol, the measurement and state objects, and the checks the controllers share.

A controller is built with keyword gains and knows nothing of the robot until
it is bound to the plant's state layout; binding sizes it and builds its
nominal model from the robot's description (never from the plant)::

    bound = controller.bind(plant.layout)            # sized to layout.nv joints
    state = bound.initial_state()
    for k in range(N):
        u, state = bound.update(t, Measurement(q, v, z), (q_d, v_d, a_d), state, period)

``update`` never mutates its inputs; it returns a new input array and a new
state object (python-control style: what evolves -- the adaptive weights -- is
explicit state). The controller is digital: ``period`` is the control period
(s) over which the caller holds ``u`` and over which the controller advances
its state (docs/model.md section 6). ``update_trusted`` is the same step
without the input checks, for a caller that validated the shapes once (the
simulator). A bound controller may also offer ``run_loop(state, x, reference,
period, steps)``: the same step compiled for one run of the simulator
(:class:`RunLoop`, bit for bit the ``update_trusted`` loop); PD, NN and NN-NFTSM
do (on revolute and prismatic joints with their own nominal models).

Joint errors are taken on the configuration manifold,
``e = pinocchio.difference(model, q, q_d)`` (nv,), so that a continuous joint
(``nq = 2``, ``nv = 1``) is never subtracted by hand; on revolute and
prismatic joints this is ``q_d - q`` to the last bit.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from typing import Any, Dict, NamedTuple, Protocol, Tuple, runtime_checkable

import numpy as np
import pinocchio as pin

from ..errors import ParameterError, StateError
from .kernels import RUN_HEADER, all_finite_values, run_hold, run_layout

__all__ = ["Controller", "BoundController", "ControllerBase", "Measurement", "all_finite", "JointGeometry", "PDState",
           "NNState", "NO_ERROR", "check_measurement", "check_reference", "check_period", "check_size",
           "declared_size", "gain_vector", "gain_scalar", "listed", "RunLoop"]


class Measurement(NamedTuple):
    """What a controller measures at a control instant, by name.

    Attributes
    ----------
    q : ndarray (nq,)
        Joint configuration (rad, m; ``(cos, sin)`` pairs for continuous joints).
    v : ndarray (nv,)
        Joint velocity (rad/s, m/s).
    z : ndarray (nz,)
        Actuator state: the motor currents ``I`` (A) for DC motors, empty for direct torque.
    """

    q: np.ndarray
    v: np.ndarray
    z: np.ndarray


@runtime_checkable
class Controller(Protocol):
    """What a controller offers before it knows the robot: a label and :meth:`bind`.

    Attributes
    ----------
    label : str
        Short name for tables and plots (``"PD"``, ``"NN"``, ``"NN-NFTSM"``).
    """

    label: str

    def bind(self, layout) -> "BoundController":
        """The controller sized for ``layout`` (a ``StateLayout``), with its nominal model built.

        Raises
        ------
        ParameterError
            The controller was built for another number of joints (the message
            names both sizes and the fix), or its nominal model does not fit.
        """


@runtime_checkable
class BoundController(Protocol):
    """What the simulator needs from a bound controller (the result of :meth:`Controller.bind`).

    Attributes
    ----------
    label : str
    n : int
        Number of joints (``layout.nv``).
    """

    label: str
    n: int

    def initial_state(self) -> Any:
        """The controller state at t = 0 (an immutable object)."""

    def update(self, t: float, meas, ref, state, period: float) -> Tuple[np.ndarray, Any]:
        """One control step, with every input checked.

        Parameters
        ----------
        t : float
            Time (s) at the start of the control period.
        meas : Measurement
            ``(q (nq,), v (nv,), z (nz,))`` (rad, rad/s, A).
        ref : tuple of 3 array_like
            ``(q_d (nq,), v_d (nv,), a_d (nv,))`` (rad, rad/s, rad/s^2).
        state : object
            The controller state returned by the previous call (or ``initial_state()``).
        period : float
            Control period (s), >= 0.

        Returns
        -------
        u : ndarray (nu,)
            The command (motor voltages, V), a new array, held over the period.
        new_state : object
            The state at ``t + period``.
        """

    def update_trusted(self, t: float, meas, ref, state, period: float) -> Tuple[np.ndarray, Any]:
        """:meth:`update` without the input checks: contiguous float arrays of the right shapes."""

    def signals(self, state) -> Dict[str, float]:
        """Scalar signals of a state worth recording (``{"w1_norm", "w2_norm"}`` for NN; PD: ``{}``)."""


@dataclass(frozen=True)
class PDState:
    """The (empty) state of a PD controller: it has nothing that evolves."""


class NNState(NamedTuple):
    """State of a cascade RBF-NN controller: the adaptive weights (eq. 17). Immutable.

    A named tuple (cheap to build once per control step). Treat its arrays as
    immutable: the controllers never write them and return new arrays in a new
    state at every step. (They are not flagged read-only because Numba's
    dispatcher takes a slow path for read-only arrays, ~0.25 us each per call.)

    Attributes
    ----------
    W1_hat : ndarray (p1, n)
        Weights of the mechanical-loop network; ``W1_hat^T h1(X1)`` (N m) estimates
        what the nominal model misses.
    W2_hat : ndarray (p2, n)
        Weights of the electrical-loop network; ``W2_hat^T h2(X2)`` (V).
    """

    W1_hat: np.ndarray
    W2_hat: np.ndarray


class RunLoop:
    """A bound controller's control step compiled for one run of the simulator (its fast path).

    :func:`~uvms_pin.sim.simulate.simulate` asks a bound controller for one with
    ``bound.run_loop(state, x, (Q_d, V_d, A_d), period, steps)`` when the plant has a compiled
    stepper whose state ``x`` it overwrites in place and the drive has no current limit; a controller
    without ``run_loop`` (or one that returns None) runs through :meth:`BoundController.update_trusted`.
    The run owns one float buffer (a copy of the law's constants, the state, the reference, the
    records), so that each control step is one or two compiled calls with a few arguments; its
    results are those of the ``update_trusted`` loop, bit for bit.

    Parameters
    ----------
    constants : ndarray
        The law's constant parameters (copied into the buffer).
    state : sequence of ndarray
        The initial state's arrays (copied; the buffer's copy is advanced in place).
    nu : int
        Size of the command.
    signal_names : tuple of str
        The names of ``signals(state)``, in order (the columns of ``S``).
    reference : tuple of 3 ndarray
        ``(Q_d (steps + 1, nq), V_d (steps + 1, nv), A_d (steps + 1, nv))`` (copied).
    period : float
        Control period (s).
    steps : int
        Steps of the run.

    Attributes
    ----------
    buffer : ndarray
        The run buffer (layout: :func:`~uvms_pin.control.kernels.run_layout`).
    u : ndarray (nu,)
        The input held since the last control instant (a view of the buffer, passed to the stepper).
    u_max : ndarray (nu,)
        The drive's voltage limit (inf: none; see :meth:`limit_voltage`).
    U, U_cmd : ndarray (steps + 1, nu)
        Applied and commanded inputs per row (views; NaN until written).
    S : ndarray (steps + 1, ns)
        The signals after each row's update (views; zeros until written).
    state : tuple of ndarray
        Views of the state in the buffer.
    update : callable ``k -> int``
        The control step at row ``k`` (set by the controller): 0 ok, else a code for :meth:`error`.
    """

    def __init__(self, constants, state, nu: int, signal_names, reference, period: float, steps: int):
        Q_d, V_d, A_d = (np.asarray(r, dtype=np.float64) for r in reference)
        nq, nv = Q_d.shape[1], V_d.shape[1]
        constants = np.asarray(constants, dtype=np.float64).ravel()
        state = [np.asarray(a, dtype=np.float64) for a in state]
        n_state = sum(a.size for a in state)
        self.signal_names = tuple(signal_names)
        ns, rows = len(self.signal_names), steps + 1
        header, size = run_layout(nq, nv, nu, ns, constants.size, n_state, steps, float(period))
        buf = np.empty(size)
        buf[:RUN_HEADER] = header
        o_const, o_state, o_u, o_max, o_ref, o_rec, o_cmd, o_sig = (int(h) for h in header[4:12])
        buf[o_const:o_state] = constants
        self.state, o = [], o_state
        for a in state:
            view = buf[o:o + a.size].reshape(a.shape)
            view[...] = a
            self.state.append(view)
            o += a.size
        self.state = tuple(self.state)
        self.u = buf[o_u:o_u + nu]
        self.u[:] = 0.0
        self.u_max = buf[o_max:o_max + nu]
        self.u_max[:] = np.inf
        ref = buf[o_ref:o_rec].reshape(rows, nq + 2 * nv)
        ref[:, :nq], ref[:, nq:nq + nv], ref[:, nq + nv:] = Q_d, V_d, A_d
        self.U = buf[o_rec:o_cmd].reshape(rows, nu)
        self.U_cmd = buf[o_cmd:o_sig].reshape(rows, nu)
        self.S = buf[o_sig:].reshape(rows, ns)
        self.U[:] = np.nan
        self.U_cmd[:] = np.nan
        self.S[:] = 0.0
        self.buffer = buf
        self.update = None
        self._messages = {}

    def limit_voltage(self, u_max):
        """Apply the drive's voltage limit ``|u| <= u_max`` (float or (nu,), V; inf: none) to ``u`` and ``U``."""
        self.u_max[:] = u_max

    def hold(self, k: int):
        """Row ``k`` of ``U``, ``U_cmd``, ``S`` := row ``k - 1`` (a step between control instants)."""
        run_hold(self.buffer, k)

    def on_error(self, messages: dict):
        """Set the failure texts: ``{code: message}`` (the code ``update`` returns)."""
        self._messages = dict(messages)

    def error(self, code: int) -> StateError:
        """The :class:`StateError` of a non-zero code of :attr:`update` (what ``update_trusted`` raises)."""
        msg = self._messages.get(code)
        if callable(msg):
            msg = msg()
        return StateError(msg if msg is not None else f"the controller failed with status {code}")


# -- configuration geometry -----------------------------------------------------------------------

#: Passed to the kernels in place of the error vector when ``e = q_d - q`` is computed inside.
NO_ERROR = np.empty(0)


class JointGeometry:
    """Joint errors and tangent coordinates on the configuration manifold of a layout's model.

    Depends only on the joint types (never on masses), so the layout's own
    Pinocchio model is used. ``euclidean`` is True when every joint is a
    vector space with zero neutral configuration (revolute, prismatic): the
    kernels then take ``e = q_d - q`` and ``q`` themselves, bit for bit what
    ``pinocchio.difference`` gives.

    Parameters
    ----------
    model : pinocchio.Model
    """

    def __init__(self, model):
        self.model = model
        self.neutral = pin.neutral(model)
        self.euclidean = bool(model.nq == model.nv and not np.any(self.neutral))

    def error(self, q, q_d) -> np.ndarray:
        """``e = difference(q, q_d)`` (nv,): the tangent vector from ``q`` to ``q_d`` (``q_d - q`` on revolute joints)."""
        return pin.difference(self.model, q, q_d)

    def tangent(self, q) -> np.ndarray:
        """``difference(neutral, q)`` (nv,): the angle of a continuous joint, ``q`` itself on revolute joints."""
        return pin.difference(self.model, self.neutral, q)


# -- checks shared by the controllers -------------------------------------------------------------

def _float_vector(a):
    return np.ascontiguousarray(a, dtype=np.float64)


def check_measurement(meas, nq: int, nv: int, nz: int) -> Measurement:
    """``meas`` as a :class:`Measurement` of finite float arrays (nq,), (nv,), (nz,).

    Raises
    ------
    StateError
        Not three entries (e.g. a concatenated state), a wrong shape, or non-finite entries.
    """
    try:
        q, v, z = meas
    except (TypeError, ValueError):
        raise StateError("meas must be Measurement(q, v, z) (uvms_pin.control.Measurement); split a "
                         "concatenated state with plant.layout.split(x)") from None
    q, v, z = _float_vector(q), _float_vector(v), _float_vector(z)
    if q.shape != (nq,) or v.shape != (nv,) or z.shape != (nz,):
        raise StateError(f"meas must have shapes q ({nq},), v ({nv},), z ({nz},); got {q.shape}, {v.shape}, "
                         f"{z.shape}")
    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v)) and np.all(np.isfinite(z))):
        raise StateError("meas (the measured q, v, z) has non-finite entries")
    return Measurement(q, v, z)


def check_reference(ref, nq: int, nv: int | None = None):
    """``(q_d (nq,), v_d (nv,), a_d (nv,))`` as finite float arrays, from a 3-tuple or a (3, n) array.

    ``nv`` defaults to ``nq``.

    Raises
    ------
    StateError
        Not three entries, a wrong shape, or non-finite entries.
    """
    nv = nq if nv is None else nv
    try:
        q_d, v_d, a_d = ref
    except (TypeError, ValueError):
        raise StateError(f"ref must be (q_d, q_dot_d, q_ddot_d): three arrays of shapes ({nq},), ({nv},), "
                         f"({nv},)") from None
    q_d, v_d, a_d = _float_vector(q_d), _float_vector(v_d), _float_vector(a_d)
    if q_d.shape != (nq,) or v_d.shape != (nv,) or a_d.shape != (nv,):
        raise StateError(f"ref entries must have shapes ({nq},), ({nv},), ({nv},), got {q_d.shape}, "
                         f"{v_d.shape}, {a_d.shape}")
    if not (np.all(np.isfinite(q_d)) and np.all(np.isfinite(v_d)) and np.all(np.isfinite(a_d))):
        raise StateError("ref (q_d, q_dot_d, q_ddot_d) has non-finite entries")
    return q_d, v_d, a_d


def all_finite(u) -> bool:
    """True if every entry of a command (n,) is finite (one compiled loop for float arrays)."""
    if type(u) is np.ndarray and u.dtype == np.float64 and u.ndim == 1:
        return all_finite_values(u)
    return bool(np.all(np.isfinite(np.asarray(u, dtype=float))))


def check_period(period) -> float:
    """The control period (s) as a float >= 0, or :class:`ParameterError`."""
    try:
        T = float(period)
    except (TypeError, ValueError):
        T = math.nan
    if not math.isfinite(T) or T < 0.0:
        raise ParameterError(f"period (control period, s) must be finite and >= 0, got {period!r}")
    return T


def check_size(n, name: str = "n") -> int:
    """A joint count as an int >= 1, or :class:`ParameterError` naming ``name``."""
    if isinstance(n, (bool, np.bool_)) or not isinstance(n, (int, np.integer, float)) or int(n) != n or n < 1:
        raise ParameterError(f"{name} (number of joints) must be an integer >= 1, got {n!r}")
    return int(n)


def gain_vector(name: str, value, n: int, *, low: float = 0.0, strict: bool = False,
                high: float | None = None, high_strict: bool = False, what: str = "") -> np.ndarray:
    """A gain given as a scalar or per joint, broadcast to a read-only float array (n,).

    Parameters
    ----------
    name : str
        Parameter name used in the error message.
    value : float or array_like (n,)
    low, strict : float, bool
        Lower bound; ``strict`` makes it exclusive.
    high, high_strict : float or None, bool
        Optional upper bound; ``high_strict`` makes it exclusive.
    what : str
        Optional description of the parameter for the message.

    Raises
    ------
    ParameterError
        Wrong shape, non-finite entries, or a value out of range; the message
        names the parameter and its valid range.
    """
    rng = ("(" if strict else "[") + f"{low:g}, " + ("inf)" if high is None else
                                                     f"{high:g}" + (")" if high_strict else "]"))
    desc = f" ({what})" if what else ""
    try:
        a = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ParameterError(f"{name}{desc} must be a number or an array of {n}, got {value!r}") from None
    if a.ndim == 0:
        a = np.full(n, float(a))
    if a.shape != (n,):
        raise ParameterError(f"{name}{desc} must be a scalar or have shape ({n},), got shape {a.shape}")
    bad = ~np.isfinite(a)
    bad |= (a <= low) if strict else (a < low)
    if high is not None:
        bad |= (a >= high) if high_strict else (a > high)
    if np.any(bad):
        raise ParameterError(f"{name}{desc} must be finite and in {rng}, got {value!r}")
    a.flags.writeable = False
    return a


def gain_scalar(name: str, value, *, low: float = 0.0, strict: bool = False, what: str = "") -> float:
    """A scalar gain as a float, or :class:`ParameterError` naming ``name`` and its valid range."""
    rng = ("(" if strict else "[") + f"{low:g}, inf)"
    desc = f" ({what})" if what else ""
    try:
        a = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{name}{desc} must be a finite number in {rng}, got {value!r}") from None
    if not math.isfinite(a) or (a <= low if strict else a < low):
        raise ParameterError(f"{name}{desc} must be finite and in {rng}, got {value!r}")
    return a


def listed(a):
    """A gain for a repr: a list for an array, the value itself for a scalar."""
    return a.tolist() if isinstance(a, np.ndarray) else a


def declared_size(sources) -> Tuple[int | None, str]:
    """The joint count that the user's arguments fix, and where it comes from.

    Parameters
    ----------
    sources : iterable of (str, int or None)
        ``(description, size)`` pairs, e.g. ``("Kp of length 3", 3)``; None: no size.

    Returns
    -------
    n : int or None
        The common size, None when nothing fixes it (the controller sizes itself at bind).
    source : str
        What fixed it (for messages).

    Raises
    ------
    ParameterError
        Two sources disagree (the message names both and says they must have the same shape).
    """
    n, source = None, ""
    for what, size in sources:
        if size is None:
            continue
        if n is None:
            n, source = int(size), what
        elif int(size) != n:
            raise ParameterError(f"per-joint arguments disagree on the number of joints: {source} but "
                                 f"{what}; give every per-joint value with the same shape, or scalars")
    return n, source


class ControllerBase:
    """Binding and checked updates shared by the controllers (a subclass supplies the law).

    A subclass sets ``label`` and calls :meth:`_declare` with the size its
    arguments fix (or None) in its constructor, and implements ``_setup(layout)``
    (size the law, build the nominal model), ``_check_state(state)``,
    ``initial_state``, ``update_trusted`` and ``signals``.

    Attributes
    ----------
    n : int or None
        Number of joints: the declared size before binding (None when the
        controller sizes itself at bind), ``layout.nv`` after.
    layout : StateLayout or None
        The layout the controller is bound to (None before :meth:`bind`).
    """

    label = "controller"
    layout = None
    n: int | None = None
    geometry = None
    _declared: int | None = None
    _size_source = ""

    def _declare(self, n, source: str):
        """Record the size the constructor's arguments fix (None: sized at bind) and where it comes from."""
        self._declared = self.n = n
        self._size_source = source

    @property
    def is_bound(self) -> bool:
        """True once :meth:`bind` made this object (it is sized and has its nominal model)."""
        return self.layout is not None

    def bind(self, layout):
        """A new controller of the same kind, sized for ``layout`` and ready to run.

        Parameters
        ----------
        layout : StateLayout
            The plant's state layout (``plant.layout``): ``nq, nv, nz, nu``, the
            Pinocchio ``model`` (for joint errors only) and the robot's
            ``description`` (from which the nominal model is built when none was given).

        Returns
        -------
        The bound controller (``self`` is not modified; binding a bound
        controller to another layout rebinds it from the same arguments).

        Raises
        ------
        ParameterError
            ``layout`` is not a state layout; the controller was built for
            another number of joints; or its nominal model does not fit.
        """
        for attr in ("nq", "nv", "nz", "nu", "model"):
            if not hasattr(layout, attr):
                raise ParameterError(f"bind needs a state layout (plant.layout) with nq, nv, nz, nu and model; "
                                     f"{type(layout).__name__} has no {attr!r}")
        nv = int(layout.nv)
        declared = self._declared
        if declared is not None and declared != nv:
            raise ParameterError(
                f"{self.label}: the controller was built for {declared} joints ({self._size_source}), but the "
                f"robot has {nv} (nv = {nv}); build it without a size (scalar gains, no n, no sized nominal) "
                f"so that bind() sizes it to the robot, or give per-joint values for {nv} joints")
        bound = copy.copy(self)
        bound.layout = layout
        bound.n = nv
        bound.geometry = JointGeometry(layout.model)
        bound._setup(layout)
        return bound

    def _require_bound(self):
        if self.layout is None:
            raise StateError(f"{type(self).__name__} is not bound to a robot yet: use "
                             "bound = controller.bind(plant.layout), then bound.initial_state() and bound.update()")

    def update(self, t, meas, ref, state, period):
        """One control step with every input checked; see :class:`BoundController`.

        Every controller validates the same way here: the measurement and the reference (shapes,
        finite), the period (finite, >= 0) and the state's kind. The command it returns is always
        finite: a law whose output overflows (a finite but huge measurement) raises instead of
        returning ``inf`` or ``NaN``; :func:`~uvms_pin.sim.simulate.simulate` then ends the run as
        diverged, keeping what it computed.

        Raises
        ------
        StateError
            Not bound, wrong shapes, non-finite entries, a state of the wrong kind, or an output that
            is not finite.
        ParameterError
            Negative or non-finite period.
        """
        self._require_bound()
        L = self.layout
        meas = check_measurement(meas, int(L.nq), int(L.nv), int(L.nz))
        ref = check_reference(ref, int(L.nq), int(L.nv))
        T = check_period(period)
        self._check_state(state)
        u, new_state = self.update_trusted(t, meas, ref, state, T)
        if not all_finite(u):
            raise StateError(f"{self.label}: the command overflowed ({np.asarray(u).tolist()}) for a finite input; "
                             "the measured state is beyond the range of the law")
        return u, new_state
