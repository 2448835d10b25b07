"""Helix and joint references (docs/model.md section 4)."""

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

from uvms_pin.errors import ModelFileNotFoundError, ParameterError, StateError
from uvms_pin.model.robot import ArmModel, example_robot_urdf, load_arm
from uvms_pin.reference import Helix, JointReference, PositionIK, closed_form_geometry

LWA = pin.LOCAL_WORLD_ALIGNED
FD_STEP = 1e-5        # central differences: truncation ~ h^2 |q'''| ~ 1e-10, round-off ~ 1e-16 / h ~ 1e-11


@pytest.fixture(scope="module")
def arm():
    return load_arm()


@pytest.fixture(scope="module")
def helix():
    return Helix()


@pytest.fixture(scope="module")
def ref(arm, helix):
    return JointReference.from_helix(arm, helix, branch="elbow_up")


@pytest.fixture(scope="module")
def sampled(ref):
    ts = np.linspace(0.0, 10.0, 10001)            # the whole helix at 1 ms
    Q, V, A = ref.sample_many(ts)
    return ts, Q, V, A


def serial_arm(joints, tip, name="tip"):
    """A kinematic test arm: [(joint model, translation from parent joint)], tip offset in the last frame."""
    m = pin.Model()
    parent = 0
    for k, (jm, xyz) in enumerate(joints):
        parent = m.addJoint(parent, jm, pin.SE3(np.eye(3), np.array(xyz, float)), f"j{k + 1}")
        m.appendBodyToJoint(parent, pin.Inertia.FromCylinder(1.0, 0.02, 1.0), pin.SE3.Identity())
    m.addFrame(pin.Frame(name, parent, pin.SE3(np.eye(3), np.array(tip, float)), pin.FrameType.OP_FRAME))
    return ArmModel(m, ee_frame=name)


def fd(f, ts, h=FD_STEP):
    return (f(ts + h) - f(ts - h)) / (2 * h)


def bias_acceleration(arm, q, v):
    """``J' v`` of the tip (3,), from Pinocchio's classical acceleration with zero joint acceleration."""
    d = arm.model.createData()
    pin.forwardKinematics(arm.model, d, q, v, np.zeros(arm.n))
    return pin.getFrameClassicalAcceleration(arm.model, d, arm.ee_frame_id, LWA).linear


# -- Helix -------------------------------------------------------------------------------

def test_helix_formula_and_shapes():
    h = Helix(center=(1.0, -0.5, 0.2), radius=0.3, omega=2.0, rise_rate=0.1, phase=0.4)
    np.testing.assert_allclose(h.position(0.0), [1.0 + 0.3 * np.cos(0.4), -0.5 + 0.3 * np.sin(0.4), 0.2],
                               rtol=0, atol=1e-15)
    t = 1.3
    np.testing.assert_allclose(h.position(t), [1.0 + 0.3 * np.cos(2 * t + 0.4), -0.5 + 0.3 * np.sin(2 * t + 0.4),
                                               0.2 + 0.1 * t], rtol=0, atol=1e-15)
    assert h.position(1.0).shape == (3,)
    assert h.velocity(np.linspace(0, 1, 5)).shape == (5, 3)
    assert h.acceleration(np.array([0.5])).shape == (1, 3)


def test_helix_derivatives_match_finite_differences(helix):
    ts = np.linspace(0, 10, 101)
    np.testing.assert_allclose(helix.velocity(ts), fd(helix.position, ts), rtol=0, atol=1e-9)
    np.testing.assert_allclose(helix.acceleration(ts), fd(helix.velocity, ts), rtol=0, atol=1e-9)


@pytest.mark.parametrize("kw, field", [
    ({"center": (1.0, 2.0)}, "center"),
    ({"radius": -0.1}, "radius"),
    ({"omega": float("nan")}, "omega"),
    ({"duration": 0.0}, "duration"),
])
def test_helix_rejects_bad_parameters(kw, field):
    with pytest.raises(ParameterError, match=field):
        Helix(**kw)


def test_helix_rejects_2d_times():
    with pytest.raises(StateError):
        Helix().position(np.zeros((2, 2)))


def test_helix_is_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        Helix().radius = 1.0


# -- the default arm in closed form ---------------------------------------------------------

def test_default_arm_has_the_closed_form_structure(arm, ref):
    assert closed_form_geometry(arm.model, arm.ee_frame_id) == (1.0, 1.0, 1.0)
    assert ref.method == "closed_form"


def test_fk_of_q_d_is_p_d_over_the_whole_helix(arm, helix, sampled):
    ts, Q, _, _ = sampled
    assert np.max(np.abs(arm.ee_positions(Q) - helix.position(ts))) < 1e-9


def test_elbow_up_is_elbow_above_the_shoulder_tip_line(arm, sampled):
    ts, Q, _, _ = sampled
    assert np.all((Q[:, 2] > 0.1) & (Q[:, 2] < np.pi - 0.1))
    for q in Q[::250]:
        oMi = arm.joint_placements(q)
        shoulder, elbow, tip = oMi[1].translation, oMi[2].translation, arm.ee_position(q)
        s = (np.hypot(*elbow[:2]) - np.hypot(*shoulder[:2])) / (np.hypot(*tip[:2]) - np.hypot(*shoulder[:2]))
        z_line = shoulder[2] + s * (tip[2] - shoulder[2])      # chord height below the elbow
        assert elbow[2] > z_line + 0.05


def test_elbow_down_is_the_other_branch(arm, helix, sampled):
    ts = sampled[0][::100]
    down = JointReference.from_helix(arm, helix, branch="elbow_down")
    Q, V, A = down.sample_many(ts)
    assert np.max(np.abs(arm.ee_positions(Q) - helix.position(ts))) < 1e-9
    assert np.all(Q[:, 2] < -0.1)
    assert np.min(np.abs(Q - sampled[1][::100]).max(axis=1)) > 0.5


def test_v_d_and_a_d_match_finite_differences(ref):
    ts = np.linspace(0.01, 9.99, 200)
    _, V, A = ref.sample_many(ts)
    V_fd = fd(ref.positions, ts)
    A_fd = fd(lambda t: ref.sample_many(t)[1], ts)
    assert np.max(np.abs(V - V_fd)) < 1e-6 * np.max(np.abs(V))
    assert np.max(np.abs(A - A_fd)) < 1e-6 * np.max(np.abs(A))


def test_jacobian_identities(arm, helix, sampled):
    ts, Q, V, A = sampled
    for k in range(0, ts.shape[0], 100):
        J = arm.ee_jacobian(Q[k])[:3]
        np.testing.assert_allclose(J @ V[k], helix.velocity(ts[k]), rtol=0, atol=1e-12)
        np.testing.assert_allclose(J @ A[k] + bias_acceleration(arm, Q[k], V[k]), helix.acceleration(ts[k]),
                                   rtol=0, atol=1e-12)


def test_branch_is_continuous(sampled):
    ts, Q, V, _ = sampled
    dt = ts[1] - ts[0]
    step = np.abs(np.diff(Q, axis=0))
    # a step cannot exceed the largest joint speed times dt (1 % slack for curvature)
    assert np.all(step <= 1.01 * np.max(np.abs(V), axis=0) * dt + 1e-12)
    assert step.max() < 1e-2


def test_winding_path_stays_continuous_past_pi_and_past_the_end(arm):
    # a circle about joint 1's axis: q1 winds through +-pi (atan2's cut) and beyond 2 pi
    h = Helix(center=(0.0, 0.0, 0.8), radius=1.0, rise_rate=0.0, duration=8.0)
    ref = JointReference(arm, h, check_limits=False)
    ts = np.linspace(-0.5, 9.0, 9501)                  # also a little before 0 and after the end
    Q, V, _ = ref.sample_many(ts)
    assert np.max(np.abs(arm.ee_positions(Q) - h.position(ts))) < 1e-9
    np.testing.assert_allclose(Q[:, 0], ts, rtol=0, atol=1e-12)     # q1 = omega t, unwrapped
    assert np.max(np.abs(np.diff(Q, axis=0))) <= 1.01 * np.max(np.abs(V)) * (ts[1] - ts[0])


def test_sample_is_pure_and_agrees_with_sample_many(ref, sampled):
    ts, Q, V, A = sampled
    for k in (7000, 3, 9999, 3):                       # out of order, repeated
        q, v, a = ref.sample(ts[k])
        np.testing.assert_array_equal(q, Q[k])
        np.testing.assert_allclose(v, V[k], rtol=0, atol=1e-14)
        np.testing.assert_allclose(a, A[k], rtol=0, atol=1e-14)
        assert q.shape == v.shape == a.shape == (3,)


def test_reference_does_not_touch_the_arms_data(arm, helix):
    # the reference owns its Pinocchio Data
    q = np.array([0.1, -0.2, 0.3])
    before = arm.ee_position(q)
    JointReference.from_helix(arm, helix).sample_many(np.linspace(0, 1, 11))
    np.testing.assert_array_equal(arm.data.oMf[arm.ee_frame_id].translation, before)


# -- Newton ----------------------------------------------------------------------------------

def test_newton_agrees_with_the_closed_form(arm, helix, sampled):
    ts, Q, V, A = sampled
    newton = JointReference(arm, helix, method="newton", q_init=Q[0] + np.array([0.2, -0.2, 0.3]))
    assert newton.method == "newton"
    sl = slice(None, None, 10)
    Qn, Vn, An = newton.sample_many(ts[sl])
    assert np.max(np.abs(Qn - Q[sl])) < 1e-9
    assert np.max(np.abs(Vn - V[sl])) < 1e-9
    assert np.max(np.abs(An - A[sl])) < 1e-8


ARMS = {
    # 3 joints, shoulder offset sideways: no closed form
    "offset3": lambda: serial_arm([(pin.JointModelRZ(), (0, 0, 0)), (pin.JointModelRY(), (0, 0.15, 1.0)),
                                   (pin.JointModelRY(), (1.0, 0, 0))], tip=(1.0, 0, 0)),
    # 4 joints: redundant for a 3-D position
    "redundant4": lambda: serial_arm([(pin.JointModelRZ(), (0, 0, 0)), (pin.JointModelRY(), (0, 0, 1.0)),
                                      (pin.JointModelRY(), (0.8, 0, 0)), (pin.JointModelRY(), (0.7, 0, 0))],
                                     tip=(0.5, 0, 0)),
}
Q_INIT = {"offset3": [0.0, -0.3, 1.2], "redundant4": [0.0, -0.4, 0.8, 0.6]}


@pytest.fixture(scope="module", params=sorted(ARMS))
def generic(request, helix):
    arm = ARMS[request.param]()
    ref = JointReference(arm, helix, q_init=Q_INIT[request.param])
    ts = np.linspace(0.0, 10.0, 1001)
    return arm, ref, ts, ref.sample_many(ts)


def test_generic_arm_uses_newton_and_tracks_the_helix(generic, helix):
    arm, ref, ts, (Q, V, A) = generic
    assert ref.method == "newton"
    assert Q.shape == (ts.shape[0], arm.n)
    assert np.max(np.abs(arm.ee_positions(Q) - helix.position(ts))) < 1e-9
    for k in range(0, ts.shape[0], 50):
        J = arm.ee_jacobian(Q[k])[:3]
        np.testing.assert_allclose(J @ V[k], helix.velocity(ts[k]), rtol=0, atol=1e-12)
        np.testing.assert_allclose(J @ A[k] + bias_acceleration(arm, Q[k], V[k]), helix.acceleration(ts[k]),
                                   rtol=0, atol=1e-11)


def test_generic_arm_rates_are_derivatives(generic):
    arm, ref, _, _ = generic
    ts = np.linspace(0.013, 9.987, 60)            # off the grid nodes
    _, V, A = ref.sample_many(ts)
    V_fd = fd(ref.positions, ts)
    A_fd = fd(lambda t: ref.sample_many(t)[1], ts)
    assert np.max(np.abs(V - V_fd)) < 1e-6 * np.max(np.abs(V))
    assert np.max(np.abs(A - A_fd)) < 1e-6 * np.max(np.abs(A))


def test_generic_arm_is_continuous(generic):
    _, _, ts, (Q, V, _) = generic
    dt = ts[1] - ts[0]
    assert np.all(np.abs(np.diff(Q, axis=0)) <= 1.05 * np.max(np.abs(V), axis=0) * dt + 1e-12)


def test_ur5_from_example_robot_data():
    try:
        arm = load_arm(example_robot_urdf("ur5"))
    except ModelFileNotFoundError:
        pytest.skip("example-robot-data is not installed")
    h = Helix(center=(0.4, 0.1, 0.3), radius=0.1, rise_rate=0.01, duration=4.0)
    ref = JointReference(arm, h, q_init=[0.0, -1.0, 1.0, -1.5, -1.5, 0.0])
    ts = np.linspace(0, 4, 201)
    Q, V, _ = ref.sample_many(ts)
    assert np.max(np.abs(arm.ee_positions(Q) - h.position(ts))) < 1e-9
    assert np.max(np.abs(np.diff(Q, axis=0))) < 0.05


# -- errors ------------------------------------------------------------------------------------

@pytest.mark.parametrize("method", ["closed_form", "newton"])
def test_unreachable_helix_names_time_and_distance(arm, method):
    far = Helix(center=(1.9, 0.0, 0.6))                  # reaches 2.3 m from the z axis at t = 0
    with pytest.raises(ParameterError, match=r"workspace at t = 0\.0000 s.* m"):
        JointReference(arm, far, method=method, q_init=[0.0, -0.3, 1.2])


def test_workspace_error_reports_the_first_bad_time(arm):
    # at shoulder height, rho^2 = (1 - 1.2 cos t)^2 + (1.2 sin t)^2 = 2.44 - 2.4 cos t: 0.2 m at t = 0,
    # 2.2 m at t = pi; the reach of 2 m is first exceeded when cos t < -0.65, i.e. t > 2.278 s
    # (2.28 s on the 10 ms grid)
    h = Helix(center=(1.0, 0.0, 1.0), radius=1.2, rise_rate=0.0, phase=np.pi, duration=4.0)
    with pytest.raises(ParameterError, match=r"t = 2\.2800 s: .* from joint 2 \(worst 2\.2000 m at t = 3\.14"):
        JointReference(arm, h, check_limits=False)
    # a circle of radius 1.2 m about joint 1's axis is reachable (q1 winds past pi: no limit check)
    JointReference(arm, Helix(center=(0.0, 0.0, 1.0), radius=1.2, rise_rate=0.0), check_limits=False)


def test_singular_path_is_rejected(arm):
    # passes through joint 1's axis (x = y = 0) at t = 2 s
    h = Helix(center=(0.3, 0.0, 0.5), radius=0.3, omega=np.pi / 2, rise_rate=0.0, duration=4.0)
    with pytest.raises(ParameterError, match=r"singular at t = 2\.0000 s"):
        JointReference(arm, h)


def test_closed_form_needs_the_structure(helix):
    with pytest.raises(ParameterError, match="closed_form"):
        JointReference(ARMS["offset3"](), helix, method="closed_form")


def test_bad_options_are_rejected(arm, helix):
    with pytest.raises(ParameterError, match="branch"):
        JointReference(arm, helix, branch="elbow_sideways")
    with pytest.raises(ParameterError, match="method"):
        JointReference(arm, helix, method="magic")
    with pytest.raises(ParameterError, match="path"):
        JointReference(arm, object())
    with pytest.raises(ParameterError, match="at least 3"):
        two = serial_arm([(pin.JointModelRY(), (0, 0, 0)), (pin.JointModelRY(), (1, 0, 0))], tip=(1, 0, 0))
        JointReference(two, helix)


def test_joint_limits_are_checked(helix):
    tight = ARMS["offset3"]()
    tight.model.lowerPositionLimit = np.full(3, -0.5)
    tight.model.upperPositionLimit = np.full(3, 0.5)
    with pytest.raises(ParameterError, match="joint limits"):
        JointReference(tight, helix, q_init=Q_INIT["offset3"])
    JointReference(tight, helix, q_init=Q_INIT["offset3"], check_limits=False)


# -- the split package and continuous joints ----------------------------------------------------

def test_reference_modules_export_the_same_objects():
    import uvms_pin as up
    import uvms_pin.reference as reference
    from uvms_pin.reference import helix, ik, joint

    assert up.Helix is helix.Helix is reference.Helix
    assert up.JointReference is joint.JointReference is reference.JointReference
    assert reference.closed_form_geometry is ik.closed_form_geometry


def test_integrate_is_addition_on_revolute_joints(arm):
    """Newton's steps go through pinocchio.integrate: on revolute joints it is q + dq to the last bit."""
    rng = np.random.default_rng(31)
    for _ in range(20):
        q, dq = rng.normal(0, 3, 3), rng.normal(0, 1, 3)
        np.testing.assert_array_equal(pin.integrate(arm.model, q, dq), q + dq)


@pytest.fixture(scope="module")
def continuous_arm():
    """The paper arm's geometry with joint 1 continuous (nq = 4, nv = 3): no closed form."""
    return serial_arm([(pin.JointModelRUBZ(), (0, 0, 0)), (pin.JointModelRY(), (0, 0, 1.0)),
                       (pin.JointModelRY(), (1.0, 0, 0))], tip=(1.0, 0, 0))


def test_newton_on_a_continuous_joint_winds_past_pi(arm, continuous_arm):
    # a circle about joint 1's axis: joint 1 turns through +-pi and beyond 2 pi
    h = Helix(center=(0.0, 0.0, 0.8), radius=1.0, rise_rate=0.0, duration=8.0)
    q_init = pin.integrate(continuous_arm.model, pin.neutral(continuous_arm.model), np.array([0.0, -0.3, 1.2]))
    ref = JointReference(continuous_arm, h, q_init=q_init)
    assert ref.method == "newton" and (ref.nq, ref.n) == (4, 3)
    ts = np.linspace(0.0, 8.0, 801)
    Q, V, A = ref.sample_many(ts)
    assert Q.shape == (801, 4) and V.shape == A.shape == (801, 3)
    assert np.max(np.abs(continuous_arm.ee_positions(Q) - h.position(ts))) < 1e-9
    angle = np.arctan2(Q[:, 1], Q[:, 0])                      # joint 1's angle from its (cos, sin) pair
    np.testing.assert_allclose(np.angle(np.exp(1j * (angle - ts))), 0.0, rtol=0, atol=1e-9)
    np.testing.assert_allclose(np.hypot(Q[:, 0], Q[:, 1]), 1.0, rtol=0, atol=1e-12)
    # the same circle on the revolute arm in closed form: the same joint 2, 3 angles and rates
    Qr, Vr, Ar = JointReference(arm, h, check_limits=False).sample_many(ts)
    np.testing.assert_allclose(Q[:, 2:], Qr[:, 1:], rtol=0, atol=1e-9)
    np.testing.assert_allclose(V, Vr, rtol=0, atol=1e-9)
    np.testing.assert_allclose(A, Ar, rtol=0, atol=1e-8)


def test_continuous_joint_rates_are_derivatives_on_the_manifold(continuous_arm, helix):
    q_init = pin.integrate(continuous_arm.model, pin.neutral(continuous_arm.model), np.array([0.0, -0.3, 1.2]))
    ref = JointReference(continuous_arm, helix, q_init=q_init)
    ts = np.linspace(0.013, 9.987, 40)                          # off the grid nodes
    Q, V, A = ref.sample_many(ts)
    Qp, Qm = ref.positions(ts + FD_STEP), ref.positions(ts - FD_STEP)
    V_fd = np.array([pin.difference(continuous_arm.model, a, b) for a, b in zip(Qm, Qp)]) / (2 * FD_STEP)
    A_fd = fd(lambda t: ref.sample_many(t)[1], ts)
    assert np.max(np.abs(V - V_fd)) < 1e-6 * np.max(np.abs(V))
    assert np.max(np.abs(A - A_fd)) < 1e-6 * np.max(np.abs(A))
    m = continuous_arm.model
    d = m.createData()
    for k in range(0, ts.shape[0], 5):
        J = pin.computeFrameJacobian(m, d, Q[k], continuous_arm.ee_frame_id, LWA)[:3]
        np.testing.assert_allclose(J @ V[k], helix.velocity(ts[k]), rtol=0, atol=1e-12)
    with pytest.raises(ParameterError, match=r"q_init must be 4 finite configuration values"):
        JointReference(continuous_arm, helix, q_init=[0.0, -0.3, 1.2])


def test_position_ik_newton_solves_on_the_manifold(continuous_arm):
    ik = PositionIK(continuous_arm.model, continuous_arm.ee_frame_id)
    target = np.array([0.3, -1.0, 0.4])
    q, err = ik.newton(pin.neutral(continuous_arm.model), target, max_iter=100)
    assert err <= 1e-12 and q.shape == (4,)
    np.testing.assert_allclose(ik.tip(q), target, rtol=0, atol=1e-12)
    assert abs(np.hypot(q[0], q[1]) - 1.0) < 1e-12               # still a unit (cos, sin) pair


def test_batched_rates_equal_the_per_sample_rates_bit_for_bit():
    """``PositionIK.rates_many`` (Pinocchio per sample, the solves batched) gives exactly ``rates``."""
    import uvms_pin as up
    from uvms_pin.reference import JointReference
    ref = JointReference.from_helix(up.load_arm())
    ts = np.linspace(0.0, 10.0, 301)
    Q = ref.positions(ts)
    Vp, Ap = ref.path.velocity(ts), ref.path.acceleration(ts)
    V, A = ref.ik.rates_many(Q, Vp, Ap)
    for k in range(0, 301, 7):
        v, a = ref.ik.rates(Q[k], Vp[k], Ap[k])
        np.testing.assert_array_equal(V[k], v)
        np.testing.assert_array_equal(A[k], a)
    assert np.max(np.abs(A)) > 0.01
