"""The packaged Reach Alpha 5 (urdf/reach_alpha5.urdf) against the manufacturer's published numbers.

Source of every number here: Reach Robotics, "Reach Alpha MKII - Kinematic and Dynamic Properties", V7, Aug 2022
(Table 1 DH parameters, Table 2 masses, Table 3 volumes), as named in the URDF's header.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import uvms_pin as up
from uvms_pin.config import Scenario
from uvms_pin.model.files import reach_alpha5_urdf

ROOT = Path(__file__).resolve().parent.parent
SCENARIO = ROOT / "examples" / "scenarios" / "uvms_bluerov2_alpha5.toml"

JOINTS = ("axis_e", "axis_d", "axis_c", "axis_b")
#: Table 2: link masses (kg); link 0 is the base module fixed to the mount, link 4 includes the closed jaws.
MASSES = (0.234, 0.161, 0.38, 0.142, 0.355)
#: Table 3: displaced volumes of the moving links 1-4 (L).
VOLUMES = (0.032, 0.218, 0.032, 0.134)
#: Joint position limits (rad), Robotic-Decision-Making-Lab/reach joint_limits.yaml (axis_d: true lower limit 0).
LIMITS = ((0.0, 6.10), (0.0, 3.49), (0.0, 3.22), (0.0, 3.22))
#: Table 1 (mm): theta_c = atan(40 / 145.3), a1 = sqrt(40^2 + 145.3^2), d0, a0, a2, d3.
THETA_C = np.arctan2(40.0, 145.3)
A1 = np.hypot(40.0, 145.3)
D0, A0, A2, D3 = 46.2, 20.0, 20.0, -180.0


def dh_tip(q) -> np.ndarray:
    """The jaw tip (mm) in the URDF's base frame (DH frame {0}), from Table 1 by hand (standard DH)."""
    rows = [(D0, q[0] + np.pi, A0, np.pi / 2), (0.0, q[1] + THETA_C - np.pi / 2, A1, np.pi),
            (0.0, q[2] + THETA_C - np.pi / 2, A2, -np.pi / 2), (D3, q[3] + np.pi / 2, 0.0, np.pi / 2)]
    T = np.eye(4)
    for d, th, a, al in rows:
        ct, st, ca, sa = np.cos(th), np.sin(th), np.cos(al), np.sin(al)
        T = T @ np.array([[ct, -st * ca, st * sa, a * ct], [st, ct * ca, -ct * sa, a * st], [0, sa, ca, d],
                          [0, 0, 0, 1.0]])
    return T[:3, 3]                                         # the base link is DH frame {0}


@pytest.fixture(scope="module")
def alpha():
    return up.load_robot(reach_alpha5_urdf())


def test_four_revolute_joints_the_jaw_tip_and_a_cylinder_per_moving_link(alpha):
    assert alpha.joint_names == JOINTS and alpha.nq == alpha.nv == 4
    assert set(alpha.joint_kinds) == {"revolute"}
    assert alpha.ee_frame == "alpha_ee"                        # the default rule picks the jaw tip
    assert alpha.missing_geometry == () and len(alpha.cylinders) == 4
    assert all(c.diameter == pytest.approx(0.04, abs=1e-12) for c in alpha.cylinders)


def test_masses_are_the_published_masses(alpha):
    assert np.allclose(alpha.link_masses, MASSES[1:], atol=1e-12)
    assert alpha.link_masses.sum() == pytest.approx(1.038, abs=1e-9)                    # what moves
    assert alpha.link_masses.sum() + alpha.model.inertias[0].mass == pytest.approx(sum(MASSES), abs=1e-9)
    assert sum(MASSES) == pytest.approx(1.272, abs=1e-12)


def test_cylinder_volumes_are_the_published_displaced_volumes(alpha):
    vol = [np.pi * (c.diameter / 2) ** 2 * c.length * 1e3 for c in alpha.cylinders]   # L
    assert np.allclose(vol, VOLUMES, atol=1e-6)


def test_joint_limits_as_published(alpha):
    lo, hi = alpha.model.lowerPositionLimit, alpha.model.upperPositionLimit
    assert np.allclose(np.c_[lo, hi], LIMITS, atol=1e-12)
    assert np.allclose(alpha.model.effortLimit, 9.0) and np.allclose(alpha.model.velocityLimit, 0.5)


def test_tip_is_the_dh_tip_at_zero_and_anywhere(alpha):
    assert np.allclose(dh_tip(np.zeros(4)), (-80.0, 0.0, 80.9), atol=1e-9)          # by hand: q = 0 folds the arm
    assert np.allclose(alpha.ee_position(np.zeros(4)) * 1e3, (-80.0, 0.0, 80.9), atol=1e-3)   # within 1 um
    rng = np.random.default_rng(5)
    for q in rng.uniform(np.array(LIMITS)[:, 0], np.array(LIMITS)[:, 1], size=(20, 4)):
        assert np.allclose(alpha.ee_position(q) * 1e3, dh_tip(q), atol=1e-6)


def test_reach_is_the_published_outer_workspace(alpha):
    """Outer limit (section 1.2): (sqrt(x^2 + y^2) - a0)^2 + (z - d0)^2 <= (a1 + sqrt(d3^2 + a2^2))^2."""
    R_out = A1 + np.hypot(D3, A2)
    assert R_out == pytest.approx(331.81, abs=0.01)

    def shoulder_distance(q):
        x, y, z = alpha.ee_position(q) * 1e3
        return np.hypot(np.hypot(x, y) - A0, z - D0)

    rng = np.random.default_rng(6)
    Q = rng.uniform(np.array(LIMITS)[:, 0], np.array(LIMITS)[:, 1], size=(50, 4))
    assert max(shoulder_distance(q) for q in Q) <= R_out + 1e-9
    stretched = max(shoulder_distance(np.array([0.5, 1.0, c, 0.0])) for c in np.linspace(0.0, 3.22, 3221))
    assert stretched == pytest.approx(R_out, abs=1.0)                                # reached within 1 mm


def test_alpha_on_the_bluerov2_heavy(alpha):
    uvms = up.load_uvms(up.load_vehicle("bluerov2_heavy"), alpha, mount_xyz=(0.2, 0.0, -0.15),
                        mount_rpy=(np.pi, 0.0, 0.0))
    assert (uvms.nq, uvms.nv) == (11, 10) and uvms.arm_joint_names == JOINTS
    rng = np.random.default_rng(7)
    for _ in range(3):
        q = uvms.neutral()
        q[7:] = rng.uniform(np.array(LIMITS)[:, 0], np.array(LIMITS)[:, 1])
        M = uvms.mass_matrix(q)
        assert np.allclose(M, M.T, atol=1e-14)
        assert np.linalg.eigvalsh(M).min() > 1e-5                                    # the wrist roll: 6e-5 kg m^2
        assert M[0, 0] == pytest.approx(13.5 + sum(MASSES), abs=1e-9)               # vehicle + whole arm


def test_scenario_runs_one_second():
    text = SCENARIO.read_text()
    assert "rho = 1025" in text and "2.3 N buoyant" in text          # the water and the vehicle's trim are stated
    sc = Scenario.from_toml(SCENARIO).with_overrides({"simulation.duration": 1.0}).select(["NN-NFTSM"])
    assert sc.n == 4 and sc.get("vehicle.name") == "bluerov2_heavy"
    res = sc.run()["NN-NFTSM"]
    assert res.status == "complete"
    assert res.t[-1] == pytest.approx(1.0, abs=1e-9)
