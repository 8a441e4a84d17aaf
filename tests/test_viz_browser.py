"""The viewer in a real browser: headless Chromium (Debian's ``chromium``) draws the pages.

Each test compares a screenshot with one of the same scene without the arm, rendered the same
way (Meshcat's sky is a gradient and its grid covers the floor, so "pixels unlike the corner"
would be true of an empty scene too). The camera is framed on the arm, so the arm must show as
enough changed pixels, nearly all of them inside the central region of the view.

Without Chromium these tests skip, unless RBFNN_REQUIRE_BROWSER is set (scripts/test.sh sets
it after installing the browser), in which case they fail. Set RBFNN_SCREENSHOTS=DIR to keep
the screenshots.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np
import pytest
from browser import (
    Chromium,
    arm_pixels,
    arm_reference,
    diff_mask,
    load_panda,
    load_ur5,
    require_chromium,
)

import rbfnn
from rbfnn.trajectories import paper_trajectory

viz = pytest.importorskip("rbfnn.viz")
from rbfnn.viz import api as viz_api  # noqa: E402

W, H = 640, 480


@pytest.fixture(scope="module")
def browser():
    """One headless Chromium for the module's tests (each test opens its own page)."""
    require_chromium()
    c = Chromium(W, H, timeout=60)
    yield c
    c.close()


@pytest.fixture()
def shots(tmp_path, request):
    """Where screenshots go: $RBFNN_SCREENSHOTS if set, else the test's temporary folder."""
    keep = os.environ.get("RBFNN_SCREENSHOTS")
    d = Path(keep) if keep else tmp_path
    d.mkdir(parents=True, exist_ok=True)
    return lambda name: d / f"{request.node.name}-{name}.png"


@pytest.fixture(scope="module")
def paper():
    robot = rbfnn.robots.load("paper_2dof")
    traj = paper_trajectory()
    return robot, traj, rbfnn.simulate(robot, "pid", traj, 10.0, control_dt=0.01)


def hold(c: Chromium, t: float = 2.0) -> None:
    """Pause the replay at simulated time ``t`` so that screenshots compare the same pose."""
    c.evaluate(f"viewer.animator.pause(); viewer.animator.seek({t}); true")
    c.settle(3)


def show(c: Chromium, run: str, part: str, visible: bool) -> None:
    """Show or hide one part (arm, ghost, trail, label) of a run's group."""
    c.evaluate(
        f"viewer.scene_tree.find(['meshcat', 'rbfnn', '{run}', '{part}']).object.visible = "
        f"{'true' if visible else 'false'}; viewer.set_dirty(); true"
    )


def assert_arm_drawn(img: np.ndarray, empty: np.ndarray, least: float) -> None:
    share, inside = arm_pixels(img, empty)
    assert share >= least, f"only {share:.2%} of the view shows the arm (expected {least:.2%})"
    assert inside >= 0.9, f"{1 - inside:.0%} of the arm's pixels lie outside the framed region"


def test_static_html_opens_from_disk_and_shows_the_arm(browser, paper, tmp_path, shots):
    robot, _, res = paper
    page, info, rec = viz_api.replay_page(res, robot)
    (tmp_path / "replay.html").write_text(page)
    # The same scene without the arm: same camera, floor and lights.
    import meshcat

    meshcat.Visualizer(window=rec)["rbfnn"].delete()
    (tmp_path / "empty.html").write_text(rec.html(caption=""))
    c = browser
    c.goto((tmp_path / "replay.html").as_uri())
    c.wait_for("window.rbfnnReady")
    assert c.evaluate("viewer.animator.duration") == pytest.approx(
        (info.frames - 1) / info.fps, rel=1e-3
    )
    hold(c)
    img = c.screenshot(shots("replay"))
    c.goto((tmp_path / "empty.html").as_uri())
    c.wait_for("window.rbfnnReady")
    c.settle(3)
    empty = c.screenshot(shots("empty"))
    # The caption (bottom left) differs between the two pages: compare above it.
    assert_arm_drawn(img[:-40], empty[:-40], 0.004)


def test_served_page_from_another_loopback_address(browser, paper, shots):
    robot, _, res = paper
    with viz.MeshcatServer("127.0.0.2", 0) as srv:
        v = viz.view(res, robot, server=srv, quiet=True)
        n_meshes = robot.geometry("visual").ngeoms + robot.geometry("collision").ngeoms
        c = browser
        c.goto(srv.url)
        assert c.evaluate("location.host") == f"127.0.0.2:{srv.port}"
        c.wait_for(
            "(() => { const r = viewer.scene.getObjectByName('rbfnn'); if (!r) return false;"
            " let n = 0; r.traverse(o => { if (o.isMesh) n++; });"
            f" return n >= {n_meshes} && viewer.animator.actions.length > 0; }})()"
        )
        hold(c)
        img = c.screenshot(shots("served"))
        v.vis["rbfnn"].delete()  # the server forwards it: the arm leaves the page
        v.window.flush()
        c.wait_for("!viewer.scene.getObjectByName('rbfnn')")
        c.settle(3)
        empty = c.screenshot(shots("empty"))
        c.goto("about:blank")
        v.close()
    assert_arm_drawn(img, empty, 0.004)


@pytest.mark.parametrize("loader", [load_ur5, load_panda], ids=["ur5", "panda"])
def test_example_robot_data_meshes_render(browser, loader, tmp_path, shots):
    # Visuals are DAE meshes (through Pinocchio's loader), the ghost uses the STL collision
    # meshes: each must draw on its own.
    robot = loader()
    traj = arm_reference(robot, amplitude=0.2)
    res = rbfnn.simulate(robot, "ctc", traj, 1.0, control_dt=0.002)
    path = viz.to_html({"run": res}, tmp_path / f"{robot.name}.html", robot)
    c = browser
    c.goto(path.as_uri())
    c.wait_for("window.rbfnnReady", timeout=60)
    hold(c, 0.5)
    full = c.screenshot(shots("full"))
    for part in ("ghost", "trail"):
        show(c, "run", part, False)
    c.settle(2)
    arm = c.screenshot(shots("arm"))
    show(c, "run", "arm", False)
    show(c, "run", "ghost", True)
    c.settle(2)
    ghost = c.screenshot(shots("ghost"))
    show(c, "run", "ghost", False)
    c.settle(2)
    empty = c.screenshot(shots("empty"))
    assert_arm_drawn(arm, empty, 0.02)  # DAE
    assert_arm_drawn(ghost, empty, 0.015)  # STL, translucent
    assert_arm_drawn(full, empty, 0.02)


def test_urdf_with_missing_meshes_shows_its_links(browser, tmp_path, shots):
    ur5 = load_ur5()
    text = (
        Path(ur5.urdf_path).read_text().replace("package://example-robot-data/", "package://gone/")
    )
    p = tmp_path / "ur5_no_meshes.urdf"
    p.write_text(text)
    with pytest.warns(UserWarning, match="mesh file"):
        robot = rbfnn.Robot.from_urdf(p)
        traj = arm_reference(robot)
        res = rbfnn.simulate(robot, "pid", traj, 1.0, control_dt=0.002)
        path = viz.to_html({"run": res}, tmp_path / "boxes.html", robot)
    c = browser
    c.goto(path.as_uri())
    c.wait_for("window.rbfnnReady")
    hold(c, 0.5)
    for part in ("ghost", "trail"):
        show(c, "run", part, False)
    c.settle(2)
    img = c.screenshot(shots("boxes"))
    show(c, "run", "arm", False)
    c.settle(2)
    empty = c.screenshot(shots("empty"))
    assert_arm_drawn(img, empty, 0.004)


def test_live_view_in_the_browser_survives_the_browser_leaving(paper, shots):
    robot, traj, _ = paper
    with viz.MeshcatServer("127.0.0.1", 0) as srv:
        c = Chromium(W, H)
        try:
            c.goto(srv.url)
            view = viz.live_view(robot, server=srv, trajectory=traj, quiet=True)
            c.wait_for("!!viewer.scene.getObjectByName('live')")
            seen = {}

            def callback(t, q, q_des):
                view(t, q, q_des)
                if t >= 20.0 and "shot" not in seen:
                    c.settle(3)
                    seen["shot"] = c.screenshot(shots("live"))
                    c.evaluate(
                        "viewer.scene_tree.find(['meshcat', 'rbfnn', 'live']).object.visible"
                        " = false; viewer.set_dirty(); true"
                    )
                    c.settle(3)
                    seen["empty"] = c.screenshot(shots("empty"))
                    seen["frames"] = view.frames
                if t >= 40.0 and "gone" not in seen:
                    c.close()  # the browser goes away mid-run
                    seen["gone"] = view.frames
                    time.sleep(0.2)

            res = rbfnn.simulate(
                robot, "pid", traj, 80.0, control_dt=0.01, callback=callback, callback_dt=0.01
            )
        finally:
            c.close()
        view.finish()
        assert res.ok and view.active
        assert view.frames > seen["gone"] >= seen["frames"] >= 1
        assert_arm_drawn(seen["shot"], seen["empty"], 0.003)
        # A browser that comes back gets the current scene.
        with Chromium(W, H) as c2:
            c2.goto(srv.url)
            c2.wait_for("!!viewer.scene.getObjectByName('live')")
        view.close()
        assert srv.alive


def test_six_runs_stand_in_a_grid_the_camera_frames(browser, paper, tmp_path, shots):
    """rbfnn paper's six rows side by side: the arms fill the view, not a strip of it."""
    robot, _traj, res = paper
    names = ["PID", "MBFF", "RBFNN-L", "RBFNN-O", "CTC", "MBFF-avg"]
    page, _info, rec = viz_api.replay_page(dict.fromkeys(names, res), robot)
    (tmp_path / "six.html").write_text(page)
    import meshcat

    meshcat.Visualizer(window=rec)["rbfnn"].delete()
    (tmp_path / "empty.html").write_text(rec.html(caption=""))
    c = browser
    c.goto((tmp_path / "six.html").as_uri())
    c.wait_for("window.rbfnnReady")
    hold(c)
    img = c.screenshot(shots("six"))
    c.goto((tmp_path / "empty.html").as_uri())
    c.wait_for("window.rbfnnReady")
    c.settle(3)
    empty = c.screenshot(shots("empty"))
    mask = diff_mask(img[:-40], empty[:-40])
    rows, cols = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
    height, width = (rows[-1] - rows[0]) / mask.shape[0], (cols[-1] - cols[0]) / mask.shape[1]
    # In one row of six, the arms took a strip 0.16 of the view's height (measured).
    assert height > 0.5 and width > 0.3, (height, width)


def test_the_floor_stands_under_the_arm(browser, tmp_path, shots):
    """UR5's default reference (the checked one: the generator's seed 0 goes 0.59 m below the
    plane its base stands on) replayed: the grey floor slab fills the lower part of the view,
    and the arm's pixels stand above the floor's."""
    from rbfnn.experiment import ExperimentConfig, build
    from rbfnn.viz.scene import FLOOR_COLOR

    exp = build(ExperimentConfig(robot="ur5", controller="pd", duration=2.0))
    assert exp.clearance()["reference"]["ok"]
    res = exp.run()
    page, info, rec = viz_api.replay_page(res, exp.robot)
    (tmp_path / "floor.html").write_text(page)
    import meshcat

    vis = meshcat.Visualizer(window=rec)
    for name in info.names:  # the same scene, floor and camera, without the arm
        vis[f"rbfnn/{name}"].delete()
    (tmp_path / "empty.html").write_text(rec.html(caption=""))
    c = browser
    c.goto((tmp_path / "floor.html").as_uri())
    c.wait_for("window.rbfnnReady")
    hold(c, 1.0)
    img = c.screenshot(shots("floor"))[:-40]
    c.goto((tmp_path / "empty.html").as_uri())
    c.wait_for("window.rbfnnReady")
    c.settle(3)
    empty = c.screenshot(shots("empty"))[:-40]
    grey = np.array([(FLOOR_COLOR >> 16) & 255, (FLOOR_COLOR >> 8) & 255, FLOOR_COLOR & 255])
    # The floor lit: a grey whose channels stay close to each other, in the empty scene.
    px = empty.astype(int)
    floor = (np.ptp(px, axis=2) < 30) & (np.abs(px.mean(axis=2) - grey.mean()) < 60)
    arm = diff_mask(img, empty)
    assert floor.mean() > 0.1, f"the floor covers {floor.mean():.1%} of the view"
    assert arm.mean() > 0.004, f"the arm covers {arm.mean():.2%} of the view"
    rows = np.arange(img.shape[0])[:, None]
    arm_row = float((rows * arm).sum() / arm.sum())
    floor_row = float((rows * floor).sum() / floor.sum())
    assert arm_row < floor_row, (arm_row, floor_row)  # image rows grow downwards
