"""The examples run as shipped (the paper's main job is covered by test_paper and test_cli)."""

import importlib.util
from pathlib import Path

import numpy as np

from uvms_pin import metrics

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def _load(name):
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_ur5_in_current_example(capsys):
    runs = _load("ur5_in_current").main()
    assert all(r.status == "complete" for r in runs.values())
    rm = {k: np.linalg.norm(metrics.rmse(r)) for k, r in runs.items()}
    assert rm["NN-NFTSM"] < rm["NN"] < rm["PD"]
    assert rm["NN-NFTSM"] < 1e-3                         # sub-millimetre on a 6-DoF arm in a current
    assert "NN-NFTSM" in capsys.readouterr().out


def test_track_helix_example_writes_its_outputs(tmp_path, capsys):
    mod = _load("track_helix")
    assert mod.main(["--out", str(tmp_path), "--no-figures", "--dt", "1e-3"]) == 0
    out = capsys.readouterr().out
    assert "NN-NFTSM" in out and "MAE x (mm)" in out
    for name in ("pd.npz", "nn.csv", "nn_nftsm.npz", "metrics.json", "table.txt"):
        assert (tmp_path / name).is_file(), name
