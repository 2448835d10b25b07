"""The Meshcat viewer without a browser: frames, transforms, commands sent, HTML payload, server binding."""

from __future__ import annotations

import base64
import importlib
import json
import os
import re
import sys
import types
import webbrowser

import numpy as np
import pinocchio as pin
import pytest

from uvms_pin.errors import OptionalDependencyError, ParameterError, StateError
from uvms_pin.model.robot import load_arm

from _browser import DISTURBANCE_T

viz = importlib.import_module("uvms_pin.viz")


def fk(arm, q):
    """oMi (4, 4) of every joint from a fresh Pinocchio Data: the reference the viewer must match."""
    data = arm.model.createData()
    pin.forwardKinematics(arm.model, data, np.asarray(q, float))
    return [data.oMi[j].homogeneous for j in range(1, arm.model.njoints)]


def needs_meshcat():
    return pytest.importorskip("meshcat")


# -- optional dependency --------------------------------------------------------
def test_import_without_meshcat_raises_only_when_a_viewer_is_made(monkeypatch, tmp_path, runs, arm):
    for name in [m for m in sys.modules if m == "meshcat" or m.startswith("meshcat.")]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "meshcat", None)  # "import meshcat" now raises ImportError
    for name in [m for m in sys.modules if m == "uvms_pin.viz" or m.startswith("uvms_pin.viz.")]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.delattr(sys.modules["uvms_pin"], "viz", raising=False)
    fresh = importlib.import_module("uvms_pin.viz")   # importing works without meshcat
    frames = fresh.replay_frames(runs[0])            # so does everything that is plain numpy
    assert np.array_equal(frames.q, runs[0].q)
    replay = fresh.Replay(runs, arm, fps=30)
    with pytest.raises(OptionalDependencyError, match=re.escape("pip install 'uvms-pin[viz]'")):
        fresh.MeshcatViewer(open_browser=False)
    with pytest.raises(OptionalDependencyError, match="meshcat"):
        fresh.html_animation(replay)
    with pytest.raises(ImportError):                 # it is an ImportError too
        fresh.export_html(tmp_path / "x.html", replay)
    assert not (tmp_path / "x.html").exists()


# -- frames ---------------------------------------------------------------------
def test_native_rate_replays_every_sample_exactly(runs):
    res = runs[0]
    f = viz.replay_frames(res)
    assert np.array_equal(f.index, np.arange(res.t.size))
    assert np.array_equal(f.q, res.q)          # bit for bit: no interpolation
    assert np.array_equal(f.t, res.t)
    assert np.allclose(f.t_play, res.t - res.t[0], atol=0, rtol=0)
    f2 = viz.replay_frames(res, speed=0.25)
    assert np.array_equal(f2.q, res.q)
    assert np.allclose(f2.t_play, (res.t - res.t[0]) / 0.25, rtol=1e-15, atol=1e-15)


@pytest.mark.parametrize("speed, fps", [(1.0, 30.0), (0.5, 24.0), (3.0, 60.0), (1.0, 1000.0)])
def test_resampling_takes_the_nearest_recorded_sample(speed, fps):
    rng = np.random.default_rng(4)
    t = np.cumsum(rng.uniform(0.002, 0.02, 400))      # uneven steps
    q = rng.normal(size=(400, 3))
    res = types.SimpleNamespace(t=t, q=q, controller="x")
    f = viz.replay_frames(res, speed=speed, fps=fps)
    uniform = f.t_play[: int(np.floor((t[-1] - t[0]) / speed * fps + 1e-9)) + 1]
    assert np.allclose(np.diff(uniform), 1.0 / fps, rtol=0, atol=1e-12)
    targets = t[0] + f.t_play * speed
    dist = np.abs(t[f.index] - targets)
    best = np.min(np.abs(t[None, :] - targets[:, None]), axis=1)
    assert np.all(dist <= best + 1e-15)                # nearest sample
    assert np.array_equal(f.q, q[f.index])              # a recorded row, never a blend
    assert f.index[0] == 0 and f.index[-1] == t.size - 1
    assert np.all(np.diff(f.index) >= 0)


def test_bad_runs_and_options_are_rejected(arm, runs):
    res = runs[0]
    with pytest.raises(ParameterError):
        viz.replay_frames(res, speed=0.0)
    with pytest.raises(ParameterError):
        viz.replay_frames(res, fps=-30)
    with pytest.raises(StateError, match="strictly increasing"):
        viz.replay_frames(types.SimpleNamespace(t=res.t[::-1], q=res.q))
    q = res.q.copy()
    q[50, 1] = np.nan
    with pytest.raises(StateError, match="non-finite"):
        viz.replay_frames(types.SimpleNamespace(t=res.t, q=q))
    with pytest.raises(StateError, match="3 joints"):
        viz.Replay(types.SimpleNamespace(t=res.t, q=res.q[:, :2], controller="PD"), arm)
    with pytest.raises(StateError, match="no attribute 'q'"):
        viz.replay_frames(types.SimpleNamespace(t=res.t))


# -- transforms -----------------------------------------------------------------
def test_transforms_of_each_frame_are_the_forward_kinematics(arm, runs):
    replay = viz.Replay(runs, arm)                      # native rate
    assert len(replay) == runs[0].t.size
    links = [re.sub(r"[^A-Za-z0-9_.\-]+", "_", n) for n in arm.link_names]
    for k in range(0, len(replay), 7):
        T = replay.transforms(k)
        for r, res in enumerate(runs):
            assert replay.sample(r, k) == k
            ref = fk(arm, res.q[k])
            for j, name in enumerate(links):
                assert np.abs(T[f"uvms/{res.controller}/arm/{name}"] - ref[j]).max() <= 1e-12
            assert np.abs(T[f"uvms/{res.controller}/target"][:3, 3] - res.p_d[k]).max() == 0.0


def test_play_sends_every_frame_exactly(arm, runs):
    needs_meshcat()
    rec = viz.CommandRecorder()
    viewer = viz.MeshcatViewer(window=rec)
    replay = viewer.play(runs, arm=arm, fps=None, realtime=False)
    n = runs[0].t.size
    sent = {}
    for c in rec.commands:
        if c["type"] == "set_transform":
            sent.setdefault(c["path"], []).append(np.array(c["matrix"], float).reshape(4, 4).T)
    for r, res in enumerate(runs):
        for j, name in enumerate(arm.link_names):
            frames = sent[f"/meshcat/uvms/{res.controller}/arm/{name}"]
            assert len(frames) == n + 1                 # frame 0 when drawn, then every frame in order
            err = max(np.abs(frames[1 + k] - fk(arm, res.q[k])[j]).max() for k in range(n))
            assert err <= 1e-12
    assert len(replay) == n


def test_resampled_play_sends_the_nearest_samples(arm, runs):
    needs_meshcat()
    rec = viz.CommandRecorder()
    replay = viz.MeshcatViewer(window=rec).play(runs[:1], arm=arm, speed=0.5, fps=25, realtime=False)
    path = f"/meshcat/uvms/PD/arm/{arm.link_names[-1]}"
    mats = [np.array(c["matrix"]).reshape(4, 4).T for c in rec.commands
            if c["type"] == "set_transform" and c["path"] == path][1:]
    assert len(mats) == len(replay)
    for g, M in enumerate(mats):
        k = replay.sample(0, g)
        assert np.abs(M - fk(arm, runs[0].q[k])[-1]).max() <= 1e-12


def test_urdf_cylinders_are_turned_onto_meshcat_y(arm, runs):
    needs_meshcat()
    rec = viz.CommandRecorder()
    import meshcat

    viz.Replay(runs[:1], arm, link_radius_min=0.0).draw(meshcat.Visualizer(window=rec))
    objs = {c["path"]: c for c in rec.commands if c["type"] == "set_object"}
    tfs = {c["path"]: np.array(c["matrix"]).reshape(4, 4).T for c in rec.commands if c["type"] == "set_transform"}
    for cyl, name in zip(arm.cylinders, arm.link_names):
        path = f"/meshcat/uvms/PD/arm/{name}/visual0"
        geom = objs[path]["object"]["geometries"][0]
        assert geom["type"] == "CylinderGeometry"
        assert geom["height"] == cyl.length and geom["radiusTop"] == cyl.diameter / 2
        M = tfs[path]
        assert np.allclose(M[:3, 1], cyl.axis, atol=1e-12)      # meshcat's axis (y) on the URDF axis
        assert np.allclose(M[:3, 3], cyl.center, atol=1e-12)


def test_radius_floor_only_thickens(arm, runs):
    needs_meshcat()
    import meshcat

    rec = viz.CommandRecorder()
    viz.Replay(runs[:1], arm, link_radius_min=0.05).draw(meshcat.Visualizer(window=rec))
    radii = [c["object"]["geometries"][0]["radiusTop"] for c in rec.commands
             if c["type"] == "set_object" and c["path"].endswith("visual0")]
    assert radii == [0.05] * arm.n


def test_runs_are_side_by_side_without_overlap(arm, runs):
    replay = viz.Replay(runs, arm, fps=30)
    assert np.allclose(replay.offsets[:, [0, 2]], 0.0)
    assert np.all(np.diff(replay.offsets[:, 1]) > 0)
    spans = []
    for r in range(len(runs)):
        y = np.concatenate([replay.arm_points(r)[:, 1], replay.vehicle_corners()[:, 1]]) + replay.offsets[r, 1]
        spans.append((y.min(), y.max()))
    for (lo0, hi0), (lo1, hi1) in zip(spans, spans[1:]):
        assert hi0 < lo1                              # the next run starts where this one ends
    assert replay.colors == tuple(viz.CONTROLLER_COLORS[c] for c in ("PD", "NN", "NN-NFTSM"))


def test_controller_colours():
    assert viz.controller_color("PD") == viz.CONTROLLER_COLORS["PD"]
    assert viz.controller_color("nn_nftsm") == viz.controller_color("NN-NFTSM") == viz.CONTROLLER_COLORS["NN-NFTSM"]
    assert viz.controller_color("nn") == viz.CONTROLLER_COLORS["NN"]
    others = {viz.controller_color("mystery", i) for i in range(3)}
    assert len(others) == 3 and not others & set(viz.CONTROLLER_COLORS.values())


# -- the exported page ------------------------------------------------------------
def page_data(text: str) -> dict:
    m = re.search(r'<script id="uvms-data" type="application/json">(.*?)</script>', text, re.S)
    return json.loads(m.group(1))


def test_html_embeds_the_exact_animation_and_no_external_resource(tmp_path, arm, runs):
    needs_meshcat()
    import umsgpack

    replay = viz.Replay(runs, arm, fps=30, events={"200 N disturbance": DISTURBANCE_T})
    path = viz.export_html(tmp_path / "cmp.html", replay)
    text = path.read_text(encoding="utf-8")
    assert not re.search(r"<script[^>]+src=|<link[^>]+href=|<img[^>]+src=", text)   # all inline
    assert "MeshCat" in text and "WebGLRenderer" in text                           # viewer + three.js
    data = page_data(text)
    cmds = [umsgpack.unpackb(base64.b64decode(c)) for c in data["commands"]]
    anim = [c for c in cmds if c["type"] == "set_animation"]
    assert len(anim) == 1
    assert anim[0] == replay.animation_command(time_scale=1.0, play=True)
    assert data["events"] == [{"name": "200 N disturbance", "t": DISTURBANCE_T}]
    assert np.array_equal(data["times"], replay.anim_times())


def test_animation_keys_are_the_forward_kinematics_of_recorded_samples(arm, runs):
    replay = viz.Replay(runs, arm, speed=0.5, fps=20)
    cmd = replay.animation_command()
    assert cmd["options"]["loopMode"] == 2201 and cmd["options"]["repetitions"] == float("inf")
    by_path = {a["path"]: a["clip"] for a in cmd["animations"]}
    times = replay.anim_times()
    assert np.allclose(times, replay.t_play * 0.5)
    for r, res in enumerate(runs):
        for j, name in enumerate(arm.link_names):
            clip = by_path[f"/meshcat/uvms/{res.controller}/arm/{name}"]
            pos, quat = clip["tracks"]
            assert pos["interpolation"] == quat["interpolation"] == 2300   # discrete: no blending
            assert np.array_equal(pos["times"], times)
            P = np.reshape(pos["values"], (-1, 3))
            Q = np.reshape(quat["values"], (-1, 4))
            for g in range(len(replay)):
                ref = fk(arm, res.q[replay.sample(r, g)])[j]
                R = pin.Quaternion(Q[g, 3], Q[g, 0], Q[g, 1], Q[g, 2]).toRotationMatrix()
                assert np.abs(P[g] - ref[:3, 3]).max() <= 1e-12
                assert np.abs(R - ref[:3, :3]).max() <= 1e-12
            assert clip["duration"] > times[-1]       # the last frame is held before looping


def test_single_unknown_run_keeps_urdf_colours(arm, runs):
    one = types.SimpleNamespace(t=runs[0].t, q=runs[0].q, controller="baseline")
    replay = viz.Replay(one, arm)
    assert replay.colors == (None,) and replay.errors() is None and replay.references == (None,)
    assert viz.Replay(one, arm, colors="#ff00ff").colors == (0xFF00FF,)
    assert viz.Replay(one, arm, colors={"baseline": (1.0, 0.0, 1.0)}).colors == (0xFF00FF,)


def test_errors_measure_tip_against_desired(arm, runs):
    replay = viz.Replay(runs, arm)
    e = replay.errors()
    for r, res in enumerate(runs):
        assert np.allclose(e[r], np.linalg.norm(res.p - res.p_d, axis=1), atol=1e-12)
    before = runs[0].t < DISTURBANCE_T
    assert e[0][before].max() < 1e-12 and e[0][~before].max() > e[2][~before].max() > 0


# -- live viewer ------------------------------------------------------------------
def test_no_browser_is_opened_without_a_display(monkeypatch):
    for var in ("DISPLAY", "WAYLAND_DISPLAY", "BROWSER"):
        monkeypatch.delenv(var, raising=False)
    monkeypatch.setattr(sys, "platform", "linux")
    assert viz.live.can_open_browser() is False
    monkeypatch.setenv("DISPLAY", ":0")
    monkeypatch.setattr(webbrowser, "get", lambda *a: (_ for _ in ()).throw(webbrowser.Error("none")))
    assert viz.live.can_open_browser() is False


def listening_addresses(port: int) -> set:
    """Local addresses of sockets listening (TCP state 0A) on ``port``, from /proc/net/tcp{,6}."""
    out = set()
    for name in ("/proc/net/tcp", "/proc/net/tcp6"):
        try:
            lines = open(name).read().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            local, state = line.split()[1], line.split()[3]
            addr, p = local.split(":")
            if int(p, 16) == port and state == "0A":
                out.add(addr)
    return out


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc/net/tcp")
def test_live_server_listens_on_loopback_only_and_opens_no_browser(monkeypatch, capsys):
    needs_meshcat()
    for var in ("DISPLAY", "WAYLAND_DISPLAY", "BROWSER"):
        monkeypatch.delenv(var, raising=False)
    opened = []
    monkeypatch.setattr(webbrowser, "open", lambda *a, **k: opened.append(a))
    with viz.MeshcatViewer() as viewer:
        assert opened == []                                     # headless: no browser attempt
        assert capsys.readouterr().out.strip() == f"Meshcat viewer: {viewer.url}"
        m = re.fullmatch(r"http://127\.0\.0\.1:(\d+)/static/", viewer.url)
        assert m, viewer.url
        web = listening_addresses(int(m.group(1)))
        zmq_port = int(viewer.vis.window.zmq_url.rsplit(":", 1)[1])
        assert viewer.vis.window.zmq_url.startswith("tcp://127.0.0.1:")
        assert web == {"0100007F"}                              # 127.0.0.1, nothing else
        assert listening_addresses(zmq_port) == {"0100007F"}
        assert viewer.clients() == 0
        assert viewer.wait_for_browser(0.2) is False
        proc = viewer.server_process
        assert proc.args[-2:] == ["-m", "uvms_pin.viz.server"]        # a module of the package, no code string
    assert proc.poll() is not None                              # close() stopped the server


def test_play_comparison_plays_then_hands_over_the_animation(arm, runs, capsys):
    needs_meshcat()
    rec = viz.CommandRecorder()
    viewer = viz.MeshcatViewer(window=rec)
    out = viz.play_comparison(runs, arm=arm, speed=20.0, fps=30, events={"200 N disturbance": DISTURBANCE_T},
                              viewer=viewer)
    assert out is viewer
    assert "t = 1.70 s: 200 N disturbance" in capsys.readouterr().out
    assert rec.commands[-1]["type"] == "set_animation"
    paths = {a["path"] for a in rec.commands[-1]["animations"]}
    assert {f"/meshcat/uvms/{c}/arm/{arm.link_names[0]}" for c in ("PD", "NN", "NN-NFTSM")} <= paths


def test_arm_without_visuals_is_drawn_from_its_cylinders(tmp_path, runs):
    needs_meshcat()
    import meshcat

    from uvms_pin.model.robot import default_urdf_path

    xml = re.sub(r"<visual>.*?</visual>", "", default_urdf_path().read_text(), flags=re.S)
    (tmp_path / "novis.urdf").write_text(xml)
    arm2 = load_arm(tmp_path / "novis.urdf")
    rec = viz.CommandRecorder()
    viz.Replay(runs[:1], arm2).draw(meshcat.Visualizer(window=rec))
    cyl = [c for c in rec.commands if c["type"] == "set_object" and "/visual" in c["path"]]
    assert len(cyl) == arm2.n
    # each cylinder on the node of its own link, as long and thick as the hydrodynamic body
    assert [c["path"] for c in cyl] == [f"/meshcat/uvms/PD/arm/{c.link}/visual0" for c in arm2.cylinders]
    assert [c["object"]["geometries"][0]["height"] for c in cyl] == [c.length for c in arm2.cylinders]


def test_saved_results_are_loaded_by_path(monkeypatch, tmp_path, arm, runs):
    saved = {}

    class Results:  # stand-in for uvms_pin.sim.results.Results until it lands
        @classmethod
        def load(cls, path):
            return saved[str(path)]

    monkeypatch.setitem(sys.modules, "uvms_pin.sim.results", types.SimpleNamespace(Results=Results))
    for res in runs:
        saved[str(tmp_path / f"{res.controller}.npz")] = res
    replay = viz.Replay([tmp_path / "PD.npz", str(tmp_path / "NN.npz")], arm)
    assert replay.labels == ("PD", "NN") and replay.runs[1] is runs[1]
    assert viz.Replay(tmp_path / "NN-NFTSM.npz", arm).runs == (runs[2],)


def test_a_new_play_removes_the_animation_given_to_the_browser(arm, runs):
    needs_meshcat()
    rec = viz.CommandRecorder()
    viewer = viz.MeshcatViewer(window=rec)
    replay = viewer.play(runs[:1], arm=arm, speed=50.0, fps=10)
    viewer.load_animation(replay)
    n = len(rec.commands)
    viewer.play(replay, realtime=False)
    anims = [c for c in rec.commands[n:] if c["type"] == "set_animation"]
    assert len(anims) == 1 and anims[0]["animations"] == []
    assert rec.commands.index(anims[0], n) < min(i for i, c in enumerate(rec.commands) if i >= n
                                                 and c["type"] == "set_transform")


# -- page assets: package data read with importlib.resources ---------------------------
def test_page_assets_are_package_data_found_by_importlib_resources():
    from importlib import resources

    from uvms_pin.viz import html

    folder = resources.files("uvms_pin.viz").joinpath("assets")
    on_disk = sorted(p.name for p in folder.iterdir() if p.is_file())
    assert on_disk == sorted(html.ASSETS)                     # every asset is used, every used one exists
    for name in html.ASSETS:
        assert html.asset_text(name) == folder.joinpath(name).read_text(encoding="utf-8") != ""
    assert html.asset_text("page.html").count("%%") == 2 * 6   # TITLE (twice), STYLE, DATA, MESHCAT_JS, REPLAY_JS
    with pytest.raises(KeyError, match="page asset"):
        html.asset_text("missing.js")


def test_an_installed_copy_finds_its_page_assets(tmp_path):
    """Build the package as a wheel would hold it (setuptools build_py) and read the assets from that copy."""
    import shutil
    import subprocess
    from pathlib import Path

    pytest.importorskip("setuptools")
    root = Path(viz.__file__).resolve().parents[2]
    if not (root / "pyproject.toml").is_file():
        pytest.skip("not a source checkout")
    tomllib = pytest.importorskip("tomllib")
    project = tomllib.loads((root / "pyproject.toml").read_text(encoding="utf-8"))
    listed = set(project["tool"]["setuptools"]["packages"])
    assert {"uvms_pin.viz", "uvms_pin.viz.assets"} <= listed
    on_disk = {".".join(p.parent.relative_to(root).parts) for p in (root / "uvms_pin").rglob("__init__.py")}
    assert on_disk <= listed, f"packages missing from pyproject.toml: {sorted(on_disk - listed)}"
    src = tmp_path / "src"                     # what an sdist holds: the package folders and the metadata files
    skip = shutil.ignore_patterns("__pycache__", "*.pyc", "*.egg-info")
    for name in {"uvms_pin", *project["tool"]["setuptools"].get("package-dir", {}).values()}:
        shutil.copytree(root / name, src / name, ignore=skip)
    for name in ("pyproject.toml", project["project"]["readme"]):
        shutil.copy(root / name, src / name)
    out = tmp_path / "site"
    subprocess.run([sys.executable, "-c", "import setuptools; setuptools.setup()", "-q", "build_py", "-d", str(out)],
                   cwd=src, check=True, capture_output=True)
    assert sorted(p.name for p in (out / "uvms_pin" / "viz" / "assets").iterdir()) == sorted(viz.html.ASSETS)
    probe = ("import uvms_pin.viz.html as h, sys; "
             "sys.stdout.write(h.__file__ + '|' + '|'.join(str(len(h.asset_text(a))) for a in h.ASSETS))")
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["PYTHONPATH"] = str(out)
    res = subprocess.run([sys.executable, "-c", probe], cwd=tmp_path, env=env, check=True, capture_output=True,
                         text=True)
    where, *sizes = res.stdout.split("|")
    assert Path(where).resolve().is_relative_to(out.resolve())
    assert [int(s) for s in sizes] == [len(viz.html.asset_text(a)) for a in viz.html.ASSETS]


def test_exported_page_contains_the_assets(tmp_path, arm, runs):
    needs_meshcat()
    from uvms_pin.viz import html

    text = viz.export_html(tmp_path / "cmp.html", runs, arm=arm, title="a <b> & c").read_text(encoding="utf-8")
    assert html.asset_text("replay.js") in text and html.asset_text("replay.css") in text
    for line in html.asset_text("page.html").splitlines():
        if "%%" not in line:
            assert line in text                                # the page's skeleton, as shipped
    assert "%%" not in text.replace(html.asset_text("replay.js"), "")  # every placeholder filled
    assert text.count("<title>a &lt;b&gt; &amp; c</title>") == 1


# -- robots other than a serial arm: a tree with a continuous joint ----------------
INERTIAL = ('<inertial><mass value="1"/>'
            '<inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>')
TREE_URDF = """<robot name="tree">
  <link name="base"/>
  <link name="l1">INERTIAL</link>
  <link name="l2">INERTIAL</link>
  <link name="l3">INERTIAL</link>
  <link name="l4">INERTIAL%s</link>
  <link name="tip"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><origin xyz="0 0 0.1"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="10" velocity="5"/></joint>
  <joint name="j2" type="continuous"><parent link="l1"/><child link="l2"/><origin xyz="0 0.1 0.3"/>
    <axis xyz="0 1 0"/></joint>
  <joint name="j3" type="revolute"><parent link="l2"/><child link="l3"/><origin xyz="0.3 0 0"/>
    <axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="10" velocity="5"/></joint>
  <joint name="j4" type="revolute"><parent link="l1"/><child link="l4"/><origin xyz="0 -0.1 0.3"/>
    <axis xyz="1 0 0"/><limit lower="-3" upper="3" effort="10" velocity="5"/></joint>
  <joint name="tip_joint" type="fixed"><parent link="l3"/><child link="tip"/><origin xyz="0.2 0 0"/></joint>
</robot>"""
BOX = '<visual><origin xyz="0 0 0.1"/><geometry><box size="0.05 0.05 0.2"/></geometry></visual>'


def tree_robot(visual: str = ""):
    """A duck-typed robot (what the viewer reads of a RobotModel): a tree, j2 continuous (nq = 5, nv = 4)."""
    xml = TREE_URDF.replace("INERTIAL", INERTIAL) % visual
    model = pin.buildModelFromXML(xml)
    return types.SimpleNamespace(model=model, ee_frame="tip", urdf_path=None, urdf_xml=xml, cylinders=())


def tree_run(model, n_samples: int = 40):
    rng = np.random.default_rng(7)
    # valid configurations (unit cos/sin for the continuous joint): the neutral one moved along the tangent
    q = np.array([pin.integrate(model, pin.neutral(model), dq) for dq in rng.uniform(-1.5, 1.5, (n_samples, model.nv))])
    return types.SimpleNamespace(t=np.arange(n_samples) * 0.05, q=q, controller="NN")


def test_a_tree_with_a_continuous_joint_replays_its_forward_kinematics():
    robot = tree_robot()
    model = robot.model
    assert (model.nq, model.nv, list(model.parents)) == (5, 4, [0, 0, 1, 2, 1])
    run = tree_run(model)
    assert np.allclose(run.q[:, 1] ** 2 + run.q[:, 2] ** 2, 1.0, atol=1e-12)   # j2 as (cos, sin)
    replay = viz.Replay([run], robot)
    assert replay.scene.node_names == ("l1", "l2", "l3", "l4")      # each joint's child link
    for g in range(0, len(replay), 5):
        T = replay.transforms(g)
        for j, name in enumerate(replay.scene.node_names):
            assert np.abs(T[f"uvms/NN/arm/{name}"] - fk(robot, run.q[g])[j]).max() <= 1e-12
    data = model.createData()
    pin.framesForwardKinematics(model, data, run.q[3])
    tip = data.oMf[model.getFrameId("tip")].translation
    assert np.abs(replay.ee[0][3] - tip).max() <= 1e-12
    with pytest.raises(StateError, match=r"nq = 5 \(4 joints\)"):
        viz.Replay(types.SimpleNamespace(t=run.t, q=run.q[:, :4], controller="NN"), robot)


def test_a_robot_without_visuals_or_cylinders_is_drawn_as_a_skeleton_of_its_tree():
    needs_meshcat()
    import meshcat

    robot = tree_robot()
    model = robot.model
    shapes = viz.scene.visual_shapes(robot)
    assert len(shapes) == model.njoints - 1 + 1                     # one rod per joint, one to the tip
    for j, s in zip(range(1, model.njoints), shapes):
        t = model.jointPlacements[j].translation
        assert s.joint == model.parents[j] and s.kind == "cylinder"
        assert s.size[1] == pytest.approx(np.linalg.norm(t), abs=1e-12)
        assert np.allclose(s.jMg[:3, 3], t / 2, atol=1e-12) and np.allclose(s.jMg[:3, 2], t / np.linalg.norm(t))
    assert shapes[-1].joint == model.getJointId("j3") and shapes[-1].size[1] == pytest.approx(0.2)
    rec = viz.CommandRecorder()
    viz.Replay([tree_run(model)], robot).draw(meshcat.Visualizer(window=rec))
    drawn = sorted(c["path"] for c in rec.commands if c["type"] == "set_object" and "/visual" in c["path"])
    # j1 on the base; j2 and the branch j4 on l1; j3 on l2; the tip on l3
    assert drawn == ["/meshcat/uvms/NN/arm/" + p for p in
                     ("base/visual0", "l1/visual0", "l1/visual1", "l2/visual0", "l3/visual0")]


def test_urdf_visuals_of_a_branch_ride_on_their_own_joint():
    robot = tree_robot(BOX)
    shapes = viz.scene.visual_shapes(robot)
    assert [(s.joint, s.kind) for s in shapes] == [(robot.model.getJointId("j4"), "box")]
    assert np.allclose(shapes[0].size, (0.05, 0.05, 0.2)) and np.allclose(shapes[0].jMg[:3, 3], (0, 0, 0.1))


def test_public_names_document_every_parameter():
    """Each public function and class of the viewer, the palette and the figures documents all its arguments."""
    import inspect

    from uvms_pin import palette, plotting

    checked = 0
    for mod in (viz, viz.scene, viz.frames, viz.html, viz.live, viz.vehicle, palette, plotting):
        for name in mod.__all__:
            obj = getattr(mod, name)
            if not callable(obj):
                continue
            doc = inspect.getdoc(obj) or ""
            assert doc, f"{mod.__name__}.{name} has no docstring"
            target = obj.__init__ if inspect.isclass(obj) else obj
            try:
                params = [p for p in inspect.signature(target).parameters if p not in ("self", "args", "kwargs")]
            except (TypeError, ValueError):
                continue
            if len(params) > 1 or "Parameters" in doc:
                missing = [p for p in params if not re.search(rf"^\s*(\w+, )*{p}\b.*(:|$)", doc, re.M)]
                assert missing == [], (f"{mod.__name__}.{name}", missing)
            checked += 1
    assert checked >= 25
