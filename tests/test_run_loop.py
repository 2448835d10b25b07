"""The controllers' compiled loop (``run_loop``, the simulator's fast path) equals the ``update_trusted`` loop bit
for bit: the same states, inputs, signals, and the same message where a run stops."""

import numpy as np
import pytest

from uvms_pin import DirectTorque, MotorParams
from uvms_pin.control import FullNominal, Measurement, NFTSMController, NNController, NoNominal, PDController
from uvms_pin.errors import SimulationInterrupted
from uvms_pin.paper import paper_plant, paper_reference
from uvms_pin.sim.simulate import DivergenceBounds, simulate

FIELDS = ("q", "v", "z", "u", "u_cmd", "t")


@pytest.fixture(scope="module")
def setup():
    plant = paper_plant()
    return plant, paper_reference(plant.arm.copy())


class General:
    """A controller whose bound form has no ``run_loop``: the simulator then calls ``update_trusted``."""

    def __init__(self, inner):
        self.inner, self.label = inner, inner.label

    def bind(self, layout):
        bound = self.inner.bind(layout)

        class Bound:
            label, n = bound.label, bound.n
            initial_state = staticmethod(bound.initial_state)
            update_trusted = staticmethod(bound.update_trusted)
            signals = staticmethod(bound.signals)
        return Bound()


class NaNReference:
    """The paper's reference with ``q_d`` NaN from row ``k`` on."""

    def __init__(self, ref, k):
        self.ref, self.k, self.duration, self.path = ref, k, ref.duration, ref.path

    def sample_many(self, ts):
        Q, V, A = self.ref.sample_many(ts)
        Q = Q.copy()
        Q[self.k:] = np.nan
        return Q, V, A


def assert_same_runs(a, b):
    assert a.status == b.status and a.message == b.message and len(a) == len(b)
    for f in FIELDS:
        x, y = getattr(a, f), getattr(b, f)
        assert x.shape == y.shape and x.tobytes() == y.tobytes(), f
    assert list(a.signals) == list(b.signals)
    for s in a.signals:
        assert a.signals[s].tobytes() == b.signals[s].tobytes(), s


MAKERS = {"PD": PDController, "NN": NNController, "NN-NFTSM": NFTSMController,
          "NN none": lambda: NNController(nominal=lambda robot: NoNominal(3, inertia=0.5)),
          "NN-NFTSM layer": lambda: NFTSMController(boundary_layer=1e-3, freeze_adaptation=40.0)}


@pytest.mark.parametrize("period", [1e-3, 3e-3], ids=["T=dt", "T=3dt"])
@pytest.mark.parametrize("name", list(MAKERS))
def test_the_compiled_loop_equals_the_update_trusted_loop_bit_for_bit(setup, name, period):
    plant, ref = setup
    kw = {"duration": 0.3, "control_period": period, "initial_offset": [0.05, -0.03, 0.02]}
    fast = simulate(plant, MAKERS[name](), ref, **kw)
    general = simulate(plant, General(MAKERS[name]()), ref, **kw)
    assert_same_runs(fast, general)
    assert fast.status == "complete" and np.all(np.isfinite(fast.u))
    if name != "PD":
        assert sorted(fast.signals) == ["w1_norm", "w2_norm"] and fast.signals["w1_norm"][-1] > 0.0
    bound = MAKERS[name]().bind(plant.layout)                        # the fast run took the compiled loop
    assert bound.run_loop(bound.initial_state(), plant.state(np.zeros(3)), ref.sample_many(np.zeros(3)), period,
                          2) is not None


@pytest.mark.parametrize("make", [PDController, NFTSMController], ids=["PD", "NN-NFTSM"])
def test_a_voltage_limit_runs_compiled_and_equals_the_drive_of_the_update_trusted_loop(make):
    """The drive's voltage limit is applied in the compiled loop (U clipped, U_cmd not); a current
    limit keeps the update_trusted loop (its drive predicts the period with the plant)."""
    limited = paper_plant(motors=MotorParams(n=3, u_max=[24.0, 30.0, 12.0]))
    ref = paper_reference(limited.arm.copy())
    kw = {"duration": 0.2, "control_period": 2e-3, "initial_offset": [0.1, -0.05, 0.05]}
    fast = simulate(limited, make(), ref, **kw)
    assert_same_runs(fast, simulate(limited, General(make()), ref, **kw))
    lim = np.array([24.0, 30.0, 12.0])
    assert np.abs(fast.u_cmd[:, 0]).max() > 24.0 and np.any(fast.u != fast.u_cmd)
    assert fast.u.tobytes() == np.clip(fast.u_cmd, -lim, lim).tobytes()


def test_pd_on_direct_torque_runs_compiled_too(setup):
    """No actuator state (nz = 0) and a torque limit: the same rows as the update_trusted loop."""
    plant, ref = setup
    torque = plant.replace(actuation=DirectTorque(tau_max=[30.0, 4.0, 5.0]))
    assert torque.layout.nz == 0
    kw = {"duration": 0.2, "initial_offset": [0.1, -0.05, 0.05]}
    fast = simulate(torque, PDController(), ref, **kw)
    assert_same_runs(fast, simulate(torque, General(PDController()), ref, **kw))
    assert fast.z.shape == (201, 0) and np.any(fast.u != fast.u_cmd)


def test_the_full_nominal_runs_compiled_too(setup):
    plant, ref = setup
    def make():
        return NFTSMController(nominal=FullNominal(plant))

    bound = make().bind(plant.layout)
    assert bound.run_loop(bound.initial_state(), plant.state(np.zeros(3)), ref.sample_many(np.zeros(3)), 1e-3,
                          2) is not None
    assert_same_runs(simulate(plant, make(), ref, duration=0.1), simulate(plant, General(make()), ref, duration=0.1))


def test_run_update_is_update_trusted_step_by_step(setup):
    """The run's in-place state and rows equal the immutable states of update_trusted at every step."""
    plant, ref = setup
    bound = NFTSMController().bind(plant.layout)
    steps = 40
    Qd, Vd, Ad = ref.sample_many(np.arange(steps + 1) * 1e-3)
    rng = np.random.default_rng(7)
    x = np.empty(9)
    state = bound.initial_state()
    run = bound.run_loop(state, x, (Qd, Vd, Ad), 1e-3, steps)
    assert run.signal_names == tuple(bound.signals(state))
    for k in range(steps + 1):
        x[:] = np.concatenate([Qd[k] + rng.normal(0, 0.05, 3), rng.normal(0, 0.3, 3), rng.normal(0, 1.0, 3)])
        u, state = bound.update_trusted(0.0, Measurement(x[:3], x[3:6], x[6:]), (Qd[k], Vd[k], Ad[k]), state,
                                        1e-3)
        assert run.update(k) == 0
        assert run.u.tobytes() == u.tobytes() and run.U[k].tobytes() == u.tobytes() == run.U_cmd[k].tobytes()
        assert run.state[0].tobytes() == state.W1_hat.tobytes() and run.state[1].tobytes() == state.W2_hat.tobytes()
        sig = bound.signals(state)
        assert run.S[k].tolist() == [sig["w1_norm"], sig["w2_norm"]]
    assert np.all(np.isnan(run.U[steps + 1:]))


@pytest.mark.parametrize("make", [PDController, NFTSMController], ids=["PD", "NN-NFTSM"])
def test_a_non_finite_reference_stops_both_loops_with_the_same_message(setup, make):
    plant, ref = setup
    bad = NaNReference(ref, 50)
    kw = {"duration": 0.1, "on_divergence": "return"}
    fast, general = simulate(plant, make(), bad, **kw), simulate(plant, General(make()), bad, **kw)
    assert_same_runs(fast, general)
    assert len(fast) == 50 and fast.meta["cause"] == general.meta["cause"] == "controller"
    assert "the controller failed at t = 0.05 s" in fast.message and "non-finite entries in ref" in fast.message


def test_an_overflowing_pd_command_stops_both_loops_with_the_same_message(setup):
    plant, ref = setup
    def make():
        return PDController(Kp=1e308, Kd=1e308)

    kw = {"duration": 0.05, "initial_offset": [-2.0, 0.0, 0.0], "on_divergence": "return",
          "bounds": DivergenceBounds(q=1e300, v=1e300, I=1e300)}
    fast, general = simulate(plant, make(), ref, **kw), simulate(plant, General(make()), ref, **kw)
    assert_same_runs(fast, general)
    assert len(fast) == 0 and "the command is not finite: [inf" in fast.message


def test_an_interrupt_keeps_the_same_rows_in_both_loops(setup):
    plant, ref = setup

    def progress(f):
        if f >= 0.5:
            raise KeyboardInterrupt

    runs = []
    for c in (NFTSMController(), General(NFTSMController())):
        with pytest.raises(SimulationInterrupted) as info:
            simulate(plant, c, ref, duration=0.1, progress=progress)
        runs.append(info.value.results)
    assert_same_runs(*runs)
    assert runs[0].status == "interrupted" and 0 < len(runs[0]) < 101


def test_run_loop_declines_where_the_compiled_loop_does_not_apply(setup):
    plant, ref = setup
    x = plant.state(np.zeros(3))
    refs = ref.sample_many(np.zeros(3))
    for make in (PDController, NFTSMController):
        bound = make().bind(plant.layout)
        bound.geometry.euclidean = False                   # a continuous joint: difference() in Python
        assert bound.run_loop(bound.initial_state(), x, refs, 1e-3, 2) is None

    class Custom:                                          # a user's nominal model: its terms are checked
        n, nq = 3, 3

        def terms(self, q, v):
            return np.eye(3), np.zeros((3, 3)), np.zeros(3)

    bound = NNController(nominal=Custom()).bind(plant.layout)
    assert bound.run_loop(bound.initial_state(), x, refs, 1e-3, 2) is None


# -- the floating UVMS: station keeping + the cascade law on the arm, one compiled call per control step ------
@pytest.fixture(scope="module")
def uvms():
    from uvms_pin.config import build
    from uvms_pin.config.uvms_scenario import uvms_rexrov_spec
    return build(uvms_rexrov_spec())


@pytest.mark.parametrize("name, period", [("NN", None), ("NN-NFTSM", None), ("NN-NFTSM", 3e-3)])
def test_the_uvms_compiled_loop_equals_the_update_trusted_loop_bit_for_bit(uvms, name, period):
    ctrl = uvms.controllers[name]
    kw = {**uvms.simulate_kwargs, "duration": 0.3, **({} if period is None else {"control_period": period})}
    bound = ctrl.bind(uvms.plant.layout)
    Q, V, A = uvms.reference.sample_many(np.arange(3) * 1e-3)
    assert bound.run_loop(bound.initial_state(), np.zeros(uvms.plant.layout.nx), (Q, V, A), 1e-3, 2) is not None
    fast = simulate(uvms.plant, ctrl, uvms.reference, **kw)
    slow = simulate(uvms.plant, General(ctrl), uvms.reference, **kw)
    assert fast.status == "complete" and np.ptp(fast.signals["wrench_norm"]) > 0.0
    assert_same_runs(fast, slow)


def test_the_uvms_compiled_loop_declines_a_pd_arm_and_the_feed_forward(uvms):
    from uvms_pin.control import StationKeeping, UVMSController

    layout = uvms.plant.layout
    Q, V, A = uvms.reference.sample_many(np.arange(3) * 1e-3)
    x = np.zeros(layout.nx)
    pd = uvms.controllers["PD"].bind(layout)
    assert pd.run_loop(pd.initial_state(), x, (Q, V, A), 1e-3, 2) is None
    ff = UVMSController(StationKeeping(feedforward=True), NFTSMController()).bind(layout)
    assert ff.run_loop(ff.initial_state(), x, (Q, V, A), 1e-3, 2) is None


def test_a_non_finite_uvms_reference_stops_both_loops_with_the_same_message(uvms):
    ctrl = uvms.controllers["NN-NFTSM"]
    kw = {**uvms.simulate_kwargs, "duration": 0.05, "on_divergence": "return"}
    ref = NaNReference(uvms.reference, 20)
    fast = simulate(uvms.plant, ctrl, ref, **kw)
    slow = simulate(uvms.plant, General(ctrl), ref, **kw)
    assert fast.status == "diverged" and len(fast) == 20
    assert_same_runs(fast, slow)


def test_the_results_own_their_memory_not_the_run_buffers(setup):
    """The compiled loop writes into a run buffer and the stepper's; the Results copy out of them, so that
    writing into one result cannot change another's arrays (or a buffer a later run reuses)."""
    plant, ref = setup
    res = simulate(plant, NFTSMController(), ref, duration=0.05)
    arrays = [res.q, res.v, res.z, res.u, res.u_cmd, res.p, res.delta, *res.signals.values()]
    assert all(a.flags["OWNDATA"] and a.base is None for a in arrays)
