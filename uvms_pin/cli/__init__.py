"""The ``uvms-pin`` command line: run, compare, view, info, campaign and warmup, on scenario files.

::

    uvms-pin compare                                   # the paper's scenario, all three controllers
    uvms-pin compare examples/scenarios/paper.toml --set controllers.NN-NFTSM.alpha1=150
    uvms-pin run my.toml --controller NN-NFTSM --set simulation.duration=2 --out runs/try1
    uvms-pin run runs/try1/scenario.toml               # repeat a run exactly
    uvms-pin run examples/scenarios/uvms_rexrov.toml -c NN-NFTSM   # the arm on a station-keeping RexROV
    uvms-pin view runs/try1                            # Meshcat replay (pip install 'uvms-pin[viz]')
    uvms-pin info --json                               # masses, buoyancy, added mass, cylinders, motors, water
    uvms-pin campaign examples/campaigns/paper_robustness.toml --workers 4
    uvms-pin warmup                                    # compile the kernels once, after installing

A SCENARIO is a TOML file (see :mod:`uvms_pin.config`), a run folder (its
``scenario.toml``) or the word ``paper`` (the default: the paper's scenario). ``--set KEY=VALUE`` changes one
entry by its dotted key; the value is a TOML literal (``150``, ``1e-3``,
``true``, ``"rk4"`` or rk4, ``[1, 2, 3]``, ``{type = "uniform", flow = [0.2, 0, 0]}``).

``run`` and ``compare`` write into one folder per run (``--out DIR``, default
``runs/<scenario name>-<YYYYmmdd-HHMMSS>``): ``scenario.toml`` (the resolved
scenario of exactly what ran, written before the run starts), per controller
``<label>.npz`` and ``<label>.csv`` (saved as each controller finishes),
``metrics.json`` (for a scenario with a ``[vehicle]``, each run's entry adds
``vehicle``: :func:`uvms_pin.config.uvms_metrics`, the largest position (m) and
attitude (rad) deviation from the set-point and the peak thrust (N)),
``table.txt``, the paper-style figures (``--no-figures`` to
skip) and ``run.json`` (status of each controller, the command, the times).
Every file is written atomically: an interrupted write leaves no half file.
``run.json`` is rewritten when each controller starts ("running") and when it
is saved, so it is true whenever the run ends, ``kill -9`` included.

An explicit ``--out`` folder must be missing or empty (``--overwrite``
replaces its contents); while a run writes into a folder, a lock
(``.<folder>.lock`` beside it) refuses a second run into it. What a killed
run left there (temporary ``.*.tmp`` files) is removed by the next run into
the folder. Before a run starts, the memory its arrays need is estimated
(:func:`uvms_pin.sim.results.check_memory`) and a run that cannot fit is
refused with the figure.

SIGTERM (a batch scheduler's or ``timeout``'s) and SIGHUP (a closed terminal,
unless ignored by ``nohup``) stop a run as Ctrl-C does. A reader that closes
stdout early (``uvms-pin compare | head -1``) is not an error: the output is
dropped and the command carries on to the end, with its own exit status.

Exit status:

===  ===============================================================================
0    done
1    ``campaign`` only: samples could not be run (a worker died); ``--resume`` runs them
2    bad input: unknown key, wrong type, value out of range, a file that does not
     exist, a bad command line, a missing optional dependency (the message says how
     to install it); an output folder that is not empty, in use, not writable or
     below a file; a full disk; a corrupt or truncated result file or ``run.json``;
     a run too large for the memory available (the message names the file or the
     figure, and the fix)
3    a run diverged (non-finite state, or beyond ``simulation.bounds``) or its controller
     failed: everything up to the last valid sample is saved, with status "diverged"
130  interrupted (Ctrl-C): everything up to then is saved, with status "interrupted"
143  the same, stopped by SIGTERM (129: by SIGHUP); ``run.json`` records the signal
===  ===============================================================================

Progress bars (with an ETA, also for campaigns) go to stderr, only on a
terminal, only for runs longer than a second, and never with ``--quiet``. The
library's log warnings (``uvms_pin.*`` loggers) are shown on stderr as
``uvms-pin: WARNING: ...``; with ``--quiet`` only errors.

``warmup`` runs a few steps of every controller of the paper's and the RexROV
scenarios (or of a given scenario), so that numba compiles and caches every
kernel a run uses; it prints each kernel's compile time. The first run after
installing otherwise pays that compilation (about 20 s on two cores).

One module per command (:mod:`~.run`, :mod:`~.compare`, :mod:`~.view`,
:mod:`~.info`, :mod:`~.campaign`, :mod:`~.warmup`), each with ``add_parser(sub)`` and
``command(args)``; :mod:`~.main` builds the parser. Nothing in the library
imports this package.
"""

from .common import EXIT_DIVERGED, EXIT_INTERRUPTED, EXIT_OK, EXIT_TERMINATED, EXIT_USAGE
from .main import build_parser, main
from .progress import ProgressBar

__all__ = ["main", "build_parser", "ProgressBar", "EXIT_OK", "EXIT_USAGE", "EXIT_DIVERGED", "EXIT_INTERRUPTED",
           "EXIT_TERMINATED"]
