"""``uvms-pin warmup``: compile the kernels a run uses and fill numba's cache, so that the first real run starts fast.

::

    uvms-pin warmup                                 # the paper's scenario and the RexROV UVMS scenario
    uvms-pin warmup my.toml --steps 20              # the kernels of your own scenario

The compiled kernels (plant, hydrodynamics, motors, thrusters, controllers) are
written to numba's cache the first time they run: next to the installed package
(``__pycache__``), or in ``NUMBA_CACHE_DIR`` when that is set. Until then the first run
of a session spends most of its time compiling. ``warmup`` runs each controller of
each scenario for a few steps, then lists every kernel that ran, whether it was
compiled now or loaded from the cache, and the time taken. On an empty cache a
second process compiles the controllers' kernels while this one compiles the
plants' (:mod:`uvms_pin.ahead`), so the two halves take the time of the longer
one. Run it once after installing or upgrading uvms_pin; it changes no result.
"""

from __future__ import annotations

import contextlib
import os
import sys
import time
from dataclasses import replace

from .common import EXIT_OK, add_scenario_args

__all__ = ["add_parser", "command", "compiled_kernels", "warm_up"]


def add_parser(sub) -> None:
    """Register ``warmup``."""
    p = sub.add_parser("warmup", help="compile the kernels and fill the numba cache (once after installing)",
                       description="Run each controller of the scenarios for a few steps, so that numba compiles "
                                   "(or loads from its cache) every kernel a run uses; list them and the time.")
    add_scenario_args(p)
    p.set_defaults(scenario=None)
    p.add_argument("--steps", type=int, default=10, help="steps per controller (default 10)")
    p.set_defaults(func=command)


def compiled_kernels() -> dict:
    """``{"module.function": (signatures compiled now, signatures loaded from the cache)}`` of uvms_pin's kernels.

    Only kernels that ran in this process appear (numba compiles on the first call); a kernel
    compiled inside a cached caller is not listed.
    """
    from numba.core.dispatcher import Dispatcher

    out = {}
    for name, module in list(sys.modules.items()):
        if not (name == "uvms_pin" or name.startswith("uvms_pin.")):
            continue
        for attr, obj in list(vars(module).items()):
            if isinstance(obj, Dispatcher) and obj.__module__ == name and obj.signatures:
                hits = sum(getattr(obj, "_cache_hits", {}).values())
                out[f"{name}.{attr}"] = (len(obj.signatures) - hits, hits)
    return dict(sorted(out.items()))


def warm_up(specs, steps: int = 10, say=print, ahead: bool = True) -> dict:
    """Run every controller of each :class:`~uvms_pin.config.RunSpec` for ``steps`` steps.

    On an empty numba cache (and with ``ahead``) a second process compiles every scenario's controller
    kernels while this one builds the plants and compiles their stepper kernels
    (:class:`~uvms_pin.ahead.CompileAhead`); the runs then load the controllers' kernels from the cache.

    Returns :func:`compiled_kernels`, and in ``say`` the seconds numba spent compiling each kernel in this
    process (a caller's time includes its callees').

    Parameters
    ----------
    specs : iterable of RunSpec
    steps : int
        Steps per controller, >= 1.
    say : callable(str)
        Where the progress lines go (one per scenario).
    ahead : bool
        Compile the controllers' kernels in a second process when the cache lacks them (default True).
    """
    from numba.core import event

    from .. import config
    from ..ahead import CompileAhead
    from ..errors import ParameterError
    from ..sim.simulate import simulate

    if isinstance(steps, bool) or not isinstance(steps, int) or steps < 1:
        raise ParameterError(f"steps = {steps!r}: give a whole number of steps >= 1 (e.g. --steps 10)")
    specs = [replace(spec, simulation=replace(spec.simulation, duration=steps * spec.simulation.dt))
             for spec in specs]
    if not specs:
        return compiled_kernels()
    with event.install_recorder("numba:compile") as recorder:       # numba's own compile events
        built, plant_seconds = [], []
        second = CompileAhead(specs)
        with second if ahead else contextlib.nullcontext():
            for spec in specs:                  # the plants' kernels here, the controllers' in the second process
                t0 = time.perf_counter()
                built.append(config.build(spec))
                if ahead:
                    second.compile_plant(built[-1].plant, spec.simulation.integrator)
                plant_seconds.append(time.perf_counter() - t0)
        if second.started:
            say(f"  the controllers' kernels were compiled in a second process meanwhile "
                f"({sum(plant_seconds):.2f} s for the plants here)")
        for spec, b, t_plant in zip(specs, built, plant_seconds):
            t0 = time.perf_counter()
            for ctrl in b.controllers.values():
                simulate(b.plant, ctrl, b.reference, **b.simulate_kwargs)
            say(f"  {spec.name}: {', '.join(b.controllers)} ({steps} steps each) "
                f"{t_plant + time.perf_counter() - t0:6.2f} s")
    for name, sec in sorted(_compile_seconds(recorder.buffer).items(), key=lambda kv: -kv[1]):
        if sec >= 0.05:
            say(f"  compiling {name}: {sec:.1f} s")
    return compiled_kernels()


def _compile_seconds(events) -> dict:
    """``{"module.function": seconds}`` of uvms_pin's kernels from numba's ``(timestamp, Event)`` records."""
    started, seconds = {}, {}
    for stamp, ev in events:
        f = ev.data["dispatcher"].py_func
        name = f"{f.__module__}.{f.__name__}"
        if not name.startswith("uvms_pin."):
            continue
        if ev.is_start:
            started[name] = stamp
        elif name in started:
            seconds[name] = seconds.get(name, 0.0) + stamp - started.pop(name)
    return seconds


def command(args) -> int:
    """Warm up the scenario given (default: the paper's and the RexROV UVMS scenario) and list the kernels."""
    from .. import config
    from .common import load_spec

    t0 = time.perf_counter()
    if args.scenario is None and args.set:
        args.scenario = "paper"
    specs = [load_spec(args)] if args.scenario is not None else [config.paper_spec(), config.uvms_rexrov_spec()]
    cache = os.environ.get("NUMBA_CACHE_DIR") or "next to the installed package (__pycache__)"
    print(f"warming up {len(specs)} scenario(s); numba cache: {cache}")
    kernels = warm_up(specs, args.steps)
    new = sum(n for n, _ in kernels.values())
    cached = sum(h for _, h in kernels.values())
    print(f"{len(kernels)} kernels ({new} compiled in this process, {cached} loaded from the cache, where a "
          "second process compiles the controllers' kernels when it lacks them):")
    for name, (n, h) in kernels.items():
        print(f"  {name:<58} {'compiled' if n else 'cached'}")
    print(f"done in {time.perf_counter() - t0:.1f} s; the next runs start without compiling")
    return EXIT_OK
