"""The viewer's framing: a camera on the robot and its task, a grid that is a floor.

The box the camera must hold is computed here by yourdfpy (an independent URDF reader and
scene builder, its ``scene.bounds``) plus the task's points; the camera and the grid are read
back from the browser (``viewer.scene_tree``, the three.js camera) of a ``view --html`` page.
"""

from __future__ import annotations

import numpy as np
import pytest
import yourdfpy
from _browser import LocalPage, chromium_context, requires_chromium, wait_for_vertices

import ppp_pin
from ppp_pin import experiments, viewer
from ppp_pin.cli import main
from ppp_pin.robot import urdf_path

NAME = "compliance_contact"  # a task point beyond the robot and a contact plane


@pytest.fixture(scope="module")
def ppp():
    return ppp_pin.load_robot()


def yourdfpy_box(q_rows):
    """Union of yourdfpy's visual scene bounds of the PPP over the configurations."""
    model = yourdfpy.URDF.load(str(urdf_path("ppp")))
    bounds = []
    for q in q_rows:
        model.update_cfg(np.asarray(q))
        bounds.append(np.asarray(model.scene.bounds))
    return np.min([b[0] for b in bounds], axis=0), np.max([b[1] for b in bounds], axis=0)


def expected_box(result):
    """The robot's geometry over the run (the frames the viewer samples) and the task."""
    q = result.sim.q
    samples = np.unique(np.linspace(0, len(q) - 1, viewer._scene.FRAMING_SAMPLES).round())
    lower, upper = yourdfpy_box(q[samples.astype(int)])
    points = [result.sim.signals["x_d"], [result.sim.environment.rest_position]]
    cloud = np.vstack([lower, upper, *points])
    return cloud.min(axis=0), cloud.max(axis=0)


def test_framing_box_is_the_robots_geometry_and_its_task(ppp):
    result = experiments.run(NAME)
    kwargs = viewer.experiment_motion(result, ppp)
    motion = viewer.Motion.checked(ppp, **kwargs)
    frame = viewer.framing(ppp, motion)
    lower, upper = expected_box(result)
    np.testing.assert_allclose(frame.lower, lower, atol=1e-9)
    np.testing.assert_allclose(frame.upper, upper, atol=1e-9)
    # the task point x_d,y = 0.5 m lies beyond the robot: the box reaches it
    assert frame.upper[1] == pytest.approx(0.5)
    # distance: the sphere around the box fills the vertical field of view
    distance = np.linalg.norm(frame.camera - frame.center)
    fov = np.radians(viewer._scene.CAMERA_FOV)
    assert distance == pytest.approx(viewer._scene.FRAME_MARGIN * frame.radius / np.sin(fov / 2))
    # on the robot's side of the contact plane (normal +y, pointing into it)
    plane = result.sim.environment
    assert (frame.camera - np.asarray(plane.rest_position)) @ plane.n < 0
    assert frame.camera[2] > frame.center[2]  # from above
    assert frame.floor == pytest.approx(min(0.0, lower[2]))


# The camera, the grid and the meshcat root in the browser, and the box corners in the
# camera's normalised device coordinates (x, y in [-1, 1] inside the view).
_READ_VIEW = """(corners) => {
  const tree = viewer.scene_tree;
  const root = tree.children["meshcat"].object;
  const grid = tree.children["Grid"].children["<object>"].object;
  viewer.render();
  root.updateWorldMatrix(true, true);
  grid.updateWorldMatrix(true, false);
  const camera = viewer.camera;
  camera.updateWorldMatrix(true, false);
  const inverse = root.matrixWorld.clone().invert();
  const ndc = corners.map((c) => {
    const v = camera.position.clone().set(c[0], c[1], c[2]);
    v.applyMatrix4(root.matrixWorld).project(camera);
    return [v.x, v.y, v.z];
  });
  const cameraInBase = inverse.clone().multiply(camera.matrixWorld);
  const gridInBase = inverse.clone().multiply(grid.matrixWorld);
  return {ndc: ndc, camera: Array.from(cameraInBase.elements),
          grid: Array.from(gridInBase.elements)};
}"""


@pytest.mark.browser
@requires_chromium
def test_view_html_frames_the_box_and_lays_the_grid_as_a_floor(tmp_path, ppp):
    html = tmp_path / f"{NAME}.html"
    assert main(["view", NAME, "--html", str(html), "--fps", "10"]) == 0
    lower, upper = expected_box(experiments.run(NAME))
    center = 0.5 * (lower + upper)
    signs = np.array([[i >> 2 & 1, i >> 1 & 1, i & 1] for i in range(8)], dtype=float)
    corners = lower + signs * (upper - lower)
    with chromium_context() as context:
        local = LocalPage(context)
        page = local.page
        page.goto(html.as_uri())
        page.wait_for_function("() => window.viewer !== undefined")
        wait_for_vertices(page, [["meshcat", "pinocchio", "visuals", "base_link_0"]])
        seen = page.evaluate(_READ_VIEW, [*corners.tolist(), center.tolist()])
        assert local.blocked == [] and local.errors == []
    ndc = np.array(seen["ndc"])
    # every corner of the box inside the view, in front of the camera; the centre in the middle
    assert np.all(np.abs(ndc[:8, :2]) <= 1.0), ndc[:8, :2]
    assert np.all(np.abs(ndc[:8, 2]) < 1.0)
    np.testing.assert_allclose(ndc[8, :2], [0.0, 0.0], atol=1e-4)
    # and it fills the view: the box spans more than half of it one way or the other
    assert max(np.ptp(ndc[:8, 0]), np.ptp(ndc[:8, 1])) > 1.0
    camera = np.array(seen["camera"]).reshape(4, 4).T
    looking = -camera[:3, 2]  # a three.js camera looks along its −z axis
    to_center = center - camera[:3, 3]
    np.testing.assert_allclose(looking, to_center / np.linalg.norm(to_center), atol=1e-4)
    # the grid: horizontal (three.js GridHelper lies in its x-z plane, normal y), at the floor
    # under the robot, wider than the box's footprint
    grid = np.array(seen["grid"]).reshape(4, 4).T
    normal = grid[:3, 1] / np.linalg.norm(grid[:3, 1])
    np.testing.assert_allclose(np.abs(normal), [0.0, 0.0, 1.0], atol=1e-6)
    assert grid[2, 3] == pytest.approx(min(0.0, lower[2]), abs=1e-6)
    half_width = 0.5 * 20.0 * np.linalg.norm(grid[:3, 0])
    assert half_width >= np.abs(corners[:, :2] - grid[:2, 3]).max()
    assert half_width <= 10 * np.abs(corners - center).max()  # a floor, not a 20 m plain
