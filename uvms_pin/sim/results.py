"""The record of a run: time-major arrays, saved and loaded exactly.

:class:`Results` holds ``N`` samples of a run. Arrays are time-major (row
``k`` is time ``t[k]``), never squeezed, each at its own width:

===========  ==========  =================================================
field        shape       meaning (unit)
===========  ==========  =================================================
t            (N,)        time (s)
q            (N, nq)     configuration (rad, m; ``cos, sin`` of a continuous joint)
v            (N, nv)     joint velocities (rad/s, m/s)
z            (N, nz)     actuator states (motor currents, A)
u            (N, nu)     the input the plant received (V for DC motors; N m for direct torque)
u_cmd        (N, nu)     the input the controller commanded (before the drive's limits)
q_d, v_d     (N, nq/nv)  joint references
p, p_d       (N, 3)      end-effector position, actual and desired (m, base frame)
delta        (N, nv)     applied disturbance Delta(t) (N m or N)
signals      {name: (N,)}  controller signals (``w1_norm``, ``w2_norm``: Frobenius norms of the RBF weights)
===========  ==========  =================================================

plus ``controller`` (a label), ``joint_names`` (nv), ``q_names``, ``z_names``,
``u_names`` and ``meta`` (a JSON-serializable dict: ``status`` in {"complete",
"diverged", "interrupted"}, ``message``, ``dt``, ``control_period``, ...).
``I`` (the motor currents), ``w1_norm`` and ``w2_norm`` remain readable as
before. Files of format 1 (before the state layout) still load.
"""

from __future__ import annotations

import json
import os
import tempfile
import zipfile
from pathlib import Path

import numpy as np

from ..errors import (
    InsufficientMemoryError,
    ParameterError,
    ResultsFileError,
    StateError,
)

__all__ = ["Results", "atomic_write", "TEMPORARY_GLOB", "STATUSES", "FORMAT", "memory_needed", "available_memory",
           "check_memory"]

#: Allowed values of ``meta["status"]``.
STATUSES = ("complete", "diverged", "interrupted")

#: Format tag stored in saved files (``/1``: before the state layout, still read).
FORMAT = "uvms_pin.results/2"
FORMAT_V1 = "uvms_pin.results/1"

#: Array fields and the size of their second axis.
_ARRAYS = {
    "t": None, "q": "nq", "v": "nv", "z": "nz", "u": "nu", "u_cmd": "nu",
    "q_d": "nq", "v_d": "nv", "p": 3, "p_d": 3, "delta": "nv",
}


def _check_meta(meta) -> dict:
    if not isinstance(meta, dict):
        raise ParameterError(f"Results.meta must be a dict, got {type(meta).__name__}")
    try:
        json.dumps(meta)
    except (TypeError, ValueError) as exc:
        raise ParameterError(f"Results.meta must be JSON-serializable ({exc}); store numbers, "
                             "strings, lists and dicts only") from None
    status = meta.get("status", "complete")
    if status not in STATUSES:
        raise ParameterError(f"Results.meta['status'] must be one of {STATUSES}, got {status!r}")
    return meta


#: The names :func:`atomic_write` gives its temporary files (``.<name>.<random>.tmp``), for cleaning up
#: after a process that was killed while writing.
TEMPORARY_GLOB = ".*.tmp"


def atomic_write(path, write) -> Path:
    """Call ``write(file)`` on a temporary file next to ``path``, then move it onto ``path``.

    An interrupted or failed write leaves no half file: ``path`` either keeps its
    old content or gets the whole new one. ``write`` receives a binary file. An
    operating-system error that names no file (a full disk) is raised again
    naming ``path``. A process killed before the end (``kill -9``) can leave
    its temporary file (:data:`TEMPORARY_GLOB`); the next run into the folder
    removes it (:func:`uvms_pin.folders.clean_leftovers`).
    """
    path = Path(path)
    directory = path.parent if str(path.parent) else Path(".")
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=directory)
    umask = os.umask(0)
    os.umask(umask)
    try:
        os.chmod(tmp, 0o666 & ~umask)         # mkstemp makes 0600; give the usual permissions
        with os.fdopen(fd, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException as exc:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        if isinstance(exc, OSError) and exc.filename is None and exc.errno is not None:
            # a write that failed (ENOSPC, EIO) names no file: name the one being written
            raise OSError(exc.errno, exc.strerror or str(exc), str(path)) from exc
        raise
    return path


class Results:
    """A run's time-major record; see the module docstring for the fields.

    The arrays are copied to float64 on construction, so a Results never
    aliases the buffers it was built from. ``I=`` is accepted for ``z`` and
    ``w1_norm=``/``w2_norm=`` for the signals of the same names; ``u_cmd``
    defaults to ``u``.

    Raises
    ------
    StateError
        An array has the wrong shape (the message names the field).
    ParameterError
        ``meta`` is not JSON-serializable or has an unknown ``status``.
    """

    def __init__(self, t, q, v, z=None, u=None, q_d=None, v_d=None, p=None, p_d=None, delta=None, *,
                 u_cmd=None, signals=None, I=None, w1_norm=None, w2_norm=None, controller: str = "",
                 joint_names=(), q_names=(), z_names=(), u_names=(), meta=None):
        shown = {}
        if I is not None:
            if z is not None:
                raise ParameterError("give the actuator state once: z= (I= is its name for DC motors)")
            z, shown["z"] = I, "I"
        t = np.array(t, dtype=float)
        if t.ndim != 1:
            raise StateError(f"Results.t must have shape (N,), got {t.shape}")
        arrays = {"t": t, "q": q, "v": v, "z": z, "u": u, "u_cmd": u if u_cmd is None else u_cmd,
                  "q_d": q_d, "v_d": v_d, "p": p, "p_d": p_d, "delta": delta}
        # N: the sample count most fields agree on (so the odd field out is the one named)
        lengths = [np.shape(a)[0] for a in arrays.values() if a is not None and np.ndim(a)]
        N = max(set(lengths), key=lambda m: (lengths.count(m), m == t.shape[0]))
        widths = {}
        for name in ("q", "v", "u"):
            a = np.asarray(arrays[name]) if arrays[name] is not None else None
            if a is None or a.ndim != 2:
                raise StateError(f"Results.{name} must have shape (N, {_ARRAYS[name]}), got "
                                 f"{None if a is None else a.shape}")
            widths[_ARRAYS[name]] = a.shape[1]
        widths["nz"] = np.shape(z)[1] if z is not None and np.ndim(z) == 2 else 0
        widths[3] = 3
        for name, width in _ARRAYS.items():
            a = arrays[name]
            if a is None and name in ("z", "q_d", "v_d", "p", "p_d", "delta"):
                a = np.zeros((N, widths[width])) if name not in ("q_d", "v_d", "p_d") else np.full(
                    (N, widths[width]), np.nan)
            try:
                a = np.array(a, dtype=float)
            except (TypeError, ValueError):
                raise StateError(f"Results.{name} must be a numeric array") from None
            want = (N,) if width is None else (N, widths[width])
            if a.shape != want:
                raise StateError(f"Results.{shown.get(name, name)} must have shape {want} (N={N} samples"
                                 + ("" if width is None else f", {width}={widths[width]}") + f"), got {a.shape}")
            setattr(self, name, a)
        sig = dict(signals or {})
        for name, arr in (("w1_norm", w1_norm), ("w2_norm", w2_norm)):
            if arr is not None:
                sig[name] = arr
        self.signals = {}
        for name, arr in sig.items():
            a = np.array(arr, dtype=float)
            if a.shape != (N,):
                raise StateError(f"Results.signals[{name!r}] must have shape ({N},), got {a.shape}")
            self.signals[str(name)] = a
        nv = widths["nv"]
        self.controller = str(controller)
        names = tuple(str(s) for s in joint_names) or tuple(f"joint{i + 1}" for i in range(nv))
        if len(names) != nv:
            raise StateError(f"Results.joint_names has {len(names)} names for nv={nv} joints")
        self.joint_names = names
        self.q_names = tuple(str(s) for s in q_names) or (names if widths["nq"] == nv else
                                                         tuple(f"q{i + 1}" for i in range(widths["nq"])))
        self.z_names = tuple(str(s) for s in z_names) or tuple(f"{j}.I" for j in names[:widths["nz"]])
        self.u_names = tuple(str(s) for s in u_names) or (names if widths["nu"] == nv else
                                                         tuple(f"u{i + 1}" for i in range(widths["nu"])))
        for what, got, size in (("q_names", self.q_names, widths["nq"]), ("z_names", self.z_names, widths["nz"]),
                                ("u_names", self.u_names, widths["nu"])):
            if len(got) != size:
                raise StateError(f"Results.{what} has {len(got)} names for {size} entries")
        self.meta = _check_meta(dict(meta or {}))

    # -- former names -----------------------------------------------------------------
    @property
    def I(self) -> np.ndarray:
        """The motor currents (A): the actuator state ``z`` of DC motors."""
        return self.z

    @property
    def w1_norm(self) -> np.ndarray:
        """``||W1_hat||_F`` (zeros for a controller without networks)."""
        return self.signals.get("w1_norm", np.zeros(len(self)))

    @property
    def w2_norm(self) -> np.ndarray:
        """``||W2_hat||_F`` (zeros for a controller without networks)."""
        return self.signals.get("w2_norm", np.zeros(len(self)))

    # -- size and summary ----------------------------------------------------------
    def __len__(self) -> int:
        return int(self.t.shape[0])

    @property
    def n(self) -> int:
        """Number of joints (``nv``)."""
        return int(self.v.shape[1])

    @property
    def duration(self) -> float:
        """``t[-1] - t[0]`` (s); 0 for fewer than two samples."""
        return float(self.t[-1] - self.t[0]) if len(self) > 1 else 0.0

    @property
    def status(self) -> str:
        """``meta["status"]``: "complete" (the default), "diverged" or "interrupted"."""
        return self.meta.get("status", "complete")

    @property
    def message(self) -> str:
        """``meta["message"]`` ("" when absent)."""
        return str(self.meta.get("message", ""))

    def _names(self) -> dict:
        return {"controller": self.controller, "joint_names": self.joint_names, "q_names": self.q_names,
                "z_names": self.z_names, "u_names": self.u_names}

    def _replace_rows(self, rows) -> "Results":
        kw = {name: getattr(self, name)[rows] for name in _ARRAYS}
        return Results(**kw, signals={k: a[rows] for k, a in self.signals.items()}, **self._names(),
                       meta=json.loads(json.dumps(self.meta)))

    def truncated(self, k: int) -> "Results":
        """The first ``k`` samples (``0 <= k <= len(self)``), as a new Results."""
        if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or not 0 <= k <= len(self):
            raise ParameterError(f"truncated(k) needs an integer 0 <= k <= {len(self)}, got {k!r}")
        return self._replace_rows(slice(0, int(k)))

    def window(self, t_from: float | None = None, t_to: float | None = None) -> "Results":
        """The samples with ``t_from <= t <= t_to`` (either bound optional), as a new Results."""
        mask = np.ones(len(self), dtype=bool)
        if t_from is not None:
            mask &= self.t >= float(t_from)
        if t_to is not None:
            mask &= self.t <= float(t_to)
        return self._replace_rows(mask)

    def __repr__(self) -> str:
        span = f"t=[{self.t[0]:g}, {self.t[-1]:g}] s" if len(self) else "empty"
        return (f"Results(controller={self.controller!r}, N={len(self)}, nq={self.q.shape[1]}, nv={self.n}, "
                f"{span}, status={self.status!r})")

    # -- files ---------------------------------------------------------------------------
    def save(self, path) -> Path:
        """Write an ``.npz`` file atomically (temporary file in the same directory, then ``os.replace``).

        The arrays are stored as float64, ``meta`` as a JSON string; the file is
        written to ``path`` as given (no suffix is added). Returns the path.
        """
        payload = {name: getattr(self, name) for name in _ARRAYS}
        for k, a in self.signals.items():
            payload[f"signal:{k}"] = a
        payload["signal_names"] = np.array(list(self.signals), dtype=str).reshape(len(self.signals))
        for k, names in self._names().items():
            payload[k] = np.array(names) if k == "controller" else np.array(names, dtype=str).reshape(len(names))
        payload["meta"] = np.array(json.dumps(self.meta))
        payload["format"] = np.array(FORMAT)
        return atomic_write(path, lambda f: np.savez(f, **payload))

    @classmethod
    def load(cls, path) -> "Results":
        """Read a file written by :meth:`save` (format 2, or 1 of earlier versions); bit-identical arrays.

        Raises
        ------
        FileNotFoundError
            ``path`` does not exist.
        ResultsFileError
            The file is truncated, corrupt or not a uvms_pin results file (the message names it).
        """
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"results file not found: {str(path)!r}")
        try:
            with np.load(path, allow_pickle=False) as z:
                return cls._from_npz(z, path)
        except ResultsFileError:
            raise
        except (OSError, EOFError, ValueError, KeyError, TypeError, zipfile.BadZipFile) as exc:
            # a truncated or corrupt archive, a non-npz file, bad JSON in meta, an inconsistent array
            raise ResultsFileError(
                f"{str(path)!r} is not a readable uvms_pin results file ({type(exc).__name__}: {exc}); it is "
                "truncated or corrupt (e.g. written by a run that was killed, or copied in part): rerun the run "
                "that wrote it (uvms-pin run <its folder> repeats it) or remove the file", path=path) from None

    @classmethod
    def _from_npz(cls, z, path: Path) -> "Results":
        fmt = str(z["format"]) if "format" in z.files else ""
        if fmt == FORMAT_V1:
            need = ("t", "q", "v", "I", "u", "q_d", "v_d", "p", "p_d", "w1_norm", "w2_norm", "delta")
            missing = [k for k in need if k not in z.files]
            if missing:
                raise ResultsFileError(f"{str(path)!r} lacks the arrays {missing}: it is incomplete; rerun the "
                                       "run that wrote it", path=path)
            kw = {k: z[k] for k in need}
            kw["z"] = kw.pop("I")
            kw["signals"] = {"w1_norm": kw.pop("w1_norm"), "w2_norm": kw.pop("w2_norm")}
            return cls(**kw, controller=str(z["controller"]),
                       joint_names=tuple(str(s) for s in z["joint_names"]), meta=json.loads(str(z["meta"])))
        if fmt != FORMAT:
            raise ResultsFileError(f"{str(path)!r} is not a uvms_pin results file (format {fmt!r}, expected "
                                   f"{FORMAT!r}); give a .npz written by uvms_pin (Results.save)", path=path)
        missing = [k for k in _ARRAYS if k not in z.files]
        if missing:
            raise ResultsFileError(f"{str(path)!r} lacks the arrays {missing}: it is incomplete; rerun the run "
                                   "that wrote it", path=path)
        kw = {k: z[k] for k in _ARRAYS}
        sig = {str(k): z[f"signal:{k}"] for k in z["signal_names"]}
        names = {k: tuple(str(s) for s in z[k]) for k in ("joint_names", "q_names", "z_names", "u_names")}
        return cls(**kw, signals=sig, controller=str(z["controller"]), **names, meta=json.loads(str(z["meta"])))

    def columns(self) -> list:
        """CSV column names: ``t, q1.., v1.., I1.. (or z1..), u1.., u_cmd1.., q_d1.., v_d1.., x, y, z,
        x_d, y_d, z_d``, the signals by name, ``delta1..``."""
        cols = ["t"]
        zp = "I" if all(s.endswith(".I") for s in self.z_names) else "z"
        for prefix, a in (("q", self.q), ("v", self.v), (zp, self.z), ("u", self.u), ("u_cmd", self.u_cmd),
                          ("q_d", self.q_d), ("v_d", self.v_d)):
            cols += [f"{prefix}{i + 1}" for i in range(a.shape[1])]
        cols += ["x", "y", "z", "x_d", "y_d", "z_d"] + list(self.signals)
        cols += [f"delta{i + 1}" for i in range(self.n)]
        return cols

    def table(self) -> np.ndarray:
        """All arrays side by side, in the order of :meth:`columns`."""
        sig = [a[:, None] for a in self.signals.values()]
        return np.column_stack([self.t, self.q, self.v, self.z, self.u, self.u_cmd, self.q_d, self.v_d,
                                self.p, self.p_d, *sig, self.delta])

    def to_csv(self, path) -> Path:
        """Write a CSV with a header row (:meth:`columns`), atomically.

        Values are written with 17 significant digits, which reads back to the
        same float64.
        """
        header = ",".join(self.columns())
        data = self.table()

        row = ",".join(["%.17g"] * data.shape[1])

        def write(f):         # numpy.savetxt's text, formatted from Python floats (1.6 x faster)
            f.write((header + "\n").encode())
            f.write("".join(row % tuple(r) + "\n" for r in data.tolist()).encode())

        return atomic_write(path, write)


# ----------------------------------------------------------------------------- memory
def memory_needed(samples: int, *, nq: int, nv: int, nz: int, nu: int, signals: int = 2, runs: int = 1) -> int:
    """Bytes of the float64 arrays a simulation holds: ``runs`` finished Results plus one run's working copies.

    One Results of ``samples`` rows has ``1 + 2 nq + 3 nv + nz + 2 nu + 6 + signals``
    columns (:meth:`Results.columns`) of 8 bytes. While a run goes, its
    buffers, the Results built from them and the table of :meth:`Results.to_csv`
    add two more of the same size. So the figure is ``(runs + 2) * samples *
    columns * 8``: what :func:`uvms_pin.config.run` (which keeps every
    controller's run) needs at its peak, give or take the plant's small scratch.

    Parameters
    ----------
    samples : int
        Rows of one run: ``round(duration / dt) + 1``.
    nq, nv, nz, nu : int
        Widths of the state layout (:class:`uvms_pin.plant.StateLayout`).
    signals : int
        Controller signals stored per row (2: the RBF weight norms of the NN controllers).
    runs : int
        Runs kept in memory (the controllers of a comparison).

    Returns
    -------
    int
        Bytes (a Python int: exact also for absurd sizes, e.g. ``dt = 1e-300``).
    """
    columns = 1 + 2 * nq + 3 * nv + nz + 2 * nu + 6 + signals
    return (int(runs) + 2) * int(samples) * columns * 8


def available_memory() -> int | None:
    """Bytes of memory available to a new run (psutil's ``available`` if installed, else the free pages), or None.

    None where neither can be asked (then no run is refused for memory).
    """
    try:
        import psutil

        return int(psutil.virtual_memory().available)
    except ImportError:
        pass
    try:
        return int(os.sysconf("SC_AVPHYS_PAGES")) * int(os.sysconf("SC_PAGE_SIZE"))
    except (AttributeError, ValueError, OSError):
        return None


def check_memory(duration: float, dt: float, *, nq: int, nv: int, nz: int, nu: int, signals: int = 2,
                 runs: int = 1, what: str = "the run") -> int:
    """Refuse, before it starts, a run whose arrays cannot fit in the memory available; returns the bytes needed.

    Parameters
    ----------
    duration, dt : float
        Simulated time and step (s); ``samples = round(duration / dt) + 1``.
    nq, nv, nz, nu, signals, runs
        As :func:`memory_needed`.
    what : str
        Names the run in the message.

    Raises
    ------
    InsufficientMemoryError
        :func:`memory_needed` exceeds :func:`available_memory`; the message gives
        both figures (GB) and what to change.
    """
    samples = int(round(float(duration) / float(dt))) + 1
    needed = memory_needed(samples, nq=nq, nv=nv, nz=nz, nu=nu, signals=signals, runs=runs)
    free = available_memory()
    if free is not None and needed > free:
        raise InsufficientMemoryError(
            f"{what} needs {needed / 1e9:.3g} GB of memory for its arrays ({samples:.4g} samples of "
            f"dt = {dt:g} s over {duration:g} s, {runs} run(s)) but {free / 1e9:.3g} GB are available; shorten "
            "simulation.duration, raise simulation.dt, or run fewer controllers at once (--controller)",
            needed=needed, available=free)
    return needed
