"""Every inverse-kinematics solution of a position target inside the joint box (report §1.4
for any serial robot).

:func:`inverse_all` gives the closed form for an all-prismatic robot (the position is affine
in q, p(q) = p(0) + J q with a constant J, so q = J⁻¹ (x − p(0)) when J is square and
invertible) and otherwise a multi-start numeric solve: damped Gauss-Newton (Levenberg-
Marquardt) steps Δq = Jᵀ (J Jᵀ + λ² I)⁻¹ (x − p(q)) from the box's
middle and seeded random starts, each revolute angle of a converged configuration then shifted
by a multiple of 2π into the box (or the configuration dropped); they are merged when they are
within ``merge_tol`` of each other. For a redundant robot (more joints than 3) the solutions
form a continuum: the distinct ones found are returned, a sample of it.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from ppp_pin import _validate
from ppp_pin.errors import InvalidArgumentError
from ppp_pin.robot import Robot, q_from_angles

__all__ = ["inverse_all", "is_all_prismatic"]

LOCAL_WORLD_ALIGNED = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def is_all_prismatic(robot: Robot) -> bool:
    """Whether every moving joint of ``robot`` is prismatic."""
    return all(joint.shortname().startswith("JointModelP") for joint in robot.model.joints[1:])


def _position(robot: Robot, angles: np.ndarray, frame_id: int) -> np.ndarray:
    pin.framesForwardKinematics(robot.model, robot.data, q_from_angles(robot, angles))
    return robot.data.oMf[frame_id].translation.copy()


def _jacobian(robot: Robot, angles: np.ndarray, frame_id: int) -> np.ndarray:
    q = q_from_angles(robot, angles)
    J = pin.computeFrameJacobian(robot.model, robot.data, q, frame_id, LOCAL_WORLD_ALIGNED)
    return np.asarray(J, dtype=float).reshape(6, robot.nv)[:3]


def _box(robot: Robot) -> tuple[np.ndarray, np.ndarray]:
    """Joint box in joint values (nv): continuous joints get [-π, π]."""
    lower, upper = np.full(robot.nv, -np.pi), np.full(robot.nv, np.pi)
    for joint in robot.model.joints[1:]:
        if joint.nq == joint.nv:
            span = slice(joint.idx_v, joint.idx_v + joint.nv)
            lower[span] = robot.q_lower[joint.idx_q : joint.idx_q + joint.nq]
            upper[span] = robot.q_upper[joint.idx_q : joint.idx_q + joint.nq]
    return np.maximum(lower, -1e6), np.minimum(upper, 1e6)


def _closed_form(robot: Robot, target: np.ndarray, frame_id: int) -> list[np.ndarray] | None:
    zero = np.zeros(robot.nv)
    J = _jacobian(robot, zero, frame_id)
    if J.shape != (3, 3) or abs(np.linalg.det(J)) < 1e-12:
        return None
    return [np.linalg.solve(J, target - _position(robot, zero, frame_id))]


def _solve(
    robot: Robot,
    target: np.ndarray,
    start: np.ndarray,
    frame_id: int,
    tol: float,
    iterations: int,
) -> np.ndarray | None:
    angles = start.copy()
    damping = 1e-3
    error = target - _position(robot, angles, frame_id)
    for _ in range(iterations):
        if np.linalg.norm(error) < tol:
            return angles
        J = _jacobian(robot, angles, frame_id)
        step = J.T @ np.linalg.solve(J @ J.T + damping**2 * np.eye(3), error)
        trial = angles + step
        trial_error = target - _position(robot, trial, frame_id)
        if np.linalg.norm(trial_error) < np.linalg.norm(error):
            angles, error = trial, trial_error
            damping = max(damping / 3.0, 1e-9)
        else:
            damping *= 4.0
            if damping > 1e3:
                return None
    return angles if np.linalg.norm(error) < tol else None


def _into_box(
    angles: np.ndarray, revolute: np.ndarray, box: tuple[np.ndarray, np.ndarray], tol: float
) -> np.ndarray | None:
    """The solution with each revolute angle shifted by a multiple of 2π into the box, or
    None where a joint cannot be brought inside."""
    lower, upper = box
    shifted = angles.copy()
    turns = np.ceil((lower[revolute] - tol - angles[revolute]) / (2 * np.pi))
    shifted[revolute] = angles[revolute] + 2 * np.pi * turns
    if np.all(shifted >= lower - tol) and np.all(shifted <= upper + tol):
        return shifted
    return None


def inverse_all(
    robot: Robot,
    target: Any,
    *,
    frame: str | None = None,
    starts: int = 48,
    seed: int = 0,
    tol: float = 1e-10,
    merge_tol: float = 1e-3,
    iterations: int = 200,
) -> list[np.ndarray]:
    """All distinct joint values q (nv,) [m or rad] inside the joint box with p(q) = target.

    Args:
        robot: any serial robot (continuous joints: angles in [-π, π]).
        target: end-effector position [m], (3,), base frame.
        frame: the frame to place (default the robot's end effector).
        starts: random starts of the numeric solve (plus the box's middle).
        seed: seed of the starts (the result is reproducible).
        tol: position error accepted [m]; merge_tol: two solutions closer than this (max
            norm, [m or rad]) are one (near a singularity the solve stops up to ~1e-5 from
            the exact solution, where the error is already below ``tol``).

    Returns:
        The solutions, sorted; empty when the target is out of reach inside the box.
    """
    target = _validate.vector("target", target, 3)
    for name, value in (("starts", starts), ("iterations", iterations)):
        if not isinstance(value, int) or value < 0:
            raise InvalidArgumentError(f"{name} must be an integer >= 0, got {value!r}")
    frame_id = robot.ee_frame_id if frame is None else robot.frame_id(frame)
    lower, upper = box = _box(robot)
    inside_tol = 1e-9
    if is_all_prismatic(robot):
        closed = _closed_form(robot, target, frame_id)
        if closed is not None:
            return [
                q
                for q in closed
                if np.all(q >= lower - inside_tol) and np.all(q <= upper + inside_tol)
            ]
    revolute = np.zeros(robot.nv, dtype=bool)
    for joint in robot.model.joints[1:]:
        if not joint.shortname().startswith("JointModelP"):
            revolute[joint.idx_v : joint.idx_v + joint.nv] = True
    rng = np.random.default_rng(seed)
    seeds = [(lower + upper) / 2.0, *rng.uniform(lower, upper, size=(starts, robot.nv))]
    found: list[np.ndarray] = []
    for start in seeds:
        solution = _solve(robot, target, start, frame_id, tol, iterations)
        if solution is not None:
            solution = _into_box(solution, revolute, box, inside_tol)
        if solution is None:
            continue
        if any(np.max(np.abs(solution - other)) < merge_tol for other in found):
            continue
        found.append(solution)
    return sorted(found, key=lambda q: tuple(np.round(q, 9)))

