"""The uvms-pin command line, end to end through the installed console script (subprocesses)."""

import io
import json
import os
import pty
import shutil
import signal
import subprocess
import sys
import time
import tomllib
import types
from pathlib import Path

import numpy as np
import pytest

import uvms_pin
from uvms_pin import cli, metrics, report
from uvms_pin.report import RunFolder, format_table
from uvms_pin.sim.results import Results
from uvms_pin.config import Scenario

ROOT = Path(__file__).resolve().parent.parent
EXE = [shutil.which("uvms-pin")] if shutil.which("uvms-pin") else [sys.executable, "-m", "uvms_pin.cli"]


def command(*args) -> list:
    return EXE + [str(a) for a in args]


def uvms(*args, cwd=None, timeout=120, env=None):
    """Run the console script; returns the CompletedProcess (text, both streams captured)."""
    return subprocess.run(command(*args), cwd=cwd, capture_output=True, text=True, timeout=timeout,
                          env=env, stdin=subprocess.DEVNULL)


def here(capsys, *args) -> subprocess.CompletedProcess:
    """``uvms_pin.cli.main`` in this process (the console script's entry point), as a CompletedProcess."""
    code = cli.main([str(a) for a in args])
    captured = capsys.readouterr()
    return subprocess.CompletedProcess(list(args), code, captured.out, captured.err)


def as_json(summary: dict) -> dict:
    """What metrics.json holds for a summary (floats survive JSON exactly)."""
    return json.loads(json.dumps(summary))


def no_temporaries(folder: Path) -> bool:
    return not [p for p in folder.rglob("*") if p.name.endswith(".tmp")]


@pytest.fixture(scope="module")
def short_toml(tmp_path_factory) -> Path:
    """The paper's scenario over 0.5 s, written out as a file."""
    path = tmp_path_factory.mktemp("scenarios") / "short.toml"
    Scenario.paper().with_overrides({"name": "short", "reference.duration": 0.5}).to_toml(path)
    return path


@pytest.fixture(scope="module")
def compared(short_toml, tmp_path_factory):
    """``uvms-pin compare short.toml`` (with figures) and the same scenario run in this process."""
    out = tmp_path_factory.mktemp("runs") / "cmp"
    proc = uvms("compare", short_toml, "--out", out)
    return proc, out, Scenario.from_toml(short_toml).run()


# ----------------------------------------------------------------------------- run and compare
@pytest.mark.slow
def test_compare_writes_every_file_and_the_library_metrics(compared):
    proc, out, lib = compared
    assert proc.returncode == 0, proc.stderr
    names = {p.name for p in out.iterdir()}
    for stem in ("pd", "nn", "nn_nftsm"):
        assert {f"{stem}.npz", f"{stem}.csv"} <= names
    assert {"metrics.json", "scenario.toml", "table.txt", "run.json", "fig5_tracking_error.png"} <= names
    saved = json.loads((out / "metrics.json").read_text())
    assert list(saved) == ["PD", "NN", "NN-NFTSM"]
    for label, res in lib.items():
        assert saved[label] == as_json(metrics.summarize(res)), label          # exact equality of the floats
        back = Results.load(out / f"{label.replace('-', '_').lower()}.npz")
        assert np.array_equal(back.u, res.u) and np.array_equal(back.q, res.q)
    rows = (out / "pd.csv").read_text().splitlines()
    assert rows[0].startswith("t,q1,q2,q3") and len(rows) == 1 + 501
    assert (out / "table.txt").read_text() == report.comparison_table(lib) + "\n"
    assert report.comparison_table(lib) in proc.stdout
    run = json.loads((out / "run.json").read_text())
    assert run["status"] == "complete" and run["exit_status"] == 0
    assert run["controllers"]["NN-NFTSM"] == {**run["controllers"]["NN-NFTSM"], "status": "complete",
                                              "samples": 501, "npz": "nn_nftsm.npz"}
    assert "\r" not in proc.stderr                     # no progress bar when stderr is not a terminal
    assert no_temporaries(out)


@pytest.mark.slow
def test_resolved_scenario_reruns_to_identical_metrics(compared, tmp_path):
    _, out, _ = compared
    assert Scenario.from_toml(out / "scenario.toml") == Scenario.from_toml(out / "scenario.toml")
    again = uvms("compare", out, "--out", tmp_path / "again", "--no-figures", "--quiet")   # a run folder
    assert again.returncode == 0, again.stderr
    assert again.stdout == "" and again.stderr == ""     # --quiet
    assert (json.loads((tmp_path / "again" / "metrics.json").read_text())
            == json.loads((out / "metrics.json").read_text()))


@pytest.mark.slow
def test_run_one_controller_with_overrides_then_repeat_it(short_toml, tmp_path):
    first = uvms("run", short_toml, "--controller", "NN-NFTSM", "--set", "controllers.NN-NFTSM.alpha1=150",
                 "--set", "simulation.integrator=semi_implicit_euler", "--out", tmp_path / "a", "--no-figures")
    assert first.returncode == 0, first.stderr
    resolved = tomllib.loads((tmp_path / "a" / "scenario.toml").read_text())
    assert list(resolved["controllers"]) == ["NN-NFTSM"]             # exactly what ran
    assert resolved["controllers"]["NN-NFTSM"]["alpha1"] == 150.0
    assert resolved["simulation"]["integrator"] == "semi_implicit_euler"
    lib = Scenario.from_toml(short_toml).with_overrides(
        {"controllers.NN-NFTSM.alpha1": 150, "simulation.integrator": "semi_implicit_euler"}).run(
        controllers=["NN-NFTSM"])
    m_a = json.loads((tmp_path / "a" / "metrics.json").read_text())
    assert m_a == {"NN-NFTSM": as_json(metrics.summarize(lib["NN-NFTSM"]))}
    second = uvms("run", tmp_path / "a" / "scenario.toml", "--out", tmp_path / "b", "--no-figures")
    assert second.returncode == 0, second.stderr
    assert json.loads((tmp_path / "b" / "metrics.json").read_text()) == m_a


def test_default_output_folder_is_named_after_the_scenario(short_toml, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    proc = here(capsys, "run", short_toml, "-c", "PD", "--no-figures", "-q")
    assert proc.returncode == 0, proc.stderr
    (folder,) = (tmp_path / "runs").iterdir()
    assert folder.name.startswith("short-") and (folder / "pd.npz").is_file()


def test_dry_run_prints_the_resolved_scenario(short_toml, capsys):
    proc = here(capsys, "compare", short_toml, "--set", "hydro.rho=1000", "--set", "controllers.PD.Kp=[100, 200, 300]",
                "--dry-run")
    assert proc.returncode == 0, proc.stderr
    want = Scenario.from_toml(short_toml).with_overrides({"hydro.rho": 1000.0,
                                                          "controllers.PD.Kp": [100, 200, 300]})
    assert tomllib.loads(proc.stdout) == want.to_dict()


def test_python_dash_m_works_too():
    proc = subprocess.run([sys.executable, "-m", "uvms_pin.cli", "--version"], capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 0 and proc.stdout.strip() == f"uvms-pin {uvms_pin.__version__}"


# ----------------------------------------------------------------------------- bad input: exit 2
BAD_INPUTS = [
    (["run", "{short}", "-c", "NN-NFTSM", "--set", "controllers.NN-NFTSM.alpha_1=150"],
     "unknown key 'controllers.NN-NFTSM.alpha_1'; did you mean 'controllers.NN-NFTSM.alpha1'?"),
    (["compare", "{short}", "--set", "simulaton.dt=0.001"], "unknown key 'simulaton'; did you mean 'simulation'?"),
    (["compare", "{short}", "--set", "controllers.PD.Kp=fast"],
     "controllers.PD.Kp must be a number or a list of 3 numbers (one per joint), got \"fast\" (string)"),
    (["run", "{short}", "-c", "NN-NFTSM", "--set", "controllers.NN-NFTSM.gamma1=0.5"],
     "controllers.NN-NFTSM.gamma1 = 0.5 is out of range: gamma1 (NFTSM exponent) must be >= 1"),
    (["run", "{short}", "-c", "NN-NFTSM", "--set", "controllers.NN-NFTSM.gamma2=1.5"],
     "controllers.NN-NFTSM.gamma2 = 1.5 is out of range: gamma2 (NFTSM exponent) must be in (0, 1)"),
    (["run", "{short}", "-c", "PD", "--set", "controllers.PD.Kd=-300"],
     "controllers.PD.Kd = -300 is out of range: Kd (derivative gain, V s/rad) must be >= 0"),
    (["compare", "{short}", "--set", "simulation.control_period=0.0025"],
     "simulation.control_period = 0.0025 s is not a whole multiple of simulation.dt = 0.001 s"),
    (["compare", "{dir}/missing.toml"], "scenario file not found: '{dir}/missing.toml'"),
    (["compare", "{short}", "--set", "arm.urdf=\"{dir}/no_arm.urdf\""],
     "arm.urdf: URDF file not found: '{dir}/no_arm.urdf'"),
    (["run", "{short}"], "has 3 controllers (PD, NN, NN-NFTSM); choose one with --controller LABEL"),
    (["run", "{short}", "-c", "NN-NFTMS"], "unknown controller 'NN-NFTMS'; did you mean 'NN-NFTSM'?"),
    (["compare", "{short}", "--set", "controllers.NN.alpha1"], "expected KEY=VALUE"),
    (["compare", "{dir}/broken.toml"], "broken.toml: not a valid TOML file"),
    (["info", "--set", "hydro.current={type = \"uniform\", flo = [1, 0, 0]}"],
     "unknown key 'hydro.current.flo'; did you mean 'hydro.current.flow'?"),
    (["compare", "--bogus"], "unrecognized arguments: --bogus"),
]


@pytest.fixture(scope="module")
def bad_dir(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("bad")
    (d / "broken.toml").write_text("[controllers.PD\nKp = 1\n")
    return d


def bad_case(case: int, short_toml: Path, d: Path, out: Path):
    """The arguments (with ``--out``) and the expected message of one bad input."""
    args, msg = BAD_INPUTS[case]

    def fill(text):
        return text.replace("{short}", str(short_toml)).replace("{dir}", str(d))

    args = [fill(a) for a in args]
    return (args if args[0] == "info" else args + ["--out", str(out)]), fill(msg)


@pytest.mark.parametrize("case", range(len(BAD_INPUTS)), ids=[f"{a[0]} {a[-1][-40:]}" for a, _ in BAD_INPUTS])
def test_bad_input_exits_2_with_a_message_and_writes_nothing(case, short_toml, bad_dir, tmp_path, capsys):
    """``uvms_pin.cli.main`` is the console script's entry point; in this process, for speed."""
    args, msg = bad_case(case, short_toml, bad_dir, tmp_path / "out")
    assert cli.main(args) == 2
    stderr = capsys.readouterr().err
    assert msg in stderr, stderr
    assert "uvms-pin" in stderr and "error:" in stderr and "Traceback" not in stderr
    assert not (tmp_path / "out").exists()                    # validation comes before any file


@pytest.mark.slow
def test_bad_input_through_the_console_script(short_toml, bad_dir, tmp_path):
    """A few of the cases above in subprocesses (in parallel): the real exit status and stderr."""
    cases = [0, 4, 7, 8]        # unknown key, out of range, missing scenario file, missing URDF
    procs = []
    for case in cases:
        args, msg = bad_case(case, short_toml, bad_dir, tmp_path / f"out{case}")
        procs.append((subprocess.Popen(command(*args), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                       stdin=subprocess.DEVNULL), msg, tmp_path / f"out{case}"))
    for p, msg, out in procs:
        stdout, stderr = p.communicate(timeout=120)
        assert p.returncode == 2, stderr
        assert stderr.startswith("uvms-pin: error: ") and msg in stderr and stdout == ""
        assert not out.exists()


# ----------------------------------------------------------------------------- divergence and Ctrl-C
def test_diverging_run_saves_what_exists_and_exits_3(short_toml, tmp_path, capsys):
    out = tmp_path / "ftsm"
    proc = here(capsys, "compare", short_toml, "-c", "PD", "-c", "NN-NFTSM", "--set",
                "controllers.NN-NFTSM.saturate=false", "--out", out, "--no-figures")
    assert proc.returncode == 3, proc.stderr
    assert "uvms-pin: NN-NFTSM diverged in the step from t = 0 s" in proc.stderr
    res = Results.load(out / "nn_nftsm.npz")
    assert res.status == "diverged" and len(res) >= 1 and res.t[-1] == 0.0
    assert Results.load(out / "pd.npz").status == "complete"
    saved = json.loads((out / "metrics.json").read_text())
    assert saved["NN-NFTSM"] == as_json(metrics.summarize(res)) and saved["NN-NFTSM"]["status"] == "diverged"
    assert "NN-NFTSM (diverged at" in (out / "table.txt").read_text()
    run = json.loads((out / "run.json").read_text())
    assert (run["status"], run["exit_status"]) == ("diverged", 3)
    assert run["controllers"]["NN-NFTSM"]["message"] == res.message
    assert no_temporaries(out)


@pytest.mark.slow
def test_divergence_beyond_the_bounds_names_the_quantity(short_toml, tmp_path):
    proc = uvms("run", short_toml, "-c", "NN-NFTSM", "--set", "controllers.NN-NFTSM.alpha1=1e6",
                "--out", tmp_path / "huge", "--no-figures")
    assert proc.returncode == 3
    assert "diverged at t = 0.001 s: I[" in proc.stderr and "exceeds the bound" in proc.stderr


def read_until(fd, marker: bytes, timeout: float = 60.0) -> bytes:
    """Read a pseudo-terminal until ``marker`` appears (or EOF / timeout)."""
    seen, deadline = b"", time.monotonic() + timeout
    while marker not in seen and time.monotonic() < deadline:
        try:
            chunk = os.read(fd, 4096)
        except OSError:
            break
        if not chunk:
            break
        seen += chunk
    return seen


@pytest.mark.slow
def test_ctrl_c_saves_the_partial_run_and_exits_130(tmp_path):
    """SIGINT while the first controller runs; stderr is a terminal, so its progress bar is up."""
    out = tmp_path / "int"
    master, slave = pty.openpty()
    proc = subprocess.Popen(command("compare", "-c", "NN-NFTSM", "-c", "PD", "--set", "simulation.dt=1e-4",
                                    "--set", "simulation.control_period=1e-4", "--out", out, "--no-figures"),
                            stdout=subprocess.PIPE, stderr=slave, stdin=subprocess.DEVNULL)
    os.close(slave)
    try:
        before = read_until(master, b"%")             # the loop runs: the bar is drawn
        assert b"%" in before, before
        proc.send_signal(signal.SIGINT)
        stdout, _ = proc.communicate(timeout=60)
        stderr = (before + read_until(master, b"\x00", timeout=10)).decode()
    finally:
        os.close(master)
    assert proc.returncode == 130, stderr
    assert "\r  NN-NFTSM |" in stderr and "eta" in stderr          # the bar of a run longer than 1 s
    assert "uvms-pin: interrupted (NN-NFTSM at t = " in stderr and "Traceback" not in stderr
    res = Results.load(out / "nn_nftsm.npz")
    assert res.status == "interrupted" and 0 < len(res) < 100001
    assert np.all(np.isfinite(res.q))
    run = json.loads((out / "run.json").read_text())
    assert run["status"] == "interrupted" and run["exit_status"] == 130
    assert run["controllers"]["PD"]["status"] == "not run" and not (out / "pd.npz").exists()
    assert json.loads((out / "metrics.json").read_text())["NN-NFTSM"] == as_json(metrics.summarize(res))
    assert "NN-NFTSM (interrupted at" in (out / "table.txt").read_text()
    assert no_temporaries(out)


# ----------------------------------------------------------------------------- progress
class FakeTerminal(io.StringIO):
    def isatty(self):
        return True


@pytest.mark.parametrize("quiet", [False, True])
def test_quiet_silences_the_bar_on_a_terminal(monkeypatch, tmp_path, quiet):
    monkeypatch.setattr(cli.progress, "PROGRESS_DELAY", 0.0)
    err = FakeTerminal()
    monkeypatch.setattr(sys, "stderr", err)
    args = ["run", "-c", "PD", "--set", "reference.duration=0.3", "--out", str(tmp_path / "q"), "--no-figures"]
    assert cli.main(args + (["--quiet"] if quiet else [])) == 0
    assert ("%" in err.getvalue()) is (not quiet)
    assert (err.getvalue() == "") is quiet


def test_progress_bar_waits_its_delay_and_draws_the_fraction_with_an_eta():
    out = FakeTerminal()
    waiting = cli.ProgressBar("NN", stream=out, delay=3600.0, label_width=4)
    waiting(0.1)
    waiting(0.4)
    waiting.clear()
    assert out.getvalue() == ""                          # nothing within the delay
    bar = cli.ProgressBar("NN", stream=out, delay=0.0, interval=0.0, label_width=4)
    bar(0.5)
    assert "  NN   |##############              |  50.0 %" in out.getvalue() and " eta " in out.getvalue()
    bar.clear()
    assert out.getvalue().endswith("\r")                # the line is erased
    silent = io.StringIO()
    quiet = cli.ProgressBar("NN", stream=silent, delay=0.0)
    quiet(0.5)
    quiet.clear()
    assert silent.getvalue() == ""                      # not a terminal


def test_campaign_bar_counts_samples_and_prints_a_line_per_sample():
    out = FakeTerminal()
    bar = cli.ProgressBar("small", total=6, unit="samples", stream=out, delay=0.0, interval=0.0)
    bar.advance()
    bar.write("[1/6] sample 0 (ok)")
    bar.advance()
    bar.clear()
    assert "2/6 samples" in out.getvalue() and "[1/6] sample 0 (ok)\n" in out.getvalue()
    plain = io.StringIO()
    off = cli.ProgressBar("small", total=6, stream=plain)
    off.advance()
    off.write("[1/6] sample 0 (ok)")
    off.clear()
    assert plain.getvalue() == "[1/6] sample 0 (ok)\n"        # not a terminal: the lines, no bar


# ----------------------------------------------------------------------------- info
def test_info_json_lists_masses_buoyancy_added_mass_and_motors(capsys):
    proc = here(capsys, "info", "--json", "--set", "arm.mass_scale=[1, 1, 1.5]")
    assert proc.returncode == 0, proc.stderr
    info = json.loads(proc.stdout)
    links = info["links"]
    assert [x["mass"] for x in links] == [1.0, 1.0, 3.0]
    assert [x["nominal_mass"] for x in links] == [1.0, 1.0, 2.0]
    rho_v = 1025.0 * np.pi * 0.02**2 * 1.0                       # docs/model.md §1: 1.288 kg per link
    np.testing.assert_allclose([x["buoyant_mass"] for x in links], rho_v, rtol=1e-12)
    np.testing.assert_allclose([x["net_weight"] for x in links], (np.array([1, 1, 3.0]) - rho_v) * 9.81, rtol=1e-12)
    plant = Scenario.paper().build_plant()
    M_A = plant.hydro_terms(np.zeros(3), np.zeros(3)).M_A
    assert info["added_mass_diagonal_q0"] == [float(x) for x in np.diag(M_A)]
    assert [x["added_mass_q0"] for x in links] == info["added_mass_diagonal_q0"]
    assert all(b["added_mass_trace"] > 0 for b in info["bodies"])
    assert info["motors"]["L"] == [0.1] * 3 and info["motors"]["Kme"] == [1.0] * 3
    assert info["hydro"]["coefficients"]["link3"]["Cdn"] == 1.1
    assert info["controllers"] == {"PD": "pd", "NN": "nn", "NN-NFTSM": "nftsm"}


def test_info_text_table(capsys):
    proc = here(capsys, "info", "--set", "hydro.per_link.link2.Cdn=1.4")
    assert proc.returncode == 0, proc.stderr
    assert "net weight N" in proc.stdout and "rho V kg" in proc.stdout and "DC motors" in proc.stdout
    link2 = [line for line in proc.stdout.splitlines() if line.startswith("link2  1.4")]
    assert link2, proc.stdout


def test_info_takes_buoyancy_and_added_mass_from_the_library_and_names_each_cylinder(capsys):
    args = ["info", "--json", "--set", "arm.cylinders.link2={length = 0.8, diameter = 0.05}"]
    assert cli.main(args) == 0
    info = json.loads(capsys.readouterr().out)
    plant = Scenario.paper().with_overrides({"arm.cylinders.link2": {"length": 0.8, "diameter": 0.05}}).build_plant()
    hm = plant.hydro
    assert [(b["link"], b["length"], b["diameter"], b["source"]) for b in info["bodies"]] == [
        ("link1", 1.0, 0.04, "urdf"), ("link2", 0.8, 0.05, "given"), ("link3", 1.0, 0.04, "urdf")]
    assert [b["buoyant_mass"] for b in info["bodies"]] == [float(x) for x in hm.buoyant_mass]
    assert [b["added_mass_trace"] for b in info["bodies"]] == [float(np.trace(A)) for A in hm.A]
    rho_A = 1025.0 * np.pi * np.array([0.04, 0.05, 0.04]) ** 2 / 4          # m' = Ca rho pi D^2 / 4, Ca = 1
    np.testing.assert_allclose([b["transverse_added_mass"] for b in info["bodies"]], rho_A * [1.0, 0.8, 1.0],
                               rtol=1e-12)
    assert cli.main(args[:1] + args[2:]) == 0
    text = capsys.readouterr().out
    assert [line.split()[-1] for line in text.splitlines() if line.startswith(("link1  joint1", "link2  joint2"))] == [
        "urdf", "given"]
    assert cli.main(["info", "--json", "--set", "arm.cylinders=fit"]) == 0      # fitted to the collision geometry
    fitted = json.loads(capsys.readouterr().out)["bodies"]
    assert {b["source"] for b in fitted} == {"fit"}
    np.testing.assert_allclose([b["diameter"] for b in fitted], 0.04, rtol=1e-3)   # the URDF's cylinders, refitted


# ----------------------------------------------------------------------------- view
@pytest.mark.slow
def test_view_writes_a_self_contained_html_replay(compared, tmp_path):
    pytest.importorskip("meshcat")
    _, out, _ = compared
    page = tmp_path / "replay.html"
    proc = uvms("view", out, "-c", "PD", "-c", "NN-NFTSM", "--html", page)
    assert proc.returncode == 0, proc.stderr
    text = page.read_text()
    assert text.startswith("<!DOCTYPE html>") and "MeshCat" in text
    assert "uvms-pin: short (PD, NN-NFTSM)" in text


@pytest.mark.slow
def test_view_without_meshcat_exits_2_with_the_install_hint(compared, tmp_path):
    _, out, _ = compared
    fake = tmp_path / "site" / "meshcat"
    fake.mkdir(parents=True)
    (fake / "__init__.py").write_text("raise ImportError('No module named meshcat')\n")
    env = dict(os.environ, PYTHONPATH=str(tmp_path / "site") + os.pathsep + os.environ.get("PYTHONPATH", ""))
    proc = uvms("view", out, "--no-browser", "--wait", "0", env=env, timeout=60)
    assert proc.returncode == 2
    from uvms_pin.viz import INSTALL_HINT

    assert proc.stderr.startswith("uvms-pin: error: ") and INSTALL_HINT in proc.stderr


@pytest.mark.slow
def test_view_of_a_missing_folder_or_label(compared, tmp_path):
    _, out, _ = compared
    assert cli.main(["view", str(tmp_path / "nothing")]) == 2
    assert cli.main(["view", str(out), "-c", "NN-NFTMS", "--html", str(tmp_path / "x.html")]) == 2
    assert not (tmp_path / "x.html").exists()


# ----------------------------------------------------------------------------- campaign
def test_campaign_arguments_reach_the_campaign(monkeypatch, capsys):
    from uvms_pin import campaign

    seen = {}

    def from_toml(path, *, set=None, samples=None):
        seen.update(file=path, set=set, samples=samples)
        return types.SimpleNamespace(n_samples=5, name="c")

    def run_campaign(c, *, workers, scheduler, out, resume, progress, retries):
        seen.update(workers=workers, scheduler=scheduler, out=out, resume=resume, retries=retries)
        return types.SimpleNamespace(table=lambda: "TABLE\n", computed=[0, 1, 2, 4], missing=[3], not_run=[])

    monkeypatch.setattr(campaign.Campaign, "from_toml", staticmethod(from_toml))
    monkeypatch.setattr(campaign, "run_campaign", run_campaign)
    code = cli.main(["campaign", "c.toml", "--workers", "3", "--scheduler", "tcp://h:8786", "--out", "o",
                     "--resume", "--quiet", "--set", "campaign.samples=4", "--set", "scenario.simulation.dt=5e-4",
                     "--samples", "5", "--retries", "4"])
    assert code == 1                                     # a sample is missing: rerun with --resume
    assert seen == {"file": "c.toml", "workers": 3, "scheduler": "tcp://h:8786", "out": Path("o"), "resume": True,
                    "set": ["campaign.samples=4", "scenario.simulation.dt=5e-4"], "samples": 5, "retries": 4}
    captured = capsys.readouterr()
    assert captured.out == "TABLE\n"
    assert captured.err == "uvms-pin: 1 samples could not be run ([3]); rerun with --resume\n"   # --quiet
    assert cli.main(["campaign"]) == 2                   # FILE is required


# ----------------------------------------------------------------------------- layers and the shared writers
def test_the_library_imports_neither_the_cli_nor_the_campaign():
    code = "import sys, uvms_pin; print(sorted(m for m in sys.modules if m.startswith(('uvms_pin.cli', 'uvms_pin.campaign'))))"
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "[]"


def test_format_table_aligns_columns():
    text = format_table(["name", "joint", "value"], [["a", "j1", 1.5], ["long name", "joint2", -10]], left=2)
    assert text.splitlines() == ["name       joint   value",
                                 "---------  ------  -----",
                                 "a          j1        1.5",
                                 "long name  joint2    -10"]
    assert format_table(["x", "y"], [["1", ""]]).splitlines()[-1] == "1"      # no trailing spaces
    with pytest.raises(uvms_pin.ParameterError, match="2 cells"):
        format_table(["x", "y"], [["1"]])


def test_run_folder_records_what_ran(tmp_path):
    res = Scenario.paper().with_overrides({"reference.duration": 0.05}).run(controllers=["PD"])["PD"]
    folder = RunFolder(tmp_path / "f", ["PD", "NN-NFTSM"], name="paper", command=["x"], scenario_toml="a = 1\n")
    assert json.loads((tmp_path / "f" / "run.json").read_text())["status"] == "running"
    folder.save("PD", res)
    table = folder.finish({"PD": res}, status="complete", exit_status=0)
    assert table == report.comparison_table({"PD": res})
    assert (tmp_path / "f" / "table.txt").read_text() == table + "\n"
    assert json.loads((tmp_path / "f" / "metrics.json").read_text()) == {"PD": as_json(metrics.summarize(res))}
    run = json.loads((tmp_path / "f" / "run.json").read_text())
    assert run["controllers"]["PD"]["npz"] == "pd.npz" and run["controllers"]["NN-NFTSM"]["status"] == "not run"
    assert (run["status"], run["exit_status"], run["command"]) == ("complete", 0, ["x"])
    assert (tmp_path / "f" / "scenario.toml").read_text() == "a = 1\n"
    assert Results.load(tmp_path / "f" / "pd.npz").status == "complete"
    (tmp_path / "file").write_text("")
    with pytest.raises(uvms_pin.ParameterError, match="not a folder"):
        RunFolder(tmp_path / "file", ["PD"], name="x")


def test_library_log_messages_reach_stderr_unless_quiet(short_toml, tmp_path, capsys):
    import logging

    log = logging.getLogger("uvms_pin.campaign")
    assert cli.main(["info", "--json"]) == 0
    capsys.readouterr()
    log.warning("sample %d was lost", 3)
    log.info("not shown")
    assert capsys.readouterr().err == "uvms-pin: WARNING: sample 3 was lost\n"
    assert cli.main(["run", str(short_toml), "-c", "PD", "--set", "reference.duration=0.01", "-q", "--no-figures",
                     "--out", str(tmp_path / "q")]) == 0
    log.warning("sample %d was lost", 4)
    assert capsys.readouterr().err == ""                 # --quiet: errors only
