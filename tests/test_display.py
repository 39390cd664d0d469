"""Results that show themselves (:mod:`ppp_pin.display`): plot(), to_pandas(), _repr_html_().

The table is compared with the ``NAME.npz`` file the result writes (read back with numpy), the
scope's lines with the simulation's arrays, the embedded page with the viewer's own page and
its size with the 2 MB budget; the robots' joint types are written here from their cards.
"""

from __future__ import annotations

import base64
import html
import io
import json
import re
import sys

import numpy as np
import pytest
from _browser import LocalPage, chromium_context, requires_chromium, wait_for_vertices

import ppp_pin
from ppp_pin import display, dynamics, experiments, run_summary, viewer
from ppp_pin.errors import MissingExtraError
from ppp_pin.experiments import ExperimentResult, ExperimentSpec, RunConfig
from ppp_pin.robots import resolve_robot
from ppp_pin.sim import simulate

pd = pytest.importorskip("pandas", reason="to_pandas() needs the notebooks/test extra's pandas")


@pytest.fixture(scope="module")
def rrp():
    return resolve_robot("rrp")  # urdf/rrp.toml: revolute q1, revolute q2, prismatic d3


@pytest.fixture(scope="module")
def bare(rrp):
    """A user's own law on the RRP: PD + gravity towards q_d, logging q_d."""
    q_d = np.array([0.5, -0.4, 0.1])

    def law(t, q, dq, h_e):
        tau = dynamics.gravity(rrp, q) + np.diag([60.0, 40.0, 400.0]) @ (q_d - q) - np.diag(
            [12.0, 8.0, 60.0]
        ) @ dq
        return tau, {"q_d": q_d}

    return simulate(rrp, law, np.zeros(3), duration=1.0)


def _per_sample(arrays, n):
    return {k: np.asarray(v) for k, v in arrays.items() if np.ndim(v) >= 1 and len(v) == n}


@pytest.mark.parametrize("name", ["adaptive_1dof", "compliance_contact"])
def test_to_pandas_columns_equal_the_npz_arrays(name, tmp_path):
    result = experiments.run(name, duration=0.5)
    result.save(tmp_path, plot=False)
    with np.load(tmp_path / f"{name}.npz") as npz:
        saved = {key: npz[key] for key in npz.files}
    frame = result.to_pandas()
    t = saved.pop("t")
    assert frame.index.name == "t [s]"
    np.testing.assert_array_equal(frame.index.to_numpy(), t)
    arrays = _per_sample(saved, len(t))
    used = []
    for key, values in arrays.items():
        mine = [c for c in frame.columns if c.startswith(f"{key}[")]
        table = values.reshape(len(t), -1)
        assert len(mine) == table.shape[1], key
        np.testing.assert_array_equal(frame[mine].to_numpy(), table, err_msg=key)
        assert all(re.fullmatch(rf"{key}\[[^\]]+\] \[[^\]]+\]", c) for c in mine), mine
        used += mine
    assert sorted(used) == sorted(frame.columns)  # nothing but the npz arrays
    if name == "adaptive_1dof":  # θ (p,) is not per sample: in attrs
        np.testing.assert_array_equal(frame.attrs["theta"], saved["theta"])
        # the 1-DoF link I q̈ + F q̇ + G sin q = τ (§8.2): I [kg m²], F [N m s], G [N m]
        assert [c for c in frame.columns if c.startswith("theta_hat")] == [
            "theta_hat[I] [kg m²]", "theta_hat[F] [N m s]", "theta_hat[G] [N m]"
        ]
    else:  # the PPP: three prismatic joints d1 d2 d3, forces in N
        for column in ("q[d1] [m]", "dq[d2] [m/s]", "tau[d3] [N]", "x[y] [m]", "h_e[y] [N]"):
            assert column in frame.columns


def test_bare_simulation_table_and_scope_in_the_joint_units(bare):
    frame = bare.to_pandas()
    for column in ("q[q1] [rad]", "q[d3] [m]", "dq[q2] [rad/s]", "dq[d3] [m/s]",
                   "tau[q1] [N m]", "tau[d3] [N]", "q_d[q2] [rad]"):  # fmt: skip
        assert column in frame.columns
    np.testing.assert_array_equal(frame["q[q2] [rad]"].to_numpy(), bare.q[:, 1])
    figure = bare.plot()
    labels = [axis.get_ylabel() for axis in figure.axes]
    assert labels == ["q1 [rad]", "q2 [rad]", "d3 [m]", "τ1 [N m]", "τ2 [N m]", "τ3 [N]"]
    for j in range(3):  # the position panels draw q and the logged q_d
        lines = figure.axes[j].get_lines()
        np.testing.assert_array_equal(lines[0].get_ydata(), bare.q[:, j])
        np.testing.assert_array_equal(lines[1].get_ydata(), bare.signals["q_d"][:, j])
        np.testing.assert_array_equal(figure.axes[3 + j].get_lines()[0].get_ydata(), bare.tau[:, j])


def test_to_pandas_without_pandas_names_the_extra(bare, monkeypatch):
    monkeypatch.setitem(sys.modules, "pandas", None)  # import pandas raises ImportError
    with pytest.raises(MissingExtraError, match=r"'notebooks' extra") as caught:
        bare.to_pandas()
    assert isinstance(caught.value, ImportError)


def _parts(text):
    """(escaped lines, PNG bytes, srcdoc unescaped) of a result's HTML."""
    lines = re.findall(r'<p class="ppp-pin-line">(.*?)</p>', text)
    png = base64.b64decode(re.search(r'src="data:image/png;base64,([^"]+)"', text).group(1))
    view = re.search(r'<iframe class="ppp-pin-view"[^>]* srcdoc="([^"]*)"', text)
    return lines, png, None if view is None else html.unescape(view.group(1))


_UUID = re.compile(r"^[0-9a-f]{8}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{12}$")


def _scene(page):
    """The meshcat commands a page replays, unpacked, with meshcat's random uuids blanked."""
    import umsgpack

    def blank(value):
        if isinstance(value, dict):
            return {k: blank(v) for k, v in value.items()}
        if isinstance(value, list):
            return [blank(v) for v in value]
        return "<uuid>" if isinstance(value, str) and _UUID.match(value) else value

    encoded = re.search(r"var commands = (\[.*?\]);", page).group(1)
    return [blank(umsgpack.unpackb(base64.b64decode(c))) for c in json.loads(encoded)]


def _png_size(png):
    from PIL import Image

    assert png.startswith(b"\x89PNG\r\n\x1a\n")
    return Image.open(io.BytesIO(png)).size


def test_experiment_html_has_title_summary_theory_scope_and_view():
    result = experiments.run("joint_pd_gravity", duration=1.0)
    text = result._repr_html_()
    assert html.escape(f"{result.title} (joint_pd_gravity)") in text
    lines, png, page = _parts(text)
    assert lines[0] == html.escape(run_summary.summarize(result).lines()[0])
    assert lines[-1].startswith("theory: settling (2 %): predicted")
    width, height = _png_size(png)
    assert width > 400 and height > 200
    # The viewer's standalone page of the run at 30 frames/s, inlined whole.
    robot = ppp_pin.load_robot()
    expected = viewer.animation_html(
        robot, fps=30.0, title=result.title, **viewer.experiment_motion(result, robot)
    )
    assert page.count("<script>") == expected.count("<script>")
    assert _scene(page) == _scene(expected)
    assert len(html.escape(page).encode()) <= display.MAX_VIEW_BYTES


def test_theory_line_is_the_runs_own_configuration():
    """An override changes the theory: K_P of the run, not the report's."""
    default = experiments.run("joint_pd_gravity", duration=1.0)
    stiffer = experiments.run("joint_pd_gravity", duration=1.0, Kp=[900.0, 900.0, 900.0])
    from ppp_pin import analysis, theory

    line = _parts(stiffer._repr_html_())[0][-1]  # the last line of the view
    assert line != _parts(default._repr_html_())[0][-1]
    line = html.unescape(line)

    found = analysis.analyze("joint_pd_gravity", duration=1.0, Kp=[900.0, 900.0, 900.0])
    assert line == theory.Beside(found, analysis.compare(found, stiffer)).line()


def test_a_users_own_experiment_displays_itself(tmp_path):
    robot = ppp_pin.load_robot()
    q_d = np.array([0.05, 0.05, 0.05])

    def runner(spec, config):
        sim = simulate(
            robot,
            lambda t, q, dq, h_e: (
                dynamics.gravity(robot, q) + 300.0 * (q_d - q) - 60.0 * dq, {"q_d": q_d}
            ),
            np.zeros(3),
            settings=config,
        )
        return ExperimentResult(spec, "ppp", sim, {"law": "my PD"}, config)

    spec = ExperimentSpec("my_pd", 99, (), "my own PD", lambda **kw: RunConfig(**kw), runner)
    result = spec.run(RunConfig(duration=1.0))
    text = result._repr_html_()
    lines, png, page = _parts(text)
    assert "my own PD (my_pd)" in text
    assert lines[-1] == html.escape("theory: no analysis of 'my_pd'")
    assert _png_size(png)[0] > 0 and page is not None and "ppp_pin_viewers" in page
    assert result.plot().axes[0].get_ylabel() == "d1 [m]"
    np.testing.assert_array_equal(result.to_pandas()["q_d[d2] [m]"].to_numpy(), q_d[1])


def test_bare_simulation_html(bare):
    lines, png, page = _parts(bare._repr_html_())
    assert lines[0] == html.escape(run_summary.summarize(bare.shown()).lines()[0])
    assert "no analysis of &#x27;simulate&#x27;" in lines[-1]  # a result like any other
    assert _png_size(png)[0] > 0
    assert page is not None and "meshcat-pane" in page


def test_view_is_decimated_to_fit_and_refused_past_the_minimum(rrp):
    long = simulate(rrp, lambda t, q, dq, h_e: dynamics.gravity(rrp, q) - 2.0 * dq,
                    [0.3, 0.2, 0.05], dq0=[1.0, -1.0, 0.0], duration=20.0, dt=0.01)  # fmt: skip
    motion = viewer.experiment_motion(long.shown(), rrp)
    title = long.shown().title
    full = html.escape(viewer.animation_html(rrp, fps=30.0, title=title, **motion))
    half = html.escape(viewer.animation_html(rrp, fps=15.0, title=title, **motion))
    assert len(half.encode()) < len(full.encode())  # 600 frames hold more than 300
    page, caption = display.view_page(long.shown(), max_bytes=len(full.encode()) - 1)
    assert _scene(html.unescape(page)) == _scene(html.unescape(half))
    assert caption.startswith("3D motion at 15 frames/s")
    page, caption = display.view_page(long.shown(), max_bytes=100_000)  # less than meshcat's bundle
    assert page is None and "more than 0.1 MB" in caption and "2 frames/s" in caption
    assert "even with a box for each mesh" in caption
    text = long._repr_html_()
    assert _scene(_parts(text)[2]) == _scene(html.unescape(full))  # 20 s at 30/s fits 2 MB


@pytest.fixture(scope="module")
def ur5_view():
    result = experiments.run("ur5_joint_inverse_dynamics", duration=0.5)
    return result, *display.view_page(result)


def test_ur5_meshes_past_the_budget_are_drawn_as_their_bounding_boxes(ur5_view):
    result, page, caption = ur5_view
    robot = result.sim.robot
    assert page is not None and len(page.encode()) <= display.MAX_VIEW_BYTES
    assert "each mesh drawn as its bounding box" in caption and "--html" in caption
    with_meshes = html.escape(viewer.animation_html(robot, fps=2.0, **viewer.experiment_motion(
        result, robot)))  # fmt: skip
    assert len(with_meshes.encode()) > display.MAX_VIEW_BYTES  # why the boxes
    boxes = display.bounding_boxes(robot).visual_model.geometryObjects
    meshes = robot.visual_model.geometryObjects
    assert [b.name for b in boxes] == [m.name for m in meshes]
    for box, mesh in zip(boxes, meshes):  # the box holds the mesh's vertices, scaled, tightly
        vertices = np.asarray(mesh.geometry.vertices()) * np.asarray(mesh.meshScale)
        rotation = np.asarray(mesh.placement.rotation)
        np.testing.assert_allclose(box.placement.rotation, rotation, atol=1e-12)
        center = rotation.T @ (box.placement.translation - mesh.placement.translation)
        half = np.asarray(box.geometry.halfSide)
        np.testing.assert_allclose(
            np.abs(vertices - center).max(axis=0), half, rtol=1e-9, atol=1e-9
        )
    text = result._repr_html_()
    assert 'class="ppp-pin-view"' in text and html.escape(caption) in text


@pytest.mark.browser
@requires_chromium
def test_ur5_boxes_are_drawn_in_chromium(ur5_view, tmp_path):
    result, page, _ = ur5_view
    path = tmp_path / "ur5_view.html"
    path.write_text(html.unescape(page), encoding="utf-8")
    visuals = [["meshcat", "pinocchio", "visuals", o.name]
               for o in result.sim.robot.visual_model.geometryObjects]  # fmt: skip
    with chromium_context() as context:
        local = LocalPage(context)
        local.page.goto(path.as_uri())
        local.page.wait_for_function(
            "() => window.viewer !== undefined && viewer.animator.duration > 0"
        )
        counts = wait_for_vertices(local.page, visuals)
        assert len(counts) == len(visuals) and min(counts) > 0  # a box for every link
        assert local.blocked == [] and local.errors == []


def test_to_pandas_tabulates_the_stop_reaction_in_joint_torque_units():
    # The RRP's first joint (revolute) held on its upper stop by 0.3 N m beyond gravity's
    # compensation: the reaction -0.3 N m is a column in N m, equal to the simulation's array.
    pytest.importorskip("pandas")
    from ppp_pin import dynamics
    from ppp_pin.robots import resolve_robot
    from ppp_pin.sim import simulate

    robot = resolve_robot("rrp")
    q0 = robot.q_lower + 0.3 * (robot.q_upper - robot.q_lower)
    q0[0] = robot.q_upper[0]
    push = 0.3 * np.eye(robot.nv)[0]
    sim = simulate(robot, lambda t, q, dq, h_e: dynamics.gravity(robot, q) + push, q0,
                   duration=0.05, dt=1e-3)
    frame = sim.to_pandas()
    column = f"stop_reaction[{robot.joint_names[0]}] [N m]"
    assert column in frame.columns
    np.testing.assert_array_equal(frame[column].to_numpy(), sim.stop_reaction[:, 0])
    assert frame[column].iloc[0] == pytest.approx(-0.3, abs=1e-9)
