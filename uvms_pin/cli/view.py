"""``uvms-pin view``: replay saved results in Meshcat, or write a self-contained HTML animation."""

from __future__ import annotations

import difflib
import time
from pathlib import Path

from .common import EXIT_OK, INTERRUPTS, UsageError, echo, say

__all__ = ["add_parser", "command", "load_runs"]


def add_parser(sub) -> None:
    """Register ``view``."""
    p = sub.add_parser("view", help="replay saved results in Meshcat",
                       description="Replay saved results (a run folder or .npz files) in a Meshcat viewer, "
                                   "or write a self-contained HTML animation.")
    p.add_argument("paths", nargs="+", metavar="PATH", help="run folder(s) or .npz result file(s)")
    p.add_argument("--controller", "-c", dest="controllers", action="append", default=None, metavar="LABEL",
                   help="show only this controller (repeatable)")
    p.add_argument("--html", metavar="FILE", help="write a self-contained HTML animation instead of serving")
    p.add_argument("--speed", type=float, default=1.0, help="playback speed (1 = real time)")
    p.add_argument("--fps", type=float, default=30.0, help="playback frame rate")
    p.add_argument("--no-browser", action="store_true", help="do not open a browser (print the URL only)")
    p.add_argument("--wait", type=float, default=15.0,
                   help="seconds to wait for a browser before playing (0: do not wait)")
    p.set_defaults(func=command)


def _entries(run: dict, path: Path) -> dict:
    """The ``controllers`` of a run.json, each with its ``npz``; ResultsFileError if it is not one."""
    from ..errors import ResultsFileError

    entries = run.get("controllers") if isinstance(run, dict) else None
    if not isinstance(entries, dict) or not all(isinstance(e, dict) and isinstance(e.get("npz"), str)
                                                for e in entries.values()):
        raise ResultsFileError(f"{str(path)!r} is not the run.json of a uvms_pin run folder (no controllers with "
                               "their .npz files); restore it, or remove it to view the folder's *.npz files",
                               path=path)
    return entries


def _note_unfinished(run: dict, folder: Path) -> None:
    """Say so when the run of ``folder`` never ended (its process was killed while ``run.json`` said "running")."""
    from ..folders import pid_alive

    pid = run.get("pid")
    if run.get("status") == "running" and isinstance(pid, int) and not pid_alive(pid):
        saved = [k for k, e in run["controllers"].items() if e.get("status") not in ("pending", "running")]
        say(f"the run in {str(folder)!r} never ended (its process {pid} is gone); showing what it saved: "
            f"{', '.join(saved) or 'nothing'}")


def load_runs(paths, labels):
    """Results to replay and the scenario they came from (a :class:`~uvms_pin.config.Scenario`, or None)."""
    from ..config import Scenario
    from ..report import read_json
    from ..sim.results import Results

    runs, scenario = [], None
    for raw in paths:
        p = Path(raw)
        if p.is_dir():
            files = []
            manifest = p / "run.json"
            if manifest.is_file():
                run = read_json(manifest, "run.json")
                entries = _entries(run, manifest)
                _note_unfinished(run, p)
                files = [p / e["npz"] for e in entries.values() if (p / e["npz"]).is_file()]
            if not files:
                files = sorted(p.glob("*.npz"))
            if not files:
                raise UsageError(f"no results (*.npz) in the folder {str(p)!r}")
            folder = p
        elif p.is_file():
            files, folder = [p], p.parent
        else:
            raise FileNotFoundError(f"no such results file or run folder: {str(p)!r}")
        runs += [Results.load(f) for f in files]
        if scenario is None and (folder / "scenario.toml").is_file():
            scenario = Scenario.from_toml(folder / "scenario.toml")
    if labels:
        have = [r.controller for r in runs]
        for lab in labels:
            if lab not in have:
                near = difflib.get_close_matches(lab, have, n=1)
                hint = f"did you mean {near[0]!r}?" if near else f"the results are {', '.join(have)}"
                raise UsageError(f"--controller {lab!r}: no such results; {hint}")
        runs = [r for lab in labels for r in runs if r.controller == lab]
    return runs, scenario


def command(args) -> int:
    """Replay (or export) the runs selected."""
    from .. import viz
    from ..model.robot import load_arm

    runs, scenario = load_runs(args.paths, args.controllers)
    empty = [r.controller for r in runs if len(r) == 0]
    if empty:
        say(f"skipping {', '.join(empty)}: no samples recorded")
        runs = [r for r in runs if len(r)]
    if not runs:
        raise UsageError("nothing to replay: every run selected has no samples")
    arm = scenario.spec.plant_robot() if scenario is not None else load_arm()
    for r in runs:
        if r.n != arm.n:
            raise UsageError(f"the results of {r.controller!r} have {r.n} joints but the arm has {arm.n}; "
                             "view them from their run folder (it holds their scenario.toml)")
    events = scenario.events() if scenario is not None else {}
    name = scenario.name if scenario is not None else "results"
    title = f"uvms-pin: {name} ({', '.join(r.controller for r in runs)})"
    if args.html:
        path = viz.export_html(args.html, runs, arm=arm, speed=args.speed, fps=args.fps, events=events,
                               title=title)
        echo(f"HTML animation: {path}\n")
        return EXIT_OK
    viewer = viz.play_comparison(runs, arm=arm, speed=args.speed, fps=args.fps, events=events,
                                 open_browser=False if args.no_browser else None, wait=args.wait)
    print(f"Meshcat viewer at {viewer.url}; the replay loops in the browser. Ctrl-C to stop.", flush=True)
    try:
        while True:
            time.sleep(3600)
    except KeyboardInterrupt:           # Ctrl-C is how the replay ends (0); SIGTERM or SIGHUP stop it (143, 129)
        pass
    finally:
        viewer.close()
    return EXIT_OK if INTERRUPTS.name == "SIGINT" else INTERRUPTS.exit_status
