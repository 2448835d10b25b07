"""What every figure of the package shares: the figure, its colours, units, shading, legend and file.

A figure is a :class:`matplotlib.figure.Figure` on an Agg canvas made by
:func:`new_figure` (no pyplot: nothing is registered globally, a figure is
freed when its last reference goes); :func:`save_figure` writes it. The data
helpers turn a :class:`~uvms_pin.sim.results.Results` into what is drawn:
:func:`joint_coordinates` (one column per joint), :func:`joint_error`
(``q_d (-) q`` per joint, docs/model.md §7) and :func:`input_unit`.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

import numpy as np

from ..errors import ParameterError
from ..palette import CONTROLLER_COLORS, controller_hex, hex_color
from ..sim.metrics import configuration_groups, joint_error, quaternion_log_error

__all__ = ["COLORS", "REFERENCE_COLOR", "SHADE_COLOR", "FORMATS", "LEGEND_COLUMNS", "PNG_DPI", "PNG_COMPRESS_LEVEL",
           "pyplot", "new_figure", "save_figure", "check_formats", "run_items", "shade_disturbance", "outside_legend",
           "input_unit", "joint_coordinates", "joint_error", "joint_units"]

#: Colour ("#rrggbb") of each controller: :data:`uvms_pin.palette.CONTROLLER_COLORS`, shared with the viewer.
COLORS = {label: hex_color(c) for label, c in CONTROLLER_COLORS.items()}

#: Colour of the desired trajectory: the black of the Okabe-Ito set the palette is drawn from.
REFERENCE_COLOR = "#000000"

#: Grey of the disturbance window (a shaded span, not a trace).
SHADE_COLOR = "0.85"

#: File formats :func:`save_figure` and :func:`~uvms_pin.plotting.paper_figures` write.
FORMATS = ("png", "svg", "pdf")

#: Entries per row of a legend of :func:`outside_legend`.
LEGEND_COLUMNS = 5

#: Resolution of the PNG files (dots per inch).
PNG_DPI = 110

#: zlib level of the PNG files: 3 writes a figure's pixels about twice as fast as the default 6, for files a few
#: kilobytes larger; the pixels are the same (PNG is lossless).
PNG_COMPRESS_LEVEL = 3


def pyplot():
    """``matplotlib.pyplot`` on a file backend (Agg unless a file backend is already chosen).

    The figures of this package do not need it (they are built by :func:`new_figure`);
    it stays for callers that draw with pyplot and save with :func:`save_figure`.
    """
    import matplotlib

    if matplotlib.get_backend().lower() not in ("agg", "pdf", "svg", "cairo"):
        matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def new_figure(width: float, height: float, *, left: float = 1.0, right: float = 0.25, top: float = 0.5,
               bottom: float = 0.9, hspace: float = 0.18, wspace: float = 0.08):
    """A :class:`~matplotlib.figure.Figure` on an Agg canvas, its subplot margins fixed in inches.

    Fixed margins instead of a layout engine keep a figure quick to draw: the
    bottom one holds the x tick labels, the x label and the legend row of
    :func:`outside_legend`, the top one the title.

    Parameters
    ----------
    width, height : float
        Size (inches).
    left, right, top, bottom : float
        Margins around the grid of axes (inches).
    hspace, wspace : float
        Gaps between rows and between columns of axes (fractions of an axes' height and width).
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height))
    FigureCanvasAgg(fig)
    fig.subplots_adjust(left=left / width, right=1 - right / width, top=1 - top / height, bottom=bottom / height,
                        hspace=hspace, wspace=wspace)
    return fig


def check_formats(formats) -> tuple:
    """``formats`` as a tuple of names of :data:`FORMATS` (a single name is one format), or ParameterError.

    Parameters
    ----------
    formats : str or iterable of str
        E.g. ``"pdf"`` or ``("png", "svg")``; case and a leading dot are ignored.
    """
    items = (formats,) if isinstance(formats, str) else tuple(formats)
    out = []
    for f in items:
        name = str(f).lower().lstrip(".")
        if name not in FORMATS:
            raise ParameterError(f"figure format {f!r} is not one of {{'png', 'svg', 'pdf'}}; "
                                 f"pass formats=('png',) or any of {FORMATS}")
        if name not in out:
            out.append(name)
    if not out:
        raise ParameterError(f"no figure format given; pass formats=('png',) or any of {FORMATS}")
    return tuple(out)


def save_figure(fig, path, *, format: str | None = None) -> Path:
    """Write a figure atomically (PNG at 110 dpi, or SVG / PDF), close it, and return the path.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        A figure of :func:`new_figure` or of pyplot (then closed in pyplot too).
    path : str or os.PathLike
        Output file; a failed write leaves any old file as it was.
    format : {"png", "svg", "pdf"}, optional
        Default: the suffix of ``path``, else ``"png"``.
    """
    from ..sim.results import atomic_write

    path = Path(path)
    fmt = check_formats(format or path.suffix or "png")[0]
    png = {"pil_kwargs": {"compress_level": PNG_COMPRESS_LEVEL}} if fmt == "png" else {}
    out = atomic_write(path, lambda f: fig.savefig(f, dpi=PNG_DPI, format=fmt, **png))
    if "matplotlib.pyplot" in sys.modules:      # a pyplot figure is held by pyplot until closed
        sys.modules["matplotlib.pyplot"].close(fig)
    return out


def run_items(runs) -> list:
    """``[(label, Results, "#rrggbb"), ...]`` of a comparison, in its order.

    Parameters
    ----------
    runs : mapping label -> Results, or iterable of Results
        The runs; a bare Results iterable takes each run's ``controller`` as its label.
        Colours follow the labels (:func:`uvms_pin.palette.controller_hex`), by position for unknown ones.
    """
    pairs = list(runs.items()) if hasattr(runs, "items") else [(r.controller, r) for r in runs]
    if not pairs:
        raise ParameterError("a figure needs at least one run; pass {label: Results}")
    return [(str(lab), r, controller_hex(lab, i)) for i, (lab, r) in enumerate(pairs)]


def shade_disturbance(ax, res) -> None:
    """Shade ``ax`` from the first to the last sample where ``res.delta`` is not zero (the disturbance window).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        A time plot.
    res : Results
        The run whose ``delta (N, nv)`` marks the window.
    """
    d = np.abs(res.delta).sum(axis=1) if len(res.delta) else np.zeros(0)
    on = np.flatnonzero(d > 0)
    if on.size:
        ax.axvspan(res.t[on[0]], res.t[on[-1]], color=SHADE_COLOR, zorder=0, label="disturbance")


def outside_legend(fig, handles=None, labels=None, *, ncol: int | None = None):
    """One legend of the whole figure in its bottom margin, below the axes (never over the data).

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        A figure of :func:`new_figure` (its bottom margin holds one legend row).
    handles, labels : list, optional
        Default: every labelled artist of the figure's axes, each label once.
    ncol : int, optional
        Columns (default: all entries on one row, up to :data:`LEGEND_COLUMNS`).
    """
    if handles is None:
        seen = {}
        for ax in fig.axes:
            for h, lab in zip(*ax.get_legend_handles_labels()):
                seen.setdefault(lab, h)
        labels, handles = list(seen), list(seen.values())
    if not handles:
        return None
    return fig.legend(handles, labels, loc="lower center", bbox_to_anchor=(0.5, 0.0),
                      ncol=ncol or min(len(handles), LEGEND_COLUMNS), fontsize=8, frameon=False, borderaxespad=0.3)


def input_unit(res) -> str:
    """Unit of a run's input ``res.u``: V (motor voltages), or N m when the run has no actuator state.

    A run records actuator states ``z (N, nz)`` when it has them; ``nz = 0``
    means the input is the joint torque itself (direct torque actuation).

    Parameters
    ----------
    res : Results-like
        Anything with ``z``.
    """
    z = getattr(res, "z", None)
    return "N m" if z is not None and np.ndim(z) == 2 and np.shape(z)[1] == 0 else "V"


def joint_coordinates(res, q) -> np.ndarray:
    """One column per joint of a configuration record: each continuous joint's ``(cos, sin)`` becomes its angle.

    Parameters
    ----------
    res : Results-like
        Its ``q_names`` (``"<joint>.cos"``, ``"<joint>.sin"`` for a continuous
        joint) say which columns pair up; without them ``q`` is returned as is.
    q : ndarray (N, nq)
        ``res.q`` or ``res.q_d``.

    Returns
    -------
    ndarray (N, n)
        Joint coordinates (rad or m); a continuous joint's angle is unwrapped over time.
    """
    q = np.asarray(q, dtype=float)
    cols = []
    for g in configuration_groups(res):
        if len(g) == 1:
            cols.append(q[:, g[0]][:, None])
        elif len(g) == 2:
            cols.append(np.unwrap(np.arctan2(q[:, g[1]], q[:, g[0]]))[:, None])
        else:              # a free flyer: position (m) and rotation vector log3(R) (rad)
            ident = np.tile([0.0, 0.0, 0.0, 1.0], (q.shape[0], 1))
            cols += [q[:, g[:3]], quaternion_log_error(ident, q[:, g[3:]])]
    return np.hstack(cols) if cols else np.zeros((q.shape[0], 0))


def joint_units(model=None, n: int | None = None) -> tuple:
    """Unit of each joint coordinate: ``"m"`` for a prismatic joint, ``"rad"`` otherwise.

    Parameters
    ----------
    model : pinocchio.Model, RobotModel or StateLayout, optional
        Anything with ``.model`` (or a ``pinocchio.Model`` itself); without it every joint is in rad.
    n : int, optional
        Number of joints when ``model`` is not given.
    """
    if model is None:
        return ("rad",) * int(n or 0)
    m = getattr(model, "model", model)
    units = []
    for j in range(1, m.njoints):
        kind = m.joints[j].shortname()[len("JointModel"):]
        if kind in _MIXED_UNITS:
            units.extend(_MIXED_UNITS[kind])
        else:
            prismatic = kind.startswith(("Prismatic", "Translation")) or re.fullmatch(r"P[XYZ]", kind)
            units.extend(["m" if prismatic else "rad"] * m.joints[j].nv)
    return tuple(units)


#: Joints whose tangent coordinates mix lengths and angles: translation first, rotation after.
_MIXED_UNITS = {"FreeFlyer": ("m",) * 3 + ("rad",) * 3, "Planar": ("m", "m", "rad")}
