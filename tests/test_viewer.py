"""The meshcat viewer: loopback server, live page, standalone pages, in a real headless browser.

What is drawn is read back from the browser (``viewer.scene_tree``) and compared with
Pinocchio's placements computed here on a fresh ``Data``: the viewer's own pose code is not
the reference. Nothing here calls meshcat's ``wait`` or ``get_image`` (they block forever
without a browser).
"""

from __future__ import annotations

import os
import selectors
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pinocchio as pin
import psutil
import pytest
from _browser import (
    LocalPage,
    chromium_context,
    node_matrices,
    render,
    requires_chromium,
    screenshot,
    wait_for_vertices,
)

import ppp_pin
from ppp_pin import viewer
from ppp_pin.cli import main
from ppp_pin.environment import ElasticPlane
from ppp_pin.errors import (
    DimensionError,
    InvalidArgumentError,
    NonFiniteError,
    ResultFileError,
    ViewerError,
)

TOL = 1e-5  # [m] and [-]: three.js keeps matrices in float32 after a quaternion round trip


@pytest.fixture(scope="module")
def ppp():
    return ppp_pin.load_robot()


@pytest.fixture(scope="module")
def ur5():
    root = ppp_pin.robot.example_robot_data_dir() / "example-robot-data/robots"
    return ppp_pin.load_robot(root / "ur_description/urdf/ur5_robot.urdf", ee_frame="tool0")


def sweep(robot, duration=1.0, dt=1e-3):
    """A straight line in joint space inside the limits: t (N,), q (N, nq)."""
    t = np.arange(0.0, duration + dt / 2, dt)
    lower = np.where(np.isfinite(robot.q_lower), robot.q_lower, -np.pi)
    upper = np.where(np.isfinite(robot.q_upper), robot.q_upper, np.pi)
    s = (t / duration)[:, None]
    return t, lower + (upper - lower) * (0.3 + 0.4 * s)


def reference(robot, q):
    """Pinocchio's placements at q, on fresh data: {geometry name: 4x4 · scale}, oMf[ee]."""
    data = robot.model.createData()
    geometry_data = pin.GeometryData(robot.visual_model)
    pin.framesForwardKinematics(robot.model, data, q)
    pin.updateGeometryPlacements(robot.model, data, robot.visual_model, geometry_data)
    visuals = {
        obj.name: geometry_data.oMg[i].homogeneous @ np.diag([*obj.meshScale, 1.0])
        for i, obj in enumerate(robot.visual_model.geometryObjects)
    }
    return visuals, data.oMf[robot.ee_frame_id].homogeneous


def visual_paths(robot):
    return [["meshcat", "pinocchio", "visuals", o.name] for o in robot.visual_model.geometryObjects]


def ee_path(robot):
    return ["meshcat", "pinocchio", "frames", robot.model.frames[robot.ee_frame_id].name]


def assert_drawn_at(page, robot, q):
    """Every visual geometry node and the EE triad sit at Pinocchio's placement for q."""
    visuals, oMee = reference(robot, q)
    drawn = node_matrices(page, [*visual_paths(robot), ee_path(robot)])
    assert all(m is not None for m in drawn), "a link or the EE frame is missing from the scene"
    for (name, expected), matrix in zip(visuals.items(), drawn):
        np.testing.assert_allclose(matrix, expected, atol=TOL, err_msg=name)
    np.testing.assert_allclose(drawn[-1], oMee, atol=TOL, err_msg="end-effector frame")


def sample_at(t, time_s):
    """Index of the sample a zero-order hold shows at time_s."""
    return int(np.flatnonzero(t <= time_s + 1e-9)[-1])


def seek(page, time_s):
    page.evaluate("(time) => { viewer.animator.pause(); viewer.animator.seek(time); }", time_s)


def listening(pid):
    """(ip, port) of every listening TCP socket of process pid."""
    return {
        (c.laddr.ip, c.laddr.port)
        for c in psutil.Process(pid).net_connections(kind="tcp")
        if c.status == psutil.CONN_LISTEN
    }


def free_port():
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def refuses(port):
    with socket.socket() as client:
        return client.connect_ex(("127.0.0.1", port)) != 0


# --------------------------------------------------------------------------- no browser


def test_frame_indices_hold_the_last_sample_and_reach_the_end():
    t = np.arange(0.0, 1.0005, 1e-3)
    indices = viewer.frame_indices(t, 30.0)
    assert len(indices) == 31  # 0, 1/30, ..., 30/30 = 1 s
    for k, index in enumerate(indices):
        assert index == sample_at(t, k / 30.0)
    assert indices[-1] == len(t) - 1
    for bad in (0.0, -30.0, np.nan, np.inf, "30", True):
        with pytest.raises(InvalidArgumentError, match=r"fps must be a finite number > 0"):
            viewer.frame_indices(t, bad)


def test_motion_is_checked_against_the_robot(ppp):
    t, q = sweep(ppp, duration=0.1)
    with pytest.raises(DimensionError, match=r"q must have shape \(101, 3\).*\(101, 2\)"):
        viewer.Motion.checked(ppp, t, q[:, :2])
    bad = q.copy()
    bad[3, 1] = np.nan
    with pytest.raises(NonFiniteError, match="q holds NaN"):
        viewer.Motion.checked(ppp, t, bad)
    with pytest.raises(InvalidArgumentError, match="t must be strictly increasing"):
        viewer.Motion.checked(ppp, t[::-1], q)
    motion = viewer.Motion.checked(ppp, t, q, x_d=[0.1, 0.2, 0.3])
    assert motion.x_d.shape == (len(t), 3)


def test_export_html_writes_a_whole_page_with_the_usual_mode_or_a_result_file_error(ppp, tmp_path):
    t, q = sweep(ppp, duration=0.1)
    path = viewer.export_html(ppp, tmp_path / "sub" / "page.html", t, q)
    umask = os.umask(0o022)
    os.umask(umask)
    assert path.stat().st_mode & 0o777 == 0o666 & ~umask
    assert path.read_text(encoding="utf-8").rstrip().endswith("</html>")
    with pytest.raises(ResultFileError, match=r"cannot write the page to .*: it is a directory"):
        viewer.export_html(ppp, tmp_path, t, q)
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(ResultFileError, match=r"cannot write the page to .*file/page\.html"):
        viewer.export_html(ppp, blocker / "page.html", t, q)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file", "sub"]
    assert [p.name for p in (tmp_path / "sub").iterdir()] == ["page.html"]


def test_server_listens_on_loopback_only_and_leaves_nothing_behind():
    own = os.getpid()
    before = listening(own)
    with viewer.LoopbackServer(free_port()) as server:
        assert server.zmq_url.startswith("ipc://")  # no TCP port for the commands
        private = Path(server.zmq_url.removeprefix("ipc://")).parent
        assert private.stat().st_mode & 0o777 == 0o700
        assert listening(own) - before == {("127.0.0.1", server.port)}
        assert server.web_url == f"http://127.0.0.1:{server.port}/static/"
        assert psutil.Process(own).children() == []  # a thread, not a process
    assert listening(own) - before == set()
    assert refuses(server.port)
    assert not private.exists()
    assert not server.running
    assert "ppp-pin-meshcat" not in [thread.name for thread in threading.enumerate()]


@pytest.mark.parametrize("blocker_address", ["127.0.0.1", "0.0.0.0"])
def test_server_moves_to_a_free_port_when_the_first_is_taken(blocker_address):
    with socket.socket() as blocker:
        blocker.bind((blocker_address, 0))
        blocker.listen()
        taken = blocker.getsockname()[1]
        with viewer.LoopbackServer(taken) as server:
            assert server.port > taken
    with pytest.raises(ViewerError, match="port must be an integer"):
        viewer.LoopbackServer(0)


def test_default_port_7000_taken_gives_another():
    with socket.socket() as blocker:
        blocker.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # past TIME_WAIT
        try:
            blocker.bind(("127.0.0.1", 7000))
            blocker.listen()
        except OSError:
            pass  # something else holds 7000 already: the same situation
        with viewer.LoopbackServer() as server:
            assert server.port != 7000
            assert server.port > 7000


def test_page_holds_the_contact_markers_without_a_server(ppp):
    t, q = sweep(ppp, duration=0.5)
    plane = ElasticPlane(stiffness=1e3, normal=(0, 1, 0), rest_position=(0, 0.3, 0))
    h_e = np.outer(np.linspace(0, 10, len(t)), plane.n)
    commands = viewer.animation_commands(
        ppp, t, q, x_d=np.tile([0, 0.3, 0.2], (len(t), 1)), environment=plane, h_e=h_e
    )
    blob = b"".join(commands)
    for node in (b"/meshcat/ppp_pin/contact_plane", b"/meshcat/ppp_pin/contact_force/shaft"):
        assert node in blob
    assert b"set_animation" in blob
    assert psutil.Process().children() == []


def test_cli_interrupt_stops_the_live_server(tmp_path):
    process = subprocess.Popen(
        [sys.executable, "-m", "ppp_pin", "view", "joint_pd_gravity", "--loop"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        env={**os.environ, "PYTHONWARNINGS": "ignore"},
    )
    try:
        url = read_url(process)
        port = int(url.split(":")[2].split("/")[0])
        assert all(ip == "127.0.0.1" for ip, _ in listening(process.pid))
        assert psutil.Process(process.pid).children(recursive=True) == []
        process.send_signal(signal.SIGINT)
        assert process.wait(timeout=20) == 130
        assert b"interrupted" in process.stderr.read()
        assert refuses(port)
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
        process.stdout.close()
        process.stderr.close()


def read_url(process, timeout=60.0):
    """The viewer URL the command prints (reads stdout without blocking past timeout)."""
    selector = selectors.DefaultSelector()
    selector.register(process.stdout, selectors.EVENT_READ)
    deadline = time.monotonic() + timeout
    text = b""
    while b"/static/" not in text:
        remaining = deadline - time.monotonic()
        if remaining <= 0 or not selector.select(remaining):
            raise AssertionError(f"no URL printed within {timeout} s; got {text!r}")
        chunk = os.read(process.stdout.fileno(), 4096)
        if not chunk:
            raise AssertionError(f"the command exited before printing a URL: {text!r}")
        text += chunk
    selector.close()
    line = next(line for line in text.decode().splitlines() if "/static/" in line)
    return next(word for word in line.split() if word.startswith("http://"))


# --------------------------------------------------------------------------- browser


@pytest.fixture(scope="module")
def browser():
    with chromium_context() as context:
        yield context


@pytest.fixture
def local_page(browser):
    page = LocalPage(browser)
    yield page
    page.close()


@pytest.mark.browser
@requires_chromium
def test_exported_experiment_page_plays_offline(tmp_path, ppp, local_page, browser):
    html = tmp_path / "joint_pd_gravity.html"
    assert main(["view", "joint_pd_gravity", "--html", str(html), "--fps", "20"]) == 0
    result = ppp_pin.experiments.run("joint_pd_gravity")
    t, q = result.sim.t, result.sim.q
    browser.set_offline(True)
    try:
        page = local_page.page
        page.goto(html.as_uri())
        page.wait_for_function("() => window.viewer !== undefined && viewer.animator.duration > 0")
        assert local_page.blocked == [] and local_page.errors == []
        wait_for_vertices(page, visual_paths(ppp))
        assert page.evaluate("viewer.animator.duration") == pytest.approx(t[-1], abs=1 / 20)
        # It plays by itself: wait until the clock has moved, then the robot has moved.
        page.wait_for_function("() => viewer.animator.time > 0.5")
        for time_s in (0.0, 0.25, 1.0, t[-1]):
            seek(page, time_s)
            assert_drawn_at(page, ppp, q[sample_at(t, time_s)])
        seek(page, 0.0)
        start = node_matrices(page, [ee_path(ppp)])[0]
        seek(page, t[-1])
        end = node_matrices(page, [ee_path(ppp)])[0]
        assert np.linalg.norm(end[:3, 3] - start[:3, 3]) > 0.1  # q goes 0 -> (0.1, 0.1, 0.15)
        # The desired point: the end effector at q_d.
        desired = node_matrices(page, [["meshcat", "ppp_pin", "desired_point"]])[0]
        _, oMee_d = reference(ppp, result.sim.signals["q_d"][-1])
        np.testing.assert_allclose(desired[:3, 3], oMee_d[:3, 3], atol=TOL)
        # A screenshot differs from the same view with the scene hidden.
        render(page)
        drawn = screenshot(page)
        page.evaluate('() => { viewer.scene_tree.find(["meshcat"]).object.visible = false; }')
        render(page)
        empty = screenshot(page)
        changed = np.any(np.abs(drawn.astype(int) - empty.astype(int)) > 30, axis=2).mean()
        assert changed > 0.01, f"only {changed:.2%} of the pixels show the robot"
    finally:
        browser.set_offline(False)


@pytest.mark.browser
@requires_chromium
def test_contact_plane_and_force_arrow(tmp_path, ppp, local_page):
    t, q = sweep(ppp)
    x = np.array([reference(ppp, row)[1][:3, 3] for row in q])
    # Rest position: where the end effector is halfway, so contact starts at t = 0.5 s.
    plane = ElasticPlane(stiffness=2e3, normal=(0.0, 1.0, 0.0), rest_position=x[len(t) // 2])
    h_e = np.array([plane.force(row) for row in x])
    assert h_e[-1, 1] > 0 and not np.any(h_e[: len(t) // 2])
    force_scale = 0.01  # [m/N]
    html = viewer.export_html(
        ppp,
        tmp_path / "contact.html",
        t,
        q,
        x_d=x,
        environment=plane,
        h_e=h_e,
        fps=25.0,
        force_scale=force_scale,
    )
    page = local_page.page
    page.goto(html.as_uri())
    page.wait_for_function("() => window.viewer !== undefined && viewer.animator.duration > 0")
    paths = [
        ["meshcat", "ppp_pin", "contact_plane"],
        ["meshcat", "ppp_pin", "contact_force"],
        ["meshcat", "ppp_pin", "desired_path"],
    ]
    wait_for_vertices(page, [paths[0], paths[2], [*paths[1], "shaft"], [*paths[1], "head"]])
    for time_s in (0.6, 0.8, 1.0):
        seek(page, time_s)
        k = sample_at(t, time_s)
        plane_matrix, arrow, _ = node_matrices(page, paths)
        np.testing.assert_allclose(plane_matrix[:3, 2], plane.n, atol=TOL)  # its normal
        assert plane.penetration(plane_matrix[:3, 3]) == pytest.approx(0.0, abs=0.01)
        # The arrow starts at the end effector, points along h_e, and is |h_e| long.
        np.testing.assert_allclose(arrow[:3, 3], x[k], atol=TOL)
        along = arrow[:3, 1]
        length = np.linalg.norm(along)
        assert length == pytest.approx(force_scale * np.linalg.norm(h_e[k]), rel=1e-4)
        np.testing.assert_allclose(along / length, h_e[k] / np.linalg.norm(h_e[k]), atol=1e-4)
        assert_drawn_at(page, ppp, q[k])
    assert local_page.blocked == [] and local_page.errors == []


@pytest.mark.browser
@requires_chromium
def test_ur5_meshes_at_pinocchio_placements(tmp_path, ur5, local_page):
    t, q = sweep(ur5, duration=0.5)
    html = viewer.export_html(ur5, tmp_path / "ur5.html", t, q, fps=20.0)
    page = local_page.page
    page.goto(html.as_uri())
    page.wait_for_function("() => window.viewer !== undefined && viewer.animator.duration > 0")
    counts = wait_for_vertices(page, visual_paths(ur5))
    assert min(counts) > 100  # Collada meshes, not placeholders
    for time_s in (0.0, 0.5):
        seek(page, time_s)
        assert_drawn_at(page, ur5, q[sample_at(t, time_s)])
    assert local_page.blocked == [] and local_page.errors == []


@pytest.mark.browser
@requires_chromium
def test_live_page_follows_the_motion(ppp, local_page):
    t, q = sweep(ppp, duration=0.5)
    with viewer.live_scene(ppp, t, q, port=free_port()) as (server, scene):
        page = local_page.page
        page.goto(server.web_url)
        page.wait_for_function("() => window.viewer !== undefined")
        wait_for_vertices(page, visual_paths(ppp))
        assert server.browsers == 1
        assert_drawn_at(page, ppp, q[0])
        first = node_matrices(page, [ee_path(ppp)])[0]
        scene.show(len(t) - 1)
        page.wait_for_function(
            "(x) => { const m = viewer.scene_tree.find(['meshcat', 'pinocchio', 'frames',"
            " 'ee']).object.matrix.elements; return Math.abs(m[12] - x) > 1e-6; }",
            arg=float(first[0, 3]),
        )
        assert_drawn_at(page, ppp, q[-1])
        render(page)
        assert screenshot(page).std() > 0
        port = server.port
    assert local_page.blocked == [] and local_page.errors == []
    assert refuses(port)


@pytest.mark.browser
@requires_chromium
def test_cli_view_plays_to_a_browser_then_exits(local_page):
    process = subprocess.Popen(
        [sys.executable, "-m", "ppp_pin", "view", "joint_pd_gravity", "--fps", "10"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        env={**os.environ, "PYTHONWARNINGS": "ignore"},
    )
    try:
        url = read_url(process)
        port = int(url.split(":")[2].split("/")[0])
        assert url == f"http://127.0.0.1:{port}/static/"
        sockets = listening(process.pid)
        assert ("127.0.0.1", port) in sockets
        assert all(ip == "127.0.0.1" for ip, _ in sockets), sockets
        local_page.page.goto(url)
        local_page.page.wait_for_function("() => window.viewer !== undefined")
        assert psutil.Process(process.pid).children(recursive=True) == []
        assert process.wait(timeout=30) == 0  # played the 3 s once, then stopped
        assert refuses(port)
        assert local_page.blocked == []
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
        process.stdout.close()
        process.stderr.close()
