"""Controllers: bound to a robot, they map ``(t, meas, ref, state, period)`` to motor voltages and a new state.

- :class:`PDController` -- ``u = K_p e + K_d e_dot`` (the paper's baseline);
- :class:`NNController` -- cascade RBF-NN law, linear surface (the paper's "NN");
- :class:`NFTSMController` -- cascade RBF-NN law, nonsingular fast terminal
  sliding surface (the paper's NN-NFTSM);
- their gains as frozen dataclasses: :class:`PDGains`, :class:`CascadeGains`,
  :class:`MotorConstants`, :class:`LinearSurface`, :class:`NFTSMSurface`, and the
  unsized RBF layer :class:`RBFGrid`;
- nominal models for the NN controllers: :class:`NoNominal`, :class:`RigidNominal`
  (default, built at bind from the robot's description), :class:`FullNominal`.

A controller is built without knowing the robot and sized by
``bound = controller.bind(plant.layout)``; see
:class:`~uvms_pin.control.base.Controller` and
:class:`~uvms_pin.control.base.BoundController` for the protocol and
:class:`~uvms_pin.control.base.Measurement` for what it reads. A bound controller
may also offer ``run_loop(...)``, its control step compiled for one run of the
simulator (:class:`RunLoop`).
"""

from .base import BoundController, Controller, Measurement, NNState, PDState, RunLoop
from .gains import CascadeGains, LinearSurface, MotorConstants, NFTSMSurface, PDGains
from .nftsm import NFTSMController
from .nn import NNController
from .nominal import FullNominal, NoNominal, RigidNominal
from .pd import PDController
from .rbf import RBFGrid, RBFLayer
from .uvms import UVMSController, UVMSState
from .vehicle import StationGains, StationKeeping, StationState, attitude_error, pose_error

__all__ = ["StationKeeping", "StationGains", "StationState", "UVMSController", "UVMSState", "pose_error",
           "attitude_error",
           "Controller", "BoundController", "Measurement", "PDState", "NNState", "RunLoop", "PDController",
           "NNController",
           "NFTSMController", "PDGains", "CascadeGains", "MotorConstants", "LinearSurface", "NFTSMSurface",
           "RBFGrid", "RBFLayer", "NoNominal", "RigidNominal", "FullNominal"]
