"""Plain-text tables and run folders: the one formatter and the one writer of the CLI, the campaign and the examples.

:func:`format_table` lays out every table the package prints (the comparison
table, the campaign summary, ``uvms-pin info``). :class:`RunFolder` writes one
folder per run::

    with RunFolder("runs/try1", ["PD", "NN"], name="paper", command=sys.argv) as folder:   # locked till the end
        for label, res in runs.items():
            folder.save(label, res)              # <stem>.npz and <stem>.csv, as each run finishes
        table = folder.finish(runs, status="complete")   # metrics.json, table.txt, run.json

A run folder holds ``scenario.toml`` (when the run was built from one, written
before the run starts), per controller ``<stem>.npz`` and ``<stem>.csv``,
``metrics.json`` (``metrics.summarize`` of every run), ``table.txt``
(:func:`comparison_table`) and ``run.json`` (the status of each controller,
the command, the times, :func:`provenance` and the disturbance in words).
Every file is written atomically, and ``run.json`` is rewritten as each
controller starts and is saved. The folder is locked while the run writes it
and must be missing or empty (or ``overwrite=True``); ``replace=True`` writes a
fresh folder and swaps it in whole at the end (:mod:`uvms_pin.folders`).

:func:`provenance` is what a paper quoting a number needs to say where it came
from: the versions of uvms_pin, Pinocchio, NumPy, numba and Python, the
platform, the git commit of a checkout and the seed. :func:`disturbance_text`
and :func:`disturbance_events` put a disturbance profile into words with units
(``"200 N·m on joint1 during [1.7, 1.8) s"``).
"""

from __future__ import annotations

import json
import os
import platform
import re
import shutil
import subprocess
from collections.abc import Iterable, Sequence
from datetime import datetime
from pathlib import Path

from .errors import ParameterError, ResultsFileError
from .folders import FolderLock, check_folder_path, clean_leftovers, empty_folder, replace_folder, stage_folder
from .sim import metrics
from .sim.results import atomic_write

__all__ = ["format_table", "comparison_table", "RunFolder", "FolderLock", "file_stem", "default_run_folder",
           "write_json", "write_text", "read_json", "replace_folder", "RUN_FORMAT", "CONTROLLER_STATUSES", "provenance",
           "git_commit",
           "disturbance_text", "disturbance_events"]


#: Format tag of ``run.json``.
RUN_FORMAT = "uvms_pin.run/1"


def format_table(header: Sequence, rows: Iterable[Sequence], *, left: int = 1) -> str:
    """A plain-text table: a header, a rule of dashes, one line per row.

    Parameters
    ----------
    header : sequence
        Column titles (any value, shown by ``str``).
    rows : iterable of sequences
        Cells, as many as ``header``.
    left : int
        The first ``left`` columns are aligned left, the others right.

    Returns
    -------
    str
        Columns two spaces apart, each as wide as its widest cell; no trailing
        spaces and no trailing newline.
    """
    table = [[str(c) for c in header]] + [[str(c) for c in r] for r in rows]
    if any(len(r) != len(table[0]) for r in table):
        raise ParameterError(f"every row needs {len(table[0])} cells (one per column of the header)")
    widths = [max(len(r[i]) for r in table) for i in range(len(table[0]))]

    def line(cells):
        return "  ".join(c.ljust(w) if i < left else c.rjust(w)
                         for i, (c, w) in enumerate(zip(cells, widths))).rstrip()

    return "\n".join([line(table[0]), "  ".join("-" * w for w in widths)] + [line(r) for r in table[1:]])


def comparison_table(results: dict, unit: str = "mm", *, t_from=None, t_to=None) -> str:
    """One plain-text table comparing runs (what the README, ``table.txt`` and the examples print).

    Parameters
    ----------
    results : dict label -> Results
        Rows, in the dict's order. A run whose status is not "complete" has it
        appended to its label.
    unit : {"m", "mm", "um"}
        Unit of the MAE and RMSE columns.
    t_from, t_to : float, optional
        Window (s) applied to every run.

    Returns
    -------
    str
        Columns: controller, MAE x/y/z and RMSE x/y/z (``unit``), peak applied
        voltage (V), electrical energy (J), chattering index (mean |u(t_k+1) -
        u(t_k)|, V per sample); one line per run, no trailing newline.
    """
    if unit not in metrics.UNITS:
        raise ParameterError(f"unit must be one of {sorted(metrics.UNITS)}, got {unit!r}")
    if not results:
        raise ParameterError("comparison_table needs at least one run")
    scale = metrics.UNITS[unit]
    fmt = metrics.format_number
    header = (["controller"] + [f"MAE {a} ({unit})" for a in "xyz"] + [f"RMSE {a} ({unit})" for a in "xyz"]
              + ["peak |u| (V)", "energy (J)", "chattering (V/sample)"])
    rows = []
    for label, res in results.items():
        s = metrics.summarize(res, t_from=t_from, t_to=t_to)
        name = str(label)
        if s["status"] != "complete":
            name += f" ({s['status']} at {float(res.t[-1]) if len(res) else 0.0:.3f} s)"
        errs = [s[f"{k}_{a}"] * scale for k in ("mae", "rmse") for a in "xyz"]
        if len(res) < 2:       # nothing but the initial sample: no error statistics to speak of
            rows.append([name] + ["-"] * 6 + [fmt(s["peak_voltage"], 2), "-", "-"])
        else:
            rows.append([name] + [fmt(x, 3) for x in errs]
                        + [fmt(s["peak_voltage"], 2), fmt(s["energy"], 2), fmt(s["chattering"], 3)])
    return format_table(header, rows)


def write_text(path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    return atomic_write(path, lambda f: f.write(text.encode("utf-8")))


def write_json(path, data) -> Path:
    """Write ``data`` as indented JSON with a final newline, atomically."""
    return write_text(path, json.dumps(data, indent=2) + "\n")


def read_json(path, what: str = "JSON file"):
    """The content of a JSON file; a :class:`~uvms_pin.errors.ResultsFileError` naming it if it is not JSON.

    Parameters
    ----------
    path : path
    what : str
        What the file is, for the message (``"run.json"``, ``"metrics file"``).
    """
    path = Path(path)
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ResultsFileError(f"the {what} {str(path)!r} is not valid JSON ({exc}); it is truncated or was "
                               "edited: restore it, or remove it and rerun the run that wrote it",
                               path=path) from None


def file_stem(label: str, taken: set) -> str:
    """A file name stem for a controller label (``"NN-NFTSM"`` -> ``"nn_nftsm"``), unique within ``taken``.

    ``taken`` is updated with the stem returned.
    """
    base = re.sub(r"[^A-Za-z0-9]+", "_", label).strip("_").lower() or "controller"
    stem, k = base, 2
    while stem in taken:
        stem, k = f"{base}_{k}", k + 1
    taken.add(stem)
    return stem


def default_run_folder(name: str, root="runs") -> Path:
    """``<root>/<name>-<YYYYmmdd-HHMMSS>`` (with ``-2``, ``-3``, ... if that exists), created empty.

    The folder is made here (``mkdir`` fails if another process made it
    first, then the next suffix is taken), so two runs started in the same
    second never share one.
    """
    safe = re.sub(r"[^A-Za-z0-9_.-]+", "_", name).strip("_") or "scenario"
    base = Path(root) / f"{safe}-{datetime.now().strftime('%Y%m%d-%H%M%S')}"
    Path(root).mkdir(parents=True, exist_ok=True)
    out, k = base, 2
    while True:
        try:
            out.mkdir()
            return out
        except FileExistsError:
            out, k = Path(f"{base}-{k}"), k + 1


def git_commit(folder=None) -> dict | None:
    """The git commit of the checkout holding ``folder`` (default: this package), or None outside one.

    Git is asked only when ``folder`` lies inside a git work tree (a ``.git``
    folder or file in it or a parent) and, for the package itself, when its
    ``__init__.py`` is tracked there (a package installed into a virtual
    environment that sits inside some other repository is not that
    repository's commit). A missing ``git`` program, or any failure of it,
    gives None.

    Parameters
    ----------
    folder : path, optional
        Any folder; default the folder of the installed ``uvms_pin`` package.

    Returns
    -------
    dict or None
        ``{"commit": <40 hex digits>, "dirty": bool}``; ``dirty`` is True when
        tracked files differ from the commit.
    """
    here = Path(folder if folder is not None else Path(__file__).resolve().parent)
    if not any((d / ".git").exists() for d in (here, *here.parents)):
        return None

    def git(*cmd) -> str:
        done = subprocess.run(["git", "-C", str(here), *cmd], capture_output=True, text=True, timeout=10,
                              stdin=subprocess.DEVNULL)
        if done.returncode:
            raise OSError(done.stderr.strip())
        return done.stdout

    try:
        if folder is None:
            git("ls-files", "--error-unmatch", "__init__.py")
        commit = git("rev-parse", "HEAD").strip()
        dirty = bool(git("status", "--porcelain", "--untracked-files=no").strip())
    except (OSError, subprocess.SubprocessError):
        return None
    return {"commit": commit, "dirty": dirty}


def provenance(seed=None) -> dict:
    """Where a result came from: the versions, the platform, the git commit and the seed.

    Parameters
    ----------
    seed : int, optional
        The seed of the run or campaign, recorded as given.

    Returns
    -------
    dict
        ``uvms_pin``, ``pinocchio``, ``numpy``, ``numba``, ``python`` (version
        strings; ``numba`` None if it cannot be imported), ``platform``
        (:func:`platform.platform`), ``git`` (:func:`git_commit`: None unless
        the package runs from a git checkout) and ``seed``. Nothing in it
        depends on the time, so two runs of the same thing on one machine
        record the same provenance.
    """
    import numpy
    import pinocchio

    from . import __version__

    try:
        import numba
        numba_version = numba.__version__
    except ImportError:
        numba_version = None
    return {"uvms_pin": __version__, "pinocchio": pinocchio.__version__, "numpy": numpy.__version__,
            "numba": numba_version, "python": platform.python_version(), "platform": platform.platform(),
            "git": git_commit(), "seed": None if seed is None else int(seed)}


def _terms(profile) -> tuple:
    """The profiles of a (possibly nested) sum, flattened."""
    if not hasattr(profile, "terms"):
        return (profile,)
    return tuple(q for p in profile.terms for q in _terms(p))


def disturbance_text(profile, names=()) -> str:
    """A disturbance profile in words with units, e.g. ``"200 N·m on joint1 during [1.7, 1.8) s"``.

    Parameters
    ----------
    profile : disturbance profile or None
        None (and :class:`~uvms_pin.disturbance.Zero`) is ``"no disturbance"``;
        a plain callable without ``describe`` is named by its type.
    names : sequence of str
        The robot's velocity names (``Plant.robot.v_names``), to name the joints by.
    """
    if profile is None:
        return "no disturbance"
    describe = getattr(profile, "describe", None)
    if describe is None:
        return f"{type(profile).__name__} (a callable without describe())"
    return describe(tuple(names))


def disturbance_events(profile, names=()) -> dict:
    """``{description: start time (s)}`` of each term of ``profile`` that starts at a given time.

    The labels of the viewer's event markers, e.g. ``{"200 N·m on joint1
    during [1.7, 1.8) s": 1.7}``; empty for None or a profile without a start.
    """
    if profile is None:
        return {}
    return {disturbance_text(p, names): float(p.start) for p in _terms(profile)
            if isinstance(getattr(p, "start", None), (int, float))}


def _now() -> str:
    return datetime.now().astimezone().isoformat(timespec="seconds")


#: Statuses of a controller in ``run.json``: before, while and after it runs ("complete", "diverged",
#: "interrupted", or any other status of its Results), and "not run" when the run ended before it.
CONTROLLER_STATUSES = ("pending", "running", "complete", "diverged", "failed", "interrupted", "not run")


class RunFolder:
    """The folder of one run of one or several controllers (see the module docstring).

    Creating it locks the folder (:class:`FolderLock`: a second run into it
    is refused), removes what a killed run left there (temporary files), and
    writes ``scenario.toml`` (if given) and ``run.json`` (status
    ``"running"``, every controller ``"pending"``). ``run.json`` is rewritten
    when a controller starts (:meth:`start`: ``"running"``) and when it is
    saved (:meth:`save`: its Results' status), so at any moment the run could
    be killed (``kill -9`` too) it says which controllers are saved, which one
    was running and which never ran. :meth:`close` (or leaving a ``with``
    block) releases the lock.

    Parameters
    ----------
    path : path
        The folder: missing or empty, unless ``overwrite`` or ``replace``.
    labels : sequence of str
        The controllers, in the order of the table.
    name : str
        Name of the scenario, recorded in ``run.json``.
    command : sequence of str, optional
        The command line that made the run.
    scenario_toml : str, optional
        The resolved scenario or run specification, written as ``scenario.toml``.
    seed : int, optional
        The run's seed, recorded in ``run.json`` under ``provenance``.
    disturbance : str, optional
        The disturbance in words with units (:func:`disturbance_text`),
        recorded in ``run.json`` under ``disturbance``.
    overwrite : bool
        Empty an existing folder first (its files would otherwise sit beside
        metadata that does not list them).
    replace : bool
        Write into a fresh folder beside ``path`` and swap it in whole at
        :meth:`close` (:func:`replace_folder`): until then ``path`` keeps the
        previous run, complete. For fixed output folders (the examples' ``out/...``).

    Attributes
    ----------
    path : pathlib.Path
        Where the files are written: ``target``, or while a ``replace`` run goes, its fresh folder.
    target : pathlib.Path
        The folder asked for.
    stems : dict label -> str
        File stems of each controller's ``.npz`` and ``.csv``.
    manifest : dict
        The content of ``run.json``.

    Raises
    ------
    OutputFolderError
        ``path`` exists and is not a folder, lies below a file, is not empty
        (without ``overwrite`` or ``replace``), or another run holds its lock.
    OSError
        The folder cannot be created or written (permissions, disk full).
    """

    def __init__(self, path, labels: Sequence[str], *, name: str, command: Sequence[str] | None = None,
                 scenario_toml: str | None = None, seed: int | None = None, disturbance: str | None = None,
                 overwrite: bool = False, replace: bool = False):
        from . import __version__

        self.target = self.path = Path(path)
        check_folder_path(self.target)
        self.target.parent.mkdir(parents=True, exist_ok=True)
        self.lock = FolderLock(self.target).acquire()
        self._staged = None
        try:
            clean_leftovers(self.target)
            if replace:
                self.path = self._staged = stage_folder(self.target)
            else:
                empty_folder(self.target, overwrite)
                self.target.mkdir(exist_ok=True)
            if scenario_toml is not None:
                write_text(self.path / "scenario.toml", scenario_toml)
            taken: set = set()
            self.stems = {label: file_stem(label, taken) for label in labels}
            self.manifest = {"format": RUN_FORMAT, "scenario": name, "command": list(command or []),
                             "uvms_pin": __version__, "provenance": provenance(seed), "disturbance": disturbance,
                             "started": _now(), "finished": None, "status": "running",
                             "exit_status": None, "pid": os.getpid(),
                             "controllers": {label: {"status": "pending", "npz": f"{s}.npz", "csv": f"{s}.csv"}
                                             for label, s in self.stems.items()}}
            self._write_manifest()
        except BaseException:
            if self._staged is not None:
                shutil.rmtree(self._staged, ignore_errors=True)
            self.lock.release()
            raise

    def _write_manifest(self) -> None:
        write_json(self.path / "run.json", self.manifest)

    def start(self, label: str) -> None:
        """Note that ``label`` is running (``run.json`` rewritten)."""
        self.manifest["controllers"][label].update(status="running", started=_now())
        self._write_manifest()

    def save(self, label: str, res) -> None:
        """Write one controller's results (``<stem>.npz``, ``<stem>.csv``), then note its status in ``run.json``."""
        stem = self.stems[label]
        res.save(self.path / f"{stem}.npz")
        res.to_csv(self.path / f"{stem}.csv")
        self.manifest["controllers"][label].update({
            "status": res.status, "message": res.message, "samples": len(res),
            "t_end": float(res.t[-1]) if len(res) else None,
            "wall_time": float(res.meta.get("wall_time", float("nan")))})
        self._write_manifest()

    def write_text(self, name: str, text: str) -> Path:
        """Write another text file into the folder (atomically)."""
        return write_text(self.path / name, text)

    def record(self, **fields) -> None:
        """Update top-level entries of ``run.json`` (e.g. ``exit_status``) and rewrite it."""
        self.manifest.update(fields)
        self._write_manifest()

    def finish(self, results: dict, *, status: str, exit_status: int | None = None) -> str:
        """Write ``metrics.json``, ``table.txt`` and the final ``run.json``; returns the table.

        Parameters
        ----------
        results : dict label -> Results
            The runs that produced results (a run with no sample gets a
            placeholder entry in ``metrics.json`` and no row in the table).
        status : str
            Status of the whole run (``"complete"``, ``"diverged"``, ``"interrupted"``).
        exit_status : int, optional
            Exit status of the command, recorded in ``run.json``.
        """
        summary = {label: metrics.summarize(res) if len(res) else
                   {"samples": 0, "controller": label, "status": res.status} for label, res in results.items()}
        write_json(self.path / "metrics.json", summary)
        shown = {label: res for label, res in results.items() if len(res)}
        table = comparison_table(shown) if shown else "(no samples recorded)"
        write_text(self.path / "table.txt", table + "\n")
        self._settle(status)
        self.manifest.update(status=status, exit_status=exit_status, finished=_now())
        self._write_manifest()
        return table

    def _settle(self, status: str) -> None:
        """The controllers that did not finish: "not run" if they never started, else "interrupted"/"failed"."""
        for entry in self.manifest["controllers"].values():
            if entry["status"] == "pending":
                entry["status"] = "not run"
            elif entry["status"] == "running":
                entry["status"] = "interrupted" if status == "interrupted" else "failed"

    def close(self) -> Path:
        """End the run: swap a ``replace`` folder in, release the lock; returns the folder (idempotent)."""
        try:
            if self._staged is not None:
                replace_folder(self._staged, self.target)
                self._staged = None
                self.path = self.target
        finally:
            self.lock.release()
        return self.target

    def __enter__(self) -> "RunFolder":
        return self

    def __exit__(self, kind, exc, tb) -> None:
        try:
            if kind is not None and self.manifest["status"] == "running":
                status = "interrupted" if issubclass(kind, KeyboardInterrupt) else "failed"
                self._settle(status)
                self.record(status=status, finished=_now(), message=f"{kind.__name__}: {exc}")
        finally:
            self.close()
