"""Any serial arm: a UR5 (from example-robot-data) in a 0.3 m/s current, tracking a small helix.

    pip install -e '.[robots]' && python examples/ur5_in_current.py

The UR5's collision geometry is meshes, so each moving link gets a hydrodynamic
cylinder by name. Joint references come from the damped-Newton inverse
kinematics (the closed form is for the 3-link arm only). The controllers'
nominal model is the UR5 in air, loaded separately.
"""

from __future__ import annotations

import math

import numpy as np

import uvms_pin as up
from uvms_pin import metrics

# Hydrodynamic cylinders for the UR5's mesh links (lengths and diameters in m, placed in each link frame).
CYLINDERS = {
    "shoulder_link": up.Cylinder(0.15, 0.12),
    "upper_arm_link": up.Cylinder(0.425, 0.11, xyz=(0.0, 0.0, 0.2125)),
    "forearm_link": up.Cylinder(0.392, 0.09, xyz=(0.0, 0.0, 0.196)),
    "wrist_1_link": up.Cylinder(0.12, 0.08, rpy=(math.pi / 2, 0.0, 0.0)),
    "wrist_2_link": up.Cylinder(0.12, 0.08),
    "wrist_3_link": up.Cylinder(0.08, 0.08, rpy=(math.pi / 2, 0.0, 0.0)),
}


def main() -> dict:
    urdf = up.example_robot_urdf("ur5")
    arm = up.load_arm(urdf, cylinders=CYLINDERS)
    water = up.HydroParams(current=up.UniformCurrent((0.3, 0.0, 0.0)))
    plant = up.Plant(arm, hydro=water, disturbance=up.Pulse(20.0, start=1.0, duration=0.1, n=arm.n))
    print(plant)

    helix = up.Helix(center=(0.45, 0.1, 0.35), radius=0.1, omega=1.0, rise_rate=0.02, duration=4.0)
    q_init = np.array([0.0, -1.2, 1.6, -1.9, -1.57, 0.0])          # elbow up, tool down
    ref = up.JointReference(arm, helix, method="newton", q_init=q_init, check_limits=False)

    nominal = up.RigidNominal(up.load_arm(urdf, cylinders=CYLINDERS))   # the controller's own model
    rbf = up.RBFLayer.grid(2 * arm.n)
    controllers = {
        "PD": up.PDController(Kp=100, Kd=10, n=arm.n),   # Table I 300/300 drives the light wrist unstable
        "NN": up.NNController(nominal=nominal, rbf1=rbf, rbf2=rbf),
        "NN-NFTSM": up.NFTSMController(nominal=nominal, rbf1=rbf, rbf2=rbf),
    }
    runs = up.compare(plant, controllers, ref, on_divergence="return")
    print(metrics.comparison_table(runs))
    return runs


if __name__ == "__main__":
    main()
