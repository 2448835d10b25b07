"""The local process pool of a campaign: workers that never outlive this process, deaths that cost one sample.

Every worker has its own pipe: it receives a *chunk* of samples, runs them in
order and sends each record back as it finishes (so progress and the sample
files stay per sample). The base of every task (the campaign's base run,
controllers, metric window) travels once, when the worker starts; a sample is
only ``(index, seed, parameters)``, turned back into its task by
:func:`dataclasses.replace`, and the nominal controllers and the reference are
built once per worker (:func:`~.worker.nominal_parts`).

Because this process knows which samples each worker holds, in the order it
runs them, a worker that dies (``os._exit``, a segmentation fault, an
out-of-memory ``SIGKILL``) costs only the sample it was running: the rest of its
chunk goes back to the queue, a new worker replaces it, and the sample itself
is retried up to ``retries`` times, then recorded as an error with the reason
(:func:`~.worker.lost_record`). (A ``concurrent.futures.ProcessPoolExecutor``
breaks as a whole when one worker dies and cannot tell which task killed it.)

Workers never outlive this process, whatever ends it: they ask the kernel for
``SIGKILL`` when their parent dies (``PR_SET_PDEATHSIG`` on Linux) and, on every
platform, a thread in each worker exits it when its parent process is gone.
Workers send their standard output to the null device (they print nothing, and
a pipeline ``uvms-pin campaign ... | cat`` ends with this process), ignore
Ctrl-C (this process stops them) and die on ``SIGTERM``.
"""

from __future__ import annotations

import collections
import dataclasses
import multiprocessing
import os
import signal
import sys
import threading
import time
from multiprocessing.connection import wait

from .worker import Task, execute, lost_record, nominal_parts

__all__ = ["run_pool", "start_method", "chunk_size", "bind_to_parent", "exit_reason", "DEFAULT_RETRIES"]

#: How many times a sample whose worker died is run again before it is recorded as an error.
DEFAULT_RETRIES = 2

_PR_SET_PDEATHSIG = 1          # <linux/prctl.h>
_WATCH_PERIOD = 0.5            # s between two looks at the parent process id


def start_method() -> str:
    """How pool workers start: ``"fork"`` on Linux when this process runs no other thread, else ``"spawn"``.

    Forked workers start in a fraction of a second: they inherit the imported
    modules and the base scenario's controllers and reference, built here just
    before. A fresh interpreter per worker ("spawn") costs about a second of
    imports and URDF loading, but is the only safe start next to other threads
    (a Dask client, a GUI) and on macOS.
    """
    if sys.platform.startswith("linux") and threading.active_count() == 1:
        return "fork"
    return "spawn"


def chunk_size(remaining: int, workers: int) -> int:
    """Samples given to an idle worker at once: ``max(1, remaining // (2 workers))`` (guided self-scheduling).

    Large chunks while much is left (few messages), shrinking to one sample
    at the end, so that no worker idles while another finishes a long chunk.
    """
    return max(1, int(remaining) // (2 * max(1, int(workers))))


def exit_reason(exitcode) -> str:
    """A worker's end in words: ``"signal 9, SIGKILL"``, ``"exit status 137"``."""
    if exitcode is None:
        return "lost connection"
    if exitcode < 0:
        try:
            return f"signal {-exitcode}, {signal.Signals(-exitcode).name}"
        except ValueError:
            return f"signal {-exitcode}"
    return f"exit status {exitcode}"


def bind_to_parent(parent_pid: int) -> None:
    """Make this process end when the process ``parent_pid`` (its parent) ends, however that ends.

    On Linux the kernel sends ``SIGKILL`` at once (``prctl(PR_SET_PDEATHSIG)``);
    everywhere a daemon thread looks at :func:`os.getppid` every 0.5 s and
    exits the process when the parent has changed (the worker was re-parented).
    """
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
        except (OSError, AttributeError):      # pragma: no cover - no prctl: the thread below remains
            pass
    if os.getppid() != parent_pid:             # the parent died before we could ask
        os._exit(1)
    threading.Thread(target=_watch_parent, args=(parent_pid,), name="uvms-pin-parent-watch",
                     daemon=True).start()


def _watch_parent(parent_pid: int) -> None:
    while os.getppid() == parent_pid:
        time.sleep(_WATCH_PERIOD)
    os._exit(1)


def _worker_main(conn, template: Task, parent_pid: int) -> None:
    """A pool worker: run the chunks it receives, send each record back, until told to stop or orphaned."""
    bind_to_parent(parent_pid)
    signal.signal(signal.SIGINT, signal.SIG_IGN)      # Ctrl-C is for the parent, which stops the workers
    signal.signal(signal.SIGTERM, signal.SIG_DFL)     # not the parent's handler, inherited by fork
    null = os.open(os.devnull, os.O_WRONLY)
    os.dup2(null, 1)                                  # never hold the parent's standard output
    os.close(null)
    nominal_parts(template)
    while True:
        try:
            chunk = conn.recv()
        except (EOFError, OSError):
            return
        if chunk is None:
            return
        for index, seed, parameters in chunk:
            conn.send(execute(dataclasses.replace(template, index=index, seed=seed, parameters=parameters)))


class _Worker:
    """One worker process, its pipe and the tasks it holds (in the order it runs them)."""

    def __init__(self, ctx, template: Task):
        self.conn, child = ctx.Pipe(duplex=True)
        self.process = ctx.Process(target=_worker_main, args=(child, template, os.getpid()),
                                   name="uvms-pin-campaign-worker", daemon=True)
        self.process.start()
        child.close()
        self.held: collections.deque = collections.deque()

    def give(self, tasks: list) -> None:
        """Send a chunk (to a worker already dead, nothing: :meth:`alive` then says so)."""
        self.held.extend(tasks)
        try:
            self.conn.send([(t.index, t.seed, t.parameters) for t in tasks])
        except OSError:
            pass

    def alive(self, on_record) -> bool:
        """Pass on every record waiting in the pipe; False if the worker has died."""
        try:
            while self.conn.poll():
                rec = self.conn.recv()
                task = self.held.popleft()
                if rec.get("index") != task.index:      # pragma: no cover - the protocol is in order
                    raise RuntimeError(f"campaign worker sent sample {rec.get('index')} for {task.index}")
                on_record(rec)
        except (EOFError, OSError):
            return False
        return self.process.is_alive()

    def stop(self) -> None:
        """End the process (SIGTERM, then SIGKILL after 5 s) and close the pipe."""
        if self.process.is_alive():
            self.process.terminate()
            self.process.join(5.0)
            if self.process.is_alive():      # pragma: no cover - SIGTERM is not ignored by workers
                self.process.kill()
        self.process.join()
        self.conn.close()


def run_pool(tasks, workers: int, on_record, on_lost=None, *, retries: int = DEFAULT_RETRIES,
             chunk: int | None = None) -> None:
    """Run the tasks on ``workers`` local processes, started as :func:`start_method` says.

    Parameters
    ----------
    tasks : list of Task
        Of one campaign (they share everything but index, seed and parameters).
    workers : int
    on_record : callable(record)
        Called in this process as each sample finishes (also for a sample
        recorded as lost: :func:`~.worker.lost_record`).
    on_lost : callable(task, message), optional
        Called (for information) each time a worker dies running ``task``:
        the sample is then retried or recorded as lost, as ``message`` says.
    retries : int
        Times a sample whose worker died is run again (default 2) before it
        is recorded as an error, with the reason.
    chunk : int, optional
        Samples given to a worker at once; default :func:`chunk_size` of what
        is left. ``1`` gives one sample at a time.
    """
    tasks = list(tasks)
    method = start_method()
    if method == "fork":
        nominal_parts(tasks[0])            # built once here, inherited by every worker
        for stream in (sys.stdout, sys.stderr):
            stream.flush()                 # nothing buffered here is written again by a worker
    ctx = multiprocessing.get_context(method)
    template = tasks[0]
    queue = collections.deque(tasks)
    deaths: collections.Counter = collections.Counter()
    pool = []
    try:
        pool = [_Worker(ctx, template) for _ in range(min(int(workers), len(tasks)))]
        while queue or any(w.held for w in pool):
            for w in pool:
                if queue and not w.held:
                    n = chunk if chunk is not None else chunk_size(len(queue), len(pool))
                    w.give([queue.popleft() for _ in range(min(int(n), len(queue)))])
            busy = [w for w in pool if w.held]
            if busy:
                wait([w.conn for w in busy] + [w.process.sentinel for w in busy])
            alive = [w for w in pool if w.alive(on_record)]
            for w in pool:
                if w not in alive:
                    _buried(w, queue, deaths, retries, on_record, on_lost)
            pool = alive + [_Worker(ctx, template) for _ in range(min(len(pool) - len(alive), len(queue)))]
    except KeyboardInterrupt:
        for w in pool:                     # keep what finished before the interruption
            w.alive(on_record)
        raise
    finally:
        for w in pool:
            w.stop()


def _buried(w: _Worker, queue, deaths, retries: int, on_record, on_lost) -> None:
    """A worker died: retry the sample it was running (or record it as lost), requeue the rest of its chunk."""
    w.stop()
    if not w.held:                          # it died between two chunks: nothing lost
        return
    why = exit_reason(w.process.exitcode)
    task = w.held.popleft()
    queue.extendleft(reversed(w.held))
    w.held.clear()
    deaths[task.index] += 1
    n = deaths[task.index]
    if n > retries:
        message = (f"worker died ({why}) running this sample, on each of its {n} attempts; given up "
                   "(rerun with --resume to try it again)")
        on_record(lost_record(task, message))
    else:
        message = f"worker died ({why}) running this sample; running it again (attempt {n + 1} of {retries + 1})"
        queue.appendleft(task)
    if on_lost is not None:
        on_lost(task, message)
