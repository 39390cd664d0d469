"""Where a ppp-pin step spends its time: cProfile and line_profiler of experiments.

    /work/venv/bin/python benchmarks/profile_sim.py                       # joint_pd_gravity + OS ID
    /work/venv/bin/python benchmarks/profile_sim.py impedance_contact    # any experiments
    /work/venv/bin/python benchmarks/profile_sim.py --micro              # statement costs

Needs line_profiler (``pip install line_profiler``). For each experiment it prints: the
run's µs/step without a profiler, cProfile's top functions by own time (µs/step), and
line_profiler's per-line cost (µs/step, hits/step) in ppp_pin's simulator, laws, kinematics,
dynamics, trajectories and validation, lines of at least 0.05 µs/step. Line times carry the
profiler's own overhead (compare the totals); read them as shares. ``--micro`` times single
statements of the step (and candidate replacements) with timeit, without any profiler.
"""

from __future__ import annotations

import cProfile
import inspect
import io
import linecache
import pstats
import statistics
import sys
import time
import timeit
from types import ModuleType

from line_profiler import LineProfiler

from ppp_pin import experiments

MODULES = (
    "ppp_pin.sim",
    "ppp_pin.control.joint",
    "ppp_pin.control.operational",
    "ppp_pin.control.interaction",
    "ppp_pin.control.adaptive",
    "ppp_pin.dynamics",
    "ppp_pin.kinematics",
    "ppp_pin.trajectory",
    "ppp_pin.environment",
    "ppp_pin._validate",
)
DEFAULT = ("joint_pd_gravity", "operational_inverse_dynamics")


def functions(module: ModuleType) -> list:
    """Functions and methods defined in ``module`` (not imported into it)."""
    found = []
    for value in vars(module).values():
        if inspect.isfunction(value) and value.__module__ == module.__name__:
            found.append(value)
        elif inspect.isclass(value) and value.__module__ == module.__name__:
            for member in vars(value).values():
                if inspect.isfunction(member):
                    found.append(member)
    return found


def plain_us_per_step(name: str, repeats: int = 5) -> tuple[float, int]:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        result = experiments.run(name)
        times.append(time.perf_counter() - start)
    steps = result.sim.settings.steps
    return 1e6 * statistics.median(times) / steps, steps


def cprofile(name: str, steps: int, top: int = 25) -> None:
    profile = cProfile.Profile()
    profile.enable()
    experiments.run(name)
    profile.disable()
    stats = pstats.Stats(profile)
    rows = sorted(stats.stats.items(), key=lambda item: item[1][2], reverse=True)[:top]
    total = sum(value[2] for value in stats.stats.values())
    print(f"\ncProfile (total {1e6 * total / steps:.1f} µs/step with the profiler on):")
    print(f"{'own µs/step':>12} {'cum µs/step':>12} {'calls/step':>11}  function")
    for (filename, line, function), (_, calls, own, cumulative, _) in rows:
        where = filename.split("site-packages/")[-1].split("/work/main/")[-1]
        print(
            f"{1e6 * own / steps:12.2f} {1e6 * cumulative / steps:12.2f} "
            f"{calls / steps:11.2f}  {where}:{line}({function})"
        )


def line_profile(name: str, steps: int, threshold_us: float = 0.05) -> None:
    profiler = LineProfiler()
    for module_name in MODULES:
        module = sys.modules.get(module_name)
        if module is None:
            try:
                module = __import__(module_name, fromlist=["_"])
            except ModuleNotFoundError:
                continue
        for function in functions(module):
            profiler.add_function(function)
    profiler.enable_by_count()
    experiments.run(name)
    profiler.disable_by_count()
    stats = profiler.get_stats()
    print(f"\nline_profiler (µs/step, hits/step; lines >= {threshold_us} µs/step):")
    report = io.StringIO()
    for (filename, _, function), timings in sorted(
        stats.timings.items(), key=lambda item: -sum(t for _, _, t in item[1])
    ):
        total = sum(t for _, _, t in timings) * stats.unit * 1e6 / steps
        if total < threshold_us:
            continue
        where = filename.split("/work/main/")[-1]
        report.write(f"\n  {where} {function}: {total:.2f} µs/step\n")
        for line, hits, elapsed in timings:
            us = elapsed * stats.unit * 1e6 / steps
            if us >= threshold_us:
                text = linecache.getline(filename, line).strip()[:90]
                report.write(f"    {us:7.2f} {hits / steps:6.2f}  L{line}: {text}\n")
    print(report.getvalue())


MICRO = (
    ("np.all(np.isfinite(q))", "np.all(np.isfinite(q))"),
    ("np.isfinite(q).all()", "np.isfinite(q).all()"),
    ("math.isfinite(q @ q)", "math.isfinite(q @ q)"),
    ("np.max(np.abs(dq)) > 1e6", "np.max(np.abs(dq)) > 1e6"),
    ("math.isfinite(s := dq @ dq) and s <= 1e12", "math.isfinite(s := dq @ dq) and s <= 1e12"),
    ("np.minimum(np.maximum(tau, -lim), lim)", "np.minimum(np.maximum(tau, -lim), lim)"),
    ("np.clip(tau, -lim, lim)", "np.clip(tau, -lim, lim)"),
    ("q.copy()", "q.copy()"),
    ("np.zeros(3)", "np.zeros(3)"),
    ("np.asarray(tau, dtype=float).reshape(3)", "np.asarray(tau, dtype=float).reshape(3)"),
    ("log[5] = q", "log[5] = q"),
    ("float(t_log[k])", "float(t_log[5])"),
    ("k * dt", "5 * dt"),
    (
        "limit check: 2 compares, 2 any()",
        "b = q < lo - 1e-9; a = q > hi + 1e-9; b.any() or a.any()",
    ),
    ("limit check: one fused any()", "((q < lo_tol) | (q > hi_tol)).any()"),
    ("Kp @ (q_d - q) - Kd @ dq", "Kp @ (q_d - q) - Kd @ dq"),
    ("validate.vector('q', q, 3)", "vector('q', q, 3)"),
    ("np.triu(B) + np.triu(B, 1).T", "np.triu(B) + np.triu(B, 1).T"),
    ("np.linalg.solve(B, tau) 3x3", "np.linalg.solve(B, tau)"),
    ("np.array(J).reshape(6, 3)", "np.array(J).reshape(6, 3)"),
    ("q + dt * dq (numpy)", "q + dt * dq"),
    ("pin.integrate(model, q, dq * dt)", "pin.integrate(model, data_q, dq * dt)"),
    ("pin.forwardKinematics(model, data, q)", "pin.forwardKinematics(model, data, q)"),
    (
        "pin.updateFramePlacement(...).translation.copy()",
        "pin.updateFramePlacement(model, data, fid).translation.copy()",
    ),
    ("pin.computeGeneralizedGravity", "pin.computeGeneralizedGravity(model, data, q)"),
    ("pin.aba", "pin.aba(model, data, q, dq, tau)"),
    ("pin.rnea", "pin.rnea(model, data, q, dq, tau)"),
    ("pin.crba", "pin.crba(model, data, q)"),
    ("pin.nonLinearEffects", "pin.nonLinearEffects(model, data, q, dq)"),
    ("pin.computeFrameJacobian LWA", "pin.computeFrameJacobian(model, data, q, fid, LWA)"),
    ("pin.framesForwardKinematics", "pin.framesForwardKinematics(model, data, q)"),
)


def micro() -> None:
    """Cost of single statements of a step [µs], best of 5 x 20,000."""
    import math

    import numpy as np
    import pinocchio as pin

    from ppp_pin import _validate, load_robot

    robot = load_robot()
    names = {
        "np": np,
        "pin": pin,
        "math": math,
        "vector": _validate.vector,
        "model": robot.model,
        "data": robot.data,
        "fid": robot.ee_frame_id,
        "LWA": pin.ReferenceFrame.LOCAL_WORLD_ALIGNED,
        "q": np.array([0.05, 0.02, 0.1]),
        "data_q": np.array([0.05, 0.02, 0.1]),
        "dq": np.array([0.1, 0.2, 0.3]),
        "tau": np.array([1.0, 2.0, 3.0]),
        "lim": np.full(3, 50.0),
        "q_d": np.array([0.1, 0.1, 0.15]),
        "Kp": 400.0 * np.eye(3),
        "Kd": 80.0 * np.eye(3),
        "lo": robot.q_lower,
        "hi": robot.q_upper,
        "lo_tol": robot.q_lower - 1e-9,
        "hi_tol": robot.q_upper + 1e-9,
        "log": np.empty((10, 3)),
        "t_log": np.arange(10) * 1e-3,
        "dt": 1e-3,
    }
    names["B"] = np.array(pin.crba(robot.model, robot.data, names["q"]))
    names["J"] = pin.computeFrameJacobian(
        robot.model, robot.data, names["q"], robot.ee_frame_id, names["LWA"]
    )
    print("statement costs (best of 5 x 20,000, µs):")
    for label, statement in MICRO:
        best = min(timeit.repeat(statement, globals=names, number=20_000, repeat=5))
        print(f"  {best / 20_000 * 1e6:7.3f}  {label}")


def main(argv: list[str]) -> int:
    if "--micro" in argv:
        micro()
        return 0
    names = tuple(argv) or DEFAULT
    for name in names:
        experiments.run(name)
        us, steps = plain_us_per_step(name)
        print(f"\n==== {name}: {steps} steps, {us:.2f} µs/step without a profiler ====")
        cprofile(name, steps)
        line_profile(name, steps)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
