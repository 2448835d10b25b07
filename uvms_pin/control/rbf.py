"""Gaussian radial-basis-function layer (the ``h(X)`` of the paper's eq. 15-17).

A layer of ``p`` Gaussian nodes over an ``m``-dimensional input ``X``::

    h_j(X) = exp( -||X - c_j||^2 / (2 b_j^2) ),   j = 1..p          (docs/model.md section 5)

The network output ``W^T h(X)`` is formed by the controllers, which own the
weights ``W`` (p, n) as explicit state; this module only holds the fixed
centres ``c_j`` and widths ``b_j``. :class:`RBFGrid` is the unsized form of
the default layer: a controller turns it into an :class:`RBFLayer` when it is
bound and knows its input dimension.

The arithmetic is one compiled function, :func:`gaussian_rbf`, used both by
:meth:`RBFLayer.__call__` and inside the controller kernels (one
implementation of the formula).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from ..errors import ParameterError, StateError

__all__ = ["RBFLayer", "RBFGrid", "gaussian_rbf", "gaussian_rbf_flat"]


@numba.njit(cache=True, error_model="numpy")
def gaussian_rbf(X, centers, inv_two_b2):
    """Gaussian node activations ``h`` (p,) for one input ``X`` (m,) (compiled).

    Parameters
    ----------
    X : ndarray (m,)
        Network input.
    centers : ndarray (p, m)
        Node centres ``c_j`` (rows).
    inv_two_b2 : ndarray (p,)
        ``1 / (2 b_j^2)`` per node.

    Returns
    -------
    h : ndarray (p,)
        ``h_j = exp(-||X - c_j||^2 / (2 b_j^2))`` in (0, 1]; a new array.
        An input so far away that ``||X - c_j||^2`` overflows gives 0, never NaN.
    """
    p, m = centers.shape
    h = np.empty(p)
    gaussian_rbf_flat(X, 0, np.ascontiguousarray(centers).ravel(), 0, inv_two_b2, 0, p, m, h, 0)
    return h


@numba.njit(cache=True, error_model="numpy")
def gaussian_rbf_flat(X, xo, c, co, inv_two_b2, io, p, m, h, ho):
    """:func:`gaussian_rbf` on flat storage, by offsets (no array views, for the controller kernels).

    ``h[ho + j] = exp(-||X[xo:xo + m] - c_j||^2 * inv_two_b2[io + j])`` for ``j < p``, with the centre
    ``c_j = c[co + j m : co + (j + 1) m]`` (a row of the (p, m) centres).
    """
    for j in range(p):
        d2 = 0.0
        o = co + j * m
        for i in range(m):
            r = X[xo + i] - c[o + i]
            d2 += r * r
        h[ho + j] = math.exp(-d2 * inv_two_b2[io + j])  # docs/model.md sec. 5: h_j = exp(-|X - c_j|^2 / (2 b_j^2))


class RBFLayer:
    """A fixed layer of ``p`` Gaussian RBF nodes on an ``m``-dimensional input.

    Parameters
    ----------
    centers : array_like (p, m)
        Node centres ``c_j``, one per row; finite. A 1-D array (p,) is read as
        ``p`` nodes on a scalar input (m = 1).
    widths : float or array_like (p,)
        Node widths ``b_j`` (same unit as the input); positive and finite. A
        scalar is used for every node.

    Attributes
    ----------
    centers : ndarray (p, m)
        Read-only copy of the centres.
    widths : ndarray (p,)
        Read-only copy of the widths.
    p, m : int
        Number of nodes and input dimension.

    Raises
    ------
    ParameterError
        Empty or non-finite centres, a widths array of the wrong shape,
        or non-positive / non-finite widths.

    Examples
    --------
    >>> layer = RBFLayer.grid(6)          # docs/model.md default: 7 nodes on [-1.5, 1.5], b = 3
    >>> layer(np.zeros(6)).shape
    (7,)
    """

    def __init__(self, centers, widths=3.0):
        c = np.array(centers, dtype=float)
        if c.ndim == 1:
            c = c[:, None]
        if c.ndim != 2 or c.shape[0] < 1 or c.shape[1] < 1:
            raise ParameterError(f"centers must have shape (p, m) with p, m >= 1, got {np.shape(centers)}")
        if not np.all(np.isfinite(c)):
            raise ParameterError("centers must be finite; got non-finite entries")
        p = c.shape[0]
        b = np.array(widths, dtype=float)
        if b.ndim == 0:
            b = np.full(p, float(b))
        if b.shape != (p,):
            raise ParameterError(f"widths must be a scalar or have shape ({p},) (one per centre), "
                                 f"got {np.shape(widths)}")
        if not np.all(np.isfinite(b)) or np.any(b <= 0.0):
            raise ParameterError(f"widths must be positive and finite (b_j > 0), got {b}")
        c = np.ascontiguousarray(c)
        c.flags.writeable = False
        b.flags.writeable = False
        inv = 1.0 / (2.0 * b * b)
        inv.flags.writeable = False
        self.centers = c
        self.widths = b
        self.inv_two_b2 = inv  # 1 / (2 b_j^2), the form the kernels use
        self.p, self.m = c.shape

    @classmethod
    def grid(cls, n_inputs: int, nodes: int = 7, low: float = -1.5, high: float = 1.5,
             width: float = 3.0) -> "RBFLayer":
        """The docs/model.md default layer: ``nodes`` centres running together along ``[low, high]``.

        Centre ``j`` takes the same value ``low + j (high - low) / (nodes - 1)`` in
        every input dimension: a diagonal line of ``p = nodes`` centres, not a
        tensor grid (which would have ``nodes ** n_inputs`` nodes).

        Parameters
        ----------
        n_inputs : int
            Input dimension ``m`` (e.g. ``2 n`` for ``X = [q, q_dot]``).
        nodes : int
            Number of nodes ``p`` (>= 1); one node sits at ``low``.
        low, high : float
            Range of the centre values (``low <= high``, finite).
        width : float
            Width ``b`` of every node (> 0).

        Returns
        -------
        RBFLayer
            ``p = nodes``, ``m = n_inputs``.
        """
        if isinstance(n_inputs, bool) or int(n_inputs) != n_inputs or n_inputs < 1:
            raise ParameterError(f"n_inputs must be an integer >= 1, got {n_inputs!r}")
        if isinstance(nodes, bool) or int(nodes) != nodes or nodes < 1:
            raise ParameterError(f"nodes must be an integer >= 1, got {nodes!r}")
        low, high = float(low), float(high)
        if not (math.isfinite(low) and math.isfinite(high)) or low > high:
            raise ParameterError(f"low and high must be finite with low <= high, got low={low}, high={high}")
        values = np.linspace(low, high, int(nodes))
        centers = np.repeat(values[:, None], int(n_inputs), axis=1)  # c_j = values[j] * (1, ..., 1)
        return cls(centers, width)

    def __call__(self, X) -> np.ndarray:
        """Activations ``h`` (p,) for one input ``X`` (m,), or (N, p) for a time-major batch (N, m).

        Raises
        ------
        StateError
            ``X`` of the wrong shape or with non-finite entries.
        """
        X = np.asarray(X, dtype=float)
        if X.ndim == 2 and X.shape[1] == self.m:
            if not np.all(np.isfinite(X)):
                raise StateError("RBF input X has non-finite entries")
            out = np.empty((X.shape[0], self.p))
            for k in range(X.shape[0]):
                out[k] = gaussian_rbf(np.ascontiguousarray(X[k]), self.centers, self.inv_two_b2)
            return out
        if X.shape != (self.m,):
            raise StateError(f"RBF input X must have shape ({self.m},) or (N, {self.m}), got {X.shape}")
        if not np.all(np.isfinite(X)):
            raise StateError(f"RBF input X has non-finite entries: {X}")
        return gaussian_rbf(X, self.centers, self.inv_two_b2)

    def __repr__(self) -> str:
        return f"RBFLayer(p={self.p}, m={self.m}, widths in [{self.widths.min():g}, {self.widths.max():g}])"


@dataclass(frozen=True)
class RBFGrid:
    """The default layer before its input dimension is known: :meth:`RBFLayer.grid` of any ``m``.

    Attributes
    ----------
    nodes : int
        Number of nodes ``p`` (>= 1). Default 7 (docs/model.md section 5).
    low, high : float
        Range of the centre values, in the unit of the inputs (``low <= high``). Default [-1.5, 1.5].
    width : float
        Width ``b`` of every node, in the unit of the inputs (> 0). Default 3.
    """

    nodes: int = 7
    low: float = -1.5
    high: float = 1.5
    width: float = 3.0

    def __post_init__(self):
        RBFLayer.grid(1, self.nodes, self.low, self.high, self.width)   # the layer's own checks, once
        object.__setattr__(self, "nodes", int(self.nodes))
        for name in ("low", "high", "width"):
            object.__setattr__(self, name, float(getattr(self, name)))

    def layer(self, m: int) -> RBFLayer:
        """The layer on an ``m``-dimensional input."""
        return RBFLayer.grid(m, self.nodes, self.low, self.high, self.width)
