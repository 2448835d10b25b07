"""The compiled steppers (uvms_pin.plant.stepper): the same steps as the public integrators.

On a vector-space configuration the compiled stages are bit-identical to
``rk4_step`` (tests/test_simulate.py); on manifolds their integration is the
kernel's own, so here it is compared with ``pinocchio.integrate`` and whole runs
with a loop of ``rk4_step`` to a stated tolerance.
"""

import numpy as np
import pinocchio as pin
import pytest

import uvms_pin as up
from uvms_pin.control import StationKeeping, UVMSController
from uvms_pin.plant import kernels as K
from uvms_pin.plant.stepper import ManifoldStepper, compiled_stepper
from uvms_pin.reference import UVMSReference
from uvms_pin.sim.integrators import rk4_step
from uvms_pin.vehicle import load_vehicle


@pytest.fixture(scope="module")
def rexrov():
    robot = up.load_uvms(load_vehicle("rexrov"), up.load_arm(), mount_xyz=(1.2, 0.0, -0.7))
    return robot, up.Plant(robot)


def _check_integrate(plant, rng, scale):
    model = plant.model
    F, IC, uc = plant.kernel_constants()
    for _ in range(50):
        q = pin.integrate(model, pin.neutral(model), rng.uniform(-2.0, 2.0, model.nv))
        dq = rng.uniform(-scale, scale, model.nv)
        out = np.empty(model.nq)
        K.integrate_config(q, dq, IC, out)
        np.testing.assert_allclose(out, pin.integrate(model, q, dq), rtol=0, atol=1e-14)


def test_integration_equals_pinocchio_on_a_free_flyer(rexrov):
    """Large, small (the Taylor branch below 1e-4 rad) and zero rotations."""
    rng = np.random.default_rng(5)
    for scale in (1.0, 1e-3, 1e-6, 0.0):
        _check_integrate(rexrov[1], rng, scale)


def test_integration_equals_pinocchio_on_continuous_joints():
    kinova = up.load_robot(up.example_robot_urdf("kinova"), cylinders="fit")
    _check_integrate(up.Plant(kinova), np.random.default_rng(6), 1.0)


def test_the_floating_uvms_steps_like_rk4_step(rexrov):
    """Station keeping + NN-NFTSM on the RexROV-class vehicle, 50 steps with the thrusters lagged: the
    compiled RKMK4 stages and a loop of ``rk4_step`` on the same commands agree to 1e-12 (relative to
    each entry's size, floor 1) - the two integrate the free flyer with different rounding only."""
    robot, plant = rexrov
    helix = up.Helix(center=(2.4, 0.0, -0.1), radius=0.4, omega=1.0, rise_rate=0.04, duration=0.05)
    ref = UVMSReference.from_world_helix(robot, helix, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    ctrl = UVMSController(vehicle=StationKeeping(), arm=up.NFTSMController())
    res = up.simulate(plant, ctrl, ref, disturbance=up.Pulse(30.0, start=0.01, duration=0.02))
    x0 = np.zeros(plant.layout.nx)
    assert isinstance(compiled_stepper(plant, "rk4", x0, 1, np.full(plant.layout.nx, np.inf)), ManifoldStepper)
    pulsed = plant.replace(disturbance=up.Pulse(30.0, start=0.01, duration=0.02))
    x = np.concatenate([res.q[0], res.v[0], res.z[0]])
    worst = 0.0
    for k in range(len(res.t) - 1):
        x = rk4_step(pulsed, res.t[k], x, res.u[k], 1e-3)
        got = np.concatenate([res.q[k + 1], res.v[k + 1], res.z[k + 1]])
        worst = max(worst, float(np.max(np.abs(got - x) / np.maximum(1.0, np.abs(x)))))
    assert 0.0 <= worst <= 1e-12
    assert np.max(np.abs(res.v[-1, :6])) > 1e-4             # the vehicle did move
    assert abs(np.linalg.norm(res.q[-1, 3:7]) - 1.0) <= 1e-12


def test_manifold_steps_on_continuous_joints_equal_rk4_step():
    """The Kinova (continuous joints, nq = 9 != nv = 6) underwater with its motors: five compiled steps
    against ``rk4_step`` from the same state and inputs, to 1e-12."""
    kinova = up.load_robot(up.example_robot_urdf("kinova"), cylinders="fit")
    plant = up.Plant(kinova)
    rng = np.random.default_rng(8)
    q = pin.integrate(kinova.model, pin.neutral(kinova.model), rng.uniform(-1.0, 1.0, kinova.nv))
    x = plant.state(q, rng.uniform(-0.5, 0.5, kinova.nv), rng.uniform(-0.2, 0.2, plant.layout.nz))
    stepper = compiled_stepper(plant, "rk4", x, 5, np.full(plant.layout.nx, np.inf))
    assert isinstance(stepper, ManifoldStepper)
    X = stepper.X
    u = rng.uniform(-2.0, 2.0, plant.layout.nu)
    for k in range(5):
        assert stepper.step(k, 1e-3, u) == 0
        x = rk4_step(plant, k * 1e-3, x, u, 1e-3)
        np.testing.assert_allclose(X[k + 1], x, rtol=1e-12, atol=1e-12)
    assert not np.allclose(X[5], X[0], atol=1e-6)


def test_buoyancy_forces_are_the_gravity_of_the_displaced_water(rexrov):
    """``Plant.buoyancy_forces`` (Pinocchio's generalized gravity of a tree whose inertias are the displaced
    water) equals the kernel's ``G_B`` on the UVMS and on the paper arm, to 1e-12; zero when dry."""
    from uvms_pin.paper import paper_plant, paper_reference
    from uvms_pin.physics.hydro import HydroParams
    rng = np.random.default_rng(9)
    for plant in (rexrov[1], paper_plant()):
        model = plant.model
        for _ in range(20):
            q = pin.integrate(model, pin.neutral(model), rng.uniform(-2.0, 2.0, model.nv))
            want = plant.hydro_terms(q, np.zeros(model.nv)).G_B
            assert np.max(np.abs(want)) > 1.0
            np.testing.assert_allclose(plant.buoyancy_forces(q), want, rtol=0, atol=1e-12 * np.max(np.abs(want)))
    dry = rexrov[1].replace(hydro=HydroParams.dry())
    assert np.all(dry.buoyancy_forces(pin.neutral(rexrov[0].model)) == 0.0)


def test_compiled_stages_in_a_steady_current_equal_rk4_step():
    """A uniform steady current reaches the kernel through the run's buffer: a 60-step NN-NFTSM run of the
    paper arm in a 0.3 m/s cross current equals a loop of ``rk4_step`` bit for bit."""
    from uvms_pin.paper import paper_plant, paper_reference
    from uvms_pin.physics.hydro import HydroParams, UniformCurrent
    base = paper_plant()
    plant = base.replace(hydro=HydroParams(current=UniformCurrent((0.0, 0.3, 0.0))))
    assert plant.compiled_dynamics
    ref = paper_reference(plant.arm.copy())
    res = up.simulate(plant, up.NFTSMController(), ref, duration=0.06)
    x = np.concatenate([res.q[0], res.v[0], res.z[0]])
    for k in range(len(res.t) - 1):
        x = rk4_step(plant, res.t[k], x, res.u[k], 1e-3)
        np.testing.assert_array_equal(x, np.concatenate([res.q[k + 1], res.v[k + 1], res.z[k + 1]]))
    still = up.simulate(base, up.NFTSMController(), ref, duration=0.06)
    assert np.max(np.abs(still.v[-1] - res.v[-1])) > 1e-6          # the current did act


def test_a_held_vehicle_wrench_reaches_the_compiled_stages(rexrov):
    """A VehicleWrench (held over each step) on the floating UVMS: the compiled RKMK4 run equals a loop of
    ``rk4_step`` given that held value as ``delta``, to 1e-12."""
    robot, plant = rexrov
    helix = up.Helix(center=(2.4, 0.0, -0.1), radius=0.4, omega=1.0, rise_rate=0.04, duration=0.04)
    ref = UVMSReference.from_world_helix(robot, helix, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    ctrl = UVMSController(vehicle=StationKeeping(), arm=up.NFTSMController())
    push = up.VehicleWrench(force=(200.0, 0.0, 0.0), start=0.01, duration=0.02)
    res = up.simulate(plant, ctrl, ref, disturbance=push)
    held = push.sized(plant.layout.nv).sample_many(res.t)
    assert np.any(held[15] != 0.0) and np.all(held[5] == 0.0)
    x = np.concatenate([res.q[0], res.v[0], res.z[0]])
    for k in range(len(res.t) - 1):
        x = rk4_step(plant, res.t[k], x, res.u[k], 1e-3, held[k])
        got = np.concatenate([res.q[k + 1], res.v[k + 1], res.z[k + 1]])
        np.testing.assert_allclose(got, x, rtol=1e-12, atol=1e-12)


def test_unowned_views_share_memory_and_refuse_strided_arrays():
    """The hot kernels' views without reference counts (``unowned``): the same memory and shape, for float
    and integer vectors and matrices; a strided array is refused rather than misread."""
    a = np.arange(6.0)
    view = K.unowned(a)
    view[2] = -1.0
    assert a[2] == -1.0 and view.shape == (6,) and not view.flags["OWNDATA"]
    m = np.arange(12.0).reshape(3, 4)
    np.testing.assert_array_equal(K.unowned(m), m)
    np.testing.assert_array_equal(K.unowned(np.arange(5)), np.arange(5))
    with pytest.raises(ValueError, match="not C-contiguous"):
        K.unowned(np.arange(10.0)[::2])


def test_kernel_switches_leave_out_only_code_a_model_never_runs(rexrov):
    """A fixed arm's kernels are compiled without the hull's, the free flyers' and the manifold's code
    (switches None), the floating UVMS's with all of it, the Kinova's with the manifold's only; on the arm
    the pruned derivative and end-effector positions are the bits of the kernels with every branch."""
    from uvms_pin.paper import paper_plant, paper_reference

    arm = paper_plant()
    kinova = up.Plant(up.load_robot(up.example_robot_urdf("kinova"), cylinders="fit"))
    assert arm.kernel_switches == (None, None, None)
    assert rexrov[1].kernel_switches == (True, True, True) == K.ALL_CODE
    assert kinova.kernel_switches == (None, None, True)
    rng = np.random.default_rng(12)
    F, IC, uc = arm.kernel_constants()
    data = arm.model.createData()
    for _ in range(5):
        x = arm.state(rng.uniform(-2.0, 2.0, 3), rng.uniform(-1.0, 1.0, 3), rng.uniform(-1.0, 1.0, 3))
        q, v = x[:3], x[3:6]
        u, d = rng.uniform(-50.0, 50.0, 3), rng.uniform(-5.0, 5.0, 3)
        Mu, nle = pin.crba(arm.model, data, q).copy(), pin.nonLinearEffects(arm.model, data, q, v).copy()
        pruned, s1 = K.xdot(x, u, Mu, nle, d, F, IC, uc, None, arm.kernel_switches)
        full, s2 = K.xdot(x, u, Mu, nle, d, F, IC, uc, None, K.ALL_CODE)
        assert s1 == s2 == 0 and pruned.tobytes() == full.tobytes()
    Q = np.ascontiguousarray(rng.uniform(-2.0, 2.0, (20, 3)))
    p = np.array([0.1, 0.0, 0.0])
    assert K.frame_positions(Q, F, IC, 2, p, None).tobytes() == K.frame_positions(Q, F, IC, 2, p).tobytes()
    res = up.simulate(arm, up.PDController(), paper_reference(), duration=0.005)
    assert res.status == "complete"
    assert any(str(sig[-1]) == "none" for sig in K.rk4_stage.signatures)   # the run used the pruned stage
