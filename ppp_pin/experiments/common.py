"""What several experiment families declare and build alike: the elastic contact plane as
fields of a configuration, the units of the inner force loop, and the result of a run."""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any, ClassVar

from ppp_pin.experiments.configuration import ExperimentSpec, RunConfig, check_plane, elastic_plane
from ppp_pin.experiments.result import ExperimentResult, on_robot
from ppp_pin.robot import Robot
from ppp_pin.sim import SimulationResult
from ppp_pin.sim.environment import ElasticPlane

#: The inner loop and force gains of §14-15, alike on the position and the pose task.
FORCE_LOOP_UNITS = {
    "Kd": ("N s/m", "damping K_D of the inner position loop (with M_d)"),
    "Kp": ("N/m", "stiffness K_P of the inner position loop (with M_d)"),
    "Kf": ("m/N", "proportional force gain K_F of C_F = K_F + K_I/s"),
    "Ki": ("m/(N s)", "integral force gain K_I of C_F"),
}


class PlaneFields:
    """Mixin of a configuration dataclass with the fields ``stiffness`` K [N/m], ``normal`` n
    (pointing into the plane) and ``rest_position`` x_r [m] (each class declares them with its
    own defaults): their units, their check and the plane
    (:class:`~ppp_pin.sim.environment.ElasticPlane`) they make."""

    UNITS: ClassVar[dict[str, tuple[str, str]]] = {
        "stiffness": ("N/m", "stiffness K of the elastic contact plane"),
        "normal": ("-", "unit normal n of the plane, pointing into it"),
        "rest_position": ("m", "a point x_r of the undeformed plane"),
    }

    def __post_init__(self) -> None:
        super().__post_init__()  # type: ignore[misc]
        check_plane(self)  # type: ignore[arg-type]

    def environment(self) -> ElasticPlane:
        """The configuration's elastic plane."""
        return elastic_plane(self)  # type: ignore[arg-type]


def family_result(
    spec: ExperimentSpec,
    config: RunConfig,
    robot: Robot,
    sim: SimulationResult,
    controller: Mapping[str, Any],
    metrics: Mapping[str, Any],
    notes: Iterable[str] = (),
    **fields: Any,
) -> ExperimentResult:
    """The :class:`ExperimentResult` of a family's run: the robot's name, the plane met (if
    any), the gains, metrics and notes given, ``fields`` (``arrays``, ``model_mismatch``, an
    arm's ``robot_load``) and, for a derived set-up, its robot and set-up."""
    environment = sim.environment.to_dict() if sim.environment is not None else None
    return ExperimentResult(
        spec=spec,
        robot=robot.name,
        sim=sim,
        controller=controller,
        config=config,
        environment=environment,
        metrics=metrics,
        notes=tuple(notes),
        **{**fields, **on_robot(config, robot)},
    )
