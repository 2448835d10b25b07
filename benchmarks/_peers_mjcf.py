"""MuJoCo models of uvms_pin's robots for benchmarks/bench_peers.py (needs the ``bench`` extra: mujoco).

- :func:`arm_from_urdf`: MuJoCo's own URDF import of the packaged arm;
- :func:`mjcf_from_pinocchio`: an MJCF written from a Pinocchio model's joint placements, axes and
  inertias (a free joint for a free flyer), used for the floating UVMS;
- :func:`check_same_dynamics`: the largest difference of MuJoCo's mass matrix and bias forces from
  Pinocchio's ``crba`` / ``nonLinearEffects`` at random configurations.

Contacts and joint limits are switched off (``<flag constraint="disable"/>``): neither side has them.
MuJoCo has no water and no motors: its loop is the rigid body driven by joint forces (``qfrc_applied``).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

INTEGRATORS = {"euler": "Euler", "rk4": "RK4"}


def _configure(mj_model, dt: float, integrator: str):
    import mujoco

    mj_model.opt.timestep = dt
    mj_model.opt.integrator = getattr(mujoco.mjtIntegrator, f"mjINT_{INTEGRATORS[integrator].upper()}")
    mj_model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
    return mj_model


def arm_from_urdf(path, dt: float, integrator: str = "rk4"):
    """``mujoco.MjModel`` of a URDF file (MuJoCo's own URDF reader), stepped at ``dt`` with ``integrator``."""
    import mujoco

    return _configure(mujoco.MjModel.from_xml_path(str(path)), dt, integrator)


def _vec(a) -> str:
    return " ".join(f"{x:.17g}" for x in np.asarray(a, dtype=float).ravel())


def _joint_xml(joint) -> str:
    kind = joint.shortname()
    if kind == "JointModelFreeFlyer":
        return "<freejoint/>"
    axes = {"JointModelRX": (1, 0, 0), "JointModelRY": (0, 1, 0), "JointModelRZ": (0, 0, 1)}
    if kind in axes:
        return f'<joint type="hinge" axis="{_vec(axes[kind])}"/>'
    if kind == "JointModelRevoluteUnaligned":
        return f'<joint type="hinge" axis="{_vec(joint.axis)}"/>'
    raise NotImplementedError(f"no MJCF for a {kind} joint; add its line to _joint_xml")


def mjcf_from_pinocchio(model: pin.Model, dt: float, integrator: str = "rk4") -> str:
    """An MJCF string of ``model``'s kinematic tree: one body per joint, Pinocchio's placements and inertias."""
    children = {i: [] for i in range(model.njoints)}
    for i in range(1, model.njoints):
        children[model.parents[i]].append(i)

    def body(i: int, indent: str) -> str:
        M, I = model.jointPlacements[i], model.inertias[i]
        quat = pin.Quaternion(M.rotation)                       # MJCF: w x y z
        c = I.inertia                                           # at the centre of mass, body axes
        full = (c[0, 0], c[1, 1], c[2, 2], c[0, 1], c[0, 2], c[1, 2])
        lines = [(f'{indent}<body name="{model.names[i]}" pos="{_vec(M.translation)}" '
                  f'quat="{_vec([quat.w, quat.x, quat.y, quat.z])}">'),
                 f'{indent}  <inertial pos="{_vec(I.lever)}" mass="{I.mass:.17g}" fullinertia="{_vec(full)}"/>',
                 f"{indent}  {_joint_xml(model.joints[i])}"]
        lines += [body(j, indent + "  ") for j in children[i]]
        return "\n".join(lines + [f"{indent}</body>"])

    g = np.asarray(model.gravity.linear)
    return "\n".join([
        f'<mujoco model="{model.name or "robot"}">',
        '  <compiler angle="radian" autolimits="true"/>',
        f'  <option timestep="{dt:.17g}" integrator="{INTEGRATORS[integrator]}" gravity="{_vec(g)}">',
        '    <flag constraint="disable"/>',
        "  </option>",
        "  <worldbody>",
        *[body(i, "    ") for i in children[0]],
        "  </worldbody>",
        "</mujoco>"])


def floating_model(model: pin.Model, dt: float, integrator: str = "rk4"):
    """``mujoco.MjModel`` of :func:`mjcf_from_pinocchio`."""
    import mujoco

    return mujoco.MjModel.from_xml_string(mjcf_from_pinocchio(model, dt, integrator))


def _mj_configuration(model: pin.Model, q: np.ndarray) -> np.ndarray:
    """MuJoCo's qpos of Pinocchio's q: a free flyer's quaternion x y z w becomes w x y z."""
    out = q.copy()
    for j in model.joints[1:]:
        if j.shortname() == "JointModelFreeFlyer":
            k = j.idx_q + 3
            out[k:k + 4] = np.roll(q[k:k + 4], 1)
    return out


def check_same_dynamics(mj_model, model: pin.Model, samples: int = 5, seed: int = 0) -> tuple[float, float]:
    """Largest |M_mujoco - M_pinocchio| and |bias_mujoco - nle_pinocchio| over random states.

    A free flyer is checked at the identity orientation with v = 0 for the bias (MuJoCo's free-joint
    linear velocity is in the world frame, Pinocchio's in the body frame: the same there).
    """
    import mujoco

    rng = np.random.default_rng(seed)
    data, mj_data = model.createData(), mujoco.MjData(mj_model)
    floating = any(j.shortname() == "JointModelFreeFlyer" for j in model.joints[1:])
    dM = dB = 0.0
    for _ in range(samples):
        q = pin.randomConfiguration(model, -np.ones(model.nq), np.ones(model.nq)) if not floating else \
            np.concatenate([rng.uniform(-1, 1, 3), [0, 0, 0, 1], rng.uniform(-3, 3, model.nq - 7)])
        v = np.zeros(model.nv) if floating else rng.uniform(-1, 1, model.nv)
        mj_data.qpos[:], mj_data.qvel[:] = _mj_configuration(model, q), v
        mujoco.mj_forward(mj_model, mj_data)
        Mmj = np.zeros((model.nv, model.nv))
        try:
            mujoco.mj_fullM(mj_model, mj_data, Mmj)             # mujoco >= 3.3.x
        except TypeError:
            mujoco.mj_fullM(mj_model, Mmj, mj_data.qM)
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        dM = max(dM, float(np.max(np.abs(Mmj - M))))
        dB = max(dB, float(np.max(np.abs(mj_data.qfrc_bias - pin.nonLinearEffects(model, data, q, v)))))
    return dM, dB
