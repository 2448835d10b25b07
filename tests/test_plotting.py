"""The paper figures: one colour per controller shared with the viewer, every axis with its unit."""

from __future__ import annotations

import re
import types

import numpy as np
import pytest
from matplotlib.colors import to_hex

from uvms_pin import palette, plotting
from uvms_pin.errors import ParameterError
from uvms_pin.control import NFTSMController, NNController, PDController
from uvms_pin.paper import paper_plant, paper_reference
from uvms_pin.sim.results import Results
from uvms_pin.sim.simulate import compare
from uvms_pin.viz import Replay

#: The labels of the figures: the paper's three controllers and one the palette does not know.
LABELS = ("PD", "NN", "NN-NFTSM", "baseline")


@pytest.fixture(scope="module")
def comparison():
    """Four short runs (0.1 s): PD, NN, NN-NFTSM and the PD run again under an unknown label."""
    plant = paper_plant()
    runs = compare(plant, [PDController(), NNController(), NFTSMController()], paper_reference(plant.arm.copy()),
                   duration=0.1)
    return plant.arm, dict(zip(LABELS, [runs["PD"], runs["NN"], runs["NN-NFTSM"], runs["PD"]]))


def summary(fig):
    """``[(ylabel, xlabel, zlabel, {label: colour}), ...]`` of each axes of a figure."""
    axes = []
    for ax in fig.axes:
        lines = {ln.get_label(): to_hex(ln.get_color()) for ln in ax.get_lines()}
        lines.update({p.get_label(): to_hex(p.patches[0].get_facecolor()) for p in ax.containers})
        zlabel = ax.get_zlabel() if hasattr(ax, "get_zlabel") else ""
        axes.append((ax.get_ylabel(), ax.get_xlabel(), zlabel, lines))
    return axes


@pytest.fixture(scope="module")
def drawn(comparison):
    """Every figure paper_figures draws, as {file name without suffix: Figure}."""
    _, results = comparison
    return {stem: draw(results) for stem, draw in plotting.FIGURE_FILES.items()}


@pytest.fixture(scope="module")
def figures(drawn, comparison, tmp_path_factory):
    """The axes of every figure, as {file name: [(ylabel, xlabel, zlabel, {label: colour})]}; the files written."""
    _, results = comparison
    paths = plotting.paper_figures(results, tmp_path_factory.mktemp("figs"))
    seen = {f"{stem}.png": summary(fig) for stem, fig in drawn.items()}
    assert [p.name for p in paths] == list(seen) and all(p.stat().st_size > 1000 for p in paths)
    return seen


def test_plots_and_viewer_use_one_colour_per_label(comparison, figures):
    arm, results = comparison
    replay = Replay(list(results.values()), arm, labels=list(results))
    viewer = {lab: palette.hex_color(c) for lab, c in zip(replay.labels, replay.colors)}
    assert set(viewer) == set(LABELS)
    for lab in ("PD", "NN", "NN-NFTSM"):
        assert viewer[lab] == plotting.COLORS[lab] == palette.hex_color(palette.CONTROLLER_COLORS[lab])
    assert viewer["baseline"] == palette.hex_color(palette.FALLBACK_COLORS[3])   # by position, 4th run
    assert viewer["baseline"] not in plotting.COLORS.values()
    drawn = 0
    for name, axes in figures.items():
        for *_, lines in axes:
            for lab in LABELS:
                if lab in lines:
                    assert lines[lab] == viewer[lab], (name, lab, lines[lab], viewer[lab])
                    drawn += 1
    # fig. 2: one axes; fig. 3, 4, 5 and the joint errors: 3 axes each; fig. 6-8: bars; currents and voltages:
    # one axes per run and joint; weights: NN runs only
    assert drawn == 4 + 4 * 3 * 4 + 3 * 4 + 2 * 3 * 4 + 2 * 2


def test_every_axis_has_a_unit(figures, drawn):
    unit = re.compile(r"\((rad|m|mm|s|V|N m|A)\)$")
    for name, axes in figures.items():
        fig = drawn[name[:-len(".png")]]
        for ax, (ylabel, xlabel, zlabel, _) in zip(fig.axes, axes):
            for text in (ylabel, xlabel, zlabel):
                assert text == "" or unit.search(text), (name, text)
            # no unlabelled quantity axis: labelled, or sharing its y axis with the labelled first of its row
            assert ylabel or any(o.get_ylabel() and ax.get_shared_y_axes().joined(ax, o) for o in fig.axes), name
        assert axes[-1][1] == "t (s)" or "fig2" in name or re.match(r"fig[678]_", name), name


def test_palette_matches_labels_loosely_and_parses_colours():
    assert palette.controller_color("nn_nftsm") == palette.controller_color("NN-NFTSM") == 0x009E73
    assert palette.controller_hex("pd") == "#d55e00"
    assert palette.color_int("#0072B2") == palette.color_int((0.0, 114 / 255, 178 / 255)) == 0x0072B2
    others = [palette.controller_color("mystery", i) for i in range(len(palette.FALLBACK_COLORS) + 1)]
    assert others[-1] == others[0] and len(set(others[:-1])) == len(palette.FALLBACK_COLORS)
    assert not set(others) & set(palette.CONTROLLER_COLORS.values())
    for bad in ("blue", 0x1000000, (1.2, 0, 0), object()):
        with pytest.raises(ParameterError, match="colour"):
            palette.color_int(bad)
    with pytest.raises(TypeError):
        palette.CONTROLLER_COLORS["PD"] = 0         # one palette, read-only


def test_direct_torque_runs_plot_their_input_in_newton_metres(comparison):
    _, results = comparison
    res = results["PD"]

    class DirectTorqueRun:                           # a run without actuator state: u is a joint torque
        z = np.zeros((len(res), 0))

    assert plotting.input_unit(DirectTorqueRun()) == "N m"
    assert plotting.input_unit(res) == "V"


def test_a_continuous_joint_is_plotted_as_its_angle():
    t = np.linspace(0.0, 2.0, 201)
    angle = 4.0 * t - 1.0                             # turns past +-pi: unwrapped, not folded
    q = np.column_stack([0.3 * t, np.cos(angle), np.sin(angle), -t])
    run = types.SimpleNamespace(q=q, q_names=("j1", "j2.cos", "j2.sin", "j3"))
    out = plotting.joint_coordinates(run, run.q)
    assert out.shape == (201, 3)
    assert np.abs(out[:, 1] - angle).max() <= 1e-12
    assert np.array_equal(out[:, [0, 2]], q[:, [0, 3]])
    legacy = types.SimpleNamespace(q=q[:, [0, 3]])     # a record without q_names: its columns as they are
    assert np.array_equal(plotting.joint_coordinates(legacy, legacy.q), q[:, [0, 3]])


def test_every_figure_function_returns_a_figure_and_keeps_no_global_state(comparison, drawn):
    import matplotlib.pyplot as plt

    from matplotlib.figure import Figure

    _, results = comparison
    assert set(drawn) >= {"joint_errors", "currents", "voltages", "weights", "fig8_error_z"}
    assert all(isinstance(fig, Figure) for fig in drawn.values())
    before = plt.get_fignums()
    for draw in (plotting.path_3d, plotting.joint_angles, plotting.xyz_tracking, plotting.tracking_error,
                 plotting.joint_errors, plotting.motor_currents, plotting.voltages, plotting.weights):
        assert isinstance(draw(results), Figure)
    assert isinstance(plotting.axis_errors(results, "y"), Figure)
    assert isinstance(plotting.axis_errors(list(results.values()), 2), Figure)   # a list: labels from the runs
    assert plt.get_fignums() == before                # nothing registered with pyplot
    with pytest.raises(ParameterError, match="'x', 'y', 'z'"):
        plotting.axis_errors(results, "w")


def test_voltages_have_one_column_of_axes_per_controller_holding_only_its_traces(comparison, drawn):
    _, results = comparison
    fig = drawn["voltages"]
    labels, runs = list(results), list(results.values())
    n_u = runs[0].u.shape[1]
    assert len(fig.axes) == n_u * len(labels)
    colours = [palette.controller_hex(lab, i) for i, lab in enumerate(labels)]
    grid = np.array(fig.axes, dtype=object).reshape(n_u, len(labels))
    for k, (lab, colour) in enumerate(zip(labels, colours)):
        assert grid[0, k].get_title() == lab
        for j in range(n_u):
            lines = grid[j, k].get_lines()
            assert len(lines) == 1                    # u == u_cmd here: the applied input only
            assert to_hex(lines[0].get_color()) == colour
            assert np.array_equal(lines[0].get_ydata(), runs[k].u[:, j])
    # rows share their scale, so the columns compare
    assert all(grid[j, 0].get_shared_y_axes().joined(grid[j, 0], grid[j, k])
               for j in range(n_u) for k in range(len(labels)))


def test_a_limited_drive_shows_its_commanded_voltage_dashed_where_it_differs(comparison):
    _, results = comparison
    res = results["NN"]
    u_cmd = res.u.copy()
    u = np.clip(u_cmd, -5.0, 5.0)                     # a drive limited to 5 V
    limited = Results(res.t, res.q, res.v, z=res.z, u=u, u_cmd=u_cmd, q_d=res.q_d, v_d=res.v_d, p=res.p,
                      p_d=res.p_d, delta=res.delta, controller="NN")
    assert np.any(u != u_cmd)
    fig = plotting.voltages({"PD": results["PD"], "NN": limited})
    grid = np.array(fig.axes, dtype=object).reshape(-1, 2)
    for j in range(grid.shape[0]):
        assert len(grid[j, 0].get_lines()) == 1       # PD: not limited
        lines = grid[j, 1].get_lines()
        differs = u[:, j] != u_cmd[:, j]
        assert len(lines) == 1 + bool(differs.any())
        assert {to_hex(ln.get_color()) for ln in lines} == {palette.controller_hex("NN")}
        if differs.any():
            applied, commanded = lines
            assert applied.get_linestyle() == "-" and commanded.get_linestyle() == "--"
            y = np.asarray(commanded.get_ydata(), dtype=float)
            assert np.array_equal(y[differs], u_cmd[differs, j]) and np.all(np.isnan(y[~differs]))
    assert "commanded, where the drive limits it" in [t.get_text() for t in fig.legends[0].get_texts()]
    assert len(plotting.voltages({"NN": limited}, commanded=False).axes[0].get_lines()) == 1


def test_no_legend_covers_the_data(drawn):
    from matplotlib.transforms import Bbox

    checked = 0
    for name, fig in drawn.items():
        fig.canvas.draw()
        legends = list(fig.legends) + [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None]
        assert legends, name
        for leg in legends:
            box = leg.get_window_extent()
            assert fig.bbox.contains(box.x0 + 1, box.y0 + 1) and fig.bbox.contains(box.x1 - 1, box.y1 - 1), name
            for ax in fig.axes:
                inter = Bbox.intersection(box, ax.get_window_extent())
                assert inter is None or inter.width <= 0 or inter.height <= 0, (name, ax.get_ylabel())
            checked += 1
    assert checked == len(drawn)


def test_paper_figures_write_each_format_and_reject_others(comparison, tmp_path, monkeypatch):
    from uvms_pin.plotting import files

    _, results = comparison
    two = {lab: results[lab].truncated(20) for lab in ("PD", "NN")}
    stems = ["fig2_path_3d", "voltages", "weights"]          # three of the figures keep the test quick
    monkeypatch.setattr(files, "FIGURE_FILES", {s: plotting.FIGURE_FILES[s] for s in stems})
    paths = plotting.paper_figures(two, tmp_path / "out", prefix="a_", formats=("png", "svg", "pdf"))
    assert [p.name for p in paths] == [f"a_{s}.{f}" for s in stems for f in ("png", "svg", "pdf")]
    magic = {".png": b"\x89PNG", ".svg": b"<?xml", ".pdf": b"%PDF"}
    for p in paths:
        assert p.read_bytes()[:len(magic[p.suffix])] == magic[p.suffix], p.name
    assert sorted(q.name for q in (tmp_path / "out").iterdir()) == sorted(p.name for p in paths)   # no temp files
    assert [p.name for p in plotting.paper_figures(two, tmp_path / "pdf", formats="PDF")][:1] == ["fig2_path_3d.pdf"]
    with pytest.raises(ParameterError, match=r"'jpg'.*\{'png', 'svg', 'pdf'\}.*formats="):
        plotting.paper_figures(two, tmp_path / "jpg", formats=("png", "jpg"))
    assert not (tmp_path / "jpg").exists()             # rejected before anything is written
    with pytest.raises(ParameterError, match="jobs = 0"):
        plotting.paper_figures(two, tmp_path / "jobs", jobs=0)
    assert not (tmp_path / "jobs").exists()
    with pytest.raises(ParameterError, match="no figure format"):
        plotting.paper_figures(two, tmp_path / "none", formats=())


def test_paper_figures_free_every_figure(comparison, tmp_path, monkeypatch):
    import gc
    import weakref

    from uvms_pin.plotting import files

    _, results = comparison
    refs = []
    save = files.save_figure

    def spy(fig, path, **kw):
        refs.append(weakref.ref(fig))
        return save(fig, path, **kw)

    monkeypatch.setattr(files, "save_figure", spy)
    plotting.paper_figures({"NN": results["NN"].truncated(20)}, tmp_path)
    gc.collect()
    assert len(refs) == len(plotting.FIGURE_FILES) and all(r() is None for r in refs)


def test_direct_torque_runs_have_no_current_figure(tmp_path):
    n, N = 2, 40
    t = np.linspace(0.0, 0.39, N)
    run = Results(t, np.zeros((N, n)), np.zeros((N, n)), z=np.zeros((N, 0)), u=np.ones((N, n)),
                  q_d=np.zeros((N, n)), p=np.zeros((N, 3)), p_d=np.zeros((N, 3)), controller="PD")
    names = [p.name for p in plotting.paper_figures({"PD": run}, tmp_path)]
    assert "currents.png" not in names and "voltages.png" in names and len(names) == len(plotting.FIGURE_FILES) - 1
    assert plotting.voltages({"PD": run}).axes[0].get_ylabel() == "u joint1 (N m)"
    with pytest.raises(ParameterError, match="no run has actuator states"):
        plotting.motor_currents({"PD": run})


def _continuous_run():
    """A run of a prismatic joint and a continuous joint whose reference and angle lie across +-pi."""
    N = 5
    t = np.arange(N) * 0.1
    angle_d = np.pi - 0.1 + 0.01 * np.arange(N)       # from below +pi over it
    angle = -np.pi + 0.1 - 0.02 * np.arange(N)        # just above -pi, moving below it
    q = np.column_stack([0.1 * t, np.cos(angle), np.sin(angle)])
    q_d = np.column_stack([0.2 * t, np.cos(angle_d), np.sin(angle_d)])
    run = Results(t, q, np.zeros((N, 2)), u=np.zeros((N, 2)), q_d=q_d, joint_names=("slide", "wheel"),
                  q_names=("slide", "wheel.cos", "wheel.sin"), controller="PD")
    return run, angle_d, angle


def test_the_joint_error_of_a_continuous_joint_wraps_like_pinocchio_difference():
    import pinocchio as pin

    run, angle_d, angle = _continuous_run()
    e = plotting.joint_error(run)
    assert e.shape == (5, 2)
    assert np.abs(e[:, 0] - 0.1 * run.t).max() <= 1e-15                       # prismatic: q_d - q
    wrapped = angle_d - angle - 2 * np.pi                                      # the short way round, |e| < pi
    assert np.abs(e[:, 1] - wrapped).max() <= 1e-12 and np.abs(e[:, 1]).max() < 0.4
    model = pin.Model()
    j1 = model.addJoint(0, pin.JointModelPX(), pin.SE3.Identity(), "slide")
    model.addJoint(j1, pin.JointModelRUBZ(), pin.SE3.Identity(), "wheel")
    for k in range(len(run)):
        assert np.abs(pin.difference(model, run.q[k], run.q_d[k]) - e[k]).max() <= 1e-12
    assert plotting.joint_units(model) == ("m", "rad")
    fig = plotting.joint_errors({"PD": run}, units=plotting.joint_units(model))
    assert [ax.get_ylabel() for ax in fig.axes] == ["e slide (m)", "e wheel (rad)"]
    assert np.abs(np.asarray(fig.axes[1].get_lines()[0].get_ydata()) - wrapped).max() <= 1e-12
    # a revolute-only record: q_d - q itself
    plain = Results(run.t, run.q[:, :1], np.zeros((5, 1)), u=np.zeros((5, 1)), q_d=run.q_d[:, :1])
    assert np.array_equal(plotting.joint_error(plain), run.q_d[:, :1] - run.q[:, :1])


def test_joint_units_of_floating_and_planar_joints():
    import pinocchio as pin

    model = pin.Model()
    j = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "base")
    j = model.addJoint(j, pin.JointModelRY(), pin.SE3.Identity(), "shoulder")
    model.addJoint(j, pin.JointModelPrismaticUnaligned(np.array([0.0, 0.0, 1.0])), pin.SE3.Identity(), "slide")
    assert plotting.joint_units(model) == ("m",) * 3 + ("rad",) * 3 + ("rad", "m")
    assert plotting.joint_units(n=2) == ("rad", "rad")


@pytest.mark.slow
def test_figures_drawn_in_forked_workers_are_the_same_files(comparison, tmp_path, monkeypatch):
    from uvms_pin.plotting import files

    _, results = comparison
    pools = []

    class Recorded(files.ProcessPoolExecutor):
        def __init__(self, *args, **kwargs):
            pools.append(args[0])
            super().__init__(*args, **kwargs)

    monkeypatch.setattr(files, "ProcessPoolExecutor", Recorded)
    one = plotting.paper_figures(results, tmp_path / "one")
    forks = "fork" in files.multiprocessing.get_all_start_methods() and files.threading.active_count() == 1
    two = plotting.paper_figures(results, tmp_path / "two", jobs=3)
    assert pools == ([2] if forks else [])          # in-process when forking is unsafe (other threads) or absent
    assert [p.name for p in two] == [p.name for p in one] and len(one) == len(plotting.FIGURE_FILES)
    assert [p.read_bytes() for p in two] == [p.read_bytes() for p in one]     # PNG: the same pixels and bytes
