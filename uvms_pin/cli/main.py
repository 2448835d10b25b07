"""The parser of ``uvms-pin`` (one subcommand per module of this package) and the entry point ``main``."""

from __future__ import annotations

import argparse
import logging
import signal
import sys
import threading

from . import campaign, compare, info, run, view, warmup
from .common import EXIT_INTERRUPTED, EXIT_USAGE, INTERRUPTS, PROG, error, is_interrupt

__all__ = ["main", "build_parser", "COMMANDS"]

#: The command modules, in the order of ``uvms-pin --help``; each has ``add_parser(sub)`` and ``command(args)``.
COMMANDS = (run, compare, view, info, campaign, warmup)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``uvms-pin`` (subcommands run, compare, view, info, campaign, warmup)."""
    from .. import __version__

    ap = argparse.ArgumentParser(
        prog=PROG, description="Underwater vehicle-manipulator simulations on Pinocchio: run scenario files, "
                               "compare controllers, replay and inspect.",
        epilog="exit status: 0 done, 2 bad input, 3 a run diverged (partial results saved), "
               "130 interrupted (partial results saved); 'uvms-pin COMMAND --help' for each command")
    ap.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = ap.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for module in COMMANDS:
        module.add_parser(sub)
    return ap


def main(argv=None) -> int:
    """Run ``uvms-pin`` with ``argv`` (default ``sys.argv[1:]``); returns the exit status."""
    previous = None
    if threading.current_thread() is threading.main_thread():
        # Ctrl-C must stop a run cleanly, also when the parent started us with SIGINT ignored.
        INTERRUPTS.deferring = INTERRUPTS.pending = False
        previous = signal.signal(signal.SIGINT, INTERRUPTS.handler)
    try:
        return _main(argv)
    finally:
        INTERRUPTS.deferring = False
        if previous is not None:
            signal.signal(signal.SIGINT, previous)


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
    except (OptionalDependencyError, ParameterError, ModelError, StateError, OSError) as exc:
        error(str(exc))             # each says what to do (a UsageError is a ParameterError)
        return EXIT_USAGE
    except KeyboardInterrupt:
        sys.stderr.write(f"\n{PROG}: interrupted\n")
        return EXIT_INTERRUPTED
    except SystemError as exc:
        if not is_interrupt(exc):
            raise
        sys.stderr.write(f"\n{PROG}: interrupted\n")
        return EXIT_INTERRUPTED
