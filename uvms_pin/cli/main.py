"""The parser of ``uvms-pin`` (one subcommand per module of this package) and the entry point ``main``."""

from __future__ import annotations

import argparse
import logging
import signal
import sys
import threading

from . import campaign, compare, info, run, view, warmup
from .common import (EXIT_BROKEN_PIPE, EXIT_USAGE, INTERRUPTS, PROG, STOP_SIGNALS, error, is_interrupt,
                     os_error_message, silence_stdout)

__all__ = ["main", "build_parser", "COMMANDS"]

#: The command modules, in the order of ``uvms-pin --help``; each has ``add_parser(sub)`` and ``command(args)``.
COMMANDS = (run, compare, view, info, campaign, warmup)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``uvms-pin`` (subcommands run, compare, view, info, campaign, warmup)."""
    from .. import __version__

    ap = argparse.ArgumentParser(
        prog=PROG, description="Underwater vehicle-manipulator simulations on Pinocchio: run scenario files, "
                               "compare controllers, replay and inspect.",
        epilog="exit status: 0 done, 2 bad input or a file that cannot be read or written, 3 a run diverged "
               "(partial results saved), 130 interrupted by Ctrl-C, 143 by SIGTERM, 129 by SIGHUP (partial "
               "results saved); 'uvms-pin COMMAND --help' for each command")
    ap.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = ap.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for module in COMMANDS:
        module.add_parser(sub)
    return ap


def main(argv=None) -> int:
    """Run ``uvms-pin`` with ``argv`` (default ``sys.argv[1:]``); returns the exit status."""
    previous = {}
    INTERRUPTS.reset()
    if threading.current_thread() is threading.main_thread():
        # Ctrl-C must stop a run cleanly, also when the parent started us with SIGINT ignored; SIGTERM (a
        # batch scheduler, timeout) and SIGHUP (a closed terminal) the same way, unless SIGHUP is ignored (nohup).
        for signum in STOP_SIGNALS:
            if signum == getattr(signal, "SIGHUP", None) and signal.getsignal(signum) == signal.SIG_IGN:
                continue
            previous[signum] = signal.signal(signum, INTERRUPTS.handler)
    try:
        return _main(argv)
    except BrokenPipeError:         # stdout (or stderr) closed by its reader, outside any echo()
        silence_stdout()
        return EXIT_BROKEN_PIPE
    finally:
        INTERRUPTS.deferring = False
        for signum, handler in previous.items():
            signal.signal(signum, handler)


class _Stderr(logging.StreamHandler):
    """A handler that writes to the ``sys.stderr`` of the moment (not the one at its creation)."""

    @property
    def stream(self):
        return sys.stderr

    @stream.setter
    def stream(self, value):
        pass


def _show_library_messages(quiet: bool) -> None:
    """The library's log messages (``uvms_pin.*`` loggers) on stderr as ``uvms-pin: ...``: warnings, not with -q."""
    log = logging.getLogger("uvms_pin")
    if not any(isinstance(h, _Stderr) for h in log.handlers):
        handler = _Stderr()
        handler.setFormatter(logging.Formatter(f"{PROG}: %(levelname)s: %(message)s"))
        log.addHandler(handler)
    log.setLevel(logging.ERROR if quiet else logging.WARNING)


def _main(argv) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:       # --help, --version, or a usage error argparse has printed
        return int(exc.code or 0) if not isinstance(exc.code, str) else EXIT_USAGE
    args.argv = list(sys.argv[1:] if argv is None else argv)
    _show_library_messages(quiet=bool(getattr(args, "quiet", False)))

    from ..errors import ModelError, OptionalDependencyError, ParameterError, StateError

    try:
        return int(args.func(args))
    except (OptionalDependencyError, ParameterError, ModelError, StateError) as exc:
        error(str(exc))             # each says what to do (a UsageError is a ParameterError)
        return EXIT_USAGE
    except BrokenPipeError:
        raise                       # main(): a closed stdout
    except OSError as exc:          # permissions, a path below a file, a full disk: the file and the fix
        error(os_error_message(exc))
        return EXIT_USAGE
    except MemoryError:
        error("out of memory; shorten simulation.duration, raise simulation.dt, or run fewer controllers "
              "at once (--controller)")
        return EXIT_USAGE
    except KeyboardInterrupt:
        return _interrupted()
    except SystemError as exc:
        if not is_interrupt(exc):
            raise
        return _interrupted()


def _interrupted() -> int:
    by = "" if INTERRUPTS.name == "SIGINT" else f" by {INTERRUPTS.name}"
    sys.stderr.write(f"\n{PROG}: interrupted{by}\n")
    return INTERRUPTS.exit_status
