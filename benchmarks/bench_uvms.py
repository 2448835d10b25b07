"""The floating UVMS's costs side by side in one run: derivative and closed-loop step.

    python benchmarks/bench_uvms.py [--rounds 9]

On the RexROV-class vehicle carrying the paper's arm (nv = 9, 8 lagged thrusters),
medians over interleaved rounds of
- ``pin.crba + pin.nonLinearEffects`` on the floating model (the Pinocchio floor),
- ``Plant.derivative()`` (water on the hull and the arm, thrusters, motors),
- four such derivatives (what one RK4 step needs),
- one closed-loop RKMK4 step of ``simulate`` with station keeping + NN-NFTSM (a long run's time minus a
  short one's, per extra step, so that the set-up of a run, printed apart, cancels),
and the ratios derivative / (crba + nle) (target <= 10) and closed-loop step /
four derivatives (target <= 1.5).
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
import pinocchio as pin

import uvms_pin as up
from uvms_pin.control import StationKeeping, UVMSController
from uvms_pin.reference import UVMSReference
from uvms_pin.vehicle import load_vehicle


def per_call(fn, repeat: int) -> float:
    t0 = time.perf_counter()
    for _ in range(repeat):
        fn()
    return (time.perf_counter() - t0) / repeat * 1e6


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=9)
    ap.add_argument("--repeat", type=int, default=2000)
    ap.add_argument("--duration", type=float, default=1.0, help="simulated seconds of the long closed-loop run")
    args = ap.parse_args()
    robot = up.load_uvms(load_vehicle("rexrov"), up.load_arm(), mount_xyz=(1.2, 0.0, -0.7))
    plant = up.Plant(robot)
    model, data = robot.model, robot.model.createData()
    rng = np.random.default_rng(0)
    q = np.array(pin.integrate(model, pin.neutral(model), rng.uniform(-0.3, 0.3, robot.nv)))
    v = rng.uniform(-0.3, 0.3, robot.nv)
    x = plant.state(q, v, rng.normal(size=plant.layout.nz))
    u = np.concatenate([rng.normal(size=3), rng.uniform(-0.5, 0.5, 8)])
    plant.derivative(0.0, x, u)
    helix = up.Helix(center=(2.4, 0.0, -0.1), radius=0.4, omega=1.0, rise_rate=0.04, duration=args.duration)
    ref = UVMSReference.from_world_helix(robot, helix, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    ctrl = UVMSController(vehicle=StationKeeping(), arm=up.NFTSMController())
    short = 0.05
    up.simulate(plant, ctrl, ref, duration=short)
    up.simulate(plant, ctrl, ref)
    steps = int(round((args.duration - short) / 1e-3))
    setup = []

    def closed_loop():
        """One step's cost: a long run minus a short one (their common set-up cancels), per extra step."""
        t0 = time.perf_counter()
        up.simulate(plant, ctrl, ref, duration=short)
        t1 = time.perf_counter()
        up.simulate(plant, ctrl, ref)
        t2 = time.perf_counter()
        setup.append((t1 - t0) * 1e3 - short / 1e-3 * ((t2 - t1) - (t1 - t0)) / steps * 1e3)
        return ((t2 - t1) - (t1 - t0)) / steps * 1e6

    f = plant.derivative
    rows = {"crba + nle": [], "derivative": [], "4 derivatives": [], "closed-loop step": []}
    for _ in range(args.rounds):
        rows["crba + nle"].append(per_call(lambda: (pin.crba(model, data, q), pin.nonLinearEffects(model, data, q, v)),
                                           args.repeat))
        rows["derivative"].append(per_call(lambda: f(0.0, x, u), args.repeat))
        rows["4 derivatives"].append(per_call(lambda: (f(0.0, x, u), f(0.0, x, u), f(0.0, x, u), f(0.0, x, u)),
                                              args.repeat // 4))
        rows["closed-loop step"].append(closed_loop())
    med = {k: statistics.median(v) for k, v in rows.items()}
    ratio = {k: statistics.median(a / b for a, b in zip(rows[k], rows[base]))
             for k, base in (("derivative", "crba + nle"), ("closed-loop step", "4 derivatives"))}
    print(f"RexROV-class vehicle + 3-link arm (nq = {robot.nq}, nv = {robot.nv}, nz = {plant.layout.nz}), "
          f"medians of {args.rounds} interleaved rounds (us)")
    for k, m in med.items():
        print(f"  {k:<18} {m:9.2f}   (min {min(rows[k]):.2f})")
    print(f"  set-up of a run (binding, nominal models, tables): {statistics.median(setup):.1f} ms")
    print(f"derivative / (crba + nle):        {ratio['derivative']:.2f}  (target <= 10)")
    print(f"closed-loop step / 4 derivatives: {ratio['closed-loop step']:.2f}  (target <= 1.5)")


if __name__ == "__main__":
    main()
