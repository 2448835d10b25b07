"""The viewer in a real headless Chromium: the exported HTML from file://, and the live viewer on 127.0.0.1.

Each test shows the three-controller comparison at two frames (before and
after the disturbance), takes screenshots, and checks that every arm is drawn
(enough pixels of its colour in the 3-D view) and that the pictures differ
where the arms moved. Set ``UVMS_VIZ_SCREENSHOTS=<dir>`` to keep the PNGs.
"""

from __future__ import annotations

import os
import shutil

import numpy as np
import pytest

from _browser import DISTURBANCE_T, Browser, color_mask, find_chromium

pytestmark = pytest.mark.browser

CHROMIUM = find_chromium()
if CHROMIUM is None:
    pytest.skip("headless Chromium not found (apt-get install -y chromium, or set UVMS_CHROMIUM)",
                allow_module_level=True)
pytest.importorskip("meshcat", reason="the viewer needs meshcat: pip install 'uvms-pin[viz]'")

from uvms_pin import viz  # noqa: E402

#: Least number of pixels of an arm's colour for the arm to count as drawn (an arm covers ~1500 px at 800x600).
MIN_ARM_PIXELS = 500
#: Least number of pixels of an arm's colour that must change between the two frames.
MIN_MOVED_PIXELS = 150
T_BEFORE, T_AFTER = 1.0, 2.0            # s: before and after the 1.7 s disturbance


@pytest.fixture(scope="module")
def browser():
    b = Browser(CHROMIUM, width=800, height=600)
    yield b
    b.close()


def keep(tmp_path, *names):
    out = os.environ.get("UVMS_VIZ_SCREENSHOTS")
    if out:
        os.makedirs(out, exist_ok=True)
        for n in names:
            shutil.copy(tmp_path / n, os.path.join(out, n))


def check_two_frames(img0: np.ndarray, img1: np.ndarray) -> dict:
    """Assert every arm is drawn in both pictures and moved between them; return the pixel counts."""
    counts = {}
    changed = np.any(np.abs(img0.astype(int) - img1.astype(int)) > 40, axis=2)
    arm_any = np.zeros(changed.shape, bool)
    for label, color in viz.CONTROLLER_COLORS.items():
        m0, m1 = color_mask(img0, color), color_mask(img1, color)
        moved = int((m0 ^ m1).sum())
        counts[label] = (int(m0.sum()), int(m1.sum()), moved)
        assert m0.sum() >= MIN_ARM_PIXELS and m1.sum() >= MIN_ARM_PIXELS, (label, counts[label])
        assert moved >= MIN_MOVED_PIXELS, (label, counts[label])
        arm_any |= m0 | m1
    # what changed is the arms: most changed pixels have an arm's colour in one of the two frames
    counts["changed"] = int(changed.sum())
    counts["changed_on_arms"] = float((changed & arm_any).sum() / max(changed.sum(), 1))
    assert counts["changed_on_arms"] > 0.5, counts
    return counts


@pytest.mark.slow
def test_exported_html_plays_offline(tmp_path, browser, arm, runs):
    replay = viz.Replay(runs, arm, fps=30, events={"200 N disturbance": DISTURBANCE_T})
    path = viz.export_html(tmp_path / "comparison.html", replay)
    browser.navigate(path.resolve().as_uri() + "#paused")
    browser.wait_for("window.uvmsReplay && uvmsReplay.ready")
    assert browser.evaluate("uvmsReplay.frameCount") == len(replay)
    pane_h = browser.evaluate("document.getElementById('meshcat-pane').offsetHeight")
    assert 400 < pane_h < 600                      # the 3-D view ends above the panel
    t_rec = replay.frames[0].t[replay.frame_of[0]]
    imgs = []
    for name, t in (("html_before.png", T_BEFORE), ("html_after.png", T_AFTER)):
        g = int(np.argmin(np.abs(t_rec - t)))
        assert browser.evaluate(f"uvmsReplay.seekFrame({g})") == g
        browser.next_frames(3)
        assert browser.evaluate("uvmsReplay.frame()") == g
        assert browser.evaluate("uvmsReplay.time()") == pytest.approx(t_rec[g])
        assert browser.evaluate("uvmsReplay.playing()") is False
        imgs.append(browser.screenshot(str(tmp_path / name))[:pane_h])
    keep(tmp_path, "html_before.png", "html_after.png")
    counts = check_two_frames(*imgs)
    print("exported HTML pixel counts (before, after, changed):", counts)
    # it plays by itself: the animation clock advances
    browser.evaluate("uvmsReplay.play()")
    a0 = browser.evaluate("uvmsReplay.animTime()")
    browser.next_frames(10)
    assert browser.evaluate("uvmsReplay.animTime()") > a0
    assert browser.js_exceptions() == []


def test_exported_html_opens_at_the_frame_of_its_fragment(tmp_path, browser, arm, runs):
    replay = viz.Replay(runs, arm, fps=30)
    path = viz.export_html(tmp_path / "cmp.html", replay)
    t_rec = replay.frames[0].t[replay.frame_of[0]]
    browser.navigate(path.resolve().as_uri() + f"#t={T_AFTER}")
    browser.wait_for("window.uvmsReplay && uvmsReplay.ready")
    g = int(np.argmin(np.abs(t_rec - T_AFTER)))
    assert browser.evaluate("uvmsReplay.frame()") == g
    assert browser.evaluate("uvmsReplay.playing()") is False


@pytest.mark.slow
def test_live_viewer_on_loopback(tmp_path, browser, arm, runs):
    with viz.MeshcatViewer(open_browser=False, quiet=True) as viewer:
        assert viewer.url.startswith("http://127.0.0.1:")
        replay = viewer.show(runs, arm=arm, fps=30)
        t_rec = replay.frames[0].t[replay.frame_of[0]]
        link = arm.link_names[-1]
        imgs = []
        for i, (name, t) in enumerate((("live_before.png", T_BEFORE), ("live_after.png", T_AFTER))):
            g = int(np.argmin(np.abs(t_rec - t)))
            replay.show_frame(viewer.vis, g, trail=True)
            if i == 0:
                browser.navigate(viewer.url)
            x = replay.transforms(g)[f"uvms/PD/arm/{link}"][:3, 3]
            # wait until the browser holds exactly the transform sent for this frame
            browser.wait_for(
                "typeof viewer !== 'undefined' && viewer.scene_tree.find(['meshcat','uvms','PD','arm','%s'])"
                ".object.position.distanceTo(new MeshCat.THREE.Vector3(%r, %r, %r)) < 1e-9" % (link, *map(float, x)))
            assert viewer.clients() == 1
            browser.next_frames(3)
            imgs.append(browser.screenshot(str(tmp_path / name)))
        keep(tmp_path, "live_before.png", "live_after.png")
        counts = check_two_frames(*imgs)
        print("live viewer pixel counts (before, after, changed):", counts)
        assert browser.js_exceptions() == []


def test_exported_uvms_page_moves_the_vehicle_and_scales_the_thrust_arrows(tmp_path, browser):
    import uvms_pin
    from uvms_pin.model.uvms import load_uvms
    from uvms_pin.vehicle import load_vehicle
    from _browser import standin_uvms_run

    vehicle = load_vehicle("rexrov")
    robot = load_uvms(vehicle, uvms_pin.load_arm(), mount_xyz=(1.2, 0, -0.7))
    replay = viz.Replay(standin_uvms_run(robot, vehicle, lagged=True), robot, fps=10)
    path = viz.export_html(tmp_path / "uvms.html", replay)
    browser.navigate(path.resolve().as_uri() + "#paused")
    browser.wait_for("window.uvmsReplay && uvmsReplay.ready")
    vnode = ["meshcat", *replay.path(0, "arm", "vehicle").split("/")]
    arrow = ["meshcat", *replay.arrow_path(0, 0).split("/")]
    find = "viewer.scene_tree.find(%s).object" % "{}"
    imgs = []
    for g in (0, len(replay) // 2):
        assert browser.evaluate(f"uvmsReplay.seekFrame({g})") == g
        browser.next_frames(3)
        p = browser.evaluate(find.format(vnode) + ".position.toArray()")
        s = browser.evaluate(find.format(arrow) + ".scale.toArray()")
        # float32 keys in three.js: to 1e-6 of the pose (m) and of |f| / f_max
        assert np.abs(np.array(p) - replay.transforms(g)[replay.path(0, "arm", "vehicle")][:3, 3]).max() < 1e-5
        assert np.abs(np.array(s) - replay.scales(g)[replay.arrow_path(0, 0)]).max() < 1e-6
        assert "max |f|" in browser.evaluate("document.getElementById('uvms-legend').textContent")
        imgs.append(browser.screenshot(str(tmp_path / f"uvms_{g}.png"))[:500])
        arrows_px = int(color_mask(imgs[-1], viz.vehicle.THRUST_COLOR).sum())
        print(f"frame {g}: {arrows_px} px of thrust arrows")
        assert arrows_px >= 300                                    # the arrows are drawn
    keep(tmp_path, "uvms_0.png", f"uvms_{len(replay) // 2}.png")
    # the vehicle moved on screen: a good share of the view changed between the two frames
    changed = np.any(np.abs(imgs[0].astype(int) - imgs[1].astype(int)) > 40, axis=2)
    assert changed.mean() > 0.01, changed.mean()
    assert browser.js_exceptions() == []
