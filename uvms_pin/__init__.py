"""uvms_pin: dynamics and control of underwater vehicle-manipulator systems on Pinocchio.

Quick start::

    import uvms_pin as up
    arm = up.load_arm()                 # the paper's 3-link arm (MODEL.md 1)
    plant = up.Plant(arm)               # water, DC motors, still current
    x = plant.state(q=[0, -0.5, 1.0])
    x1 = up.rk4_step(plant, 0.0, x, u=[0, 0, 0], dt=1e-3)
"""

from __future__ import annotations

from .errors import (GeometryError, ModelError, ModelFileNotFoundError, OptionalDependencyError,
                     ParameterError, SimulationDiverged, SimulationInterrupted, StateError,
                     StepSizeError, UvmsError)
from .hydro import (CurrentField, DepthProfileCurrent, FunctionCurrent, HydroCoefficients, HydroModel,
                    HydroParams, HydroTerms, NoCurrent, OscillatingCurrent, UniformCurrent,
                    added_mass_matrix, reference_terms)
from .integrators import STEPPERS, rk4_step, semi_implicit_euler_step
from .model import ArmModel, Cylinder, LinkCylinder, default_urdf_path, example_robot_urdf, load_arm
from .motor import MotorParams
from .plant import Plant

__version__ = "0.1.0"
