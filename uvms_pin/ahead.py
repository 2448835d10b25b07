"""Compile ahead: on an empty numba cache, a scenario's controller kernels compile in a second process.

numba compiles each kernel the first time it runs and keeps the machine code in its on-disk cache (next to
the installed package, or in ``NUMBA_CACHE_DIR``). On an empty cache a run first compiles the plant's
kernels (the hydrodynamics, the stage kernel), then each controller's, one after the other, on one core.
:func:`compile_ahead` starts a second process that compiles the controllers' kernels of a scenario (and the
kernel of the results' end-effector path) into the cache while this process compiles the plant's, so that
the two halves take the time of the longer one::

    with compile_ahead(spec) as ahead:     # does nothing when the cache already has the kernels
        plant = build_plant(spec)
        ahead.compile_plant(plant)         # this process: the plant's stepper, meanwhile

On leaving the block this process waits for the second one, and the runs that follow load every kernel from
the cache. When the plant's kernels came from the cache (an upgrade changed only the controllers', say), it
stops the second process instead, and compiles what that had not finished itself: never later than without
it. Nothing here changes a result: the second process only writes numba's cache, and a kernel it did not
finish (it failed, was stopped, or the cache cannot be written) is compiled by the run that needs it, as
without it. ``uvms-pin warmup`` fills the cache once for all later sessions.
"""

from __future__ import annotations

import logging
import os
import pickle
import signal
import subprocess
import sys
import tempfile
from dataclasses import replace

import numpy as np

__all__ = ["CompileAhead", "compile_ahead", "compile_controller_kernels", "kernels_cached"]

log = logging.getLogger(__name__)


def kernels_cached() -> bool:
    """True unless numba's cache lacks uvms_pin's kernels: probed with one small controller kernel, which is
    loaded from the cache (or compiled, in 0.1 s, when it is not there). Also True when numba is disabled
    (``NUMBA_DISABLE_JIT=1``: nothing compiles) and when this process has compiled the probe already."""
    from .control.kernels import all_finite_values
    from .plant.kernels import compiled_entry

    if getattr(all_finite_values, "compile", None) is None or all_finite_values.signatures:
        return True
    compiled_entry(all_finite_values, np.zeros(1))
    return sum(all_finite_values.stats.cache_hits.values()) > 0


def compile_controller_kernels(spec) -> int:
    """Compile (or load from the cache) the kernels of every controller of ``spec`` and of its results, and
    none of the plant's.

    Each controller is bound to the layout of the spec's plant built dry (``HydroParams(enabled=False)``: no
    hydrodynamic kernel runs; the layout, and so every kernel argument's type, is that of the wet plant),
    gives its signals, and makes its compiled control loop for a two-step run from the neutral configuration
    (a controller without one compiles on its first update instead); the end-effector positions of two
    configurations compile the results' kernel. Returns how many controllers have a compiled loop.
    """
    import pinocchio as pin

    from .config import build_controllers, build_plant
    from .physics.hydro import HydroParams

    plant = build_plant(replace(spec, hydro=HydroParams(enabled=False)))
    layout = plant.layout
    steps = 2
    q0 = pin.neutral(plant.model)
    refs = (np.tile(q0, (steps + 1, 1)), np.zeros((steps + 1, layout.nv)), np.zeros((steps + 1, layout.nv)))
    sim = spec.simulation
    period = sim.dt if sim.control_period is None else sim.control_period
    loops = 0
    for ctrl in build_controllers(spec).values():
        bound = ctrl.bind(layout)
        state = bound.initial_state()
        bound.signals(state)
        make = getattr(bound, "run_loop", None)
        run = None if make is None else make(state, plant.state(q0), refs, period, steps)
        if run is not None:
            loops += 1
            if period > sim.dt:
                run.hold(1)
    plant.ee_positions(np.tile(q0, (2, 1)))
    return loops


class CompileAhead:
    """A second process compiling a scenario's controller kernels into numba's cache (:func:`compile_ahead`).

    Parameters
    ----------
    spec : RunSpec or sequence of RunSpec
        The scenario, or several (pickled to the second process, which compiles their controllers' kernels
        one scenario after the other).
    timeout : float
        Seconds :meth:`wait` waits at most; then the second process is stopped (its kernels are compiled
        where they are needed).

    Attributes
    ----------
    started : bool
        Whether a second process was started (False: the cache had the kernels, or it could not start).
    """

    def __init__(self, spec, *, timeout: float = 300.0):
        self.specs = tuple(spec) if isinstance(spec, (list, tuple)) else (spec,)
        if not self.specs:
            raise ValueError("compile ahead: give at least one RunSpec")
        self.timeout = float(timeout)
        self.started = False
        self._proc = None
        self._log = None
        self._plant_compiled = None

    def start(self) -> "CompileAhead":
        """Start the second process, unless the cache already has the kernels (:func:`kernels_cached`)."""
        if self._proc is not None or kernels_cached():
            return self
        self._log = tempfile.TemporaryFile()
        env = os.environ.copy()                   # the same numba cache, and this process's import path:
        env["PYTHONPATH"] = os.pathsep.join(p for p in sys.path if p)     # the same uvms_pin, the same kernels
        try:
            self._proc = subprocess.Popen([sys.executable, "-c", "from uvms_pin.ahead import _main; _main()"],
                                          stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, stderr=self._log,
                                          env=env)
            self._proc.stdin.write(pickle.dumps((os.getpid(), self.specs)))
            self._proc.stdin.close()
        except OSError as exc:                    # no second process: the run compiles everything itself
            log.debug("compile ahead: could not start a second process (%s)", exc)
            self._proc = None
            return self
        self.started = True
        return self

    def compile_plant(self, plant, integrator: str | None = None) -> bool:
        """Compile (or load) ``plant``'s stepper kernels in this process: a one-step stepper is built for the
        integrator (default: the first spec's).

        Returns True if a stage kernel was compiled now. False: it came from the cache, so the rest will
        too, or little is left to compile; leaving the block then stops the second process instead of
        waiting for it (this process compiles what it had not finished, no later than without it)."""
        import pinocchio as pin

        from .plant import kernels as K
        from .plant.stepper import compiled_stepper

        def compiled():
            return sum(sum(k.stats.cache_misses.values()) for k in (K.rk4_stage, K.rk4_stage_vehicle, K.euler_stage)
                       if hasattr(k, "stats"))

        integrator = self.specs[0].simulation.integrator if integrator is None else integrator
        before = compiled()
        compiled_stepper(plant, integrator, plant.state(pin.neutral(plant.model)), 1, np.full(plant.layout.nx, np.inf))
        self._plant_compiled = compiled() > before
        return self._plant_compiled

    def wait(self) -> bool:
        """Wait for the second process; True if it finished its work (False: none ran, it failed, or it was
        stopped after ``timeout`` s)."""
        proc = self._proc
        if proc is None:
            return False
        try:
            code = proc.wait(timeout=self.timeout)
        except subprocess.TimeoutExpired:
            self.stop()
            log.warning("compile ahead: the second process took more than %.0f s and was stopped", self.timeout)
            return False
        if code != 0:
            self._log.seek(0)
            tail = self._log.read().decode(errors="replace").strip().splitlines()[-3:]
            log.warning("compile ahead: the second process exited with %s (%s); its kernels compile where they "
                        "are needed", code, " | ".join(tail))
        self._close()
        return code == 0

    def stop(self) -> None:
        """Stop the second process (what it compiled so far stays in the cache)."""
        proc = self._proc
        if proc is not None and proc.poll() is None:
            proc.terminate()
            proc.wait()
        self._close()

    def _close(self) -> None:
        self._proc = None
        if self._log is not None:
            self._log.close()
            self._log = None

    def __enter__(self) -> "CompileAhead":
        return self.start()

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is not None or self._plant_compiled is False:
            self.stop()
        else:
            self.wait()


def compile_ahead(spec, *, timeout: float = 300.0) -> CompileAhead:
    """A :class:`CompileAhead` for ``spec`` (a RunSpec, or a sequence of them), to use as a context manager (it
    starts on entering)."""
    return CompileAhead(spec, timeout=timeout)


def _main() -> None:
    """The second process: read the first one's pid and the pickled specs from stdin, and compile each spec's
    controller kernels; it ends with the first process, however that ends."""
    from .campaign.pool import bind_to_parent

    signal.signal(signal.SIGINT, signal.SIG_IGN)      # the first process stops it (Ctrl-C reaches both)
    parent, specs = pickle.load(sys.stdin.buffer)
    bind_to_parent(parent)
    for spec in specs:
        compile_controller_kernels(spec)
