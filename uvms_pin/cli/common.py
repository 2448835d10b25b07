"""What every command shares: exit statuses, messages, signal handling, OS errors in words, the scenario arguments."""

from __future__ import annotations

import contextlib
import errno
import os
import re
import signal
import sys
from pathlib import Path

from ..errors import ParameterError, caused_by_interrupt

__all__ = ["PROG", "EXIT_OK", "EXIT_USAGE", "EXIT_DIVERGED", "EXIT_INTERRUPTED", "EXIT_TERMINATED",
           "EXIT_BROKEN_PIPE", "UsageError", "error", "note", "say", "echo", "silence_stdout", "os_error_message",
           "Interrupts", "INTERRUPTS", "STOP_SIGNALS", "is_interrupt", "add_scenario_args", "load_spec"]

PROG = "uvms-pin"

EXIT_OK = 0
EXIT_USAGE = 2
EXIT_DIVERGED = 3
EXIT_INTERRUPTED = 130          # 128 + SIGINT
EXIT_TERMINATED = 143           # 128 + SIGTERM
EXIT_BROKEN_PIPE = 141          # 128 + SIGPIPE: only if a closed stdout stopped the command itself


class UsageError(ParameterError):
    """A command-line problem that is not a scenario error (exit 2); the message says what to do."""


def error(msg: str) -> None:
    """``uvms-pin: error: msg`` on stderr."""
    say(f"error: {msg}")


def say(msg: str) -> None:
    """``uvms-pin: msg`` on stderr."""
    sys.stderr.write(f"{PROG}: {msg}\n")
    sys.stderr.flush()


def note(msg: str, quiet: bool) -> None:
    """``uvms-pin: msg`` on stderr, unless ``quiet``."""
    if not quiet:
        say(msg)


def silence_stdout() -> None:
    """Point stdout at the null device (its reader has gone: ``uvms-pin compare | head -1``).

    The file descriptor itself is redirected where there is one, so that
    Python's final flush of the old buffer does not fail again at exit.
    """
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, sys.stdout.fileno())
    except (AttributeError, OSError, ValueError):        # no real descriptor (a captured stream)
        sys.stdout = open(os.devnull, "w", encoding="utf-8")   # noqa: SIM115 - lives as long as the process
    finally:
        os.close(devnull)


def echo(text: str) -> None:
    """Write ``text`` to stdout and flush; a closed stdout (a pipe whose reader ended) silences it, never fails.

    The command goes on (a run still saves everything and draws its figures)
    and exits with its own status: a reader that stops reading early is not
    an error of the run.
    """
    try:
        sys.stdout.write(text)
        sys.stdout.flush()
    except BrokenPipeError:
        silence_stdout()


#: errno -> what to do about it, for :func:`os_error_message`.
_FIXES = {
    errno.ENOSPC: "the disk is full: free some space, or write elsewhere (--out DIR on another disk)",
    errno.EDQUOT: "the disk quota is exceeded: free some space, or write elsewhere (--out DIR)",
    errno.EACCES: "permission denied: make it writable (chmod u+w), or choose another folder (--out DIR)",
    errno.EPERM: "operation not permitted: choose another folder (--out DIR)",
    errno.EROFS: "the file system is read-only: choose a folder elsewhere (--out DIR)",
    errno.ENOTDIR: "a part of that path is a file, not a folder: choose another path",
    errno.EISDIR: "that is a folder, not a file: give a file",
    errno.ENOENT: "it does not exist: check the path",
    errno.ENAMETOOLONG: "the name is too long: choose a shorter path",
    errno.EMFILE: "too many open files: raise the limit (ulimit -n) or run fewer things at once",
    errno.EIO: "an input/output error of the device: check the disk",
}


def os_error_message(exc: OSError) -> str:
    """An operating-system error as one line naming the file and the fix (never a traceback).

    A temporary file of an atomic write (``.<name>.<random>.tmp``) is named by the file it was to become.
    """
    name = exc.filename if exc.filename is not None else None
    if name is None:
        return str(exc) if exc.errno not in _FIXES else f"{exc.strerror or exc}; {_FIXES[exc.errno]}"
    shown = Path(os.fsdecode(name))
    m = re.fullmatch(r"\.(.+)\.[^.]+\.tmp", shown.name)
    if m:
        shown = shown.with_name(m.group(1))
    what = exc.strerror or type(exc).__name__
    fix = _FIXES.get(exc.errno, "check the path and its permissions")
    return f"cannot write or read {str(shown)!r}: {what}; {fix}"


# ----------------------------------------------------------------------------- Ctrl-C
class Interrupts:
    """SIGINT, SIGTERM and SIGHUP handling: deferred while a simulation runs, immediate elsewhere.

    The three signals stop a run the same way (everything computed is saved);
    the first one received gives the exit status, ``128 + signal``
    (:attr:`exit_status`: 130, 143, 129).

    A KeyboardInterrupt raised by a signal handler while compiled (numba) code
    calls back into Python surfaces as a SystemError, not as a
    KeyboardInterrupt. So during a simulation the handler only sets a flag,
    and :meth:`check` (called from the progress callback, plain Python, about
    every 1 % of the run) raises the KeyboardInterrupt there: the loop of
    :func:`uvms_pin.sim.simulate.simulate` catches it between two steps and returns
    what it has. A second Ctrl-C before that raises at once.
    """

    def __init__(self):
        self.deferring = False
        self.pending = False
        self.signum = None
        self.holds = 0
        self.owner = None

    def reset(self) -> None:
        """Forget any signal received (at the start of a command, in the process that owns the handlers)."""
        self.deferring = self.pending = False
        self.signum = None
        self.holds = 0
        self.owner = os.getpid()

    def handler(self, signum, frame):
        """The handler of SIGINT, SIGTERM and SIGHUP: all stop a run the same way (the first one names it).

        In a process forked from the command's (a campaign's pool worker),
        SIGTERM and SIGHUP keep their default action: the worker dies, and the
        campaign sees a lost worker rather than an interrupted campaign.
        """
        if signum != signal.SIGINT and self.owner is not None and os.getpid() != self.owner:
            signal.signal(signum, signal.SIG_DFL)
            os.kill(os.getpid(), signum)
            return
        if self.signum is None:
            self.signum = signum
        if self.holds or (self.deferring and not self.pending):
            self.pending = True
            return
        raise KeyboardInterrupt

    @contextlib.contextmanager
    def held(self):
        """A block during which signals only wait, however many come: the short writes of saved files.

        A file being saved is never cut by a second Ctrl-C; :meth:`check` (or
        :attr:`pending`) sees the signal after the block.
        """
        self.holds += 1
        try:
            yield
        finally:
            self.holds -= 1

    @property
    def exit_status(self) -> int:
        """``128 + signal number`` of the first signal received: 130 for SIGINT (the default), 143 for SIGTERM."""
        return 128 + int(self.signum if self.signum is not None else signal.SIGINT)

    @property
    def name(self) -> str:
        """The name of the first signal received (``"SIGINT"`` by default)."""
        return signal.Signals(self.signum if self.signum is not None else signal.SIGINT).name

    def check(self) -> None:
        """Raise the KeyboardInterrupt of a deferred Ctrl-C."""
        if self.pending:
            self.pending = False
            raise KeyboardInterrupt


INTERRUPTS = Interrupts()

#: The signals that stop a run cleanly (saved, exit ``128 + signal``): Ctrl-C, a batch scheduler's or
#: ``timeout``'s SIGTERM, a closed terminal's SIGHUP.
STOP_SIGNALS = tuple(getattr(signal, n) for n in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, n))


def is_interrupt(exc: BaseException) -> bool:
    """A KeyboardInterrupt, or an error raised because one hit compiled code."""
    return caused_by_interrupt(exc)


# ----------------------------------------------------------------------------- scenarios
def add_scenario_args(p) -> None:
    """The SCENARIO argument and ``--set KEY=VALUE``."""
    p.add_argument("scenario", nargs="?", default="paper", metavar="SCENARIO",
                   help="scenario TOML file, a run folder (its scenario.toml), or 'paper' "
                        "(default) for the paper's scenario")
    p.add_argument("--set", dest="set", action="append", default=[], metavar="KEY=VALUE",
                   help="change one entry by its dotted key, value a TOML literal "
                        "(e.g. --set controllers.NN-NFTSM.alpha1=150); repeatable")


def load_spec(args):
    """The :class:`~uvms_pin.config.RunSpec` named on the command line, with the ``--set`` overrides applied.

    SCENARIO is ``paper``, a scenario TOML file, or a run folder (its ``scenario.toml``: repeat that run).
    """
    from .. import config
    from ..errors import ScenarioError

    src = Path(args.scenario)
    if args.scenario == "paper" and not src.exists():
        spec = config.paper_spec()
    else:
        spec = config.load_spec(src / "scenario.toml" if src.is_dir() and (src / "scenario.toml").is_file() else src)
    overrides = dict(config.parse_assignment(s) for s in args.set)
    if overrides:
        try:
            spec = config.with_overrides(spec, overrides)
        except ScenarioError as exc:
            raise ScenarioError(f"--set: {exc}", key=exc.key) from None
    return spec
