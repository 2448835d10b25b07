"""``uvms-pin run``: one controller of a scenario, everything saved into one run folder.

Also :func:`execute`, which ``compare`` shares: build the run once
(:func:`uvms_pin.config.build`), run its controllers one after the other on
the same plant and reference, saving each as it finishes, and write the run
folder (:class:`uvms_pin.report.RunFolder`).
"""

from __future__ import annotations

import sys
from pathlib import Path

from ..ahead import compile_ahead
from ..config import build, iter_run, spec_toml
from ..config.uvms import vehicle_figures
from ..report import RunFolder, default_run_folder, disturbance_text
from ..sim.results import check_memory
from . import progress as _progress
from .common import (EXIT_DIVERGED, EXIT_OK, INTERRUPTS, PROG, UsageError, add_scenario_args, echo, load_spec, note,
                     say)

__all__ = ["add_parser", "command", "add_run_args", "execute", "CODES"]

#: The exit statuses, for the help of run and compare.
CODES = ("exit status: 0 done, 2 bad input, an output folder in use or not empty, or a file that cannot be "
         "written, 3 a run diverged (partial results saved), 130 interrupted by Ctrl-C, 143 by SIGTERM, 129 by "
         "SIGHUP (partial results saved)")


def add_run_args(p) -> None:
    """``--out``, ``--overwrite``, ``--format``, ``--no-figures``, ``--quiet``, ``--dry-run``."""
    p.add_argument("--out", metavar="DIR", help="output folder, missing or empty (default "
                                                "runs/<scenario name>-<timestamp>)")
    p.add_argument("--overwrite", action="store_true",
                   help="replace the contents of an existing --out run folder (one holding a run.json); "
                        "without it a folder that is not empty is refused")
    p.add_argument("--format", dest="formats", nargs="+", default=["png"], metavar="FMT",
                   help="file format(s) of the figures: png (default), svg, pdf, one or several "
                        "(e.g. --format svg pdf; give SCENARIO before it)")
    p.add_argument("--no-figures", action="store_true", help="do not draw the figures")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress and no summary (errors only)")
    p.add_argument("--dry-run", action="store_true",
                   help="validate, print the resolved scenario (TOML) and stop without running")


def add_parser(sub) -> None:
    """Register ``run``."""
    p = sub.add_parser("run", help="run one controller of a scenario", epilog=CODES,
                       description="Run one controller of a scenario and save everything into one folder.")
    add_scenario_args(p)
    p.add_argument("--controller", "-c", metavar="LABEL",
                   help="the controller to run (needed when the scenario has several)")
    add_run_args(p)
    p.set_defaults(func=command)


def command(args) -> int:
    """Run the one controller chosen (or the scenario's only one)."""
    spec = load_spec(args)
    if args.controller is not None:
        labels = [args.controller]
    elif len(spec.labels) == 1:
        labels = list(spec.labels)
    else:
        raise UsageError(f"the scenario {spec.name!r} has {len(spec.labels)} controllers "
                         f"({', '.join(spec.labels)}); choose one with --controller LABEL, or run them all with: "
                         "uvms-pin compare")
    return execute(args, spec.select(labels))


def execute(args, spec) -> int:
    """Run ``spec`` (a RunSpec with only the controllers to run) and write the run folder; the exit status."""
    quiet = args.quiet
    args.formats = _figure_formats(args)                # a bad --format exits 2 before anything runs
    text = spec_toml(spec)                              # the resolved scenario: exactly what runs
    if args.dry_run:
        echo(text)
        return EXIT_OK
    with compile_ahead(spec) as ahead:                  # empty numba cache: the controllers compile in a 2nd process
        built = build(spec)                             # every ParameterError surfaces here, before any file
        ahead.compile_plant(built.plant)                # and the plant's stepper here, meanwhile
    layout = built.plant.layout
    check_memory(spec.duration, spec.simulation.dt, nq=layout.nq, nv=layout.nv, nz=layout.nz, nu=layout.nu,
                 runs=len(spec.labels), what=f"the scenario {spec.name!r} ({', '.join(spec.labels)})")
    disturbance = disturbance_text(built.plant.disturbance, built.plant.robot.v_names)
    out = Path(args.out) if args.out else default_run_folder(spec.name)
    with RunFolder(out, spec.labels, name=spec.name, command=[PROG] + args.argv, scenario_toml=text,
                   seed=spec.simulation.seed, disturbance=disturbance,
                   overwrite=bool(getattr(args, "overwrite", False))) as folder:
        note(f"scenario {spec.name!r}: {', '.join(spec.labels)}; {spec.duration:g} s; {disturbance} -> {out}",
             quiet)
        return _run_into(args, spec, built, folder)


def _run_into(args, spec, built, folder: RunFolder) -> int:
    """Run the controllers of ``spec`` one after the other, saving each into ``folder``; the exit status."""
    quiet = args.quiet
    results: dict = {}
    bars: dict = {}
    interrupted = False
    width = max(len(label) for label in spec.labels)

    def progress(label, fraction):
        INTERRUPTS.check()
        bar = bars.get(label)
        if bar is None:
            with INTERRUPTS.held():
                folder.start(label)                    # run.json: this one "running"
            bar = bars[label] = _progress.ProgressBar(label, enabled=None if not quiet else False,
                                                      delay=_progress.PROGRESS_DELAY, label_width=width)
        bar(fraction)

    def finish(label, res):
        with INTERRUPTS.held():                     # a file being saved is never cut by a signal
            results[label] = res
            folder.save(label, res)
        bar = bars.pop(label, None)
        if bar is not None:
            bar.clear()
        if not quiet:
            wall = folder.manifest["controllers"][label]["wall_time"]
            t_end = f"  (t = {res.t[-1]:.6g} s)" if res.status != "complete" and len(res) else ""
            sys.stderr.write(f"  {label:<{width}}  {res.status:<11} {wall:7.2f} s{t_end}\n")
            sys.stderr.flush()

    try:
        INTERRUPTS.deferring = True
        for label, res in iter_run(spec, progress=progress, on_divergence="return", built=built):
            finish(label, res)
            INTERRUPTS.check()
    except KeyboardInterrupt as exc:            # SimulationInterrupted carries the partial runs
        interrupted = True
        for label, res in getattr(exc, "runs", {}).items():
            if label not in results:
                finish(label, res)
    finally:
        INTERRUPTS.deferring = False
        for bar in bars.values():
            bar.clear()
    return _conclude(args, folder, results, interrupted, spec)


def _figure_formats(args) -> tuple:
    """The figure formats of ``--format`` (checked by :func:`uvms_pin.plotting.check_formats`), or UsageError."""
    from ..plotting.base import FORMATS, check_formats

    given = getattr(args, "formats", ("png",))
    bad = [f for f in given if str(f).lower().lstrip(".") not in FORMATS]
    if bad:
        raise UsageError(f"--format {' '.join(bad)}: figures are written as {', '.join(FORMATS)} only; "
                         f"give one or several of them (e.g. --format svg pdf)")
    return check_formats(given)


def _add_vehicle_figures(folder: RunFolder, figures: dict) -> None:
    """Put each run's vehicle figures into ``metrics.json`` under ``"vehicle"``."""
    from ..report import read_json, write_json

    path = folder.path / "metrics.json"
    summary = read_json(path, "metrics file")
    for label, fig in figures.items():
        summary[label]["vehicle"] = fig
    write_json(path, summary)


def _conclude(args, folder: RunFolder, results: dict, interrupted: bool, spec=None) -> int:
    """metrics.json, table.txt, run.json, the table on stdout, the figures, the messages; the exit status.

    A signal while the files are written waits for them (they are short); one
    while the figures are drawn stops the figures only. Either way ``run.json``
    ends with the exit status the command returns.
    """
    diverged = [label for label, res in results.items() if res.status == "diverged"]
    if interrupted:
        status, code = "interrupted", INTERRUPTS.exit_status
    elif diverged:
        status, code = "diverged", EXIT_DIVERGED
    else:
        status, code = "complete", EXIT_OK
    with INTERRUPTS.held():
        table = folder.finish(results, status=status, exit_status=code)
        if interrupted:
            folder.record(signal=INTERRUPTS.name)
        figures = vehicle_figures(spec, results) if spec is not None else {}     # {} for a fixed base
        if figures:
            _add_vehicle_figures(folder, figures)
    late = not interrupted and INTERRUPTS.pending          # a signal came while the files were written
    if figures:
        rows = [f"  {label}: max position deviation {f['max_position_deviation']:.4g} m, max attitude deviation "
                f"{f['max_attitude_deviation']:.4g} rad, "
                + (f"peak thrust {f['peak_thrust']:.4g} N" if f.get("peak_thrust") is not None else
                   f"peak force {f.get('peak_force') or 0:.4g} N (body wrench)") for label, f in figures.items()]
        table = table + "\nvehicle (from its set-point):\n" + "\n".join(rows)
    if not args.quiet:
        echo(table + "\n")
    if not args.no_figures and not late:   # last: derived from the files above, and the slowest part
        drawable = {label: res for label, res in results.items() if len(res) >= 2}
        if drawable:
            try:
                from ..plotting import paper_figures

                paper_figures(drawable, folder.path, formats=args.formats)
            except KeyboardInterrupt:
                late = True
            except Exception as exc:   # figures are derived: never lose the rest for them
                say(f"warning: figures not drawn: {type(exc).__name__}: {exc}")
    if late:
        INTERRUPTS.pending = False
        code = INTERRUPTS.exit_status
        folder.record(exit_status=code, signal=INTERRUPTS.name, figures="interrupted: not all drawn")
        say(f"interrupted by {INTERRUPTS.name} after the results were saved; the figures are not all drawn")
    if not args.quiet:
        echo(f"results in {folder.target}\n")
    for label in diverged:
        say(f"{label} {results[label].message}; the run up to then is saved")
    if interrupted:
        cut = [f"{label} at t = {res.t[-1]:.6g} s" if len(res) else f"{label} before t = 0"
               for label, res in results.items() if res.status == "interrupted"]
        by = "" if INTERRUPTS.name == "SIGINT" else f" by {INTERRUPTS.name}"
        say(f"interrupted{by}{' (' + ', '.join(cut) + ')' if cut else ''}; everything up to then is saved in "
            f"{folder.target}")
    return code
