"""Campaigns that end badly lose nothing: killed parents, dead workers, damaged sample files, bad addresses.

The slow tests run real (short) samples; faults are injected with the worker's
test hook (:data:`uvms_pin.campaign.worker.FAULT_ENV`), parents are killed with
real signals, and nothing waits on the clock: every wait polls for an event
with a generous timeout.
"""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from uvms_pin import cli
from uvms_pin.campaign import Campaign, run_campaign
from uvms_pin.campaign.executors import check_scheduler
from uvms_pin.campaign.pool import chunk_size, exit_reason
from uvms_pin.campaign.store import prepare_out, write_record
from uvms_pin.campaign.worker import FAULT_ENV
from uvms_pin.errors import CampaignError, ParameterError

ROOT = Path(__file__).resolve().parent.parent
SMALL_TOML = Path(__file__).resolve().parent / "data" / "small_campaign.toml"
REPORT = ("summary.txt", "summary.json", "samples.csv", "failures.json")
TIMEOUT = 120.0          # s: only ever reached when something is wrong


def read_report(out: Path) -> dict:
    return {name: (out / name).read_text() for name in REPORT}


def wait_for(condition, what: str, timeout: float = TIMEOUT):
    """Poll ``condition()`` until it is truthy; fail after ``timeout`` s (never reached on success)."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        value = condition()
        if value:
            return value
        time.sleep(0.05)
    pytest.fail(f"timed out waiting for {what}")


@pytest.fixture(scope="module")
def small():
    return Campaign.from_toml(SMALL_TOML)


# ------------------------------------------------------------------------------ sample files (no simulation)
def fake_folder(c: Campaign, out: Path) -> None:
    """``out`` as a finished campaign ``c`` leaves it, with made-up numbers (sample i: |RMSE| = 2 i mm)."""
    prepare_out(c, out, resume=False)
    for i in range(c.n_samples):
        s = c.sample(i)
        runs = {k: {"status": "complete", "message": "", "rmse_x": 2e-3 * i, "rmse_y": 0.0, "rmse_z": 0.0,
                    "rmse_norm": 2e-3 * i, "peak_voltage": 10.0 + i} for k in c.controllers}
        write_record(out, {"format": "uvms_pin.campaign.sample/2", "fingerprint": c.fingerprint, "index": i,
                           "seed": s.seed, "parameters": s.parameters, "status": "ok", "message": "",
                           "controllers": runs, "wall_time": 0.0, "worker": "test"})


def test_resume_may_change_the_threshold_but_not_what_decides_a_result(small, tmp_path):
    out = tmp_path / "c"
    fake_folder(small, out)
    loose = Campaign.from_toml(SMALL_TOML, set=["campaign.threshold_mm=5.0", "campaign.name=renamed"])
    assert loose.fingerprint == small.fingerprint            # reporting settings are not in it
    res = run_campaign(loose, workers=1, out=out, resume=True)
    assert res.computed == [] and res.summary["threshold_mm"] == 5.0
    assert res.summary["controllers"]["PD"]["over_threshold"] == 3       # 6, 8 and 10 mm > 5 mm
    assert "exceeds 5 mm" in (out / "summary.txt").read_text()
    assert json.loads((out / "campaign.json").read_text())["campaign"]["campaign"]["threshold_mm"] == 5.0

    wider = Campaign.from_toml(SMALL_TOML, set=["disturbance.magnitude={uniform = [50.0, 500.0]}"])
    with pytest.raises(CampaignError, match=r"another campaign: disturbance\.magnitude: "
                                            r"\{ uniform = \[50\.0, 400\.0\] \} in the folder, "
                                            r"\{ uniform = \[50\.0, 500\.0\] \} now\. Resuming") as info:
        run_campaign(wider, workers=1, out=out, resume=True)
    assert "threshold_mm may change" in str(info.value)
    longer = Campaign.from_toml(SMALL_TOML, set=["scenario.simulation.duration=0.5", "campaign.seed=3"])
    with pytest.raises(CampaignError, match=r"campaign\.seed: 20261214 in the folder, 3 now; "
                                            r"scenario simulation\.duration: 0\.4 in the folder, 0\.5 now"):
        run_campaign(longer, workers=1, out=out, resume=True)


def test_a_folder_fingerprinted_by_an_earlier_version_resumes(small, tmp_path):
    """The same decisive settings under another fingerprint (an earlier definition of it) are the same campaign."""
    out = tmp_path / "c"
    fake_folder(small, out)
    meta = json.loads((out / "campaign.json").read_text())
    for path in (out / "samples").iterdir():
        rec = json.loads(path.read_text())
        path.write_text(json.dumps(dict(rec, fingerprint="0123456789abcdef"), indent=1))
    (out / "campaign.json").write_text(json.dumps(dict(meta, fingerprint="0123456789abcdef")))
    res = run_campaign(small, workers=1, out=out, resume=True)
    assert res.computed == [] and res.summary["finished"] == 6
    assert {json.loads(p.read_text())["fingerprint"] for p in (out / "samples").iterdir()} == {small.fingerprint}


@pytest.mark.parametrize("damage, match", [
    (lambda t: t[: len(t) // 2], r"00003\.json, line \d+, column \d+: not valid JSON .*delete it and rerun with "
                                 r"--resume"),
    (lambda t: json.dumps({k: v for k, v in json.loads(t).items() if k != "controllers"}),
     r"00003\.json: the field 'controllers' is missing; .*delete it"),
    (lambda t: t.replace('"seed": ', '"seed": "x', 1).replace(',\n "parameters"', '",\n "parameters"', 1),
     r"00003\.json, line 5: 'seed' must be a JSON integer"),
    (lambda t: t.replace('"rmse_norm": ', '"rmse_norm_": ', 1),
     r"00003\.json, line \d+: the complete run of 'PD' lacks a finite number 'rmse_norm'"),
    (lambda t: t.replace('"index": 3', '"index": 4'), r"00003\.json, line 4: holds sample 4, not sample 3"),
    (lambda t: "[]", r"00003\.json, line 1: holds a JSON list"),
])
def test_a_damaged_sample_file_is_named_with_its_line_and_the_fix(small, tmp_path, damage, match):
    out = tmp_path / "c"
    fake_folder(small, out)
    f = out / "samples" / "00003.json"
    f.write_text(damage(f.read_text()))
    with pytest.raises(CampaignError, match=match):
        run_campaign(small, workers=1, out=out, resume=True)


def test_the_command_reports_a_damaged_sample_file_without_a_traceback(small, tmp_path, capsys):
    out = tmp_path / "c"
    fake_folder(small, out)
    (out / "samples" / "00002.json").write_text('{"format": "uvms_pin.campaign.sample/2",\n "index": 2,')
    code = cli.main(["campaign", str(SMALL_TOML), "--workers", "1", "--quiet", "--out", str(out), "--resume"])
    err = capsys.readouterr().err
    assert code == 2 and "Traceback" not in err
    assert "00002.json, line 2, column 13: not valid JSON" in err and "--resume" in err


# ------------------------------------------------------------------------------ scheduler addresses
@pytest.mark.parametrize("address", ["tcp://127.0.0.1:8786", "tls://scheduler.example.org:8786", "10.0.0.2:8786",
                                     "tcp://[::1]:8786", "inproc://10.0.0.2/1234/1"])
def test_well_formed_scheduler_addresses_pass(address):
    assert check_scheduler(address) == address


@pytest.mark.parametrize("address, problem", [
    ("tcp://nohost:notaport", "the port 'notaport' is not a number in 1-65535"),
    ("foo", "no port"),
    ("tcp://:8786", "no host"),
    ("http2://host:8786", "unknown scheme 'http2'"),
    ("tcp://host:8786/x", "more than HOST:PORT"),
    ("tcp://host:0", "the port '0' is not a number"),
])
def test_malformed_scheduler_addresses_are_refused_up_front(small, monkeypatch, tmp_path, address, problem):
    monkeypatch.setitem(sys.modules, "distributed", None)          # refused before distributed is needed
    with pytest.raises(CampaignError, match=rf"{problem}.*give it as tcp://HOST:PORT \(e\.g\. tcp://127"):
        run_campaign(small, scheduler=address, out=tmp_path / "c")
    assert not (tmp_path / "c").exists()                           # nothing written


def test_the_command_refuses_a_malformed_scheduler(tmp_path, capsys):
    code = cli.main(["campaign", str(SMALL_TOML), "--scheduler", "tcp://nohost:notaport", "--quiet",
                     "--out", str(tmp_path / "c")])
    err = capsys.readouterr().err
    assert code == 2 and "Traceback" not in err and "tcp://HOST:PORT" in err


# ------------------------------------------------------------------------------ the pool's pieces
def test_chunks_shrink_to_one_sample_and_exits_are_named():
    assert [chunk_size(n, 2) for n in (200, 100, 9, 4, 3, 1)] == [50, 25, 2, 1, 1, 1]
    assert exit_reason(-9) == "signal 9, SIGKILL" and exit_reason(137) == "exit status 137"
    with pytest.raises(ParameterError, match="retries must be an integer >= 0"):
        run_campaign(Campaign(samples=1), retries=-1)
    with pytest.raises(ParameterError, match="chunk must be an integer >= 1"):
        run_campaign(Campaign(samples=1), chunk=0)


# ------------------------------------------------------------------------------ real samples
@pytest.fixture(scope="module")
def reference(small, tmp_path_factory):
    """The small campaign, uninterrupted, in this process: what every faulty run must end up with."""
    return run_campaign(small, workers=1, out=tmp_path_factory.mktemp("reference"))


@pytest.mark.slow
def test_a_dead_worker_costs_only_its_sample(small, reference, tmp_path, monkeypatch):
    # sample 2's worker dies once (os._exit(137)), sample 4's is SIGKILLed once: both retried, nothing else lost
    monkeypatch.setenv(FAULT_ENV, json.dumps({"exit": [2], "kill": [4], "once": [2, 4],
                                                     "markers": str(tmp_path)}))
    res = run_campaign(small, workers=2, out=tmp_path / "once", chunk=3)
    assert sorted(res.lost) == [2, 4] and "exit status 137" in res.lost[2] and "signal 9, SIGKILL" in res.lost[4]
    assert "running it again (attempt 2 of 3)" in res.lost[4]
    assert read_report(res.out) == read_report(reference.out)             # byte for byte

    # sample 1's worker dies every time: recorded as an error with the reason after 1 + 1 attempts
    monkeypatch.setenv(FAULT_ENV, json.dumps({"kill": [1]}))
    res = run_campaign(small, workers=2, out=tmp_path / "always", retries=1)
    assert res.missing == [] and res.computed == list(range(6))
    rec = res.record(1)
    assert rec["status"] == "error" and rec["lost"] is True and rec["controllers"] == {}
    assert rec["message"].startswith("worker died (signal 9, SIGKILL) running this sample, on each of its 2 attempts")
    failures = json.loads((res.out / "failures.json").read_text())["failures"]
    assert [f["index"] for f in failures] == [1] and failures[0]["message"] == rec["message"]
    stored = json.loads((res.out / "samples" / "00001.json").read_text())
    assert stored["message"] == rec["message"]
    for i in (0, 2, 3, 4, 5):                                         # the others are untouched
        assert res.record(i)["controllers"] == reference.record(i)["controllers"]
    assert all(res.summary["controllers"][k]["errors"] == 1 for k in small.controllers)
    assert res.not_run == [1]

    monkeypatch.delenv(FAULT_ENV)                  # more memory, say: resume runs the sample given up
    again = run_campaign(small, workers=2, out=res.out, resume=True)
    assert again.computed == [1] and again.not_run == []
    assert read_report(res.out) == read_report(reference.out)


@pytest.mark.slow
def test_chunks_do_not_change_the_summary(small, reference, tmp_path):
    for chunk in (1, 4, None):
        res = run_campaign(small, workers=2, out=tmp_path / f"chunk{chunk}", chunk=chunk)
        assert read_report(res.out) == read_report(reference.out), chunk
    assert len({r["worker"] for r in res.records}) == 2


@pytest.mark.slow
def test_a_dead_dask_worker_costs_only_its_sample(small, reference, tmp_path, monkeypatch):
    distributed = pytest.importorskip("distributed")
    import dask

    # sample 1 kills every worker that runs it: the nanny restarts each, the scheduler runs the sample
    # again once and then gives it up (allowed-failures = 1) as a KilledWorker, recorded with the reason
    monkeypatch.setenv(FAULT_ENV, json.dumps({"kill": [1]}))
    three = Campaign.from_toml(SMALL_TOML, samples=3)
    with dask.config.set({"distributed.scheduler.allowed-failures": 1,
                          "distributed.scheduler.worker-saturation": 1.0}), \
            distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                     dashboard_address=None) as cluster:
        res = run_campaign(three, scheduler=cluster.scheduler_address, out=tmp_path / "dask")
    assert res.missing == [] and sorted(res.lost) == [1]
    rec = res.record(1)
    assert rec["status"] == "error" and rec["lost"] is True
    assert "on each of its 2 attempts (Dask KilledWorker" in rec["message"] and res.not_run == [1]
    assert json.loads((res.out / "samples" / "00001.json").read_text())["message"] == rec["message"]
    for i in (0, 2):
        assert res.record(i)["controllers"] == reference.record(i)["controllers"]


def _children(pid: int) -> list:
    psutil = pytest.importorskip("psutil")
    try:
        return [p.pid for p in psutil.Process(pid).children(recursive=True)]
    except psutil.NoSuchProcess:
        return []


def _gone(pid: int) -> bool:
    import psutil

    try:
        return psutil.Process(pid).status() == psutil.STATUS_ZOMBIE
    except psutil.NoSuchProcess:
        return True


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL])
def test_a_killed_parent_leaves_no_worker_and_resume_completes(small, reference, tmp_path, sig):
    pytest.importorskip("psutil")
    out = tmp_path / "c"
    env = dict(os.environ, PYTHONPATH=str(ROOT), MPLBACKEND="Agg",
               **{FAULT_ENV: json.dumps({"hang": [2, 3, 4, 5]})})        # samples 0 and 1 finish, then it waits
    proc = subprocess.Popen([sys.executable, "-m", "uvms_pin.cli", "campaign", str(SMALL_TOML), "--workers", "2",
                             "--out", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env)
    try:
        wait_for(lambda: all((out / "samples" / f"{i:05d}.json").exists() for i in (0, 1)), "two samples")
        workers = wait_for(lambda: (lambda c: c if len(c) == 2 else None)(_children(proc.pid)), "two workers")
        proc.send_signal(sig)
        stdout, _ = proc.communicate(timeout=TIMEOUT)     # the pipe ends: no worker holds it
    finally:
        proc.kill()
    assert proc.returncode in (-sig, 128 + sig)
    wait_for(lambda: all(_gone(p) for p in workers), "the workers to end")

    res = run_campaign(small, workers=2, out=out, resume=True)         # the stored samples are complete
    assert res.computed == [2, 3, 4, 5]
    assert read_report(out) == read_report(reference.out)
