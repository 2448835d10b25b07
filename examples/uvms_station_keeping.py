"""The full UVMS: the paper's arm on a RexROV-class vehicle that station-keeps while the arm tracks the helix.

    python examples/uvms_station_keeping.py               # tables + figures into out/uvms_station_keeping/
    python examples/uvms_station_keeping.py --duration 4  # a shorter run

One Pinocchio model (docs/model.md §8): the vehicle on a free-flyer root with its
hull hydrodynamics (added mass inside the mass matrix, damping, buoyancy) and its
8 thrusters, the paper's 3-link arm under its bow with its strip hydrodynamics and
DC motors. The vehicle holds its set-point with station keeping (§10: PID on the
pose error in the vehicle frame, weight and buoyancy compensated, allocation to
the thrusters); the paper's PD, NN and NN-NFTSM controllers run unchanged on the
arm's joints. A 200 N force along the vehicle's body x pushes it during
[1.7, 1.8) s -- the event the paper reduces to a joint torque.

Prints, per arm controller: the end-effector error in the world frame (what the task
sees) and relative to the vehicle (what the arm controller sees), the vehicle's
largest position and attitude deviation, and the peak thrust. Writes the figures:
vehicle pose deviation, end-effector error, and the joint-space disturbance the
vehicle's motion induces on the arm next to the paper's assumed one.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

import uvms_pin as up
from uvms_pin import report
from uvms_pin.config import uvms_metrics, vehicle_deviation
from uvms_pin.control import StationKeeping, UVMSController
from uvms_pin.disturbance import VehicleWrench, paper_disturbance
from uvms_pin.folders import replacing
from uvms_pin.paper import paper_controllers
from uvms_pin.reference import UVMSReference
from uvms_pin.vehicle import load_vehicle

ROOT = Path(__file__).resolve().parent.parent
#: The arm's base in the vehicle frame (m): under the bow, 0.7 m below the vehicle origin.
MOUNT_XYZ = (1.2, 0.0, -0.7)
#: The paper's helix centre in the arm-base frame (m), placed in the world through the set-point and the mount.
ARM_HELIX_CENTER = (1.2, 0.0, 0.6)


def build(duration: float):
    """Plant, reference, the three UVMS controllers and the vehicle push."""
    robot = up.load_uvms(load_vehicle("rexrov"), up.load_arm(), mount_xyz=MOUNT_XYZ)
    plant = up.Plant(robot)                       # rho = 1025; the set's buoyancy scaled from its own rho, g
    center = tuple(np.add(MOUNT_XYZ, ARM_HELIX_CENTER))
    helix = up.Helix(center=center, radius=0.4, omega=1.0, rise_rate=0.04, duration=duration)
    reference = UVMSReference.from_world_helix(robot, helix, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    controllers = {label: UVMSController(vehicle=StationKeeping(), arm=c, label=label)
                   for label, c in paper_controllers().items()}
    push = VehicleWrench(force=(200.0, 0.0, 0.0), start=1.7, duration=0.1)
    return plant, reference, controllers, push


def ee_relative_error(res, reference):
    """End-effector error (N, 3) relative to the vehicle: the tip in the vehicle frame against the helix
    expressed in the set-point's vehicle frame (m)."""
    out = np.empty((len(res), 3))
    pd = reference.path.position(res.t)
    oMv_d = reference.oMv
    for k, q in enumerate(res.q):
        oMv = pin.XYZQUATToSE3(q[:7])
        out[k] = oMv_d.actInv(pd[k]) - oMv.actInv(res.p[k])
    return out


def induced_disturbance(plant, res, every: int = 5):
    """The joint-space disturbance the vehicle's motion puts on the arm (docs/model.md §10):
    ``M_ab(q) v_b' + n_a(q, v) - n_a(q, [0; q_a'])`` -- what a fixed-base model would need as Delta
    to move the arm the same way (rigid terms, by Pinocchio). Returns times (M,) and (M, n)."""
    model = plant.robot.model
    data = model.createData()
    arm = list(plant.layout.arm_v)
    vdot_b = np.gradient(res.v[:, :6], res.t, axis=0)
    ks = range(0, len(res), every)
    out = []
    for k in ks:
        q, v = res.q[k], res.v[k]
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        v_arm_only = v.copy()
        v_arm_only[:6] = 0.0
        n_full = pin.nonLinearEffects(model, data, q, v).copy()
        n_fixed = pin.nonLinearEffects(model, data, q, v_arm_only).copy()
        out.append(M[np.ix_(arm, range(6))] @ vdot_b[k] + (n_full - n_fixed)[arm])
    return res.t[list(ks)], np.array(out)


def tables(runs, reference, thrusters) -> str:
    mm = 1e3
    header = (["controller"] + [f"MAE {a} (mm)" for a in "xyz"] + [f"RMSE {a} (mm)" for a in "xyz"]
              + [f"rel. RMSE {a} (mm)" for a in "xyz"] + ["max |dp| (mm)", "max angle (mrad)", "peak thrust (N)"])
    rows = []
    for label, r in runs.items():
        rel = ee_relative_error(r, reference)
        veh = uvms_metrics(r, thrusters=thrusters)
        name = label if r.status == "complete" else f"{label} ({r.status} at {r.t[-1]:.3f} s)"
        rows.append([name] + [f"{x * mm:.3f}" for x in up.metrics.mae(r)] + [f"{x * mm:.3f}" for x in up.metrics.rmse(r)]
                    + [f"{x * mm:.3f}" for x in np.sqrt(np.mean(rel ** 2, axis=0))]
                    + [f"{veh['max_position_deviation'] * mm:.2f}", f"{veh['max_attitude_deviation'] * 1e3:.3f}",
                       f"{veh['peak_thrust']:.1f}"])
    return report.format_table(header, rows)


def figures(plant, runs, folder: Path, reference) -> list:
    from uvms_pin.palette import controller_hex
    from uvms_pin.plotting import new_figure, save_figure

    paths = []
    fig = new_figure(9.0, 6.0)
    axs = fig.subplots(2, 1, sharex=True)
    for i, (label, r) in enumerate(runs.items()):
        dp, ang = vehicle_deviation(r)
        axs[0].plot(r.t, dp * 1e3, color=controller_hex(label, i), label=label)
        axs[1].plot(r.t, ang * 1e3, color=controller_hex(label, i), label=label)
    axs[0].set_ylabel("|p_vehicle - p_set| (mm)")
    axs[1].set_ylabel("attitude deviation (mrad)")
    axs[1].set_xlabel("t (s)")
    for ax in axs:
        ax.axvspan(1.7, 1.8, color="0.85", lw=0)
    fig.legend(*axs[0].get_legend_handles_labels(), loc="lower center", ncol=len(runs), frameon=False)
    fig.suptitle("Vehicle pose deviation (200 N along body x during [1.7, 1.8) s)")
    paths.append(save_figure(fig, folder / "vehicle_pose.png"))

    fig = new_figure(9.0, 6.0)
    axs = fig.subplots(2, 1, sharex=True)
    for i, (label, r) in enumerate(runs.items()):
        axs[0].plot(r.t, np.linalg.norm(r.p_d - r.p, axis=1) * 1e3, color=controller_hex(label, i), label=label)
        axs[1].plot(r.t, np.linalg.norm(ee_relative_error(r, reference), axis=1) * 1e3,
                    color=controller_hex(label, i), label=label)
    axs[0].set_ylabel("|e| world frame (mm)")
    axs[1].set_ylabel("|e| relative to vehicle (mm)")
    axs[1].set_xlabel("t (s)")
    for ax in axs:
        ax.set_yscale("log")
    fig.legend(*axs[0].get_legend_handles_labels(), loc="lower center", ncol=len(runs), frameon=False)
    fig.suptitle("End-effector error")
    paths.append(save_figure(fig, folder / "ee_error.png"))

    label = "NN-NFTSM" if "NN-NFTSM" in runs else next(iter(runs))
    t, tau = induced_disturbance(plant, runs[label])
    paper = paper_disturbance(3).sample_many(t)
    fig = new_figure(9.0, 7.0)
    axs = fig.subplots(3, 1, sharex=True)
    for j, ax in enumerate(axs):
        ax.plot(t, tau[:, j], color=controller_hex(label, 2), label=f"induced by the vehicle ({label} run)")
        ax.plot(t, paper[:, j], color="0.2", ls="--", label="the paper's assumed Delta")
        ax.set_ylabel(f"joint{j + 1} (N m)")
    axs[-1].set_xlabel("t (s)")
    fig.legend(*axs[0].get_legend_handles_labels(), loc="lower center", ncol=2, frameon=False)
    fig.suptitle("Joint-space disturbance on the arm: coupled model vs the paper's assumption")
    paths.append(save_figure(fig, folder / "induced_disturbance.png"))
    return paths


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "out" / "uvms_station_keeping")
    ap.add_argument("--duration", type=float, default=10.0, help="s")
    ap.add_argument("--no-figures", action="store_true")
    ap.add_argument("--update-readme", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    plant, reference, controllers, push = build(args.duration)
    print(plant)
    print(f"disturbance: {push.describe()}")
    runs = {}
    for label, ctrl in controllers.items():
        t0 = time.perf_counter()
        runs[label] = up.simulate(plant, ctrl, reference, disturbance=push, on_divergence="return", label=label)
        print(f"  {label:<10} {time.perf_counter() - t0:6.2f} s wall, status {runs[label].status}")
    text = tables(runs, reference, plant.robot.vehicle.thrusters)
    print(text)
    with replacing(args.out) as out:            # a fresh folder, swapped in whole at the end
        report.write_text(out / "table.txt", text + "\n")
        for label, r in runs.items():
            r.save(out / f"{report.file_stem(label, set())}.npz")
        if not args.no_figures:
            for p in figures(plant, runs, out, reference):
                print(f"wrote {args.out / p.name}")
    if args.update_readme:
        readme = ROOT / "README.md"
        text_md = readme.read_text()
        start, end = "<!-- uvms:table:start -->", "<!-- uvms:table:end -->"
        if start in text_md and end in text_md:
            head, rest = text_md.split(start, 1)
            readme.write_text(f"{head}{start}\n```text\n{text}\n```\n{end}{rest.split(end, 1)[1]}")
            print("README.md: UVMS table updated")
    return runs


if __name__ == "__main__":
    main()
