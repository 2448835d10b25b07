"""Output folders that runs can share safely: a lock, the leftovers of killed runs, whole-folder replacement.

:class:`FolderLock` stops a second run from writing into a folder in use;
:func:`clean_leftovers` removes what a killed run left (temporary files of
:func:`~uvms_pin.sim.results.atomic_write`, staging copies); :func:`stage_folder`
and :func:`replace_folder` replace a folder whole (write a fresh one beside
it, then swap it in), as the examples do with their ``out/...`` folders.
:func:`check_folder_path` and :func:`empty_folder` are the checks of an
output folder named on a command line. :class:`uvms_pin.report.RunFolder` uses them all.
"""

from __future__ import annotations

import logging
import os
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from .errors import OutputFolderError
from .sim.results import TEMPORARY_GLOB

__all__ = ["FolderLock", "clean_leftovers", "stage_folder", "replace_folder", "replacing", "check_folder_path",
           "empty_folder", "pid_alive", "LOCK_INSIDE"]

log = logging.getLogger(__name__)

#: The lock file's name inside a folder whose parent is not writable (see :class:`FolderLock`).
LOCK_INSIDE = ".uvms-pin.lock"


def pid_alive(pid: int) -> bool:
    """True if a process ``pid`` runs on this machine (or cannot be asked about: assumed alive)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OSError):
        return True                     # someone else's process (or no way to ask): assume alive
    return True


class FolderLock:
    """An exclusive lock on an output folder, so that a second run never writes into a folder in use.

    The lock is the file ``.<folder name>.lock`` beside the folder (so that it
    outlives the folder being replaced; inside it, as :data:`LOCK_INSIDE`, when
    only the folder is writable, not its parent), locked with ``fcntl.flock`` and
    holding the pid of its owner. The operating system releases the lock when
    its process ends, however it ends (``kill -9`` too): a lock file left by a
    dead process is simply taken over (with a warning naming that pid). Where
    ``fcntl`` does not exist (Windows) the lock file records the pid but locks
    nothing.

    Parameters
    ----------
    folder : path
        The folder to lock (it need not exist; its parent must).

    Raises
    ------
    OutputFolderError
        From :meth:`acquire`: another process holds the lock (the message names it and its pid).
    """

    def __init__(self, folder):
        folder = Path(os.path.abspath(folder))
        self.folder = folder
        self.path = folder.parent / f".{folder.name}.lock"
        if folder.is_dir() and not os.access(folder.parent, os.W_OK) and os.access(folder, os.W_OK):
            self.path = folder / LOCK_INSIDE
        self._file = None

    def acquire(self) -> "FolderLock":
        """Take the lock (without waiting); returns self."""
        try:
            import fcntl
        except ImportError:             # pragma: no cover - Windows
            fcntl = None
        while self._file is None:
            try:
                f = open(self.path, "a+", encoding="ascii")     # noqa: SIM115 - held until release()
            except OSError as exc:      # the folder's parent is not writable, or is a file: name the folder
                raise OSError(exc.errno, exc.strerror, str(self.folder)) from exc
            try:
                if fcntl is not None:
                    fcntl.flock(f.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                f.seek(0)
                holder = f.read().strip() or "?"
                f.close()
                raise OutputFolderError(
                    f"the output folder {str(self.folder)!r} is in use by another run (pid {holder}, lock file "
                    f"{str(self.path)!r}); wait for it to end, or choose another folder", path=self.folder) from None
            except BaseException:
                f.close()
                raise
            try:
                on_disk, mine = os.stat(self.path), os.fstat(f.fileno())
                same = (on_disk.st_dev, on_disk.st_ino) == (mine.st_dev, mine.st_ino)
            except OSError:
                same = False
            if not same:                 # its owner removed it as we opened it: take the new one
                f.close()
                continue
            f.seek(0)
            old = f.read().strip()
            if old.isdigit() and int(old) != os.getpid() and not pid_alive(int(old)):
                log.warning("taking over the lock of %s left by pid %s, which is no longer running",
                            self.folder, old)
            f.seek(0)
            f.truncate()
            f.write(f"{os.getpid()}\n")
            f.flush()
            self._file = f
        return self

    def release(self) -> None:
        """Remove the lock file and release the lock (idempotent)."""
        if self._file is None:
            return
        try:
            os.unlink(self.path)
        except OSError:
            pass
        self._file.close()
        self._file = None

    @property
    def held(self) -> bool:
        """True while this object holds the lock."""
        return self._file is not None

    def __enter__(self):
        return self.acquire()

    def __exit__(self, *exc):
        self.release()


def _siblings(folder: Path, kind: str) -> list:
    """The staging (``kind="new"``) or retired (``"old"``) copies of ``folder`` left beside it."""
    return sorted(folder.parent.glob(f".{folder.name}.{kind}-*"))


def clean_leftovers(folder) -> list:
    """Remove what killed runs leave in and beside ``folder``: temporary files, staging and retired copies.

    Call it only while holding the folder's :class:`FolderLock`. Returns the paths removed.
    """
    folder = Path(os.path.abspath(folder))
    gone = []
    if folder.is_dir():
        for p in folder.glob(TEMPORARY_GLOB):
            if p.is_file():
                p.unlink()
                gone.append(p)
    for p in _siblings(folder, "new") + _siblings(folder, "old"):
        shutil.rmtree(p, ignore_errors=True)
        gone.append(p)
    return gone


def stage_folder(folder) -> Path:
    """A fresh empty folder beside ``folder`` (``.<name>.new-<random>``) to write a replacement into."""
    folder = Path(os.path.abspath(folder))
    folder.parent.mkdir(parents=True, exist_ok=True)
    staged = Path(tempfile.mkdtemp(prefix=f".{folder.name}.new-", dir=folder.parent))
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(staged, 0o777 & ~umask)          # mkdtemp makes 0700; give a folder's usual permissions
    return staged


def replace_folder(staged, folder) -> Path:
    """Swap the complete folder ``staged`` in as ``folder``: rename the old one away, rename the new one in,
    delete the old one. Returns ``folder``.

    ``folder`` is, at every moment, either the whole old folder or the whole new
    one (it is missing only between two renames). Both must be on one file system.
    """
    staged, folder = Path(staged), Path(os.path.abspath(folder))
    old = None
    if folder.exists():
        old = Path(tempfile.mkdtemp(prefix=f".{folder.name}.old-", dir=folder.parent))
        os.replace(folder, old / folder.name)
    os.replace(staged, folder)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)
    return folder


@contextmanager
def replacing(folder) -> Iterator[Path]:
    """Replace ``folder`` whole: lock it, yield a fresh folder beside it to write into, then swap that in.

    ::

        with replacing("out/station_keeping") as new:
            report.write_text(new / "table.txt", text)

    If the block raises, the fresh folder is deleted and ``folder`` keeps its
    previous content, complete. A second run into the same folder meanwhile is
    refused (:class:`FolderLock`).
    """
    check_folder_path(Path(folder))
    Path(os.path.abspath(folder)).parent.mkdir(parents=True, exist_ok=True)
    with FolderLock(folder):
        clean_leftovers(folder)
        staged = stage_folder(folder)
        try:
            yield staged
        except BaseException:
            shutil.rmtree(staged, ignore_errors=True)
            raise
        replace_folder(staged, folder)


def check_folder_path(folder: Path) -> None:
    """OutputFolderError if ``folder`` is a file or lies below one."""
    if folder.exists() and not folder.is_dir():
        raise OutputFolderError(f"the output folder {str(folder)!r} exists and is not a folder; choose another",
                                path=folder)
    for parent in Path(os.path.abspath(folder)).parents:
        if parent.exists():
            if not parent.is_dir():
                raise OutputFolderError(f"the output folder {str(folder)!r} lies below {str(parent)!r}, which is "
                                        "a file, not a folder; choose another folder", path=folder)
            break


def empty_folder(folder: Path, overwrite: bool) -> None:
    """Check that ``folder`` is missing or empty; with ``overwrite``, empty it if it is a run folder.

    Only a folder holding a ``run.json`` (a run folder) is emptied: a mistyped
    ``--out`` naming some other folder is refused, never wiped.
    """
    if not folder.is_dir():
        return
    contents = sorted(p for p in folder.iterdir() if p.name != LOCK_INSIDE)
    if not contents:
        return
    shown = ", ".join(p.name for p in contents[:5]) + (", ..." if len(contents) > 5 else "")
    if not overwrite:
        raise OutputFolderError(
            f"the output folder {str(folder)!r} exists and is not empty ({len(contents)} entries: {shown}); "
            "choose another folder, or replace its contents with --overwrite (RunFolder(..., overwrite=True))",
            path=folder)
    if not (folder / "run.json").is_file():
        raise OutputFolderError(
            f"the output folder {str(folder)!r} is not a run folder (no run.json among its {len(contents)} "
            f"entries: {shown}); --overwrite empties run folders only: choose another folder, or empty it yourself",
            path=folder)
    for p in contents:
        if p.is_dir() and not p.is_symlink():
            shutil.rmtree(p)
        else:
            p.unlink()
