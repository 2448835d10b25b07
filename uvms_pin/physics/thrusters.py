"""Thrusters and the ideal body-wrench actuator of the floating vehicle (docs/model.md §8, §10).

Thruster ``k`` pushes along the unit axis ``d_k`` at the point ``r_k`` (vehicle frame,
FLU, m). Its thrust ``f_k`` (N) gives the body wrench, [force; moment about the vehicle
origin] in Pinocchio's [linear; angular] order::

    w_thr = B_T f,    B_T[:, k] = [d_k ; r_k x d_k]                          (docs/model.md §8)

A command ``c_k`` in [-1, 1] gives the steady thrust ``F(c_k)`` (the thrust curve); an
optional first-order lag ``tau_T df/dt = F(c) - f`` makes the thrusts state. The
propeller's reaction torque is not modelled. The controller goes the other way
(docs/model.md §10): ``f = B_T^+ w_d``, scaled down as a whole into the limits
(:func:`allocate`), then ``c = F^-1(f)`` on the monotone part of each curve
(:func:`wrench_to_commands`). :class:`Thrusters` and :class:`BodyWrench` are actuation
models beside :class:`~uvms_pin.physics.actuation.DCMotors`.
"""

from __future__ import annotations

import functools
import math
import numbers
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from numba import njit

from ..errors import ParameterError, StateError

__all__ = ["allocation_matrix", "ThrustCurve", "PowerThrustCurve", "ThrustPeak", "as_curve", "thrust",
           "command_for_thrust", "thrust_limits", "scale_to_limits", "Allocator", "allocate",
           "ThrusterCommands", "wrench_to_commands", "as_curves", "curve_limits", "commands_from", "frozen_array",
           "WRENCH_AXES", "poly_command", "poly_table", "poly_thrusts"]

#: Names of the six entries of a body wrench, [linear; angular] (N, N m).
WRENCH_AXES = ("Fx", "Fy", "Fz", "Mx", "My", "Mz")
#: Tolerance on the norm of a thruster axis.
AXIS_NORM_TOL = 1e-9
#: Relative singular value below which B_T counts as rank-deficient.
RANK_RTOL = 1e-9


def frozen_array(a) -> np.ndarray:
    """A read-only float copy of ``a``."""
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


def _vectors(name: str, value, n: int | None = None) -> np.ndarray:
    a = np.asarray(value, dtype=float)
    if a.shape == (3,):
        a = a[None, :]
    if a.ndim != 2 or a.shape[1] != 3 or a.shape[0] < 1 or (n is not None and a.shape[0] != n):
        raise ParameterError(f"thruster {name} must have shape ({'n_t' if n is None else n}, 3) (one 3-vector per "
                             f"thruster), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ParameterError(f"thruster {name} must be finite, got {a.tolist()}")
    return a


def allocation_matrix(positions, axes) -> np.ndarray:
    """The thruster allocation matrix ``B_T`` (docs/model.md §8).

    Parameters
    ----------
    positions : array (n_t, 3)
        Thruster positions ``r_k`` (m), vehicle frame (FLU).
    axes : array (n_t, 3)
        Unit thrust axes ``d_k`` (FLU): the direction a positive thrust pushes the vehicle.

    Returns
    -------
    array (6, n_t)
        Column ``k`` = ``[d_k ; r_k x d_k]``: the wrench [N; N m about the vehicle origin] of 1 N of thrust ``k``.
    """
    r = _vectors("positions", positions)
    d = _vectors("axes", axes, r.shape[0])
    norms = np.linalg.norm(d, axis=1)
    for k in np.flatnonzero(np.abs(norms - 1.0) > AXIS_NORM_TOL):
        if norms[k] == 0:
            raise ParameterError(f"thruster axis {k} is zero; give the unit direction of its positive thrust")
        raise ParameterError(f"thruster axis {k} has norm {norms[k]:.12g}, not 1 (tolerance {AXIS_NORM_TOL:g}); "
                             f"give unit axes, here {(d[k] / norms[k]).round(12).tolist()} (divided by its norm)")
    return np.vstack([d.T, np.cross(r, d).T])


# -- thrust curves ------------------------------------------------------------------------------------

class ThrustPeak(NamedTuple):
    """The extreme thrusts of a curve (N) and the commands that give them."""

    f_min: float
    c_at_f_min: float
    f_max: float
    c_at_f_max: float


@njit(cache=True)
def poly_command(p, f, f_min, f_max, c_lo, c_hi, out):
    """``F^-1(f)`` of the polynomial ``p`` (numpy.polyval order) on ``[c_lo, c_hi]`` where it increases, for
    thrusts already clipped to ``[f_min, f_max]``; the limits themselves map to the ends.

    Newton's method kept inside a shrinking bracket (a bisection step whenever Newton would leave it),
    until the step is below 1e-15 or the bracket closes: about 5 iterations instead of 64 halvings.
    """
    for i in range(f.shape[0]):
        fi = f[i]
        if fi >= f_max:
            out[i] = c_hi
            continue
        if fi <= f_min:
            out[i] = c_lo
            continue
        lo, hi = c_lo, c_hi
        c = 0.5 * (lo + hi)
        for _ in range(200):
            y = 0.0
            dy = 0.0
            for a in p:                      # Horner for F and F'
                dy = dy * c + y
                y = y * c + a
            r = y - fi
            if r == 0.0:
                break
            if r < 0.0:
                lo = c
            else:
                hi = c
            cn = c - r / dy if dy > 0.0 else 0.5 * (lo + hi)
            if not lo < cn < hi:
                cn = 0.5 * (lo + hi)
            done = abs(cn - c) <= 1e-15 or hi - lo <= 1e-15
            c = cn
            if done:
                break
        out[i] = c


def poly_table(curves) -> np.ndarray:
    """Coefficients (n_t, m) of polynomial curves, left-padded with zeros (Horner's sums are unchanged);
    (0, 0) unless every curve is a :class:`ThrustCurve`."""
    if not curves or not all(isinstance(c, ThrustCurve) for c in curves):
        return np.zeros((0, 0))
    m = max(len(c.coefficients) for c in curves)
    return np.array([[0.0] * (m - len(c.coefficients)) + list(c.coefficients) for c in curves], dtype=float)


@njit(cache=True)
def poly_thrusts(table, c, out):
    """``F_k(c_k)`` (N) for each thruster's polynomial row of ``table`` (:func:`poly_table`), the command
    clipped to [-1, 1] (the arithmetic of ``numpy.polyval``)."""
    for k in range(table.shape[0]):
        if not math.isfinite(c[k]):
            out[k] = math.nan
            continue
        x = min(max(c[k], -1.0), 1.0)
        y = 0.0
        for a in table[k]:
            y = y * x + a
        out[k] = y


def _critical_points(p: np.ndarray) -> np.ndarray:
    """Real roots of F' in (-1, 1), polished by three Newton steps."""
    dp, ddp = np.polyder(p), np.polyder(p, 2)
    roots = np.roots(dp) if dp.size > 1 else np.zeros(0, complex)
    c = roots[np.abs(roots.imag) <= 1e-7 * max(1.0, np.abs(roots).max(initial=0.0))].real
    c = c[(c > -1.0) & (c < 1.0)]
    for _ in range(3):
        slope = np.polyval(ddp, c)
        c = np.clip(c - np.polyval(dp, c) / np.where(slope != 0.0, slope, np.inf), -1.0, 1.0)
    return np.unique(c)


@dataclass(frozen=True, eq=False)
class ThrustCurve:
    """A polynomial thrust curve ``F(c)`` (N), commands ``c`` in [-1, 1].

    Attributes
    ----------
    coefficients : tuple of float
        Coefficients (N), highest power first (``numpy.polyval`` order). The BlueROV2 T200 fit
        ``F = -140.3 c^9 + 389.9 c^7 - 404.1 c^5 + 176.0 c^3 + 8.9 c`` is
        ``(-140.3, 0, 389.9, 0, -404.1, 0, 176.0, 0, 8.9, 0)``.
    c_lo, c_hi : float
        The monotone part ``[c_lo, c_hi]`` (computed): the largest interval around ``c = 0`` on
        which ``F`` does not decrease. Its ends are the peaks (T200: +-30.62 N at ``|c| = 0.972``;
        beyond, the fit falls to ``F(1) = 30.40 N``).

    Notes
    -----
    :meth:`command` inverts ``F`` on the monotone part only; :attr:`limits` =
    ``(F(c_lo), F(c_hi))``, which must contain 0. A curve that decreases at ``c = 0``, or rises
    above a peak further out, is rejected.
    """

    coefficients: tuple
    c_lo: float = field(init=False)
    c_hi: float = field(init=False)

    def __post_init__(self):
        try:
            p = np.atleast_1d(np.asarray(self.coefficients, dtype=float))
        except (TypeError, ValueError):
            p = np.array([np.nan])
        if p.ndim != 1 or not np.all(np.isfinite(p)):
            raise ParameterError("ThrustCurve.coefficients must be finite numbers (N), highest power first, got "
                                 f"{self.coefficients!r}")
        nonzero = np.flatnonzero(p)
        if nonzero.size == 0 or nonzero[0] == p.size - 1:
            raise ParameterError(f"ThrustCurve {tuple(p.tolist())} is constant; give at least a linear term "
                                 "(e.g. (f_max, 0.0) for F = f_max c)")
        p = p[nonzero[0]:]
        name = f"ThrustCurve {tuple(p.tolist())}"
        object.__setattr__(self, "coefficients", tuple(float(x) for x in p))
        knots = np.unique(np.concatenate([[-1.0, 1.0], _critical_points(p)]))
        rising = np.polyval(np.polyder(p), 0.5 * (knots[:-1] + knots[1:])) > 0.0
        at0 = [i for i in range(rising.size) if knots[i] <= 0.0 <= knots[i + 1] and rising[i]]
        if not at0:
            raise ParameterError(f"{name} does not increase through c = 0; a positive command must give a positive "
                                 "thrust (for a reversed thruster flip its axis and negate the coefficients)")
        lo, hi = min(at0), max(at0)
        while lo > 0 and rising[lo - 1]:
            lo -= 1
        while hi < rising.size - 1 and rising[hi + 1]:
            hi += 1
        object.__setattr__(self, "_p", np.ascontiguousarray(p, dtype=float))
        object.__setattr__(self, "c_lo", float(knots[lo]))
        object.__setattr__(self, "c_hi", float(knots[hi + 1]))
        f_lo, f_hi = self.limits
        if not f_lo <= 0.0 <= f_hi:
            raise ParameterError(f"{name}: its monotone part c in [{self.c_lo:.6g}, {self.c_hi:.6g}] gives "
                                 f"[{f_lo:.6g}, {f_hi:.6g}] N, without 0; a thruster must be able to give zero "
                                 "thrust (check the constant coefficient)")
        values = np.polyval(p, np.concatenate([np.linspace(-1.0, 1.0, 2001), knots]))
        tol = 1e-9 * max(1.0, -f_lo, f_hi)
        if values.max() > f_hi + tol or values.min() < f_lo - tol:
            raise ParameterError(f"{name} rises again beyond its peaks (monotone part [{f_lo:.6g}, {f_hi:.6g}] N, "
                                 f"range [{values.min():.6g}, {values.max():.6g}] N on [-1, 1]); fit a curve that "
                                 "is monotone between its extremes")

    def thrust(self, c) -> np.ndarray:
        """Steady thrust ``F(c)`` (N) for commands ``c`` of any shape; beyond [-1, 1] the nearer end's."""
        return np.polyval(self.coefficients, np.clip(np.asarray(c, dtype=float), -1.0, 1.0))

    @property
    def limits(self) -> tuple[float, float]:
        """``(f_min, f_max)`` (N): the thrusts at the ends of the monotone part."""
        lim = self.__dict__.get("_limits")
        if lim is None:
            lim = (float(np.polyval(self.coefficients, self.c_lo)), float(np.polyval(self.coefficients, self.c_hi)))
            object.__setattr__(self, "_limits", lim)
        return lim

    @property
    def peak(self) -> ThrustPeak:
        """The extreme thrusts and their commands."""
        f_min, f_max = self.limits
        return ThrustPeak(f_min, self.c_lo, f_max, self.c_hi)

    def command(self, f) -> np.ndarray:
        """The command on the monotone part giving thrust ``f`` (N, any shape); beyond the peaks, theirs.

        Closed form for a linear curve; otherwise a bracketed Newton iteration to below 1e-15 in ``c`` (the
        inverse's own accuracy is ``eps |F| / F'(c)``).
        """
        f_min, f_max = self.limits
        f = np.clip(np.asarray(f, dtype=float), f_min, f_max)
        if len(self.coefficients) == 2:               # linear: F = a c + b, inverted in closed form
            a, b = self.coefficients
            return np.clip((f - b) / a, self.c_lo, self.c_hi)
        flat = np.ascontiguousarray(f, dtype=float).ravel()
        out = np.empty_like(flat)
        poly_command(self._p, flat, f_min, f_max, self.c_lo, self.c_hi, out)    # the peaks get their own commands
        return out.reshape(np.shape(f))

    def to_dict(self) -> dict:
        return {"coefficients": list(self.coefficients)}


@dataclass(frozen=True, eq=False)
class PowerThrustCurve:
    """A curve from gains: ``F(c) = f_max c^p`` for ``c >= 0``, ``F(c) = f_min |c|^p`` for ``c < 0``.

    ``exponent = 2`` is ``F = k c|c|`` (thrust as the square of the propeller speed, ``k = f_max``);
    ``exponent = 1`` a linear thruster.

    Attributes
    ----------
    f_max : float
        Thrust at ``c = 1`` (N), > 0.
    f_min : float or None
        Thrust at ``c = -1`` (N), < 0; None: ``-f_max``.
    exponent : float
        ``p`` > 0.
    """

    f_max: float
    f_min: float | None = None
    exponent: float = 2.0

    def __post_init__(self):
        f_max, p = float(self.f_max), float(self.exponent)
        f_min = -f_max if self.f_min is None else float(self.f_min)
        for ok, what in ((math.isfinite(f_max) and f_max > 0, f"f_max must be finite and > 0 (N at c = 1), "
                                                              f"got {f_max}"),
                         (math.isfinite(f_min) and f_min < 0, f"f_min must be finite and < 0 (N at c = -1; None: "
                                                              f"-f_max), got {f_min}"),
                         (math.isfinite(p) and p > 0, f"exponent must be > 0 (2: F = k c|c|, 1: linear), got {p}")):
            if not ok:
                raise ParameterError(f"PowerThrustCurve.{what}")
        for name, value in (("f_max", f_max), ("f_min", f_min), ("exponent", p)):
            object.__setattr__(self, name, value)

    def thrust(self, c) -> np.ndarray:
        """Steady thrust ``F(c)`` (N) for commands ``c`` of any shape; beyond [-1, 1] the nearer end's."""
        c = np.clip(np.asarray(c, dtype=float), -1.0, 1.0)
        return np.where(c >= 0.0, self.f_max, -self.f_min) * np.sign(c) * np.abs(c) ** self.exponent

    @property
    def limits(self) -> tuple[float, float]:
        """``(f_min, f_max)`` (N)."""
        return self.f_min, self.f_max

    @property
    def peak(self) -> ThrustPeak:
        """The extreme thrusts, at ``c = -1`` and ``c = 1``."""
        return ThrustPeak(self.f_min, -1.0, self.f_max, 1.0)

    def command(self, f) -> np.ndarray:
        """The command giving thrust ``f`` (N, any shape), exact; beyond the limits +-1."""
        f = np.clip(np.asarray(f, dtype=float), self.f_min, self.f_max)
        return np.sign(f) * np.where(f >= 0.0, f / self.f_max, f / self.f_min) ** (1.0 / self.exponent)

    def to_dict(self) -> dict:
        return {"f_max": self.f_max, "f_min": self.f_min, "exponent": self.exponent}


def _is_curve(obj) -> bool:
    return all(hasattr(obj, a) for a in ("thrust", "command", "limits"))


def _is_number_sequence(obj) -> bool:
    try:
        return len(obj) > 0 and all(isinstance(x, numbers.Real) for x in obj)
    except TypeError:
        return False


def as_curve(curve):
    """A curve object (``thrust``, ``command``, ``limits``) from a curve or polynomial coefficients.

    Parameters
    ----------
    curve : ThrustCurve, PowerThrustCurve, any object with ``thrust``, ``command`` and ``limits``,
        or a sequence of coefficients (N, highest power first).
    """
    if _is_curve(curve):
        return curve
    if _is_number_sequence(curve):
        return _polynomial_curve(tuple(float(a) for a in curve))
    return ThrustCurve(curve)


@functools.lru_cache(maxsize=256)
def _polynomial_curve(coefficients: tuple) -> "ThrustCurve":
    """One immutable :class:`ThrustCurve` per coefficient tuple (its monotone range is found once)."""
    return ThrustCurve(coefficients)


def thrust(curve, c) -> np.ndarray:
    """Steady thrust ``F(c)`` (N); ``curve`` as :func:`as_curve` takes, ``c`` commands in [-1, 1]."""
    return as_curve(curve).thrust(c)


def command_for_thrust(curve, f) -> np.ndarray:
    """The command giving thrust ``f`` (N) on the monotone part of ``curve`` (as :func:`as_curve` takes)."""
    return as_curve(curve).command(f)


def thrust_limits(curve) -> tuple[float, float]:
    """``(f_min, f_max)`` (N) that ``curve`` (as :func:`as_curve` takes) gives on its monotone part."""
    return as_curve(curve).limits


# -- allocation ---------------------------------------------------------------------------------------

def _limits(f_min, f_max, n_t: int) -> tuple[np.ndarray, np.ndarray]:
    lo = np.broadcast_to(np.asarray(-np.inf if f_min is None else f_min, dtype=float), (n_t,)).copy()
    hi = np.broadcast_to(np.asarray(np.inf if f_max is None else f_max, dtype=float), (n_t,)).copy()
    if np.any(np.isnan(lo)) or np.any(np.isnan(hi)) or np.any(lo > 0) or np.any(hi < 0) or np.any(lo >= hi):
        raise ParameterError(f"thrust limits must satisfy f_min <= 0 <= f_max and f_min < f_max per thruster "
                             f"(None or inf: unlimited), got f_min = {lo.tolist()}, f_max = {hi.tolist()} N; the "
                             "allocation scales thrusts toward zero, so zero thrust must be within the limits")
    return lo, hi


def scale_to_limits(f, f_min, f_max):
    """Scale thrust vectors down, each as a whole, until every thrust is within its limits.

    Parameters
    ----------
    f : array (n_t,) or (N, n_t)
        Thrusts (N).
    f_min, f_max : float or array (n_t,) or None
        Limits (N), ``f_min <= 0 <= f_max``; None: unlimited on that side.

    Returns
    -------
    f_scaled : array like ``f``
        ``s f``, clipped to the limits to absorb the last bit of rounding.
    s : float or array (N,)
        The largest ``s`` in [0, 1] with ``f_min <= s f <= f_max`` (1 when ``f`` is within them).
    """
    f = np.asarray(f, dtype=float)
    lo, hi = _limits(f_min, f_max, f.shape[-1])
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(f > hi, hi / f, np.where(f < lo, lo / f, 1.0))
    s = np.clip(ratio.min(axis=-1), 0.0, 1.0)
    return np.clip(f * np.expand_dims(s, -1), lo, hi), (float(s) if np.ndim(s) == 0 else s)


def _matrix(B) -> np.ndarray:
    B = np.asarray(B, dtype=float)
    if B.ndim != 2 or B.shape[0] != 6 or B.shape[1] < 1 or not np.all(np.isfinite(B)):
        raise ParameterError(f"the allocation matrix must be finite with shape (6, n_t), got {B.shape}")
    return B


@dataclass(frozen=True, eq=False)
class Allocator:
    """Thrust allocation for one ``B_T``: least-norm thrusts scaled into the limits (docs/model.md §10).

    Attributes
    ----------
    B : array (6, n_t)
        Allocation matrix (:func:`allocation_matrix`).
    f_min, f_max : float or array (n_t,) or None
        Thrust limits (N), ``f_min <= 0 <= f_max``; None: unlimited on that side.
    weights : array (n_t,) or None
        Positive ``W_k``: minimize ``sum_k W_k f_k^2`` among the thrusts giving the wrench; None:
        all 1 (the Moore-Penrose pseudo-inverse).
    allow_rank_deficient : bool
        Accept rank ``B`` < 6; the allocation then gives the least-squares wrench (the part of
        ``w_d`` in the range of ``B``), scaled. Default False: a ParameterError names the wrench
        direction no thrust combination produces.
    pinv : array (n_t, 6)
        The (weighted) pseudo-inverse ``W^-1/2 (B W^-1/2)^+`` (computed).
    """

    B: np.ndarray
    f_min: object = None
    f_max: object = None
    weights: object = None
    allow_rank_deficient: bool = False
    pinv: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        B = _matrix(self.B)
        n_t = B.shape[1]
        lo, hi = _limits(self.f_min, self.f_max, n_t)
        wts = np.broadcast_to(np.asarray(1.0 if self.weights is None else self.weights, dtype=float), (n_t,))
        if not np.all(np.isfinite(wts)) or np.any(wts <= 0):
            raise ParameterError(f"allocation weights must be finite and > 0, one per thruster, got {wts.tolist()}")
        root = 1.0 / np.sqrt(wts)
        U, S, _ = np.linalg.svd(B * root)
        rank = int(np.sum(S > RANK_RTOL * S[0])) if S[0] > 0 else 0
        if rank < 6 and not self.allow_rank_deficient:
            out = np.linalg.norm(U[:, rank:], axis=1)          # how much of each wrench axis is out of reach
            names = ", ".join(f"{WRENCH_AXES[i]} {100 * out[i]:.0f} %" for i in np.argsort(-out) if out[i] > 1e-6)
            raise ParameterError(f"the allocation matrix has rank {rank} < 6: no thrust combination produces these "
                                 f"wrench axes, in whole or in part: {names}; add or tilt thrusters so that B_T has "
                                 "rank 6, pass "
                                 "allow_rank_deficient=True to allocate the least-squares wrench, or drive the "
                                 "vehicle with BodyWrench")
        pinv = root[:, None] * np.linalg.pinv(B * root, rcond=RANK_RTOL)           # W^-1/2 (B W^-1/2)^+
        for name, value in (("B", B), ("f_min", lo), ("f_max", hi), ("weights", wts), ("pinv", pinv)):
            object.__setattr__(self, name, frozen_array(value))

    def allocate(self, w_d):
        """Thrusts ``(f, scale)`` for desired wrench(es) ``w_d`` (6,) or (N, 6); see :func:`allocate`."""
        w = np.asarray(w_d, dtype=float)
        if w.shape[-1:] != (6,) or w.ndim > 2 or not np.all(np.isfinite(w)):
            raise StateError(f"a desired wrench must be finite with shape (6,) or (N, 6) ([force N; moment N m]), "
                             f"got shape {w.shape}")
        return scale_to_limits(w @ self.pinv.T, self.f_min, self.f_max)


def allocate(B, w_d, f_min=None, f_max=None, *, weights=None, allow_rank_deficient: bool = False):
    """Allocate a desired body wrench to thrusts, keeping its direction (docs/model.md §10).

    ``f = B^+ w_d`` (Moore-Penrose: the least-norm thrusts with ``B f = w_d``). If a thrust is
    beyond its limits, the whole vector is scaled by the largest ``s`` in (0, 1] that puts every
    thrust within them, so that ``B f = s w_d``. "Direction kept" means exactly this: the
    achieved wrench points along ``w_d`` (force and moment shrink together) and is as large as
    the limits allow along it; clipping each thrust instead would turn the wrench. Limits may be
    asymmetric; ``w_d = 0`` gives ``f = 0``, ``s = 1``. For many calls with one ``B`` build an
    :class:`Allocator` once.

    Parameters
    ----------
    B : array (6, n_t)
        Allocation matrix of rank 6 (:func:`allocation_matrix`).
    w_d : array (6,) or (N, 6)
        Desired body wrench(es) [force N; moment N m about the vehicle origin].
    f_min, f_max : float or array (n_t,) or None
        Thrust limits (N), ``f_min <= 0 <= f_max``; None: unlimited on that side.
    weights : array (n_t,) or None
        Positive weights: minimize ``sum_k weights_k f_k^2`` instead of ``|f|^2``.
    allow_rank_deficient : bool
        See :class:`Allocator`.

    Returns
    -------
    f : array (n_t,) or (N, n_t)
        Thrusts (N), within the limits.
    scale : float or array (N,)
        ``s``, the fraction of ``w_d`` achieved (1 when within the limits).
    """
    return Allocator(B, f_min, f_max, weights, allow_rank_deficient).allocate(w_d)


class ThrusterCommands(NamedTuple):
    """Commands for a desired wrench and what they achieve (shapes (n_t,) / (6,), or time-major (N, .))."""

    c: np.ndarray        #: commands in [-1, 1]
    wrench: np.ndarray   #: the steady wrench the commands give, ``B F(c)`` (N, N m)
    f: np.ndarray        #: allocated thrusts (N)
    scale: object        #: fraction ``s`` of the desired wrench achieved


def as_curves(curves, n_t: int) -> tuple:
    """One curve object per thruster from one curve (or coefficient sequence) or n_t of them."""
    if _is_curve(curves) or _is_number_sequence(curves):
        return (as_curve(curves),) * n_t
    items = list(curves)
    if len(items) != n_t:
        raise ParameterError(f"give one thrust curve for all thrusters or one per thruster ({n_t}), got {len(items)}")
    built, out = {}, []
    for item in items:                       # one object per distinct curve
        key = tuple(item) if _is_number_sequence(item) else id(item)
        if key not in built:
            built[key] = as_curve(item)
        out.append(built[key])
    return tuple(out)


def curve_limits(curves) -> tuple[np.ndarray, np.ndarray]:
    """``(f_min, f_max)`` (N), arrays (n_t,), of a sequence of thrust curves."""
    lims = np.array([c.limits for c in curves], dtype=float)
    return lims[:, 0], lims[:, 1]


def commands_from(allocator: Allocator, curves: tuple, w_d) -> ThrusterCommands:
    """Allocate ``w_d`` with ``allocator``, then invert each thruster's curve: :class:`ThrusterCommands`."""
    f, s = allocator.allocate(w_d)
    c = np.stack([curve.command(f[..., k]) for k, curve in enumerate(curves)], axis=-1)
    steady = np.stack([curve.thrust(c[..., k]) for k, curve in enumerate(curves)], axis=-1)
    return ThrusterCommands(c, steady @ allocator.B.T, f, s)


def wrench_to_commands(w_d, B, curves, *, f_min=None, f_max=None, weights=None,
                       allow_rank_deficient: bool = False) -> ThrusterCommands:
    """Thruster commands for a desired body wrench: :func:`allocate`, then each curve's inverse.

    The limits are the curves' ``limits``, tightened by ``f_min``, ``f_max`` when given, so every
    allocated thrust has a command and the achieved wrench ``B F(c)`` keeps the direction of ``w_d``.

    Parameters
    ----------
    w_d : array (6,) or (N, 6)
        Desired body wrench(es) [force N; moment N m about the vehicle origin].
    B : array (6, n_t)
        Allocation matrix (:func:`allocation_matrix`).
    curves : curve or sequence of n_t curves
        Thrust curves (objects or polynomial coefficients, see :func:`as_curve`).
    f_min, f_max : float or array (n_t,) or None
        Extra thrust limits (N).
    weights : array (n_t,) or None
        Allocation weights (:func:`allocate`).
    allow_rank_deficient : bool
        See :class:`Allocator`.

    Returns
    -------
    ThrusterCommands
        ``(c, wrench, f, scale)``.
    """
    B = _matrix(B)
    curves = as_curves(curves, B.shape[1])
    lo, hi = curve_limits(curves)
    lo = lo if f_min is None else np.maximum(lo, f_min)
    hi = hi if f_max is None else np.minimum(hi, f_max)
    return commands_from(Allocator(B, lo, hi, weights, allow_rank_deficient), curves, w_d)
