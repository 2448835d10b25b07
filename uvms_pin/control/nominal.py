"""Nominal models ``(M_hat, C_hat, g_hat)`` the cascade NN controllers compensate with (docs/model.md sec. 5).

A controller sees only its nominal model, never the plant it drives. Three are provided:

- :class:`NoNominal` -- no model: ``M_hat = inertia * I``, ``C_hat = 0``, ``g_hat = 0``.
- :class:`RigidNominal` -- the rigid arm in air, from an :class:`~uvms_pin.model.robot.ArmModel`
  (the default of the NN controllers, built when they are bound from the robot's
  description, i.e. the URDF's nominal masses).
- :class:`FullNominal` -- rigid arm plus the hydrodynamics of a plant object the
  user built *for the controller* (it may differ from the simulated plant).

Each exposes ``n`` (= nv), ``nq`` (None: any) and ``terms(q, v) -> (M_hat (n, n),
C_hat (n, n), g_hat (n,))`` with ``q`` (nq,) and ``v`` (n,); any object with
``n`` and ``terms`` can be passed as ``nominal=``. ``kernel_terms`` is the
same without checks or copies (its arrays must not be written), for the
controllers. ``g_hat`` collects every term that does not multiply a velocity or acceleration of the
law (gravity, and for :class:`FullNominal` the hydrodynamic forces).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..errors import ParameterError, StateError

__all__ = ["NoNominal", "RigidNominal", "FullNominal"]


def _check_qv(q, v, nq, nv: int):
    """``q`` (nq,) and ``v`` (nv,) as finite float arrays; ``nq=None`` accepts any 1-D ``q``."""
    q = np.asarray(q, dtype=np.float64)
    v = np.asarray(v, dtype=np.float64)
    if (q.ndim != 1 if nq is None else q.shape != (nq,)) or v.shape != (nv,):
        raise StateError(f"q and v must have shapes ({'nq' if nq is None else nq},) and ({nv},), got {q.shape} "
                         f"and {v.shape}")
    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
        raise StateError(f"q and v must be finite, got q={q}, v={v}")
    return q, v


class NoNominal:
    """No model: ``M_hat = diag(inertia)``, ``C_hat = 0``, ``g_hat = 0``.

    The networks then have to learn the whole arm dynamics.

    Parameters
    ----------
    n : int
        Number of joints.
    inertia : float or array_like (n,)
        Diagonal of ``M_hat`` (kg m^2 for revolute joints), positive.
    """

    #: The configuration size is not checked: the terms do not depend on ``q``.
    nq = None

    def __init__(self, n: int, inertia=1.0):
        if isinstance(n, bool) or int(n) != n or n < 1:
            raise ParameterError(f"n (number of joints) must be an integer >= 1, got {n!r}")
        self.n = int(n)
        d = np.array(inertia, dtype=np.float64)
        if d.ndim == 0:
            d = np.full(self.n, float(d))
        if d.shape != (self.n,) or not np.all(np.isfinite(d)) or np.any(d <= 0.0):
            raise ParameterError(f"inertia must be positive and finite, a scalar or shape ({self.n},), "
                                 f"got {inertia!r}")
        self.inertia = d
        self.inertia.flags.writeable = False
        # Private constant arrays handed to the kernel (never returned to the user).
        self._M = np.diag(d)
        self._C = np.zeros((self.n, self.n))
        self._g = np.zeros(self.n)

    def terms(self, q, v):
        """``(M_hat, C_hat, g_hat)``: new arrays (n, n), (n, n), (n,)."""
        _check_qv(q, v, None, self.n)
        return self._M.copy(), self._C.copy(), self._g.copy()

    def kernel_terms(self, q, v):
        """:meth:`terms` without checks or copies (the arrays must not be written)."""
        return self._M, self._C, self._g

    def __repr__(self) -> str:
        return f"NoNominal(n={self.n}, inertia={self.inertia.tolist()})"


#: The Pinocchio functions of :meth:`RigidNominal.kernel_terms`, in order: ``crba`` (M, upper triangle),
#: ``computeCoriolisMatrix`` (C(q, v)), ``computeGeneralizedGravity`` (G(q)).
RIGID_TERMS = (pin.crba, pin.computeCoriolisMatrix, pin.computeGeneralizedGravity)


class RigidNominal:
    """The rigid-body arm in air, from Pinocchio (docs/model.md sec. 2, without hydrodynamics).

    ``M_hat = crba(q)`` (symmetrized), ``C_hat = computeCoriolisMatrix(q, v)``,
    ``g_hat = computeGeneralizedGravity(q)``.

    Parameters
    ----------
    arm : uvms_pin.model.robot.ArmModel (RobotModel)
        The robot model the controller believes in (``q`` of size ``model.nq``,
        ``v`` of size ``n = model.nv``). The nominal uses its own Pinocchio
        ``Data``, so sharing ``arm`` with a plant (or a process-wide cache) is safe.
    """

    def __init__(self, arm):
        if not (hasattr(arm, "model") and hasattr(arm, "n")):
            raise ParameterError(f"arm must be a uvms_pin.model.robot.ArmModel, got {type(arm).__name__}")
        self.arm = arm
        self.n = int(arm.model.nv)
        self.nq = int(arm.model.nq)
        self._model = arm.model
        self._data = arm.model.createData()

    def terms(self, q, v):
        """``(M_hat, C_hat, g_hat)`` at the measured ``q`` (rad), ``v`` (rad/s): new arrays."""
        q, v = _check_qv(q, v, self.nq, self.n)
        M, C, g = self.kernel_terms(q, v)
        M = np.triu(M) + np.triu(M, 1).T  # Pinocchio's CRBA fills the upper triangle
        return M, np.array(C), np.array(g)

    def kernel_terms(self, q, v):
        """:meth:`terms` without checks; ``M_hat`` only in its upper triangle (as the kernel reads it)."""
        m, d = self._model, self._data
        crba, coriolis, gravity = RIGID_TERMS
        return crba(m, d, q), coriolis(m, d, q, v), gravity(m, d, q)   # M (upper triangle), C(q, v), G(q)

    def pinocchio_terms(self):
        """``(model, data)``: :meth:`kernel_terms` is :data:`RIGID_TERMS` on them (a compiled control loop
        makes the three calls itself)."""
        return self._model, self._data

    def __repr__(self) -> str:
        return f"RigidNominal({self.arm!r})"


class FullNominal:
    """Rigid arm plus the hydrodynamics of a plant built for the controller.

    ``M_hat = M + M_A``, ``C_hat = C``, ``g_hat = G + h_A - tau_D - G_B``
    (docs/model.md sec. 2, eq. 1 of the paper: every term of the plant except the
    disturbance, evaluated at the measured state).

    Parameters
    ----------
    plant : object
        Anything with ``plant.arm`` (an ArmModel) and
        ``plant.hydro_terms(q, v, t=0.0)`` returning an object with attributes
        ``M_A`` (n, n), ``h_A`` (n,), ``tau_D`` (n,), ``G_B`` (n,) (SI units,
        generalized coordinates) -- e.g. ``uvms_pin.plant.Plant``. The hydrodynamic
        terms are evaluated at ``t = 0`` (a time-varying current is frozen at its
        initial value).
    """

    def __init__(self, plant):
        if not hasattr(plant, "arm") or not callable(getattr(plant, "hydro_terms", None)):
            raise ParameterError("plant must have .arm (an ArmModel) and .hydro_terms(q, v, t), "
                                 f"got {type(plant).__name__}")
        self.plant = plant
        self._rigid = RigidNominal(plant.arm)
        self.n = self._rigid.n
        self.nq = self._rigid.nq

    def terms(self, q, v):
        """``(M_hat, C_hat, g_hat)`` at the measured ``q`` (rad), ``v`` (rad/s): new arrays."""
        q, v = _check_qv(q, v, self.nq, self.n)
        M, C, g = self.kernel_terms(q, v)
        M = np.triu(M) + np.triu(M, 1).T
        return M, np.array(C), g

    def kernel_terms(self, q, v):
        """:meth:`terms` without the symmetrization of ``M_hat``."""
        M, C, g = self._rigid.kernel_terms(q, v)
        H = self.plant.hydro_terms(q, v, t=0.0)
        n = self.n
        M_A = np.asarray(H.M_A, dtype=np.float64)
        h_A = np.asarray(H.h_A, dtype=np.float64)
        tau_D = np.asarray(H.tau_D, dtype=np.float64)
        G_B = np.asarray(H.G_B, dtype=np.float64)
        if M_A.shape != (n, n) or h_A.shape != (n,) or tau_D.shape != (n,) or G_B.shape != (n,):
            raise StateError(f"plant.hydro_terms gave shapes M_A {M_A.shape}, h_A {h_A.shape}, "
                             f"tau_D {tau_D.shape}, G_B {G_B.shape}; expected ({n}, {n}) and ({n},)")
        # M_A is symmetric, so the upper triangle of M + M_A is that of the full sum.
        return M + M_A, C, g + h_A - tau_D - G_B     # eq. 1: (M + M_A) q'' + C q' + h_A + G - G_B - tau_D

    def __repr__(self) -> str:
        return f"FullNominal({type(self.plant).__name__})"
