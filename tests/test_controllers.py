"""Tests of uvms_pin.control: PD, NN and NN-NFTSM (docs/model.md section 5).

The compiled kernels are checked against a pure-numpy reference of the same
law written here from docs/model.md, against hand-computed steps, and against
the identities the law must satisfy (surface identity, ZOH weight update, ...).
The reference slices a concatenated state ``x = (q, v, I)`` as the controllers
did before they read a Measurement; the controllers are bound to stand-in
layouts of tests/_layouts.py.
"""

import math
from decimal import Decimal, getcontext
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from _control_reference import ref_cascade, ref_nftsm
from _layouts import layout_of, revolute_layout, split
from uvms_pin.control import (BoundController, Controller, FullNominal, Measurement, NFTSMController,
                              NNController, NNState, NoNominal, PDController, PDState, RigidNominal)
from uvms_pin.control.nftsm import FTSM_BOUND
from uvms_pin.control.surfaces import clipped_power_product
from uvms_pin.errors import ParameterError, StateError
from uvms_pin.model.robot import load_arm
from uvms_pin.control.rbf import RBFLayer

SETTINGS = settings(derandomize=True, max_examples=40, deadline=None)
ARM = load_arm()
N = ARM.n
LAYOUT = layout_of(ARM)


def bound(ctrl):
    """``ctrl`` bound to the paper arm's layout, or to a revolute chain of its declared size."""
    return ctrl.bind(LAYOUT if ctrl.n in (None, N) else revolute_layout(ctrl.n))
SIGNALS = ("q", "v", "I", "e", "e_dot", "q_d", "v_d", "a_d")


def rigid_terms(q, v):
    """Rigid nominal terms computed through ArmModel's own (independent) methods."""
    return ARM.mass_matrix(q), ARM.coriolis_matrix(q, v), ARM.gravity(q)


def random_case(rng, n=N, scale=1.0):
    x = rng.normal(0.0, scale, 3 * n)
    ref = (x[:n] + rng.normal(0, 0.3 * scale, n), rng.normal(0, scale, n), rng.normal(0, scale, n))
    return x, ref


def random_weights(ctrl, rng, scale=1.0):
    return ctrl.initial_state(rng.normal(0, scale, (ctrl.rbf1.p, ctrl.n)),
                              rng.normal(0, scale, (ctrl.rbf2.p, ctrl.n)))


def assert_close(a, b, scale=1.0, tol=1e-12):
    np.testing.assert_allclose(a, b, rtol=tol, atol=tol * scale)


# -- controllers used across tests ----------------------------------------------------------------

def all_controllers():
    return [bound(c) for c in [
        PDController(),
        NNController(),
        NFTSMController(),
        NFTSMController(saturate=False),
        NNController(nominal=NoNominal(N)),
        NFTSMController(nominal=NoNominal(N, inertia=[1.0, 2.0, 0.5])),
        NFTSMController(k1=0.0),
        NFTSMController(gamma1=1.0, gamma2=0.05, beta1=[1.0, 5.0, 20.0]),
    ]]


CONTROLLERS = all_controllers()


def ctrl_id(c):
    return c.label + "-" + type(getattr(c, "nominal", c)).__name__
NN_CONTROLLERS = [c for c in CONTROLLERS if not isinstance(c, PDController)]


# -- protocol --------------------------------------------------------------------------------------

def test_labels_and_protocol():
    assert [c.label for c in CONTROLLERS[:4]] == ["PD", "NN", "NN-NFTSM", "NN-FTSM"]
    for c in CONTROLLERS:
        assert isinstance(c, Controller) and isinstance(c, BoundController)
        assert c.n == N and c.is_bound
    assert isinstance(PDController().initial_state(), PDState)
    st0 = bound(NNController()).initial_state()
    assert isinstance(st0, NNState)
    assert st0.W1_hat.shape == (7, N) and st0.W2_hat.shape == (7, N)
    assert not st0.W1_hat.any() and not st0.W2_hat.any()
    assert bound(NNController()).signals(st0) == {"w1_norm": 0.0, "w2_norm": 0.0}
    assert bound(PDController()).signals(PDState()) == {}
    assert bound(NFTSMController(label="mine")).label == "mine"


def test_defaults_follow_table_one_and_model_md():
    c = bound(NFTSMController())
    assert isinstance(c.nominal, RigidNominal)
    assert (c.alpha1, c.alpha2, c.k1, c.k2) == (200.0, 200.0, 50.0, 0.8)
    np.testing.assert_array_equal(c.R_e, 1.0)
    np.testing.assert_array_equal(c.L_e, 0.1)
    np.testing.assert_array_equal(c.K_e, 0.5)
    np.testing.assert_array_equal(c.K_me, 1.0)
    np.testing.assert_array_equal(c.beta1, 5.0)
    np.testing.assert_array_equal(c.beta2, 5.0)
    np.testing.assert_array_equal(c.gamma1, 1.5)
    np.testing.assert_array_equal(c.gamma2, 0.6)
    np.testing.assert_array_equal(c.w_bar, 0.5)
    assert c.inputs1 == ("q", "v") and c.inputs2 == ("I", "v")
    assert (c.rbf1.p, c.rbf1.m) == (7, 2 * N)
    np.testing.assert_array_equal(c.rbf1.centers, RBFLayer.grid(2 * N).centers)
    np.testing.assert_array_equal(c.rbf2.widths, 3.0)
    np.testing.assert_array_equal(bound(NNController()).Lambda, 5.0)
    p = bound(PDController())
    np.testing.assert_array_equal(p.Kp, 300.0)
    np.testing.assert_array_equal(p.Kd, 300.0)


@pytest.mark.parametrize("ctrl", CONTROLLERS, ids=ctrl_id)
def test_update_does_not_mutate_inputs_and_returns_new_arrays(ctrl):
    rng = np.random.default_rng(1)
    x, ref = random_case(rng)
    state = ctrl.initial_state() if isinstance(ctrl, PDController) else random_weights(ctrl, rng)
    x0, ref0 = x.copy(), tuple(r.copy() for r in ref)
    W0 = None if isinstance(ctrl, PDController) else (state.W1_hat.copy(), state.W2_hat.copy())
    u, new = ctrl.update(0.0, split(x), ref, state, 1e-3)
    u2, _ = ctrl.update(0.0, split(x), ref, state, 1e-3)
    np.testing.assert_array_equal(x, x0)
    for r, r0 in zip(ref, ref0):
        np.testing.assert_array_equal(r, r0)
    assert u.shape == (N,) and u is not u2
    np.testing.assert_array_equal(u, u2)  # deterministic
    assert not np.shares_memory(u, x)
    if W0 is not None:
        np.testing.assert_array_equal(state.W1_hat, W0[0])
        np.testing.assert_array_equal(state.W2_hat, W0[1])
        assert new is not state
        assert not np.shares_memory(new.W1_hat, state.W1_hat)
        assert not np.shares_memory(new.W2_hat, state.W2_hat)
        assert not np.shares_memory(new.W1_hat, new.W2_hat)


# -- PD ---------------------------------------------------------------------------------------------

def test_pd_hand_computed():
    pd = bound(PDController(Kp=[1.0, 2.0, 3.0], Kd=[4.0, 5.0, 6.0]))
    x = np.array([0.1, 0.2, 0.3, -1.0, 0.0, 2.0, 9.0, 9.0, 9.0])
    ref = (np.array([0.5, 0.2, -0.7]), np.array([1.0, 1.0, 1.0]), np.zeros(3))
    # e = (0.4, 0, -1.0), e_dot = (2, 1, -1): u = (0.4 + 8, 0 + 5, -3 - 6)
    u, _ = pd.update(0.0, split(x), ref, pd.initial_state(), 1e-3)
    assert_close(u, [8.4, 5.0, -9.0])


def test_pd_default_gains():
    pd = bound(PDController())
    x = np.zeros(9)
    u, _ = pd.update(0.0, split(x), (np.full(3, 0.01), np.full(3, -0.02), np.zeros(3)), PDState(), 1e-3)
    assert_close(u, np.full(3, 300 * 0.01 - 300 * 0.02))


# -- hand-computed single steps ---------------------------------------------------------------------

def one_node(m, width=1.0):
    return RBFLayer(np.zeros((1, m)), width)


def test_nn_hand_computed_single_step():
    # n = 1, M_hat = 2, one RBF node at the origin with b = 1
    ctrl = bound(NNController(nominal=NoNominal(1, inertia=2.0), Lambda=2.0, alpha1=10.0, alpha2=20.0, k1=3.0,
                              k2=0.5, R_e=1.5, L_e=0.1, K_e=0.5, K_me=2.0, rbf1=one_node(2), rbf2=one_node(2)))
    state = ctrl.initial_state([[0.7]], [[-0.4]])
    x = np.array([0.1, -0.2, 0.3])                      # q, v, I
    ref = (np.array([0.4]), np.array([0.1]), np.array([0.5]))
    T = 0.01
    # e = 0.3, e_dot = 0.3, theta = theta_dot = 0.6, s = 0.9
    h1 = math.exp(-(0.1 ** 2 + 0.2 ** 2) / 2)           # X1 = (q, v)
    h2 = math.exp(-(0.3 ** 2 + 0.2 ** 2) / 2)           # X2 = (I, v)
    tau_d = 2 * (0.5 + 0.6) + 0.7 * h1 + 10 * 2 * 0.9  # M (a_d + theta_dot) + W1 h1 + alpha1 M s
    I_d = tau_d / 2.0
    eta = I_d - 0.3
    u_hand = 1.5 * I_d + 0.5 * (-0.2) + (-0.4) * h2 + 20 * 0.1 * eta
    W1_hand = math.exp(-0.5 * T) * 0.7 + (1 - math.exp(-0.5 * T)) / 0.5 * 3 * h1 * 0.9
    W2_hand = math.exp(-0.5 * T) * (-0.4) + (1 - math.exp(-0.5 * T)) / 0.5 * 3 * h2 * eta
    u, new = ctrl.update(0.0, split(x), ref, state, T)
    assert abs(u[0] - u_hand) < 1e-12
    assert abs(new.W1_hat[0, 0] - W1_hand) < 1e-12
    assert abs(new.W2_hat[0, 0] - W2_hand) < 1e-12


def test_nftsm_hand_computed_single_step():
    # n = 2, M_hat = diag(1, 2), one node at the origin with b = 2; joint 2 sits at e = 0 exactly
    ctrl = bound(NFTSMController(nominal=NoNominal(2, inertia=[1.0, 2.0]), beta1=3.0, beta2=1.0, gamma1=2.0,
                                 gamma2=0.5, w_bar=0.2, alpha1=4.0, alpha2=5.0, k1=2.0, k2=0.0, R_e=1.0,
                                 L_e=0.1, K_e=0.5, K_me=1.0, rbf1=one_node(4, 2.0), rbf2=one_node(4, 2.0)))
    q, v, I = np.array([0.0, 0.5]), np.array([0.0, 0.3]), np.array([0.1, -0.1])
    q_d, v_d, a_d = np.array([0.04, 0.5]), np.array([0.1, 0.0]), np.array([1.0, 0.0])
    T = 0.002
    # joint 1: e = 0.04, e_dot = 0.1
    #   theta = 3 * 0.04^2 + 1 * 0.04^0.5 = 0.0048 + 0.2 = 0.2048
    #   v_z = sat(1 * 0.5 * 0.04^-0.5 * 0.1 = 0.25, 0.2) = 0.2
    #   theta_dot = 3 * 2 * 0.04 * 0.1 + 0.2 = 0.224
    # joint 2: e = 0, e_dot = -0.3: theta = 0, v_z = -w_bar = -0.2, theta_dot = -0.2
    theta = np.array([0.2048, 0.0])
    theta_dot = np.array([0.224, -0.2])
    s = np.array([0.1 + 0.2048, -0.3])
    h1 = math.exp(-(0.5 ** 2 + 0.3 ** 2) / (2 * 4))      # X1 = (q, v)
    h2 = math.exp(-(0.1 ** 2 + 0.1 ** 2 + 0.0 ** 2 + 0.3 ** 2) / (2 * 4))  # X2 = (I, v)
    tau_d = np.array([1.0 * (1.0 + 0.224) + 4.0 * 1.0 * s[0],
                      2.0 * (0.0 - 0.2) + 4.0 * 2.0 * s[1]])   # W = 0, C = 0, g = 0
    eta = tau_d - I
    u_hand = tau_d + 0.5 * v + 5.0 * 0.1 * eta
    W1_hand = T * 2.0 * h1 * s[None, :]                         # k2 = 0: W+ = W + T k1 h s^T
    W2_hand = T * 2.0 * h2 * eta[None, :]
    th, thd = ctrl.surface(q_d - q, v_d - v)
    assert_close(th, theta)
    assert_close(thd, theta_dot)
    assert_close(ctrl.sat_term(q_d - q, v_d - v), [0.2, -0.2])
    u, new = ctrl.update(0.0, Measurement(q, v, I), (q_d, v_d, a_d), ctrl.initial_state(), T)
    assert_close(u, u_hand)
    assert_close(new.W1_hat, W1_hand)
    assert_close(new.W2_hat, W2_hand)


# -- kernel vs numpy reference ----------------------------------------------------------------------

REF_CONTROLLERS = [bound(c) for c in [
    NNController(),
    NNController(nominal=NoNominal(N, inertia=[0.5, 1.0, 3.0]), Lambda=[1.0, 2.0, 3.0], K_me=[1.0, 2.0, 0.5],
                 inputs1=("e", "e_dot", "q_d"), inputs2=("I",), rbf2=RBFLayer.grid(N, nodes=4, width=1.0)),
    NFTSMController(),
    NFTSMController(saturate=False),
    NFTSMController(beta1=[1.0, 2.0, 0.0], beta2=[0.0, 3.0, 7.0], gamma1=[1.0, 2.5, 1.2],
                    gamma2=[0.1, 0.5, 0.9], w_bar=[0.1, 2.0, 50.0], k2=0.0, R_e=2.0, L_e=0.3, K_e=0.1,
                    rbf1=RBFLayer(np.random.default_rng(7).normal(size=(5, 2 * N)), np.linspace(0.5, 4, 5))),
]]


@SETTINGS
@given(seed=st.integers(0, 2**32 - 1), which=st.integers(0, len(REF_CONTROLLERS) - 1),
       T=st.sampled_from([0.0, 1e-4, 1e-3, 0.05]), scale=st.sampled_from([1e-3, 0.3, 1.0, 5.0]))
def test_kernel_matches_numpy_reference(seed, which, T, scale):
    ctrl = REF_CONTROLLERS[which]
    rng = np.random.default_rng(seed)
    x, ref = random_case(rng, scale=scale)
    state = random_weights(ctrl, rng, scale=3.0)
    if isinstance(ctrl.nominal, RigidNominal):
        M, C, g = rigid_terms(x[:N], x[N:2 * N])
    else:
        M, C, g = ctrl.nominal.terms(x[:N], x[N:2 * N])
    u_ref, W1_ref, W2_ref, aux = ref_cascade(ctrl, x, ref, state.W1_hat, state.W2_hat, M, C, g, T)
    u, new = ctrl.update(0.0, split(x), ref, state, T)
    assert_close(u, u_ref, aux["scale"])
    assert_close(new.W1_hat, W1_ref, 1.0 + np.abs(W1_ref).max())
    assert_close(new.W2_hat, W2_ref, 1.0 + np.abs(W2_ref).max())


@SETTINGS
@given(seed=st.integers(0, 2**32 - 1),
       e=st.floats(-1e6, 1e6, allow_nan=False), e_dot=st.floats(-1e6, 1e6, allow_nan=False))
def test_nftsm_surface_matches_reference(seed, e, e_dot):
    rng = np.random.default_rng(seed)
    b1, b2 = rng.uniform(0, 10, 2)
    g1, g2 = rng.uniform(1, 3), rng.uniform(0.05, 0.95)
    wb = rng.uniform(0.01, 5)
    E = np.array([e, 0.0, e, 1e-300])
    Ed = np.array([e_dot, e_dot, 0.0, e_dot])
    for saturate in (True, False):
        c = NFTSMController(nominal=NoNominal(4), beta1=b1, beta2=b2, gamma1=g1, gamma2=g2, w_bar=wb,
                            saturate=saturate)
        th, thd, vz = ref_nftsm(E, Ed, b1, b2, g1, g2, wb, saturate)
        th_k, thd_k = c.surface(E, Ed)
        assert_close(th_k, th, 1.0 + np.abs(th).max())
        assert_close(thd_k, thd, 1.0 + np.abs(thd).max())
        assert_close(c.sat_term(E, Ed), vz, 1.0 + np.abs(vz).max())


def test_rigid_nominal_matches_arm_model_and_is_independent_of_its_data():
    nom = RigidNominal(ARM)
    rng = np.random.default_rng(3)
    for _ in range(5):
        q, v = rng.normal(size=N), rng.normal(size=N)
        M, C, g = nom.terms(q, v)
        Mr, Cr, gr = rigid_terms(q, v)
        assert_close(M, Mr)
        assert_close(C, Cr)
        assert_close(g, gr)
        np.testing.assert_array_equal(M, M.T)
    # the nominal has its own Pinocchio Data: computing through the arm does not change its answer
    q = rng.normal(size=N)
    M1, _, _ = nom.terms(q, np.zeros(N))
    ARM.mass_matrix(rng.normal(size=N))
    M2, _, _ = nom.terms(q, np.zeros(N))
    np.testing.assert_array_equal(M1, M2)


def test_no_nominal_terms():
    M, C, g = NoNominal(3, inertia=2.5).terms(np.zeros(3), np.ones(3))
    np.testing.assert_array_equal(M, 2.5 * np.eye(3))
    assert not C.any() and not g.any()
    M[0, 0] = 99.0  # a copy: the nominal is unchanged
    assert NoNominal(3, inertia=2.5).terms(np.zeros(3), np.ones(3))[0][0, 0] == 2.5


class FakePlant:
    """Stand-in for uvms_pin.plant.Plant: arm + hydro_terms(q, v, t) with M_A, h_A, tau_D, G_B."""

    def __init__(self, arm):
        self.arm = arm
        self.calls = []

    def hydro_terms(self, q, v, t=0.0):
        self.calls.append(t)
        c = np.cos(q)
        return SimpleNamespace(
            M_A=np.diag(1.0 + 0.5 * c ** 2) + 0.1 * np.outer(c, c),
            h_A=0.2 * v * np.abs(v) + 0.1 * np.sin(q),
            tau_D=-0.7 * v * np.abs(v),
            G_B=np.array([0.0, 3.0, 1.0]) * c,
        )


def test_full_nominal_adds_the_plant_hydrodynamics():
    plant = FakePlant(ARM)
    nom = FullNominal(plant)
    rng = np.random.default_rng(4)
    q, v = rng.normal(size=N), rng.normal(size=N)
    M, C, g = nom.terms(q, v)
    H = plant.hydro_terms(q, v)
    Mr, Cr, gr = rigid_terms(q, v)
    assert_close(M, Mr + H.M_A)
    assert_close(C, Cr)
    assert_close(g, gr + H.h_A - H.tau_D - H.G_B)
    assert plant.calls[0] == 0.0
    # and the controller built on it follows the reference law with those terms
    ctrl = bound(NFTSMController(nominal=nom))
    x, ref = random_case(rng)
    state = random_weights(ctrl, rng)
    M, C, g = nom.terms(x[:N], x[N:2 * N])
    u_ref, W1_ref, W2_ref, aux = ref_cascade(ctrl, x, ref, state.W1_hat, state.W2_hat, M, C, g, 1e-3)
    u, new = ctrl.update(0.0, split(x), ref, state, 1e-3)
    assert_close(u, u_ref, aux["scale"])
    assert_close(new.W2_hat, W2_ref, 1.0 + np.abs(W2_ref).max())


def test_full_nominal_rejects_objects_that_are_not_plants():
    with pytest.raises(ParameterError, match="hydro_terms"):
        FullNominal(SimpleNamespace(arm=ARM))


def test_duck_typed_nominal_is_used_and_checked():
    class Custom:
        n = N

        def terms(self, q, v):
            return 3.0 * np.eye(N), 0.1 * np.ones((N, N)), np.arange(N, dtype=float)

    ctrl = bound(NNController(nominal=Custom()))
    rng = np.random.default_rng(5)
    x, ref = random_case(rng)
    st0 = ctrl.initial_state()
    u_ref, *_ , aux = ref_cascade(ctrl, x, ref, st0.W1_hat, st0.W2_hat, *Custom().terms(0, 0), 1e-3)
    assert_close(ctrl.update(0.0, split(x), ref, st0, 1e-3)[0], u_ref, aux["scale"])

    class Bad(Custom):
        def terms(self, q, v):
            return np.eye(N + 1), np.zeros((N, N)), np.zeros(N)

    with pytest.raises(StateError, match="shapes"):
        bound(NNController(nominal=Bad())).update(0.0, split(x), ref, st0, 1e-3)
    with pytest.raises(ParameterError, match="nominal"):
        NNController(nominal=object())


# -- identities -------------------------------------------------------------------------------------

@SETTINGS
@given(seed=st.integers(0, 2**32 - 1), Lam=st.floats(0.0, 50.0))
def test_nn_equals_nftsm_with_linear_surface(seed, Lam):
    """gamma1 = 1, beta2 = 0, beta1 = Lambda turns the NFTSM surface into the linear one."""
    nn = bound(NNController(Lambda=Lam))
    nf = bound(NFTSMController(beta1=Lam, beta2=0.0, gamma1=1.0))
    rng = np.random.default_rng(seed)
    s_nn, s_nf = nn.initial_state(), nf.initial_state()
    for k in range(3):
        x, ref = random_case(rng)
        if k == 1:
            x[:N] = ref[0]  # e = 0 exactly
        u1, s_nn = nn.update(k * 1e-3, split(x), ref, s_nn, 1e-3)
        u2, s_nf = nf.update(k * 1e-3, split(x), ref, s_nf, 1e-3)
        assert_close(u1, u2, 1.0 + np.abs(u1).max())
        assert_close(s_nn.W1_hat, s_nf.W1_hat, 1.0 + np.abs(s_nn.W1_hat).max())
        assert_close(s_nn.W2_hat, s_nf.W2_hat, 1.0 + np.abs(s_nn.W2_hat).max())
    e, ed = rng.normal(size=N), rng.normal(size=N)
    for a, b in zip(nn.surface(e, ed), nf.surface(e, ed)):
        assert_close(a, b, 1.0 + np.abs(a).max())


@SETTINGS
@given(seed=st.integers(0, 2**32 - 1), which=st.integers(0, len(NN_CONTROLLERS) - 1),
       T=st.sampled_from([0.0, 1e-3, 0.1, 3.0]))
def test_weights_frozen_when_k1_and_k2_are_zero(seed, which, T):
    base = NN_CONTROLLERS[which]
    cls = type(base)
    ctrl = bound(cls(nominal=base.nominal, k1=0.0, k2=0.0))
    rng = np.random.default_rng(seed)
    state = random_weights(ctrl, rng, scale=2.0)
    for _ in range(3):
        x, ref = random_case(rng, scale=2.0)
        _, new = ctrl.update(0.0, split(x), ref, state, T)
        np.testing.assert_array_equal(new.W1_hat, state.W1_hat)
        np.testing.assert_array_equal(new.W2_hat, state.W2_hat)
        state = new


def rk4_weights(W, h, z, k1, k2, T, steps=2000):
    """Integrate W' = k1 h z^T - k2 W with h, z held, by RK4 (independent of the closed form)."""
    f = lambda W: k1 * np.outer(h, z) - k2 * W
    dt = T / steps
    for _ in range(steps):
        a = f(W)
        b = f(W + 0.5 * dt * a)
        c = f(W + 0.5 * dt * b)
        d = f(W + dt * c)
        W = W + dt / 6 * (a + 2 * b + 2 * c + d)
    return W


@pytest.mark.parametrize("k1, k2, T", [(50.0, 0.8, 1e-3), (50.0, 0.8, 0.5), (3.0, 20.0, 0.2), (5.0, 0.0, 0.3),
                                       (0.0, 2.0, 0.4)])
def test_weight_update_is_the_exact_zoh_solution(k1, k2, T):
    ctrl = bound(NFTSMController(k1=k1, k2=k2))
    rng = np.random.default_rng(11)
    x, ref = random_case(rng)
    state = random_weights(ctrl, rng)
    M, C, g = rigid_terms(x[:N], x[N:2 * N])
    _, _, _, aux = ref_cascade(ctrl, x, ref, state.W1_hat, state.W2_hat, M, C, g, T)
    _, new = ctrl.update(0.0, split(x), ref, state, T)
    # closed form
    decay = math.exp(-k2 * T)
    phi = T if k2 == 0 else (1 - decay) / k2
    assert_close(new.W1_hat, decay * state.W1_hat + phi * k1 * np.outer(aux["h1"], aux["s"]),
                 1 + np.abs(new.W1_hat).max())
    assert_close(new.W2_hat, decay * state.W2_hat + phi * k1 * np.outer(aux["h2"], aux["eta"]),
                 1 + np.abs(new.W2_hat).max())
    # and the ODE of eq. 17 integrated numerically with h and s (eta) held
    assert_close(new.W1_hat, rk4_weights(state.W1_hat, aux["h1"], aux["s"], k1, k2, T),
                 1 + np.abs(new.W1_hat).max(), tol=1e-10)
    assert_close(new.W2_hat, rk4_weights(state.W2_hat, aux["h2"], aux["eta"], k1, k2, T),
                 1 + np.abs(new.W2_hat).max(), tol=1e-10)


def test_weight_update_over_two_half_periods_equals_one_period():
    """W1's input (h1, s) does not depend on the weights, so the ZOH steps compose exactly."""
    ctrl = bound(NFTSMController())
    rng = np.random.default_rng(12)
    x, ref = random_case(rng)
    state = random_weights(ctrl, rng)
    _, one = ctrl.update(0.0, split(x), ref, state, 0.02)
    _, half = ctrl.update(0.0, split(x), ref, state, 0.01)
    _, two = ctrl.update(0.01, split(x), ref, half, 0.01)
    assert_close(two.W1_hat, one.W1_hat, 1 + np.abs(one.W1_hat).max())


def test_k1_zero_is_legal_and_only_decays_the_weights():
    ctrl = bound(NFTSMController(k1=0.0))
    rng = np.random.default_rng(13)
    state = random_weights(ctrl, rng)
    x, ref = random_case(rng)
    _, new = ctrl.update(0.0, split(x), ref, state, 0.25)
    assert_close(new.W1_hat, math.exp(-0.8 * 0.25) * state.W1_hat)
    _, new0 = ctrl.update(0.0, split(x), ref, ctrl.initial_state(), 0.25)
    assert not new0.W1_hat.any() and not new0.W2_hat.any()  # zero weights stay zero: no network


def test_weight_norm_signals_are_frobenius_norms():
    ctrl = bound(NNController())
    state = random_weights(ctrl, np.random.default_rng(14))
    sig = ctrl.signals(state)
    n1, n2 = sig["w1_norm"], sig["w2_norm"]
    assert abs(n1 - np.linalg.norm(state.W1_hat)) < 1e-12
    assert abs(n2 - np.linalg.norm(state.W2_hat)) < 1e-12


# -- finiteness at the singular and extreme points ---------------------------------------------------

finite = st.floats(-1e6, 1e6, allow_nan=False, allow_infinity=False)
special = st.sampled_from([0.0, 1e-300, -1e-300, 5e-324, 1e6, -1e6])


@SETTINGS
@given(which=st.integers(0, len(CONTROLLERS) - 1), q=st.lists(finite, min_size=N, max_size=N),
       v=st.lists(finite, min_size=N, max_size=N), I=st.lists(finite, min_size=N, max_size=N),
       e=st.lists(st.one_of(special, finite), min_size=N, max_size=N),
       v_d=st.lists(finite, min_size=N, max_size=N), a_d=st.lists(finite, min_size=N, max_size=N),
       period=st.sampled_from([0.0, 1e-3, 0.1]))
def test_voltages_are_finite_for_any_finite_state(which, q, v, I, e, v_d, a_d, period):
    ctrl = CONTROLLERS[which]
    q = np.array(q)
    q_d = q + np.array(e)
    x = np.concatenate([q, v, I])
    state = ctrl.initial_state()
    for _ in range(2):
        u, state = ctrl.update(0.0, split(x), (q_d, np.array(v_d), np.array(a_d)), state, period)
        assert u.shape == (N,) and np.all(np.isfinite(u))
        if isinstance(state, NNState):
            assert np.all(np.isfinite(state.W1_hat)) and np.all(np.isfinite(state.W2_hat))


@pytest.mark.parametrize("ctrl", CONTROLLERS, ids=ctrl_id)
@pytest.mark.parametrize("e, e_dot", [(0.0, 0.7), (0.0, -1e-310), (1e-300, 0.5), (-1e-300, -2.0),
                                      (5e-324, 1e6), (0.0, 0.0), (1e6, 1e6), (-1e6, 3.0)])
def test_voltages_are_finite_at_singular_and_huge_errors(ctrl, e, e_dot):
    q = np.zeros(N)
    v = np.array([0.2, -0.1, 0.3])
    x = np.concatenate([q, v, np.zeros(N)])
    ref = (q + e, v + e_dot, np.zeros(N))
    u, state = ctrl.update(0.0, split(x), ref, ctrl.initial_state(), 1e-3)
    u, state = ctrl.update(1e-3, split(x), ref, state, 1e-3)
    assert np.all(np.isfinite(u))


@SETTINGS
@given(e=st.one_of(special, st.floats(-1e300, 1e300, allow_nan=False)),
       e_dot=st.one_of(special, st.floats(-1e300, 1e300, allow_nan=False)),
       gamma2=st.floats(0.001, 0.999), beta2=st.floats(0.0, 1e3), w_bar=st.floats(1e-3, 1e3))
def test_saturated_term_never_exceeds_w_bar(e, e_dot, gamma2, beta2, w_bar):
    ctrl = NFTSMController(nominal=NoNominal(1), beta2=beta2, gamma2=gamma2, w_bar=w_bar)
    E, Ed = np.array([e]), np.array([e_dot])
    v_z = ctrl.sat_term(E, Ed)
    assert np.all(np.isfinite(v_z)) and abs(v_z[0]) <= w_bar
    theta, theta_dot = ctrl.surface(E, Ed)
    assert np.all(np.isfinite(theta)) and np.all(np.isfinite(theta_dot))
    if e == 0.0:  # the limit of the argument: +-w_bar sign(e_dot), 0 when e_dot = 0
        assert v_z[0] == (w_bar * np.sign(e_dot) if beta2 > 0 else 0.0)
    if e_dot == 0.0:
        assert v_z[0] == 0.0


def test_plain_ftsm_is_clipped_to_a_finite_bound_at_e_zero():
    ctrl = NFTSMController(nominal=NoNominal(2), saturate=False)
    v_z = ctrl.sat_term(np.zeros(2), np.array([0.3, -0.3]))
    np.testing.assert_array_equal(v_z, [FTSM_BOUND, -FTSM_BOUND])
    # away from the singularity it is the plain term, unclipped by w_bar
    v_z = ctrl.sat_term(np.array([1e-4, 0.0]), np.array([1.0, 0.0]))
    assert abs(v_z[0] - 5 * 0.6 * 1e-4 ** -0.4) < 1e-9 and v_z[0] > 0.5


def test_ftsm_bound_sets_the_clip_of_the_unsaturated_term_only():
    e, ed = np.array([0.0, 1e-3, 0.5]), np.array([2.0, -1.0, 0.1])
    c = NFTSMController(nominal=NoNominal(3), saturate=False, ftsm_bound=10.0)
    raw = 5 * 0.6 * np.abs(e[1:]) ** -0.4 * ed[1:]
    assert_close(c.sat_term(e, ed), [10.0, max(raw[0], -10.0), raw[1]])
    # with saturation on, the clip is w_bar whatever ftsm_bound is
    c = NFTSMController(nominal=NoNominal(3), ftsm_bound=10.0)
    assert_close(c.sat_term(e, ed), [0.5, -0.5, raw[1]])
    with pytest.raises(ParameterError, match="ftsm_bound"):
        NFTSMController(nominal=NoNominal(3), saturate=False, ftsm_bound=0.0)


def test_clipped_power_product_resolves_overflow_in_log_space():
    # |e|^(gamma2 - 1) overflows (5e-324^-0.99 > 1.8e308) but the product is small: compare with Decimal
    getcontext().prec = 60
    c, x, k, d = 0.05, 5e-324, -0.99, 1e-320
    exact = Decimal(c) * Decimal(x) ** Decimal(k) * Decimal(d)
    got = clipped_power_product(c, x, k, d, 1e300)
    assert math.isfinite(got)
    assert abs(Decimal(got) - exact) <= Decimal(1e-12) * abs(exact)
    assert clipped_power_product(c, x, k, d, 1e-3) == 1e-3  # clipped when above the bound
    assert clipped_power_product(0.0, 0.0, -0.5, 1.0, 1.0) == 0.0  # 0 * inf resolved as 0
    assert clipped_power_product(2.0, 0.0, -0.5, 0.0, 1.0) == 0.0
    assert clipped_power_product(2.0, 0.0, -0.5, -1e-300, 1.0) == -1.0
    assert clipped_power_product(2.0, 1e300, 1.5, 1e300, 1e100) == 1e100  # overflow of |e|^gamma1


@pytest.mark.parametrize("make", [PDController, NNController, NFTSMController])
def test_no_controller_returns_a_non_finite_command_for_a_finite_input(make):
    """A huge but finite measurement overflows the laws: the public update raises a StateError naming the
    overflow instead of returning inf or NaN; a moderate one gives a finite command. Negative, NaN and
    infinite periods are refused the same way by every controller."""
    from uvms_pin.paper import paper_plant
    bound = make().bind(paper_plant().layout)
    state = bound.initial_state()
    zero = (np.zeros(3), np.zeros(3), np.zeros(3))
    for size, finite in ((1e300, False), (0.3, True)):
        big = np.full(3, size)
        try:
            u, _ = bound.update(0.0, Measurement(big, big, big), zero, state, 1e-3)
        except StateError as exc:
            assert not finite and "overflowed" in str(exc)
        else:
            assert np.all(np.isfinite(u)), u
    for period in (-1e-3, np.nan, np.inf):
        with pytest.raises(ParameterError, match="period"):
            bound.update(0.0, Measurement(*zero), zero, state, period)
