"""The meshcat viewer: live playback on a loopback server, and standalone animated pages.

>>> from ppp_pin import experiments, viewer
>>> result = experiments.run("joint_pd_gravity")               # doctest: +SKIP
>>> viewer.play_experiment(result)                              # doctest: +SKIP
>>> viewer.export_experiment_html(result, Path("pd.html"))      # doctest: +SKIP
>>> viewer.export_html(robot, "ur5.html", t, q)                 # any URDF robot  # doctest: +SKIP

The scene is the robot's visual geometry (Pinocchio's ``MeshcatVisualizer``), its
end-effector frame, and where they apply the desired point and path, the contact plane at
its rest position and the contact force h_e as an arrow from the end effector whose length
is proportional to |h_e|. Motions are subsampled from the simulation step to ``fps`` with a
zero-order hold (:func:`frame_indices`).

Live viewing serves meshcat on 127.0.0.1 only, in a thread of this process
(:class:`LoopbackServer`): nothing listens on other interfaces and nothing outlives the
call. Pages are written without a server and play offline: meshcat's JavaScript (three.js
included, about 0.85 MB) is inlined; :func:`scene_fragment` and :func:`meshcat_script` put
several animations on one page with one copy of it.
"""

from __future__ import annotations

import contextlib
import os
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ppp_pin._files import write_text
from ppp_pin.errors import ResultFileError, URDFError, ViewerError
from ppp_pin.robot import Robot
from ppp_pin.viewer import _meshcat
from ppp_pin.viewer._page import RecordingWindow, meshcat_script, page
from ppp_pin.viewer._page import scene_fragment as _scene_fragment
from ppp_pin.viewer._scene import Framing, Motion, Scene, frame_indices, framing, node_path
from ppp_pin.viewer._server import LOOPBACK, LoopbackServer

if TYPE_CHECKING:
    from ppp_pin.sim.result import Run

__all__ = [
    "LOOPBACK",
    "Framing",
    "LoopbackServer",
    "Motion",
    "Scene",
    "animation_commands",
    "animation_html",
    "experiment_commands",
    "experiment_fragment",
    "experiment_html",
    "experiment_motion",
    "export_experiment_html",
    "export_html",
    "frame_indices",
    "framing",
    "live_scene",
    "meshcat_script",
    "node_path",
    "play",
    "play_experiment",
    "robot_of",
    "scene_fragment",
]

DEFAULT_FPS = 30.0


class _LoopbackWindow:
    """meshcat's ``ViewerWindow`` connection to a :class:`LoopbackServer`, with a ``close``.

    meshcat's own window asks the server for its URL over a first socket that it never
    closes, prints the URL, and has no ``close`` although ``Visualizer.close`` calls it.
    """

    def __init__(self, server: LoopbackServer) -> None:
        import zmq

        _meshcat.load()
        from meshcat.visualizer import ViewerWindow

        self.server_proc = None
        self.zmq_url = server.zmq_url
        self.web_url = server.web_url
        self.zmq_socket = ViewerWindow.context.socket(zmq.REQ)
        self.zmq_socket.connect(self.zmq_url)

    def send(self, command: Any) -> None:
        from meshcat.visualizer import ViewerWindow

        ViewerWindow.send(self, command)  # type: ignore[arg-type]

    def close(self) -> None:
        self.zmq_socket.close(linger=0)


def _visualizer(window: Any) -> Any:
    _meshcat.load()
    import meshcat

    return meshcat.Visualizer(window=window)


def animation_commands(
    robot: Robot,
    t: Any,
    q: Any,
    *,
    fps: float = DEFAULT_FPS,
    force_scale: float | None = None,
    repetitions: int = 1,
    **motion: Any,
) -> list[bytes]:
    """The animated scene as meshcat commands (msgpack bytes), for :func:`scene_fragment`.

    Args:
        robot: any URDF robot with visual geometry.
        t: sample times [s], (N,); q: configurations, (N, nq).
        motion: ``x_d`` (desired end-effector position [m], (N, 3) or (3,), base frame),
            ``environment`` (the contact plane, drawn at its rest position) and ``h_e`` (force
            on the environment [N], (N, 3): an arrow from the end effector), as
            :meth:`Motion.checked` takes them.
        fps: frames per second of the animation [1/s] (the motion is subsampled to it).
        force_scale: arrow length per newton [m/N]; None: the peak force is 30 % of the robot.
        repetitions: how many times the page plays the animation.
    """
    motion = Motion.checked(robot, t, q, **motion)
    window = RecordingWindow()
    visualizer = _visualizer(window)
    scene = Scene(robot, motion, visualizer, force_scale=force_scale)
    animation = scene.animation(frame_indices(motion.t, fps), fps)
    visualizer.set_animation(animation, play=True, repetitions=repetitions)
    return window.commands()


def scene_fragment(commands: list[bytes], element_id: str, style: str = "") -> str:
    """``<div>`` + ``<script>`` drawing ``commands`` (see :func:`animation_commands`).

    The page needs :func:`meshcat_script` once before the first fragment. The viewer is then
    ``window.ppp_pin_viewers[element_id]``. Browsers keep about 16 WebGL contexts per page.
    """
    return _scene_fragment(commands, element_id, style)


def animation_html(
    robot: Robot, t: Any, q: Any, *, title: str | None = None, **options: Any
) -> str:
    """A standalone page (str) that plays the motion offline, titled ``title`` (None: the
    robot's name); ``options`` (``x_d``, ``environment``, ``h_e``, ``fps``, ``force_scale``) as
    :func:`animation_commands`. In the page, the global ``viewer`` is meshcat's viewer."""
    commands = animation_commands(robot, t, q, **options)
    name = title or robot.name
    return page(commands, title=f"{name} - ppp-pin", caption=name)


def _write_atomically(path: Path, text: str) -> Path:
    """Write a page whole or not at all (:func:`ppp_pin._files.write_text`), with the usual
    file mode; a path that cannot be written is a :class:`ResultFileError` naming it."""
    path = Path(path)
    if path.is_dir():
        raise ResultFileError(f"cannot write the page to {path}: it is a directory")
    try:
        write_text(path, text)
    except ResultFileError:  # already names the path (a target that is not a regular file)
        raise
    except OSError as exc:
        raise ResultFileError(f"cannot write the page to {path}: {exc.strerror or exc}") from exc
    return path


def export_html(robot: Robot, path: str | os.PathLike[str], t: Any, q: Any, **kwargs: Any) -> Path:
    """Write :func:`animation_html` to ``path`` (atomically); returns the path."""
    return _write_atomically(Path(path), animation_html(robot, t, q, **kwargs))


@contextlib.contextmanager
def live_scene(
    robot: Robot, t: Any, q: Any, *, port: int = 7000, force_scale: float | None = None,
    **motion: Any,
) -> Iterator[tuple[LoopbackServer, Scene]]:
    """A loopback server with the scene drawn at the first sample; stopped on exit;
    ``motion`` (``x_d``, ``environment``, ``h_e``) as :func:`animation_commands`.

    Yields the server (``.web_url``, ``.browsers``) and the :class:`Scene`
    (``scene.show(index)`` moves everything to sample ``index``).
    """
    motion = Motion.checked(robot, t, q, **motion)
    with LoopbackServer(port) as server:
        window = _LoopbackWindow(server)
        try:
            scene = Scene(robot, motion, _visualizer(window), force_scale=force_scale)
            scene.show(0)
            yield server, scene
        finally:
            window.close()


def play(
    robot: Robot,
    t: Any,
    q: Any,
    *,
    fps: float = DEFAULT_FPS,
    loop: bool = False,
    wait_for_browser: bool = True,
    announce: Callable[[str], None] | None = None,
    **drawing: Any,
) -> None:
    """Serve the scene on 127.0.0.1 and play the motion in real time at ``fps``; ``drawing``
    (``x_d``, ``environment``, ``h_e``, ``port``, ``force_scale``) as :func:`live_scene`.

    Prints the URL (through ``announce``, default: stdout), waits until a browser has the
    page open (``wait_for_browser``), plays once or, with ``loop``, until interrupted, and
    stops the server on return or on Ctrl-C (KeyboardInterrupt propagates).
    """
    indices = frame_indices(np.asarray(t, dtype=float), fps)
    say = announce or (lambda line: print(line, flush=True))
    with live_scene(robot, t, q, **drawing) as (server, scene):
        say(f"meshcat viewer at {server.web_url} (listening on {LOOPBACK} only; Ctrl-C to quit)")
        if wait_for_browser:
            say("waiting for a browser to open it...")
            while server.browsers == 0:
                time.sleep(0.1)
        while True:
            start = time.perf_counter()
            for number, index in enumerate(indices):
                delay = start + number / fps - time.perf_counter()
                if delay > 0:
                    time.sleep(delay)
                scene.show(int(index))
            if not loop:
                break


def robot_of(result: Run) -> Robot:
    """The robot an experiment ran on (:func:`ppp_pin.robot.catalog.rebuild_robot`): rebuilt
    from ``result.robot_load`` where the experiment recorded how it loaded its robot, else the
    built-in robot of that name (``ppp``, ``link1dof``, ``ur5``, ...).

    Raises:
        ViewerError: no robot of that name is known (the message lists the known ones).
    """
    from ppp_pin.robot.catalog import rebuild_robot

    try:
        return rebuild_robot(result.robot, result.robot_load)
    except URDFError as error:
        raise ViewerError(f"experiment {result.name!r} ran on a robot ppp-pin does not know: "
                          f"{error}") from error  # fmt: skip


def experiment_motion(result: Run, robot: Robot) -> dict[str, Any]:
    """Keyword arguments (t, q, x_d, environment, h_e) drawing an experiment's run.

    The desired point is ``x_d`` (the position, (N, 3), for a pose task too) where the
    controller logged it, else the end-effector
    position at the desired configuration ``q_d`` (joint-space experiments); the force arrow
    is drawn where there is an environment or a non-zero h_e.
    """
    from ppp_pin import kinematics

    sim = result.sim
    signals = sim.signals
    x_d = signals.get("x_d")
    if x_d is not None:
        x_d = np.asarray(x_d, dtype=float)
    elif "q_d" in signals:
        q_d = np.asarray(signals["q_d"], dtype=float)
        x_d = np.array([kinematics.forward(robot, row)[:3, 3] for row in q_d])
    environment = sim.environment
    h_e = sim.h_e if environment is not None or np.any(sim.h_e != 0) else None
    return {"t": sim.t, "q": sim.q, "x_d": x_d, "environment": environment, "h_e": h_e}


def experiment_commands(result: Run, *, fps: float = DEFAULT_FPS) -> list[bytes]:
    """:func:`animation_commands` of an experiment's run."""
    robot = robot_of(result)
    return animation_commands(robot, fps=fps, **experiment_motion(result, robot))


def experiment_html(result: Run, *, fps: float = DEFAULT_FPS) -> str:
    """The standalone animated page of an experiment's run, as a string."""
    robot = robot_of(result)
    return animation_html(
        robot,
        fps=fps,
        title=f"{result.name}: {result.spec.title}",
        **experiment_motion(result, robot),
    )


def experiment_fragment(
    result: Run, element_id: str, *, fps: float = DEFAULT_FPS, style: str = ""
) -> str:
    """The animated scene of an experiment's run as a page fragment (see
    :func:`scene_fragment`; the page needs :func:`meshcat_script` once)."""
    return scene_fragment(experiment_commands(result, fps=fps), element_id, style)


def export_experiment_html(result: Run, html: Path, fps: float = DEFAULT_FPS) -> Path:
    """Write the standalone animated page of ``result`` (a run of
    :func:`ppp_pin.experiments.run`, the catalogue's or your own) to ``html``."""
    return _write_atomically(Path(html), experiment_html(result, fps=fps))


def play_experiment(
    result: Run,
    fps: float = DEFAULT_FPS,
    port: int = 7000,
    loop: bool = False,
    wait_for_browser: bool = True,
) -> None:
    """Play ``result`` (a run of :func:`ppp_pin.experiments.run`) live (see :func:`play`)."""
    robot = robot_of(result)
    play(
        robot,
        fps=fps,
        port=port,
        loop=loop,
        wait_for_browser=wait_for_browser,
        **experiment_motion(result, robot),
    )
