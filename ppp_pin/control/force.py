"""Force control with an inner position loop (report §14) and parallel force/position control
(§15), after Siciliano et al., *Robotics*, §9.4-9.6: the law, the controller that integrates
C_F's state once per sample, and that state in a closed loop (for :mod:`ppp_pin.analysis`).

h_e [N] is the measured force the end effector exerts on the environment, f_e = h_A its
task-space form (:func:`~ppp_pin.control.task.task_force`), on a task of any dimension
(``task="position"`` or ``"pose"``, :mod:`ppp_pin.control.task`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ppp_pin import _validate
from ppp_pin.control.linear import (
    StateDerivatives,
    TorqueDerivatives,
    check_covered,
    resolved_derivatives,
)
from ppp_pin.control.operational import old_task_call
from ppp_pin.control.redundancy import Redundancy
from ppp_pin.control.references import ForceReference, SampledReference, TaskReference
from ppp_pin.control.task import (
    measured_force,
    resolved_acceleration_torque,
    set_up_task_law,
    split_pose_signals,
    task_dimension,
    task_error,
    task_force,
)
from ppp_pin.environment import force_balance
from ppp_pin.errors import DimensionError, InvalidArgumentError
from ppp_pin.robot import Robot
from ppp_pin.state import RobotState
from ppp_pin.trajectory import Trajectory

__all__ = ["ForceControl", "ForceController", "ForceIntegrator"]


@dataclass(frozen=True, kw_only=True, eq=False)
class ForceControl:
    """Force control with an inner position loop (report §14) and parallel force/position (§15).

    .. math:: \\tau = B(q) y + C(q, \\dot q) \\dot q + g(q) + J^T(q) h_e, \\qquad
              y = J_A^{-1} M_d^{-1} \\big(-K_D \\dot x_e + K_P (x_F [+ x_d] - x_e)
              - M_d \\dot J_A \\dot q\\big)

    .. math:: x_F = C_F (f_d - f_e), \\qquad C_F(s) = K_F + K_I / s, \\qquad f_e = h_A

    ``parallel=False`` is §14 (no x_d); ``parallel=True`` adds x_d in the position loop (§15).
    The integral action makes f_e = f_d at steady state, hence with f_e = K (x_e − x_r):
    K x_e = K x_r + f_d (figure 31) and x_e = x_d + C_F (K (x_r − x_e) + f_d) (figure 35);
    along the directions where the environment gives no force, x_F holds the integrator's
    state and x_e goes to x_F (§14) or x_d + x_F (§15).

    In contact (one axis, inner loop exact, M_d = m) the characteristic polynomial is
    m s³ + K_D s² + K_P (1 + K_F K) s + K_P K_I K: stable iff K_I < K_D (1 + K_F K)/(m K).

    Attributes:
        model: the robot model; nv equal to the task dimension.
        Md: M_d [kg], (m, m), positive definite. Kd: K_D [N s/m]. Kp: K_P [N/m].
        Kf: proportional force gain K_F [m/N]; Ki: integral force gain K_I [m/(N s)], (m, m).
        parallel: add x_d to the position loop (§15).
        task: ``"position"`` or ``"pose"``.
        redundancy: None (J_A⁻¹, the report's law) or a
            :class:`~ppp_pin.control.redundancy.Redundancy` (J_A^# damped near singularities,
            null-space posture term); then nv may exceed the task dimension.
    """

    model: Robot
    Md: Any
    Kd: Any
    Kp: Any
    Kf: Any
    Ki: Any
    parallel: bool = False
    task: str = "position"
    redundancy: Redundancy | None = None

    def __post_init__(self) -> None:
        set_up_task_law(self, "Kd", "Kp", "Kf", "Ki", mass="Md")

    def force_error(self, f_d: Any, h_e: Any) -> np.ndarray:
        """f_d − f_e [N], (m,), f_e = h_A the task-space form of the measured h_e (3,)."""
        m = task_dimension(self.task)
        return _validate.vector("f_d", f_d, m) - task_force(h_e, self.task)

    def position_reference(self, force_error: Any, x_I: Any) -> np.ndarray:
        """x_F = K_F (f_d − f_e) + x_I [m], (m,), with x_I the state of K_I / s."""
        m = task_dimension(self.task)
        force_error = _validate.vector("force_error", force_error, m)
        return self.Kf.dot(force_error) + _validate.vector("x_I", x_I, m)

    def integral_rate(self, force_error: Any) -> np.ndarray:
        """ẋ_I = K_I (f_d − f_e) [m/s], (m,)."""
        m = task_dimension(self.task)
        return self.Ki.dot(_validate.vector("force_error", force_error, m))

    def torque(self, state: RobotState, reference: ForceReference, *old: Any) -> np.ndarray:
        """τ (nv,) for the state (q, q̇ and the measured h_e) and the position loop's
        references x_F and (parallel) x_d of ``reference``."""
        if not isinstance(state, RobotState):
            names = ("q", "dq", "h_e", "x_F", "x_d")
            state, given = old_task_call(self, names, (state, reference, *old), required=4)
            m = task_dimension(self.task)
            reference = ForceReference(np.zeros(m), given["x_F"], given["x_d"])
        if self.parallel == (reference.x is None):
            need = "needs x_d" if self.parallel else "takes no x_d (set parallel=True)"
            raise InvalidArgumentError(f"{type(self).__name__}(parallel={self.parallel}) {need}")
        own = state.of(self.model)
        return resolved_acceleration_torque(
            own, self._acceleration(own, reference), self.task, self.redundancy, contact=True
        )

    def _acceleration(self, own: RobotState, reference: ForceReference) -> np.ndarray:
        """a = M_d⁻¹ (K_P (x_F [+ x_d] − x_e) − K_D J_A q̇), (m,)."""
        target = reference.x_F if reference.x is None else reference.x + reference.x_F
        error = own.task_error(target, self.task)
        motion = self.Kp.dot(error) - self.Kd.dot(own.task_jacobian(self.task).dot(own.dq))
        return self.Md_inv.dot(motion)  # type: ignore[attr-defined]

    def torque_derivatives(self, state: RobotState, reference: ForceReference) -> TorqueDerivatives:
        """:func:`~ppp_pin.control.linear.resolved_derivatives` of a: ∂a/∂q = −M_d⁻¹ K_P J_P,
        ∂a/∂q̇ = −M_d⁻¹ K_D J_P, ∂a/∂(f_d, x_F, x_d) = (0, M_d⁻¹ K_P, M_d⁻¹ K_P)."""
        own = state.of(self.model)
        check_covered(self, own)
        J, Md_inv, zero = own.J_P, self.Md_inv, np.zeros((3, 3))  # type: ignore[attr-defined]
        to_target = Md_inv @ self.Kp
        on_reference = (zero, to_target, None if reference.x is None else to_target)
        a = self._acceleration(own, reference)
        partials = (-to_target @ J, -Md_inv @ self.Kd @ J, zero, on_reference)
        return resolved_derivatives(own, a, *partials, contact=True)

    def equilibrium(self, loop: Any) -> tuple[np.ndarray, str]:
        """x_e*: f_e = f_d along n, the held x_I0 (+ x_d) across n (``force_balance``)."""
        held = loop.x_I0 + (np.asarray(loop.set_point, float) if self.parallel else 0.0)
        x_star = held.copy()
        x_star[:3] = force_balance(held[:3], loop.f_d[:3], loop.environment)
        return x_star, "f_e = f_d along n: n.x_e = n.x_r + n.f_d / K; x_e = x_I0 (+ x_d) across n"

    def loop_states(self, loop: Any) -> ForceIntegrator:
        """The integrator of C_F as states of ``loop`` (:class:`ForceIntegrator`)."""
        return ForceIntegrator(self, loop)

    def gains(self) -> dict[str, Any]:
        """The law's name and gains for the result's JSON."""
        reference = "x_F + x_d" if self.parallel else "x_F"
        return {
            "law": f"tau = B y + C dq + g + J^T h_e, y = J_A^-1 Md^-1 (-Kd dx_e + Kp ({reference}"
            " - x_e) - Md dJ_A dq), x_F = (Kf + Ki/s)(f_d - f_e)",
            "task": self.task,
            "parallel": self.parallel,
            "Md": self.Md,
            "Kd": self.Kd,
            "Kp": self.Kp,
            "Kf": self.Kf,
            "Ki": self.Ki,
        }


class ForceController:
    """Binds :class:`ForceControl` to f_d(t) (and, parallel, x_d(t)); integrates C_F's state.

    The integrator's output x_I [m] starts at ``x_I0``; None chooses the bumpless start
    x_I(0) = x_e(0) − x_d(0) − K_F (f_d(0) − f_e(0)), so that the position loop's reference
    equals the end-effector pose at t = 0: no initial torque jump, and along directions where
    f_d − f_e stays zero the end effector holds its initial pose. x_I is advanced between
    samples by forward Euler. Logs ``f_d``, ``x_F`` and, parallel, ``x_d``, ``dx_d``, ``ddx_d``;
    for a pose task ``f_d`` is the force part [N], ``mu_d`` the moment part [N m] and the x_d
    signals are split as :class:`~ppp_pin.control.operational.TaskTracking`'s (``x_F`` keeps
    all m components).
    """

    def __init__(
        self,
        law: ForceControl,
        f_d: Trajectory,
        x_d: Trajectory | None = None,
        x_I0: Any | None = None,
    ) -> None:
        if law.parallel == (x_d is None):
            raise InvalidArgumentError(
                f"ForceControl(parallel={law.parallel}) "
                + ("needs an x_d reference" if law.parallel else "takes no x_d reference")
            )
        m = task_dimension(law.task)
        for name, reference in (("f_d", f_d), ("x_d", x_d)):
            dim = getattr(reference, "dim", m)
            if reference is not None and dim != m:
                raise DimensionError(
                    f"the {name} reference has {dim} components; task {law.task!r} needs {m}"
                )
        self.law = law
        self.f_d = f_d
        self.x_d = x_d
        self.x_I0 = None if x_I0 is None else _validate.vector("x_I0", x_I0, m)
        self.reset(np.zeros(0))

    def reset(self, sample_times: np.ndarray) -> None:
        """The integrator back to its initial state (set at the first sample); the references
        sampled at every time of the run."""
        m = task_dimension(self.law.task)
        self._x_I: np.ndarray | None = None
        self._rate: np.ndarray | None = None
        self._t: float | None = None
        self._x_F: list[np.ndarray] = []
        self._f_d = SampledReference(self.f_d, TaskReference, sample_times, m)
        self._x_d = (
            None if self.x_d is None else SampledReference(self.x_d, TaskReference, sample_times, m)
        )

    def command(self, t: float, state: RobotState) -> np.ndarray:
        """C_F's state advanced to t [s], then τ for x_F (and x_d); x_F kept for the log."""
        law = self.law
        f_d = self._f_d.at(t).x
        x_d = None if self._x_d is None else self._x_d.at(t).x
        force_error = f_d - measured_force(state, law.task)
        if self._x_I is None:
            if self.x_I0 is not None:
                self._x_I = self.x_I0.copy()
            else:
                x_e = state.of(law.model).task_pose(law.task)
                offset = x_e if x_d is None else -task_error(x_d, x_e, law.task)
                self._x_I = offset - law.Kf.dot(force_error)
        else:
            self._x_I = self._x_I + (t - self._t) * self._rate  # type: ignore[operator]
        x_F = law.position_reference(force_error, self._x_I)
        self._rate = law.integral_rate(force_error)
        self._t = t
        self._x_F.append(x_F)
        return law.torque(state, ForceReference._make((f_d, x_F, x_d)))

    def signals(self) -> dict[str, np.ndarray]:
        """f_d, x_F and (parallel) x_d, ẋ_d, ẍ_d, (N, m) each, of the samples run since reset."""
        signals = {"f_d": self._f_d.table[0]}
        if self._x_d is not None:
            signals.update(zip(("x_d", "dx_d", "ddx_d"), self._x_d.table))
        signals["x_F"] = np.array(self._x_F, dtype=float).reshape(len(self._x_F), -1)
        return split_pose_signals(self.law.task, signals)


class ForceIntegrator:
    """The integrator of C_F as states of a closed loop ``loop`` (its ``f_d`` [N], ``x_I0``
    [m], ``environment`` and, parallel, ``set_point`` x_d): x_I = x_I0 + U ξ, U an orthonormal
    basis of the directions K_I (f_d − f_e) can take (those of K_I f_d and K_I n; the others
    stay constant), with

    .. math:: \\dot \\xi = U^T K_I (f_d - h_A), \\qquad x_F = K_F (f_d - h_A) + x_I0 + U \\xi

    as :class:`ForceController` runs it (forward Euler: neither ``position`` nor ``rest``); at
    rest ξ* = Uᵀ (x_e* [− x_d] − x_I0). Methods as
    :class:`~ppp_pin.control.interaction.CompliantFrame`'s.
    """

    def __init__(self, law: ForceControl, loop: Any) -> None:
        if loop.f_d is None or loop.x_I0 is None:
            raise InvalidArgumentError("a force-control loop needs f_d and x_I0")
        self.law, self.loop = law, loop
        directions = [law.Ki @ loop.f_d]
        if loop.environment is not None:
            directions.append(law.Ki @ task_force(loop.environment.n, law.task))
        basis, values, _ = np.linalg.svd(np.column_stack(directions), full_matrices=False)
        self.U = basis[:, values > 1e-12 * max(1.0, values.max(initial=0.0))]
        self.size = self.U.shape[1]
        self.names = [f"xi{i}" for i in range(self.size)]
        self.position = self.rest = np.zeros(self.size, bool)

    def reference(self, h_A: np.ndarray, c: np.ndarray) -> ForceReference:
        loop = self.loop
        x_F = self.law.Kf @ (loop.f_d - h_A) + loop.x_I0 + self.U @ c
        return ForceReference(loop.f_d, x_F, loop.set_point if self.law.parallel else None)

    def rate(self, h_A: np.ndarray, c: np.ndarray) -> np.ndarray:
        return self.U.T @ self.law.Ki @ (self.loop.f_d - h_A)

    def equilibrium(self, x_e: np.ndarray) -> np.ndarray:
        x_I = x_e - (self.loop.set_point if self.law.parallel else 0.0)
        return self.U.T @ (x_I - self.loop.x_I0)

    def derivatives(self) -> StateDerivatives:
        m, k = len(self.U), self.size
        none = np.zeros((m, k))
        return StateDerivatives(
            (none, self.U, none),
            (np.zeros((m, m)), -self.law.Kf, np.zeros((m, m))),
            np.zeros((k, k)),
            -self.U.T @ self.law.Ki,
        )
