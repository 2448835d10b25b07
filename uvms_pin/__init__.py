"""uvms_pin: dynamics and control of underwater vehicle-manipulator systems on Pinocchio.

Quick start::

    import uvms_pin as up
    arm = up.load_arm()                          # the paper's 3-link arm (docs/model.md §1)
    plant = up.Plant(arm, disturbance=up.paper_disturbance())
    ref = up.JointReference.from_helix(arm)      # the paper's helix, elbow up
    res = up.simulate(plant, up.NFTSMController(), ref)
    print(up.metrics.rmse(res))                  # end-effector RMSE in x, y, z (m)

The model: :mod:`uvms_pin.model`, :mod:`uvms_pin.hydro`, :mod:`uvms_pin.motor`,
:mod:`uvms_pin.plant`; control: :mod:`uvms_pin.control`,
:mod:`uvms_pin.trajectory`, :mod:`uvms_pin.disturbance`; runs:
:mod:`uvms_pin.simulate`, :mod:`uvms_pin.results`, :mod:`uvms_pin.metrics`;
leaves: :mod:`uvms_pin.plotting`, :mod:`uvms_pin.viz` (Meshcat, optional).
"""

from __future__ import annotations

from .sim import metrics
from .sim import results
from .control import (BoundController, CascadeGains, FullNominal, LinearSurface, Measurement, MotorConstants,
                      NFTSMController, NFTSMSurface, NNController, NoNominal, PDController, PDGains, RBFGrid,
                      RigidNominal, StationGains, StationKeeping, UVMSController)
from .disturbance import (BandLimitedNoise, HalfSine, Pulse, Sinusoid, Step, Sum, VehicleWrench, Zero,
                          disturbance_from_dict, paper_disturbance)
from .errors import (CampaignError, GeometryError, InsufficientMemoryError, ModelError, ModelFileNotFoundError,
                     OptionalDependencyError, OutputFolderError, ParameterError, ResultsFileError,
                     SimulationDiverged, SimulationInterrupted, StateError, StepSizeError, UvmsError)
from .physics.hydro import (CurrentField, DepthProfileCurrent, FunctionCurrent, HydroCoefficients, HydroModel,
                    HydroParams, HydroTerms, NoCurrent, OscillatingCurrent, UniformCurrent,
                    added_mass_matrix, reference_terms)
from .sim.integrators import STEPPERS, rk4_step, semi_implicit_euler_step
from .model.fit import FittedCylinder, fit_link_cylinders
from .model.robot import (ArmModel, Cylinder, HullBody, LinkCylinder, RobotDescription, RobotModel,
                          default_urdf_path, example_robot_urdf, load_arm, load_robot)
from .model.files import reach_alpha5_urdf
from .model.uvms import load_uvms
from .physics.thrusters import ThrustCurve, allocate, allocation_matrix
from .physics.vehicle_actuation import BodyWrench, Thrusters
from .vehicle import Thruster, VehicleParams, list_vehicles, load_vehicle
from .physics.actuation import Actuation, DCMotors, DirectTorque, MotorParams
from .plant.plant import Plant, PlantData
from .plant.state import StateLayout
from .control.rbf import RBFLayer
from .sim.results import Results
from .sim.simulate import DivergenceBounds, compare, simulate
from .reference import Helix, JointReference, UVMSReference

__version__ = "0.1.0"


def __getattr__(name):
    """``uvms_pin.Scenario``: the configuration layer, imported only when asked for."""
    if name == "Scenario":
        from .config import Scenario

        return Scenario
    raise AttributeError(f"module 'uvms_pin' has no attribute {name!r}")

__all__ = [
    # model
    "RobotModel", "ArmModel", "RobotDescription", "HullBody", "load_uvms",
    # the vehicle
    "VehicleParams", "Thruster", "load_vehicle", "list_vehicles", "Thrusters", "BodyWrench", "ThrustCurve",
    "allocate", "allocation_matrix", "StationKeeping", "StationGains", "UVMSController", "UVMSReference",
    # control types
    "Measurement", "BoundController", "PDGains", "CascadeGains", "MotorConstants", "LinearSurface", "NFTSMSurface",
    "RBFGrid", "Cylinder", "LinkCylinder", "FittedCylinder", "load_robot",
    "load_arm", "fit_link_cylinders", "default_urdf_path", "example_robot_urdf", "reach_alpha5_urdf",
    # water
    "HydroParams", "HydroCoefficients", "HydroModel", "HydroTerms", "added_mass_matrix", "reference_terms",
    "CurrentField", "NoCurrent", "UniformCurrent", "OscillatingCurrent", "DepthProfileCurrent",
    "FunctionCurrent",
    # motors, plant, integrators
    "Actuation", "DCMotors", "DirectTorque", "MotorParams", "Plant", "PlantData", "StateLayout", "rk4_step",
    "semi_implicit_euler_step", "STEPPERS",
    # control
    "PDController", "NNController", "NFTSMController", "NoNominal", "RigidNominal", "FullNominal",
    "RBFLayer", "Helix", "JointReference",
    "Pulse", "VehicleWrench", "Step", "HalfSine", "Sinusoid", "BandLimitedNoise", "Zero", "Sum", "paper_disturbance",
    "disturbance_from_dict",
    # runs
    "simulate", "compare", "DivergenceBounds", "Results", "Scenario", "metrics", "results",
    # errors
    "UvmsError", "ModelError", "ModelFileNotFoundError", "GeometryError", "ParameterError",
    "StepSizeError", "StateError", "SimulationDiverged", "SimulationInterrupted",
    "OptionalDependencyError", "CampaignError", "ResultsFileError", "OutputFolderError", "InsufficientMemoryError",
    "__version__",
]
