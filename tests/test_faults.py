"""Runs that end badly lose nothing: signals, SIGKILL, folders in use or not empty, full disks, broken files.

The subprocess tests start ``python -m uvms_pin.cli compare`` on the paper's
scenario file, wait for a chosen moment by polling the run folder's
``run.json`` (never by sleeping a fixed time), and kill the run there. The
in-process tests call :func:`uvms_pin.cli.main` with faults injected (a
writer that finds the disk full, a lock held, a corrupt file).
"""

import errno
import json
import logging
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from uvms_pin import cli
from uvms_pin.cli.common import INTERRUPTS, Interrupts, os_error_message
from uvms_pin.errors import InsufficientMemoryError, OutputFolderError, ResultsFileError
from uvms_pin.folders import FolderLock, replacing
from uvms_pin.report import RunFolder
from uvms_pin.sim import results as results_module
from uvms_pin.sim.results import Results, check_memory, memory_needed

ROOT = Path(__file__).resolve().parent.parent
PAPER_TOML = ROOT / "examples" / "scenarios" / "paper.toml"
ENV = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT)] + [p for p in [os.environ.get("PYTHONPATH")] if p]),
       "MPLBACKEND": "Agg"}
SHORT = ["--set", "reference.duration=0.02", "--no-figures", "-q"]        # 21 samples of PD: a fraction of a second


def temporaries(folder: Path) -> list:
    return [p for p in folder.rglob("*") if p.name.endswith(".tmp")]


def statuses(folder: Path) -> dict:
    return {k: v["status"] for k, v in json.loads((folder / "run.json").read_text())["controllers"].items()}


def start_compare(out: Path, *extra) -> subprocess.Popen:
    """``uvms-pin compare examples/scenarios/paper.toml`` (10 s, PD, NN, NN-NFTSM) into ``out``."""
    return subprocess.Popen([sys.executable, "-m", "uvms_pin.cli", "compare", str(PAPER_TOML), "--out", str(out),
                             "--no-figures", *extra], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            stdin=subprocess.DEVNULL, env=ENV, cwd=ROOT)


def wait_for(proc: subprocess.Popen, out: Path, ready, timeout: float = 180.0) -> dict:
    """Poll ``out/run.json`` until ``ready(statuses)``; the statuses seen then."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        assert proc.poll() is None, proc.communicate()
        try:
            seen = statuses(out)
        except (FileNotFoundError, json.JSONDecodeError, KeyError):
            seen = {}
        if seen and ready(seen):
            return seen
        time.sleep(0.005)
    proc.kill()
    raise AssertionError(f"run.json never reached the moment wanted: {seen}")


def pd_saved_and_nn_running(seen: dict) -> bool:
    """Polled every few ms, this is seen within ms of NN's start; NN then runs for most of a second."""
    return seen["PD"] == "complete" and seen["NN"] == "running"


# ----------------------------------------------------------------------------- signals (subprocesses)
@pytest.mark.slow
def test_sigterm_mid_compare_saves_everything_and_exits_143(tmp_path):
    out = tmp_path / "term"
    proc = start_compare(out)
    wait_for(proc, out, pd_saved_and_nn_running)
    proc.send_signal(signal.SIGTERM)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 143, stderr
    assert "Traceback" not in stderr and "uvms-pin: interrupted by SIGTERM (NN at t = " in stderr
    run = json.loads((out / "run.json").read_text())
    assert (run["status"], run["exit_status"], run["signal"]) == ("interrupted", 143, "SIGTERM")
    assert statuses(out) == {"PD": "complete", "NN": "interrupted", "NN-NFTSM": "not run"}
    pd, nn = Results.load(out / "pd.npz"), Results.load(out / "nn.npz")
    assert pd.status == "complete" and len(pd) == 10001
    assert nn.status == "interrupted" and 0 < len(nn) < 10001
    assert run["controllers"]["NN"]["t_end"] == float(nn.t[-1]) and run["controllers"]["NN"]["samples"] == len(nn)
    assert np.array_equal(np.loadtxt(out / "nn.csv", delimiter=",", skiprows=1, ndmin=2)[:, 0], nn.t)
    assert set(json.loads((out / "metrics.json").read_text())) == {"PD", "NN"}
    assert "NN (interrupted at" in (out / "table.txt").read_text() and "NN (interrupted at" in stdout
    assert not (out / "nn_nftsm.npz").exists() and temporaries(out) == []
    assert not (tmp_path / ".term.lock").exists()                      # the lock is released


@pytest.mark.slow
def test_sigkill_leaves_a_true_run_json_and_the_next_run_cleans_up(tmp_path, capsys):
    from uvms_pin.cli.view import load_runs

    out = tmp_path / "kill"
    proc = start_compare(out)
    wait_for(proc, out, pd_saved_and_nn_running)
    proc.kill()
    proc.communicate(timeout=60)
    assert proc.returncode == -signal.SIGKILL
    run = json.loads((out / "run.json").read_text())
    assert run["status"] == "running" and run["pid"] == proc.pid        # honest: it never ended
    assert statuses(out) == {"PD": "complete", "NN": "running", "NN-NFTSM": "pending"}
    assert Results.load(out / "pd.npz").status == "complete" and not (out / "nn.npz").exists()
    runs, _ = load_runs([out], None)                                    # what view would replay: what was saved
    assert [r.controller for r in runs] == ["PD"]
    assert f"never ended (its process {proc.pid} is gone); showing what it saved: PD" in capsys.readouterr().err
    (out / ".nn.csv.x1y2z3.tmp").write_bytes(b"half a file")            # what a kill during a write leaves
    again = subprocess.run([sys.executable, "-m", "uvms_pin.cli", "run", str(out), "-c", "PD", "--out", str(out),
                            "--overwrite", "--set", "reference.duration=0.02", "--no-figures"],
                           capture_output=True, text=True, timeout=120, env=ENV, stdin=subprocess.DEVNULL)
    assert again.returncode == 0, again.stderr
    assert f"taking over the lock of {out} left by pid {proc.pid}" in again.stderr
    assert temporaries(out) == [] and statuses(out) == {"PD": "complete"}
    assert sorted(p.name for p in out.iterdir()) == ["metrics.json", "pd.csv", "pd.npz", "run.json",
                                                     "scenario.toml", "table.txt"]


@pytest.mark.slow
def test_a_closed_stdout_ends_quietly(tmp_path):
    out = tmp_path / "pipe"
    line = (f"{sys.executable} -m uvms_pin.cli compare {PAPER_TOML} --set reference.duration=0.05 --no-figures "
            f"--out {out} | head -1; echo \"status ${{PIPESTATUS[0]}}\"")
    proc = subprocess.run(["bash", "-c", line], capture_output=True, text=True, timeout=120, env=ENV,
                          stdin=subprocess.DEVNULL)
    assert "Traceback" not in proc.stderr and "Error" not in proc.stderr, proc.stderr
    first, status = proc.stdout.splitlines()
    assert first.startswith("controller  MAE x (mm)") and status == "status 0"
    assert json.loads((out / "run.json").read_text())["exit_status"] == 0     # the run finished and saved all


def test_sigterm_and_sighup_stop_like_ctrl_c_with_their_own_exit_status():
    stops = Interrupts()
    assert (stops.exit_status, stops.name) == (130, "SIGINT")             # nothing received: Ctrl-C's
    stops.deferring = True
    stops.handler(signal.SIGTERM, None)                                  # deferred while a run goes
    assert stops.pending
    with pytest.raises(KeyboardInterrupt):
        stops.check()
    with pytest.raises(KeyboardInterrupt):                               # not deferring: at once
        stops.deferring = False
        stops.handler(signal.SIGINT, None)
    assert (stops.exit_status, stops.name) == (143, "SIGTERM")           # the first signal names the end
    stops.reset()
    with stops.held():                                                   # while a file is saved: they wait
        stops.handler(signal.SIGHUP, None)
        stops.handler(signal.SIGINT, None)
    assert stops.pending and stops.exit_status == 129


def sleeper(ready) -> None:
    ready.set()
    time.sleep(120)


def test_a_forked_worker_dies_of_sigterm_as_it_would_without_the_handler():
    import multiprocessing

    previous = signal.signal(signal.SIGTERM, INTERRUPTS.handler)         # as uvms_pin.cli.main installs it
    INTERRUPTS.reset()
    try:
        ctx = multiprocessing.get_context("fork")
        ready = ctx.Event()
        worker = ctx.Process(target=sleeper, args=(ready,))
        worker.start()
        assert ready.wait(timeout=60)
        worker.terminate()                                              # SIGTERM
        worker.join(timeout=60)
    finally:
        signal.signal(signal.SIGTERM, previous)
    assert worker.exitcode == -signal.SIGTERM and INTERRUPTS.signum is None     # the parent saw nothing


def test_signals_during_a_save_wait_for_it_and_stop_the_run_after(tmp_path, monkeypatch, capsys):
    to_csv = Results.to_csv

    def signalled(res, path):
        INTERRUPTS.handler(signal.SIGTERM, None)                        # two signals land mid-write
        INTERRUPTS.handler(signal.SIGTERM, None)
        return to_csv(res, path)

    monkeypatch.setattr(Results, "to_csv", signalled)
    out = tmp_path / "held"
    assert cli.main(["compare", "paper", "-c", "PD", "-c", "NN", "--out", str(out)] + SHORT) == 143
    assert statuses(out) == {"PD": "complete", "NN": "not run"}          # stopped before NN started
    run = json.loads((out / "run.json").read_text())
    assert (run["status"], run["exit_status"], run["signal"]) == ("interrupted", 143, "SIGTERM")
    pd = Results.load(out / "pd.npz")
    assert np.array_equal(np.loadtxt(out / "pd.csv", delimiter=",", skiprows=1, ndmin=2), pd.table())
    assert temporaries(out) == [] and "interrupted by SIGTERM" in capsys.readouterr().err


def test_a_campaign_stopped_by_sigterm_exits_143(monkeypatch, capsys):
    import types

    from uvms_pin import campaign
    from uvms_pin.errors import CampaignInterrupted

    def run_campaign(c, **kwargs):
        try:
            INTERRUPTS.handler(signal.SIGTERM, None)                    # what the installed handler does
        except KeyboardInterrupt:
            raise CampaignInterrupted("campaign interrupted after 2 of 5 samples") from None

    monkeypatch.setattr(campaign.Campaign, "from_toml",
                        staticmethod(lambda path, **kw: types.SimpleNamespace(n_samples=5, name="c")))
    monkeypatch.setattr(campaign, "run_campaign", run_campaign)
    assert cli.main(["campaign", "c.toml", "--workers", "1", "--quiet", "--out", "o"]) == 143
    assert capsys.readouterr().err == "uvms-pin: campaign interrupted after 2 of 5 samples (by SIGTERM)\n"


# ----------------------------------------------------------------------------- run.json, true at every moment
def test_run_json_is_rewritten_as_each_controller_starts_and_is_saved(tmp_path, monkeypatch):
    out, seen = tmp_path / "steps", []
    save = RunFolder.save

    def spy(folder, label, res):
        seen.append(statuses(out))                                      # on disk, before this one is saved
        save(folder, label, res)
        seen.append(statuses(out))

    monkeypatch.setattr(RunFolder, "save", spy)
    assert cli.main(["compare", "paper", "-c", "PD", "-c", "NN", "--out", str(out)] + SHORT) == 0
    assert seen == [{"PD": "running", "NN": "pending"}, {"PD": "complete", "NN": "pending"},
                    {"PD": "complete", "NN": "running"}, {"PD": "complete", "NN": "complete"}]


# ----------------------------------------------------------------------------- output folders
def test_an_existing_out_folder_is_refused_unless_overwrite(tmp_path, capsys):
    out = tmp_path / "taken"
    assert cli.main(["run", "paper", "-c", "PD", "--out", str(out)] + SHORT) == 0
    (out / "old.npz").write_bytes(b"from another run")
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    assert cli.main(["run", "paper", "-c", "NN", "--out", str(out)] + SHORT) == 2
    err = capsys.readouterr().err
    assert f"the output folder {str(out)!r} exists and is not empty" in err and "--overwrite" in err
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before      # untouched
    assert cli.main(["run", "paper", "-c", "NN", "--out", str(out), "--overwrite"] + SHORT) == 0
    run = json.loads((out / "run.json").read_text())                      # no file the metadata does not list
    listed = {"run.json", "scenario.toml", "metrics.json", "table.txt"} | {
        e[k] for e in run["controllers"].values() for k in ("npz", "csv")}
    assert {p.name for p in out.iterdir()} == listed == {"run.json", "scenario.toml", "metrics.json", "table.txt",
                                                         "nn.npz", "nn.csv"}


def test_overwrite_empties_run_folders_only(tmp_path, capsys):
    mine = tmp_path / "notes"
    mine.mkdir()
    (mine / "thesis.tex").write_text("months of work")
    assert cli.main(["run", "paper", "-c", "PD", "--out", str(mine), "--overwrite"] + SHORT) == 2
    assert "is not a run folder (no run.json" in capsys.readouterr().err
    assert (mine / "thesis.tex").read_text() == "months of work"


def test_a_folder_in_use_is_refused_naming_it_and_the_pid(tmp_path, capsys):
    out = tmp_path / "busy"
    with FolderLock(out) as lock:
        assert cli.main(["run", "paper", "-c", "PD", "--out", str(out)] + SHORT) == 2
        err = capsys.readouterr().err
        assert f"the output folder {str(out)!r} is in use by another run (pid {os.getpid()}" in err
        assert lock.held and not out.exists()
    assert cli.main(["run", "paper", "-c", "PD", "--out", str(out)] + SHORT) == 0      # free again


def test_a_stale_lock_and_leftover_temporaries_are_taken_over(tmp_path, caplog):
    caplog.set_level(logging.WARNING, logger="uvms_pin")
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True,
                          check=True)
    out = tmp_path / "left"
    out.mkdir()
    (out / ".pd.csv.a1b2.tmp").write_bytes(b"half")                      # a killed run's leftovers
    (tmp_path / ".left.lock").write_text(dead.stdout)
    folder = RunFolder(out, ["PD"], name="x")                            # only leftovers: an empty folder
    try:
        assert temporaries(out) == [] and (tmp_path / ".left.lock").read_text() == f"{os.getpid()}\n"
        assert f"left by pid {dead.stdout.strip()}, which is no longer running" in caplog.text
    finally:
        folder.close()
    assert not (tmp_path / ".left.lock").exists()


def test_a_folder_in_an_unwritable_parent_is_locked_from_inside(tmp_path, monkeypatch):
    import uvms_pin.folders as folders

    out = tmp_path / "mount"
    out.mkdir()
    monkeypatch.setattr(folders.os, "access", lambda path, mode: Path(path) != tmp_path)   # only out is writable
    with RunFolder(out, ["PD"], name="x") as folder:                     # the lock inside: still "empty"
        assert folder.lock.path == out / folders.LOCK_INSIDE and folder.lock.path.is_file()
        with pytest.raises(OutputFolderError, match="in use by another run"):
            FolderLock(out).acquire()
    assert sorted(p.name for p in out.iterdir()) == ["run.json"]


def test_default_run_folders_are_reserved_so_two_runs_never_share_one(tmp_path):
    from uvms_pin.report import default_run_folder

    first, second = default_run_folder("paper", root=tmp_path), default_run_folder("paper", root=tmp_path)
    assert first != second and first.is_dir() and second.is_dir() and not any(first.iterdir())


def test_replacing_a_folder_swaps_it_whole_or_not_at_all(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "old.txt").write_text("old")
    with replacing(out) as new:
        (new / "new.txt").write_text("new")
        assert sorted(p.name for p in out.iterdir()) == ["old.txt"]      # the old one, whole, until the end
        with pytest.raises(OutputFolderError, match="in use by another run"):
            FolderLock(out).acquire()
    assert sorted(p.name for p in out.iterdir()) == ["new.txt"]
    with pytest.raises(RuntimeError, match="boom"), replacing(out) as new:
        (new / "half.txt").write_text("half")
        raise RuntimeError("boom")
    assert sorted(p.name for p in out.iterdir()) == ["new.txt"]          # a failed replacement changes nothing
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]         # no staging copy, no lock left


def test_an_out_folder_below_a_file_exits_2(tmp_path, capsys):
    (tmp_path / "file").write_text("")
    assert cli.main(["run", "paper", "-c", "PD", "--out", str(tmp_path / "file" / "run")] + SHORT) == 2
    err = capsys.readouterr().err
    assert f"lies below {str(tmp_path / 'file')!r}, which is a file, not a folder; choose another" in err


@pytest.mark.skipif(not hasattr(os, "geteuid") or os.geteuid() == 0, reason="root writes through permissions")
def test_an_out_folder_that_is_not_writable_exits_2(tmp_path, capsys):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        assert cli.main(["run", "paper", "-c", "PD", "--out", str(ro / "run")] + SHORT) == 2
    finally:
        ro.chmod(0o700)
    err = capsys.readouterr().err
    assert "Permission denied; permission denied: make it writable" in err and str(ro) in err


def test_a_full_disk_exits_2_naming_the_file_and_leaves_no_half_file(tmp_path, monkeypatch, capsys):
    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(results_module.np, "savez", full)               # the .npz writer finds the disk full
    out = tmp_path / "full"
    assert cli.main(["run", "paper", "-c", "PD", "--out", str(out)] + SHORT) == 2
    err = capsys.readouterr().err
    assert err.endswith(f"uvms-pin: error: cannot write or read {str(out / 'pd.npz')!r}: No space left on device; "
                        "the disk is full: free some space, or write elsewhere (--out DIR on another disk)\n")
    assert "Traceback" not in err and temporaries(out) == [] and not (out / "pd.npz").exists()
    run = json.loads((out / "run.json").read_text())
    assert run["status"] == "failed" and statuses(out) == {"PD": "failed"} and "OSError" in run["message"]


def test_os_errors_name_the_file_an_atomic_write_was_making():
    exc = OSError(errno.EACCES, "Permission denied", "/data/run/.metrics.json.k2j3.tmp")
    assert os_error_message(exc) == ("cannot write or read '/data/run/metrics.json': Permission denied; permission "
                                     "denied: make it writable (chmod u+w), or choose another folder (--out DIR)")


# ----------------------------------------------------------------------------- broken files
def small_results() -> Results:
    t = np.arange(5) * 1e-3
    return Results(t=t, q=np.ones((5, 3)), v=np.zeros((5, 3)), z=np.zeros((5, 3)), u=np.zeros((5, 3)),
                   controller="PD")


@pytest.mark.parametrize("damage", ["truncated", "garbage", "empty"])
def test_a_corrupt_npz_is_a_named_error_for_load_and_view(tmp_path, capsys, damage):
    path = tmp_path / "pd.npz"
    small_results().save(path)
    whole = path.read_bytes()
    path.write_bytes({"truncated": whole[: len(whole) // 2], "garbage": b"\x00not a zip" * 50, "empty": b""}[damage])
    with pytest.raises(ResultsFileError, match="is not a readable uvms_pin results file") as info:
        Results.load(path)
    assert info.value.path == str(path) and "rerun the run that wrote it" in str(info.value)
    assert cli.main(["view", str(path), "--html", str(tmp_path / "x.html")]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"uvms-pin: error: {str(path)!r} is not a readable uvms_pin results file")
    assert "Traceback" not in err and not (tmp_path / "x.html").exists()


@pytest.mark.parametrize("text, says", [('{"controllers": ', "is not valid JSON"),
                                        ('{"controllers": {"PD": {"csv": "pd.csv"}}}', "is not the run.json"),
                                        ("[1, 2]", "is not the run.json")])
def test_a_corrupt_run_json_is_a_named_error_for_view(tmp_path, capsys, text, says):
    folder = tmp_path / "run"
    folder.mkdir()
    small_results().save(folder / "pd.npz")
    (folder / "run.json").write_text(text)
    assert cli.main(["view", str(folder), "--html", str(tmp_path / "x.html")]) == 2
    err = capsys.readouterr().err
    assert str(folder / "run.json") in err and says in err and "Traceback" not in err


# ----------------------------------------------------------------------------- memory, before the run
def test_the_memory_a_run_needs_is_its_arrays():
    res = small_results()
    one = res.table().nbytes                                             # every stored column, 8 bytes each
    assert memory_needed(len(res), nq=3, nv=3, nz=3, nu=3, signals=0, runs=1) == 3 * one
    assert memory_needed(10001, nq=3, nv=3, nz=3, nu=3, signals=2, runs=3) == 5 * 10001 * 33 * 8


def test_a_run_that_cannot_fit_in_memory_is_refused_with_the_figure(monkeypatch, tmp_path, capsys):
    monkeypatch.setattr(results_module, "available_memory", lambda: 10**9)
    with pytest.raises(InsufficientMemoryError) as info:
        check_memory(1000.0, 1e-5, nq=3, nv=3, nz=3, nu=3, runs=3)       # 1e8 samples
    assert (info.value.needed, info.value.available) == (5 * (10**8 + 1) * 33 * 8, 10**9)
    assert "needs 132 GB of memory for its arrays" in str(info.value) and "1 GB are available" in str(info.value)
    monkeypatch.undo()
    out = tmp_path / "never"
    assert cli.main(["run", "paper", "-c", "PD", "--set", "simulation.dt=1e-300", "--out", str(out), "-q"]) == 2
    err = capsys.readouterr().err
    assert "GB of memory for its arrays (1e+301 samples of dt = 1e-300 s" in err and "GB are available" in err
    assert not out.exists()                                              # refused before anything is written
