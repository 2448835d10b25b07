"""The paper's run with docs/model.md's defaults, built by :func:`uvms_pin.config.build`.

- plant: the packaged 3-link arm in still water (rho = 1025), Table I DC motors,
  the 200 N m transient on joint 1 at t = 1.7 s (docs/model.md §3);
- reference: the end-effector helix of docs/model.md §4, elbow-up inverse kinematics;
- controllers: PD (Kp = Kd = 300), NN (Lambda = 5) and NN-NFTSM (beta = 5,
  gamma1 = 1.5, gamma2 = 0.6, w_bar = 0.5), all with alpha1 = alpha2 = 200,
  k1 = 50, k2 = 0.8, 7 RBF nodes on [-1.5, 1.5], b = 3;
- simulation: RK4, dt = 1 ms, control period 1 ms, 10 s.

The controllers' nominal model is a *separate* copy of the rigid arm in air,
built from the robot description: they never see the plant's objects or its
hydrodynamic parameters.

Every number comes from :func:`uvms_pin.config.paper_spec` (itself the
library's defaults), and every object from :func:`uvms_pin.config.build`, so
``uvms-pin compare examples/scenarios/paper.toml`` and :func:`run_paper` give
identical metrics.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace

from .ahead import compile_ahead
from .control import CascadeGains, NFTSMSurface
from .config import (ControllerSpec, RunSpec, Scenario, build, build_controllers, build_plant, build_reference,
                     paper_spec)
from .physics.hydro import HydroParams
from .physics.actuation import MotorParams
from .plant.plant import Plant
from .reference import Helix, JointReference
from .sim.simulate import compare

__all__ = ["paper_scenario", "paper_spec", "ablation_spec", "paper_plant", "paper_reference", "paper_controllers",
           "ablation_controllers", "run_paper", "PAPER_LABELS"]

#: The order in which the paper's controllers are compared.
PAPER_LABELS = ("PD", "NN", "NN-NFTSM")


def paper_scenario() -> Scenario:
    """The paper's scenario, :meth:`uvms_pin.config.Scenario.paper`."""
    return Scenario.paper()


def ablation_spec() -> RunSpec:
    """NN-NFTSM and the variants that each remove one part of it (``examples/scenarios/ablation.toml``).

    - ``NN-NFTSM``: the full method;
    - ``no network (k1 = 0)``: the adaptive RBF terms switched off;
    - ``no saturation (FTSM)``: the plain fast terminal derivative, eq. 8;
    - ``linear surface (NN)``: the fast terminal surface replaced by ``Lambda e``;
    - ``boundary layer (phi = 1e-4)``: the terminal term smoothed within 1e-4 rad of e = 0 (an option the
      paper does not have: what the method's chattering costs, docs/model.md §5).
    """
    return replace(paper_spec(), name="ablation", description="NN-NFTSM and the variants that each remove one part of it",
                   controllers={"NN-NFTSM": ControllerSpec("nftsm"),
                                "no network (k1 = 0)": ControllerSpec("nftsm", gains=CascadeGains(k1=0.0)),
                                "no saturation (FTSM)": ControllerSpec("nftsm", surface=NFTSMSurface(saturate=False)),
                                "linear surface (NN)": ControllerSpec("nn"),
                                "boundary layer (phi = 1e-4)": ControllerSpec(
                                    "nftsm", surface=NFTSMSurface(boundary_layer=1e-4))})


def paper_plant(arm=None, *, hydro: HydroParams | None = None, motors: MotorParams | None = None,
                disturbance="paper") -> Plant:
    """The plant of the paper's simulation (docs/model.md §1-§3); each argument replaces one part.

    Parameters
    ----------
    arm : ArmModel, optional
        Used as it is instead of the paper's arm.
    hydro : HydroParams, optional
    motors : MotorParams, optional
    disturbance : profile, None or "paper"
        None: no disturbance.
    """
    spec = paper_spec()
    parts = {"hydro": hydro, "motors": motors}
    spec = replace(spec, **{k: v for k, v in parts.items() if v is not None})
    if not (isinstance(disturbance, str) and disturbance == "paper"):
        spec = replace(spec, disturbance=() if disturbance is None else (disturbance,))
    return build_plant(spec, robot=arm)


def paper_reference(arm=None, helix: Helix | None = None) -> JointReference:
    """Joint references of the paper's helix (docs/model.md §4), or of ``helix``, on ``arm`` if given."""
    spec = paper_spec()
    if helix is not None:
        spec = replace(spec, reference=replace(spec.reference, helix=helix))
    return build_reference(spec, robot=arm)


def paper_controllers(nominal=None) -> dict:
    """``{"PD": ..., "NN": ..., "NN-NFTSM": ...}`` with Table I / docs/model.md §5 gains.

    Parameters
    ----------
    nominal : nominal model, optional
        For the two NN controllers; default: each gets its own copy of the rigid arm in air.
    """
    return build_controllers(paper_spec(), PAPER_LABELS, nominal=nominal)


def ablation_controllers(nominal=None) -> dict:
    """The controllers of :func:`ablation_spec` (``nominal``: one nominal model for all, default their own)."""
    return build_controllers(ablation_spec(), nominal=nominal)


def run_paper(*, dt: float = 1e-3, control_period: float | None = None, integrator: str = "rk4",
              controllers: dict | None = None, plant: Plant | None = None, progress=None, **kwargs) -> dict:
    """Run the paper's comparison; returns ``{label: Results}`` in the paper's order.

    ``dt``, ``control_period``, ``integrator`` and ``duration``,
    ``initial_offset``, ``bounds`` (in ``kwargs``) set the spec's simulation;
    other ``kwargs`` (``on_divergence``, ...) go to :func:`~uvms_pin.sim.simulate.compare`.
    """
    spec = paper_spec()
    sim = {k: kwargs.pop(k) for k in ("duration", "initial_offset", "bounds") if k in kwargs}
    spec = replace(spec, simulation=replace(spec.simulation, dt=dt, control_period=control_period,
                                            integrator=integrator, **sim))
    if isinstance(controllers, Mapping):       # the caller's own objects: nothing to compile ahead
        built = build(spec, controllers=controllers)
    else:
        controllers = None if controllers is None else list(controllers)
        with compile_ahead(spec if controllers is None else spec.select(controllers)) as ahead:
            built = build(spec, controllers=controllers)         # empty numba cache: the controllers compile
            ahead.compile_plant(built.plant if plant is None else plant)    # in a 2nd process, the plant here
    reference = built.reference if plant is None else build_reference(spec, robot=plant.arm.copy())
    return compare(built.plant if plant is None else plant, built.controllers, reference, progress=progress,
                   **built.simulate_kwargs, **kwargs)
