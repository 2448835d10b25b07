"""Shared fixtures. Every random generator is seeded."""

import numpy as np
import pytest

import uvms_pin as up


@pytest.fixture(scope="session")
def arm():
    return up.load_arm()


@pytest.fixture(scope="session")
def runs(arm):
    """Stand-in comparison runs (PD, NN, NN-NFTSM) for the viewer tests, see tests/_browser.py."""
    from _browser import standin_runs

    return standin_runs(arm)


@pytest.fixture(scope="session")
def plant(arm):
    return up.Plant(arm)


@pytest.fixture
def rng():
    return np.random.default_rng(20261214)


UR5_CYLINDERS = {
    # link: (length, diameter, xyz, rpy) roughly following the UR5 collision meshes
    "shoulder_link": up.Cylinder(0.15, 0.12, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)),
    "upper_arm_link": up.Cylinder(0.425, 0.11, (0.0, 0.0, 0.2125), (0.0, 0.0, 0.0)),
    "forearm_link": up.Cylinder(0.392, 0.09, (0.0, 0.0, 0.196), (0.0, 0.0, 0.0)),
    "wrist_1_link": up.Cylinder(0.12, 0.08, (0.0, 0.0, 0.0), (1.5707963267948966, 0.0, 0.0)),
    "wrist_2_link": up.Cylinder(0.12, 0.08, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)),
    "wrist_3_link": up.Cylinder(0.08, 0.08, (0.0, 0.0, 0.0), (1.5707963267948966, 0.0, 0.0)),
}


@pytest.fixture(scope="session")
def ur5():
    pytest.importorskip("pinocchio")
    try:
        path = up.example_robot_urdf("ur5")
    except up.ModelFileNotFoundError as exc:  # pragma: no cover - test extra not installed
        pytest.skip(str(exc))
    return up.load_arm(path, cylinders=UR5_CYLINDERS)
