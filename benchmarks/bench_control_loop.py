"""What the controller update and the simulation loop add to a step of the paper's scenario (microseconds).

    PYTHONPATH=$PWD python benchmarks/bench_control_loop.py [--rounds 7]

For each controller of examples/scenarios/paper.toml (PD, NN, NN-NFTSM; RK4, dt = control
period = 1 ms), a ``simulate`` run is timed with its stepper's calls timed apart: "outside the
stepper" is the rest per extra step (a 3 s run minus a 1 s run, best of the rounds, less the
timer's own cost), i.e. the controller update, the loop and the per-row work before and after it.
"stepper" is the stepper's ``fast.step`` per step in the same runs; "run.update" is the compiled
control step the simulator calls and "update_trusted" the public update, each timed alone.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

import uvms_pin.sim.simulate as sim
from uvms_pin.config import build, load_spec
from uvms_pin.control import Measurement

SCENARIO = Path(__file__).resolve().parents[1] / "examples" / "scenarios" / "paper.toml"
clock = time.perf_counter


class StepTimer:
    """Replaces ``simulate``'s stepper factory: each ``fast.step`` call is timed into ``spent``."""

    def __init__(self):
        self.spent = 0.0
        self.factory = sim.compiled_stepper

    def __call__(self, *args, **kwargs):
        fast = self.factory(*args, **kwargs)
        step = fast.step

        def timed(k, dt, u):
            t0 = clock()
            st = step(k, dt, u)
            self.spent += clock() - t0
            return st

        fast.step = timed
        return fast


def best(fn, rounds: int, n: int = 1) -> float:
    out = float("inf")
    for _ in range(rounds):
        t0 = clock()
        fn()
        out = min(out, clock() - t0)
    return out / n * 1e6


def timer_cost(timer: StepTimer) -> float:
    """Microseconds the timing wrapper itself adds per step."""
    def nop(k, dt, u):
        return 0

    def wrapped(k, dt, u):
        t0 = clock()
        st = nop(k, dt, u)
        timer.spent += clock() - t0
        return st

    n = 200000
    with_timer = best(lambda: [wrapped(k, 0.0, None) for k in range(n)], 5, n)
    plain = best(lambda: [nop(k, 0.0, None) for k in range(n)], 5, n)
    return with_timer - plain


def outside_the_stepper(sc, ctrl, timer: StepTimer, rounds: int):
    """``(outside the stepper, stepper)`` per extra step (microseconds) of simulate runs of ``ctrl``."""
    def run(duration):
        best_rest, best_step = float("inf"), float("inf")
        for _ in range(rounds):
            timer.spent = 0.0
            t0 = clock()
            sim.simulate(sc.plant, ctrl, sc.reference, **dict(sc.simulate_kwargs, duration=duration))
            total = clock() - t0
            best_rest, best_step = min(best_rest, total - timer.spent), min(best_step, timer.spent)
        return best_rest, best_step

    run(0.01)
    (r3, s3), (r1, s1) = run(3.0), run(1.0)
    return (r3 - r1) / 2000 * 1e6, (s3 - s1) / 2000 * 1e6


def alone(sc, ctrl, rounds: int, N: int = 2000):
    """``(run.update, update_trusted)`` per call (microseconds), timed alone."""
    dt = 1e-3
    refs = sc.reference.sample_many(np.arange(N + 1) * dt)
    bound = ctrl.bind(sc.plant.layout)
    state = bound.initial_state()
    x = sc.plant.state(refs[0][0]).copy()
    make = getattr(bound, "run_loop", None)                 # absent before the compiled loop existed
    loop = make(state, x, refs, dt, N) if make is not None else None
    fast = best(lambda: [loop.update(k) for k in range(N)], rounds, N) if loop is not None else np.nan
    meas = Measurement(x[:3], x[3:6], x[6:])
    rows = list(zip(*refs))
    trusted = bound.update_trusted
    slow = best(lambda: [trusted(0.0, meas, rows[k], state, dt) for k in range(N)], rounds, N)
    return fast, slow


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=7)
    args = ap.parse_args()
    sc = build(load_spec(SCENARIO))
    timer = StepTimer()
    sim.compiled_stepper = timer
    wrapper = timer_cost(timer)
    print(f"{'controller':10s} {'outside the stepper':>20s} {'stepper':>9s} {'run.update':>11s} {'update_trusted':>15s}")
    for label, ctrl in sc.controllers.items():
        rest, step = outside_the_stepper(sc, ctrl, timer, args.rounds)
        fast, slow = alone(sc, ctrl, args.rounds)
        print(f"{label:10s} {rest - wrapper:17.2f} us {step:6.2f} us {fast:8.2f} us {slow:12.2f} us")


if __name__ == "__main__":
    main()
