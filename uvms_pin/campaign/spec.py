"""A campaign: what is sampled, from which base run; its samples and their runs (:class:`~uvms_pin.config.RunSpec`)."""

from __future__ import annotations

import copy
import functools
import hashlib
import json
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..config import RunSpec, Scenario, load_spec, paper_spec, parse_assignment, spec_to_dict, with_overrides
from ..config.messages import as_number, plain
from ..errors import ParameterError, ScenarioError
from .perturb import PLANT_FIELDS, PROFILES, sample_spec
from .sampling import Choice, Fixed, Normal, dimension_rng, distribution, sample_seed, to_spec

__all__ = ["Campaign", "Sample", "identity_of", "RESULT_SETTINGS"]

#: The ``[campaign]`` settings that decide a sample's result (the others, ``name``, ``samples`` and
#: ``threshold_mm``, only say how many samples there are and how they are reported).
RESULT_SETTINGS = ("seed", "controllers", "t_from")

#: The sampled dimensions, in a fixed order: (parameter name, table, key, per joint).
_DIMENSIONS = (
    ("disturbance.magnitude", "disturbance", "magnitude", False),
    ("disturbance.start", "disturbance", "start", False),
    ("disturbance.duration", "disturbance", "duration", False),
    ("disturbance.joint", "disturbance", "joint", False),
    ("current.speed", "current", "speed", False),
    ("current.heading", "current", "heading", False),
    ("uncertainty.link_masses", "uncertainty", "link_masses", True),
    ("uncertainty.Cdn", "uncertainty", "Cdn", False),
    ("uncertainty.Ca", "uncertainty", "Ca", False),
    ("uncertainty.motor_R", "uncertainty", "motor_R", True),
    ("uncertainty.motor_L", "uncertainty", "motor_L", True),
    ("initial.offset", "initial", "offset", True),
)

_TABLE_KEYS = {
    "disturbance": {"magnitude", "start", "duration", "joint", "shape", "mode"},
    "current": {"speed", "heading"},
    "uncertainty": {"link_masses", "Cdn", "Ca", "motor_R", "motor_L"},
    "initial": {"offset"},
}

_DISTURBANCE_SHAPES = tuple(PROFILES)


@dataclass(frozen=True)
class Sample:
    """One sample of a campaign.

    Attributes
    ----------
    index : int
        0-based sample number.
    seed : int
        The sample's seed (53 bits), derived from (campaign seed, index) only;
        :meth:`Campaign.parameters` reproduces the parameters from it.
    parameters : dict
        Sampled values by name (``"disturbance.magnitude"``, ...); per-joint
        quantities are lists (in joint order), joints are named.
    plant_only : tuple of str
        The fields of the sample's run changed as model uncertainty (the
        plant's only: the controllers are the base run's); the run itself is
        :meth:`Campaign.spec_for`.
    """

    index: int
    seed: int
    parameters: dict
    plant_only: tuple = ()


class Campaign:
    """A Monte Carlo campaign over disturbances, current, model uncertainty and initial offsets.

    Parameters
    ----------
    scenario : "paper", path, RunSpec or Scenario, optional
        The base run (default: the paper's). A path is a scenario TOML file.
    samples : int
        Number of samples ``N`` (>= 1).
    seed : int
        Campaign seed (>= 0).
    controllers : sequence of str, optional
        Labels of the base scenario's controllers to run; default all.
    overrides : mapping, optional
        Fixed dotted-key changes to the base scenario (``{"simulation.duration": 5.0}``).
    disturbance : mapping, optional
        ``magnitude`` (N m), ``start`` (s), ``duration`` (s) and ``joint`` (a
        joint name, or a 0-based index; default the first joint) as distributions; ``shape`` ``"pulse"`` (default) or
        ``"half_sine"``; ``mode`` ``"replace"`` (default: the sampled profile
        replaces the base scenario's disturbance) or ``"add"``.
    current : mapping, optional
        ``speed`` (m/s) and ``heading`` (deg from +x towards +y, default 0): a
        uniform horizontal current.
    uncertainty : mapping, optional
        Plant-only factors ``link_masses``, ``Cdn``, ``Ca``, ``motor_R``,
        ``motor_L``; a number ``p`` is ``+- p %``. Each factor multiplies the
        base scenario's value.
    initial : mapping, optional
        ``offset``: initial joint offset (rad), added to the base scenario's
        ``simulation.initial_offset``.
    threshold_mm : float
        A complete run counts as failed when the norm of its RMSE (x, y, z)
        exceeds this (mm).
    t_from : float, optional
        Compute the metrics from this time on (s); default the whole run.
    name : str
        Used in reports.

    Attributes
    ----------
    n_samples, seed, name, threshold_mm, t_from, overrides
        As given.
    base_spec : RunSpec
        The base run, with the fixed overrides.
    base_dict : dict
        Its file form (:func:`~uvms_pin.config.spec_to_dict`).
    controllers : tuple of str
        The labels run in every sample.
    n_joints : int
        Joints of the base run's robot.
    joint_names : tuple of str
    dimensions : tuple of (name, distribution, per_joint)
        What is sampled, in a fixed order; ``per_joint`` dimensions draw one
        value per joint (``distribution`` is then one object for every joint,
        or a tuple of one per joint).

    Raises
    ------
    ParameterError
        Invalid values, unknown keys, or an unknown controller label
        (:class:`~uvms_pin.errors.ScenarioError` for the base scenario and its
        overrides).

    Notes
    -----
    Every sample also sets ``simulation.seed`` to its own seed, so that noise
    profiles of the base run with ``seed = "auto"`` draw a new signal in
    every sample.
    """

    def __init__(self, *, scenario="paper", samples: int = 100, seed: int = 0, controllers=None,
                 overrides: Mapping | None = None, disturbance: Mapping | None = None,
                 current: Mapping | None = None, uncertainty: Mapping | None = None,
                 initial: Mapping | None = None, threshold_mm: float = 10.0, t_from: float | None = None,
                 name: str = "campaign"):
        if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or samples < 1:
            raise ParameterError(f"samples must be an integer >= 1, got {samples!r}")
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ParameterError(f"seed must be a non-negative integer, got {seed!r}")
        self.n_samples = int(samples)
        self.seed = int(seed)
        self.name = str(name)
        self.threshold_mm = as_number("threshold_mm", threshold_mm)
        if self.threshold_mm <= 0:
            raise ParameterError(f"threshold_mm must be > 0, got {threshold_mm!r}")
        self.t_from = None if t_from is None else as_number("t_from", t_from)
        self.overrides = dict(overrides or {})
        self.scenario_source = scenario
        self.base_spec = _load_base(scenario, self.overrides)
        self.base_dict = spec_to_dict(self.base_spec)
        self.n_joints = int(self.base_spec.n)
        self.joint_names = tuple(self.base_spec.robot.nominal().joint_names)

        tables = {"disturbance": disturbance, "current": current, "uncertainty": uncertainty,
                  "initial": initial}
        self.tables = {}
        for tname, t in tables.items():
            if t is None:
                continue
            if not isinstance(t, Mapping):
                raise ParameterError(f"{tname} must be a table (mapping), got {type(t).__name__}")
            unknown = sorted(set(t) - _TABLE_KEYS[tname])
            if unknown:
                raise ParameterError(f"[{tname}] has unknown keys {unknown}; allowed are "
                                     f"{sorted(_TABLE_KEYS[tname])}")
            self.tables[tname] = dict(t)
        dist_t = self.tables.get("disturbance")
        self.disturbance_shape, self.disturbance_mode = "pulse", "replace"
        if dist_t is not None:
            self.disturbance_shape = str(dist_t.get("shape", "pulse"))
            self.disturbance_mode = str(dist_t.get("mode", "replace"))
            if self.disturbance_shape not in _DISTURBANCE_SHAPES:
                raise ParameterError(f"disturbance.shape must be one of {_DISTURBANCE_SHAPES}, "
                                     f"got {self.disturbance_shape!r}")
            if self.disturbance_mode not in ("replace", "add"):
                raise ParameterError(f"disturbance.mode must be 'replace' or 'add', got {self.disturbance_mode!r}")
            missing = [k for k in ("magnitude", "start", "duration") if k not in dist_t]
            if missing:
                raise ParameterError(f"[disturbance] needs {missing} (magnitude in N m, start and duration in s)")
            dist_t.setdefault("joint", self.joint_names[0])
        if "current" in self.tables:
            if "speed" not in self.tables["current"]:
                raise ParameterError("[current] needs speed (m/s)")
            self.tables["current"].setdefault("heading", 0.0)

        dims = []
        for pname, tname, key, per_joint in _DIMENSIONS:
            t = self.tables.get(tname)
            if t is None or key not in t:
                continue
            pct = tname == "uncertainty"
            spec = t[key]
            if per_joint and isinstance(spec, (list, tuple)):
                if len(spec) != self.n_joints:
                    raise ParameterError(f"{pname}: a list needs one distribution per joint ({self.n_joints}), "
                                         f"got {len(spec)}")
                dist = tuple(distribution(s, f"{pname}[{name}]", percent_numbers=pct)
                             for name, s in zip(self.joint_names, spec))
            else:
                dist = distribution(spec, pname, percent_numbers=pct)
            if pname == "disturbance.joint":
                dist = _joint_names(dist, self.joint_names)
            dims.append((pname, dist, per_joint))
        self.dimensions = tuple(dims)
        _check_window(dict((p, d) for p, d, _ in dims), self.base_spec)

        labels = tuple(self.base_spec.labels)
        if controllers is None:
            self.controllers = labels
        else:
            if isinstance(controllers, str):
                controllers = [controllers]
            self.controllers = tuple(str(c) for c in controllers)
            unknown = [c for c in self.controllers if c not in labels]
            if unknown or not self.controllers:
                raise ParameterError(f"controllers {unknown or '[]'} are not in the base scenario; "
                                     f"choose among {list(labels)}")
        for pname, dist, _ in self.dimensions:
            if pname != "disturbance.joint":
                for d in dist if isinstance(dist, tuple) else (dist,):
                    _check_numeric(pname, d)

    # -- construction from files ------------------------------------------------
    @classmethod
    def from_dict(cls, doc: Mapping, *, base_dir=None) -> "Campaign":
        """A campaign from its TOML document (a dict of tables).

        Parameters
        ----------
        doc : mapping
            Tables ``campaign``, ``scenario``, ``disturbance``, ``current``,
            ``uncertainty``, ``initial`` (see the module docstring).
        base_dir : path, optional
            Directory a relative ``scenario.file`` is resolved against.
        """
        doc = dict(doc)
        unknown = sorted(set(doc) - {"campaign", "scenario", *_TABLE_KEYS})
        if unknown:
            raise ParameterError(f"unknown campaign tables {unknown}; allowed are "
                                 f"{sorted({'campaign', 'scenario', *_TABLE_KEYS})}")
        head = dict(doc.get("campaign", {}))
        allowed = {"name", "seed", "samples", "controllers", "threshold_mm", "t_from"}
        extra = sorted(set(head) - allowed)
        if extra:
            raise ParameterError(f"[campaign] has unknown keys {extra}; allowed are {sorted(allowed)}")
        scn = dict(doc.get("scenario", {}))
        extra = sorted(set(scn) - {"file", "overrides"})
        if extra:
            raise ParameterError(f"[scenario] has unknown keys {extra}; allowed are ['file', 'overrides']")
        _file_joints(doc.get("disturbance"))
        source = scn.get("file", "paper")
        if isinstance(source, str) and source != "paper":
            p = Path(source)
            if not p.is_absolute() and base_dir is not None:
                p = Path(base_dir) / p
            source = p
        return cls(scenario=source, overrides=scn.get("overrides"), samples=head.get("samples", 100),
                   seed=head.get("seed", 0), controllers=head.get("controllers"),
                   threshold_mm=head.get("threshold_mm", 10.0), t_from=head.get("t_from"),
                   name=head.get("name", "campaign"),
                   **{t: doc.get(t) for t in _TABLE_KEYS})

    @classmethod
    def from_toml(cls, path, *, set: Sequence[str] | None = None, samples: int | None = None) -> "Campaign":
        """Read a campaign file.

        Parameters
        ----------
        path : path
            The TOML file.
        set : list of "key=value", optional
            Changes to the document before it is read: ``campaign.seed=7``,
            ``disturbance.magnitude={uniform=[10, 20]}`` (values in TOML syntax,
            bare words taken as strings); a key ``scenario.<dotted key>`` sets
            a fixed override of the base scenario (``scenario.simulation.duration=2``).
        samples : int, optional
            Replaces ``campaign.n_samples``.
        """
        import tomllib

        path = Path(path)
        if not path.is_file():
            raise ParameterError(f"campaign file not found: {str(path)!r}")
        try:
            doc = tomllib.loads(path.read_text(encoding="utf-8"))
        except tomllib.TOMLDecodeError as exc:
            raise ParameterError(f"{path.name}: not valid TOML ({exc})") from None
        doc = _apply_settings(doc, set or ())
        if samples is not None:
            doc.setdefault("campaign", {})["samples"] = samples
        doc.setdefault("campaign", {}).setdefault("name", path.stem)
        return cls.from_dict(doc, base_dir=path.parent)

    def to_dict(self) -> dict:
        """The campaign as a TOML-like document (distributions in their table form)."""
        head = {"name": self.name, "seed": self.seed, "samples": self.n_samples,
                "controllers": list(self.controllers), "threshold_mm": self.threshold_mm}
        if self.t_from is not None:
            head["t_from"] = self.t_from
        src = self.scenario_source
        scn = {"file": "paper" if isinstance(src, str) and src == "paper" else
               (str(src) if isinstance(src, (str, os.PathLike)) else "<RunSpec object>")}
        if self.overrides:
            scn["overrides"] = plain(self.overrides)
        doc = {"campaign": head, "scenario": scn}
        dims = {p: d for p, d, _ in self.dimensions}
        for tname in _TABLE_KEYS:
            if tname not in self.tables:
                continue
            t = {}
            for key, value in self.tables[tname].items():
                pname = f"{tname}.{key}"
                t[key] = to_spec(dims[pname]) if pname in dims else value
            doc[tname] = t
        return doc

    # -- identity -------------------------------------------------------------------
    def identity(self) -> dict:
        """What decides a sample's result, as a document (:func:`identity_of` of :meth:`to_dict`)."""
        return identity_of(self.to_dict(), self.base_dict)

    @functools.cached_property
    def fingerprint(self) -> str:
        """A hash of exactly what decides a sample's result (:meth:`identity`), and nothing else.

        In it: the seed, the sampled tables (every distribution, the
        disturbance shape and mode), the controllers run, the metric window
        ``t_from`` and the resolved base scenario (its file and overrides as
        they resolve, not as written). Not in it, so they may change when a
        campaign is resumed: the name, the sample count and the reporting
        settings (``threshold_mm``; progress and output options are not the
        campaign's). Sample files carry it, so that ``resume`` never mixes two
        campaigns.
        """
        blob = json.dumps(self.identity(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(blob.encode()).hexdigest()[:16]

    # -- sampling -----------------------------------------------------------------------
    def sample_seed(self, index: int) -> int:
        """The seed of sample ``index``: from ``SeedSequence(seed).spawn(N)[index]`` (53 bits)."""
        return sample_seed(self.seed, _index(index))

    def parameters(self, seed: int) -> dict:
        """The sampled parameters of the sample with this seed.

        Each dimension draws from its own stream ``SeedSequence([sample_seed,
        crc32(name)])`` (:func:`~.sampling.dimension_rng`), so adding or removing a dimension leaves the others'
        values unchanged.
        """
        out = {}
        for pname, dist, per_joint in self.dimensions:
            rng = dimension_rng(seed, pname)
            if per_joint:
                dists = dist if isinstance(dist, tuple) else (dist,) * self.n_joints
                out[pname] = [plain(d.sample(rng)) for d in dists]
            else:
                out[pname] = plain(dist.sample(rng))
        return out

    def sample(self, index: int) -> Sample:
        """Sample ``index`` (0-based): its seed and parameters."""
        seed = self.sample_seed(index)
        params = self.parameters(seed)
        return Sample(index=int(index), seed=seed, parameters=params,
                      plant_only=tuple(f for k, f in PLANT_FIELDS.items() if k in params))

    def spec_for(self, sample: Sample | int) -> RunSpec:
        """The run of a sample: the base run with its values (the world and the *plant* of that sample).

        Its own controllers are *not* the sample's: a sample runs the base
        run's controllers, which keep the nominal model (see :func:`~uvms_pin.campaign.run_sample`).

        Raises
        ------
        ScenarioError
            The sample's values are invalid for the run (a negative drag coefficient, ...).
        """
        s = self.sample(sample) if not isinstance(sample, Sample) else sample
        return sample_spec(self.base_spec, s.parameters, s.seed, shape=self.disturbance_shape,
                           mode=self.disturbance_mode)[0]

    def samples(self) -> list:
        """All samples, index ``0 .. n_samples - 1`` (a list of :class:`Sample`)."""
        return [self.sample(i) for i in range(self.n_samples)]

    def __repr__(self) -> str:
        dims = ", ".join(p for p, *_ in self.dimensions) or "nothing sampled"
        return (f"Campaign({self.name!r}, samples={self.n_samples}, seed={self.seed}, "
                f"controllers={list(self.controllers)}, sampling: {dims})")


def identity_of(doc: Mapping, base: Mapping) -> dict:
    """What decides a sample's result, from a campaign document (:meth:`Campaign.to_dict`) and its base run.

    ``{"campaign": {seed, controllers[, t_from]}, <sampled tables>, "scenario": {"base": base}}``: the
    :data:`RESULT_SETTINGS` of ``[campaign]``, every sampled table as written, and the resolved base
    scenario (:func:`~uvms_pin.config.spec_to_dict`) in place of its file and overrides.
    """
    out = {k: v for k, v in doc.items() if k not in ("campaign", "scenario")}
    out["campaign"] = {k: v for k, v in doc.get("campaign", {}).items() if k in RESULT_SETTINGS}
    out["scenario"] = {"base": base}
    return out


def _check_numeric(pname: str, dist) -> None:
    """A fixed value or a choice must be numbers (distributions of one number each)."""
    values = (dist.value,) if isinstance(dist, Fixed) else dist.values if isinstance(dist, Choice) else ()
    for v in values:
        as_number(pname, v)


def _support(dist) -> tuple:
    """``(lowest, highest)`` value a numeric distribution can draw (infinite for an untruncated normal)."""
    if isinstance(dist, Fixed):
        return float(dist.value), float(dist.value)
    if isinstance(dist, Choice):
        return float(min(dist.values)), float(max(dist.values))
    if isinstance(dist, Normal) and dist.std > 0:
        return (-np.inf if dist.low is None else dist.low), (np.inf if dist.high is None else dist.high)
    if isinstance(dist, Normal):
        return dist.mean, dist.mean
    return float(dist.low), float(dist.high)


def _inline(dist) -> str:
    """A distribution in its TOML inline-table form, ``{ uniform = [0.05, 0.25] }``."""
    return "{ " + ", ".join(f"{k} = {json.dumps(v)}" for k, v in to_spec(dist).items()) + " }"


def _check_window(dims: dict, base: RunSpec) -> None:
    """Every sampled disturbance window ``[start, start + duration)`` must lie inside the run ``[0, T)``.

    A window reaching past the end of the run would be cut (its samples see less than the impulse drawn,
    or nothing), one starting before t = 0 likewise; both are refused when the campaign is loaded.
    """
    if "disturbance.start" not in dims or "disturbance.duration" not in dims:
        return
    start, length = dims["disturbance.start"], dims["disturbance.duration"]
    lo, hi = _support(start)
    end = hi + _support(length)[1]
    T = base.duration
    where = "simulation.duration" if base.simulation.duration is not None else "reference.duration"
    if lo < 0:
        raise ScenarioError(f"disturbance.start = {_inline(start)} reaches {lo:g} s, before the run starts at "
                            "t = 0; keep it >= 0 (e.g. uniform = [0, ...], or a normal with low = 0)",
                            key="disturbance.start")
    if end > T * (1 + 1e-12):
        raise ScenarioError(f"disturbance.start = {_inline(start)} with disturbance.duration = {_inline(length)} "
                            f"reaches t = {end:g} s, beyond the end of the run ({where} = {T:g} s): the window "
                            f"[start, start + duration) must lie inside [0, {T:g}) s; keep the largest start plus "
                            f"the largest duration <= {T:g} s (narrow disturbance.start or disturbance.duration) "
                            f"or lengthen the run (scenario.{where})", key="disturbance.start")


def _joint_names(dist, names: tuple):
    """``disturbance.joint`` as a fixed joint or a choice of joints, each named (given by name or 0-based index)."""
    if isinstance(dist, Fixed):
        values = (dist.value,)
    elif isinstance(dist, Choice):
        values = dist.values
    else:
        raise ParameterError(f"disturbance.joint must be a joint name or {{ choice = [...] }} of joint names "
                             f"({', '.join(map(repr, names))}), got {type(dist).__name__}")
    out = []
    for v in values:
        if isinstance(v, str) and v in names:
            out.append(v)
        elif isinstance(v, (int, np.integer)) and not isinstance(v, bool) and 0 <= v < len(names):
            out.append(names[int(v)])
        else:
            raise ParameterError(f"disturbance.joint: {v!r} is not a joint of the arm; name one of "
                                 f"{', '.join(map(repr, names))} (or give a 0-based index in Python)")
    return Fixed(out[0]) if isinstance(dist, Fixed) else Choice(tuple(out))


def _file_joints(table) -> None:
    """Campaign files name the joints: an integer ``disturbance.joint`` is rejected (it was 1-based once)."""
    spec = table.get("joint") if isinstance(table, Mapping) else None
    values = spec.get("choice", [spec.get("fixed")]) if isinstance(spec, Mapping) else [spec]
    numbers = [v for v in values if isinstance(v, int) and not isinstance(v, bool)]
    if numbers:
        raise ParameterError(f"disturbance.joint: {numbers} are numbers; campaign files name the joints, "
                             'e.g. joint = { choice = ["joint1", "joint2", "joint3"] } (numbers were 1-based '
                             "in earlier files)")


def _index(index) -> int:
    if isinstance(index, bool) or not isinstance(index, (int, np.integer)) or index < 0:
        raise ParameterError(f"a sample index must be a non-negative integer, got {index!r}")
    return int(index)


def _apply_settings(doc: dict, settings: Sequence[str]) -> dict:
    """``doc`` with ``key=value`` settings applied (see :meth:`Campaign.from_toml`)."""
    doc = copy.deepcopy(doc)
    for item in settings:
        key, value = parse_assignment(str(item))
        if key.startswith("scenario.") and key != "scenario.file":
            doc.setdefault("scenario", {}).setdefault("overrides", {})[key[len("scenario."):]] = value
            continue
        parts = key.split(".")
        cur = doc
        for p in parts[:-1]:
            nxt = cur.setdefault(p, {})
            if not isinstance(nxt, dict):
                raise ParameterError(f"--set {key}: {p!r} is not a table")
            cur = nxt
        cur[parts[-1]] = value
    return doc


def _load_base(scenario, overrides: Mapping) -> RunSpec:
    """The base run, with the fixed overrides applied."""
    if isinstance(scenario, str) and scenario == "paper":
        base = paper_spec()
    elif isinstance(scenario, (str, os.PathLike)):
        base = load_spec(scenario)
    elif isinstance(scenario, Scenario):
        base = scenario.spec
    elif isinstance(scenario, RunSpec):
        base = scenario
    else:
        raise ParameterError(f"scenario must be 'paper', a scenario TOML path, a RunSpec or a Scenario, "
                             f"got {type(scenario).__name__}")
    return with_overrides(base, dict(overrides)) if overrides else base
