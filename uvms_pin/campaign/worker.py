"""One sample in a worker: build its plant, run every controller on it, keep the metrics.

The controllers and the reference are the *base* scenario's, built once per
worker (process or thread) and reused by every sample: the sample's model
errors reach the plant only. A run on a vehicle also records the vehicle's
figures (``"vehicle"``: :func:`uvms_pin.config.uvms_metrics`).
"""

from __future__ import annotations

import json
import math
import os
import platform
import signal
import threading
import time
import traceback
from dataclasses import dataclass
from pathlib import Path

from ..config import Built, RunSpec, build_controllers, build_plant, build_reference, iter_run, simulate_kwargs
from ..config.uvms import vehicle_figures
from ..errors import caused_by_interrupt
from ..sim import metrics
from .perturb import sample_spec
from .spec import Campaign, Sample

__all__ = ["Task", "make_task", "execute", "run_sample", "run_metrics", "nominal_parts", "lost_record",
           "RECORD_FORMAT", "FAULT_ENV"]

#: Format tag of the per-sample record files.
RECORD_FORMAT = "uvms_pin.campaign.sample/2"     # 2: joints by name

#: Fault injection, for tests only: a JSON object in this environment variable makes the worker that is
#: given sample ``i`` die at once with status 137 (``os._exit``, as an out-of-memory kill would leave it)
#: for ``i`` in ``"exit"``, kill itself with ``SIGKILL`` for ``i`` in ``"kill"`` (for ``i`` also in
#: ``"once"`` only the first time: a marker file per sample is made in the folder ``"markers"``), and hang
#: until it is killed for ``i`` in ``"hang"``:
#: ``{"exit": [3], "kill": [4], "once": [4], "markers": "/tmp/m", "hang": [5, 6]}``. Unset, nothing happens.
FAULT_ENV = "UVMS_PIN_CAMPAIGN_FAULT"

@dataclass(frozen=True)
class Task:
    """What a worker needs for one sample (small: pickled per sample)."""

    index: int
    seed: int
    parameters: dict
    base: RunSpec              # the campaign's base run; the sample's run is built from it in the worker
    shape: str
    mode: str
    controllers: tuple
    t_from: float | None
    fingerprint: str


_local = threading.local()


def nominal_parts(task: Task) -> tuple:
    """``(controllers, reference)`` of the base run, built once per worker thread, reused by every sample.

    Built from the *base* run: the sample's model errors never reach the
    controllers (and no sample changes the reference). The URDF itself is
    read once per process (:func:`~uvms_pin.config.load_robot_cached`).
    """
    cache = getattr(_local, "parts", None)
    if cache is None:
        cache = _local.parts = {}
    if task.fingerprint not in cache:
        cache.clear()
        cache[task.fingerprint] = (build_controllers(task.base, task.controllers), build_reference(task.base))
    return cache[task.fingerprint]


def run_metrics(res, t_from) -> dict:
    """The record of one run: status, message and (complete runs) RMSE, MAE, peak voltage, energy."""
    out = {"status": res.status, "message": res.message}
    if res.status != "complete":
        out["t_end"] = float(res.t[-1]) if len(res) else 0.0
        return out
    s = metrics.summarize(res, t_from=t_from)
    for k in ("rmse_x", "rmse_y", "rmse_z", "mae_x", "mae_y", "mae_z", "peak_voltage", "energy",
              "chattering"):
        out[k] = s[k]
    out["rmse_norm"] = math.sqrt(s["rmse_x"] ** 2 + s["rmse_y"] ** 2 + s["rmse_z"] ** 2)
    return out


def _reraise_interrupt(exc: BaseException) -> None:
    """Raise KeyboardInterrupt if ``exc`` was caused by one (Ctrl-C inside compiled code can surface
    as another error): an interrupted sample is missing, to be resumed, never a recorded failure."""
    if caused_by_interrupt(exc):
        raise KeyboardInterrupt from exc


def _injected_fault(index: int) -> None:
    """The fault :data:`FAULT_ENV` asks for at sample ``index`` (tests only)."""
    plan = os.environ.get(FAULT_ENV)
    if not plan:
        return
    plan = json.loads(plan)
    if index in plan.get("hang", ()):
        while True:
            time.sleep(60)
    if index in plan.get("exit", ()) or index in plan.get("kill", ()):
        if index in plan.get("once", ()):
            try:
                os.close(os.open(Path(plan["markers"]) / f"{index:05d}", os.O_CREAT | os.O_EXCL | os.O_WRONLY))
            except FileExistsError:
                return                    # died here once already
        if index in plan.get("kill", ()):
            os.kill(os.getpid(), signal.SIGKILL)
        os._exit(137)


def _record_head(task: Task) -> dict:
    return {"format": RECORD_FORMAT, "fingerprint": task.fingerprint, "index": task.index,
            "seed": task.seed, "parameters": task.parameters, "status": "ok", "message": "",
            "controllers": {}}


def lost_record(task: Task, message: str) -> dict:
    """The record of a sample that could not be run (its worker died on every attempt): status ``"error"``.

    ``"lost": True`` marks it; the summary counts it as an error of every
    controller, ``failures.json`` lists it with ``message``, and ``resume``
    runs it again (it has no result: it is not a finding of the campaign).
    """
    rec = _record_head(task)
    rec.update(status="error", message=message, lost=True, wall_time=0.0, worker="")
    return rec


def execute(task: Task) -> dict:
    """Run one sample: build its plant once, run every controller on it, keep the metrics.

    An exception inside a sample (a model the scenario rejects, a controller
    that raises) is recorded, not raised: the record's status is ``"error"``.
    """
    _injected_fault(task.index)
    t0 = time.perf_counter()
    rec = _record_head(task)
    try:
        controllers, reference = nominal_parts(task)
        spec = sample_spec(task.base, task.parameters, task.seed, shape=task.shape, mode=task.mode)[0]
        plant = build_plant(spec)                                 # the sample's world and plant, once
    except Exception as exc:                                      # recorded, never dropped
        _reraise_interrupt(exc)
        rec["status"] = "error"
        rec["message"] = f"{type(exc).__name__}: {exc}"
        rec["traceback"] = traceback.format_exc()
    else:
        pending = list(task.controllers)
        while pending:
            built = Built(plant=plant, controllers={k: controllers[k] for k in pending}, reference=reference,
                          disturbance=plant.disturbance, simulate_kwargs=simulate_kwargs(spec))
            try:
                for label, res in iter_run(spec, on_divergence="return", built=built):
                    rec["controllers"][label] = run_metrics(res, task.t_from)
                    if spec.floating and res.status == "complete":
                        rec["controllers"][label]["vehicle"] = vehicle_figures(spec, {label: res})[label]
                    pending.remove(label)
            except Exception as exc:                              # this controller only
                _reraise_interrupt(exc)
                rec["controllers"][pending.pop(0)] = {"status": "error", "message": f"{type(exc).__name__}: {exc}",
                                                      "traceback": traceback.format_exc()}
        rec["controllers"] = {k: rec["controllers"][k] for k in task.controllers}
        bad = {k: c for k, c in rec["controllers"].items() if c["status"] != "complete"}
        if bad:
            rec["status"] = "failed"
            rec["message"] = "; ".join(f"{k}: {c['message']}" for k, c in bad.items())
    rec["wall_time"] = time.perf_counter() - t0
    rec["worker"] = f"{platform.node()}:{os.getpid()}"
    return rec


def run_sample(campaign: Campaign, index: int) -> dict:
    """Run one sample in this process and return its record (as stored in ``samples/NNNNN.json``)."""
    return execute(make_task(campaign, campaign.sample(index)))


def make_task(campaign: Campaign, s: Sample) -> Task:
    """The task of a sample of ``campaign``."""
    return Task(index=s.index, seed=s.seed, parameters=s.parameters, base=campaign.base_spec,
                shape=campaign.disturbance_shape, mode=campaign.disturbance_mode,
                controllers=tuple(campaign.controllers), t_from=campaign.t_from, fingerprint=campaign.fingerprint)

