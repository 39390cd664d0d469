"""The equations of motion checked in a run's log (shared by the any-robot tests)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin


def assert_equations_of_motion(robot, sim, rows) -> None:
    """B(q_k) q̈_k + n(q_k, q̇_k) = τ_k − J_P(q_k)ᵀ h_e,k at ``rows`` of the log (semi-implicit
    Euler: q̈_k = (q̇_{k+1} − q̇_k) / dt), B by CRBA, n by RNEA + the joint damping."""
    model, data = robot.model, robot.model.createData()
    for row in rows:
        q, dq = sim.q[row], sim.dq[row]
        ddq = (sim.dq[row + 1] - dq) / sim.settings.dt
        B = pin.crba(model, data, q)
        B = np.triu(B) + np.triu(B, 1).T
        n = pin.rnea(model, data, q, dq, np.zeros(robot.nv)) + model.damping * dq
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        J_P = pin.getFrameJacobian(model, data, robot.ee_frame_id, pin.LOCAL_WORLD_ALIGNED)[:3]
        rhs = sim.tau[row] - J_P.T @ sim.h_e[row]
        np.testing.assert_allclose(B @ ddq + n, rhs, atol=1e-9 * max(1.0, np.abs(rhs).max()))
