"""The robot at one instant: (q, q̇, h_e) and every quantity of it, each computed once.

A :class:`RobotState` is what the control laws, the simulator and the public
:mod:`ppp_pin.kinematics` / :mod:`ppp_pin.dynamics` functions ask for the end-effector pose,
its Jacobians, B, n, g or the contact torque of the measured force (the pattern of pink's
``Configuration`` and mink's ``Configuration.update()``). It alone calls Pinocchio's passes,
and each member does its whole pass at once and keeps the result: nothing depends on which
pass ran last on the robot's shared ``pin.Data``, and two states of one robot never read each
other's results.

Conventions: base frame Σ_B; Jacobians (6, nv) with the linear rows first in axes aligned with
Σ_B (Pinocchio's ``LOCAL_WORLD_ALIGNED``); tasks ``"position"`` (m = 3: x_e the end-effector
position) and ``"pose"`` (m = 6: x_e = (p, φ) with ZYZ angles φ, Siciliano eq. 3.66).

>>> import ppp_pin
>>> from ppp_pin.state import RobotState
>>> robot = ppp_pin.load_robot()
>>> state = RobotState(robot, [0.1, 0.0, 0.0], [0.0, 0.0, 0.0])
>>> state.position.round(4).tolist(), round(float(state.g[1]), 4)
([0.3, 0.2, 0.2502], 47.8728)
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from ppp_pin import _validate, rotations
from ppp_pin.errors import InvalidArgumentError
from ppp_pin.robot import Robot, configuration

__all__ = ["ANALYTICAL_DAMPING", "TASKS", "RobotState", "task_dimension"]

LOCAL_WORLD_ALIGNED = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

#: Dimension m of each end-effector task.
TASKS = {"position": 3, "pose": 6}

#: λ of T(φ)⁺ = Tᵀ (T Tᵀ + λ² I)⁻¹ in the pose task's analytical Jacobian.
ANALYTICAL_DAMPING = 1e-6

_NO_FORCE = np.zeros(3)
_NO_FORCE.setflags(write=False)


def task_dimension(task: str) -> int:
    """m of ``task``: 3 for ``"position"``, 6 for ``"pose"``; anything else is refused."""
    if task not in TASKS:
        raise InvalidArgumentError(f"task must be one of {tuple(TASKS)}, got {task!r}")
    return TASKS[task]


class RobotState:
    """A robot's joint positions q, velocities q̇ and measured end-effector force h_e.

    Built from (robot, q, q̇, h_e), checked (shapes, finite values); :meth:`update` moves it to
    the next instant (the simulator does so every step with ``check=False``: its arrays are
    its own and of the right shapes). Every member is computed on first use after an update
    and kept until the next one; the arrays it returns are to be read, not changed.

    Attributes:
        robot: the robot (model, data, end-effector frame).
        frame_id: the frame the end-effector members refer to (the robot's ``ee_frame``
            unless another ``frame`` name was given).
        q: joint positions [m or rad], Pinocchio's configuration (nq,): built from nv joint
            values (a continuous joint's angle [rad]) or a valid nq-configuration
            (:func:`ppp_pin.robot.configuration`).
        dq: joint velocities [m/s or rad/s], (nv,).
        h_e: the force the end effector exerts on the environment [N], (3,), as its sensor
            measures it (zeros in free motion).
    """

    __slots__ = (
        "_B",
        "_C",
        "_J",
        "_J_P",
        "_J_dot",
        "_T",
        "_contact",
        "_dJ_dq",
        "_damping",
        "_friction",
        "_g",
        "_in_contact",
        "_n",
        "_others",
        "_pose",
        "_uses_jacobian",
        "_version",
        "_x",
        "analytical_damping",
        "data",
        "dq",
        "frame_id",
        "h_e",
        "model",
        "q",
        "robot",
        "zyz_branch",
    )

    def __init__(
        self,
        robot: Robot,
        q: Any,
        dq: Any | None = None,
        h_e: Any | None = None,
        *,
        frame: str | None = None,
        zyz_branch: int = 1,
        analytical_damping: float = ANALYTICAL_DAMPING,
    ) -> None:
        if zyz_branch not in (1, -1):
            raise InvalidArgumentError(f"zyz_branch must be +1 or -1, got {zyz_branch!r}")
        self.zyz_branch = zyz_branch
        self.analytical_damping = _validate.non_negative_scalar(
            "analytical_damping", analytical_damping
        )
        self.robot = robot
        self.model, self.data = robot.model, robot.data
        self.frame_id = robot.ee_frame_id if frame is None else robot.frame_id(frame)
        self._damping = np.asarray(robot.model.damping, dtype=float)
        self._friction = np.asarray(robot.model.friction, dtype=float)
        if not self._damping.any():
            self._damping = None
        if not self._friction.any():
            self._friction = None
        self._uses_jacobian = False  # set once J is asked for: see :attr:`position`
        self._others: dict[int, RobotState] = {}
        self._version = 0
        self.update(q, dq, h_e)

    def update(
        self, q: Any, dq: Any | None = None, h_e: Any | None = None, *, check: bool = True
    ) -> RobotState:
        """Move to the state (q, q̇, h_e) (q̇ and h_e zero if None) and forget every member.

        With ``check=False`` q, q̇ and h_e must be float arrays of shapes (nq,), (nv,), (3,)
        (the simulator's); they are used as they are, not copied. Returns the state itself.
        """
        if check:
            robot = self.robot
            q = configuration(robot, q)
            dq = np.zeros(robot.nv) if dq is None else _validate.vector("dq", dq, robot.nv)
            h_e = _NO_FORCE if h_e is None else _validate.vector("h_e", h_e, 3)
        self.q = q
        self.dq = dq
        self.h_e = _NO_FORCE if h_e is None else h_e
        self._in_contact = h_e is not None and any(h_e.tolist())
        self._x = self._T = self._J = self._J_P = self._J_dot = self._dJ_dq = None
        self._B = self._C = self._g = self._n = self._contact = self._pose = None
        self._version += 1
        return self

    def set_force(self, h_e: Any, *, check: bool = True) -> RobotState:
        """Set the measured end-effector force h_e [N] (3,) of this instant (the sensor reads it
        after the pose is known); ``check=False`` as in :meth:`update`. Returns the state."""
        self.h_e = _validate.vector("h_e", h_e, 3) if check else h_e
        self._in_contact = any(self.h_e.tolist())
        self._contact = None
        for other in self._others.values():
            if other._version == self._version:
                other.set_force(self.h_e, check=False)
        return self

    # --- kinematics -------------------------------------------------------------------------

    @property
    def T_base_ee(self) -> np.ndarray:
        """The end-effector frame's pose in the base frame, 4x4 homogeneous."""
        if self._T is None:
            pin.forwardKinematics(self.model, self.data, self.q)
            self._T = pin.updateFramePlacement(self.model, self.data, self.frame_id).homogeneous
            self._x = self._T[:3, 3]
        return self._T

    @property
    def position(self) -> np.ndarray:
        """x_e, the end-effector position in the base frame [m], (3,).

        Once J has been asked for (a task-space law), the Jacobian pass is run here, with
        the position: it places the joints that support the end-effector frame as forward
        kinematics does (the frame's placement is all this member reads), so one pass gives
        both.
        """
        if self._x is None:
            if self._uses_jacobian and self._J is None:
                self.J_base  # noqa: B018  (computeFrameJacobian places the frame's chain)
            else:
                pin.forwardKinematics(self.model, self.data, self.q)
            placement = pin.updateFramePlacement(self.model, self.data, self.frame_id)
            self._x = placement.translation
        return self._x

    @property
    def rotation(self) -> np.ndarray:
        """R_base_ee, the end-effector orientation in the base frame, 3x3."""
        return self.T_base_ee[:3, :3]

    @property
    def J_base(self) -> np.ndarray:
        """J, the geometric Jacobian (6, nv): [ṗ; ω] = J q̇, base-aligned, linear rows first."""
        if self._J is None:
            J = pin.computeFrameJacobian(
                self.model, self.data, self.q, self.frame_id, LOCAL_WORLD_ALIGNED
            )
            self._J = J if J.ndim == 2 else J.reshape(6, 1)  # eigenpy gives (6,) for nv = 1
            self._uses_jacobian = True
        return self._J

    @property
    def J_P(self) -> np.ndarray:
        """J_P, the position rows of :attr:`J_base`, (3, nv)."""
        if self._J_P is None:
            self._J_P = self.J_base[:3]
        return self._J_P

    @property
    def J_dot(self) -> np.ndarray:
        """J̇(q, q̇), the time derivative of :attr:`J_base`, (6, nv)."""
        if self._J_dot is None:
            model, data = self.model, self.data
            pin.computeJointJacobiansTimeVariation(model, data, self.q, self.dq)
            pin.updateFramePlacements(model, data)
            J_dot = pin.getFrameJacobianTimeVariation(
                model, data, self.frame_id, LOCAL_WORLD_ALIGNED
            )
            self._J_dot = np.array(J_dot, dtype=float).reshape(6, model.nv)
        return self._J_dot

    @property
    def dJ_dq(self) -> np.ndarray:
        """J̇ q̇, (6,): the classical acceleration [p̈; ω̇] of the end effector at q̈ = 0."""
        if self._dJ_dq is None:
            model, data = self.model, self.data
            pin.forwardKinematics(model, data, self.q, self.dq, np.zeros(model.nv))
            acceleration = pin.getFrameClassicalAcceleration(
                model, data, self.frame_id, LOCAL_WORLD_ALIGNED
            )
            self._dJ_dq = acceleration.vector
        return self._dJ_dq

    # --- the end-effector task --------------------------------------------------------------

    def _pose_task(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(x_e, J_A, T⁺) of the pose task: x_e = (p, φ) with ZYZ φ (on the branch
        ``zyz_branch``), J_A = diag(I, T⁺) J, T⁺ damped by ``analytical_damping``."""
        if self._pose is None:
            T = self.T_base_ee
            angles = rotations.euler_zyz(T[:3, :3], self.zyz_branch)
            T_inv = rotations.T_zyz_inverse(angles, self.analytical_damping)
            J_A = self.J_base.copy()
            J_A[3:] = T_inv.dot(J_A[3:])
            self._pose = (np.concatenate([T[:3, 3], angles]), J_A, T_inv)
        return self._pose

    def task_pose(self, task: str = "position") -> np.ndarray:
        """x_e of the task, (m,): the position [m], then (pose) the ZYZ angles [rad]."""
        if task == "position":
            return self.position
        task_dimension(task)
        return self._pose_task()[0]

    def task_error(self, x_d: np.ndarray, task: str = "position") -> np.ndarray:
        """x̃ = x_d − x_e of the task for a desired x_d (m,) of the right size (a reference's);
        for the pose task its angle differences wrapped into (−π, π]."""
        error = x_d - self.task_pose(task)
        return error if task == "position" else rotations.wrap_angles(error)

    def task_jacobian(self, task: str = "position") -> np.ndarray:
        """J_A of the task, (m, nv): ẋ_e = J_A q̇ (for the pose task T_A⁻¹ J, eq. 3.66)."""
        if task == "position":
            return self.J_P
        task_dimension(task)
        return self._pose_task()[1]

    def task_bias(self, task: str = "position") -> np.ndarray:
        """J̇_A q̇ of the task, (m,): ẍ_e = J_A q̈ + J̇_A q̇.

        Position: p̈ at q̈ = 0. Pose: angular part T⁺ (ω̇ − Ṫ(φ, φ̇) φ̇) with φ̇ = T⁺ ω.
        """
        if task == "position":
            return self.dJ_dq[:3]
        task_dimension(task)
        x_e, _, T_inv = self._pose_task()
        angles = x_e[3:]
        rates = T_inv.dot(self.J_base[3:].dot(self.dq))
        bias = self.dJ_dq.copy()
        bias[3:] = T_inv.dot(bias[3:] - rotations.T_zyz_dot(angles, rates).dot(rates))
        return bias

    # --- dynamics ---------------------------------------------------------------------------

    @property
    def B(self) -> np.ndarray:
        """B(q), the joint-space inertia (CRBA), (nv, nv), symmetric [kg, kg m²]."""
        if self._B is None:
            self._B = pin.crba(self.model, self.data, self.q)  # both triangles filled
        return self._B

    @property
    def C(self) -> np.ndarray:
        """C(q, q̇) from the Christoffel symbols (Ḃ − 2C skew-symmetric), (nv, nv)."""
        if self._C is None:
            self._C = np.array(pin.computeCoriolisMatrix(self.model, self.data, self.q, self.dq))
        return self._C

    @property
    def g(self) -> np.ndarray:
        """g(q) = ∂U/∂q [N or N m], (nv,)."""
        if self._g is None:
            self._g = pin.computeGeneralizedGravity(self.model, self.data, self.q)
        return self._g

    @property
    def n(self) -> np.ndarray:
        """n(q, q̇) = C(q, q̇) q̇ + F_v q̇ + g(q) [N or N m], (nv,), F_v the URDF's damping."""
        if self._n is None:
            n = pin.nonLinearEffects(self.model, self.data, self.q, self.dq)
            self._n = n if self._damping is None else n + self._damping * self.dq
        return self._n

    def rnea(self, ddq: np.ndarray) -> np.ndarray:
        """τ = B(q) q̈ + C(q, q̇) q̇ + g(q) for the joint acceleration q̈ (nv,), by RNEA (no
        joint damping: report §4)."""
        return pin.rnea(self.model, self.data, self.q, self.dq, ddq)

    def required_torque(self, ddq: np.ndarray) -> np.ndarray:
        """τ = B(q) q̈ + n(q, q̇) for the joint acceleration q̈ (nv,), with n's joint damping
        F_v q̇: the torque the plant needs for q̈, in one RNEA pass."""
        tau = pin.rnea(self.model, self.data, self.q, self.dq, ddq)
        return tau if self._damping is None else tau + self._damping * self.dq

    @property
    def kinetic_energy(self) -> float:
        """T = ½ q̇ᵀ B(q) q̇ [J] of the links."""
        return float(pin.computeKineticEnergy(self.model, self.data, self.q, self.dq))

    @property
    def potential_energy(self) -> float:
        """U = −Σ m_i g0ᵀ p_li [J] of the links."""
        return float(pin.computePotentialEnergy(self.model, self.data, self.q))

    @property
    def contact_torque(self) -> np.ndarray:
        """J_Pᵀ(q) h_e [N or N m], (nv,): the joint torques that balance the measured force."""
        if self._contact is None:
            if not self._in_contact:
                self._contact = np.zeros(self.model.nv)
            else:
                self._contact = self.J_P.T.dot(self.h_e)
        return self._contact

    @property
    def in_contact(self) -> bool:
        """Whether the measured force h_e is not zero."""
        return self._in_contact

    def forward_dynamics(self, tau: np.ndarray) -> np.ndarray:
        """q̈ under the joint torques τ, (nv,), by ABA (Siciliano eq. 7.82 with the contact):

        .. math:: B \\ddot q + C \\dot q + F_v \\dot q + F_s \\, \\mathrm{sign}(\\dot q) + g
                  = \\tau - J_P^T h_e
        """
        if self._damping is not None:
            tau = tau - self._damping * self.dq
        if self._friction is not None:
            tau = tau - self._friction * np.sign(self.dq)
        if self._in_contact:
            tau = tau - self.contact_torque
        return pin.aba(self.model, self.data, self.q, self.dq, tau)

    # --- another model at the same instant --------------------------------------------------

    def of(self, robot: Robot) -> RobotState:
        """This instant's state of ``robot`` (e.g. a law's model that differs from the plant in
        its inertias): the state itself for its own robot, else a state of ``robot`` with the
        same q, q̇, h_e (kept with this one and updated with it)."""
        if robot is self.robot:
            return self
        other = self._others.get(id(robot))
        if other is None or other.robot is not robot:
            if robot.nq != self.robot.nq or robot.nv != self.robot.nv:
                raise InvalidArgumentError(
                    f"robot {robot.name!r} (nq = {robot.nq}, nv = {robot.nv}) cannot share the "
                    f"state of {self.robot.name!r} (nq = {self.robot.nq}, nv = {self.robot.nv})"
                )
            other = RobotState(
                robot,
                self.q,
                self.dq,
                self.h_e,
                zyz_branch=self.zyz_branch,
                analytical_damping=self.analytical_damping,
            )
            other._version = -1
            self._others[id(robot)] = other
        if other._version != self._version:
            other.update(self.q, self.dq, self.h_e, check=False)
            other._version = self._version
        return other
