"""The cascade RBF-NN law shared by the NN and NN-NFTSM controllers (docs/model.md section 5).

One implementation of the law, for any sliding surface ``s = e_dot + theta``::

    tau_d = M_hat (q_ddot_d + theta_dot) + C_hat (q_dot_d + theta) + g_hat
            + W1_hat^T h1(X1) + alpha1 M_hat s                         (eq. 4, 16, 24)
    I_d   = K_me^-1 tau_d,        eta = I_d - I                        (eq. 4, 12)
    u     = R_e I_d + K_e q_dot + W2_hat^T h2(X2) + alpha2 L_e eta     (eq. 5, 16)
    W1_hat' = k1 h1 s^T - k2 W1_hat,  W2_hat' = k1 h2 eta^T - k2 W2_hat  (eq. 17)

with ``e = difference(q, q_d)`` (``q_d - q`` on revolute joints) and the RBF
inputs built from ``q`` in tangent coordinates ``difference(neutral, q)``. For
a continuous joint that is its angle wrapped to (-pi, pi], so an input ``q``
(or ``q_d``) jumps by 2 pi where the joint passes pi; the errors ``e``,
``e_dot`` and the rates do not.

The controller is digital: ``u`` is computed with the weights at the start of
the period and held; the weights are advanced by the exact solution of eq. 17
with ``h`` and ``s`` (``eta``) held over the period (zero-order hold)::

    W+ = exp(-k2 T) W + (1 - exp(-k2 T)) / k2 * k1 h s^T       (-> W + T k1 h s^T as k2 -> 0)

The arithmetic is one compiled kernel, :func:`~uvms_pin.control.kernels.cascade_law`;
the Pinocchio calls of the nominal model run in Python just before it.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import ParameterError, StateError
from .base import NO_ERROR, ControllerBase, NNState, RunLoop, check_size, declared_size, listed
from .gains import CascadeGains, MotorConstants, gains_from_keywords
from .kernels import (P_ROWS, SIGNALS, STATUS_NAMES, SURFACE_LINEAR, SURFACE_NFTSM, cascade_law,
                      cascade_run_step, compiled_entry, frobenius_norms, pack_params)
from .nominal import RIGID_TERMS, FullNominal, NoNominal, RigidNominal
from .rbf import RBFGrid, RBFLayer
from .surfaces import linear_terms, nftsm_terms

__all__ = ["CascadeNNController", "SIGNALS", "SURFACE_LINEAR", "SURFACE_NFTSM", "cascade_parts",
           "check_nominal"]


_COMMON_DOC = """nominal : NoNominal, RigidNominal, FullNominal, object or callable, optional
        The model ``(M_hat, C_hat, g_hat)`` the law compensates with: anything with
        ``n`` and ``terms(q, v)`` (``M_hat`` is taken as symmetric: its upper
        triangle is used), or a callable ``robot -> nominal`` called at
        :meth:`bind` with the nominal robot (e.g. ``RigidNominal``). Default:
        built at bind as ``RigidNominal(layout.description.load())``, the rigid
        robot of the URDF in air (the controller does not know the hydrodynamics
        nor the plant's true parameters).
    alpha1, alpha2 : float
        Feedback gains of the mechanical and electrical loops (eq. 16/24), > 0
        (1/s). Table I: 200.
    k1, k2 : float
        Adaptation gain and leakage of eq. 17, >= 0. Table I: 50 and 0.8 (1/s).
        ``k1 = 0`` switches the networks off (with zero initial weights).
    freeze_adaptation : float, optional
        Anti-windup of the weights (V), > 0; default None (off). At a control
        instant where a joint's commanded voltage exceeds it, ``|u_j| >
        freeze_adaptation``, that joint's columns of ``W1_hat`` and ``W2_hat``
        are held over the period instead of advancing by eq. 17 (conditional
        integration); the other joints adapt as usual. The controller does not
        know the drive's limit: set it at or a little below ``u_max``.
    R_e, L_e, K_e, K_me : float or array_like (n,)
        The controller's own nominal motor constants (never read from a plant):
        resistance (Ohm, >= 0), inductance (H, >= 0), back-EMF constant
        (V s/rad, >= 0), torque constant (N m/A, > 0). Table I: 1, 0.1, 0.5, 1.
    rbf1, rbf2 : RBFLayer or RBFGrid, optional
        Layers of the two networks; an ``RBFLayer``'s input dimension must be
        ``len(inputs) * n``. Default ``RBFGrid()``: 7 centres along
        [-1.5, 1.5] in every input, width 3, sized at bind.
    inputs1, inputs2 : sequence of str
        Signals stacked into ``X1`` and ``X2``, each (n,), from
        ``("q", "v", "I", "e", "e_dot", "q_d", "v_d", "a_d")`` (``I``: the motor
        currents). Defaults: ``X1 = [q, q_dot]``, ``X2 = [I, q_dot]``.
    n : int, optional
        Number of joints. Default: fixed by per-joint gains or a nominal
        instance, else sized to the robot by :meth:`bind` (``layout.nv``).
    gains : CascadeGains, optional
        ``alpha1, alpha2, k1, k2, freeze_adaptation`` as one object (then leave those keywords at their
        defaults).
    motors : MotorConstants, optional
        ``R_e, L_e, K_e, K_me`` as one object (same rule).
    label : str, optional
        Name for tables and plots."""


def cascade_parts(gains, motors, **keywords):
    """``(CascadeGains, MotorConstants)`` from the objects or the keywords (see :func:`gains_from_keywords`)."""
    g = gains_from_keywords(CascadeGains, gains, "gains",
                            **{k: keywords[k] for k in ("alpha1", "alpha2", "k1", "k2", "freeze_adaptation")})
    m = gains_from_keywords(MotorConstants, motors, "motors",
                            **{k: keywords[k] for k in ("R_e", "L_e", "K_e", "K_me")})
    return g, m


def check_nominal(nominal):
    """``nominal`` if it has ``n`` and ``terms(q, v)``, else :class:`ParameterError`."""
    n = getattr(nominal, "n", None)
    if not callable(getattr(nominal, "terms", None)) or n is None or int(n) < 1:
        raise ParameterError("nominal must have .n and .terms(q, v) -> (M_hat, C_hat, g_hat), e.g. "
                             "uvms_pin.control.RigidNominal(robot), or be a callable robot -> nominal; got "
                             f"{type(nominal).__name__}")
    return nominal


class CascadeNNController(ControllerBase):
    """The cascade RBF-NN law for a given sliding surface (base of NN and NN-NFTSM).

    Use :class:`~uvms_pin.control.nn.NNController` or
    :class:`~uvms_pin.control.nftsm.NFTSMController`; they differ only in
    the surface. See the module docstring for the law.
    """

    label = "cascade"

    def __init__(self, *, surface_kind: int, surface, gains: CascadeGains, motors: MotorConstants, nominal,
                 n, rbf1, rbf2, inputs1, inputs2, label):
        self.surface_kind = int(surface_kind)
        self.surface_gains = surface
        self.gains = gains
        self.motors = motors
        self.alpha1, self.alpha2, self.k1, self.k2 = gains.alpha1, gains.alpha2, gains.k1, gains.k2
        self.freeze_adaptation = gains.freeze_adaptation
        self.saturate = bool(getattr(surface, "saturate", False))
        if nominal is not None and (hasattr(nominal, "terms") or not callable(nominal)):
            check_nominal(nominal)                  # an instance (a callable is a factory, called at bind)
        self.nominal = self._nominal_arg = nominal
        self.inputs1 = self._check_inputs("inputs1", inputs1)
        self.inputs2 = self._check_inputs("inputs2", inputs2)
        self._layer_args = (self._check_layer_arg("rbf1", rbf1), self._check_layer_arg("rbf2", rbf2))
        nom_n = getattr(nominal, "n", None) if hasattr(nominal, "terms") else None
        size, source = declared_size([(f"n = {n}", None if n is None else check_size(n)),
                                      (f"a nominal model with n = {nom_n}", nom_n),
                                      (surface.size_source(), surface.size),
                                      (motors.size_source(), motors.size)])
        self._declare(size, source)
        for gs in (surface, motors):   # as given until sized
            for name in gs.per_joint_names():
                setattr(self, name, getattr(gs, name))
        self.rbf1, self.rbf2 = self._layer_args
        if size is not None:
            self._materialize(size)
        if label is not None:
            self.label = str(label)

    # -- construction helpers -------------------------------------------------
    @staticmethod
    def _check_inputs(name, inputs):
        if isinstance(inputs, str):
            inputs = (inputs,)
        try:
            names = tuple(str(s) for s in inputs)
        except TypeError:
            raise ParameterError(f"{name} must be a sequence of signal names from {SIGNALS}, "
                                 f"got {inputs!r}") from None
        bad = [s for s in names if s not in SIGNALS]
        if not names or bad:
            raise ParameterError(f"{name} must be a non-empty sequence of signal names from {SIGNALS}, "
                                 f"got {inputs!r}")
        return names

    @staticmethod
    def _check_layer_arg(name, layer):
        if layer is None:
            return RBFGrid()
        if not isinstance(layer, (RBFLayer, RBFGrid)):
            raise ParameterError(f"{name} must be a uvms_pin.control.rbf.RBFLayer or RBFGrid, got "
                                 f"{type(layer).__name__}")
        return layer

    @staticmethod
    def _sized_layer(name, layer, m):
        if isinstance(layer, RBFGrid):
            return layer.layer(m)
        if layer.m != m:
            raise ParameterError(f"{name} has input dimension {layer.m}, but its inputs need {m} "
                                 "(len(inputs) * n); give an RBFGrid to size it with the robot")
        return layer

    def _surface_matrix(self, n):
        """Rows ``(beta1 or Lambda, beta2, gamma1, gamma2, clip of the terminal term, boundary layer)`` (6, n)."""
        vec = self.surface_gains.vectors(n)
        P = np.zeros((6, n))
        if self.surface_kind == SURFACE_LINEAR:
            P[0], P[2], P[3], P[4] = vec["Lambda"], 1.0, 0.5, 1.0
        else:
            P[0], P[1], P[2], P[3] = vec["beta1"], vec["beta2"], vec["gamma1"], vec["gamma2"]
            P[4] = vec["w_bar"] if self.saturate else vec["ftsm_bound"]
            P[5] = vec["boundary_layer"]
        return P, vec

    def _materialize(self, n):
        """Size the gains, the layers and the kernel's parameter array for ``n`` joints."""
        S, vec = self._surface_matrix(n)
        vec.update(self.motors.vectors(n))
        for name, arr in vec.items():
            setattr(self, name, arr)
        self.rbf1 = self._sized_layer("rbf1", self._layer_args[0], len(self.inputs1) * n)
        self.rbf2 = self._sized_layer("rbf2", self._layer_args[1], len(self.inputs2) * n)
        idx = [np.concatenate([SIGNALS.index(s) * n + np.arange(n) for s in names]).astype(np.int64)
               for names in (self.inputs1, self.inputs2)]
        P = np.zeros((P_ROWS, n))
        P[:6] = S
        P[6], P[7], P[8], P[9] = self.R_e, self.L_e, self.K_e, self.K_me
        P.flags.writeable = False
        self._P = P
        self._params = pack_params(n, P, self.rbf1, idx[0], self.rbf2, idx[1], self.surface_kind,
                                   self.alpha1, self.alpha2, self.k1, self.k2, self.gains.freeze_level)
        self._shape1 = (self.rbf1.p, n)
        self._shape2 = (self.rbf2.p, n)

    def _setup(self, layout):
        n = self.n
        if int(layout.nz) != n or int(layout.nu) != n:
            raise ParameterError(
                f"{self.label} outputs motor voltages and reads the motor currents: it needs DC motors "
                f"(nz = nu = nv = {n}), but the plant has nz = {layout.nz}, nu = {layout.nu}; build the plant "
                "with actuation=DCMotors(), or use PDController")
        self.nominal = self._bind_nominal(layout)
        self._materialize(n)
        self._trusted_nominal = type(self.nominal) in (NoNominal, RigidNominal, FullNominal)
        self._terms = self.nominal.kernel_terms if self._trusted_nominal else self.nominal.terms

    def _bind_nominal(self, layout):
        nom = self._nominal_arg
        if nom is None or not hasattr(nom, "terms"):
            desc = getattr(layout, "description", None)
            if desc is None or not callable(getattr(desc, "load", None)):
                raise ParameterError(f"{self.label}: the layout has no robot description to build the nominal "
                                     "model from; pass nominal=RigidNominal(robot) (or NoNominal(n))")
            robot = desc.load()
            nom = RigidNominal(robot) if nom is None else check_nominal(nom(robot))
        nv, nq = int(layout.nv), int(layout.nq)
        nom_nq = getattr(nom, "nq", None)
        if int(nom.n) != nv or (nom_nq is not None and int(nom_nq) != nq):
            sizes = f"n = {nom.n} joints" + ("" if nom_nq is None else f" (nq = {nom_nq})")
            raise ParameterError(f"{self.label}: the nominal model has {sizes} but the robot has nv = {nv} "
                                 f"(nq = {nq}); build the nominal from the same robot")
        return nom

    # -- protocol -------------------------------------------------------------
    def initial_state(self, W1_hat=None, W2_hat=None) -> NNState:
        """The state at t = 0: zero weights (docs/model.md sec. 5) unless given.

        Parameters
        ----------
        W1_hat : array_like (p1, n), optional
        W2_hat : array_like (p2, n), optional
            Initial weights (copied), e.g. from a previous run.

        Returns
        -------
        NNState

        Raises
        ------
        StateError
            The controller is not sized yet (bind it first), or weights of the wrong shape.
        """
        if self.n is None:
            self._require_bound()
        W1 = self._weights("W1_hat", W1_hat, self._shape1)
        W2 = self._weights("W2_hat", W2_hat, self._shape2)
        return NNState(W1, W2)

    @staticmethod
    def _weights(name, W, shape):
        if W is None:
            return np.zeros(shape)
        W = np.array(W, dtype=np.float64)
        if W.shape != shape:
            raise StateError(f"{name} must have shape {shape}, got {W.shape}")
        if not np.all(np.isfinite(W)):
            raise StateError(f"{name} has non-finite entries")
        return W

    def update_trusted(self, t, meas, ref, state, period):
        """One control step without input checks: voltages ``u`` (n,) (V) and the state at ``t + period``.

        Parameters
        ----------
        t : float
            Time (s); the law is time-invariant.
        meas : Measurement
            ``(q (nq,), v (nv,), z (nv,))``: positions, velocities, motor currents (rad, rad/s, A).
        ref : tuple of 3 ndarray
            ``(q_d (nq,), q_dot_d (nv,), q_ddot_d (nv,))`` (rad, rad/s, rad/s^2).
        state : NNState
            Weights at ``t``.
        period : float
            Control period T (s), >= 0: ``u`` is held and the weights advance by T.

        Returns
        -------
        u : ndarray (n,)
            Motor voltages (V), a new array.
        new_state : NNState
            Weights at ``t + T`` (new arrays; ``state`` is not modified).

        Raises
        ------
        StateError
            Non-finite measurement, reference, nominal terms or weights.
        """
        q, v, z = meas
        q_d, v_d, a_d = ref
        W1, W2 = state
        M, C, g = self._terms(q, v)
        if not self._trusted_nominal:
            M, C, g = self._check_terms(M, C, g)
        geo = self.geometry
        if geo.euclidean:
            e = NO_ERROR                                   # the kernel forms e = q_d - q
        else:
            e = geo.error(q, q_d)                          # e = difference(q, q_d)
            q, q_d = geo.tangent(q), geo.tangent(q_d)      # RBF inputs in tangent coordinates
        u = np.empty(self.n)
        W1n = np.empty(self._shape1)
        W2n = np.empty(self._shape2)
        status = cascade_law(q, v, z, q_d, v_d, a_d, e, M, C, g, W1, W2, self._params, float(period), u, W1n,
                             W2n)
        if status:
            raise StateError(f"{self.label}: non-finite entries in {STATUS_NAMES[status]}")
        return u, NNState(W1n, W2n)

    def run_loop(self, state, x, reference, period, steps):
        """The simulator's fast path: :meth:`update_trusted` for one run, compiled (:class:`RunLoop`).

        Parameters
        ----------
        state : NNState
            The state at t = 0 (copied).
        x : ndarray (nq + nv + nz,)
            The measured state ``[q, v, z]``, overwritten in place by the stepper before each update.
        reference : tuple of 3 ndarray
            ``(Q_d, V_d, A_d)`` of the run, each (steps + 1, n).
        period : float
            Control period T (s).
        steps : int

        Returns
        -------
        RunLoop or None
            None when the joints are not all revolute or prismatic or the nominal model is a user's
            (then the simulator calls :meth:`update_trusted`).
        """
        parts = self.compiled_parts()
        if parts is None:
            return None
        params, terms, rigid = parts
        run = RunLoop(params, state, self.n, ("w1_norm", "w2_norm"), reference, period, steps)
        buf = run.buffer
        L = self.layout
        q, v = x[:L.nq], x[L.nq:L.nq + L.nv]
        law = compiled_entry(cascade_run_step, buf, x, *terms(q, v), 0)   # the types of every call's arguments
        if rigid is not None:         # terms' three Pinocchio calls made here: one Python call less a step
            m, d = rigid
            crba, coriolis, gravity = RIGID_TERMS

            def update(k):
                return law(buf, x, crba(m, d, q), coriolis(m, d, q, v), gravity(m, d, q), k)
        else:
            def update(k):
                M, C, g = terms(q, v)
                return law(buf, x, M, C, g, k)

        run.update = update
        run.on_error({code: f"{self.label}: non-finite entries in {text}" for code, text in STATUS_NAMES.items()})
        return run

    def compiled_parts(self):
        """``(params, terms, rigid)`` for a compiled loop -- the law's packed constants, ``terms(q, v) -> (M, C,
        g)`` of the nominal model and, for a :class:`RigidNominal`, its Pinocchio ``(model, data)`` (``terms``
        is then :data:`RIGID_TERMS` on them; else None) -- or None when the loop must call
        :meth:`update_trusted` (joints that are not all revolute or prismatic, or a nominal model that is
        not one of uvms_pin's)."""
        if not (self.geometry.euclidean and self._trusted_nominal):
            return None
        rigid = self.nominal.pinocchio_terms() if isinstance(self.nominal, RigidNominal) else None
        return self._params, self._terms, rigid

    def _check_state(self, state):
        try:
            W1, W2 = state.W1_hat, state.W2_hat
        except AttributeError:
            raise StateError(f"state must be an NNState (from initial_state()), got "
                             f"{type(state).__name__}") from None
        if (not isinstance(W1, np.ndarray) or not isinstance(W2, np.ndarray)
                or W1.shape != self._shape1 or W2.shape != self._shape2
                or W1.dtype != np.float64 or W2.dtype != np.float64):
            raise StateError(f"state weights must be float arrays of shapes {self._shape1} and "
                             f"{self._shape2}; build the state with initial_state()")
        if not (np.all(np.isfinite(W1)) and np.all(np.isfinite(W2))):
            raise StateError(f"{self.label}: non-finite entries in {STATUS_NAMES[4]}")

    def _check_terms(self, M, C, g):
        n = self.n
        M = np.asarray(M, dtype=np.float64)
        C = np.asarray(C, dtype=np.float64)
        g = np.asarray(g, dtype=np.float64)
        if M.shape != (n, n) or C.shape != (n, n) or g.shape != (n,):
            raise StateError(f"nominal.terms must return shapes ({n}, {n}), ({n}, {n}), ({n},); got "
                             f"{M.shape}, {C.shape}, {g.shape}")
        return M, C, g

    def signals(self, state) -> dict:
        """``{"w1_norm": ||W1_hat||_F, "w2_norm": ||W2_hat||_F}`` of a state's weights.

        The names are those of the weight-norm records of
        :class:`~uvms_pin.sim.results.Results` (``Results.w1_norm``, ``Results.w2_norm``).
        """
        W1, W2 = state
        n1, n2 = frobenius_norms(W1, W2)
        return {"w1_norm": n1, "w2_norm": n2}

    def surface(self, e, e_dot):
        """``(theta, theta_dot)`` (n,) of this controller's sliding surface, ``s = e_dot + theta``.

        Parameters
        ----------
        e, e_dot : array_like (n,)
            Joint error ``difference(q, q_d)`` (rad) and its rate (rad/s), finite.
            An unsized controller takes any ``n`` (its gains are scalars).
        """
        e, e_dot, P = self._errors_and_rows(e, e_dot)
        if self.surface_kind == SURFACE_LINEAR:
            return linear_terms(e, e_dot, P[0])
        theta, theta_dot, _ = nftsm_terms(e, e_dot, P[0], P[1], P[2], P[3], P[4], P[5])
        return theta, theta_dot

    def _errors_and_rows(self, e, e_dot):
        e = np.ascontiguousarray(e, dtype=np.float64)
        e_dot = np.ascontiguousarray(e_dot, dtype=np.float64)
        n = self.n if self.n is not None else (e.shape[0] if e.ndim == 1 else -1)
        if e.shape != (n,) or e_dot.shape != (n,):
            raise StateError(f"e and e_dot must have shape ({n},), got {e.shape}, {e_dot.shape}")
        if not (np.all(np.isfinite(e)) and np.all(np.isfinite(e_dot))):
            raise StateError("e and e_dot must be finite")
        P = self._P if self.n is not None else self._surface_matrix(n)[0]
        return e, e_dot, P

    def _gains_repr(self) -> str:
        parts = [f"{k}={listed(getattr(self, k))}" for k in self.surface_gains.per_joint_names()
                 if k != "ftsm_bound" and not (k == "boundary_layer" and not np.any(getattr(self, k)))]
        if self.surface_kind == SURFACE_NFTSM:
            parts.append(f"saturate={self.saturate}")
        return ", ".join(parts) + ", "

    def __repr__(self) -> str:
        freeze = "" if math.isinf(self.freeze_adaptation) else f", freeze_adaptation={self.freeze_adaptation:g}"
        return (f"{type(self).__name__}(n={self.n}, {self._gains_repr()}alpha1={self.alpha1:g}, "
                f"alpha2={self.alpha2:g}, k1={self.k1:g}, k2={self.k2:g}{freeze}, nominal={self.nominal!r}, "
                f"rbf1={self.rbf1!r}, rbf2={self.rbf2!r}, inputs1={self.inputs1}, inputs2={self.inputs2})")


#: The parameter section shared by the NN and NN-NFTSM docstrings.
COMMON_PARAMETERS_DOC = _COMMON_DOC
