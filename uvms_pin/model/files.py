"""Where robot descriptions live: the packaged arm and the robots of example-robot-data."""

from __future__ import annotations

from importlib import resources
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import ModelError, ModelFileNotFoundError

__all__ = ["default_urdf_path", "reach_alpha5_urdf", "example_robot_urdf", "read_urdf", "urdf_links", "UrdfLink"]


def _packaged_urdf(name: str) -> Path:
    """Path of a URDF shipped in the package's ``urdf/`` folder (works installed or from a checkout)."""
    try:
        p = Path(str(resources.files("uvms_pin.urdf").joinpath(name)))
        if p.is_file():
            return p
    except (ModuleNotFoundError, TypeError, FileNotFoundError):  # pragma: no cover - layout fallback
        pass
    p = Path(__file__).resolve().parents[2] / "urdf" / name
    if p.is_file():
        return p
    raise ModelFileNotFoundError(  # pragma: no cover - broken install
        f"the packaged URDF {name} was not found; reinstall uvms-pin (pip install -e .)"
    )


def default_urdf_path() -> Path:
    """Path of the packaged 3-link arm ``uvms_arm3.urdf`` (works installed or from a checkout)."""
    return _packaged_urdf("uvms_arm3.urdf")


def reach_alpha5_urdf() -> Path:
    """Path of the packaged Reach Alpha 5 ``reach_alpha5.urdf`` (4 revolute joints, jaws closed).

    Written from the manufacturer's published kinematic and dynamic properties; the sources are named in
    the file.
    """
    return _packaged_urdf("reach_alpha5.urdf")


def example_robot_urdf(name: str = "ur5") -> Path:
    """Locate a URDF shipped by the ``example-robot-data`` package (``"ur5"``, ``"panda"``, ``"kinova"``, ...).

    Raises
    ------
    ModelFileNotFoundError
        If example-robot-data is not installed or has no such robot.
    """
    suffix = {
        "ur5": "ur_description/urdf/ur5_robot.urdf",
        "ur3": "ur_description/urdf/ur3_robot.urdf",
        "ur10": "ur_description/urdf/ur10_robot.urdf",
        "panda": "panda_description/urdf/panda.urdf",
        "kinova": "kinova_description/robots/kinova.urdf",
    }.get(name)
    if suffix is None:
        raise ModelError(f"unknown example robot {name!r}; choose one of ur3, ur5, ur10, panda, kinova")
    try:
        from importlib.metadata import PackageNotFoundError, files

        found = [f for f in (files("example-robot-data") or []) if str(f).endswith(suffix)]
    except PackageNotFoundError:
        found = []
    if not found:
        raise ModelFileNotFoundError(
            f"example-robot-data with {suffix} is not installed; run: pip install example-robot-data"
        )
    return Path(str(found[0].locate()))




@dataclass(frozen=True)
class UrdfLink:
    """What the robot loader needs of one URDF ``<link>``.

    Attributes
    ----------
    name : str
    mass : float or None
        ``<inertial><mass value>`` (kg); None without an ``<inertial>``.
    inertia : ndarray (3, 3) or None
        ``<inertial><inertia>`` (kg m^2; missing entries 0).
    cylinders : tuple of (pinocchio.SE3, float, float)
        Each collision cylinder's ``(origin in the link frame, length (m), radius (m))``.
    """

    name: str
    mass: object
    inertia: object
    cylinders: tuple


def _floats(text, n: int, what: str, source: str) -> list:
    try:
        vals = [float(x) for x in (text or "").split()] if text is not None else [0.0] * n
    except ValueError:
        vals = []
    if len(vals) != n:
        raise ModelError(f"{source}: {what} must be {n} numbers, got {text!r}; fix the URDF")
    return vals


def _rpy_matrix(r: float, p: float, y: float) -> np.ndarray:
    """URDF's ``rpy`` (fixed axes x, y, z: ``Rz(y) Ry(p) Rx(r)``) as a rotation matrix, with the same
    operations (numpy's sin and cos, the same products) as the yourdfpy reader used before, so that
    placements stay bit for bit."""
    si, sj, sk = np.sin(r), np.sin(p), np.sin(y)
    ci, cj, ck = np.cos(r), np.cos(p), np.cos(y)
    cc, cs, sc, ss = ci * ck, ci * sk, si * ck, si * sk
    return np.array([[cj * ck, sj * sc - cs, sj * cc + ss],
                     [cj * sk, sj * ss + cc, sj * cs - sc],
                     [-sj, cj * si, cj * ci]], dtype=float)


def urdf_links(root, source: str) -> list:
    """The links of a parsed URDF (``xml.etree`` root ``<robot>``): masses, inertias and collision
    cylinders (:class:`UrdfLink`), read with the standard library: the loader needs nothing more, and
    this keeps yourdfpy (and the mesh stack it imports) for the cylinder fit, which reads meshes.
    Raises ModelError naming the link and the attribute for a value that is not a number."""
    import pinocchio as pin

    links = []
    for link in root.findall("link"):
        name = link.get("name", "")
        mass = inertia = None
        inertial = link.find("inertial")
        if inertial is not None:
            m = inertial.find("mass")
            mass = _floats(m.get("value") if m is not None else None, 1, f"link {name!r} <mass value>", source)[0]
            el = inertial.find("inertia")
            get = (lambda k: float(el.get(k, 0.0))) if el is not None else (lambda k: 0.0)
            try:
                ixx, ixy, ixz, iyy, iyz, izz = (get(k) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"))
            except ValueError:
                raise ModelError(f"{source}: link {name!r} <inertia> entries must be numbers; fix the URDF") from None
            inertia = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
        cylinders = []
        for col in link.findall("collision"):
            cyl = col.find("geometry/cylinder")
            if cyl is None:
                continue
            o = col.find("origin")
            xyz = _floats(None if o is None else o.get("xyz"), 3, f"link {name!r} collision origin xyz", source)
            rpy = _floats(None if o is None else o.get("rpy"), 3, f"link {name!r} collision origin rpy", source)
            length = _floats(cyl.get("length"), 1, f"link {name!r} collision cylinder length", source)[0]
            radius = _floats(cyl.get("radius"), 1, f"link {name!r} collision cylinder radius", source)[0]
            cylinders.append((pin.SE3(_rpy_matrix(*rpy), np.array(xyz)), length, radius))
        links.append(UrdfLink(name, mass, inertia, tuple(cylinders)))
    return links


def read_urdf(path: Path):
    """The URDF at ``path`` read by yourdfpy (no meshes, no scene graphs), or ModelError naming the file
    (the cylinder fit's reader: it resolves and loads the collision meshes)."""
    import yourdfpy

    try:
        return yourdfpy.URDF.load(str(path), build_scene_graph=False, load_meshes=False,
                                  build_collision_scene_graph=False, load_collision_meshes=False)
    except Exception as exc:  # yourdfpy raises ValueError / lxml errors
        raise ModelError(f"{Path(path).name}: malformed URDF ({exc}); check that it is well-formed XML "
                         "with a <robot> root") from exc
