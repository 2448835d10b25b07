"""The package checks itself: documented public API, the README's example runs as written."""

import inspect
import re
from pathlib import Path

import numpy as np
import pytest

import uvms_pin as up

ROOT = Path(__file__).resolve().parent.parent


def test_every_public_name_is_documented():
    missing = [name for name in up.__all__ if not name.startswith("__")
               and not inspect.getdoc(getattr(up, name))]
    assert missing == []


def test_public_functions_document_their_parameters():
    """Numpydoc 'Parameters' sections name every argument of the main entry points."""
    for fn in (up.load_arm, up.simulate, up.rk4_step, up.Plant.derivative):
        doc = inspect.getdoc(fn)
        params = [p for p in inspect.signature(fn).parameters if p not in ("self", "kwargs", "args")]
        undocumented = [p for p in params if not re.search(rf"^\s*{p}\b", doc, re.M)]
        assert undocumented == [], (fn.__qualname__, undocumented)


def test_unknown_keywords_are_rejected():
    with pytest.raises(TypeError):
        up.NFTSMController(gama1=1.5)
    with pytest.raises(TypeError):
        up.HydroParams(density=1000.0)


def test_readme_quick_start_runs(tmp_path, monkeypatch):
    text = (ROOT / "README.md").read_text()
    block = re.search(r"```python\n(.*?)```", text, re.S).group(1)
    monkeypatch.chdir(tmp_path)
    ns = {}
    exec(compile(block, "README.md", "exec"), ns)
    assert (tmp_path / "nftsm.npz").is_file() and (tmp_path / "nftsm.csv").is_file()
    assert np.all(up.metrics.rmse(ns["res"]) < 2e-3)


def test_readme_states_the_two_commands():
    text = (ROOT / "README.md").read_text()
    assert "pip install -e . && python examples/track_helix.py" in text
    assert "pip install -e '.[test]' && pytest -q" in text
    assert "pip install -e '.[test]' && pytest -q" in (ROOT / ".ci" / "run").read_text()
