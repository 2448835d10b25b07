"""Compile ahead (uvms_pin.ahead): a second process fills numba's cache with a scenario's controller kernels."""

from __future__ import annotations

import logging
import os
import subprocess
import sys
import textwrap
import types
from pathlib import Path

import pytest

import uvms_pin.ahead as ahead
from uvms_pin.ahead import compile_ahead, kernels_cached
from uvms_pin.config import paper_spec

ROOT = Path(__file__).resolve().parent.parent


def _python(code: str, cache: Path) -> str:
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache),
           "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    done = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], env=env, capture_output=True, text=True,
                          timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    return done.stdout


@pytest.mark.slow
def test_the_second_process_leaves_the_controllers_kernels_in_the_cache(tmp_path):
    """On an empty cache the second process starts and finishes; a new process then loads every controller
    kernel and the results' kernel from the cache (hits, no misses) without compiling one."""
    cache = tmp_path / "numba"
    out = _python("""
        from uvms_pin.ahead import compile_ahead, kernels_cached
        from uvms_pin.config import paper_spec
        a = compile_ahead(paper_spec()).start()
        print("started", a.started, "finished", a.wait())
    """, cache)
    assert "started True finished True" in out
    out = _python("""
        from uvms_pin.ahead import compile_controller_kernels, kernels_cached
        from uvms_pin.config import paper_spec
        from uvms_pin.control import kernels as C
        from uvms_pin.plant import kernels as K
        print("cached", kernels_cached(), "loops", compile_controller_kernels(paper_spec()))
        for f in (C.pd_run_step, C.cascade_run_step, C.frobenius_norms, K.frame_positions):
            s = f.stats
            print(f.__name__, sum(s.cache_hits.values()), sum(s.cache_misses.values()))
    """, cache)
    assert "cached True loops 3" in out
    for name in ("pd_run_step", "cascade_run_step", "frobenius_norms", "frame_positions"):
        assert f"{name} 1 0" in out, out


def test_a_filled_cache_starts_no_second_process():
    kernels_cached()                                   # the probe is compiled (or loaded) in this process now
    assert kernels_cached()
    with compile_ahead(paper_spec()) as a:
        assert not a.started
    assert a.wait() is False                           # nothing ran


def test_a_failing_second_process_is_logged_and_the_run_goes_on(monkeypatch, caplog):
    monkeypatch.setattr(ahead, "kernels_cached", lambda: False)
    broken = types.SimpleNamespace(simulation=paper_spec().simulation)     # pickles, but is no RunSpec
    a = compile_ahead(broken).start()
    assert a.started
    with caplog.at_level(logging.WARNING, logger="uvms_pin.ahead"):
        assert a.wait() is False
    assert "exited with 1" in caplog.text and "compile where they are needed" in caplog.text


def test_an_exception_in_the_block_stops_the_second_process(monkeypatch):
    monkeypatch.setattr(ahead, "kernels_cached", lambda: False)
    with pytest.raises(KeyboardInterrupt):
        with compile_ahead(paper_spec()) as a:
            proc = a._proc
            raise KeyboardInterrupt
    assert proc.poll() is not None and a._proc is None


def test_a_second_process_past_its_timeout_is_stopped(monkeypatch, caplog):
    monkeypatch.setattr(ahead, "kernels_cached", lambda: False)
    a = compile_ahead(paper_spec(), timeout=0.01).start()
    proc = a._proc
    with caplog.at_level(logging.WARNING, logger="uvms_pin.ahead"):
        assert a.wait() is False
    assert proc.poll() is not None and "was stopped" in caplog.text


def test_the_second_process_imports_the_same_uvms_pin_as_this_one(tmp_path):
    """A script that finds uvms_pin through its own ``sys.path`` (not installed, no PYTHONPATH, another working
    folder): the second process gets this process's import path and does its work."""
    script = tmp_path / "script.py"
    script.write_text(textwrap.dedent(f"""
        import sys
        sys.path.insert(0, {str(ROOT)!r})
        import uvms_pin.ahead as ahead
        from uvms_pin.config import paper_spec
        ahead.kernels_cached = lambda: False
        a = ahead.compile_ahead(paper_spec()).start()
        print("started", a.started, "finished", a.wait())
    """))
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    done = subprocess.run([sys.executable, str(script)], cwd=tmp_path, env=env, capture_output=True, text=True,
                          timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    assert "started True finished True" in done.stdout, done.stderr[-2000:]


def test_a_plant_from_the_cache_stops_the_second_process_instead_of_waiting(monkeypatch):
    """When the plant's stage kernel comes from the cache (here: this process has it), waiting for the second
    process could only be slower than compiling the rest here: leaving the block stops it."""
    from uvms_pin.paper import paper_plant

    plant = paper_plant()
    ahead.compile_ahead(paper_spec()).compile_plant(plant)          # this process has the stage kernel now
    monkeypatch.setattr(ahead, "kernels_cached", lambda: False)
    with compile_ahead(paper_spec()) as a:
        proc = a._proc
        assert a.compile_plant(plant) is False
    assert proc.poll() is not None and a._proc is None


def _gone(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/status") as f:
            return any(line.startswith("State:") and "Z" in line.split()[1] for line in f)
    except FileNotFoundError:
        return True


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_the_second_process_ends_with_the_first_however_that_ends(tmp_path):
    """The first process is killed (SIGKILL) while the second one compiles: the second one ends too."""
    import time

    script = tmp_path / "script.py"
    script.write_text(textwrap.dedent(f"""
        import os, signal, sys, time
        sys.path.insert(0, {str(ROOT)!r})
        import uvms_pin.ahead as ahead
        from uvms_pin.config import paper_spec
        ahead.kernels_cached = lambda: False
        a = ahead.compile_ahead(paper_spec()).start()
        print(a._proc.pid, flush=True)
        time.sleep(1.0)
        os.kill(os.getpid(), signal.SIGKILL)
    """))
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "numba")}
    done = subprocess.run([sys.executable, str(script)], env=env, capture_output=True, text=True, timeout=120)
    assert done.returncode == -9, done.stderr[-2000:]
    pid = int(done.stdout.split()[0])
    deadline = time.monotonic() + 3.0          # its work takes 5 s and more on an empty cache
    while not _gone(pid) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert _gone(pid)


def test_the_second_process_compiles_each_scenario_it_is_given(monkeypatch):
    """Several specs go to one second process, which compiles each one's controller kernels in order."""
    import io
    import pickle

    from uvms_pin.campaign import pool
    from uvms_pin.config import uvms_rexrov_spec

    specs = (paper_spec(), uvms_rexrov_spec())
    assert compile_ahead(list(specs)).specs == specs and compile_ahead(specs[0]).specs == specs[:1]
    with pytest.raises(ValueError, match="at least one"):
        compile_ahead([])
    done = []
    monkeypatch.setattr(ahead, "compile_controller_kernels", lambda spec: done.append(spec.name))
    monkeypatch.setattr(pool, "bind_to_parent", lambda pid: done.append(pid))
    monkeypatch.setattr(ahead.signal, "signal", lambda *a: None)
    monkeypatch.setattr(sys, "stdin", types.SimpleNamespace(buffer=io.BytesIO(pickle.dumps((123, specs)))))
    ahead._main()
    assert done == [123, "paper", "uvms_rexrov"]
