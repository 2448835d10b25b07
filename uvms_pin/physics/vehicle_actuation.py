"""Actuation of a floating vehicle: its thrusters and an ideal body-wrench actuator (docs/model.md §8).

Both follow the actuation protocol of :mod:`uvms_pin.physics.actuation`; their
``torque`` is the body wrench (6,) on the vehicle, which the plant maps through
the vehicle's Jacobian (the base rows of the generalized force). Thrust curves
and allocation are in :mod:`uvms_pin.physics.thrusters`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from numba import njit

from ..errors import ParameterError, StateError
from .thrusters import (WRENCH_AXES, Allocator, ThrusterCommands, allocation_matrix, as_curves, commands_from,
                        curve_limits, frozen_array, poly_table, poly_thrusts, scale_to_limits)

__all__ = ["Thrusters", "BodyWrench", "thrust_lag_rate"]


# -- actuation models ---------------------------------------------------------------------------------

@njit(cache=True)
def thrust_lag_rate(f_ss, f, tau):
    """``df/dt`` (N/s) of one lagged thruster: ``(F(c) - f) / tau_T`` (docs/model.md §8).

    ``f_ss = F(c)`` is the steady thrust of the held command (N), ``f`` the thrust (N), ``tau`` (s) > 0.
    """
    return (f_ss - f) / tau


class _VehicleActuation:
    """What the vehicle's actuation models share: their own size and the wrench as their torque."""

    def sized(self, nv: int):
        """This model (sized by itself); ParameterError unless the model floats (``nv >= 6``)."""
        if nv < 6:
            raise ParameterError(f"{type(self).__name__} drives a floating vehicle (a free-flyer root, nv >= 6), "
                                 f"but the model has nv = {nv}; build the model with the vehicle, or use DCMotors / "
                                 "DirectTorque on the arm")
        return self

    def torque(self, z, u) -> np.ndarray:
        """The body wrench (6,), as ``wrench``; the plant maps it through the vehicle's Jacobian."""
        return self.wrench(z, u)


@dataclass(frozen=True, eq=False)
class Thrusters(_VehicleActuation):
    """The vehicle's thrusters as an actuation model (docs/model.md §8).

    Input ``u = c``: n_t commands, applied clipped to [-1, 1]; steady thrusts ``F_k(c_k)``;
    body wrench ``B_T f`` (6,). Without lag (every time constant 0) ``f = F(c)``, ``nz = 0``;
    with lag the thrusts are the state ``z = f`` (N), ``tau_T df/dt = F(c) - f``, ``nz = n_t``.
    The protocol methods take ``z`` (nz,), ``v`` (unused) and ``u`` (n_t,); :meth:`torque` is
    the body wrench, which the plant maps through the vehicle's Jacobian.

    Attributes
    ----------
    positions : array (n_t, 3)
        Thruster positions (m, vehicle frame FLU).
    axes : array (n_t, 3)
        Unit thrust axes (FLU).
    curves : curve or sequence of n_t curves
        :class:`ThrustCurve`, :class:`PowerThrustCurve` or polynomial coefficients; stored as a tuple of objects.
    time_constants : float or array (n_t,)
        Lag time constants ``tau_T`` (s): all 0 (no lag) or all > 0.
    names : sequence of str or None
        Thruster names (None: ``thruster1``, ...).
    B : array (6, n_t)
        The allocation matrix (computed).
    """

    positions: np.ndarray
    axes: np.ndarray
    curves: object
    time_constants: object = 0.0
    names: object = None
    B: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        B = allocation_matrix(self.positions, self.axes)
        n_t = B.shape[1]
        tau = np.broadcast_to(np.asarray(self.time_constants, dtype=float), (n_t,))
        if not np.all(np.isfinite(tau)) or np.any(tau < 0):
            raise ParameterError(f"thruster time constants must be finite and >= 0 (s; 0: no lag), got {tau.tolist()}")
        if np.any(tau > 0) and np.any(tau == 0):
            raise ParameterError(f"thruster time constants {tau.tolist()} mix lagged (> 0) and instantaneous (0) "
                                 "thrusters; give every thruster a time constant > 0, or all 0")
        names = tuple(f"thruster{k + 1}" for k in range(n_t)) if self.names is None else tuple(map(str, self.names))
        if len(names) != n_t:
            raise ParameterError(f"Thrusters.names must have {n_t} entries (one per thruster), got {len(names)}")
        for name, value in (("positions", np.reshape(self.positions, (n_t, 3))),
                            ("axes", np.reshape(self.axes, (n_t, 3))), ("time_constants", tau), ("B", B)):
            object.__setattr__(self, name, frozen_array(value))
        object.__setattr__(self, "curves", as_curves(self.curves, n_t))
        object.__setattr__(self, "names", names)

    @classmethod
    def from_thrusters(cls, thrusters) -> "Thrusters":
        """From descriptions with ``position``, ``axis``, ``curve``, ``time_constant`` (and ``name``).

        Parameters
        ----------
        thrusters : sequence of thruster descriptions, e.g. ``uvms_pin.vehicle.Thruster``
        """
        ts = list(thrusters)
        if not ts:
            raise ParameterError("Thrusters need at least one thruster description")
        names = [getattr(t, "name", None) for t in ts]
        return cls(positions=[t.position for t in ts], axes=[t.axis for t in ts], curves=[t.curve for t in ts],
                   time_constants=[t.time_constant for t in ts], names=None if None in names else names)

    @classmethod
    def from_vehicle(cls, vehicle) -> "Thrusters":
        """From a vehicle description's ``thrusters`` (e.g. ``uvms_pin.vehicle.VehicleParams``).

        Parameters
        ----------
        vehicle : object with a ``thrusters`` sequence
        """
        return cls.from_thrusters(vehicle.thrusters)

    @property
    def n_t(self) -> int:
        """Number of thrusters."""
        return self.B.shape[1]

    @property
    def nu(self) -> int:
        """Inputs: one command per thruster."""
        return self.n_t

    @property
    def lagged(self) -> bool:
        """True if the thrusts are state (time constants > 0)."""
        return bool(np.any(self.time_constants > 0))

    @property
    def nz(self) -> int:
        """States: the n_t thrusts when lagged, else 0."""
        return self.n_t if self.lagged else 0

    def z_names(self, joint_names=None) -> tuple:
        """``("thruster1.f", ...)`` when lagged, else ``()`` (``joint_names`` is not used)."""
        return tuple(f"{n}.f" for n in self.names) if self.lagged else ()

    @property
    def allocation_matrix(self) -> np.ndarray:
        """``B_T`` (6, n_t), column ``k = [d_k ; r_k x d_k]``."""
        return self.B

    @property
    def thrust_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """``(f_min, f_max)`` (N), arrays (n_t,), from the curves."""
        return curve_limits(self.curves)

    def applied(self, u_cmd) -> np.ndarray:
        """The commands the thrusters receive: ``clip(u_cmd, -1, 1)``, (n_t,)."""
        u = np.asarray(u_cmd, dtype=float)
        if u.shape != (self.n_t,):
            raise StateError(f"thruster commands must have shape ({self.n_t},), got {u.shape}")
        return np.clip(u, -1.0, 1.0)

    def steady_thrust(self, u) -> np.ndarray:
        """``F_k(c_k)`` (N), (n_t,), at the applied commands; constant while a command is held (the last
        commands' thrusts are remembered: the integrator's stages ask four times per step)."""
        key = np.asarray(u, dtype=float).tobytes()
        last = self.__dict__.get("_last_thrust")
        if last is not None and last[0] == key:
            return last[1].copy()
        c = self.applied(u)
        table = self.polynomial_table()
        if table.shape[0]:                 # every curve a polynomial: all thrusts in one compiled call
            f = np.empty(self.n_t)
            poly_thrusts(table, c, f)
        else:
            f = np.array([curve.thrust(c[k]) for k, curve in enumerate(self.curves)], dtype=float)
        self.__dict__["_last_thrust"] = (key, f)
        return f.copy()

    def polynomial_table(self) -> np.ndarray:
        """The curves' coefficient table for :func:`~uvms_pin.physics.thrusters.poly_thrusts` (built once;
        (0, 0) unless all are polynomials; read-only)."""
        table = self.__dict__.get("_poly_table")
        if table is None:
            table = self.__dict__["_poly_table"] = poly_table(self.curves)
        return table

    def thrust(self, z, u) -> np.ndarray:
        """The thrusts now (N), (n_t,): the state ``z`` when lagged, else ``F(c)``."""
        if not self.lagged:
            return self.steady_thrust(u)
        z = np.asarray(z, dtype=float)
        if z.shape != (self.n_t,):
            raise StateError(f"the thrust state must have shape ({self.n_t},), got {z.shape}")
        return z

    def wrench(self, z, u) -> np.ndarray:
        """Body wrench ``B_T f`` (6,) [force N; moment N m about the vehicle origin]."""
        return self.B @ self.thrust(z, u)

    def rate(self, z, v, u) -> np.ndarray:
        """``df/dt`` (N/s), (nz,), by :func:`thrust_lag_rate`; empty without lag."""
        if not self.lagged:
            return np.zeros(0)
        f, f_ss = self.thrust(z, u), self.steady_thrust(u)
        return np.array([thrust_lag_rate(f_ss[k], f[k], self.time_constants[k]) for k in range(self.n_t)])

    def kernel_arrays(self):
        """``(B (6, n_t), time constants (nz,))`` for the plant's kernel, which is given
        :meth:`kernel_input` once per held command (the thrusts are ``z`` when lagged, else that input)."""
        return np.ascontiguousarray(self.B), np.ascontiguousarray(self.time_constants[:self.nz])

    def kernel_input(self, u) -> np.ndarray:
        """What the kernel needs of the held commands ``u`` (n_t,) (a float array, as the integrators give
        it): the steady thrusts ``F_k(c_k)`` (N) of the commands clipped to [-1, 1] (a new array)."""
        table = self.polynomial_table()
        if table.shape[0] and u.shape == (self.n_t,):
            f = np.empty(self.n_t)
            poly_thrusts(table, u, f)          # clips each command to [-1, 1] itself
            return f
        return self.steady_thrust(u)

    @cached_property
    def allocator(self) -> Allocator:
        """The :class:`Allocator` within the curves' limits (built on first use; ParameterError if rank < 6)."""
        return Allocator(self.B, *self.thrust_limits)

    def commands_for(self, w_d) -> ThrusterCommands:
        """Commands for desired body wrench(es) ``w_d`` (6,) or (N, 6), as :func:`wrench_to_commands`."""
        return commands_from(self.allocator, self.curves, w_d)

    def to_dict(self) -> dict:
        return {"names": list(self.names), "positions": self.positions.tolist(), "axes": self.axes.tolist(),
                "curves": [c.to_dict() if hasattr(c, "to_dict") else repr(c) for c in self.curves],
                "time_constants": self.time_constants.tolist()}

    def __repr__(self) -> str:
        return f"Thrusters(n_t={self.n_t}, names={self.names}, lagged={self.lagged})"


@dataclass(frozen=True, eq=False)
class BodyWrench(_VehicleActuation):
    """An ideal, saturated body-wrench actuator, for vehicles without thruster data (docs/model.md §8).

    Input ``u``: the body wrench (6,) [force N; moment N m about the vehicle origin]; no state.

    Attributes
    ----------
    limits : float or array (6,) or None
        Per-axis limits (N, N m), > 0; None: unlimited.
    keep_direction : bool
        False (default): each entry clipped to its limit. True: the whole wrench scaled down
        until every entry is within its limit (direction kept, as :func:`allocate`).
    """

    limits: object = None
    keep_direction: bool = False

    nu = 6
    nz = 0

    def __post_init__(self):
        lim = np.broadcast_to(np.asarray(np.inf if self.limits is None else self.limits, dtype=float), (6,))
        if np.any(np.isnan(lim)) or np.any(lim <= 0):
            raise ParameterError(f"BodyWrench.limits must be > 0 per axis {WRENCH_AXES} (N, N m; None or inf: "
                                 f"unlimited), got {lim.tolist()}")
        object.__setattr__(self, "limits", frozen_array(lim))

    def z_names(self, joint_names=None) -> tuple:
        """No state: ``()``."""
        return ()

    @property
    def allocation_matrix(self) -> np.ndarray:
        """The identity (6, 6): the input is the wrench."""
        return np.eye(6)

    def applied(self, u_cmd) -> np.ndarray:
        """The wrench the vehicle receives (6,): clipped per axis (scaled as a whole with ``keep_direction``)."""
        u = np.asarray(u_cmd, dtype=float)
        if u.shape != (6,):
            raise StateError(f"a body-wrench command must have shape (6,), got {u.shape}")
        return scale_to_limits(u, -self.limits, self.limits)[0] if self.keep_direction else \
            np.clip(u, -self.limits, self.limits)

    def wrench(self, z, u) -> np.ndarray:
        """Body wrench (6,): :meth:`applied` of ``u``."""
        return self.applied(u)

    def rate(self, z, v, u) -> np.ndarray:
        """No state: an empty array."""
        return np.zeros(0)

    def kernel_arrays(self):
        """``(I6, no time constants)``: the kernel applies :meth:`kernel_input` as the body wrench."""
        return np.eye(6), np.zeros(0)

    def kernel_input(self, u) -> np.ndarray:
        """The applied wrench (6,) of the held command (:meth:`applied`)."""
        return self.applied(u)

    def to_dict(self) -> dict:
        return {"limits": [None if math.isinf(x) else float(x) for x in self.limits],
                "keep_direction": self.keep_direction}
