"""Where samples run: in this process, on a local process pool (:mod:`~.pool`), or on a Dask ``distributed`` cluster.

Each executor calls ``on_record(record)`` in this process as a sample
finishes. A sample whose worker died on every attempt is recorded as an
error with the reason (:func:`~.worker.lost_record`); ``on_lost(task,
message)`` is told of each worker death, and of a sample lost otherwise (a
Dask task cancelled, a lost connection: it is then missing, and ``resume``
runs it again).
"""

from __future__ import annotations

import os
import re
from urllib.parse import urlsplit

from ..errors import CampaignError, OptionalDependencyError, ParameterError
from .pool import DEFAULT_RETRIES, run_pool, start_method
from .worker import execute, lost_record

__all__ = ["default_workers", "start_method", "run_serial", "run_pool", "check_scheduler", "connect", "run_dask",
           "DEFAULT_RETRIES"]

#: Address schemes of a Dask scheduler.
_SCHEMES = ("tcp", "tls", "ucx", "ws", "wss", "inproc")
_FORM = "tcp://HOST:PORT (e.g. tcp://127.0.0.1:8786, the address `dask scheduler` prints)"


def default_workers() -> int:
    """The cores this process may run on (at least 1)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def run_serial(tasks, on_record) -> None:
    """Run the tasks one after the other in this process."""
    for t in tasks:
        on_record(execute(t))


def check_scheduler(address) -> str:
    """The Dask scheduler address ``address``, checked for its form only (nothing is contacted).

    Accepted: ``SCHEME://HOST:PORT`` with a scheme among tcp, tls, ucx, ws and
    wss, a host name or address (IPv6 in brackets) and a port 1-65535;
    ``HOST:PORT`` (tcp); ``inproc://...``. ``distributed`` need not be installed.

    Raises
    ------
    CampaignError
        Not a string of that form; the message names the part at fault and the form expected.
    """
    if not isinstance(address, str):
        raise CampaignError(f"the scheduler must be an address {_FORM} or a distributed.Client, "
                            f"got {type(address).__name__}")
    text = address.strip()
    if text.startswith("inproc://") and len(text) > len("inproc://"):
        return text
    parts = urlsplit(text if "://" in text else f"tcp://{text}")
    try:
        port = parts.port
    except ValueError:
        port = -1
    problem = None
    if parts.scheme not in _SCHEMES:
        problem = f"unknown scheme {parts.scheme!r} (one of {', '.join(_SCHEMES)})"
    elif not parts.hostname or not re.fullmatch(r"[A-Za-z0-9._:%-]+", parts.hostname):
        problem = "no host"
    elif port is None:
        problem = "no port"
    elif port == -1 or not 0 < port < 65536:
        problem = f"the port {parts.netloc.rpartition(':')[2]!r} is not a number in 1-65535"
    elif parts.path not in ("", "/") or parts.query or parts.fragment or parts.username:
        problem = "more than HOST:PORT after the scheme"
    if problem:
        raise CampaignError(f"--scheduler {address!r} is not a Dask scheduler address: {problem}; "
                            f"give it as {_FORM}")
    return text


def connect(scheduler):
    """``(client, own)``: a Dask client for a scheduler address (``own``: close it after) or the client given.

    The address is checked first (:func:`check_scheduler`), then distributed is imported.
    """
    if isinstance(scheduler, str):
        scheduler = check_scheduler(scheduler)
    try:
        import distributed
    except ImportError:
        raise OptionalDependencyError(
            "running a campaign on a Dask cluster needs the distributed package; "
            "install it with: pip install 'uvms-pin[dask]'") from None
    if isinstance(scheduler, distributed.Client):
        return scheduler, False
    if not isinstance(scheduler, str):
        raise ParameterError(f"scheduler must be an address like 'tcp://host:8786' or a "
                             f"distributed.Client, got {type(scheduler).__name__}")
    try:
        return distributed.Client(scheduler, timeout="30s"), True
    except OSError as exc:
        raise ParameterError(f"cannot connect to the Dask scheduler at {scheduler} ({exc}); "
                             "start one with `dask scheduler` and workers with "
                             f"`dask worker {scheduler}`") from None


def run_dask(tasks, client, on_record, on_lost, retries: int = DEFAULT_RETRIES):
    """Run the tasks on the Dask cluster of ``client``, one future per sample.

    A worker that dies running a sample makes the scheduler run it elsewhere,
    up to its ``distributed.scheduler.allowed-failures`` (Dask's setting,
    default 3); then the sample is recorded as an error with the reason
    (Dask's ``KilledWorker``). An error raised by the task itself is retried
    ``retries`` times (``client.submit(..., retries=)``). Any other loss (a
    cancelled task, a lost connection) leaves the sample missing (``on_lost``).
    """
    import distributed

    futures = {}
    try:
        for t in tasks:
            fut = client.submit(execute, t, key=f"uvms-campaign-{t.fingerprint}-{t.index:05d}",
                                pure=False, retries=int(retries))
            futures[fut] = t
        for fut in distributed.as_completed(list(futures)):
            task = futures[fut]
            try:
                rec = fut.result()
            except distributed.KilledWorker as exc:
                on_lost(task, f"worker died ({exc.__class__.__name__})")
                on_record(lost_record(task, _killed_message(exc)))
                continue
            except Exception as exc:       # a cancelled task, a lost connection, ...
                on_lost(task, f"{type(exc).__name__}: {exc}")
                continue
            on_record(rec)
            fut.release()
    finally:
        pending = [f for f in futures if not f.done()]
        if pending:
            client.cancel(pending)



def _killed_message(exc) -> str:
    """The reason of a sample lost to Dask's KilledWorker."""
    n = getattr(exc, "allowed_failures", None)
    last = getattr(getattr(exc, "last_worker", None), "address", None)
    tries = f"on each of its {n + 1} attempts" if isinstance(n, int) else "on every attempt"
    return (f"worker died running this sample {tries} (Dask KilledWorker"
            + (f"; the last on {last}" if last else "") + "); given up (rerun with --resume to try it again, "
            "or raise distributed.scheduler.allowed-failures)")
