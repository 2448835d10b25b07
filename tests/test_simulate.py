"""The fixed-step loop: digital hold, validation, divergence and interruption keep what was computed."""

import numpy as np
import pytest

import uvms_pin as up
from uvms_pin.control import NFTSMController, PDController
from uvms_pin.paper import paper_plant, paper_reference
from uvms_pin.sim.simulate import DivergenceBounds, compare, simulate


@pytest.fixture(scope="module")
def setup():
    plant = paper_plant()
    return plant, paper_reference(plant.arm.copy())


def test_shapes_and_start_at_rest(setup):
    plant, ref = setup
    r = simulate(plant, PDController(), ref, duration=0.2)
    assert len(r) == 201 and r.q.shape == (201, 3) and r.p.shape == (201, 3)
    np.testing.assert_allclose(r.t[-1], 0.2, atol=1e-15)
    np.testing.assert_array_equal(r.q[0], r.q_d[0])          # starts on the reference, at rest
    assert np.all(r.v[0] == 0) and np.all(r.I[0] == 0)
    np.testing.assert_allclose(r.p[5], plant.arm.ee_position(r.q[5]), atol=1e-14)
    np.testing.assert_allclose(r.p_d, ref.path.position(r.t), atol=1e-15)
    assert r.meta["status"] == "complete" and r.meta["dt"] == 1e-3


def test_control_is_held_over_the_period(setup):
    plant, ref = setup
    r = simulate(plant, PDController(), ref, duration=0.1, control_period=5e-3)
    U = r.u[:100].reshape(20, 5, 3)
    assert np.all(U == U[:, :1, :])                            # constant inside each period
    assert not np.all(U[1:, 0] == U[:-1, 0])                   # and it changes between periods
    with pytest.raises(up.ParameterError, match="whole multiple"):
        simulate(plant, PDController(), ref, duration=0.1, control_period=1.5e-3)
    with pytest.raises(up.ParameterError, match="whole number of steps"):
        simulate(plant, PDController(), ref, duration=0.1005, dt=1e-3)
    with pytest.raises(up.StepSizeError, match="too large"):
        simulate(plant, PDController(), ref, duration=1.0, dt=0.5, control_period=0.5)


def test_initial_offset(setup):
    plant, ref = setup
    off = np.array([0.02, -0.01, 0.03])
    r = simulate(plant, PDController(), ref, duration=0.05, initial_offset=off)
    np.testing.assert_allclose(r.q[0], r.q_d[0] + off, atol=0)
    with pytest.raises(up.ParameterError, match="initial_offset"):
        simulate(plant, PDController(), ref, duration=0.05, initial_offset=[0.1, 0.2])


def test_divergence_keeps_partial_results(setup):
    """The unsaturated FTSM derivative is singular at e = 0, where the run starts: it blows up."""
    plant, ref = setup
    ctrl = NFTSMController(saturate=False)
    with pytest.raises(up.SimulationDiverged) as info:
        simulate(plant, ctrl, ref, duration=1.0)
    err = info.value
    assert "diverged" in str(err) and err.time >= 0.0
    res = err.results
    assert res.status == "diverged" and 1 <= len(res) < 1001
    assert np.all(np.isfinite(res.q)) and np.all(np.isfinite(res.u))
    again = simulate(plant, ctrl, ref, duration=1.0, on_divergence="return")
    assert again.status == "diverged" and np.array_equal(again.q, res.q)


def test_bounds_name_the_quantity(setup):
    plant, ref = setup
    with pytest.raises(up.SimulationDiverged, match=r"I\[joint\d\] = .* exceeds the bound") as info:
        simulate(plant, PDController(), ref, duration=0.5, bounds=DivergenceBounds(I=1.0))
    assert info.value.results.I.shape[1] == 3
    assert np.abs(info.value.results.I).max() <= 1.0


def test_interruption_keeps_partial_results(setup):
    plant, ref = setup

    def stop_at_half(frac):
        if frac >= 0.5:
            raise KeyboardInterrupt

    with pytest.raises(up.SimulationInterrupted) as info:
        simulate(plant, PDController(), ref, duration=0.2, progress=stop_at_half)
    res = info.value.results
    assert res.status == "interrupted" and 50 <= len(res) <= 101
    full = simulate(plant, PDController(), ref, duration=0.2)
    np.testing.assert_array_equal(res.q, full.q[:len(res)])


def test_compare_and_labels(setup):
    plant, ref = setup
    out = compare(plant, {"a": PDController(), "b": PDController(Kp=100)}, ref, duration=0.05)
    assert list(out) == ["a", "b"] and out["a"].controller == "a"
    with pytest.raises(up.ParameterError, match="distinct"):
        compare(plant, [PDController(), PDController()], ref, duration=0.05)


def test_semi_implicit_euler_loop_runs(setup):
    plant, ref = setup
    a = simulate(plant, PDController(), ref, duration=0.3, integrator="semi_implicit_euler")
    b = simulate(plant, PDController(), ref, duration=0.3)
    assert a.meta["integrator"] == "semi_implicit_euler"
    np.testing.assert_allclose(a.q, b.q, atol=1e-3)
    with pytest.raises(up.ParameterError, match="integrator"):
        simulate(plant, PDController(), ref, duration=0.1, integrator="euler")


@pytest.mark.parametrize("integrator", ["rk4", "semi_implicit_euler"])
def test_compiled_stages_equal_the_integrators_bit_for_bit(setup, integrator):
    """simulate steps this plant in compiled stages (uvms_pin.plant.stepper); a loop of the public
    integrator functions, with the same controller outputs and the plant's pulse (the paper's, moved
    into the run), gives the same states to the last bit."""
    from uvms_pin.control.base import Measurement
    from uvms_pin.plant.stepper import compiled_stepper
    from uvms_pin.sim.integrators import STEPPERS
    plant, ref = setup
    pulse = up.Pulse(5.0, start=0.02, duration=0.03)
    pulsed = plant.replace(disturbance=pulse)
    res = simulate(pulsed, NFTSMController(), ref, duration=0.06, integrator=integrator)
    assert np.any(res.delta[30] != 0) and np.all(res.delta[10] == 0)
    assert compiled_stepper(plant, integrator, np.zeros(9), 1, np.full(9, np.inf)) is not None
    bound = NFTSMController().bind(plant.layout)
    state = bound.initial_state()
    x = res.q[0].tolist() + res.v[0].tolist() + res.z[0].tolist()
    x = np.array(x)
    Qd, Vd, Ad = ref.sample_many(res.t)
    step = STEPPERS[integrator]
    for k in range(len(res.t) - 1):
        u, state = bound.update(res.t[k], Measurement(x[:3], x[3:6], x[6:]), (Qd[k], Vd[k], Ad[k]), state, 1e-3)
        np.testing.assert_array_equal(u, res.u[k])
        x = step(pulsed, res.t[k], x, u, 1e-3)
        np.testing.assert_array_equal(x, np.concatenate([res.q[k + 1], res.v[k + 1], res.z[k + 1]]))


class _FailingAt:
    """Wraps a controller; from step ``k`` on the state's weights are NaN (an adaptive state gone bad)."""

    def __init__(self, inner, k):
        self.inner, self.k, self.label = inner, k, "failing"

    def bind(self, layout):
        bound = self.inner.bind(layout)
        k, calls = self.k, [0]

        class Bound:
            def initial_state(self):
                return bound.initial_state()

            def update_trusted(self, t, meas, ref, state, period):
                calls[0] += 1
                if calls[0] > k:
                    state = type(state)(*(np.full_like(w, np.nan) for w in state))
                return bound.update_trusted(t, meas, ref, state, period)

            def signals(self, state):
                return bound.signals(state)
        return Bound()


def test_a_controller_failure_ends_the_run_like_a_divergence(setup):
    """The NN-NFTSM kernel refuses non-finite weights at the 31st update: the run keeps rows 0..29 (each
    with the input that was applied), says why, and raises SimulationDiverged when asked to."""
    plant, ref = setup
    res = simulate(plant, _FailingAt(NFTSMController(), 30), ref, duration=0.1, on_divergence="return")
    assert res.status == "diverged" and res.meta["cause"] == "controller" and len(res) == 30
    assert "the controller failed at t = 0.03 s" in res.message and "non-finite" in res.message
    assert np.all(np.isfinite(res.u)) and np.all(np.isfinite(res.q))
    with pytest.raises(up.SimulationDiverged) as info:
        simulate(plant, _FailingAt(NFTSMController(), 30), ref, duration=0.1)
    assert len(info.value.results) == 30 and info.value.results.meta["cause"] == "controller"


def test_a_run_too_big_for_memory_is_refused_with_the_figure(setup):
    plant, ref = setup
    with pytest.raises(up.InsufficientMemoryError, match="GB"):
        simulate(plant, PDController(), ref, duration=1e6, dt=1e-6)
