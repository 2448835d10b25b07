"""The arm: a serial-chain URDF loaded into Pinocchio, with the geometry hydrodynamics needs.

``load_arm()`` gives the 3-link arm of docs/model.md §1 (shipped with the
package); ``load_arm(path)`` loads any serial arm whose joints are 1-DoF
revolute or prismatic (UR5, Panda arm without fingers, ...).

The rigid-body terms are Pinocchio's:

- ``M(q)``: ``crba`` (Pinocchio fills the upper triangle; symmetrized here),
- ``C(q, v)``: ``computeCoriolisMatrix`` (``dM/dt - 2 C`` is skew-symmetric),
- ``G(q)``: ``computeGeneralizedGravity``.

Hydrodynamic geometry (docs/model.md §2.1) is read from each link's collision
cylinder, expressed in the frame of the joint that carries the link. Links whose
collision geometry is a mesh (or that have none) can be given a cylinder by
name through ``cylinders=``.
"""

from __future__ import annotations

import functools
import math
import os
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping

import numpy as np
import pinocchio as pin

from ..checks import check_number
from ..errors import ModelError, ModelFileNotFoundError, ParameterError, StateError

from .bodies import Cylinder, HullBody, LinkCylinder, rotation_with_z
from .files import default_urdf_path, example_robot_urdf, urdf_links
from .joints import (FREE_FLYER_V, JOINT_KINDS, KIND_CODES, check_joints, default_ee_frame, joint_kind,
                     lock_joints)

__all__ = ["RobotModel", "ArmModel", "RobotDescription", "load_robot", "load_arm", "load_robot_cached",
           "Cylinder", "LinkCylinder", "HullBody", "rotation_with_z", "default_urdf_path",
           "example_robot_urdf", "default_ee_frame", "JOINT_KINDS", "KIND_CODES", "joint_kind"]


def _positive(name: str, value) -> float:
    return check_number(name, value, positive=True)


def _se3_from_origin(origin) -> pin.SE3:
    if origin is None:
        return pin.SE3.Identity()
    T = np.asarray(origin, dtype=float)
    return pin.SE3(T[:3, :3].copy(), T[:3, 3].copy())


@dataclass(frozen=True)
class RobotDescription:
    """What a robot is made from: the nominal description a plant and its controllers share.

    Hashable, so that a robot is loaded once per process per description
    (:func:`load_robot_cached`). A controller builds its nominal model from the
    description of the plant's robot, never from the plant's (possibly
    perturbed) parameters: a mass-scaled plant keeps the description of the
    URDF it was loaded from.

    Attributes
    ----------
    urdf : str
        Absolute path of the URDF file.
    ee_frame : str or None
        End-effector frame (None: the documented default rule of :func:`load_robot`).
    cylinders : None, "fit" or tuple of (link, Cylinder)
        Hydrodynamic cylinders given for links (see :func:`load_robot`).
    locked_joints : tuple of (joint name, value)
        Joints frozen at a value (rad or m) by ``pinocchio.buildReducedModel``.
    vehicle : object or None
        The vehicle parameter set of a floating robot (:func:`load_uvms`); None: a fixed base.
    mount : tuple or None
        ``(xyz, rpy)`` of the arm's base in the vehicle frame (m, rad).
    """

    @property
    def arm(self) -> "RobotDescription":
        """The fixed-base arm of this description (itself when there is no vehicle)."""
        if self.vehicle is None:
            return self
        return RobotDescription(self.urdf, self.ee_frame, self.cylinders, self.locked_joints)

    urdf: str
    ee_frame: str | None = None
    cylinders: object = None
    locked_joints: tuple = ()
    vehicle: object = None
    mount: tuple | None = None

    def load(self) -> "RobotModel":
        """The robot of this description, loaded once per process (shared, treat as read-only)."""
        return load_robot_cached(self)


class RobotModel:
    """A robot: Pinocchio ``model`` (any tree of 1-DoF joints) and the geometry hydrodynamics needs.

    Build it with :func:`load_robot`. The object is immutable in use. Its
    ``data`` (Pinocchio scratch space for the convenience methods) is one per
    thread, so a RobotModel may be shared between threads.

    Attributes
    ----------
    model : pinocchio.Model
        The rigid-body model (``nq >= nv``; continuous joints have nq = 2, nv = 1).
    urdf_path : pathlib.Path or None
        Source file.
    nq, nv : int
        Configuration and velocity sizes.
    n : int
        ``nv`` (the number of movable joints on a fixed base, where every joint has one degree of freedom).
    joint_names : tuple of str
        One per joint, in Pinocchio's order (on a fixed base ``v[i]`` belongs to ``joint_names[i]``).
    v_names : tuple of str
        One per velocity entry (a free flyer's are ``vehicle.vx .. vehicle.wz``).
    arm_v, arm_joint_names : tuple
        Velocity indices and names of the 1-DoF joints (what motors drive).
    hulls : tuple of HullBody
        Rigid hydrodynamic bodies (a floating vehicle's hull).
    vehicle : object or None
        The vehicle parameter set of a floating robot (:func:`load_uvms`).
    arm : RobotModel or None
        The fixed-base arm a floating robot carries.
    joint_kinds : tuple of str
        ``"revolute"``, ``"prismatic"`` or ``"continuous"`` per joint.
    parents : tuple of int
        0-based index of each joint's parent joint (-1: the base).
    link_names : tuple of str
        The body link of each joint (the URDF child link).
    ee_frame : str
        Name of the end-effector frame.
    ee_frame_id : int
    cylinders : tuple of LinkCylinder
        Hydrodynamic bodies (collision cylinders, user-given or fitted cylinders).
    cylinder_sources : dict link -> str
        Where each link's cylinder came from: ``"urdf"``, ``"given"`` or ``"fit"``.
    missing_geometry : tuple of str
        Moving links with mass but no cylinder (hydrodynamics cannot run until given one).
    link_masses : ndarray (n,)
        Mass carried by each joint (kg), fixed children merged.
    description : RobotDescription or None
        The nominal description this robot was loaded from.
    """

    def __init__(self, model: pin.Model, *, urdf_path=None, urdf_xml: str | None = None,
                 ee_frame: str | None = None, cylinders=(), missing_geometry=(), link_names=(),
                 description: RobotDescription | None = None, cylinder_sources=None, hulls=(),
                 vehicle=None, arm=None):
        self.model = model
        self._tls = threading.local()
        self.urdf_path = Path(urdf_path) if urdf_path is not None else None
        self.urdf_xml = urdf_xml
        self.nq = int(model.nq)
        self.nv = int(model.nv)
        self.n = self.nv
        self.joint_names = tuple(model.names[1:])
        kinds = [joint_kind(model.joints[j]) for j in range(1, model.njoints)]
        self.joint_kinds = tuple(k for k, _ in kinds)
        self.joint_axes = tuple(a for _, a in kinds)
        v_names = []
        for j in range(1, model.njoints):
            name = model.names[j]
            v_names.extend([name] if model.joints[j].nv == 1 else [f"{name}.{s}" for s in FREE_FLYER_V])
        self.v_names = tuple(v_names)
        #: velocity indices of the 1-DoF joints (the arm's: what motors drive)
        self.arm_v = tuple(int(model.joints[j].idx_v) for j in range(1, model.njoints) if model.joints[j].nv == 1)
        self.arm_joint_names = tuple(model.names[j] for j in range(1, model.njoints) if model.joints[j].nv == 1)
        self.hulls = tuple(hulls)
        self.vehicle = vehicle
        self.arm = arm
        self.parents = tuple(int(model.parents[j]) - 1 for j in range(1, model.njoints))
        self.link_names = tuple(link_names)
        self.cylinders = tuple(cylinders)
        self.cylinder_sources = dict(cylinder_sources or {})
        self.missing_geometry = tuple(missing_geometry)
        self.description = description
        if ee_frame is None:
            ee_frame = default_ee_frame(model)
        if not model.existFrame(ee_frame):
            names = [f.name for f in model.frames]
            raise ModelError(f"end-effector frame {ee_frame!r} not in the model; frames are {names}")
        self.ee_frame = ee_frame
        self.ee_frame_id = int(model.getFrameId(ee_frame))
        self.link_masses = np.array([model.inertias[j].mass for j in range(1, model.njoints)])
        self.gravity_vector = np.array(model.gravity.linear, dtype=float)

    @property
    def data(self) -> pin.Data:
        """Pinocchio scratch data of the calling thread."""
        d = getattr(self._tls, "data", None)
        if d is None:
            d = self._tls.data = self.model.createData()
        return d

    # -- construction helpers -------------------------------------------------
    def copy(self) -> "RobotModel":
        """A copy with its own Pinocchio model."""
        return RobotModel(self.model.copy(), urdf_path=self.urdf_path, urdf_xml=self.urdf_xml,
                          ee_frame=self.ee_frame, cylinders=self.cylinders,
                          missing_geometry=self.missing_geometry, link_names=self.link_names,
                          description=self.description, cylinder_sources=self.cylinder_sources,
                          hulls=self.hulls, vehicle=self.vehicle, arm=self.arm)

    def with_gravity(self, gravity) -> "RobotModel":
        """A copy with another gravity vector (3,) (m/s^2), e.g. ``(0, 0, 0)`` for a free body in space."""
        arm = self.copy()
        g = np.asarray(gravity, float)
        if g.shape != (3,) or not np.all(np.isfinite(g)):
            raise ParameterError(f"gravity must be 3 finite numbers (m/s^2), got {gravity!r}")
        arm.model.gravity = pin.Motion(g, np.zeros(3))
        arm.gravity_vector = g.copy()
        return arm

    @property
    def floating(self) -> bool:
        """True when the root joint is a free flyer (a vehicle carrying the arm)."""
        return "free_flyer" in self.joint_kinds

    def with_mass_scale(self, scale) -> "RobotModel":
        """A copy whose link inertias (mass and rotational inertia) are scaled per joint.

        The copy keeps the nominal :attr:`description` (what a controller may know).

        Parameters
        ----------
        scale : float or array (number of joints,)
            Positive factors; the centres of mass are kept.
        """
        nj = self.model.njoints - 1
        s = np.broadcast_to(np.asarray(scale, dtype=float), (nj,))
        if not np.all(np.isfinite(s)) or np.any(s <= 0):
            raise ParameterError(f"mass scale factors must be positive (one per joint, {nj}), got {s}")
        arm = self.copy()
        for j in range(1, arm.model.njoints):
            Y = arm.model.inertias[j]
            arm.model.inertias[j] = pin.Inertia(Y.mass * s[j - 1], Y.lever.copy(), Y.inertia * s[j - 1])
        arm.link_masses = arm.link_masses * s
        return arm

    # -- checks ---------------------------------------------------------------
    def check_q(self, q, name: str = "q") -> np.ndarray:
        """Return a configuration as a float array of shape (nq,), or raise :class:`StateError`."""
        return _check_vector(q, self.nq, name)

    def check_v(self, v, name: str = "v") -> np.ndarray:
        """Return a velocity-sized vector (v, tau, ...) as a float array (nv,), or raise StateError."""
        return _check_vector(v, self.nv, name)

    def neutral(self) -> np.ndarray:
        """The neutral configuration (nq,): zero angles (``(1, 0)`` for a continuous joint)."""
        return np.array(pin.neutral(self.model))

    # -- rigid-body terms -----------------------------------------------------
    def mass_matrix(self, q) -> np.ndarray:
        """``M(q)`` (nv, nv) by CRBA, symmetrized."""
        q = self.check_q(q)
        M = pin.crba(self.model, self.data, q)
        return np.triu(M) + np.triu(M, 1).T

    def coriolis_matrix(self, q, v) -> np.ndarray:
        """``C(q, v)`` (nv, nv) from ``computeCoriolisMatrix``: ``C v`` is the Coriolis/centrifugal torque."""
        q = self.check_q(q)
        v = self.check_v(v)
        return np.array(pin.computeCoriolisMatrix(self.model, self.data, q, v))

    def gravity(self, q) -> np.ndarray:
        """``G(q)`` (nv,): generalized gravity (the torque that holds the arm still in air)."""
        q = self.check_q(q)
        return np.array(pin.computeGeneralizedGravity(self.model, self.data, q))

    def nonlinear_effects(self, q, v) -> np.ndarray:
        """``C(q, v) v + G(q)`` (nv,) by RNEA."""
        q = self.check_q(q)
        v = self.check_v(v)
        return np.array(pin.nonLinearEffects(self.model, self.data, q, v))

    def kinetic_energy(self, q, v) -> float:
        """Rigid-body kinetic energy ``1/2 v^T M v`` (J)."""
        return float(pin.computeKineticEnergy(self.model, self.data, self.check_q(q), self.check_v(v)))

    def potential_energy(self, q) -> float:
        """Gravity potential of the links' weight (J), zero at the base-frame origin height."""
        return float(pin.computePotentialEnergy(self.model, self.data, self.check_q(q)))

    # -- kinematics -----------------------------------------------------------
    def frame_placement(self, q, frame: str | None = None) -> pin.SE3:
        """``oMf``: placement of a frame (default: end effector) in the base frame."""
        q = self.check_q(q)
        fid = self.ee_frame_id if frame is None else int(self.model.getFrameId(frame))
        pin.forwardKinematics(self.model, self.data, q)
        return pin.updateFramePlacement(self.model, self.data, fid).copy()

    def ee_placement(self, q) -> pin.SE3:
        """``oMee``: end-effector placement in the base frame."""
        return self.frame_placement(q)

    def ee_position(self, q) -> np.ndarray:
        """End-effector position (3,) in the base frame (m)."""
        return self.frame_placement(q).translation.copy()

    def ee_positions(self, Q) -> np.ndarray:
        """End-effector positions (N, 3) for a time-major array of configurations (N, nq)."""
        Q = np.atleast_2d(np.asarray(Q, dtype=float))
        out = np.empty((Q.shape[0], 3))
        m, d, fid = self.model, self.data, self.ee_frame_id
        for k, q in enumerate(Q):
            pin.forwardKinematics(m, d, q)
            out[k] = pin.updateFramePlacement(m, d, fid).translation
        return out

    def ee_jacobian(self, q, reference: str = "local_world_aligned") -> np.ndarray:
        """End-effector frame Jacobian (6, nv), ``[linear; angular]``.

        Parameters
        ----------
        reference : {"local_world_aligned", "local", "world"}
            Pinocchio's reference frames; the default gives the tip's linear velocity in base axes.
        """
        ref = {
            "local_world_aligned": pin.LOCAL_WORLD_ALIGNED,
            "local": pin.LOCAL,
            "world": pin.WORLD,
        }.get(reference)
        if ref is None:
            raise ParameterError(f"reference must be local_world_aligned, local or world, got {reference!r}")
        q = self.check_q(q)
        return np.array(pin.computeFrameJacobian(self.model, self.data, q, self.ee_frame_id, ref))

    def joint_placements(self, q) -> list:
        """``oMi`` of every joint (list of n SE3)."""
        q = self.check_q(q)
        pin.forwardKinematics(self.model, self.data, q)
        return [self.data.oMi[j].copy() for j in range(1, self.model.njoints)]

    def cylinder_placements(self, q) -> list:
        """World placement of each hydrodynamic cylinder (its local z is the axis), as SE3."""
        oMi = self.joint_placements(q)
        out = []
        for c in self.cylinders:
            R = rotation_with_z(c.axis)
            out.append(oMi[c.joint] * pin.SE3(R, np.asarray(c.center, float)))
        return out

    def __repr__(self) -> str:
        src = self.urdf_path.name if self.urdf_path else "<model>"
        return (f"RobotModel({src!r}, nq={self.nq}, nv={self.nv}, joints={list(self.joint_names)}, "
                f"ee_frame={self.ee_frame!r}, cylinders={len(self.cylinders)})")


#: The fixed-base arm of the paper is a RobotModel; the old name stays.
ArmModel = RobotModel


def _check_vector(a, size: int, name: str) -> np.ndarray:
    a = np.asarray(a, dtype=float)
    if a.shape != (size,):
        raise StateError(f"{name} must have shape ({size},), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise StateError(f"{name} has non-finite entries: {a}")
    return a


def _normalize_cylinders(cylinders):
    """``None``, ``"fit"`` or a tuple of (link, Cylinder) sorted by link (hashable)."""
    if cylinders is None:
        return None
    if isinstance(cylinders, str):
        if cylinders != "fit":
            raise ParameterError(f"cylinders must be a mapping link -> Cylinder, None or 'fit', got {cylinders!r}")
        return "fit"
    items = tuple(sorted(dict(cylinders).items()))
    for k, c in items:
        if not isinstance(c, Cylinder):
            raise ParameterError(f"cylinders[{k!r}] must be a uvms_pin.Cylinder, got {type(c).__name__}")
    return items


def load_robot(urdf: str | os.PathLike | None = None, *, ee_frame: str | None = None,
               cylinders: Mapping[str, Cylinder] | str | None = None,
               locked_joints: Mapping[str, float] | None = None) -> RobotModel:
    """Load a robot (any tree of 1-DoF revolute, continuous or prismatic joints) from a URDF file.

    Parameters
    ----------
    urdf : path, optional
        URDF file; default: the packaged 3-link arm (docs/model.md §1).
    ee_frame : str, optional
        End-effector frame name; default: the rule of :func:`default_ee_frame`.
    cylinders : mapping link name -> Cylinder, or "fit", optional
        Hydrodynamic cylinders. A mapping gives cylinders for links whose
        collision geometry is not a cylinder (a mesh, a box) or that have none;
        they replace the URDF's collision cylinders of that link. ``"fit"``
        fits one cylinder per link to all of its collision geometry (meshes,
        boxes, spheres, cylinders; :mod:`uvms_pin.model.fit`); the ``Cylinder``
        entries of a mapping may be combined with a fit by listing
        ``{"*": "fit", link: Cylinder}``.
    locked_joints : mapping joint name -> value, optional
        Joints frozen at a value (rad, or m for a prismatic joint) through
        ``pinocchio.buildReducedModel``: the links they carry become part of
        their parent. A ``<mimic>`` joint (a gripper's second finger) is loaded
        by Pinocchio as an independent joint; lock it (with its partner) to
        keep the gripper still.

    Returns
    -------
    RobotModel

    Raises
    ------
    ModelFileNotFoundError
        The file does not exist.
    ModelError
        Malformed URDF, an unsupported joint, negative mass or inertia, a
        ``cylinders`` key that names no link, or a locked joint that does not exist.
    """
    path = default_urdf_path() if urdf is None else Path(urdf)
    if not path.is_file():
        raise ModelFileNotFoundError(f"URDF file not found: {str(path)!r}; check the path "
                                     "(or omit it to use the packaged 3-link arm)")
    user = dict(cylinders) if isinstance(cylinders, Mapping) else {}
    fit_all = cylinders == "fit" or user.pop("*", None) == "fit"
    norm_cyl = "fit" if fit_all and not user else _normalize_cylinders(user) if user else None
    if fit_all and user:
        norm_cyl = (("*", "fit"),) + _normalize_cylinders(user)
    xml = path.read_text(encoding="utf-8", errors="replace")
    source = path.name
    import xml.etree.ElementTree as ET

    try:
        root = ET.fromstring(xml)
    except ET.ParseError as exc:
        raise ModelError(f"{source}: malformed URDF, the XML does not parse ({exc}); fix the file "
                         "so that every tag is closed") from None
    if root.tag != "robot":
        raise ModelError(f"{source}: malformed URDF: the root element is <{root.tag}>, expected <robot>")
    links = urdf_links(root, source)
    if not links:
        raise ModelError(f"{source}: malformed URDF: no <link> elements found")

    # Physical sanity of every link, before Pinocchio merges them.
    for link in links:
        if link.mass is None:
            continue
        m = link.mass
        if not math.isfinite(m) or m < 0:
            raise ModelError(f"{source}: link {link.name!r} has mass {m}; masses must be >= 0 kg")
        I = link.inertia
        if I is not None:
            I = np.asarray(I, float)
            if not np.all(np.isfinite(I)) or np.linalg.eigvalsh(0.5 * (I + I.T)).min() < -1e-12:
                raise ModelError(f"{source}: link {link.name!r} has an inertia tensor that is not "
                                 "positive semi-definite; fix its <inertia> entries")

    try:
        model = pin.buildModelFromXML(xml)
    except Exception as exc:
        raise ModelError(f"{source}: Pinocchio cannot build a model from this URDF ({exc})") from exc
    model, locked = lock_joints(model, locked_joints or {}, source)
    check_joints(model, source)

    # Map every URDF link to (joint, placement in the joint frame) through Pinocchio's BODY frames.
    link_frames = {}
    for f in model.frames:
        if f.type == pin.FrameType.BODY:
            link_frames[f.name] = (int(f.parentJoint), f.placement)
    link_names = []
    for j in range(1, model.njoints):
        child = [l for l, (pj, pl) in link_frames.items() if pj == j]
        link_names.append(child[0] if child else model.names[j])

    unknown = [k for k in user if k not in link_frames]
    if unknown:
        raise ModelError(f"cylinders= names links {unknown} that are not in {source}; "
                         f"links are {sorted(link_frames)}")
    _normalize_cylinders(user)
    fitted = {}
    if fit_all:
        from .fit import fit_link_cylinders

        fitted = {k: c for k, c in fit_link_cylinders(path).items() if k not in user and k in link_frames}

    bodies, missing, sources = [], [], {}
    for link in links:
        if link.name not in link_frames:
            continue
        joint, jMl = link_frames[link.name]
        if joint == 0:
            continue  # fixed to the vehicle: no dynamics
        placements = []
        given = user.get(link.name) or fitted.get(link.name)
        if given is not None:
            sources[link.name] = "given" if link.name in user else "fit"
            placements.append((pin.SE3(pin.rpy.rpyToMatrix(*map(float, given.rpy)),
                                       np.asarray(given.xyz, float)), given.length, given.diameter))
        else:
            for lMc, length, radius in link.cylinders:
                sources[link.name] = "urdf"
                placements.append((lMc, _positive(f"{source}: link {link.name!r} collision cylinder length", length),
                                   2.0 * _positive(f"{source}: link {link.name!r} collision cylinder radius",
                                                   radius)))
        for lMc, L, D in placements:
            jMc = jMl * lMc
            bodies.append(LinkCylinder(link=link.name, joint=joint - 1,
                                       center=np.array(jMc.translation, float),
                                       axis=np.array(jMc.rotation[:, 2], float), length=L, diameter=D))
        mass = link.mass if link.mass is not None else 0.0
        if not placements and mass > 0:
            missing.append(link.name)

    description = RobotDescription(urdf=str(path.resolve()), ee_frame=ee_frame, cylinders=norm_cyl,
                                   locked_joints=locked)
    return RobotModel(model, urdf_path=path, urdf_xml=xml, ee_frame=ee_frame, cylinders=bodies,
                      missing_geometry=missing, link_names=link_names, description=description,
                      cylinder_sources=sources)


def load_arm(urdf: str | os.PathLike | None = None, **kwargs) -> RobotModel:
    """:func:`load_robot` under the name of the fixed-base arm.

    Parameters
    ----------
    urdf : path, optional
        URDF file; default: the packaged 3-link arm (docs/model.md §1).
    **kwargs
        ``ee_frame``, ``cylinders``, ``locked_joints``: as :func:`load_robot`.
    """
    return load_robot(urdf, **kwargs)


@functools.lru_cache(maxsize=64)
def load_robot_cached(description: RobotDescription) -> RobotModel:
    """The robot of a description, loaded once per process (the shared object: do not modify it)."""
    if description.vehicle is not None:
        from .uvms import load_uvms

        xyz, rpy = description.mount
        return load_uvms(description.vehicle, load_robot_cached(description.arm), mount_xyz=xyz, mount_rpy=rpy)
    cyl = description.cylinders
    if isinstance(cyl, tuple):
        cyl = dict(cyl)
    return load_robot(description.urdf, ee_frame=description.ee_frame, cylinders=cyl,
                      locked_joints=dict(description.locked_joints))



