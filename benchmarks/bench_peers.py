"""uvms_pin beside MuJoCo on the same robots: cost per closed-loop step, in one run, interleaved.

    pip install -e ".[bench]"          # mujoco
    python benchmarks/bench_peers.py [--rounds 20] [--duration 2.0] [--quick] [--no-cold]

Each round runs every contender twice, over ``--duration`` simulated seconds and over a quarter of it, at
the scenario's dt (1 ms): its cost per step is the difference of the two wall times over the difference
of their step counts. What a run costs once, whatever its length (a ``simulate`` call's set-up: binding the
controller, the disturbance and reference tables; a MuJoCo loop's reset), falls out of the difference and is
printed apart (the intercept); what grows with the steps (the loop, and ``simulate`` building its Results)
stays in. The table gives the median and the minimum over the rounds (us per step).

Fixed arm (the packaged URDF of the paper, MuJoCo's own URDF import):
- MuJoCo Euler / RK4 (mjINT_RK4) stepped by a Python PD loop (``qfrc_applied`` from a numpy PD law),
  and ``mujoco.rollout`` (RK4 in C, the forces of the PD loop replayed open loop);
- uvms_pin's rigid loop: no water, direct torque, PD, RK4 (``simulate``);
- uvms_pin's full loop per controller: examples/scenarios/paper.toml (water, DC motors, PD / NN / NN-NFTSM);
  for NN-NFTSM also its loop alone (``simulate``'s own timer around the loop, ``Results.meta["wall_time"]``);
- the stepper alone: the run's four compiled RK4 stages with their Pinocchio calls, replayed with the inputs
  the NN-NFTSM run applied (the same states to the bit); what the loop costs beyond it is the controller and
  the loop, printed as a ratio to it (the derivatives the loop uses), and so is what the whole ``simulate``
  call costs beyond it (the loop and the Results it builds);
- the Pinocchio floor: 4 x (crba + nonLinearEffects) per step, and 4 calls of the public
  ``Plant.derivative`` per step.
Floating UVMS (examples/scenarios/uvms_rexrov.toml: RexROV-class vehicle + the arm, station keeping +
NN-NFTSM) beside MuJoCo with a free joint + the arm, written from the same Pinocchio model's inertias,
stepped by a Python PD loop on all nine coordinates.

MuJoCo has no water and no motors: its loop is the rigid body alone (contacts and limits off).
Last, the first-run cost: a subprocess importing uvms_pin and running a short paper comparison
with an empty numba cache (NUMBA_CACHE_DIR in a fresh temporary folder), then again with that cache.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

import uvms_pin as up
from uvms_pin.config import build, load_spec

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _peers_mjcf import arm_from_urdf, check_same_dynamics, floating_model

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ROOT / "examples" / "scenarios"
NOTE = "MuJoCo: no water, no motors (the rigid body driven by joint forces); contacts and limits off"
STEPPER = "stepper alone: 4 compiled stages (replay)"


LOOP = " (its loop alone)"


def timed(fn) -> tuple[float, float | None]:
    """Wall seconds of ``fn()`` (a ``fn`` that returns a float gives its own timed seconds) and, for a
    :class:`SimRun`, the seconds of ``simulate``'s loop in that call (else None)."""
    t0 = time.perf_counter()
    spent = fn()
    wall = spent if isinstance(spent, float) else time.perf_counter() - t0
    return wall, getattr(fn, "loop", None)


class SimRun:
    """A ``simulate`` call of one contender; with ``loop=True`` it keeps the seconds its loop took
    (``Results.meta["wall_time"]``, ``simulate``'s own timer around the loop) in ``loop``."""

    def __init__(self, plant, ctrl, ref, kw, loop: bool = False):
        self.call = lambda: up.simulate(plant, ctrl, ref, **kw)
        self.call()                                            # compile / warm
        self.keep = loop
        self.loop = None

    def __call__(self):
        res = self.call()
        if self.keep:
            self.loop = res.meta["wall_time"]


# ---------------------------------------------------------------------------------------------- MuJoCo
def mujoco_pd_loop(mj_model, qpos0, targets, gains, bias, steps, record=None):
    """A Python loop: per step ``qfrc_applied = bias + Kp e + Kd (v_d - v)``, then ``mj_step``.

    ``targets(k, qpos)`` gives ``(e, v_d)`` at step k; ``record`` (steps, nv), if given, keeps the forces.
    """
    import mujoco

    data = mujoco.MjData(mj_model)
    Kp, Kd = gains

    def run():
        mujoco.mj_resetData(mj_model, data)
        data.qpos[:] = qpos0
        qpos, qvel, f = data.qpos, data.qvel, data.qfrc_applied
        for k in range(steps):
            e, v_d = targets(k, qpos)
            f[:] = bias + Kp * e + Kd * (v_d - qvel)
            if record is not None:
                record[k] = f
            mujoco.mj_step(mj_model, data)
        if not np.all(np.isfinite(qpos)):
            raise RuntimeError("the MuJoCo PD loop diverged")

    return run


def mujoco_rollout(mj_model, qpos0, forces):
    """``mujoco.rollout`` (in C) of the recorded forces from ``qpos0`` at rest."""
    import mujoco
    from mujoco import rollout

    data = mujoco.MjData(mj_model)
    data.qpos[:] = qpos0
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state0 = np.empty(mujoco.mj_stateSize(mj_model, spec))
    mujoco.mj_getState(mj_model, data, state0, spec)
    control = forces[None]
    out = np.empty((1, len(forces), state0.size))
    ctrl_spec = int(mujoco.mjtState.mjSTATE_QFRC_APPLIED)
    return lambda: rollout.rollout(mj_model, data, state0[None], control, control_spec=ctrl_spec, state=out)


def mujoco_contenders(make_model, qpos0, targets, gains, bias, steps) -> dict:
    """Euler and RK4 with the Python PD loop, and the rollout of the RK4 loop's forces."""
    forces = np.zeros((steps, len(bias)))
    mujoco_pd_loop(make_model("rk4"), qpos0, targets, gains, bias, steps, record=forces)()
    return {f"MuJoCo {name} + Python PD": mujoco_pd_loop(make_model(i), qpos0, targets, gains, bias, steps)
            for i, name in (("euler", "Euler"), ("rk4", "RK4"))} | {
        "mujoco.rollout RK4 (C)": mujoco_rollout(make_model("rk4"), qpos0, forces)}


# --------------------------------------------------------------------------------------------- uvms_pin
def stepper_replay(plant, ctrl, ref, kw):
    """The stepper's work alone in a closed-loop run: ``simulate``'s own stepper for the run (its factory
    arguments recorded from one call), replayed with the inputs the run applied. The replay's states equal
    the run's to the bit (checked), so its time is that of the four compiled stages with their Pinocchio
    calls, per step; what the full loop costs beyond it is the controller and the loop."""
    import uvms_pin.sim.simulate as sim

    factory, made = sim.compiled_stepper, []

    def recording(*args):
        made.append(args)
        return factory(*args)

    sim.compiled_stepper = recording
    try:
        res = up.simulate(plant, ctrl, ref, **kw)
    finally:
        sim.compiled_stepper = factory
    args = made[0]
    U, dt, steps = np.ascontiguousarray(res.u), kw["dt"], len(res.t) - 1

    rows = list(U)                          # row views made once: the loop hands the stepper one array too

    def replay():
        fast = factory(*args)
        t0 = time.perf_counter()
        step = fast.step
        for k in range(steps):
            step(k, dt, rows[k])
        spent = time.perf_counter() - t0
        replay.X = fast.X
        return spent

    replay()
    X = np.hstack([res.q, res.v, res.z])
    if not np.array_equal(replay.X, X):
        raise RuntimeError("the stepper's replay does not reproduce the run's states")
    return replay


def floor_and_derivatives(plant, res) -> dict:
    """4 x (crba + nonLinearEffects) and 4 x the loop's derivative per step, on the states of ``res``.

    The derivative gets the recorded disturbance ``res.delta`` as its extra input (the plant's own profile
    removed), as ``simulate`` gives it a precomputed table.
    """
    model, data = plant.robot.model, plant.robot.model.createData()
    Q, V = np.ascontiguousarray(res.q), np.ascontiguousarray(res.v)
    X = np.ascontiguousarray(np.hstack([res.q, res.v, res.z]))
    U, T, D = np.ascontiguousarray(res.u), res.t, np.ascontiguousarray(res.delta)
    bare = plant.replace(disturbance=None)                  # the disturbance as the loop has it: a table
    f = getattr(bare, "derivative_unchecked", bare.derivative)        # what the integrator's stages call
    n = len(T) - 1

    def floor():
        for k in range(n):
            q, v = Q[k], V[k]
            for _ in range(4):
                pin.crba(model, data, q)
                pin.nonLinearEffects(model, data, q, v)

    def four():
        for k in range(n):
            x, u, t, d = X[k], U[k], T[k], D[k]
            f(t, x, u, d), f(t, x, u, d), f(t, x, u, d), f(t, x, u, d)

    return {"Pinocchio floor 4 x (crba + nle)": floor, "4 Plant.derivative calls": four}


def arm_contenders(duration: float) -> tuple[dict, dict, int]:
    spec = load_spec(SCENARIOS / "paper.toml")
    built = build(spec)
    kw = {**built.simulate_kwargs, "duration": duration}
    dt = kw["dt"]
    steps = int(round(duration / dt))
    ref = built.reference
    Qd, Vd, _ = ref.sample_many(np.arange(steps + 1) * dt)
    arm = up.load_arm()
    rigid = up.Plant(arm, actuation=up.DirectTorque(), hydro=up.HydroParams.dry())
    ctrl_rigid = up.PDController(Kp=300.0, Kd=300.0)
    c = {"uvms_pin rigid: dry, torque, PD": SimRun(rigid, ctrl_rigid, ref, {"duration": duration, "dt": dt})}
    for label, ctrl in built.controllers.items():
        c[f"uvms_pin full loop: {label}"] = SimRun(built.plant, ctrl, ref, kw, loop=label == "NN-NFTSM")
    res = up.simulate(built.plant, built.controllers["NN-NFTSM"], ref, **kw)
    extra = {STEPPER: stepper_replay(built.plant, built.controllers["NN-NFTSM"], ref, kw),
             **floor_and_derivatives(built.plant, res)}
    gains = (np.full(3, 300.0), np.full(3, 300.0))
    mj = mujoco_contenders(lambda i: arm_from_urdf(up.default_urdf_path(), dt, i), Qd[0],
                           lambda k, q: (Qd[k] - q, Vd[k]), gains, np.zeros(3), steps)
    dM, dB = check_same_dynamics(arm_from_urdf(up.default_urdf_path(), dt), arm.model)
    info = {"title": f"Fixed 3-link arm (packaged URDF), RK4 unless named, dt = {dt * 1e3:g} ms, {duration:g} s runs",
            "check": f"MuJoCo's URDF import vs Pinocchio: |dM| <= {dM:.1e}, |d bias| <= {dB:.1e}",
            "base": "MuJoCo RK4 + Python PD", "loop": "uvms_pin full loop: NN-NFTSM"}
    return {**mj, **c, **extra}, info, steps


def uvms_contenders(duration: float) -> tuple[dict, dict, int]:
    spec = load_spec(SCENARIOS / "uvms_rexrov.toml")
    built = build(spec, controllers=["NN-NFTSM"])
    kw = {**built.simulate_kwargs, "duration": duration}
    dt = kw["dt"]
    steps = int(round(duration / dt))
    plant, ref = built.plant, built.reference
    c = {"uvms_pin UVMS: station keeping + NN-NFTSM": SimRun(plant, built.controllers["NN-NFTSM"], ref, kw, loop=True)}
    res = up.simulate(plant, built.controllers["NN-NFTSM"], ref, **kw)
    extra = {STEPPER: stepper_replay(plant, built.controllers["NN-NFTSM"], ref, kw), **floor_and_derivatives(plant, res)}
    model = plant.robot.model
    Qd, Vd, _ = ref.sample_many(np.arange(steps + 1) * dt)
    qpos0 = np.concatenate([Qd[0, :3], [1.0, 0.0, 0.0, 0.0], Qd[0, 7:]])
    M = pin.crba(model, model.createData(), pin.neutral(model))
    omega = 0.8                                                 # the station keeping's bandwidth (rad/s)
    Kp = np.concatenate([np.diag(M)[:6] * omega ** 2, np.full(3, 300.0)])
    Kd = np.concatenate([np.diag(M)[:6] * 2 * omega, np.full(3, 300.0)])
    bias = pin.computeGeneralizedGravity(model, model.createData(), pin.neutral(model))   # a constant "buoyancy"
    p_d, Qa, Va = Qd[0, :3].copy(), Qd[:, 7:], np.hstack([np.zeros((steps + 1, 6)), Vd[:, 6:]])
    e = np.zeros(9)

    def targets(k, qpos):                                       # set-point pose, then the arm's references
        e[:3] = p_d - qpos[:3]
        e[3:6] = -2.0 * np.copysign(1.0, qpos[3]) * qpos[4:7]   # small-angle attitude error, body axes
        e[6:] = Qa[k] - qpos[7:]
        return e, Va[k]

    mj = mujoco_contenders(lambda i: floating_model(model, dt, i), qpos0, targets, (Kp, Kd), bias, steps)
    dM, dB = check_same_dynamics(floating_model(model, dt), model)
    info = {"title": f"Floating UVMS (RexROV-class vehicle + arm, nv = {model.nv}), RK4/RKMK4, dt = {dt * 1e3:g} ms, "
                     f"{duration:g} s runs",
            "check": f"MuJoCo free joint + arm (MJCF from Pinocchio's inertias) vs Pinocchio: |dM| <= {dM:.1e}, "
                     f"|d gravity| <= {dB:.1e}",
            "base": "MuJoCo RK4 + Python PD", "loop": "uvms_pin UVMS: station keeping + NN-NFTSM"}
    return {**mj, **c, **extra}, info, steps


# ---------------------------------------------------------------------------------------------- rounds
def interleaved(long: dict, short: dict, n_long: int, n_short: int, rounds: int) -> tuple[dict, dict]:
    """``({name: [us per step, one per round]}, {name: [ms a run, one per round]})``.

    Each round runs every contender once in a rotated order, each time its long run then its short one
    (the short run after the long: a run's cold start, if any, counts against its steps, never for them).
    The cost per step is ``(T_long - T_short) / (n_long - n_short)``; what a run costs once is the
    intercept ``T_short - n_short * per step``. A :class:`SimRun` with ``loop`` also gives the row
    ``name + LOOP`` from the seconds of its loop alone.
    """
    times, fixed = {}, {}
    names = list(long)
    dn = n_long - n_short
    for r in range(rounds):
        for name in names[r % len(names):] + names[:r % len(names)]:
            (a, la), (b, lb) = timed(long[name]), timed(short[name])
            step = (a - b) / dn
            times.setdefault(name, []).append(step * 1e6)
            fixed.setdefault(name, []).append((b - n_short * step) * 1e3)
            if la is not None:
                times.setdefault(name + LOOP, []).append((la - lb) / dn * 1e6)
    order = [k for name in names for k in (name, name + LOOP) if k in times]
    return {k: times[k] for k in order}, fixed


def paired(times: dict, name: str, base: str) -> float:
    """Median over the rounds of ``name / base`` measured in the same round (steadier than a ratio of medians)."""
    return statistics.median(a / b for a, b in zip(times[name], times[base]))


def print_table(measured: tuple[dict, dict], info: dict, rounds: int, durations: tuple[float, float]) -> None:
    times, fixed = measured
    base = info["base"]
    print(f"\n{info['title']}; median and minimum of {rounds} interleaved rounds, per step of a "
          f"{durations[0]:g} s run beyond a {durations[1]:g} s one")
    print(f"  {info['check']}")
    print(f"  {NOTE}")
    print(f"  {'':<58} {'median us':>10} {'min us':>8}   x {base} (median of the rounds' ratios; min / min)")
    for k, v in times.items():
        print(f"  {k:<58} {statistics.median(v):10.2f} {min(v):8.2f}   {paired(times, k, base):6.2f}; "
              f"{min(v) / min(times[base]):6.2f}")
    loop, floor = info["loop"], "Pinocchio floor 4 x (crba + nle)"
    r_call, r_loop = paired(times, loop, STEPPER), paired(times, loop + LOOP, STEPPER)
    print(f"  {loop}: {paired(times, loop, base):.2f} x {base}, {paired(times, loop, floor):.1f} x the Pinocchio "
          f"floor; a simulate() call's set-up (what it costs once, the intercept) {statistics.median(fixed[loop]):.2f} "
          "ms")
    print(f"  the controller and the loop: {r_loop - 1:.2f} x the four derivatives the loop uses (its loop alone "
          f"{r_loop:.2f} x the stepper's four stages); with the Results that simulate() builds: {r_call - 1:.2f} x")


def cold_start(seconds: float) -> tuple[float, float]:
    """Wall time of a subprocess running a short paper comparison: empty numba cache, then that cache filled."""
    code = f"import uvms_pin.paper as p; p.run_paper(duration={seconds!r})"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    out = []
    with tempfile.TemporaryDirectory() as cache:
        env["NUMBA_CACHE_DIR"] = cache
        for _ in range(2):
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-c", code], env=env, check=True)
            out.append(time.perf_counter() - t0)
    return out[0], out[1]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=20, help="interleaved rounds (default 20)")
    ap.add_argument("--duration", type=float, default=2.0,
                    help="simulated seconds of the long run, a multiple of 4 ms (default 2.0; the short run: a quarter)")
    ap.add_argument("--quick", action="store_true", help="3 rounds of 0.1 s runs, no cold start (a smoke test)")
    ap.add_argument("--no-cold", action="store_true", help="skip the first-run (empty numba cache) measurement")
    ap.add_argument("--no-uvms", action="store_true", help="skip the floating UVMS")
    args = ap.parse_args(argv)
    try:
        import mujoco
    except ImportError:
        print("bench_peers needs MuJoCo: pip install -e '.[bench]'  (or: pip install 'mujoco>=3.1')")
        return 2
    if args.quick:
        args.rounds, args.duration, args.no_cold = 3, 0.1, True
    print(f"uvms_pin {up.__version__}, pinocchio {pin.__version__}, mujoco {mujoco.__version__}, "
          f"python {sys.version.split()[0]}, {os.cpu_count()} cpus")
    for make in (arm_contenders,) + (() if args.no_uvms else (uvms_contenders,)):
        long, info, n_long = make(args.duration)
        short, _, n_short = make(args.duration / 4)
        print_table(interleaved(long, short, n_long, n_short, args.rounds), info, args.rounds,
                    (args.duration, args.duration / 4))
    if not args.no_cold:
        cold, warm = cold_start(0.05)
        print(f"\nFirst run (a subprocess: import uvms_pin, the paper's three controllers over 0.05 s): "
              f"empty numba cache {cold:.1f} s, filled cache {warm:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
