"""What sections 11-15 share: the contact plane and start (:class:`ContactConfig`), the
plane of a derived set-up, the contact metrics and the result
(:mod:`ppp_pin.experiments.interaction` states the decisions)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from ppp_pin import settling
from ppp_pin.experiments import derived, derived_task
from ppp_pin.experiments.common import PlaneFields
from ppp_pin.experiments.configuration import (
    RunConfig,
    check_vector,
    final_set_point,
    robot_of,
    x_0_follows_start,
)
from ppp_pin.experiments.operational import (
    REPORT_START,
    TASK,
    limit_notes,
    start_configuration,
)
from ppp_pin.experiments.result import saturation_notes
from ppp_pin.robot import Robot
from ppp_pin.sim import SimulationResult

if TYPE_CHECKING:
    from ppp_pin.theory.loop import ClosedLoop


ENVIRONMENT_STIFFNESS = 1000.0
CONTACT_NORMAL = (0.0, 1.0, 0.0)
#: Times of the six waypoints of §12 and §13 (the report gives none), see ImpedanceConfig.
WAYPOINT_TIMES = (0.0, 1.0, 2.5, 3.0, 3.5, 4.0)


@dataclass(frozen=True)
class ContactConfig(PlaneFields, RunConfig):
    """The environment and the start shared by sections 11-15.

    Attributes:
        x_0: initial end-effector position [m].
        stiffness: environment stiffness K [N/m] (module docstring for the choice).
        normal: contact normal n, pointing into the environment.
        rest_position: a point x_r of the undeformed plane [m] (only n·x_r matters).
    """

    UNITS: ClassVar[dict[str, tuple[str, str]]] = {
        "x_0": ("m", "initial end-effector position"),
    }

    x_0: tuple[float, ...] = REPORT_START
    stiffness: float = ENVIRONMENT_STIFFNESS
    normal: tuple[float, ...] = CONTACT_NORMAL
    rest_position: tuple[float, ...] = (0.3, 0.4, 0.3)

    def __post_init__(self) -> None:
        super().__post_init__()
        check_vector(self, "x_0", TASK)

    def refused_overrides(self) -> dict[str, str]:
        """A derived set-up starts at q_start and x_0 = FK(q_start) follows it
        (:func:`~ppp_pin.experiments.derived.follow_start`): x_0 is not set there."""
        return {**super().refused_overrides(), **x_0_follows_start(self)}

    def loop(self, plant: Robot | None = None) -> ClosedLoop:
        """The run's closed loop for the analysis (:meth:`RunConfig.loop`): the law
        against the plane at the reference's end (a family with a set point says its own)."""
        from ppp_pin.theory.loop import ClosedLoop

        robot = robot_of(self, plant)
        x_d, moving = final_set_point(self.reference(), self.duration)  # type: ignore[attr-defined]
        q0 = start_configuration(robot, self.x_0, self)
        law = self.law(robot)  # type: ignore[attr-defined]
        return ClosedLoop(robot, law, x_d, q0, self.environment(), time_varying=moving)

    def _out_of_reach(self, target: Any) -> bool:
        """Whether the plane lies beyond ``target`` [m] along its normal (a "free" variant: on
        another robot its plane is put beyond the target too, :func:`_plane`)."""
        n = np.asarray(self.normal, dtype=float)
        return bool(n @ np.asarray(self.rest_position) > n @ np.asarray(target, dtype=float))


def task_plane(task: derived_task.TaskDerivation, free: bool) -> dict[str, Any]:
    """The start and the plane of a position-task family on another robot (module docstring
    of :mod:`ppp_pin.experiments.derived`): K = 2 K_P, rest beyond (``free``) or before x_d."""
    return {
        "x_0": derived.vector(task.x_0),
        **derived_task.plane_fields(task.x_0, task.step, 2.0 * task.Kp, free),
    }


def pose_gains(pose: derived_task.PoseDerivation) -> dict[str, Any]:
    return {"Kp": derived.vector(pose.Kp), "Kd": derived.vector(pose.Kd)}




# --- steady states and metrics ---------------------------------------------------------------




def contact_metrics(sim: SimulationResult, predicted: np.ndarray) -> dict[str, Any]:
    window = settling.steady_window(len(sim.t), sim.settings.dt)
    env = sim.environment
    normal = env.n if env is not None else np.array(CONTACT_NORMAL)
    force = sim.h_e @ normal
    return {
        "steady_x_e": sim.x[window].mean(axis=0),
        "predicted_steady_x_e": predicted,
        "steady_force": float(force[window].mean()),
        "predicted_steady_force": 0.0
        if env is None
        else float(np.linalg.norm(env.force(predicted))),
        "max_force": float(force.max()),
        "contact_fraction": float(np.mean(force > 0.0)),
    }


def contact_notes(
    robot: Robot, config: ContactConfig, sim: SimulationResult, checked: dict[str, Any],
    notes: tuple[str, ...] = (),
) -> tuple[str, ...]:
    """The notes of a §11-15 run: each ``checked`` point [m] beyond the joint limits (with
    ``joint_limits="record"`` why the run went on there), then ``notes``, then the
    saturations."""
    limit = limit_notes(robot, checked)
    if limit and config.joint_limits == "record":
        limit.append(
            "joint_limits='record': the report's model had no end stops, so the run goes on "
            "beyond the limit and the excursion is in limit_events"
        )
    return (*limit, *notes, *saturation_notes(sim))
