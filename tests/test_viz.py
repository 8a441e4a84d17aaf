"""The viewer without a browser: server bindings, live-view robustness, replay content, report,
the command-line surface. The browser tests are in test_viz_browser.py."""

from __future__ import annotations

import argparse
import base64
import re
import signal
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
import warnings
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import umsgpack
from browser import arm_reference, load_ur5

import rbfnn
from rbfnn.errors import ParameterError, ViewerError
from rbfnn.trajectories import paper_trajectory

viz = pytest.importorskip("rbfnn.viz")
from rbfnn.commands import viewer  # noqa: E402
from rbfnn.viz import api as viz_api  # noqa: E402
from rbfnn.viz.replay import select_frames  # noqa: E402
from rbfnn.viz.server import ViewerWarning, is_loopback  # noqa: E402

# TEST-NET-1 (RFC 5737): never an address of this machine, so binding to it fails.
FOREIGN = "192.0.2.1"


@pytest.fixture(scope="module")
def paper():
    robot = rbfnn.robots.load("paper_2dof")
    traj = paper_trajectory()
    res = rbfnn.simulate(robot, "pid", traj, 10.0, control_dt=0.01)
    return robot, traj, res


@pytest.fixture(scope="module")
def ur5():
    robot = load_ur5()
    traj = arm_reference(robot)
    res = rbfnn.simulate(robot, "pid", traj, 1.0, control_dt=0.002)
    return robot, traj, res


@pytest.fixture()
def server():
    srv = viz.MeshcatServer("127.0.0.1", 0)
    yield srv
    srv.close()


def get(url: str, timeout: float = 5.0) -> bytes:
    with urllib.request.urlopen(url, timeout=timeout) as r:
        return r.read()


def decode_page(page: str) -> list[dict]:
    """The meshcat commands embedded in a standalone page, decoded."""
    blobs = re.search(r"var commands = \[(.*?)\];", page, re.S).group(1)
    return [umsgpack.unpackb(base64.b64decode(b)) for b in re.findall(r'"([^"]+)"', blobs)]


# ---------------------------------------------------------------------- import and server
def test_import_rbfnn_loads_no_viewer():
    code = (
        "import sys, rbfnn, rbfnn.viz, rbfnn.commands.viewer, rbfnn.cli; rbfnn.cli.build_parser(); "
        "print([m for m in ('meshcat', 'zmq', 'tornado', 'matplotlib') if m in sys.modules])"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


@pytest.mark.parametrize(
    "host, expected",
    [
        ("127.0.0.1", True),
        ("127.0.0.2", True),
        ("::1", True),
        ("localhost", True),
        ("0.0.0.0", False),
        ("::", False),
        (FOREIGN, False),
        ("no-such-host.invalid", False),
    ],
)
def test_is_loopback(host, expected):
    assert is_loopback(host) is expected


def test_server_serves_page_on_loopback(server):
    assert server.url == f"http://127.0.0.1:{server.port}/static/"
    assert server.zmq_url.startswith("tcp://127.0.0.1:")
    page = get(server.url)
    assert b"MeshCat.Viewer" in page
    assert b"main.min.js" in page
    server.close()
    assert not server.alive
    with pytest.raises(urllib.error.URLError):
        get(f"http://127.0.0.1:{server.port}/static/", timeout=2)


def test_server_on_another_loopback_address_binds_only_there():
    # The remote case: the page is fetched over HTTP from the address it was asked to use,
    # and the server is not listening anywhere else (meshcat-server listens everywhere).
    with viz.MeshcatServer("127.0.0.2", 0) as srv:
        assert srv.url == f"http://127.0.0.2:{srv.port}/static/"
        assert b"MeshCat.Viewer" in get(srv.url)
        with pytest.raises(urllib.error.URLError):
            get(f"http://127.0.0.1:{srv.port}/static/", timeout=2)
        # The command socket stays on 127.0.0.1 whatever the web host.
        assert srv.zmq_url.startswith("tcp://127.0.0.1:")


def test_default_port_is_7000_or_the_next_free_one():
    with viz.MeshcatServer() as a, viz.MeshcatServer() as b:
        assert 7000 <= a.port < 7100 and 7000 <= b.port < 7100
        assert a.port != b.port
        assert a.url.endswith(f":{a.port}/static/")


def test_explicit_busy_port_is_a_clear_error():
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    s.listen()
    port = s.getsockname()[1]
    try:
        with pytest.raises(ViewerError, match=rf"could not listen on 127\.0\.0\.1:{port}"):
            viz.MeshcatServer("127.0.0.1", port)
    finally:
        s.close()


def test_non_loopback_host_warns_no_authentication_and_suggests_ssh():
    with pytest.warns(ViewerWarning, match=r"no authentication.*ssh -L 7000:127\.0\.0\.1:7000"):
        with pytest.raises(ViewerError, match=r"could not listen on 192\.0\.2\.1"):
            viz.MeshcatServer(FOREIGN)


def test_loopback_host_does_not_warn():
    with warnings.catch_warnings():
        warnings.simplefilter("error", ViewerWarning)
        viz.MeshcatServer("127.0.0.2", 0).close()


@pytest.mark.parametrize("port", [-1, 70000, 1.5, "80", True])
def test_bad_port_is_a_parameter_error(port):
    with pytest.raises(ParameterError, match="'port' parameter of the viewer"):
        viz.MeshcatServer("127.0.0.1", port)


@pytest.mark.parametrize("host", ["", "   ", "a b", None])
def test_bad_host_is_a_parameter_error(host):
    with pytest.raises(ParameterError, match="'host' parameter of the viewer"):
        viz.MeshcatServer(host)


# ---------------------------------------------------------------------- live view
def test_live_view_draws_frames_and_caps_their_rate(paper, server):
    robot, traj, _ = paper
    view = viz.live_view(robot, server=server, trajectory=traj, fps=5.0, quiet=True)
    assert view.active and view.url == server.url
    t0 = time.perf_counter()
    res = rbfnn.simulate(robot, "pid", traj, 60.0, control_dt=0.01, callback=view, callback_dt=0.01)
    wall = time.perf_counter() - t0
    view.finish()
    assert view.active
    assert res.ok
    assert 1 <= view.frames <= 5.0 * wall + 2
    # The trail holds the tip's last 5 s, sampled every 5/400 s at most.
    assert 2 <= len(view._trail) <= 402
    view.close()


def test_live_view_that_cannot_start_warns_and_the_run_goes_on(paper):
    robot, traj, ref = paper
    with pytest.warns(ViewerWarning) as record:
        view = viz.live_view(robot, host=FOREIGN, port=0, quiet=True)
        res = rbfnn.simulate(robot, "pid", traj, 10.0, control_dt=0.01, callback=view)
    messages = [str(w.message) for w in record]
    assert any("could not start" in m and "goes on without it" in m for m in messages)
    assert not view.active
    np.testing.assert_array_equal(res.q, ref.q)


def test_live_view_survives_its_server_dying_mid_run(paper):
    robot, traj, ref = paper
    srv = viz.MeshcatServer("127.0.0.1", 0)
    view = viz.live_view(robot, server=srv, fps=200.0, timeout=0.3, quiet=True)
    killed = []

    def callback(t, q, q_des):
        view(t, q, q_des)
        if t >= 1.0 and not killed:
            srv.proc.kill()
            srv.proc.wait()
            killed.append(t)
        if killed:
            time.sleep(0.002)  # give the timeout time to pass within the run

    with pytest.warns(ViewerWarning, match="live view stopped.*goes on without it"):
        res = rbfnn.simulate(robot, "pid", traj, 10.0, control_dt=0.01, callback=callback)
        view.finish()
    assert killed and not view.active
    np.testing.assert_array_equal(res.q, ref.q)
    srv.close()


def test_live_view_rejects_bad_parameters(paper):
    with pytest.raises(ParameterError, match="'fps' parameter of LiveView"):
        viz.LiveView(paper[0], fps=0)


# ---------------------------------------------------------------------- replay content
def test_select_frames_nearest_samples_and_default_span():
    t = np.arange(0, 100.0, 0.01)
    idx, t0, t1, note = select_frames(t, None, 30.0, 1.0, 2000)
    assert len(idx) == 2000 and "last" in note
    assert t1 == pytest.approx(t[-1]) and t0 == pytest.approx(t[-1] - 1999 / 30)
    times = t0 + np.arange(2000) / 30
    assert np.max(np.abs(t[idx] - times)) <= 0.005 + 1e-12
    idx, t0, t1, note = select_frames(t, (10, 20), 30.0, 2.0, 2000)
    assert (t0, t1, note) == (10.0, 20.0, "")
    assert len(idx) == 151
    with pytest.raises(ParameterError, match="outside the run"):
        select_frames(t, (200, 300), 30.0, 1.0, 2000)
    with pytest.raises(ParameterError, match="t0 < t1"):
        select_frames(t, (5, 5), 30.0, 1.0, 2000)
    with pytest.raises(ParameterError, match="more than max_frames"):
        select_frames(t, (0, 99), 30.0, 1.0, 100)


def test_static_page_animates_the_arm_where_pinocchio_puts_it(paper, tmp_path):
    robot, traj, res = paper
    path = viz.to_html(res, tmp_path / "replay.html", robot)
    page = path.read_text()
    assert "window.rbfnnReady = true" in page and "MeshCat.Viewer" in page
    cmds = decode_page(page)
    anim = [c for c in cmds if c["type"] == "set_animation"]
    assert len(anim) == 1 and cmds[-1]["type"] == "set_animation"
    clips = {a["path"]: a["clip"] for a in anim[0]["animations"]}
    # Independent check: the link-2 box's track at frame k is the box's world placement from
    # Pinocchio's own forward kinematics at the sample shown at that frame.
    geom = robot.geometry("visual")
    gid = geom.getGeometryId("link2_0")
    gdata = pin.GeometryData(geom)
    data = robot.model.createData()
    name = next(iter({p.split("/")[3] for p in clips if "/arm/" in p}))
    clip = clips[f"/meshcat/rbfnn/{name}/arm/{gid:02d}_link2_0"]
    tracks = {tr["name"]: tr["keys"] for tr in clip["tracks"]}
    n_frames = len(tracks[".position"])
    assert n_frames == int(np.floor(res.t[-1] * 30)) + 1
    for k in (0, n_frames // 2, n_frames - 1):
        i = int(np.argmin(np.abs(res.t - k / 30)))
        pin.forwardKinematics(robot.model, data, res.q[i])
        pin.updateGeometryPlacements(robot.model, data, geom, gdata)
        M = gdata.oMg[gid]
        assert tracks[".position"][k]["time"] == k
        np.testing.assert_allclose(tracks[".position"][k]["value"], M.translation, atol=1e-6)
        quat = pin.Quaternion(*np.roll(tracks[".quaternion"][k]["value"], 1))  # w, x, y, z
        np.testing.assert_allclose(quat.toRotationMatrix(), M.rotation, atol=1e-5)
    # The ghost follows the desired configuration; the trail pieces appear and fade.
    ghost = [p for p in clips if "/ghost/" in p]
    assert len(ghost) == robot.geometry("collision").ngeoms
    trail = [clips[p] for p in clips if "/trail/" in p]
    assert len(trail) >= 10
    keys = trail[0]["tracks"][0]["keys"]
    assert [k["value"] for k in keys] == [False, True, False]
    period_frames = round(traj.period * 30)
    assert keys[2]["time"] - keys[1]["time"] == period_frames


def test_replay_side_by_side_with_labels(paper, tmp_path):
    robot, traj, res = paper
    other = rbfnn.simulate(robot, "mbff", traj, 10.0, control_dt=0.01)
    page, info, _ = viz_api.replay_page({"PID": res, "MBFF": other}, robot)
    assert info.names == ["PID", "MBFF"]
    cmds = decode_page(page)
    offsets = {
        c["path"]: np.array(c["matrix"]).reshape(4, 4).T[:3, 3]
        for c in cmds
        if c["type"] == "set_transform"
        and c["path"] in ("/meshcat/rbfnn/PID", "/meshcat/rbfnn/MBFF")
    }
    gap = np.linalg.norm(offsets["/meshcat/rbfnn/PID"] - offsets["/meshcat/rbfnn/MBFF"])
    assert gap > 1.0  # the paper arm spans 1.3 m across: the two stand apart
    labels = [c for c in cmds if c["type"] == "set_object" and c["path"].endswith("/label")]
    assert len(labels) == 2


def test_replay_rejects_a_result_of_another_robot(paper, ur5):
    with pytest.raises(ParameterError, match="nq = 6"):
        viz_api.replay_page(paper[2], ur5[0])


def test_replay_needs_a_robot_it_can_find(ur5, tmp_path):
    res = ur5[2].truncated(len(ur5[2]))
    res.meta = dict(res.meta, robot="no_such_robot_anywhere", urdf=None)
    with pytest.raises(ParameterError, match="pass it as the 'robot' parameter"):
        viz_api.replay_page(res)
    res.meta["urdf"] = str(tmp_path / "moved.urdf")
    with pytest.raises(ParameterError, match=r"moved.urdf\), but that file no longer exists"):
        viz_api.replay_page(res)


def test_rbfnn_view_finds_a_registry_robot_by_name(tmp_path):
    if "ur5" not in rbfnn.robots.available():
        pytest.skip("no 'ur5' in the robot registry")
    robot = rbfnn.robots.load("ur5")
    traj = arm_reference(robot)
    f = rbfnn.simulate(robot, "pid", traj, 0.2, control_dt=0.002).save(tmp_path / "u.npz")
    out = rbfnn_cmd("view", str(f), "--html", str(tmp_path / "u.html"))
    assert out.returncode == 0, out.stderr
    assert (tmp_path / "u.html").stat().st_size > 1_000_000


def test_view_serves_the_replay_and_the_scene_reaches_the_server(paper, server):
    robot, _, res = paper
    with viz.view(res, robot, server=server, quiet=True) as v:
        assert v.url == server.url
        scene = v.window.request(b"get_scene").decode()
        assert "MeshCat.Viewer" in scene and scene.count("fetch(") > 10


def test_missing_meshes_still_give_links_with_a_warning(tmp_path, ur5):
    urdf = Path(ur5[0].urdf_path).read_text()
    broken = urdf.replace("package://example-robot-data/", "package://no_such_package/")
    p = tmp_path / "ur5_missing_meshes.urdf"
    p.write_text(broken)
    with pytest.warns(UserWarning, match="mesh file"):
        robot = rbfnn.Robot.from_urdf(p)
        page, _, _ = viz_api.replay_page(ur5[2], robot)
    boxes = [c for c in decode_page(page) if c["type"] == "set_object" and "/arm/" in c["path"]]
    assert len(boxes) == robot.geometry("visual").ngeoms >= 6
    assert all(c["object"]["geometries"][0]["type"] == "BoxGeometry" for c in boxes)


# ---------------------------------------------------------------------- report
def test_report_holds_metrics_figures_settings_and_replay(paper, tmp_path):
    robot, traj, res = paper
    fig = tmp_path / "fig.png"
    from PIL import Image

    Image.new("RGB", (20, 10), (255, 0, 0)).save(fig)
    out = viz.write_report(
        tmp_path / "report.html",
        {"PID": res},
        robot,
        figures=[fig],
        settings={"note": "a <b>setting</b>"},
        default_plots=True,
    )
    page = out.read_text()
    m = res.metrics(traj.period)
    for v in m["MATE"] + m["MAAE"]:
        assert f"<td>{v:.3g}</td>" in page
    assert page.count("<img ") == 3  # the given figure and two plots
    assert base64.b64encode(fig.read_bytes()).decode() in page
    assert "a &lt;b&gt;setting&lt;/b&gt;" in page
    assert '<iframe class="replay"' in page and "rbfnnReady" in page


def test_report_rejects_a_figure_it_cannot_embed(paper, tmp_path):
    with pytest.raises(ParameterError, match=r"\.png, \.jpg or \.svg"):
        viz.write_report(tmp_path / "r.html", paper[2], paper[0], figures=[tmp_path / "x.pdf"])


# ---------------------------------------------------------------------- command-line surface
def parse(argv):
    p = argparse.ArgumentParser()
    viewer.add_arguments(p)
    return p.parse_args(argv)


def test_cli_options_parse():
    a = parse([])
    assert (a.view, a.host, a.port, a.html, a.report) == (False, None, None, None, None)
    a = parse(["--view", "--host", "127.0.0.2", "--port", "0", "--report", "--view-window", "1,2"])
    assert (a.view, a.host, a.port, a.report, a.view_window) == (True, "127.0.0.2", 0, "", (1, 2))
    with pytest.raises(SystemExit):
        parse(["--port", "99999"])


def test_cli_session_paper_arm_live_html_report_and_view(paper, tmp_path, capsys):
    robot, traj, _ = paper
    args = parse(["--view", "--port", "0", "--html", str(tmp_path / "r.html"), "--report"])
    with viewer.Session(args, robot, trajectory=traj) as s:
        assert s.callback is not None
        res = rbfnn.simulate(robot, "pid", traj, 4.0, control_dt=0.01, callback=s.callback)
        done = s.finish({"PID": res}, out=tmp_path, settings={"duration": 4.0}, wait=False)
        assert done["errors"] == []
        assert done["html"] == tmp_path / "r.html" and done["html"].is_file()
        assert done["report"] == tmp_path / "report.html" and done["report"].is_file()
        url = done["viewer"].url
        assert url == s.live.url  # the replay reuses the live view's server
        assert b"MeshCat.Viewer" in get(url)
        assert s.callback.frames >= 1
    out = capsys.readouterr().out
    assert "Live view (Meshcat): http://127.0.0.1:" in out and "/static/" in out
    assert "Wrote the report to" in out


def test_cli_session_serving_note_names_the_commands_options(paper, capsys):
    """A replay that cannot show the whole run says so in --view-window / --view-speed."""
    robot, traj, _ = paper
    args = parse(["--view", "--port", "0", "--view-speed", "0.01"])  # 4 s would take 400 s
    with viewer.Session(args, robot, live=False) as s:
        res = rbfnn.simulate(robot, "pid", traj, 4.0, control_dt=0.01)
        done = s.finish({"PID": res}, wait=False)
        assert done["errors"] == []
        url = done["viewer"].url
    out = capsys.readouterr().out
    assert "Meshcat replay of PID (" in out and url in out
    assert (
        "--view-window T0,T1" in out
        and "--view-speed" in out
        and "--window" not in out.replace("--view-window", "")
    )


def test_cli_session_ur5_report_only(ur5, tmp_path):
    robot, traj, _ = ur5
    args = parse(["--report", str(tmp_path / "ur5.html")])
    with viewer.Session(args, robot, trajectory=traj, quiet=True) as s:
        assert s.callback is None  # no --view: nothing started
        res = rbfnn.simulate(robot, "pid", traj, 0.5, control_dt=0.002, callback=s.callback)
        done = s.finish(res)
    assert done["errors"] == [] and done["report"].stat().st_size > 1_000_000  # DAE meshes


def test_cli_session_viewer_failure_is_a_warning_not_an_error(paper, tmp_path, capsys):
    robot, traj, ref = paper
    args = parse(["--view", "--host", FOREIGN, "--port", "0"])
    with viewer.Session(args, robot, quiet=True) as s:
        assert s.callback is None
        res = rbfnn.simulate(robot, "pid", traj, 10.0, control_dt=0.01, callback=s.callback)
        done = s.finish(res, wait=False)
    np.testing.assert_array_equal(res.q, ref.q)
    assert done["errors"] and "viewer" not in done
    err = capsys.readouterr().err
    assert "rbfnn: warning: The Meshcat viewer will listen on 192.0.2.1" in err
    assert "rbfnn: warning: The live view could not start" in err


def test_cli_finish_for_paper(paper, tmp_path):
    robot, _traj, res = paper
    args = parse(["--html", str(tmp_path / "p.html")])
    done = viewer.finish(args, robot, {"PID": res}, out=tmp_path)
    assert done["html"].is_file() and "report" not in done


# ---------------------------------------------------------------------- rbfnn view
def rbfnn_cmd(*argv, **kw):
    return subprocess.run(
        [sys.executable, "-m", "rbfnn.cli", *argv], capture_output=True, text=True, **kw
    )


def test_rbfnn_view_writes_html(paper, tmp_path):
    f = paper[2].save(tmp_path / "run.npz")
    out = rbfnn_cmd("view", str(f), "--html", str(tmp_path / "v.html"), "--speed", "2")
    assert out.returncode == 0, out.stderr
    assert "Wrote the replay to" in out.stdout and (tmp_path / "v.html").is_file()


def test_rbfnn_view_errors_are_one_line(tmp_path, ur5):
    out = rbfnn_cmd("view", str(tmp_path / "nope.npz"))
    assert out.returncode == 2 and out.stderr.startswith("rbfnn: error:")
    assert "no such result file" in out.stderr and "Traceback" not in out.stderr
    res = ur5[2].truncated(len(ur5[2]))
    res.meta = dict(res.meta, robot="no_such_robot_anywhere", urdf=None)
    f = res.save(tmp_path / "ur5.npz")
    out = rbfnn_cmd("view", str(f), "--html", str(tmp_path / "x.html"))
    assert out.returncode == 2 and "--robot NAME_OR_URDF" in out.stderr
    assert "'robot' parameter" not in out.stderr  # options, not Python, on the command line


def test_viewer_error_is_exported_like_the_other_errors():
    assert rbfnn.ViewerError is ViewerError and "ViewerError" in rbfnn.__all__


def test_robot_is_rebuilt_from_meta_with_its_locks(tmp_path):
    """A locked registered arm, a seeded chain and a user's URDF (locked too) come back as run."""
    from rbfnn.viz.replay import resolve_robot

    urdf = tmp_path / "my_arm.urdf"
    urdf.write_text(rbfnn.robots.PAPER_URDF.read_text())
    arms = [
        rbfnn.robots.load("panda", lock_joints=["panda_joint7"]),
        rbfnn.robots.load("chain3:3"),
        rbfnn.robots.load(urdf, lock_joints={"joint2": 0.4}),
    ]
    runs = {}
    for arm in arms:
        res = rbfnn.simulate(arm, "pd", arm_reference(arm, 0.1), 0.02, control_dt=0.01)
        rob = resolve_robot(None, {"run": res})
        assert (rob.name, rob.nq, rob.locked) == (arm.name, arm.nq, arm.locked)
        assert rob.joint_names == arm.joint_names
        runs[arm.name] = res
    assert rob.urdf_path == urdf.resolve()
    # --lock adds to the run's locks (here one too many: the message says which).
    with pytest.raises(ParameterError, match=r"'chain3-s3' locks \['joint1'\], which the run"):
        resolve_robot(None, {"run": runs["chain3-s3"]}, lock_joints=["joint1"], cli=True)


def test_a_users_file_named_like_a_registered_arm_is_rebuilt_from_that_file(tmp_path):
    """A modified copy of paper_2dof.urdf is named paper_2dof too: the replay must draw it."""
    from rbfnn.viz.replay import resolve_robot

    mine = tmp_path / "paper_2dof.urdf"
    text = rbfnn.robots.PAPER_URDF.read_text()
    assert text.count('xyz="0.35 0 0"') >= 1
    mine.write_text(text.replace('xyz="0.35 0 0"', 'xyz="0.9 0 0"'))
    arm = rbfnn.robots.load(mine)
    assert arm.name == "paper_2dof"
    res = rbfnn.simulate(arm, "pd", arm_reference(arm, 0.1), 0.02, control_dt=0.01)
    rob = resolve_robot(None, {"run": res})
    assert rob.urdf_path == mine.resolve()
    np.testing.assert_allclose(
        [p.translation for p in rob.model.jointPlacements],
        [p.translation for p in arm.model.jointPlacements],
    )
    # The file gone (a result moved to another machine): the registry arm by its path's tail.
    mine.unlink()
    assert resolve_robot(None, {"run": res}).urdf_path == rbfnn.robots.PAPER_URDF


def test_rbfnn_view_rebuilds_a_locked_seeded_chain_and_names_lock_when_missing(tmp_path):
    run = rbfnn_cmd(
        "run", "--robot", "chain3:3", "--lock", "joint2", "--controller", "pd",
        "--duration", "0.2", "--quiet", "--out", str(tmp_path / "c"),
    )  # fmt: skip
    assert run.returncode == 0, run.stderr
    f = str(tmp_path / "c" / "result.npz")
    out = rbfnn_cmd("view", f, "--html", str(tmp_path / "c.html"))
    assert out.returncode == 0, out.stderr
    # The arm given without the run's lock: the message names the option that fixes it.
    out = rbfnn_cmd("view", f, "--robot", "chain3-s3", "--html", str(tmp_path / "x.html"))
    assert out.returncode == 2 and "The run locked ['joint2']" in out.stderr
    assert "add --lock joint2" in out.stderr and "Traceback" not in out.stderr
    out = rbfnn_cmd(
        "view", f, "--robot", "chain3:3", "--lock", "joint2", "--html", str(tmp_path / "y.html")
    )
    assert out.returncode == 0, out.stderr


def test_rbfnn_view_labels_runs_by_controller_or_folder(paper, tmp_path):
    from rbfnn.commands.view import run_labels

    robot, traj, res = paper
    other = rbfnn.simulate(robot, "mbff", traj, 2.0, control_dt=0.01)
    files = []
    for folder, r in (("a-pid", res), ("a-mbff", other)):
        files.append(str(r.save(tmp_path / folder / "result.npz")))
    out = rbfnn_cmd("view", *files, "--html", str(tmp_path / "v.html"))
    assert out.returncode == 0, out.stderr
    title = re.search(r"<title>(.*?)</title>", (tmp_path / "v.html").read_text()).group(1)
    assert "pid, mbff on paper_2dof" in title
    # Same controller: the folders tell them apart; same folder names too: numbered.
    assert run_labels(["x-pid/result.npz", "y-pid/result.npz"], [res, res]) == ["x-pid", "y-pid"]
    assert run_labels(["a/pid/result.npz", "b/pid/result.npz"], [res, res]) == ["pid", "pid-2"]
    bare = res.truncated(len(res))
    bare.meta = {}
    assert run_labels(["ur5-ctc/result.npz", "mine.npz"], [bare, bare]) == ["ur5-ctc", "mine"]
    # rbfnn run's results name the controller asked for: rbfnn-o, not the class's "rbfnn".
    asked = res.truncated(len(res))
    asked.meta = {**res.meta, "experiment": {"controller": "rbfnn-o"}}
    assert run_labels(["r/result.npz"], [asked]) == ["rbfnn-o"]


def test_html_and_report_say_when_only_the_end_of_a_run_is_shown(paper, tmp_path, capsys):
    f = paper[2].save(tmp_path / "run.npz")
    out = rbfnn_cmd("view", str(f), "--html", str(tmp_path / "v.html"), "--speed", "0.1")
    assert out.returncode == 0, out.stderr
    assert "Replay: showing the last 6.66333 s of 9.99 s" in out.stdout
    assert "--window T0,T1, or a faster --speed" in out.stdout
    args = parse(["--report", str(tmp_path / "r.html"), "--view-speed", "0.1"])
    viewer.finish(args, paper[0], {"PID": paper[2]}, out=tmp_path)
    said = capsys.readouterr().out
    assert "Replay: showing the last 6.66333 s" in said and "--view-window T0,T1" in said


def test_report_tables_and_figures_give_each_joint_its_unit():
    from rbfnn.viz.report import metrics_tables

    m = {"run": {"MATE": [0.1, 0.2], "MAAE": [1.0, 2.0]}}
    page = metrics_tables(m, [("rad", "N m"), ("m", "N")])
    assert "MATE<sub>2</sub> (m)" in page and "MAAE<sub>1</sub> (N m)" in page
    page = metrics_tables(m, [("rad", "N m")] * 2)
    assert "<caption>MATE (rad)</caption>" in page and "<caption>MAAE (N m)</caption>" in page


@pytest.mark.parametrize("started", [signal.SIG_DFL, signal.SIG_IGN])
def test_rbfnn_view_serves_until_interrupted(paper, tmp_path, started):
    """Ctrl-C stops it, also when started with SIGINT ignored (a background job of a script)."""
    f = paper[2].save(tmp_path / "run.npz")
    proc = subprocess.Popen(
        [sys.executable, "-m", "rbfnn.cli", "view", str(f), "--host", "127.0.0.2", "--port", "0"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, started),
    )
    try:
        line = proc.stdout.readline()
        m = re.search(r"(http://127\.0\.0\.2:(\d+)/static/)", line)
        assert m, line + proc.stderr.read() if proc.poll() is not None else line
        assert b"MeshCat.Viewer" in get(m.group(1))
        assert "Serving; press Ctrl-C to stop." in proc.stdout.readline()
        proc.send_signal(signal.SIGINT)
        # communicate drains both pipes: a child that writes after the signal cannot block
        _, err = proc.communicate(timeout=30)
        assert proc.returncode == 0, err
        with pytest.raises(urllib.error.URLError):
            get(m.group(1), timeout=2)
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.wait()


def test_replay_of_a_result_with_non_finite_rows_stays_finite(paper):
    robot, _, res = paper
    bad = res.truncated(len(res))
    bad.q = bad.q.copy()
    bad.q[0] = np.inf
    bad.q[300:400] = np.nan  # as a diverged run's last samples can be
    cmds = decode_page(viz_api.replay_page(bad, robot)[0])

    def numbers(x):
        if isinstance(x, float):
            yield x
        elif isinstance(x, dict):
            for v in x.values():
                yield from numbers(v)
        elif isinstance(x, list):
            for v in x:
                yield from numbers(v)

    moved = [c for c in cmds if c["type"] in ("set_transform", "set_animation", "set_property")]
    assert all(np.isfinite(v) for c in moved for v in numbers(c))


@pytest.mark.parametrize(
    "path", ["/meshcat/rbfnn/live/arm/00_link", "/meshcat/" + "x" * 40, "/" + "y" * 300]
)
def test_fast_transform_packing_equals_meshcats(path):
    from meshcat.commands import SetTransform
    from meshcat.path import Path as MPath

    from rbfnn.viz.windows import TransformPacker, pack

    T = np.random.default_rng(1).normal(size=(4, 4))
    assert TransformPacker(path)(T) == pack(
        SetTransform(T, MPath(tuple(path.strip("/").split("/"))))
    )


def test_a_batch_reaches_the_scene_and_a_bad_one_is_refused(server):
    from rbfnn.viz.windows import ServerWindow, TransformPacker

    win = ServerWindow(server.zmq_url, server.url, timeout=5)
    batch = [TransformPacker(f"/meshcat/probe{i}")(np.eye(4) * (i + 1)) for i in range(3)]
    win.send_batch(batch)
    win.flush()
    scene = win.request(b"get_scene").decode()  # what a browser opening now would receive
    for _, _, body in batch:
        assert base64.b64encode(body).decode() in scene
    win._send([b"", b"rbfnn_batch", b"\xc1"])  # not msgpack
    with pytest.raises(ViewerError, match="refused a command"):
        win.flush()
    win.close()
    assert server.alive


def test_a_tool_path_run_draws_its_path_beside_the_trail(tmp_path):
    """The replay of a circle run draws the circle (from the desired motion) where forward
    kinematics of the reference puts the tool frame."""
    from rbfnn.experiment import ExperimentConfig, build
    from rbfnn.trajectories.toolpath import frame_positions

    exp = build(ExperimentConfig(robot="ur5", controller="pd", trajectory="circle", period=2.0,
                                 duration=2.5, rate=200.0))  # fmt: skip
    res = exp.run()
    page, _, _ = viz_api.replay_page(res, exp.robot)
    cmds = decode_page(page)
    paths = [c for c in cmds if c["type"] == "set_object" and c["path"].endswith("/tool_path")]
    assert len(paths) == 1
    data = paths[0]["object"]["geometries"][0]["data"]["attributes"]["position"]
    pts = np.frombuffer(data["array"].data, dtype=np.float32).reshape(-1, 3)
    ref = exp.trajectory
    center = np.asarray(ref.path.center)
    # Every point is on the circle: 0.1 m from its centre, in its horizontal plane.
    np.testing.assert_allclose(np.linalg.norm(pts[:, :2] - center[:2], axis=1), 0.1, atol=1e-5)
    np.testing.assert_allclose(pts[:, 2], center[2], atol=1e-5)
    assert len(frame_positions(exp.robot, ref.q0[None], ref.frame)) == 1
    # A joint-space run draws none.
    plain = rbfnn.simulate(exp.robot, "pid", exp.trajectory, 0.5, control_dt=0.005)
    cmds = decode_page(viz_api.replay_page(plain, exp.robot)[0])
    assert not [c for c in cmds if c["type"] == "set_object" and c["path"].endswith("/tool_path")]


def test_a_link_closer_than_its_clearance_shows_red_at_those_frames(tmp_path):
    """UR5's reference of seed 0 goes below the plane its base stands on (run with
    allow_collision): the replay draws the check's shapes in red with a visibility track,
    shown at a frame exactly where the check (rbfnn.trajectories.clearance.near_shapes,
    computed again here) finds that shape closer than its clearance and hidden where it does
    not."""
    from rbfnn.experiment import ExperimentConfig, build
    from rbfnn.trajectories.clearance import near_shapes

    cfg = ExperimentConfig(robot="ur5", controller="pd", duration=1.0, seed=0,
                           allow_collision=True)  # fmt: skip
    with pytest.warns(UserWarning, match="below the floor"):
        exp = build(cfg)
    res = exp.run()
    page, _info, _ = viz_api.replay_page(res, exp.robot, fps=10)
    cmds = decode_page(page)
    anim = next(c for c in cmds if c["type"] == "set_animation")
    clips = {a["path"]: a["clip"] for a in anim["animations"]}
    near_clips = {p: c for p, c in clips.items() if "/near/" in p}
    assert near_clips, "no shape drawn in red"
    k = next(iter(near_clips))
    shape = int(k.rsplit("/", 1)[1])
    tracks = {tr["name"]: tr["keys"] for tr in near_clips[k]["tracks"]}
    shown = np.array([key["value"] for key in tracks[".visible"]], dtype=bool)
    idx = np.round(np.linspace(0, len(res.t) - 1, len(shown))).astype(int)
    near, _ = near_shapes(exp.robot, np.asarray(res.q)[idx])
    assert shown.any() and (shown == near[:, shape]).mean() > 0.9


def test_the_replay_draws_the_floor_and_the_surroundings(tmp_path):
    """Panda with a cell file: the floor slab at the plane its base stands on, Meshcat's grid
    hidden, and each obstacle where the file puts it."""
    from rbfnn.experiment import ExperimentConfig, build
    from rbfnn.trajectories.clearance import default_floor

    cell = tmp_path / "cell.toml"
    cell.write_text('[[sphere]]\nname = "lamp"\nradius = 0.1\ncenter = [0.3, 0.5, 0.6]\n'
                    '[[box]]\nsize = [0.2, 0.2, 0.2]\ncenter = [0.6, 0.0, 0.1]\n')  # fmt: skip
    exp = build(ExperimentConfig(robot="panda", controller="pd", duration=0.2,
                                 surroundings=str(cell)))  # fmt: skip
    cmds = decode_page(viz_api.replay_page(exp.run(), exp.robot)[0])
    objects = {c["path"]: c for c in cmds if c["type"] == "set_object"}
    moves = {c["path"]: c["matrix"] for c in cmds if c["type"] == "set_transform"}
    assert "/meshcat/rbfnn/surroundings/0" in objects and "/meshcat/rbfnn/surroundings/1" in objects
    # The file's boxes come first, then its spheres.
    for k, centre in ((0, [0.6, 0.0, 0.1]), (1, [0.3, 0.5, 0.6])):
        M = np.reshape(moves[f"/meshcat/rbfnn/surroundings/{k}"], (4, 4)).T
        np.testing.assert_allclose(M[:3, 3], centre, atol=1e-6)
    from rbfnn.robots.collision_cache import clearance_model

    z = default_floor(exp.robot, clearance_model(exp.robot)[0])
    floor = np.reshape(moves["/meshcat/rbfnn/floor"], (4, 4)).T
    assert floor[2, 3] == pytest.approx(z - 0.005, abs=1e-6)  # the slab's top is the floor
    hidden = [c for c in cmds if c["type"] == "set_property" and c["path"] == "/Grid"]
    assert hidden and hidden[-1]["value"] is False
