"""Results that show themselves: the scope as a figure, a table, and the notebook view.

Every run has ``plot()``, ``to_pandas()`` and ``_repr_html_()`` (Jupyter's rich display), which
call the functions here: an experiment's :class:`~ppp_pin.experiments.ExperimentResult` (the
catalogue's or one of your own :class:`~ppp_pin.Experiment`), and a bare
:class:`~ppp_pin.sim.SimulationResult` of :func:`ppp_pin.sim.simulate` through the result it is
shown as (:meth:`~ppp_pin.sim.SimulationResult.shown`, named ``simulate``). The functions take
any :class:`~ppp_pin.sim.Run` (what a result holds), so that they import nothing of the
experiments.

- :func:`plot`: the scope of :func:`ppp_pin.plotting.scope`, with the signals the run has:
  positions (against ``q_d`` or ``x_d`` where its controller logged them) in the robot's own
  joint units [m or rad], torques [N or N m], the contact force [N] where there is an
  environment.
- :func:`to_pandas`: one row per sample, indexed by ``t [s]``; one column per component of each
  logged array, named ``NAME[COMPONENT] [UNIT]`` (``q[d1] [m]``, ``x[z] [m]``, ``tau[q2] [N m]``):
  the values of the ``NAME.npz`` arrays (:meth:`ExperimentResult.npz_arrays`) column by column.
- :func:`html`: the title, the run summary (:mod:`ppp_pin.run_summary`), the closed-loop theory
  line it is given (:func:`ppp_pin.theory.of_run`), the notes, the scope as an inline PNG and
  the 3D motion: the viewer's standalone animated page (:func:`ppp_pin.viewer.animation_html`,
  meshcat's bundle inlined) in an ``<iframe srcdoc>``, which plays offline with no server. The
  page is kept within :data:`MAX_VIEW_BYTES`: its frame rate is halved until it fits; a robot
  whose meshes alone weigh more (the UR5's, the Panda's) is drawn with a box for each mesh
  (:func:`bounding_boxes`), and the view says so and how to write the full page.
"""

from __future__ import annotations

import base64
import html as html_escape
import io
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from ppp_pin.errors import MissingExtraError, PppPinError

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.figure import Figure

    from ppp_pin.robot import Robot
    from ppp_pin.sim import SimulationResult
    from ppp_pin.sim.result import Run

__all__ = [
    "MAX_VIEW_BYTES",
    "PNG_DPI",
    "VIEW_HEIGHT",
    "bounding_boxes",
    "html",
    "plot",
    "to_pandas",
    "view_page",
]

#: The most an embedded 3D view may weigh [bytes] (its ``srcdoc``, escaped).
MAX_VIEW_BYTES = 2_000_000
#: Resolution of the inline scope [dots per inch] (the saved PNG uses :data:`plotting.DPI`).
PNG_DPI = 80
#: Height of the 3D view in the cell [px].
VIEW_HEIGHT = 420
#: The frame rate the view starts from, and the lowest it is decimated to [1/s].
VIEW_FPS, MIN_VIEW_FPS = 30.0, 2.0

_AXES = ("x", "y", "z")


def plot(run: Run) -> Figure:
    """The scope of ``run`` (an ExperimentResult) as a matplotlib figure
    (:func:`ppp_pin.plotting.scope`)."""
    from ppp_pin import plotting

    return plotting.scope(run)


# --- the table ---------------------------------------------------------------------------------

#: Units of the task-space arrays (N, 3) and (N, 3) orientation parts, by name.
_TASK_UNITS = {
    "x": "m", "x_d": "m", "x_t": "m", "x_F": "m", "dx_d": "m/s", "ddx_d": "m/s²",
    "h_e": "N", "f_d": "N", "mu_d": "N m",
    "phi": "rad", "phi_d": "rad", "dphi_d": "rad/s", "ddphi_d": "rad/s²",
}  # fmt: skip
#: Arrays per joint (N, nv): the power of the joint unit they carry ("" position, "/s" ...).
_JOINT_RATES = {"q": "", "q_d": "", "dq": "/s", "dq_d": "/s", "ddq_d": "/s²", "sigma": "/s"}
#: Units of the adaptive laws' parameters, by name (the 1-DoF link's I, F, G, eq. of §8.2)
#: or by prefix (Pinocchio's ten inertial parameters per body: m_k, mc_*_k, I_**_k).
_PARAMETER_UNITS = {"I": "kg m²", "F": "N m s", "G": "N m"}
_PARAMETER_PREFIXES = (("mc_", "kg m"), ("m_", "kg"), ("I_", "kg m²"))
#: What a column is marked with when its entries have no one unit (μ_min and δ² of J_A B⁻¹ J_Aᵀ).
MIXED = "mixed"


def _joint_labels(sim: SimulationResult, count: int) -> list[str]:
    names = list(sim.joint_names)
    return names if len(names) == count else [str(i + 1) for i in range(count)]


def _parameter_unit(name: str) -> str:
    if name in _PARAMETER_UNITS:
        return _PARAMETER_UNITS[name]
    return next((unit for prefix, unit in _PARAMETER_PREFIXES if name.startswith(prefix)), MIXED)


def columns(run: Run, name: str, values: np.ndarray) -> list[str]:
    """The column names of array ``name`` (N, k) of ``run``: ``NAME[COMPONENT] [UNIT]``."""
    from ppp_pin import plotting
    from ppp_pin.robot import joint_quantity_units

    sim = run.sim
    count = values.shape[1]
    joint_units = list(sim.joint_units) if len(sim.joint_units) == count else ["m or rad"] * count
    if name in _JOINT_RATES:
        labels = _joint_labels(sim, count)
        units = [f"{unit}{_JOINT_RATES[name]}" for unit in joint_units]
    elif name in ("tau", "tau_command", "stop_reaction"):
        labels, units = _joint_labels(sim, count), joint_quantity_units(joint_units, "effort")
    elif name in _TASK_UNITS and count == 3:
        labels, units = list(_AXES), [_TASK_UNITS[name]] * 3
    elif name == "theta_hat":
        names = [str(n) for n in run.controller.get("parameters", [])]
        labels = names if len(names) == count else [str(i + 1) for i in range(count)]
        units = [_parameter_unit(n) for n in labels]
    elif name in ("identity_lhs", "identity_rhs"):
        labels = list(_AXES[:count]) if count <= 3 else [str(i) for i in range(count)]
        units = [plotting.identity_unit(run)] * count
    else:
        labels, units = [str(i + 1) for i in range(count)], [MIXED] * count
    return [f"{name}[{label}] [{unit}]" for label, unit in zip(labels, units)]


def to_pandas(run: Run) -> pd.DataFrame:
    """One row per sample of ``run`` (an ExperimentResult), indexed by
    ``t [s]``, one column per component of each per-sample array (see the module docstring);
    arrays that are not per sample (θ of the adaptive runs, (p,)) are in ``frame.attrs``.

    Raises:
        MissingExtraError: pandas is not installed (``pip install "ppp-pin[notebooks]"``).
    """
    try:
        import pandas as pd
    except ImportError as exc:
        raise MissingExtraError(
            "to_pandas() needs pandas, which ppp-pin installs with its 'notebooks' extra: "
            'pip install "ppp-pin[notebooks]" (or pip install pandas)'
        ) from exc
    arrays = run.npz_arrays()
    t = np.asarray(arrays.pop("t"), dtype=float)
    data: dict[str, np.ndarray] = {}
    other: dict[str, Any] = {}
    for name, value in arrays.items():
        value = np.asarray(value)
        if value.ndim == 0 or value.shape[0] != t.shape[0]:
            other[name] = value.tolist()
            continue
        table = value.reshape(len(t), -1)
        for j, column in enumerate(columns(run, name, table)):
            data[column] = table[:, j]
    frame = pd.DataFrame(data, index=pd.Index(t, name="t [s]"))
    frame.attrs.update(other)
    return frame


# --- the notebook view -------------------------------------------------------------------------


def _robot(run: Run) -> Robot:
    """The robot to draw: the simulation's own, else the experiment's rebuilt
    (:func:`ppp_pin.viewer.robot_of`)."""
    if run.sim.robot is not None:
        return run.sim.robot
    if run.robot_load is None and not run.robot:
        raise PppPinError("the simulation holds no robot")
    from ppp_pin import viewer

    return viewer.robot_of(run)


def view_page(run: Run, max_bytes: int = MAX_VIEW_BYTES) -> tuple[str | None, str]:
    """The standalone animated page of ``run`` escaped for an ``srcdoc`` attribute and what
    it shows, or ``(None, why not)``.

    The page at the highest frame rate of :data:`VIEW_FPS`, half of it, a quarter, ... (not
    below :data:`MIN_VIEW_FPS`) whose escaped text weighs at most ``max_bytes`` [bytes]; where
    even the lowest rate does not fit (the robot's meshes: the UR5's, the Panda's), the same
    with a box for each mesh (:func:`bounding_boxes`), and the caption says so.
    """
    from ppp_pin import viewer

    try:
        robot = _robot(run)
    except PppPinError as exc:
        return None, f"no 3D view: {exc}"
    motion = viewer.experiment_motion(run, robot)
    page, fps, size = _fitted(robot, run.title, motion, max_bytes)
    if page is not None:
        return page, f"3D motion at {fps:g} frames/s ({size / 1e6:.2f} MB)"
    meshes = size
    page, fps, size = _fitted(bounding_boxes(robot), run.title, motion, max_bytes)
    whole = "ppp_pin.viewer.export_html(robot, path, t, q) or `ppp-pin view NAME --html FILE`"
    if page is None:
        return None, (
            f"no 3D view in the cell: even with a box for each mesh the page weighs "
            f"{size / 1e6:.1f} MB at {MIN_VIEW_FPS:g} frames/s, more than {max_bytes / 1e6:g} MB; "
            f"{whole} write it whole"
        )
    return page, (
        f"3D motion at {fps:g} frames/s ({size / 1e6:.2f} MB), each mesh drawn as its bounding "
        f"box (with the meshes the page weighs {meshes / 1e6:.1f} MB: {whole} write it whole)"
    )


def _fitted(
    robot: Robot, title: str, motion: Mapping[str, Any], max_bytes: int
) -> tuple[str | None, float, int]:
    """``(escaped page, fps, size)`` at the highest frame rate that fits in ``max_bytes``
    (see :func:`view_page`), or ``(None, MIN_VIEW_FPS, size there)`` when none does; the
    lowest rate is tried right after the first miss, so a page that cannot fit costs two."""
    from ppp_pin import viewer

    def attempt(fps: float) -> tuple[str, int]:
        page = viewer.animation_html(robot, fps=fps, title=title, **motion)
        escaped = html_escape.escape(page, quote=True)
        return escaped, len(escaped.encode("utf-8"))

    page, size = attempt(VIEW_FPS)
    if size <= max_bytes:
        return page, VIEW_FPS, size
    floor, floor_size = attempt(MIN_VIEW_FPS)
    if floor_size > max_bytes:
        return None, MIN_VIEW_FPS, floor_size
    fps = VIEW_FPS / 2
    while fps > MIN_VIEW_FPS:
        page, size = attempt(fps)
        if size <= max_bytes:
            return page, fps, size
        fps /= 2
    return floor, MIN_VIEW_FPS, floor_size


def bounding_boxes(robot: Robot) -> Robot:
    """``robot`` with each visual geometry drawn as its bounding box: a box of the same name,
    colour and parent, at the centre of the geometry's local bounding box (mesh scale applied).
    For a view whose meshes would weigh more than the page may (the UR5's, the Panda's)."""
    import dataclasses

    import pinocchio as pin

    try:
        import coal
    except ImportError:  # Pinocchio before 3.4 ships the same geometry as hppfcl
        import hppfcl as coal

    boxes = pin.GeometryModel()
    for obj in robot.visual_model.geometryObjects:
        obj.geometry.computeLocalAABB()
        low = np.asarray(obj.geometry.aabb_local.min_, dtype=float)
        high = np.asarray(obj.geometry.aabb_local.max_, dtype=float)
        scale = np.asarray(obj.meshScale, dtype=float)
        size = np.maximum(np.abs((high - low) * scale), 1e-4)  # [m]; a flat mesh stays visible
        placement = obj.placement * pin.SE3(np.eye(3), 0.5 * (low + high) * scale)
        box = pin.GeometryObject(
            obj.name, obj.parentJoint, obj.parentFrame, placement, coal.Box(*size)
        )
        box.meshColor = np.asarray(obj.meshColor, dtype=float)
        boxes.addGeometryObject(box)
    return dataclasses.replace(robot, visual_model=boxes)


def _scope_png(run: Run) -> str:
    from ppp_pin import plotting

    figure = plotting.scope(run)
    stream = io.BytesIO()
    figure.savefig(stream, format="png", dpi=PNG_DPI)
    return base64.b64encode(stream.getvalue()).decode("ascii")


def html(run: Run, theory: str) -> str:
    """Jupyter's view of ``run``: title, summary and ``theory`` lines (the closed-loop theory
    beside the run, :func:`ppp_pin.theory.of_run`), notes, the scope (inline PNG) and the 3D
    motion (an ``<iframe srcdoc>`` that plays offline)."""
    from ppp_pin import run_summary

    summary = run_summary.summarize(run)
    lines = [*summary.lines(), *(f"warning: {w}" for w in summary.warnings()), theory]
    page, caption = view_page(run)
    escape = html_escape.escape
    title = f"{run.title} ({run.name})"
    parts = [
        f'<div class="ppp-pin-result" data-name="{escape(run.name)}">',
        f"<h3>{escape(title)}</h3>",
        *(f'<p class="ppp-pin-line">{escape(line)}</p>' for line in lines),
    ]
    if run.notes:
        parts.append("<ul>" + "".join(f"<li>{escape(n)}</li>" for n in run.notes) + "</ul>")
    parts.append(
        f'<img class="ppp-pin-scope" alt="scope of {escape(run.name)}" style="max-width: 100%" '
        f'src="data:image/png;base64,{_scope_png(run)}">'
    )
    if page is None:
        parts.append(f'<p class="ppp-pin-line">{escape(caption)}</p>')
    else:
        parts.append(
            f'<iframe class="ppp-pin-view" title="{escape(caption)}" srcdoc="{page}" '
            f'style="width: 100%; height: {VIEW_HEIGHT}px; border: 1px solid #ccc"></iframe>'
        )
    parts.append("</div>")
    return "\n".join(parts)
