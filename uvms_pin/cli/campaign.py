"""``uvms-pin campaign FILE``: run a Monte Carlo campaign file (:mod:`uvms_pin.campaign`) and write its report.

Exit status: 0 done (even with failed runs: they are the campaign's
findings), 1 a sample could not be run (missing after a worker failure), 2 a
bad campaign or option, 130 interrupted by Ctrl-C, 143 by SIGTERM, 129 by SIGHUP
(the finished samples are kept: ``--resume`` completes the campaign).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from .common import EXIT_OK, INTERRUPTS, echo, say
from .progress import ProgressBar

__all__ = ["add_parser", "command"]

EXIT_MISSING = 1


def add_parser(sub) -> None:
    """Register ``campaign``."""
    p = sub.add_parser("campaign", help="run a Monte Carlo robustness campaign",
                       description="Run a campaign file (many samples of a scenario) on local workers or a "
                                   "Dask cluster (uvms_pin.campaign).",
                       epilog="exit status: 0 done (failed runs are findings), 1 samples could not be run "
                              "(rerun with --resume), 2 bad input, 130 interrupted by Ctrl-C, 143 by SIGTERM "
                              "(finished samples kept)")
    p.add_argument("file", metavar="FILE", help="campaign TOML file")
    p.add_argument("--workers", type=int, default=None, metavar="N", help="local worker processes")
    p.add_argument("--scheduler", default=None, metavar="tcp://host:port", help="a Dask scheduler to run on")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="output folder (default <file stem>-campaign in the current folder)")
    p.add_argument("--resume", action="store_true", help="compute only the samples missing from DIR")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress output")
    p.add_argument("--set", dest="set", action="append", default=[], metavar="KEY=VALUE",
                   help="change one entry of the campaign (scenario.<key> for the base scenario); repeatable")
    p.add_argument("--samples", type=int, default=None, metavar="N", help="number of samples")
    p.add_argument("--retries", type=int, default=2, metavar="N",
                   help="times a sample whose worker died (e.g. out of memory) is run again before it is reported "
                        "as failed (default 2)")
    p.set_defaults(func=command)


def _line(rec: dict) -> str:
    runs = ", ".join(f"{k} {c['rmse_norm'] * 1e3:.2f} mm" if c["status"] == "complete" else f"{k} {c['status']}"
                     for k, c in rec["controllers"].items())
    return f"sample {rec['index']} ({rec['status']}): {runs or rec['message']}"


def command(args) -> int:
    """Run the campaign of ``args.file``; the exit status (see the module docstring)."""
    from ..campaign import Campaign, check_scheduler, run_campaign
    from ..campaign.executors import default_workers
    from ..errors import CampaignInterrupted, ParameterError

    if args.retries < 0:
        raise ParameterError(f"--retries must be 0 or more, got {args.retries}")
    if args.scheduler:
        check_scheduler(args.scheduler)
    campaign = Campaign.from_toml(args.file, set=args.set, samples=args.samples)
    out = Path(args.out) if args.out else Path.cwd() / f"{Path(args.file).stem}-campaign"
    err = sys.stderr
    if not args.quiet:
        where = (f"the Dask cluster at {args.scheduler}" if args.scheduler else
                 f"{args.workers or default_workers()} local worker(s)")
        print(f"{campaign!r}\nrunning on {where}; writing to {out}", file=err)
    bar = ProgressBar(campaign.name, total=campaign.n_samples, unit="samples",
                      enabled=None if not args.quiet else False)
    t0 = time.perf_counter()

    def progress(done, total, rec):
        bar.advance()
        if not args.quiet:
            bar.write(f"[{done:>{len(str(total))}}/{total}] {_line(rec)}")

    try:
        result = run_campaign(campaign, workers=args.workers, scheduler=args.scheduler, out=out,
                              resume=args.resume, progress=progress, retries=args.retries)
    except CampaignInterrupted as exc:         # Ctrl-C, SIGTERM or SIGHUP (the handlers of uvms_pin.cli.main)
        say(str(exc) if INTERRUPTS.name == "SIGINT" else f"{exc} (by {INTERRUPTS.name})")
        return INTERRUPTS.exit_status
    finally:
        bar.clear()
    echo(result.table())
    if not args.quiet:
        print(f"{len(result.computed)} samples computed in {time.perf_counter() - t0:.1f} s; report in {out}",
              file=err)
    if result.missing:
        say(f"{len(result.missing)} samples could not be run ({result.missing[:10]}); rerun with --resume")
        return EXIT_MISSING
    if result.not_run:
        say(f"{len(result.not_run)} samples were given up after their worker died on every attempt "
            f"({result.not_run[:10]}; reasons in failures.json); rerun with --resume to try them again")
        return EXIT_MISSING
    return EXIT_OK
