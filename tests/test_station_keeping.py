"""Station keeping of the floating UVMS and the composite controller (docs/model.md §10).

The pose error is taken on SO(3) x R^3 (not pinocchio's SE(3) log); ``g_hat`` holds the
nominal vehicle and arm still in water; the feed-forward is the base rows of the
gravity-free RNEA and cancels the arm's reaction; the default gains place the poles
documented in uvms_pin.control.vehicle; the integral is explicit state with a clamp;
the composite runs the paper's arm controllers on the fixed-base arm sub-layout; the
UVMS reference puts the helix in the arm-base frame at the vehicle's set-point.
"""

from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest

from uvms_pin.control import Measurement, NFTSMController, PDController
from uvms_pin.control.vehicle import (DEFAULT_KAPPA, DEFAULT_OMEGA, StationGains, StationKeeping, StationState,
                                      attitude_error, pose_error)
from uvms_pin.control.uvms import UVMSController, UVMSState
from uvms_pin.errors import ParameterError
from uvms_pin.model.robot import load_arm
from uvms_pin.model.uvms import load_uvms
from uvms_pin.physics.actuation import DCMotors
from uvms_pin.physics.hydro import HydroParams
from uvms_pin.plant.plant import Plant
from uvms_pin.plant.state import StateLayout
from uvms_pin.reference import Helix, JointReference
from uvms_pin.reference.uvms import PlacedPath, UVMSReference, placement
from uvms_pin.sim.integrators import rk4_step
from uvms_pin.vehicle import load_vehicle

MOUNT_XYZ, MOUNT_RPY = (0.5, 0.0, 0.8), (0.0, 0.0, 0.3)


class _ArmAndThrusters:
    """Test stand-in for the plant's UVMS actuation: arm DC motors (nz = n) then n_t thruster commands."""

    def __init__(self, n, n_t):
        self.nu, self.nz = n + n_t, n

    def z_names(self, names):
        return tuple(f"{j}.I" for j in names)


@pytest.fixture(scope="module")
def rov():
    return load_vehicle("rexrov")


@pytest.fixture(scope="module")
def robot(rov):
    return load_uvms(rov, load_arm(), mount_xyz=MOUNT_XYZ, mount_rpy=MOUNT_RPY).description.load()


@pytest.fixture(scope="module")
def plant(robot):
    return Plant(robot, vehicle_actuation=None)     # the tests give the vehicle wrench as delta


@pytest.fixture(scope="module")
def layout(robot, rov):
    """The floating layout with the input the composite drives: 3 arm voltages + the 8 thruster commands."""
    return StateLayout(robot, _ArmAndThrusters(3, len(rov.thrusters)))


def _q(robot, xyz=(1.0, -2.0, -30.0), rpy=(0.05, -0.08, 0.7), arm=(0.3, 0.6, 0.9)):
    return np.concatenate([pin.SE3ToXYZQUAT(placement(xyz, rpy)), arm])


def _base_acceleration(plant, q, v, a_arm, w):
    """Base acceleration (6,) when the arm is made to accelerate at ``a_arm`` and the vehicle receives ``w``.

    From the base rows of ``(M + M_A) v' + b(q, v) = [w; tau_arm]`` with ``b = -(M + M_A) v'(tau = 0)``.
    """
    M = plant.mass_matrix(q)
    b = -M @ plant.acceleration(q, v, np.zeros(plant.n))
    return np.linalg.solve(M[:6, :6], w - M[:6, 6:] @ a_arm - b[:6])


# -- the pose error on SO(3) x R^3 ----------------------------------------------------------------

def test_attitude_error_is_log3_and_differs_from_the_se3_log():
    R = pin.rpy.rpyToMatrix(0.3, -0.2, 0.5)
    omega = np.array([0.1, -0.4, 0.25])
    assert np.allclose(attitude_error(R, R @ pin.exp3(omega)), omega, atol=1e-12, rtol=0)
    Rz = pin.rpy.rpyToMatrix(0.0, 0.0, np.pi / 2)
    assert np.allclose(attitude_error(np.eye(3), Rz), [0.0, 0.0, np.pi / 2], atol=1e-12, rtol=0)
    # vehicle yawed by 90 deg at (1, 2, 3), set-point 1 m ahead in world x and yawed back to 0:
    q = np.concatenate([[1.0, 2.0, 3.0], pin.Quaternion(Rz).coeffs()])
    q_d = np.array([2.0, 2.0, 3.0, 0.0, 0.0, 0.0, 1.0])
    e = pose_error(q, q_d)
    assert np.allclose(e, [0.0, -1.0, 0.0, 0.0, 0.0, -np.pi / 2], atol=1e-12, rtol=0)   # R^T (p_d - p) = -y
    ff = pin.Model()
    ff.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "ff")
    d = pin.difference(ff, q, q_d)
    assert np.allclose(d[3:], e[3:], atol=1e-12, rtol=0)           # the same rotation vector ...
    assert np.linalg.norm(d[:3] - e[:3]) > 0.5                       # ... but the SE(3) log bends the position


# -- restoring compensation and feed-forward ------------------------------------------------------

def test_g_hat_holds_the_nominal_vehicle_and_arm_still(robot, plant, rov):
    """With zero gains the wrench is g_hat, and as a body wrench (delta = -[w; 0]) it holds the UVMS at rest."""
    wrench_out = StationKeeping(gains=StationGains(), output="wrench").bind(plant.layout)
    q = _q(robot)
    x = plant.layout.join(q)
    ref = (_q(robot, xyz=(3.0, 1.0, -29.0)), np.zeros(9), np.zeros(9))   # an error, but zero gains
    w, st = wrench_out.update(0.0, Measurement(*plant.layout.split(x)), ref, wrench_out.initial_state(), 0.1)
    assert np.array_equal(w, wrench_out.restoring(q)) and np.array_equal(st.wrench, w)
    G = pin.computeGeneralizedGravity(robot.model, robot.model.createData(), q)
    hold_arm = (G - plant.hydro_terms(q, np.zeros(9)).G_B)[6:]          # the arm's joints hold themselves
    u0 = np.zeros(plant.layout.nu)
    free = plant.derivative(0.0, x, u0, delta=-np.concatenate([np.zeros(6), hold_arm]))[9:15]
    held = plant.derivative(0.0, x, u0, delta=-np.concatenate([w, hold_arm]))[9:18]
    assert np.linalg.norm(free) > 1e-2                   # RexROV is 208 N buoyant and the arm tilts it
    assert np.max(np.abs(held)) < 1e-9
    upright = _q(robot, rpy=(0.0, 0.0, 0.7))
    W = sum(robot.link_masses) * 9.81
    B = rov.buoyancy_at(1025.0, 9.81) + plant.hydro.rho * 9.81 * float(np.sum(plant.hydro.volume))
    assert abs(wrench_out.restoring(upright)[2] - (W - B)) < 1e-9 * W   # heave: W - B, -208 N (buoyant)
    assert W - B < -200.0


def test_feedforward_is_the_gravity_free_rnea_and_cancels_the_arm_reaction(robot, plant):
    q = _q(robot)
    v = np.array([0.2, -0.1, 0.05, 0.03, -0.02, 0.1, 0.4, -0.3, 0.5])
    a_arm = np.array([1.0, -0.5, 0.8])
    sk = StationKeeping(gains=StationGains(), feedforward=True, output="wrench").bind(plant.layout)
    dry = pin.Model(robot.model)
    dry.gravity = pin.Motion.Zero()
    rnea = pin.rnea(dry, dry.createData(), q, v, np.concatenate([np.zeros(6), a_arm]))[:6]
    w_ff = sk.feedforward_wrench(q, v, a_arm)
    assert np.allclose(w_ff, rnea, rtol=0, atol=1e-12)
    ref = (q, np.zeros(9), np.concatenate([np.zeros(6), a_arm]))
    w, _ = sk.update(0.0, Measurement(q, v, np.zeros(plant.layout.nz)), ref, sk.initial_state(), 1e-3)
    assert np.allclose(w, sk.restoring(q) + rnea, rtol=0, atol=1e-9)
    # in air the rigid feed-forward cancels the reaction exactly; in water the rigid one leaves the
    # fluid's part (the arm's added mass and drag), which feedforward_hydro removes
    air = Plant(robot, hydro=HydroParams.dry(), vehicle_actuation=None)
    sk_air = StationKeeping(gains=StationGains(), feedforward=True, output="wrench", nominal=air).bind(air.layout)
    g_air = sk_air.restoring(q)
    without = _base_acceleration(air, q, v, a_arm, g_air)
    with_ff = _base_acceleration(air, q, v, a_arm, g_air + sk_air.feedforward_wrench(q, v, a_arm))
    assert np.linalg.norm(without) > 1e-3 and np.max(np.abs(with_ff)) < 1e-9
    g = sk.restoring(q)
    rest = np.zeros(9)                                 # the arm starts from rest: no drag yet
    wet_without = np.linalg.norm(_base_acceleration(plant, q, rest, a_arm, g))
    wet_rigid = np.linalg.norm(_base_acceleration(plant, q, rest, a_arm, g + sk.feedforward_wrench(q, rest, a_arm)))
    assert wet_rigid < 0.5 * wet_without               # to 45 %: the arm's added mass is half its rigid inertia
    full = StationKeeping(gains=StationGains(), feedforward=True, feedforward_hydro=True, output="wrench",
                          nominal=plant).bind(plant.layout)
    wet_full = _base_acceleration(plant, q, v, a_arm, g + full.feedforward_wrench(q, v, a_arm))
    assert np.max(np.abs(wet_full)) < 1e-9


# -- gains and the integral state -----------------------------------------------------------------

def test_default_gains_place_the_documented_poles(robot, plant, rov):
    sk = StationKeeping().bind(plant.layout)
    M = plant.mass_matrix(pin.neutral(robot.model))
    m, d = np.diag(M)[:6], np.diag(np.asarray(rov.linear_damping))
    assert np.allclose(sk.m_diag, m, rtol=1e-14) and np.allclose(sk.d_diag, d, rtol=1e-14)
    w = DEFAULT_OMEGA
    assert np.allclose(sk.gains.Kp, m * w**2, rtol=1e-14)
    assert np.allclose(sk.gains.Kd, 2 * w * m - d, rtol=1e-14)
    assert np.allclose(sk.gains.Ki, DEFAULT_KAPPA * w**3 * m, rtol=1e-14)
    lam = np.sort_complex(np.roots([1.0, 2.0, 1.0, DEFAULT_KAPPA]))
    assert np.allclose(lam.real, [-1.27955689, -0.58739443, -0.13304868], atol=1e-8) and np.all(lam.imag == 0)
    assert np.allclose(sk.gains.poles(m, d), np.tile(w * lam, (6, 1)), rtol=1e-9, atol=1e-12)
    # the full (coupled) base block and D_l, with the per-axis gains: stable, |poles| within [0.1, 2] omega
    Mb, D = M[:6, :6], np.asarray(rov.linear_damping)
    Kp, Ki, Kd = (np.diag(getattr(sk.gains, k)) for k in ("Kp", "Ki", "Kd"))
    Minv = np.linalg.inv(Mb)
    A = np.block([[np.zeros((6, 6)), np.eye(6), np.zeros((6, 6))],          # states (xi, e, e_dot)
                  [np.zeros((6, 6)), np.zeros((6, 6)), np.eye(6)],
                  [-Minv @ Ki, -Minv @ Kp, -Minv @ (Kd + D)]])
    eig = np.linalg.eigvals(A)
    assert np.all(eig.real < 0)
    assert 0.1 * w < np.min(np.abs(eig)) and np.max(np.abs(eig)) < 2.0 * w      # 0.13 to 1.93 omega


def test_integral_advances_by_e_T_and_saturates_at_its_limit(robot, plant):
    sk = StationKeeping().bind(plant.layout)
    lim = np.array(sk.gains.integral_limit)
    assert np.allclose(lim, 0.5 * 10.0 / DEFAULT_OMEGA, rtol=1e-14)       # e_I K_p / K_i = e_I / (kappa omega)
    q_d = _q(robot)
    q = _q(robot, xyz=(1.1, -2.2, -29.95), rpy=(0.05, -0.08, 0.8))
    e = pose_error(q[:7], q_d[:7])
    meas, ref = Measurement(q, np.zeros(9), np.zeros(3)), (q_d, np.zeros(9), np.zeros(9))
    st = sk.initial_state()
    u, st1 = sk.update(0.0, meas, ref, st, 0.05)
    assert st1.scale == 1.0 and np.allclose(st1.integral, 0.05 * e, rtol=0, atol=1e-15)
    assert np.array_equal(st.integral, np.zeros(6))                    # the input state is not modified
    assert u.shape == (8,) and np.all(np.abs(u) <= 1.0)
    for _ in range(200):
        _, st = sk.update(0.0, meas, ref, st, 10.0)
    assert np.array_equal(np.abs(st.integral), np.where(np.abs(e) > 0, lim, 0.0))
    assert np.array_equal(np.sign(st.integral), np.sign(e))
    far = Measurement(_q(robot, xyz=(200.0, -2.0, -30.0)), np.zeros(9), np.zeros(3))
    _, st2 = sk.update(0.0, far, ref, st1, 0.05)
    assert st2.scale < 1.0 and np.array_equal(st2.integral, st1.integral)   # frozen while saturated
    assert sk.signals(st2)["thrust_scale"] == st2.scale


def test_closed_loop_follows_the_per_axis_linear_design(robot, plant):
    """Nonlinear UVMS in water, g_hat and PID as an ideal body wrench, arm held by PD: the pose error
    follows the decoupled linear model of the design, m xi''' + (K_d + D_l) xi'' + K_p xi' + K_i xi = 0
    per axis (xi = int e), to 3 % of the initial offset."""
    sk = StationKeeping(output="wrench").bind(plant.layout)
    pd = PDController().bind(StateLayout(robot.arm, DCMotors().sized(3)))
    q_d = _q(robot, rpy=(0.0, 0.0, 0.7))
    q0 = _q(robot, xyz=(1.3, -1.8, -30.1), rpy=(0.0, 0.0, 0.8))
    e0 = pose_error(q0[:7], q_d[:7])
    x, st, dt, steps = plant.layout.join(q0), sk.initial_state(), 0.01, 2000
    ref, arm_ref = (q_d, np.zeros(9), np.zeros(9)), (q_d[7:], np.zeros(3), np.zeros(3))
    E = np.empty((steps, 6))
    for k in range(steps):
        q, v, z = plant.layout.split(x)
        w, st = sk.update_trusted(k * dt, Measurement(q, v, z), ref, st, dt)
        u, _ = pd.update_trusted(k * dt, Measurement(q[7:], v[6:], z), arm_ref, None, dt)
        x = rk4_step(plant, k * dt, x, u, dt, delta=-np.concatenate([w, np.zeros(3)]))
        E[k] = pose_error(x[:7], q_d[:7])
    ts = dt * np.arange(1, steps + 1)
    g = sk.gains
    for i in range(6):
        m, D = sk.m_diag[i], sk.d_diag[i]
        A = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [-g.Ki[i] / m, -g.Kp[i] / m, -(g.Kd[i] + D) / m]])
        lam, V = np.linalg.eig(A)                     # states (xi, e, e_dot) from (0, e0, 0)
        c = np.linalg.solve(V, [0.0, e0[i], 0.0])
        pred = np.real((V[1] * c) @ np.exp(np.outer(lam, ts)))
        tol = 0.02 if i < 3 else 0.01                 # m, rad (seen: 0.011 m in surge, 0.005 rad)
        assert np.max(np.abs(E[:, i] - pred)) < tol, i
    assert np.max(np.abs(E[-1, :3])) < 0.06 * np.max(np.abs(e0[:3]))   # 0.35 m -> 0.02 m in 20 s


def test_station_keeping_rejects_bad_arguments_with_the_fix(robot, plant, rov):
    with pytest.raises(ParameterError, match="omega given together with gains"):
        StationKeeping(0.5, gains=StationGains(Kp=1.0))
    with pytest.raises(ParameterError, match="output must be 'thrusters'"):
        StationKeeping(output="forces")
    with pytest.raises(ParameterError, match="set feedforward=True too"):
        StationKeeping(feedforward_hydro=True)
    with pytest.raises(ParameterError, match=r"Kp .* shape \(6,\)"):
        StationGains(Kp=(1.0, 2.0))
    with pytest.raises(ParameterError, match="needs a floating robot"):
        StationKeeping().bind(StateLayout(robot.arm, DCMotors().sized(3)))
    bare = load_uvms(replace(rov, thrusters=()), load_arm(), mount_xyz=MOUNT_XYZ, mount_rpy=MOUNT_RPY)
    with pytest.raises(ParameterError, match=r"no thrusters: use StationKeeping\(output='wrench'\)"):
        StationKeeping(nominal=plant).bind(StateLayout(bare, DCMotors().sized(3)))
    sk = StationKeeping(gains=StationGains(Kp=2.0, Ki=0.5, Kd=3.0, integral_limit=0.1)).bind(plant.layout)
    assert sk.gains.Kp == (2.0,) * 6 and sk.nu == len(rov.thrusters)
    again = sk.bind(plant.layout)                      # rebinding keeps the given gains
    assert again.gains == sk.gains


# -- the composite --------------------------------------------------------------------------------

def test_composite_binds_the_arm_controller_to_the_arm_sub_layout(robot, layout):
    c = UVMSController(vehicle=StationKeeping(), arm=NFTSMController()).bind(layout)
    assert (c.arm.n, c.arm_layout.nq, c.arm_layout.nz, c.nu) == (3, 3, 3, 11)
    q = _q(robot)
    v = np.array([0.1, 0.0, -0.05, 0.0, 0.02, 0.0, 0.2, -0.1, 0.3])
    z = np.array([0.5, -1.0, 2.0])
    ref = (_q(robot, arm=(0.35, 0.55, 0.95)), np.r_[np.zeros(6), 0.1, 0.2, -0.1], np.r_[np.zeros(6), 1.0, 0.0, 0.5])
    st0 = c.initial_state()
    assert isinstance(st0, UVMSState) and isinstance(st0.vehicle, StationState)
    u, st = c.update(0.0, Measurement(q, v, z), ref, st0, 1e-3)
    arm = NFTSMController().bind(StateLayout(robot.arm, DCMotors().sized(3)))
    u_arm, s_arm = arm.update(0.0, Measurement(q[7:], v[6:], z), (ref[0][7:], ref[1][6:], ref[2][6:]),
                              arm.initial_state(), 1e-3)
    sk = StationKeeping().bind(layout)
    u_veh, _ = sk.update(0.0, Measurement(q, v, z), ref, sk.initial_state(), 1e-3)
    assert np.array_equal(u, np.concatenate([u_arm, u_veh]))
    assert np.array_equal(st.arm.W1_hat, s_arm.W1_hat) and np.array_equal(st.arm.W2_hat, s_arm.W2_hat)
    sig = c.signals(st)
    assert set(sig) == {"w1_norm", "w2_norm", "wrench_norm", "thrust_scale", "position_error", "attitude_error"}
    assert sig["w2_norm"] > 0 and sig["wrench_norm"] > 0


def test_composite_rejects_wrong_sizes_naming_both(robot, plant, layout):
    with pytest.raises(ParameterError, match=r"built for 2 joints.*robot has 3"):
        UVMSController(StationKeeping(), PDController(Kp=[300.0, 300.0])).bind(layout)
    with pytest.raises(ParameterError, match=r"nu = 3 inputs.*3 arm inputs \+ 8 vehicle outputs .* = 11"):
        UVMSController(StationKeeping(), PDController()).bind(plant.layout)     # no thrusters in this plant
    with pytest.raises(ParameterError, match="floating UVMS layout"):
        UVMSController(StationKeeping(), PDController()).bind(StateLayout(robot.arm, DCMotors().sized(3)))


# -- the UVMS reference ---------------------------------------------------------------------------

def test_uvms_reference_rows_setpoint_and_arm_base_frame(robot):
    setpoint_xyz, setpoint_rpy = (10.0, -3.0, -40.0), (0.0, 0.0, 0.4)
    oMb = placement(setpoint_xyz, setpoint_rpy) * placement(MOUNT_XYZ, MOUNT_RPY)
    base_helix = Helix(center=(1.2, 0.1, 0.5), phase=0.2, duration=4.0)
    # the same helix in the world: yaw only, so it is again a Helix (centre moved, phase turned by the yaw)
    yaw = setpoint_rpy[2] + MOUNT_RPY[2]
    world = Helix(center=tuple(oMb.act(np.array(base_helix.center))), phase=0.2 + yaw, duration=4.0)
    ref = UVMSReference.from_world_helix(robot, world, setpoint_xyz, setpoint_rpy)
    ts = np.linspace(0.0, 4.0, 41)
    Q, V, A = ref.sample_many(ts)
    assert Q.shape == (41, 10) and V.shape == (41, 9) and A.shape == (41, 9)
    assert np.array_equal(Q[:, :7], np.tile(pin.SE3ToXYZQUAT(placement(setpoint_xyz, setpoint_rpy)), (41, 1)))
    assert np.array_equal(V[:, :6], np.zeros((41, 6))) and np.array_equal(A[:, :6], np.zeros((41, 6)))
    direct = JointReference(robot.arm, base_helix)
    Qa, Va, Aa = direct.sample_many(ts)
    assert np.allclose(Q[:, 7:], Qa, rtol=0, atol=1e-9)
    assert np.allclose(V[:, 6:], Va, rtol=0, atol=1e-9) and np.allclose(A[:, 6:], Aa, rtol=0, atol=1e-8)
    assert np.allclose(ref.path.position(ts), world.position(ts), rtol=0, atol=1e-12)
    assert np.allclose(ref.arm_path_position(ts), base_helix.position(ts), rtol=0, atol=1e-12)
    # the floating model's end effector at the reference rows is on the world helix
    assert np.allclose(robot.ee_positions(Q), world.position(ts), rtol=0, atol=1e-9)


def test_placed_path_moves_position_velocity_and_acceleration():
    h = Helix(duration=2.0)
    M = placement((1.0, 2.0, 3.0), (0.3, -0.4, 1.1))
    P = PlacedPath(h, M)
    ts = np.linspace(0.0, 2.0, 5)
    assert np.allclose(P.position(ts), [M.act(p) for p in h.position(ts)], rtol=0, atol=1e-12)
    dt = 1e-6
    assert np.allclose(P.velocity(ts), (P.position(ts + dt) - P.position(ts - dt)) / (2 * dt), atol=1e-8)
    assert np.allclose(P.acceleration(ts), (P.velocity(ts + dt) - P.velocity(ts - dt)) / (2 * dt), atol=1e-7)
    assert P.position(0.5).shape == (3,) and P.duration == 2.0


def test_compiled_log3_equals_pinocchio_also_near_zero_and_pi():
    from uvms_pin.control.vehicle_kernels import log3
    rng = np.random.default_rng(12)
    for angle in (0.0, 1e-9, 1e-6, 1e-3, 0.5, 2.0, 3.0, np.pi - 1e-4, np.pi - 1e-7, np.pi):
        for _ in range(20):
            axis = rng.normal(size=3)
            axis /= np.linalg.norm(axis)
            R = pin.exp3(angle * axis)
            want = pin.log3(R)
            got = log3(np.ascontiguousarray(R))
            if angle > np.pi - 1e-3:              # at pi, +-axis are the same rotation
                got = got if np.dot(got, want) >= 0 else -got
            np.testing.assert_allclose(got, want, rtol=0, atol=2e-9 if angle > np.pi - 1e-6 else 1e-12)


@pytest.mark.parametrize("scale", [0.05, 3.0])           # within the thrust limits, and saturated
def test_compiled_law_equals_the_numpy_transcription(robot, plant, scale):
    """The station-keeping kernel (pose error, PID + restoring + feed-forward, allocation scaled into the
    limits, curve inversion, integral) against tests/_control_reference.py, on random states."""
    from _control_reference import ref_station_law
    full = Plant(robot)
    sk = StationKeeping(feedforward=True).bind(full.layout)
    rng = np.random.default_rng(13)
    saturated = 0
    for _ in range(10):
        q = pin.integrate(robot.model, pin.neutral(robot.model), rng.uniform(-scale, scale, robot.nv))
        q_d = pin.integrate(robot.model, pin.neutral(robot.model), rng.uniform(-scale, scale, robot.nv))
        v, v_d, a_d = (rng.uniform(-scale, scale, robot.nv) for _ in range(3))
        xi = rng.uniform(-0.1, 0.1, 6)
        state = StationState(xi, np.zeros(6), np.zeros(6), 1.0)
        u, st = sk.update(0.0, Measurement(q, v, np.zeros(full.layout.nz)), (q_d, v_d, a_d), state, 0.01)
        u_r, xi_r, e_r, w_r, s_r = ref_station_law(sk, q, v, q_d, v_d, xi, a_d[6:], 0.01)
        np.testing.assert_allclose(st.error, e_r, rtol=0, atol=1e-12)
        np.testing.assert_allclose(st.wrench, w_r, rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(st.integral, xi_r, rtol=0, atol=1e-12)
        assert st.scale == pytest.approx(s_r, rel=1e-12)
        np.testing.assert_allclose(u, u_r, rtol=0, atol=1e-12)
        saturated += st.scale < 1.0
    assert (saturated == 0) if scale < 1 else (saturated >= 5)
