"""Robustness campaigns: sampling, seeds, plant-only uncertainty, executors, failures, resume, report."""

import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from uvms_pin import campaign as cm
from uvms_pin import cli
from uvms_pin.campaign import Campaign, Choice, Fixed, Normal, Uniform, distribution, percent, run_campaign
from uvms_pin.campaign.worker import run_metrics
from uvms_pin.config import build_controllers, build_plant, build_reference, simulate_kwargs
from uvms_pin.config import run as run_spec
from uvms_pin.disturbance import Pulse
from uvms_pin.physics.hydro import UniformCurrent
from uvms_pin.errors import CampaignError, CampaignInterrupted, OptionalDependencyError, ParameterError
from uvms_pin.sim.simulate import compare

EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "campaigns" / "paper_robustness.toml"
DATA = Path(__file__).resolve().parent / "data"
#: The SMALL campaign below as a file, and its summary.json before the campaign became a package (1e-12).
SMALL_TOML = DATA / "small_campaign.toml"
GOLDEN_SUMMARY = DATA / "small_campaign_summary.json"

#: A small campaign: 6 samples of 0.4 s, every kind of dimension sampled.
SMALL = dict(
    samples=6, seed=20261214, name="small", overrides={"simulation.duration": 0.4},
    disturbance={"magnitude": {"uniform": [50.0, 400.0]}, "start": {"uniform": [0.05, 0.25]},
                 "duration": {"uniform": [0.05, 0.1]}, "joint": {"choice": ["joint1", "joint2", "joint3"]}},
    current={"speed": {"uniform": [0.0, 0.5]}, "heading": {"uniform": [0.0, 360.0]}},
    uncertainty={"link_masses": 20, "Cdn": 30, "Ca": 30, "motor_R": 10, "motor_L": 10},
    initial={"offset": {"uniform": [-0.02, 0.02]}},
)

REPORT = ("summary.txt", "summary.json", "samples.csv", "failures.json")


def read_report(out: Path) -> dict:
    return {name: (out / name).read_text() for name in REPORT}


@pytest.fixture(scope="module")
def small():
    c = Campaign.from_toml(SMALL_TOML)
    assert c.fingerprint == Campaign(**SMALL).fingerprint       # the file is the campaign SMALL
    return c


@pytest.fixture(scope="module")
def single(small, tmp_path_factory):
    """The small campaign run in this process (workers=1): the reference every other run must match."""
    out = tmp_path_factory.mktemp("single")
    return run_campaign(small, workers=1, out=out)


# ------------------------------------------------------------------------------ distributions
def test_distribution_forms():
    assert distribution(3.5) == Fixed(3.5)
    assert distribution({"fixed": [1, 2]}) == Fixed([1, 2])
    assert distribution({"uniform": [1, 2]}) == Uniform(1.0, 2.0)
    assert distribution({"normal": [0, 1], "low": -1}) == Normal(0.0, 1.0, -1.0, None)
    assert distribution({"choice": [1, 2, 3]}) == Choice((1, 2, 3))
    assert distribution({"percent": 20}) == Uniform(0.8, 1.2)
    assert distribution(20, percent_numbers=True) == percent(20) == Uniform(0.8, 1.2)
    u = Uniform(0.0, 1.0)
    assert distribution(u) is u
    for bad in ({"uniform": [2, 1]}, {"uniform": [1]}, {"normal": [0, -1]}, {"choice": []},
                {"uniform": [0, 1], "normal": [0, 1]}, {"uniform": [0, 1], "low": 0}, {"percent": 100},
                {"normal": [0, 1], "low": 50, "high": 51}):
        with pytest.raises(ParameterError):
            distribution(bad, "x")


def test_draws_stay_in_their_support():
    rng = np.random.default_rng(7)
    tn = Normal(1.0, 0.5, low=0.9, high=1.0)
    x = np.array([tn.sample(rng) for _ in range(2000)])
    assert x.min() >= 0.9 and x.max() <= 1.0
    assert abs(x.mean() - 0.9532) < 0.005         # mean of N(1, 0.25) truncated to [0.9, 1.0]
    far = Normal(0.0, 1.0, low=8.0)                 # the far tail: inverse CDF, no rejection loop
    assert all(8.0 <= far.sample(rng) < 10.0 for _ in range(50))
    p = percent(30)
    y = np.array([p.sample(rng) for _ in range(2000)])
    assert y.min() >= 0.7 and y.max() < 1.3 and abs(y.mean() - 1.0) < 0.02
    c = Choice((1, 2, 3))
    counts = np.bincount([c.sample(rng) for _ in range(3000)], minlength=4)[1:]
    assert counts.min() > 900


# ------------------------------------------------------------------------------ seeds
def test_sample_seeds_come_from_the_campaign_seed_and_index_only(small):
    children = np.random.SeedSequence(small.seed).spawn(small.n_samples)
    expect = [int(ch.generate_state(1, np.uint64)[0] >> np.uint64(11)) for ch in children]
    specs = small.samples()
    assert [s.index for s in specs] == list(range(6))
    assert [s.seed for s in specs] == expect
    assert len(set(expect)) == 6
    # the sample count, and which other dimensions are sampled, do not change a sample's values
    bigger = Campaign(**dict(SMALL, samples=40))
    assert [bigger.sample(i).parameters for i in range(6)] == [s.parameters for s in specs]
    fewer = Campaign(**dict(SMALL, current=None, initial=None))
    for s in specs:
        p = fewer.sample(s.index).parameters
        assert "current.speed" not in p
        assert p == {k: v for k, v in s.parameters.items() if k in p}
    other = Campaign(**dict(SMALL, seed=SMALL["seed"] + 1))
    assert other.sample(0).parameters != specs[0].parameters
    # the parameters follow from the sample's own seed alone
    assert small.parameters(specs[4].seed) == specs[4].parameters


def test_sample_spec_is_the_base_run_with_the_sampled_values(small):
    s = small.sample(2)
    p, spec, base = s.parameters, small.spec_for(s), small.base_spec
    assert spec.disturbance == (Pulse(magnitude=p["disturbance.magnitude"], start=p["disturbance.start"],
                                      duration=p["disturbance.duration"],
                                      joints=(small.joint_names.index(p["disturbance.joint"]),), n=3),)
    assert p["disturbance.joint"] in ("joint1", "joint2", "joint3")             # joints by name in records
    assert isinstance(spec.hydro.current, UniformCurrent)
    flow = spec.hydro.current.flow
    assert math.hypot(flow[0], flow[1]) == pytest.approx(p["current.speed"], rel=1e-12)
    assert flow[2] == 0.0
    assert math.degrees(math.atan2(flow[1], flow[0])) % 360 == pytest.approx(p["current.heading"], abs=1e-9)
    assert spec.hydro.coefficients.Cdn == pytest.approx(1.1 * p["uncertainty.Cdn"], rel=1e-15)
    np.testing.assert_allclose(spec.motors.L, [0.1 * f for f in p["uncertainty.motor_L"]], rtol=1e-15)
    assert list(spec.robot.mass_scale) == p["uncertainty.link_masses"]
    assert list(spec.simulation.initial_offset) == p["initial.offset"]
    assert spec.simulation.seed == s.seed
    assert set(s.plant_only) == {"robot.mass_scale", "hydro.coefficients.Cdn", "hydro.coefficients.Ca",
                                 "motors.R", "motors.L"}
    for name in ("uncertainty.link_masses", "uncertainty.motor_R"):
        assert len(p[name]) == 3 and all(0.8 <= f <= 1.2 for f in p[name])
    # what is not sampled is the base run's
    assert (spec.reference, spec.controllers, spec.simulation.dt) == (base.reference, base.controllers,
                                                                       base.simulation.dt)
    assert spec.robot.description == base.robot.description                 # the nominal robot stays


# ------------------------------------------------------------------------------ plant only
def test_model_uncertainty_reaches_the_plant_and_never_the_controllers():
    # NN with the "full" nominal model (rigid arm + water): built from the sample's scenario,
    # it would see the sampled drag and added-mass coefficients.
    c = Campaign(samples=1, seed=5, overrides={"simulation.duration": 0.3, "controllers.NN.nominal": "full"},
                 uncertainty={"link_masses": {"fixed": 1.5}, "Cdn": {"fixed": 3.0}, "Ca": {"fixed": 0.5},
                              "motor_R": {"fixed": 1.2}, "motor_L": {"fixed": 0.8}})
    rec = cm.run_sample(c, 0)
    assert rec["status"] == "ok"
    sample = c.spec_for(0)
    plant = build_plant(sample)
    nominal_plant = build_plant(c.base_spec)
    np.testing.assert_allclose(plant.arm.link_masses, 1.5 * nominal_plant.arm.link_masses, rtol=1e-15)
    np.testing.assert_allclose(plant.hydro.Cdn, 3.3, rtol=1e-15)
    np.testing.assert_allclose(plant.motors.R, 1.2, rtol=1e-15)
    np.testing.assert_allclose(plant.motors.L, 0.08, rtol=1e-15)
    # the record is the perturbed plant driven by the base run's (nominal) controllers
    runs = compare(plant, build_controllers(c.base_spec), build_reference(c.base_spec), **simulate_kwargs(sample))
    for label, res in runs.items():
        assert rec["controllers"][label] == run_metrics(res, None)
    # ... and not the controllers the perturbed run would build for itself
    coupled = run_spec(sample)
    assert run_metrics(coupled["NN"], None)["rmse_norm"] != rec["controllers"]["NN"]["rmse_norm"]
    # the uncertainty does act: the nominal plant gives other numbers
    nominal = run_metrics(run_spec(c.base_spec, controllers=["PD"])["PD"], None)
    assert nominal["rmse_norm"] != rec["controllers"]["PD"]["rmse_norm"]


def test_a_campaign_reads_the_urdf_once_per_process(monkeypatch, tmp_path):
    """Every sample's plant, the nominal controllers and the reference share one URDF load per description."""
    from uvms_pin.config import load_robot_cached
    from uvms_pin.model import robot as robot_module

    loads = []
    real = robot_module.load_robot

    def counting(*args, **kwargs):
        loads.append((args, tuple(sorted(kwargs))))
        return real(*args, **kwargs)

    monkeypatch.setattr(robot_module, "load_robot", counting)
    load_robot_cached.cache_clear()
    try:
        c = Campaign(**dict(SMALL, samples=3, overrides={"simulation.duration": 0.05},   # windows inside the run
                            disturbance=dict(SMALL["disturbance"], start={"uniform": [0.0, 0.02]},
                                             duration={"uniform": [0.01, 0.03]})))
        res = run_campaign(c, workers=1, out=tmp_path)
    finally:
        load_robot_cached.cache_clear()          # nothing of the counting loader stays cached
    assert res.summary["finished"] == 3 and all(r["status"] == "ok" for r in res.records)
    assert len(loads) == 1, loads                # the paper's arm: one description, one load for everything


# ------------------------------------------------------------------------------ executors
@pytest.mark.slow
def test_dask_cluster_and_process_pool_give_the_single_process_numbers(small, single, tmp_path):
    distributed = pytest.importorskip("distributed")
    reference = read_report(single.out)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address=None) as cluster:
        dask_run = run_campaign(small, scheduler=cluster.scheduler_address, out=tmp_path / "dask")
    pool_run = run_campaign(small, workers=2, out=tmp_path / "pool")
    for run in (dask_run, pool_run):
        assert run.summary == single.summary
        assert read_report(run.out) == reference             # byte for byte
        assert run.computed == list(range(6)) and run.missing == []
    # the work really was spread over several processes
    assert len({r["worker"] for r in dask_run.records}) == 2
    assert len({r["worker"] for r in pool_run.records}) == 2
    # each record carries the seed and parameters the campaign gives that index
    for rec in dask_run.records:
        s = small.sample(rec["index"])
        assert (rec["seed"], rec["parameters"]) == (s.seed, s.parameters)


def test_summary_statistics(small, single):
    summ = single.summary
    assert summ["finished"] == 6 and summ["missing"] == []
    for label in ("PD", "NN", "NN-NFTSM"):
        e = summ["controllers"][label]
        vals = [r["controllers"][label]["rmse_y"] * 1e3 for r in single.records]
        assert e["rmse_y_mm"]["median"] == float(np.median(vals))
        assert e["rmse_y_mm"]["p95"] == float(np.percentile(vals, 95))
        assert e["rmse_y_mm"]["worst"] == max(vals)
        norms = [r["controllers"][label]["rmse_norm"] * 1e3 for r in single.records]
        assert e["over_threshold"] == sum(n > 10.0 for n in norms)
        assert e["runs"] == 6 and e["complete"] == 6 and e["diverged"] == 0
    # the paper's ordering holds at the median
    med = {k: summ["controllers"][k]["rmse_norm_mm"]["median"] for k in ("PD", "NN", "NN-NFTSM")}
    assert med["NN-NFTSM"] < med["NN"] < med["PD"]
    text = (single.out / "summary.txt").read_text()
    assert "95th pct" in text and "NN-NFTSM" in text and "> 10 mm" in text


def _leaves(d, path=""):
    """Every leaf of a nested dict, by its dotted path."""
    if isinstance(d, dict):
        return {k: v for key, x in d.items() for k, v in _leaves(x, f"{path}{key}.").items()}
    return {path.rstrip("."): d}


def test_summary_equals_the_golden_summary(single):
    """summary.json of the small campaign is the one recorded before the refactoring, numbers to 1e-12."""
    want = _leaves(json.loads(GOLDEN_SUMMARY.read_text()))
    got = _leaves(json.loads((single.out / "summary.json").read_text()))
    want.pop("fingerprint"), got.pop("fingerprint")          # a hash of the base scenario's representation
    got = {k: v for k, v in got.items() if not k.startswith("provenance.")}   # versions and commit: not numbers
    assert sorted(got) == sorted(want)
    for key, value in want.items():
        if isinstance(value, float):
            assert got[key] == pytest.approx(value, rel=1e-12, abs=0.0), key
        else:
            assert got[key] == value, key


def test_report_files(small, single):
    out = single.out
    assert sorted(p.name for p in (out / "samples").iterdir()) == [f"{i:05d}.json" for i in range(6)]
    assert (out / "rmse_boxplot.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    lines = (out / "samples.csv").read_text().splitlines()
    header = lines[0].split(",")
    assert header[:3] == ["index", "seed", "status"]
    assert "uncertainty.link_masses[joint3]" in header and "NN-NFTSM.rmse_z_mm" in header
    assert len(lines) == 7
    row = dict(zip(header, lines[3].split(",")))
    rec = single.record(2)
    assert int(row["seed"]) == rec["seed"]
    assert float(row["disturbance.magnitude"]) == rec["parameters"]["disturbance.magnitude"]
    assert float(row["PD.rmse_x_mm"]) == rec["controllers"]["PD"]["rmse_x"] * 1e3
    assert json.loads((out / "failures.json").read_text())["failures"] == []
    assert json.loads((out / "campaign.json").read_text())["fingerprint"] == small.fingerprint


# ------------------------------------------------------------------------------ failures
def test_diverged_and_broken_samples_are_counted_and_named(tmp_path):
    c = Campaign(samples=6, seed=12, overrides={"simulation.duration": 0.3},
                 disturbance={"magnitude": {"choice": [100.0, 1e8]}, "start": 0.1, "duration": 0.1, "joint": 2},
                 uncertainty={"Cdn": {"choice": [1.0, -1.0]}})
    res = run_campaign(c, workers=1, out=tmp_path)
    huge = {s.index for s in c.samples() if s.parameters["disturbance.magnitude"] == 1e8}
    broken = {s.index for s in c.samples() if s.parameters["uncertainty.Cdn"] < 0}
    assert huge - broken and broken and huge | broken != set(range(6))   # the seed gives every case
    diverged = huge - broken
    listed = json.loads((tmp_path / "failures.json").read_text())["failures"]
    assert {f["index"] for f in listed} == huge | broken
    for f in listed:
        s = c.sample(f["index"])
        assert (f["seed"], f["parameters"]) == (s.seed, s.parameters)
        if f["index"] in broken:
            assert f["status"] == "error" and "Cdn" in f["message"]
        else:
            assert f["status"] == "failed"
            assert f["controllers"]["PD"]["status"] == "diverged"
            assert "diverged at t = " in f["controllers"]["PD"]["message"]
    for label in c.controllers:
        e = res.summary["controllers"][label]
        assert e["diverged"] == len(diverged) and e["errors"] == len(broken)
        assert e["complete"] == 6 - len(huge | broken)
        assert e["failed_share"] >= (len(huge | broken)) / 6
    csv_rows = (tmp_path / "samples.csv").read_text().splitlines()[1:]
    assert sum(",diverged," in r for r in csv_rows) == len(diverged)


# ------------------------------------------------------------------------------ resume
@pytest.mark.slow
def test_interrupted_campaign_resumes_with_only_the_missing_samples(small, single, tmp_path):
    out = tmp_path / "run"

    def stop_after_two(done, total, rec):
        if done == 2:
            raise KeyboardInterrupt

    with pytest.raises(CampaignInterrupted) as info:
        run_campaign(small, workers=1, out=out, progress=stop_after_two)
    assert info.value.result.computed == [0, 1] and info.value.result.missing == [2, 3, 4, 5]
    assert sorted(p.name for p in (out / "samples").iterdir()) == ["00000.json", "00001.json"]
    assert "MISSING samples (4)" in (out / "summary.txt").read_text()

    with pytest.raises(ParameterError, match="resume"):
        run_campaign(small, workers=1, out=out)                 # never overwrites silently
    again = run_campaign(small, workers=1, out=out, resume=True)
    assert again.computed == [2, 3, 4, 5]

    for i in (1, 4):
        (out / "samples" / f"{i:05d}.json").unlink()
    (out / "samples" / "00003.json").write_text("{ truncated")  # a damaged file is named, never overwritten
    with pytest.raises(CampaignError, match=r"00003\.json, line 1, column 3: not valid JSON .* delete it"):
        run_campaign(small, workers=2, out=out, resume=True)
    (out / "samples" / "00003.json").unlink()                   # deleted as told: computed again
    third = run_campaign(small, workers=2, out=out, resume=True)
    assert third.computed == [1, 3, 4]
    assert read_report(out) == read_report(single.out)

    nothing = run_campaign(small, workers=1, out=out, resume=True)
    assert nothing.computed == [] and nothing.summary == single.summary

    other = Campaign(**dict(SMALL, seed=1))
    with pytest.raises(ParameterError, match="another campaign"):
        run_campaign(other, workers=1, out=out, resume=True)


# ------------------------------------------------------------------------------ files and command line
def test_example_campaign_file():
    c = Campaign.from_toml(EXAMPLE)
    assert c.name == "paper_robustness" and c.n_samples == 200 and c.controllers == ("PD", "NN", "NN-NFTSM")
    dims = {p: d for p, d, _ in c.dimensions}
    assert dims["disturbance.magnitude"] == Uniform(50.0, 400.0)
    assert dims["disturbance.joint"] == Choice(("joint1", "joint2", "joint3"))
    assert dims["uncertainty.link_masses"] == Uniform(0.8, 1.2)
    assert dims["uncertainty.Cdn"] == Uniform(0.7, 1.3)
    assert dims["uncertainty.motor_L"] == Uniform(0.9, 1.1)
    assert dims["initial.offset"] == Uniform(-0.02, 0.02)
    # the document written back gives the same campaign
    back = Campaign.from_dict(c.to_dict())
    assert back.fingerprint == c.fingerprint and back.sample(17) == c.sample(17)
    changed = Campaign.from_toml(EXAMPLE, set=["campaign.seed=3", "scenario.simulation.duration=2.5",
                                               "disturbance.start={uniform = [0.5, 1.5]}"], samples=4)
    assert changed.seed == 3 and changed.n_samples == 4
    assert changed.base_spec.duration == 2.5
    assert all(0.5 <= s.parameters["disturbance.start"] < 1.5 for s in changed.samples())
    assert changed.fingerprint != c.fingerprint


@pytest.mark.parametrize("kwargs, match", [
    (dict(disturbance={"magnitude": 1.0, "start": 0.1}), "duration"),
    (dict(disturbance={"magnitude": 1.0, "start": 0.1, "duration": 0.1, "joint": 3}), "not a joint of the arm"),
    (dict(disturbance={"magnitude": 1.0, "start": 0.1, "duration": 0.1, "joint": "joint4"}), "'joint3'"),
    (dict(disturbance={"magnitude": 1.0, "start": 0.1, "duration": 0.1, "joint": {"uniform": [1, 3]}}), "choice"),
    (dict(uncertainty={"mass": 20}), "unknown keys"),
    (dict(uncertainty={"link_masses": [10, 20]}), "per joint"),
    (dict(controllers=["PID"]), "not in the base scenario"),
    (dict(current={"speed": [0.1, 0.2]}), "current.speed must be a number"),
    (dict(initial={"offset": {"choice": [0.0, "x"]}}), "initial.offset must be a number"),
    (dict(samples=0), "samples"),
    (dict(overrides={"simulation.durtion": 1.0}), "simulation.duration"),
])
def test_bad_campaigns_are_rejected_with_a_reason(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        Campaign(**kwargs)


def test_campaign_files_name_the_joints():
    doc = {"disturbance": {"magnitude": 1.0, "start": 0.1, "duration": 0.1, "joint": {"choice": [1, 2]}}}
    with pytest.raises(ParameterError, match=r'name the joints, e.g. joint = \{ choice = \["joint1"'):
        Campaign.from_dict(doc)
    doc["disturbance"]["joint"] = {"choice": ["joint1", "joint2"]}
    named = Campaign.from_dict(doc)
    assert named.fingerprint == Campaign(**doc, samples=100).fingerprint
    assert named.fingerprint == Campaign(disturbance=dict(doc["disturbance"], joint={"choice": [0, 1]})).fingerprint


def test_campaign_command(tmp_path, capsys):
    settings = ["--set", "scenario.simulation.duration=0.2", "--set", "disturbance.start={uniform = [0.05, 0.1]}",
                "--set", "disturbance.duration={uniform = [0.05, 0.1]}"]     # the window inside the 0.2 s run
    base = ["campaign", str(EXAMPLE), "--workers", "1", "--quiet", "--out", str(tmp_path)] + settings
    assert cli.main(base + ["--samples", "2"]) == 0
    printed = capsys.readouterr().out
    assert printed == (tmp_path / "summary.txt").read_text()
    assert "paper_robustness" in printed and "2 of 2 samples" in printed
    stamp = (tmp_path / "samples" / "00001.json").stat().st_mtime_ns
    assert cli.main(base + ["--samples", "3", "--resume"]) == 0
    assert (tmp_path / "samples" / "00001.json").stat().st_mtime_ns == stamp
    assert "3 of 3 samples" in (tmp_path / "summary.txt").read_text()
    assert cli.main(["campaign", str(EXAMPLE), "--workers", "1", "--quiet", "--out", str(tmp_path / "x"),
                     "--set", "campaign.seeds=3", "--samples", "2"]) == 2
    assert "unknown keys ['seeds']" in capsys.readouterr().err


def test_dask_is_an_optional_dependency(small, monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)
    with pytest.raises(OptionalDependencyError, match=r"pip install 'uvms-pin\[dask\]'"):
        run_campaign(small, scheduler="tcp://127.0.0.1:8786")
