"""``uvms-pin warmup``: every kernel a run uses is compiled (or loaded from numba's cache) and listed."""

from __future__ import annotations

import pytest

from uvms_pin import cli
from uvms_pin.cli.warmup import compiled_kernels, warm_up
from uvms_pin.config import paper_spec
from uvms_pin.errors import ParameterError

#: Kernels the paper's and the UVMS's runs call from Python (plant, hydrodynamics, controllers, thrusters): the
#: paper's controllers run through their compiled loop (``*_run_step``), the UVMS's NN arms through
#: ``uvms_run_step`` (``cascade_law`` inside both), its PD arm through ``pd_law``. A kernel that only a compiled
#: caller calls is not listed once that caller comes from the cache, so none such is expected here.
EXPECTED = ("uvms_pin.plant.kernels.rk4_stage", "uvms_pin.plant.kernels.rk4_stage_vehicle",
            "uvms_pin.plant.kernels.hydro_into", "uvms_pin.control.kernels.pd_law",
            "uvms_pin.control.kernels.pd_run_step", "uvms_pin.control.kernels.cascade_run_step",
            "uvms_pin.control.kernels.uvms_run_step",
            "uvms_pin.control.vehicle_kernels.station_law", "uvms_pin.physics.thrusters.poly_thrusts")


def test_warmup_runs_both_scenarios_and_names_the_kernels(capsys):
    code = cli.main(["warmup", "--steps", "3"])
    out = capsys.readouterr().out
    assert code == 0
    assert "paper: PD, NN, NN-NFTSM (3 steps each)" in out and "uvms_rexrov: PD, NN, NN-NFTSM" in out
    listed = [line.split()[0] for line in out.splitlines() if line.startswith("  uvms_pin.")]
    assert set(EXPECTED) <= set(listed), out
    assert f"{len(listed)} kernels (" in out


def test_compiled_kernels_count_each_signature_once():
    kernels = warm_up([paper_spec().select(["PD"])], steps=2, say=lambda s: None)
    assert "uvms_pin.plant.kernels.rk4_stage" in kernels and "uvms_pin.control.kernels.pd_run_step" in kernels
    assert kernels == compiled_kernels()
    for name, (new, cached) in kernels.items():
        assert new >= 0 and cached >= 0 and new + cached >= 1, name


def test_warmup_rejects_a_step_count_below_one(capsys):
    with pytest.raises(ParameterError, match="steps >= 1"):
        warm_up([paper_spec()], steps=0)
    assert cli.main(["warmup", "--steps", "0"]) == 2
    assert "--steps 10" in capsys.readouterr().err


def test_warmup_compiles_the_plants_here_and_hands_every_scenario_to_one_second_process(monkeypatch):
    """On an empty cache: one second process gets all the scenarios, this process compiles each plant's
    stepper (with the scenario's integrator) inside its block, and the runs come after the block."""
    import uvms_pin.ahead as ahead
    from uvms_pin.config import uvms_rexrov_spec

    seen = []

    class Recorder:
        def __init__(self, specs):
            seen.append(("specs", [s.name for s in specs], [s.simulation.duration for s in specs]))
            self.started = False

        def __enter__(self):
            self.started = True
            return self

        def compile_plant(self, plant, integrator):
            seen.append(("plant", plant.layout.nv, integrator))
            return True

        def __exit__(self, *exc):
            seen.append(("exit",))

    monkeypatch.setattr(ahead, "CompileAhead", Recorder)
    said = []
    specs = [paper_spec().select(["PD"]), uvms_rexrov_spec().select(["PD"])]
    warm_up(specs, steps=2, say=said.append)
    assert seen == [("specs", ["paper", "uvms_rexrov"], [2e-3, 2e-3]), ("plant", 3, "rk4"), ("plant", 9, "rk4"),
                    ("exit",)]
    assert said[0].startswith("  the controllers' kernels were compiled in a second process meanwhile")
    assert said[1].startswith("  paper: PD (2 steps each)") and said[2].startswith("  uvms_rexrov: PD (2 steps")
    seen.clear()
    warm_up(specs[:1], steps=2, say=lambda s: None, ahead=False)
    assert seen == [("specs", ["paper"], [2e-3])]           # built, never entered: no second process
