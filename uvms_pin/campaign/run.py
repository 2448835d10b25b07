"""Running a campaign: its samples on an executor, the records kept as they finish, then the report."""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import CampaignInterrupted, ParameterError
from .executors import DEFAULT_RETRIES, check_scheduler, connect, default_workers, run_dask, run_pool, run_serial
from .report import summary_text, write_report
from .spec import Campaign
from .stats import list_failures, summarize
from .store import prepare_out, write_record
from .worker import make_task

__all__ = ["CampaignResult", "run_campaign"]

log = logging.getLogger("uvms_pin.campaign")


@dataclass
class CampaignResult:
    """What :func:`run_campaign` returns.

    Attributes
    ----------
    campaign : Campaign
    records : list of dict
        One record per finished sample, by index (see :func:`run_sample`).
    summary : dict
        Per controller: counts, shares and the RMSE / peak-voltage statistics
        (as written to ``summary.json``).
    failures : list of dict
        Every sample with a diverged or failed controller, or a sample error.
    computed : list of int
        Indices computed by this call (the others were read back from ``out``).
    missing : list of int
        Indices with no record (an interruption, or a Dask task lost
        otherwise than by worker deaths); ``resume`` runs them.
    out : pathlib.Path or None
        The output folder.
    lost : dict index -> str
        The samples whose worker died (or whose Dask task was lost) in this
        call, with the last such event: retried, or recorded as an error
        with the reason (``record["lost"]``), or missing.
    """

    campaign: Campaign
    records: list
    summary: dict
    failures: list
    computed: list
    missing: list
    out: Path | None = None
    lost: dict = field(default_factory=dict)

    @property
    def not_run(self) -> list:
        """Indices recorded as errors because their worker died on every attempt (``record["lost"]``).

        With :attr:`missing`, the samples that could not be run; ``resume`` runs both again.
        """
        return [r["index"] for r in self.records if r.get("lost")]

    def table(self) -> str:
        """The plain-text summary (the content of ``summary.txt``)."""
        return summary_text(self.summary)

    def record(self, index: int) -> dict:
        """The record of sample ``index``."""
        for r in self.records:
            if r["index"] == index:
                return r
        raise KeyError(f"sample {index} has no record (missing: {self.missing})")


def run_campaign(campaign: Campaign, workers: int | None = None, scheduler=None, out=None,
                 resume: bool = False, progress: Callable | None = None, *, retries: int = DEFAULT_RETRIES,
                 chunk: int | None = None) -> CampaignResult:
    """Run every sample of a campaign and write the report.

    Parameters
    ----------
    campaign : Campaign
    workers : int, optional
        Worker processes on this machine; default: one per core available.
        ``1`` runs the samples in this process, one after the other.
        Ignored with ``scheduler``.
    scheduler : str or distributed.Client, optional
        Address of a running Dask scheduler (``"tcp://host:8786"``), or a
        client: the samples run on that cluster. Needs ``uvms-pin[dask]``.
    out : path, optional
        Output folder: ``samples/NNNNN.json`` per sample as it finishes, then
        ``summary.txt``, ``summary.json``, ``samples.csv``, ``failures.json``,
        ``rmse_boxplot.png`` and ``campaign.json``. Default: nothing is written.
    resume : bool
        Keep the sample files already in ``out`` (of the same campaign) and
        compute only the missing samples.
    progress : callable(done, total, record), optional
        Called in this process after each sample finishes.
    retries : int
        Times a sample whose worker process died (killed, out of memory, a
        crash in compiled code) is run again, default 2; then it is recorded
        as an error with the reason (``"worker died (signal 9, SIGKILL) ..."``)
        and the campaign goes on. On Dask, worker deaths are retried by the
        scheduler (its ``allowed-failures``) and ``retries`` applies to
        errors raised by a task.
    chunk : int, optional
        Samples a local worker is given at once (each still reported as it
        finishes); default: many while much is left, fewer towards the end
        (:func:`~.pool.chunk_size`). The results never depend on it.

    Returns
    -------
    CampaignResult

    Raises
    ------
    ParameterError
        ``out`` holds sample files and ``resume`` is False; bad ``workers``,
        ``retries`` or ``chunk``.
    CampaignError
        ``out`` holds samples of another campaign (the message names the
        fields that differ), or a damaged sample file (named, with the line);
        a malformed ``scheduler`` address (:func:`~.executors.check_scheduler`).
    CampaignInterrupted
        Ctrl-C (or a ``KeyboardInterrupt`` from ``progress``). The finished
        samples are kept in ``out`` and the report is written for them.
    OptionalDependencyError
        ``scheduler`` given and distributed is not installed.
    """
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, (int, np.integer))
                                or workers < 1):
        raise ParameterError(f"workers must be an integer >= 1, got {workers!r}")
    for name, value, low in (("retries", retries, 0), ("chunk", chunk, 1)):
        if value is not None and (isinstance(value, bool) or not isinstance(value, (int, np.integer))
                                  or value < low):
            raise ParameterError(f"{name} must be an integer >= {low}, got {value!r}")
    if isinstance(scheduler, str):
        check_scheduler(scheduler)       # before anything is read or started
    client, own_client = connect(scheduler) if scheduler is not None else (None, False)
    try:
        return _run(campaign, workers, client, out, resume, progress, int(retries), chunk)
    finally:
        if own_client:
            client.close()


def _run(campaign, workers, client, out, resume, progress, retries, chunk) -> CampaignResult:
    N = int(campaign.n_samples)
    out = None if out is None else Path(out)
    records: dict = {}
    if out is not None:
        records = prepare_out(campaign, out, resume)
    todo = [i for i in range(N) if i not in records]
    computed: list = []
    lost: dict = {}

    def on_record(rec):
        if out is not None:
            write_record(out, rec)
        records[rec["index"]] = rec
        computed.append(rec["index"])
        if progress is not None:
            progress(len(records), N, rec)

    def on_lost(task, message):
        lost[task.index] = message
        log.warning("sample %d: %s", task.index, message)

    interrupted = None
    if todo:
        tasks = [make_task(campaign, campaign.sample(i)) for i in todo]
        try:
            if client is not None:
                run_dask(tasks, client, on_record, on_lost, retries=retries)
            else:
                w = min(default_workers() if workers is None else int(workers), len(tasks))
                if w == 1:
                    run_serial(tasks, on_record)
                else:
                    run_pool(tasks, w, on_record, on_lost, retries=retries, chunk=chunk)
        except KeyboardInterrupt as exc:
            interrupted = exc
    result = _finish(campaign, records, computed, lost, out)
    if interrupted is not None:
        raise CampaignInterrupted(
            f"campaign interrupted with {len(result.records)} of {N} samples finished"
            + (f"; they are kept in {out}, rerun with resume=True (--resume) to complete the rest"
               if out is not None else ""), result=result) from None
    return result


def _finish(campaign, records, computed, lost, out) -> CampaignResult:
    N = int(campaign.n_samples)
    recs = [records[i] for i in sorted(records) if i < N]
    missing = [i for i in range(N) if i not in records]
    summary = summarize(campaign, recs, missing)
    failures = list_failures(recs, campaign.controllers)
    result = CampaignResult(campaign=campaign, records=recs, summary=summary, failures=failures,
                            computed=sorted(computed), missing=missing, out=out, lost=dict(lost))
    if out is not None:
        write_report(result)
    return result
