"""The paper's comparison: PD, NN and NN-NFTSM tracking the helix under a 200 N·m pulse on joint1.

The pulse acts during [1.7, 1.8) s (docs/model.md §3); every description of it below is generated from
the profile itself (``describe()``), units included.

    python examples/track_helix.py                 # table + figures into out/track_helix/
    python examples/track_helix.py --format svg pdf   # the figures as vector files
    python examples/track_helix.py --ablation      # also: what each part of NN-NFTSM contributes
    python examples/track_helix.py --meshcat       # and watch the three arms in the browser

Writes a run folder, as ``uvms-pin compare`` does (uvms_pin.report.RunFolder): one .npz
and one .csv per controller, metrics.json, table.txt, run.json; then the paper-style
figures (Fig. 2-8) and comparison.html (a self-contained Meshcat animation, when meshcat
is installed). On an empty numba cache (the first run after installing) the controllers' kernels
compile in a second process while the plant's compile here (uvms_pin.ahead).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import uvms_pin as up
from uvms_pin.cli import ProgressBar
from uvms_pin.ahead import compile_ahead
from uvms_pin.config import paper_spec
from uvms_pin.paper import ablation_controllers, paper_controllers, paper_plant, paper_reference
from uvms_pin import report
from uvms_pin.report import RunFolder
from uvms_pin.sim.simulate import compare

ROOT = Path(__file__).resolve().parent.parent


def run(controllers: dict, plant, reference, dt: float, control_period, folder: RunFolder | None = None):
    """Run each controller; save it into ``folder`` as it finishes."""
    results = {}
    for label, ctrl in controllers.items():
        t0 = time.perf_counter()
        bar = ProgressBar(label, label_width=22)           # drawn on a terminal only
        results.update(compare(plant, {label: ctrl}, reference, dt=dt, control_period=control_period,
                               progress=bar, on_divergence="return"))
        bar.clear()
        r = results[label]
        if folder is not None:
            folder.save(label, r)
        note = f": {r.message}"[:160] if r.status != "complete" else ""
        print(f"  {label:<22} {time.perf_counter() - t0:6.2f} s wall, status {r.status}{note}")
    return results


def update_readme(section: str, table: str, figure: Path | None = None) -> None:
    """Put a generated table (and figure) between the README's ``track_helix:<section>`` markers."""
    readme = ROOT / "README.md"
    text = readme.read_text()
    start, end = f"<!-- track_helix:{section}:start -->", f"<!-- track_helix:{section}:end -->"
    if start not in text or end not in text:
        print(f"README.md has no track_helix:{section} markers; not updated")
        return
    block = f"{start}\n```text\n{table}\n```\n"
    if figure is not None:
        docs = ROOT / "docs"
        docs.mkdir(exist_ok=True)
        (docs / figure.name).write_bytes(figure.read_bytes())
        block += f"\n![{figure.stem}](docs/{figure.name})\n"
    head, rest = text.split(start, 1)
    tail = rest.split(end, 1)[1]
    readme.write_text(head + block + end + tail)
    print(f"README.md: {section} updated")


def _start_page(path, runs, arm, events):
    """Export the HTML page in a forked process while the figures are drawn (None where fork is not
    available); the process exits 0 once the page is written, else the caller writes it itself."""
    import multiprocessing
    import threading

    if "fork" not in multiprocessing.get_all_start_methods() or threading.active_count() != 1:
        return None

    def export():
        from uvms_pin import viz

        try:
            viz.export_html(path, runs, arm=arm, helix=runs[0].p_d, events=events)
        except Exception:                # the parent writes it again and reports the error
            os._exit(1)
        os._exit(0)

    job = multiprocessing.get_context("fork").Process(target=export, daemon=True)
    job.start()
    return job


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("out/track_helix"), help="output folder")
    ap.add_argument("--dt", type=float, default=1e-3, help="integration step (s)")
    ap.add_argument("--control-period", type=float, default=None, help="control period (s), default dt")
    ap.add_argument("--ablation", action="store_true", help="also run the NN-NFTSM ablation")
    ap.add_argument("--format", dest="formats", nargs="+", default=["png"], metavar="FMT",
                    help="figure file format(s): png (default), svg, pdf")
    ap.add_argument("--no-figures", action="store_true", help="skip the figures")
    ap.add_argument("--jobs", type=int, default=min(4, os.cpu_count() or 1),
                    help="processes drawing the figures side by side (default: the CPUs, at most 4; on two "
                         "cores 2 takes 0.86 x the wall time of 1)")
    ap.add_argument("--meshcat", action="store_true", help="replay the comparison in a Meshcat viewer")
    ap.add_argument("--speed", type=float, default=1.0, help="Meshcat replay speed (1 = real time)")
    ap.add_argument("--update-readme", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    from uvms_pin.plotting import check_formats

    try:
        formats = check_formats(args.formats)                 # before anything runs
    except up.ParameterError as exc:
        ap.error(str(exc))                                    # exit status 2

    with compile_ahead(paper_spec()) as ahead:   # an empty numba cache: the controllers compile in a second process
        plant = paper_plant()
        ahead.compile_plant(plant)                 # and the plant here, meanwhile
    reference = paper_reference(plant.arm.copy())
    names = plant.robot.v_names
    disturbance = report.disturbance_text(plant.disturbance, names)     # "200 N·m on joint1 during [1.7, 1.8) s"
    events = report.disturbance_events(plant.disturbance, names)      # the viewer's markers: {text: start time}
    t_on = min(events.values(), default=0.0)                           # 1.7 s
    print(f"uvms_pin {up.__version__}: {plant}")
    print(f"helix {reference.path}, disturbance: {disturbance}")
    print(f"RK4, dt = {args.dt:g} s, control period = {args.control_period or args.dt:g} s, "
          f"{reference.duration:g} s")

    controllers = paper_controllers()
    out = RunFolder(args.out, list(controllers), name="paper",
                    command=["examples/track_helix.py"] + list(sys.argv[1:] if argv is None else argv),
                    disturbance=disturbance, replace=True)     # a fresh folder, swapped in whole at close()
    results = run(controllers, plant, reference, args.dt, args.control_period, out)
    table = out.finish(results, status="complete" if all(r.status == "complete" for r in results.values())
                       else "diverged")             # metrics.json, table.txt, run.json
    after = report.comparison_table(results, t_from=t_on)
    print(f"\nEnd-effector tracking over the whole run ({reference.duration:g} s):")
    print(table)
    print(f"\nFrom the disturbance on ({disturbance}; t >= {t_on:g} s):")
    print(after)

    if args.ablation:
        abl = run(ablation_controllers(), plant, reference, args.dt, args.control_period)
        abl_table = report.comparison_table(abl)
        print("\nAblation of NN-NFTSM (whole run):")
        print(abl_table)
        out.write_text("ablation.txt", abl_table + "\n")
        if args.update_readme:
            update_readme("ablation", abl_table)

    runs = list(results.values())
    page = out.path / "comparison.html"
    page_job = _start_page(page, runs, plant.arm, events) if not args.no_figures else None
    if not args.no_figures:
        from uvms_pin.plotting import paper_figures

        paths = paper_figures(results, out.path, formats=formats, jobs=args.jobs)
        print(f"\n{len(paths)} figures in {out.target}/")
        if args.update_readme:
            update_readme("table", table, out.path / f"fig5_tracking_error.{formats[0]}")

    from uvms_pin import viz

    try:
        if page_job is None or page_job.join() or page_job.exitcode != 0:   # not forked, or the fork failed
            viz.export_html(page, runs, arm=plant.arm, helix=runs[0].p_d, events=events)
        print(f"self-contained animation (open in a browser): {out.target / page.name}")
        if args.meshcat:
            viz.play_comparison(runs, arm=plant.arm, helix=runs[0].p_d, events=events, speed=args.speed)
    except up.OptionalDependencyError as exc:
        print(f"(no Meshcat animation: {exc})")
    out.close()                                        # the new folder replaces the old one whole
    print(f"results, metrics.json and table.txt in {out.path}/")
    return 0


if __name__ == "__main__":
    sys.exit(main())
