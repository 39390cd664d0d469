"""What the viewer draws: the robot, its end-effector frame and the experiment's markers.

The robot's visual geometry and the end-effector triad are loaded by Pinocchio's
:class:`~pinocchio.visualize.MeshcatVisualizer`; ppp-pin adds the desired point (and the
desired path where it moves), the contact plane at its rest position and the contact force
as an arrow whose length is proportional to |h_e|. Every moving node's pose at a sample of
the motion is computed in one place, :meth:`Scene.poses`, and either sent to a live viewer
(:meth:`Scene.show`) or baked into a meshcat animation (:meth:`Scene.animation`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from ppp_pin.errors import DimensionError, InvalidArgumentError, NonFiniteError, ViewerError
from ppp_pin.robot import Robot
from ppp_pin.sim.environment import ElasticPlane
from ppp_pin.viewer import _meshcat

__all__ = ["Framing", "Motion", "Pose", "Scene", "frame_indices", "framing", "node_path"]

ROBOT_ROOT = "pinocchio"
MARKERS_ROOT = "ppp_pin"
DESIRED_POINT = f"{MARKERS_ROOT}/desired_point"
DESIRED_PATH = f"{MARKERS_ROOT}/desired_path"
CONTACT_PLANE = f"{MARKERS_ROOT}/contact_plane"
FORCE_ARROW = f"{MARKERS_ROOT}/contact_force"

DESIRED_COLOR = 0xE6194B
PLANE_COLOR = 0x4363D8
FORCE_COLOR = 0xF58231
MIN_ARROW_LENGTH = 1e-6  # [m]: a zero scale would make the arrow's matrix singular

#: meshcat's default camera: three.js perspective, vertical field of view [deg].
CAMERA_FOV = 75.0
#: Direction the camera looks from (base frame, towards the robot): front right, above.
VIEW_DIRECTION = np.array([1.0, 0.75, 0.7]) / np.linalg.norm([1.0, 0.75, 0.7])
#: Extra room around the framed sphere (1: the sphere touches the view's edges).
FRAME_MARGIN = 1.0
#: meshcat's grid: a 20 m square of 20 cells (three.js GridHelper), scaled to the scene.
GRID_SIZE = 20.0
#: Motion samples whose geometry placements bound the scene.
FRAMING_SAMPLES = 24


def node_path(name: str) -> list[str]:
    """A scene node's path in the browser's ``viewer.scene_tree``, e.g. ``["meshcat", ...]``."""
    return ["meshcat", *name.split("/")]


@dataclass(frozen=True, eq=False)
class Motion:
    """The arrays a scene is animated with, validated against the robot.

    Attributes:
        t: sample times [s], (N,), increasing.
        q: configurations [m or rad], (N, nq).
        x_d: desired end-effector position [m], (N, 3), base frame, or None.
        environment: the contact plane, or None.
        h_e: force the end effector exerts on the environment [N], (N, 3), or None.
    """

    t: np.ndarray
    q: np.ndarray
    x_d: np.ndarray | None = None
    environment: ElasticPlane | None = None
    h_e: np.ndarray | None = None

    @classmethod
    def checked(
        cls,
        robot: Robot,
        t: Any,
        q: Any,
        x_d: Any = None,
        environment: ElasticPlane | None = None,
        h_e: Any = None,
    ) -> Motion:
        """The motion of ``robot`` with every array checked; raises DimensionError."""
        times = _finite("t", t)
        if times.ndim != 1 or times.size == 0:
            raise DimensionError(f"t must be a non-empty (N,) array, got shape {times.shape}")
        if times.size > 1 and np.any(np.diff(times) <= 0):
            raise InvalidArgumentError("t must be strictly increasing [s]")
        n = times.size
        configurations = _rows("q", q, n, robot.nq)
        desired = None if x_d is None else _rows("x_d", x_d, n, 3)
        force = None if h_e is None else _rows("h_e", h_e, n, 3)
        if environment is not None and not isinstance(environment, ElasticPlane):
            raise TypeError(f"environment must be an ElasticPlane or None, got {environment!r}")
        return cls(times, configurations, desired, environment, force)


def _finite(name: str, value: Any) -> np.ndarray:
    array = np.asarray(value, dtype=float)
    if not np.all(np.isfinite(array)):
        raise NonFiniteError(f"{name} holds NaN or infinity")
    return array


def _rows(name: str, value: Any, n: int, width: int) -> np.ndarray:
    array = _finite(name, value)
    if array.ndim == 1 and array.shape == (width,):
        array = np.tile(array, (n, 1))
    if array.shape != (n, width):
        raise DimensionError(
            f"{name} must have shape ({n}, {width}) or ({width},), got {array.shape}"
        )
    return array


def frame_indices(t: np.ndarray, fps: float) -> np.ndarray:
    """Index of the sample shown at each frame k, at time t_0 + k/fps (zero-order hold).

    The last frame is the first one at or after the final sample, so the final state is shown.
    """
    if (
        isinstance(fps, bool)
        or not isinstance(fps, (int, float, np.number))
        or not np.isfinite(fps)
        or fps <= 0
    ):
        raise InvalidArgumentError(f"fps must be a finite number > 0 [1/s], got {fps!r}")
    span = float(t[-1] - t[0])
    count = int(np.ceil(span * fps - 1e-9)) + 1
    times = t[0] + np.arange(count) / fps
    indices = np.searchsorted(t, times + 1e-9 * max(1.0, span), side="right") - 1
    return np.clip(indices, 0, t.size - 1)


@dataclass(frozen=True)
class Pose:
    """A node's rigid placement in the base frame (4x4) and its scale along its own axes."""

    transform: np.ndarray
    scale: tuple[float, float, float] = (1.0, 1.0, 1.0)

    def matrix(self) -> np.ndarray:
        """The homogeneous matrix meshcat's ``set_transform`` takes: placement · diag(scale)."""
        return self.transform @ np.diag([*self.scale, 1.0])


def _rotation_from(axis: np.ndarray, direction: np.ndarray) -> np.ndarray:
    quaternion = pin.Quaternion.FromTwoVectors(axis, direction)
    return quaternion.toRotationMatrix()


def _placement(rotation: np.ndarray, translation: np.ndarray) -> np.ndarray:
    transform = np.eye(4)
    transform[:3, :3] = rotation
    transform[:3, 3] = translation
    return transform


@dataclass(frozen=True)
class Framing:
    """What the camera frames: a box in the base frame, the camera and the floor.

    Attributes:
        lower, upper: corners of the box [m], (3,): the robot's visual geometry at every
            framed sample of the motion, the desired points and the contact plane's rest point.
        camera: camera position [m], (3,), base frame; it looks at the box's centre.
        floor: height of the floor grid [m] (the base's, or the box's bottom if lower).
    """

    lower: np.ndarray
    upper: np.ndarray
    camera: np.ndarray
    floor: float

    @property
    def center(self) -> np.ndarray:
        """The point the camera looks at [m], (3,)."""
        return 0.5 * (self.lower + self.upper)

    @property
    def radius(self) -> float:
        """Half the box's diagonal [m]: the sphere the view holds."""
        return float(0.5 * np.linalg.norm(self.upper - self.lower))


def _geometry_corners(robot: Robot, data: Any, visual_data: Any, q: np.ndarray) -> np.ndarray:
    """The 8 corners of every visual geometry's bounding box at q, base frame, (8 g, 3)."""
    pin.forwardKinematics(robot.model, data, q)
    pin.updateGeometryPlacements(robot.model, data, robot.visual_model, visual_data)
    corners = []
    signs = np.array([[i >> 2 & 1, i >> 1 & 1, i & 1] for i in range(8)], dtype=float)
    for geometry_id, obj in enumerate(robot.visual_model.geometryObjects):
        placement = visual_data.oMg[geometry_id]
        try:
            obj.geometry.computeLocalAABB()
            box = obj.geometry.aabb_local
            low, high = np.asarray(box.min_), np.asarray(box.max_)
        except (AttributeError, RuntimeError):  # a geometry without a bounding box
            low = high = np.zeros(3)
        scale = np.asarray(obj.meshScale, dtype=float)
        local = (low + signs * (high - low)) * scale
        corners.append(local @ np.asarray(placement.rotation).T + np.asarray(placement.translation))
    return np.vstack(corners) if corners else np.zeros((1, 3))


def framing(robot: Robot, motion: Motion) -> Framing:
    """The box holding the robot and its task over ``motion``, and a camera that frames it.

    The camera looks at the box's centre along :data:`VIEW_DIRECTION` (mirrored through the
    contact plane when that direction would put it behind the plane), from the distance at
    which the sphere around the box fills the vertical field of view :data:`CAMERA_FOV` with
    the margin :data:`FRAME_MARGIN`: d = margin · r / sin(fov / 2).
    """
    data = robot.model.createData()
    visual_data = pin.GeometryData(robot.visual_model)
    count = min(FRAMING_SAMPLES, len(motion.q))
    samples = np.unique(np.linspace(0, len(motion.q) - 1, count).round().astype(int))
    points = [_geometry_corners(robot, data, visual_data, motion.q[k]) for k in samples]
    if motion.x_d is not None:
        points.append(motion.x_d)
    if motion.environment is not None:
        points.append(np.asarray(motion.environment.rest_position, dtype=float)[None, :])
    cloud = np.vstack(points)
    lower, upper = cloud.min(axis=0), cloud.max(axis=0)
    center = 0.5 * (lower + upper)
    radius = max(0.05, float(0.5 * np.linalg.norm(upper - lower)))
    direction = VIEW_DIRECTION.copy()
    if motion.environment is not None:
        n = np.asarray(motion.environment.n, dtype=float)
        if direction @ n > 0:  # the camera would look through the plane from behind it
            direction = direction - 2.0 * (direction @ n) * n
    distance = FRAME_MARGIN * radius / np.sin(np.radians(CAMERA_FOV) / 2)
    return Framing(lower, upper, center + distance * direction, float(min(0.0, lower[2])))


class Scene:
    """The robot and the experiment's markers, drawn in one meshcat visualizer.

    Args:
        robot: the robot whose visual geometry is drawn.
        motion: the arrays to show.
        visualizer: a ``meshcat.Visualizer`` (live, or recording a page).
        force_scale: arrow length per newton [m/N]; None scales the largest |h_e| of the
            motion to 30 % of the robot's size.
    """

    def __init__(
        self,
        robot: Robot,
        motion: Motion,
        visualizer: Any,
        *,
        force_scale: float | None = None,
    ) -> None:
        _meshcat.load()
        from pinocchio.visualize import MeshcatVisualizer

        self.robot = robot
        self.motion = motion
        self.visualizer = visualizer
        self._pin_viz = MeshcatVisualizer(robot.model, None, robot.visual_model)
        self._pin_viz.initViewer(viewer=visualizer)
        self._pin_viz.loadViewerModel(rootNodeName=ROBOT_ROOT)
        self.size = self._robot_size()
        self._pin_viz.displayFrames(
            True, frame_ids=[robot.ee_frame_id], axis_length=0.25 * self.size, axis_width=3
        )
        self.force_scale = self._force_scale(force_scale)
        self._draw_markers()
        self._set_camera()

    @property
    def visual_nodes(self) -> dict[str, str]:
        """Scene node of each visual geometry object, by the object's name."""
        return {
            obj.name: self._pin_viz.getViewerNodeName(obj, pin.GeometryType.VISUAL)
            for obj in self.robot.visual_model.geometryObjects
        }

    @property
    def ee_node(self) -> str:
        """Scene node of the end-effector triad."""
        frame = self.robot.model.frames[self.robot.ee_frame_id].name
        return f"{self._pin_viz.viewerFramesGroupName}/{frame}"

    def _robot_size(self) -> float:
        """Distance [m] from the base to the farthest frame over the motion, at least 0.2 m."""
        model, data = self.robot.model, self._pin_viz.data
        farthest = 0.0
        for q in self.motion.q[[0, len(self.motion.q) // 2, -1]]:
            pin.framesForwardKinematics(model, data, q)
            farthest = max(farthest, *(np.linalg.norm(m.translation) for m in data.oMf))
        return max(0.2, float(farthest))

    def _force_scale(self, force_scale: float | None) -> float:
        if force_scale is not None:
            if not np.isfinite(force_scale) or force_scale <= 0:
                raise ViewerError(
                    f"force_scale must be a finite number > 0 [m/N], got {force_scale}"
                )
            return float(force_scale)
        h_e = self.motion.h_e
        peak = 0.0 if h_e is None else float(np.max(np.linalg.norm(h_e, axis=1)))
        return 0.3 * self.size / peak if peak > 0 else 0.0

    def _draw_markers(self) -> None:
        import meshcat.geometry as mg

        vis = self.visualizer
        x_d = self.motion.x_d
        if x_d is not None:
            vis[DESIRED_POINT].set_object(
                mg.Sphere(0.02 * self.size), mg.MeshLambertMaterial(color=DESIRED_COLOR)
            )
            if np.ptp(x_d, axis=0).max() > 1e-9:
                vis[DESIRED_PATH].set_object(
                    mg.Line(
                        mg.PointsGeometry(np.ascontiguousarray(x_d.T, dtype=np.float32)),
                        mg.LineBasicMaterial(color=DESIRED_COLOR, linewidth=2),
                    )
                )
        environment = self.motion.environment
        if environment is not None:
            thickness = 0.005 * self.size
            width = 1.5 * self.size
            vis[CONTACT_PLANE].set_object(
                mg.Box([width, width, thickness]),
                mg.MeshLambertMaterial(color=PLANE_COLOR, opacity=0.35, transparent=True),
            )
            n = environment.n
            center = np.asarray(environment.rest_position) + 0.5 * thickness * n
            vis[CONTACT_PLANE].set_transform(
                _placement(_rotation_from(np.array([0.0, 0.0, 1.0]), n), center)
            )
        if self.motion.h_e is not None:
            # A unit arrow along its own y axis (three.js cylinders are along y); its node is
            # scaled along y by the force's length.
            radius = 0.01 * self.size
            arrow = mg.MeshLambertMaterial(color=FORCE_COLOR)
            vis[f"{FORCE_ARROW}/shaft"].set_object(mg.Cylinder(0.8, radius), arrow)
            vis[f"{FORCE_ARROW}/shaft"].set_transform(_placement(np.eye(3), [0.0, 0.4, 0.0]))
            head = mg.Cylinder(0.2, radiusTop=0.0, radiusBottom=2.5 * radius)
            vis[f"{FORCE_ARROW}/head"].set_object(head, arrow)
            vis[f"{FORCE_ARROW}/head"].set_transform(_placement(np.eye(3), [0.0, 0.9, 0.0]))

    def _set_camera(self) -> None:
        """Frame the robot and its task (:func:`framing`) and lay the grid as its floor.

        meshcat's orbit controls always look at the scene's origin (and its
        ``set_cam_target`` does not work in meshcat 0.3.2), so the scene is moved instead:
        ``/meshcat`` (the robot and the markers) and the ``/Axes`` of the base frame are
        translated by −centre, the camera ``/Cameras/default/rotated/<object>`` is put at
        camera − centre, and ``/Grid`` (meshcat's 20 m grid of 1 m cells) is scaled to four
        times the framed radius and laid at the floor's height under the robot. The camera node
        ``rotated`` turns three.js's y-up frame to the z-up base frame: a base-frame vector
        (x, y, z) is (x, z, −y) in the camera's coordinates.
        """
        self.framing = framing(self.robot, self.motion)
        center = self.framing.center
        vis = self.visualizer
        shift = _placement(np.eye(3), -center)
        vis.set_transform(shift)
        vis["/Axes"].set_transform(shift)
        scale = 4.0 * self.framing.radius / GRID_SIZE
        floor = np.array([0.0, 0.0, self.framing.floor]) - center
        vis["/Grid"].set_transform(_placement(scale * np.eye(3), floor))
        x, y, z = self.framing.camera - center
        vis["/Cameras/default/rotated/<object>"].set_property("position", [x, z, -y])

    def poses(self, index: int) -> dict[str, Pose]:
        """Pose of every moving node at sample ``index`` of the motion, by node name."""
        model, data = self.robot.model, self._pin_viz.data
        visual_model, visual_data = self.robot.visual_model, self._pin_viz.visual_data
        pin.forwardKinematics(model, data, self.motion.q[index])
        pin.updateFramePlacements(model, data)
        pin.updateGeometryPlacements(model, data, visual_model, visual_data)
        poses = {}
        for geometry_id, obj in enumerate(visual_model.geometryObjects):
            scale = tuple(float(s) for s in obj.meshScale)
            node = self._pin_viz.getViewerNodeName(obj, pin.GeometryType.VISUAL)
            poses[node] = Pose(np.array(visual_data.oMg[geometry_id].homogeneous), scale)
        oMee = data.oMf[self.robot.ee_frame_id]
        poses[self.ee_node] = Pose(np.array(oMee.homogeneous))
        if self.motion.x_d is not None:
            poses[DESIRED_POINT] = Pose(_placement(np.eye(3), self.motion.x_d[index]))
        if self.motion.h_e is not None:
            force = self.motion.h_e[index]
            magnitude = float(np.linalg.norm(force))
            direction = force / magnitude if magnitude > 0 else np.array([0.0, 0.0, 1.0])
            rotation = _rotation_from(np.array([0.0, 1.0, 0.0]), direction)
            length = max(MIN_ARROW_LENGTH, self.force_scale * magnitude)
            poses[FORCE_ARROW] = Pose(_placement(rotation, oMee.translation), (1.0, length, 1.0))
        return poses

    def show(self, index: int) -> None:
        """Send the poses at sample ``index`` to the visualizer."""
        for node, pose in self.poses(index).items():
            self.visualizer[node].set_transform(pose.matrix())

    def animation(self, indices: np.ndarray, fps: float) -> Any:
        """A ``meshcat.animation.Animation`` showing the samples ``indices`` at ``fps``.

        Each node gets position and quaternion tracks; nodes whose scale changes (the force
        arrow) get a scale track too. The first frame is also set as the static scene.
        """
        from meshcat.animation import Animation

        frames = [self.poses(int(index)) for index in indices]
        varying_scale = {
            node for node in frames[0] if len({frame[node].scale for frame in frames}) > 1
        }
        self.show(int(indices[0]))
        animation = Animation(default_framerate=fps)
        for number, poses in enumerate(frames):
            with animation.at_frame(self.visualizer, number) as frame:
                for node, pose in poses.items():
                    frame[node].set_transform(pose.transform)
                    if node in varying_scale:
                        frame[node].set_property("scale", "vector3", list(pose.scale))
        return animation
