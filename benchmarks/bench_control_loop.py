"""What the controller update and the simulation loop add to a step of the paper's scenario (microseconds).

    PYTHONPATH=$PWD python benchmarks/bench_control_loop.py [--rounds 7]

For each controller of examples/scenarios/paper.toml (PD, NN, NN-NFTSM; RK4, dt = control
period = 1 ms): the cost of one more step of ``simulate`` (a 5.0 s run minus a 1.0 s run, best of
the rounds, in CPU time of the thread), of the plant's stepper alone on the same plant (``fast.step``, 4 RK4 stages), of the
compiled control step the simulator calls (``run.update``) and of the public ``update_trusted``.
"controller + loop" is the simulate step minus the stepper alone.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

import uvms_pin as up
from uvms_pin.config import build, load_spec
from uvms_pin.control import Measurement
from uvms_pin.plant.stepper import compiled_stepper
from uvms_pin.sim.simulate import DivergenceBounds, TabulatedDisturbance

SCENARIO = Path(__file__).resolve().parents[1] / "examples" / "scenarios" / "paper.toml"


def best(fn, rounds: int, n: int) -> float:
    """Best of ``rounds`` of ``fn()`` divided by ``n`` (microseconds of this thread's CPU time: a busy
    machine's other processes do not count)."""
    out = float("inf")
    for _ in range(rounds):
        t0 = time.thread_time()
        fn()
        out = min(out, time.thread_time() - t0)
    return out / n * 1e6


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=7)
    args = ap.parse_args()
    sc = build(load_spec(SCENARIO))
    plant, ref = sc.plant, sc.reference
    dt, N = 1e-3, 2000
    Qd, Vd, Ad = ref.sample_many(np.arange(N + 1) * dt)
    x0 = plant.state(Qd[0])

    table = TabulatedDisturbance(plant.disturbance, plant.layout.nv, N, dt)
    bounds = DivergenceBounds().vector(plant.layout)
    u = np.zeros(plant.layout.nu)

    def stepper():
        fast = compiled_stepper(plant.replace(disturbance=table), "rk4", x0, N, bounds, table.table)
        step = fast.step
        for k in range(N):
            step(k, dt, u)

    bare = best(stepper, args.rounds, N)
    print(f"stepper alone (4 RK4 stages)        {bare:6.2f} us/step")
    print(f"{'controller':10s} {'simulate step':>14s} {'ctrl + loop':>12s} {'run.update':>11s} {'update_trusted':>15s}")
    for label, ctrl in sc.controllers.items():
        step, fast, slow = measure(sc, ctrl, (Qd, Vd, Ad), x0, args.rounds)
        print(f"{label:10s} {step:11.2f} us {step - bare:9.2f} us {fast:8.2f} us {slow:12.2f} us")


def measure(sc, ctrl, refs, x0, rounds: int):
    """``(simulate step, run.update, update_trusted)`` of one controller (microseconds)."""
    plant, N, dt = sc.plant, refs[0].shape[0] - 1, 1e-3

    def run(duration):
        up.simulate(plant, ctrl, sc.reference, **dict(sc.simulate_kwargs, duration=duration))

    run(0.01)
    step = (best(lambda: run(5.0), rounds, 1) - best(lambda: run(1.0), rounds, 1)) / 4000
    bound = ctrl.bind(plant.layout)
    state = bound.initial_state()
    x = x0.copy()
    make = getattr(bound, "run_loop", None)                 # absent before the compiled loop existed
    loop = make(state, x, refs, dt, N) if make is not None else None
    fast = best(lambda: [loop.update(k) for k in range(N)], rounds, N) if loop is not None else np.nan
    meas = Measurement(x[:3], x[3:6], x[6:])
    rows = list(zip(*refs))
    trusted = bound.update_trusted
    slow = best(lambda: [trusted(0.0, meas, rows[k], state, dt) for k in range(N)], rounds, N)
    return step, fast, slow


if __name__ == "__main__":
    main()
