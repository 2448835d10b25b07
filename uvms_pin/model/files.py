"""Where robot descriptions live: the packaged arm and the robots of example-robot-data."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from ..errors import ModelError, ModelFileNotFoundError

__all__ = ["default_urdf_path", "reach_alpha5_urdf", "example_robot_urdf", "read_urdf"]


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




def read_urdf(path: Path):
    """The URDF at ``path`` read by yourdfpy (no meshes, no scene graphs), or ModelError naming the file."""
    import yourdfpy

    try:
        return yourdfpy.URDF.load(str(path), build_scene_graph=False, load_meshes=False,
                                  build_collision_scene_graph=False, load_collision_meshes=False)
    except Exception as exc:  # yourdfpy raises ValueError / lxml errors
        raise ModelError(f"{Path(path).name}: malformed URDF ({exc}); check that it is well-formed XML "
                         "with a <robot> root") from exc
