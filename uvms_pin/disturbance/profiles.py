"""The disturbance profiles ``Delta(t)`` (docs/model.md §3): pulses, steps, half-sines, waves, seeded noise, sums,
and the force on a floating vehicle's body."""

from __future__ import annotations

import math
from dataclasses import MISSING, dataclass, field, fields, replace
from functools import cached_property
from typing import Mapping

import numpy as np

from ..errors import ParameterError, StateError
from .base import (Profile, TIME_TOL, Windowed, as_times, finite, per_joint_values, set_field, window)

__all__ = ["Pulse", "Step", "HalfSine", "Sinusoid", "BandLimitedNoise", "Zero", "Sum", "VehicleWrench",
           "paper_disturbance", "disturbance_from_dict"]


# -- profiles ------------------------------------------------------------------------

@dataclass(frozen=True)
class Pulse(Windowed, Profile):
    """A rectangular pulse: ``magnitude`` on ``[start, start + duration)``, zero elsewhere.

    Attributes
    ----------
    magnitude : float or tuple of float
        Generalized force (N m), scalar or one per selected joint.
    start : float
        Switch-on time (s).
    duration : float
        Length of the pulse (s), ``>= 0``.
    joints : tuple of int
        0-based joint indices the pulse acts on.
    n : int
        Number of joints of the arm (length of ``Delta``).
    """

    magnitude: float | tuple
    start: float
    duration: float
    joints: tuple = (0,)
    n: int | None = None

    kind = "pulse"

    def __post_init__(self):
        c = self._check_joints("magnitude")
        set_field(self, "start", finite(c, "start", self.start))
        set_field(self, "duration", finite(c, "duration", self.duration, lo=0.0,
                                       fix="give the pulse length in seconds"))

    def _selected(self, ts):
        on = window(ts, self.start, self.stop)
        return on[:, None] * self._weights()[None, :]

    @cached_property
    def _levels(self):
        """``(Delta when on, Delta when off)`` (n,): the two values a pulse takes."""
        on = np.zeros(self._need_n())
        on[list(self.joints)] = self._weights()
        return on, np.zeros(self.n)

    @cached_property
    def _window(self):
        """``(first, end)``: the pulse is on for ``first <= t < end`` (the window less the time tolerance)."""
        return self.start - TIME_TOL, self.stop - TIME_TOL

    def __call__(self, t) -> np.ndarray:
        """``Delta(t)`` (n,): the same values as :meth:`sample_many`, without building arrays of times."""
        t = float(t)
        if not math.isfinite(t):
            raise StateError(f"t must be finite, got {t}")
        on, off = self._levels
        first, end = self._window
        return (on if first <= t < end else off).copy()

    def value_at(self, t: float) -> np.ndarray:
        on, off = self._levels
        first, end = self._window
        return on if first <= t < end else off

    def describe(self, names=(), unit: str = "N·m") -> str:
        return f"{self._amount(unit)} on {self._where(names)}{self._when()}"



@dataclass(frozen=True)
class Step(Profile):
    """A step: zero before ``start``, ``magnitude`` from ``start`` on.

    Attributes
    ----------
    magnitude : float or tuple of float
        Generalized force (N m), scalar or one per selected joint.
    start : float
        Switch-on time (s).
    joints : tuple of int
        0-based joint indices.
    n : int
        Number of joints.
    """

    magnitude: float | tuple
    start: float = 0.0
    joints: tuple = (0,)
    n: int | None = None

    kind = "step"

    def __post_init__(self):
        c = self._check_joints("magnitude")
        set_field(self, "start", finite(c, "start", self.start))

    def _selected(self, ts):
        on = ts >= self.start - TIME_TOL
        return on[:, None] * self._weights()[None, :]



@dataclass(frozen=True)
class HalfSine(Windowed, Profile):
    """A half-sine bump: ``magnitude sin(pi (t - start) / duration)`` on ``[start, start + duration)``.

    Continuous, with kinks at both ends (the impulse of a wave slap or a push).
    Its impulse is ``2 magnitude duration / pi``.

    Attributes
    ----------
    magnitude : float or tuple of float
        Peak generalized force (N m), scalar or one per selected joint.
    start : float
        Start (s).
    duration : float
        Length (s), ``> 0``.
    joints : tuple of int
        0-based joint indices.
    n : int
        Number of joints.
    """

    magnitude: float | tuple
    start: float
    duration: float
    joints: tuple = (0,)
    n: int | None = None

    kind = "half_sine"

    def __post_init__(self):
        c = self._check_joints("magnitude")
        set_field(self, "start", finite(c, "start", self.start))
        set_field(self, "duration", finite(c, "duration", self.duration, lo=0.0, strict=True,
                                       fix="give the bump length in seconds"))

    def _selected(self, ts):
        on = window(ts, self.start, self.stop)
        shape = np.where(on, np.sin(np.pi * (ts - self.start) / self.duration), 0.0)
        return shape[:, None] * self._weights()[None, :]



@dataclass(frozen=True)
class Sinusoid(Profile):
    """Waves: ``amplitude sin(2 pi frequency t + phase) + offset``, for all t.

    Attributes
    ----------
    amplitude : float or tuple of float
        Amplitude (N m), scalar or one per selected joint.
    frequency : float
        Frequency (Hz), ``>= 0``.
    phase : float
        Phase at t = 0 (rad).
    offset : float or tuple of float
        Constant added (N m), scalar or one per selected joint.
    joints : tuple of int
        0-based joint indices.
    n : int
        Number of joints.
    """

    amplitude: float | tuple
    frequency: float
    phase: float = 0.0
    offset: float | tuple = 0.0
    joints: tuple = (0,)
    n: int | None = None

    kind = "sinusoid"

    def __post_init__(self):
        c = self._check_joints("amplitude", "offset")
        set_field(self, "frequency", finite(c, "frequency", self.frequency, lo=0.0,
                                        fix="give the wave frequency in Hz"))
        set_field(self, "phase", finite(c, "phase", self.phase))

    def _selected(self, ts):
        k = len(self.joints)
        amp = np.broadcast_to(np.asarray(self.amplitude, float), (k,))
        off = np.broadcast_to(np.asarray(self.offset, float), (k,))
        s = np.sin(2.0 * np.pi * self.frequency * ts + self.phase)
        return s[:, None] * amp[None, :] + off[None, :]


@dataclass(frozen=True)
class BandLimitedNoise(Windowed, Profile):
    """Seeded band-limited noise on ``[start, start + duration)``, zero elsewhere.

    A random-phase multisine: on each selected joint,

        Delta_j(t) = sum_k a_j sin(2 pi f_k (t - start) + phi_jk),   f_k = k / duration,

    for ``k = 1 .. K``, ``K = floor(cutoff * duration)``, equal amplitudes
    ``a_j = std_j sqrt(2 / K)`` and phases ``phi_jk`` drawn uniformly from
    ``np.random.default_rng(seed)``. The spectrum is flat on ``(0, cutoff]`` and
    empty above it; the mean is zero and the root-mean-square over the window is
    exactly ``std``. The same seed gives the same signal, on every platform.

    Attributes
    ----------
    std : float or tuple of float
        Root-mean-square value over the window (N m), scalar or one per selected joint.
    cutoff : float
        Highest frequency (Hz), ``> 0``; ``cutoff * duration >= 1``.
    duration : float
        Window length (s), ``> 0``; also the period of the multisine.
    seed : int
        Seed of ``np.random.default_rng``, ``>= 0``.
    start : float
        Start of the window (s).
    joints : tuple of int
        0-based joint indices; each gets an independent signal.
    n : int
        Number of joints.
    """

    std: float | tuple
    cutoff: float
    duration: float
    seed: int = 0
    start: float = 0.0
    joints: tuple = (0,)
    n: int | None = None

    kind = "band_limited_noise"

    def __post_init__(self):
        c = self._check_joints()
        set_field(self, "std", per_joint_values(c, "std", self.std, len(self.joints), lo=0.0))
        set_field(self, "cutoff", finite(c, "cutoff", self.cutoff, lo=0.0, strict=True,
                                     fix="give the band edge in Hz"))
        set_field(self, "duration", finite(c, "duration", self.duration, lo=0.0, strict=True,
                                       fix="give the noise window in seconds"))
        set_field(self, "start", finite(c, "start", self.start))
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)) or self.seed < 0:
            raise ParameterError(f"{c}.seed must be a non-negative integer, got {self.seed!r}")
        set_field(self, "seed", int(self.seed))
        if self.cutoff * self.duration < 1.0:
            raise ParameterError(
                f"{c}: cutoff * duration = {self.cutoff * self.duration:g} < 1 leaves no frequency "
                f"k / duration in (0, cutoff]; raise cutoff above {1.0 / self.duration:g} Hz or "
                "lengthen the duration")

    @cached_property
    def frequencies(self) -> np.ndarray:
        """Component frequencies ``f_k = k / duration`` (K,) in Hz (read-only)."""
        K = int(math.floor(self.cutoff * self.duration + 1e-9))
        f = np.arange(1, K + 1) / self.duration
        f.setflags(write=False)
        return f

    @cached_property
    def phases(self) -> np.ndarray:
        """Component phases ``phi_jk`` (len(joints), K) in rad, drawn from the seed (read-only)."""
        rng = np.random.default_rng(self.seed)
        phi = rng.uniform(0.0, 2.0 * np.pi, size=(len(self.joints), self.frequencies.shape[0]))
        phi.setflags(write=False)
        return phi

    def _selected(self, ts):
        f = self.frequencies
        K = f.shape[0]
        phi = self.phases                                             # (k, K)
        amp = np.broadcast_to(np.asarray(self.std, float), (len(self.joints),)) * math.sqrt(2.0 / K)
        on = window(ts, self.start, self.stop)
        arg = 2.0 * np.pi * (ts - self.start)[:, None] * f[None, :]  # (N, K)
        # elementwise, summed along the last axis: each row is computed the same way
        # whatever N is, so profile(t) and sample_many(ts) agree bit for bit
        vals = np.sum(np.sin(arg[:, None, :] + phi[None, :, :]), axis=2)  # (N, k)
        return np.where(on[:, None], vals * amp[None, :], 0.0)



@dataclass(frozen=True)
class Zero(Profile):
    """No disturbance: ``Delta(t) = 0`` (n,)."""

    n: int | None = None

    kind = "zero"

    def __post_init__(self):
        if self.n is not None and (isinstance(self.n, bool) or not isinstance(self.n, (int, np.integer))
                                   or self.n < 1):
            raise ParameterError(f"Zero.n must be a positive integer (the number of joints) or None, got {self.n!r}")
        set_field(self, "n", None if self.n is None else int(self.n))

    @property
    def joints(self) -> tuple:
        return ()

    def describe(self, names=(), unit: str = "N·m") -> str:
        return "no disturbance"

    def sized(self, nv: int, joint_names=()):
        if self.n is not None and self.n != nv:
            raise ParameterError(f"Zero acts on n={self.n} joints but the robot has {nv}; leave n out")
        return self if self.n == nv else Zero(n=int(nv))

    def sample_many(self, ts) -> np.ndarray:
        return np.zeros((as_times(ts).shape[0], self._need_n()))


@dataclass(frozen=True)
class Sum(Profile):
    """The sum of profiles acting on the same arm: ``Delta = sum_i terms[i]``.

    Attributes
    ----------
    terms : tuple of profiles
        At least one; all with the same ``n``. ``a + b`` builds a flat Sum.
    """

    terms: tuple = field(default=())

    kind = "sum"

    def __post_init__(self):
        try:
            terms = tuple(self.terms)
        except TypeError:
            raise ParameterError(f"Sum.terms must be a sequence of profiles, got {self.terms!r}") from None
        if not terms:
            raise ParameterError("Sum.terms is empty; give at least one profile (Zero(n) for none)")
        for i, p in enumerate(terms):
            if not isinstance(p, Profile):
                raise ParameterError(f"Sum.terms[{i}] is {type(p).__name__}, not a disturbance profile")
        ns = {p.n for p in terms if p.n is not None}
        if len(ns) > 1:
            raise ParameterError(f"Sum.terms act on arms of different sizes n={sorted(ns)}; "
                                 "give every term the same n")
        set_field(self, "terms", terms)

    @property
    def n(self) -> int | None:
        return next((p.n for p in self.terms if p.n is not None), None)

    @property
    def joints(self) -> tuple:
        return tuple(sorted({j for p in self.terms for j in p.joints}))

    def sized(self, nv: int, joint_names=()):
        return Sum(tuple(p.sized(nv, joint_names) for p in self.terms))

    def describe(self, names=(), unit: str = "N·m") -> str:
        return " + ".join(p.describe(names, unit) for p in self.terms)

    def __call__(self, t) -> np.ndarray:
        out = self.terms[0](t)
        for p in self.terms[1:]:
            out += p(t)
        return out

    def sample_many(self, ts) -> np.ndarray:
        ts = as_times(ts)
        out = np.zeros((ts.shape[0], self._need_n()))
        for p in self.terms:
            out += p.sample_many(ts)
        return out


    def to_dict(self) -> dict:
        return {"type": self.kind, "terms": [p.to_dict() for p in self.terms]}


@dataclass(frozen=True)
class VehicleWrench(Windowed, Profile):
    """A force and moment on a floating vehicle's body during ``[start, start + duration)`` (docs/model.md §8).

    ``force`` (N) and ``moment`` (N m, about the vehicle origin) are in the vehicle's body axes (FLU) and push
    the vehicle: they act on the right-hand side of the equation of motion, so as a disturbance ``Delta``
    (left-hand side) the profile is ``-[force; moment]`` on the free flyer's six velocity entries and zero
    on the arm. It is held constant over each integration step (``held``), with its edges on the step grid:
    sampling a pulse at every Runge-Kutta stage would add an impulse of order ``dt`` at each edge.

    Attributes
    ----------
    force : 3 floats
        N, body axes.
    moment : 3 floats
        N m, body axes, about the vehicle origin.
    start, duration : float
        s.
    n : int or None
        Velocity entries of the robot (>= 6; sized by the plant).
    """

    force: tuple = (0.0, 0.0, 0.0)
    moment: tuple = (0.0, 0.0, 0.0)
    start: float = 0.0
    duration: float = 0.0
    n: int | None = None

    kind = "vehicle_wrench"
    held = True

    def __post_init__(self):
        c = "VehicleWrench"
        for name in ("force", "moment"):
            v = np.asarray(getattr(self, name), dtype=float)
            if v.shape != (3,) or not np.all(np.isfinite(v)):
                raise ParameterError(f"{c}.{name} must be 3 finite numbers (body axes x, y, z), got "
                                     f"{getattr(self, name)!r}")
            set_field(self, name, tuple(float(x) for x in v))
        set_field(self, "start", finite(c, "start", self.start))
        set_field(self, "duration", finite(c, "duration", self.duration, lo=0.0, fix="give the length in seconds"))
        if self.n is not None and (isinstance(self.n, bool) or not isinstance(self.n, (int, np.integer))
                                   or self.n < 6):
            raise ParameterError(f"{c}.n must be the robot's velocity count (>= 6: a floating vehicle), "
                                 f"got {self.n!r}")

    @property
    def joints(self) -> tuple:
        return (0, 1, 2, 3, 4, 5)

    def sized(self, nv: int, joint_names=()):
        if nv < 6:
            raise ParameterError(f"VehicleWrench pushes a floating vehicle, but the robot has nv = {nv} (a fixed "
                                 "base); build it with uvms_pin.load_uvms(vehicle, arm), or use Pulse on a joint")
        if self.n is not None and self.n != nv:
            raise ParameterError(f"VehicleWrench was sized for n={self.n} but the robot has nv = {nv}")
        return self if self.n == nv else replace(self, n=int(nv))

    def _selected(self, ts):
        on = window(ts, self.start, self.stop)
        return on[:, None] * -np.concatenate([self.force, self.moment])[None, :]

    def describe(self, names=(), unit: str = "N") -> str:
        axes = [(f, a) for f, a in zip(self.force, "xyz") if f]
        moms = [(m, a) for m, a in zip(self.moment, "xyz") if m]
        parts = [f"{f:g} N along the vehicle's body {a}" for f, a in axes]
        parts += [f"{m:g} N·m about the vehicle's body {a}" for m, a in moms]
        return (" and ".join(parts) or "no wrench on the vehicle") + self._when()


# -- defaults and conversion -------------------------------------------------------------

def paper_disturbance(n: int | None = None) -> Pulse:
    """The paper's disturbance (docs/model.md §3): 200 N m on the first joint (index 0) during [1.7, 1.8) s.

    Parameters
    ----------
    n : int, optional
        Number of joints of the arm; default: sized by the plant.
    """
    return Pulse(magnitude=200.0, start=1.7, duration=0.1, joints=(0,), n=n)


_KINDS = {cls.kind: cls for cls in (Pulse, Step, HalfSine, Sinusoid, BandLimitedNoise, Zero, Sum, VehicleWrench)}


def disturbance_from_dict(d: Mapping):
    """Build a profile from its ``to_dict()`` form (e.g. a table of a TOML scenario file).

    Parameters
    ----------
    d : mapping
        ``{"type": <kind>, <field>: <value>, ...}``; kinds are ``pulse``, ``step``,
        ``half_sine``, ``sinusoid``, ``band_limited_noise``, ``zero`` and ``sum``
        (with ``terms``: a list of such mappings). ``d`` is not modified.

    Raises
    ------
    ParameterError
        Unknown type, unknown or missing fields, or invalid values.
    """
    if not isinstance(d, Mapping):
        raise ParameterError(f"a disturbance must be a mapping with a 'type' key, got {type(d).__name__}")
    kind = d.get("type")
    if kind not in _KINDS:
        raise ParameterError(f"unknown disturbance type {kind!r}; choose one of {sorted(_KINDS)}")
    cls = _KINDS[kind]
    kwargs = {k: v for k, v in d.items() if k != "type"}
    if cls is Sum:
        terms = kwargs.pop("terms", None)
        if kwargs:
            raise ParameterError(f"sum: unknown fields {sorted(kwargs)}; a sum has only 'terms'")
        if not isinstance(terms, (list, tuple)):
            raise ParameterError("sum: 'terms' must be a list of disturbance tables")
        return Sum(tuple(disturbance_from_dict(t) for t in terms))
    names = {f.name for f in fields(cls)}
    unknown = sorted(set(kwargs) - names)
    if unknown:
        raise ParameterError(f"{kind}: unknown fields {unknown}; allowed are {sorted(names)}")
    kwargs = {k: (tuple(v) if isinstance(v, list) else v) for k, v in kwargs.items()}
    try:
        return cls(**kwargs)
    except TypeError as exc:  # missing required fields
        required = [f.name for f in fields(cls) if f.default is MISSING and f.default_factory is MISSING]
        raise ParameterError(f"{kind}: {exc}; required fields are {required}") from None
