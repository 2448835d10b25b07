"""The paper's figures of a comparison written as files: :func:`paper_figures`."""

from __future__ import annotations

import multiprocessing
import threading
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from ..errors import ParameterError
from .base import check_formats, save_figure
from .figures import (AXES, axis_errors, joint_angles, joint_errors, motor_currents, path_3d, tracking_error,
                      voltages, weights, xyz_tracking)

__all__ = ["paper_figures", "FIGURE_FILES"]

#: File name (without suffix) of each figure :func:`paper_figures` writes, in order, and the function drawing it.
FIGURE_FILES = {
    "fig2_path_3d": path_3d,
    "fig3_joint_angles": joint_angles,
    "fig4_xyz_tracking": xyz_tracking,
    "fig5_tracking_error": tracking_error,
    **{f"fig{num}_error_{a}": (lambda runs, a=a: axis_errors(runs, a)) for a, num in AXES.items()},
    "joint_errors": joint_errors,
    "currents": motor_currents,
    "voltages": voltages,
    "weights": weights,
}


def paper_figures(results, folder, *, prefix: str = "", formats=("png",), jobs: int = 1) -> list:
    """Write the figures of ``{label: Results}`` into ``folder``, one file per figure and format; returns the paths.

    The files are ``fig2_path_3d``, ``fig3_joint_angles``, ``fig4_xyz_tracking``,
    ``fig5_tracking_error``, ``fig6_error_x``, ``fig7_error_y``, ``fig8_error_z``
    (the paper's Fig. 2-8), ``joint_errors``, ``currents`` (left out when no run
    has motors), ``voltages`` and ``weights``, each ``.png`` / ``.svg`` / ``.pdf``
    (:data:`FIGURE_FILES`). Each file is written atomically and each figure
    freed once written.

    Parameters
    ----------
    results : mapping label -> Results
        Runs of one comparison; their colours follow the labels (:func:`uvms_pin.palette.controller_hex`)
        and, for unknown labels, their position.
    folder : path
        Created if missing.
    prefix : str
        Prepended to every file name.
    formats : str or sequence of {"png", "svg", "pdf"}
        File formats; PNG at 110 dpi.
    jobs : int
        Processes drawing the figures side by side: this one and ``jobs - 1`` workers (1: all here).
        The workers are forked from this process, so they share ``results`` without copying it;
        where forking is not available (Windows, macOS's default) or this process runs other
        threads, all figures are drawn here. The files are the same either way.

    Returns
    -------
    list of pathlib.Path
        In the order of :data:`FIGURE_FILES`, each figure's formats in the order given.

    Raises
    ------
    ParameterError
        A format outside {"png", "svg", "pdf"}, or ``jobs`` below 1 (before anything is drawn).
    """
    formats = check_formats(formats)
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ParameterError(f"jobs = {jobs!r}: give a whole number of processes >= 1 (1: draw here)")
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    has_motors = any(r.z.shape[1] for r in results.values())
    stems = [stem for stem, draw in FIGURE_FILES.items() if has_motors or draw is not motor_currents]
    jobs = min(jobs, len(stems))
    if jobs > 1 and "fork" in multiprocessing.get_all_start_methods() and threading.active_count() == 1:
        import matplotlib.backends.backend_agg  # noqa: F401  (imported once here, inherited by the workers)
        import matplotlib.figure  # noqa: F401

        mine = set(stems[::jobs])                       # every jobs-th figure here, the rest in the workers
        with ProcessPoolExecutor(jobs - 1, mp_context=multiprocessing.get_context("fork"), initializer=_adopt,
                                 initargs=(results,)) as pool:
            theirs = {stem: pool.submit(_write, None, stem, folder, prefix, formats)
                      for stem in stems if stem not in mine}
            drawn = {stem: _write(results, stem, folder, prefix, formats) for stem in stems if stem in mine}
            drawn.update({stem: part.result() for stem, part in theirs.items()})
        return [p for stem in stems for p in drawn[stem]]
    return [p for stem in stems for p in _write(results, stem, folder, prefix, formats)]


#: The comparison a forked worker of :func:`paper_figures` draws (inherited at the fork, never pickled).
_RUNS = None


def _adopt(results) -> None:
    global _RUNS
    _RUNS = results


def _write(results, stem: str, folder: Path, prefix: str, formats) -> list:
    """Draw one figure of ``results`` (default the worker's :data:`_RUNS`) and write it in each format."""
    fig = FIGURE_FILES[stem](_RUNS if results is None else results)
    return [save_figure(fig, folder / f"{prefix}{stem}.{fmt}", format=fmt) for fmt in formats]
