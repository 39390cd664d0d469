"""Simulation speed of ppp-pin against MuJoCo and the cost floors.

    python benchmarks/run.py            # full run (about 9 minutes)
    python benchmarks/run.py --quick    # 3 rounds, no `ppp-pin report`

In one process, interleaved (round-robin rounds; per case the best round, the one least
disturbed by the shared machine's other load, as timeit advises), it times:

- every registered experiment's simulation (its ``simulate`` call, recorded from a run and
  replayed: the model and the step loop, what the MuJoCo reference times, the column the
  targets are judged on) and its whole ``experiments.run(name)`` (configuration checks, robot,
  simulation, metrics, result; no saving), per step;
- a MuJoCo reference of the same plant (benchmarks/ppp.xml) and law for the joint-space
  experiments (mj_step1 -> Python law -> mj_step2), and two operational laws;
- the Pinocchio-calls-only floor of each experiment (its recorded Pinocchio calls replayed);
- the pure-Python closed form of the PPP under joint PD (constant B and g);
- the 10 s set-up: joint PD + gravity compensation for 10 s at 1 ms.

Then ``ppp-pin report`` end to end and ``import ppp_pin`` in subprocesses, the correctness
checks (MuJoCo and ppp-pin reach the same state), the targets (PASS/FAIL, printed, never
asserted: joint laws ≤ 0.8x MuJoCo, interaction laws ≤ 2x the MuJoCo joint PD reference, the
arms' pose-task laws ≤ 3x their Pinocchio floor, no experiment more than 5 % slower than the
table before the issue-12 redesign, the report, the import) and the result digests against
benchmarks/digests.json (``--write-digests`` records them; ``results.py --compare`` compares the
arrays themselves within a tolerance).
"""

from __future__ import annotations

import argparse
import datetime
import gc
import hashlib
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import pinocchio as pin

sys.path.insert(0, str(Path(__file__).resolve().parent))

import floors
import mujoco_reference

from ppp_pin import experiments, load_robot
from ppp_pin.control.gains import gain_matrix
from ppp_pin.sim import simulate

HERE = Path(__file__).resolve().parent
DIGESTS = HERE / "digests.json"
JOINT_SECTIONS = (6, 7, 8)
OPERATIONAL_SECTIONS = tuple(range(9, 16))
ISSUE_DURATION = 10.0
TARGET_JOINT_RATIO = 0.8
TARGET_OPERATIONAL_RATIO = 2.0
TARGET_ARM_FLOOR_RATIO = 3.0  # the arms' pose-task laws against their own Pinocchio-calls floor
TARGET_NO_SLOWER = 1.05  # against the table measured before the issue-12 redesign (below)

#: Simulation µs/step of every experiment before the issue-12 redesign (benchmarks/README.md,
#: "Measured — 2026-12-14 (phase 4)", best of 7 rounds): the "no slower by more than 5 %" check.
BEFORE_REDESIGN = {
    "joint_pd_gravity": 8.34,
    "joint_pd_no_gravity": 7.33,
    "joint_pd_sine": 8.85,
    "joint_inverse_dynamics": 10.06,
    "joint_inverse_dynamics_mismatch": 10.28,
    "adaptive_1dof": 15.85,
    "adaptive_ppp": 19.01,
    "operational_pd_gravity": 10.34,
    "operational_pd_no_gravity": 9.37,
    "operational_inverse_dynamics": 18.54,
    "compliance_free": 10.82,
    "compliance_contact": 12.38,
    "impedance_free": 20.44,
    "impedance_contact": 22.04,
    "admittance_free": 24.98,
    "admittance_contact": 26.40,
    "force_control": 22.52,
    "parallel_force_position": 24.27,
    "ur5_joint_inverse_dynamics": 12.57,
    "ur5_operational_inverse_dynamics": 81.94,
    "ur5_impedance_contact": 89.07,
    "panda_operational_inverse_dynamics": 87.52,
    "panda_force_control": 96.77,
}
TARGET_REPORT_S = 20.0
TARGET_IMPORT_S = 0.5


@dataclass
class Case:
    """One timed thing: ``run()`` is called once per round."""

    label: str
    run: Callable[[], Any]
    steps: int
    times: list[float] = field(default_factory=list)

    @property
    def median(self) -> float:
        return statistics.median(self.times)

    @property
    def best(self) -> float:
        return min(self.times)

    @property
    def us_per_step(self) -> float:
        """The best round's time per step [µs] (rounds disturbed by other load only add)."""
        return 1e6 * self.best / self.steps


@dataclass
class ExperimentCase:
    name: str
    section: int
    case: Case
    simulation: Case
    floor: Case
    reference: Case | None
    result: Any
    calls_per_step: dict[str, float]


def machine() -> dict[str, str]:
    cpu = "unknown"
    with open("/proc/cpuinfo") as stream:
        for line in stream:
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    return {
        "date": datetime.date.today().isoformat(),
        "nproc": str(os.cpu_count()),
        "cpu": cpu,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "pinocchio": pin.__version__,
        "mujoco": mujoco.__version__,
        "loadavg": " ".join(f"{v:.2f}" for v in os.getloadavg()),
    }


def digest(result: Any) -> str:
    """SHA-256 of every array of the result's npz (names, dtypes, shapes, bytes)."""
    sha = hashlib.sha256()
    for key, value in sorted(result.npz_arrays().items()):
        array = np.ascontiguousarray(value)
        sha.update(f"{key}:{array.dtype.str}:{array.shape}".encode())
        sha.update(array.tobytes())
    return sha.hexdigest()


def discover(notes: list[str]) -> list[ExperimentCase]:
    """Every experiment that runs now, with its recorded Pinocchio calls and its reference."""
    found = []
    for spec in experiments.specs():
        name = spec.name
        try:
            config = experiments.config(name)
        except ModuleNotFoundError as exc:
            notes.append(f"{name}: skipped, module not written yet ({exc.name})")
            continue
        except Exception as exc:  # an experiment under construction
            notes.append(f"{name}: skipped, its configuration fails: {type(exc).__name__}: {exc}")
            continue
        try:
            experiments.run(name)  # warm: load_robot's cache, then the calls of a steady run
            with floors.PinocchioCalls() as calls:
                result = experiments.run(name)
        except Exception as exc:  # an experiment under construction
            notes.append(f"{name}: skipped, it fails: {type(exc).__name__}: {exc}")
            continue
        steps = result.sim.settings.steps
        counts = {key: value / steps for key, value in calls.counts().most_common()}
        args, kwargs = floors.captured_simulation(name)
        reference = mujoco_reference.for_experiment(name, config)
        found.append(
            ExperimentCase(
                name=name,
                section=spec.section,
                case=Case(name, lambda name=name: experiments.run(name), steps),
                simulation=Case(f"sim[{name}]", lambda a=args, k=kwargs: simulate(*a, **k), steps),
                floor=Case(f"pinocchio-floor[{name}]", calls.replay, steps),
                reference=None
                if reference is None
                else Case(reference.label, reference.run, reference.steps),
                result=result,
                calls_per_step=counts,
            )
        )
    return found


def issue_cases(robot: Any) -> tuple[list[Case], Any]:
    """Issue 7's set-up: joint PD + gravity compensation, 10 s at 1 ms (10,000 steps)."""
    config = experiments.config("joint_pd_gravity", duration=ISSUE_DURATION)
    steps = round(config.duration / config.dt)
    with floors.PinocchioCalls() as calls:
        result = experiments.run("joint_pd_gravity", duration=ISSUE_DURATION)
    reference = mujoco_reference.for_experiment("joint_pd_gravity", config)
    zero = np.zeros(robot.nq)
    B = pin.crba(robot.model, robot.data, zero)
    b = tuple(float(B[i, i]) for i in range(3))
    g = tuple(float(v) for v in pin.computeGeneralizedGravity(robot.model, robot.data, zero))

    def closed_form() -> np.ndarray:
        return floors.closed_form_pd(
            config.q_d,
            config.Kp,
            config.Kd,
            b,
            g,
            duration=config.duration,
            dt=config.dt,
            torque_limit=config.torque_limit,
        )

    Kp, Kd = gain_matrix("Kp", config.Kp, robot.nv), gain_matrix("Kd", config.Kd, robot.nv)

    def stripped() -> dict[str, np.ndarray]:
        return floors.stripped_loop_pd(
            robot,
            config.q_d,
            Kp,
            Kd,
            duration=config.duration,
            dt=config.dt,
            torque_limit=config.torque_limit,
        )

    cases = [
        Case(
            "joint_pd_gravity@10s",
            lambda: experiments.run("joint_pd_gravity", duration=10.0),
            steps,
        ),
        Case("mujoco[joint_pd_gravity]@10s", reference.run, steps),
        Case("pinocchio-floor[joint_pd_gravity]@10s", calls.replay, steps),
        Case("closed-form-python[joint_pd_gravity]@10s", closed_form, steps),
        Case("stripped-loop[joint_pd_gravity]@10s", stripped, steps),
    ]
    return cases, (result, reference, closed_form, stripped)


def time_rounds(cases: list[Case], rounds: int) -> None:
    """Round-robin: every case once per round, in the same order; gc collected before each."""
    for index in range(rounds):
        for case in cases:
            gc.collect()
            start = time.perf_counter()
            case.run()
            case.times.append(time.perf_counter() - start)
        print(f"  round {index + 1}/{rounds} done", file=sys.stderr, flush=True)


def subprocess_seconds(command: list[str], repeats: int, cwd: Path | None = None) -> list[float]:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        subprocess.run(command, check=True, capture_output=True, cwd=cwd)
        times.append(time.perf_counter() - start)
    return times


def import_time(repeats: int) -> dict[str, Any]:
    """``python -c "import ppp_pin"`` minus bare ``python -c pass``, interleaved medians."""
    bare, full = [], []
    for _ in range(repeats):
        bare += subprocess_seconds([sys.executable, "-c", "pass"], 1)
        full += subprocess_seconds([sys.executable, "-c", "import ppp_pin"], 1)
    heavy = subprocess.run(
        [
            sys.executable,
            "-c",
            "import sys, ppp_pin; print(' '.join(m for m in ('matplotlib', 'meshcat', 'sympy',"
            " 'mujoco', 'tqdm', 'markdown', 'yourdfpy') if m in sys.modules))",
        ],
        check=True,
        capture_output=True,
        text=True,
    ).stdout.strip()
    profile = subprocess.run(
        [sys.executable, "-X", "importtime", "-c", "import ppp_pin"],
        check=True,
        capture_output=True,
        text=True,
    ).stderr
    bare_profile = subprocess.run(
        [sys.executable, "-X", "importtime", "-c", "pass"],
        check=True,
        capture_output=True,
        text=True,
    ).stderr
    already = {line.split("|")[-1].strip() for line in bare_profile.splitlines()}
    top = []
    for line in profile.splitlines()[1:]:
        parts = line.split("|")
        name = parts[-1].strip() if len(parts) == 3 else ""
        if name and "." not in name and name not in already and name != "ppp_pin":
            top.append((int(parts[1]), name))
    top.sort(reverse=True)
    return {
        "seconds": statistics.median(full) - statistics.median(bare),
        "python_seconds": statistics.median(bare),
        "heavy_modules_loaded": heavy or "none",
        "top_level_imports_us": top[:8],
    }


def report_time(repeats: int) -> dict[str, Any]:
    """``python -m ppp_pin report --out TMP --no-progress`` end to end."""
    times, failure = [], None
    for _ in range(repeats):
        with tempfile.TemporaryDirectory() as out:
            start = time.perf_counter()
            done = subprocess.run(
                [sys.executable, "-m", "ppp_pin", "report", "--out", out, "--no-progress"],
                capture_output=True,
                text=True,
            )
            elapsed = time.perf_counter() - start
        if done.returncode != 0:
            lines = (done.stderr or done.stdout).strip().splitlines()
            failure = f"exit {done.returncode}: {lines[-1] if lines else ''}"
            break
        times.append(elapsed)
    return {"times": times, "failure": failure}


def compare(label: str, a: np.ndarray, b: np.ndarray) -> str:
    return f"{label}: max |diff| {np.abs(a - b).max():.3g}"


def correctness(found: list[ExperimentCase], issue: Any, robot: Any) -> list[str]:
    """MuJoCo and ppp-pin (and the closed form) on the same plant reach the same states."""
    lines = []
    worst = mujoco_reference.model_check(robot)
    lines.append(
        "model: MuJoCo vs Pinocchio at 5 random states: "
        + ", ".join(f"{key} {value:.2g}" for key, value in worst.items())
    )
    result, reference, closed_form, stripped = issue
    log = reference.run()
    sim = result.sim
    lines.append(
        f"joint_pd_gravity@10s final q: ppp-pin {np.array2string(sim.q[-1], precision=9)}, "
        f"MuJoCo {np.array2string(log.q[-1], precision=9)}; "
        + compare("final q", sim.q[-1], log.q[-1])
        + ", "
        + compare("final dq", sim.dq[-1], log.dq[-1])
        + ", "
        + compare("all q", sim.q, log.q)
        + ", "
        + compare("all tau", sim.tau, log.tau)
    )
    form = closed_form()
    lines.append(
        "joint_pd_gravity@10s vs closed form: "
        + compare("all q", sim.q, form[:, 0:3])
        + ", "
        + compare("all tau", sim.tau, form[:, 6:9])
    )
    bare = stripped()
    same = [key for key, value in bare.items() if value.tobytes() == getattr(sim, key).tobytes()]
    lines.append(
        "joint_pd_gravity@10s vs the stripped loop: identical bytes in "
        + (", ".join(same) if same else "nothing")
        + f" (of {', '.join(bare)})"
    )
    for item in found:
        if item.reference is None:
            continue
        log = item.reference.run()
        sim = item.result.sim
        events = len(sim.limit_events)
        lines.append(
            f"{item.name}: "
            + compare("final q", sim.q[-1], log.q[-1])
            + ", "
            + compare("all q", sim.q, log.q)
            + ", "
            + compare("all tau", sim.tau, log.tau)
            + f" (limit events in ppp-pin: {events}, joint_limits={sim.settings.joint_limits!r})"
        )
    return lines


def table(found: list[ExperimentCase], extra: list[Case], pd_reference: Case | None) -> str:
    rows = [
        "| experiment | steps | simulation µs/step | ratio to MuJoCo | whole run µs/step "
        "| its ratio | ratio to Pinocchio floor |",
        "|---|---:|---:|---:|---:|---:|---:|",
    ]
    pd_us = pd_reference.us_per_step if pd_reference is not None else None

    def ratio(us: float, item: ExperimentCase) -> str:
        if item.reference is not None:
            return f"{us / item.reference.us_per_step:.2f}"
        if pd_us is not None:
            return f"{us / pd_us:.2f} (vs joint PD ref)"
        return "n/a"

    for item in found:
        case, sim = item.case, item.simulation
        own = ratio(sim.us_per_step, item)
        rows.append(
            f"| {item.name} | {case.steps} | {sim.us_per_step:.2f} | {own} "
            f"| {case.us_per_step:.2f} | {ratio(case.us_per_step, item)} "
            f"| {sim.us_per_step / item.floor.us_per_step:.1f} |"
        )
    for item in found:
        for case in (item.reference, item.floor):
            if case is not None:
                rows.append(f"| {case.label} | {case.steps} | {case.us_per_step:.2f} | | | | |")
    mujoco_10s = next((c for c in extra if c.label == "mujoco[joint_pd_gravity]@10s"), None)
    for case in extra:
        ratio_text = ""
        if case.label.startswith("stripped-loop") and mujoco_10s is not None:
            ratio_text = f"{case.us_per_step / mujoco_10s.us_per_step:.2f}"
        rows.append(
            f"| {case.label} | {case.steps} | {case.us_per_step:.2f} | {ratio_text} | | | |"
        )
    return "\n".join(rows)


def targets(
    found: list[ExperimentCase],
    pd_reference: Case | None,
    issue: list[Case],
    report: dict[str, Any] | None,
    imports: dict[str, Any],
    digests: tuple[list[str], list[str], list[str]],
) -> list[str]:
    lines = []
    for item in found:
        if item.section in JOINT_SECTIONS:
            if item.reference is None:
                lines.append(f"n/a   {item.name}: no MuJoCo reference of this law")
                continue
            ratio = item.simulation.us_per_step / item.reference.us_per_step
            whole = item.case.us_per_step / item.reference.us_per_step
            verdict = "PASS" if ratio <= TARGET_JOINT_RATIO else "FAIL"
            lines.append(
                f"{verdict}  {item.name}: {ratio:.2f}x MuJoCo (target <= {TARGET_JOINT_RATIO}; "
                f"whole run {whole:.2f}x)"
            )
        elif item.section not in OPERATIONAL_SECTIONS:
            ratio = item.simulation.us_per_step / item.floor.us_per_step
            if "joint" in item.name:
                lines.append(f"n/a   {item.name}: {ratio:.2f}x its Pinocchio floor (joint law)")
                continue
            verdict = "PASS" if ratio <= TARGET_ARM_FLOOR_RATIO else "FAIL"
            lines.append(
                f"{verdict}  {item.name}: {ratio:.2f}x its Pinocchio-calls floor "
                f"(target <= {TARGET_ARM_FLOOR_RATIO})"
            )
        elif pd_reference is not None:
            ratio = item.simulation.us_per_step / pd_reference.us_per_step
            whole = item.case.us_per_step / pd_reference.us_per_step
            verdict = "PASS" if ratio <= TARGET_OPERATIONAL_RATIO else "FAIL"
            lines.append(
                f"{verdict}  {item.name}: {ratio:.2f}x the MuJoCo joint PD reference "
                f"(target <= {TARGET_OPERATIONAL_RATIO}; whole run {whole:.2f}x)"
            )
    for item in found:
        before = BEFORE_REDESIGN.get(item.name)
        if before is None:
            continue
        ratio = item.simulation.us_per_step / before
        verdict = "PASS" if ratio <= TARGET_NO_SLOWER else "FAIL"
        lines.append(
            f"{verdict}  {item.name}: {item.simulation.us_per_step:.2f} us/step, {ratio:.2f}x the "
            f"table before the redesign ({before:.2f}; target <= {TARGET_NO_SLOWER})"
        )
    ours, theirs = issue[0], issue[1]
    ratio = ours.us_per_step / theirs.us_per_step
    verdict = "PASS" if ratio <= TARGET_JOINT_RATIO else "FAIL"
    lines.append(f"{verdict}  joint_pd_gravity@10s: {ratio:.2f}x MuJoCo (the 10 s set-up)")
    missing = [s.name for s in experiments.specs() if s.name not in {i.name for i in found}]
    if missing:
        lines.append(f"n/a   not yet measurable (not written or failing): {', '.join(missing)}")
    if report is None:
        lines.append("n/a   ppp-pin report: not run (--quick)")
    elif report["failure"]:
        lines.append(f"FAIL  ppp-pin report: failed ({report['failure']})")
    else:
        seconds = statistics.median(report["times"])
        verdict = "PASS" if seconds <= TARGET_REPORT_S else "FAIL"
        lines.append(f"{verdict}  ppp-pin report: {seconds:.1f} s (target <= {TARGET_REPORT_S})")
    verdict = "PASS" if imports["seconds"] <= TARGET_IMPORT_S else "FAIL"
    lines.append(
        f"{verdict}  import ppp_pin: {imports['seconds']:.3f} s (target <= {TARGET_IMPORT_S}); "
        f"heavy modules loaded: {imports['heavy_modules_loaded']}"
    )
    same, changed, new = digests
    if changed:
        lines.append(f"FAIL  no change of results: changed {', '.join(changed)}")
    elif same:
        lines.append(f"PASS  no change of results: {len(same)} digests identical")
    if new:
        lines.append(f"n/a   no baseline digest: {', '.join(new)} (--write-digests)")
    return lines


def check_digests(
    found: list[ExperimentCase], write: bool
) -> tuple[list[str], list[str], list[str]]:
    current = {item.name: digest(item.result) for item in found}
    if write:
        DIGESTS.write_text(json.dumps(current, indent=2, sort_keys=True) + "\n")
        print(f"wrote {len(current)} digests to {DIGESTS}")
    baseline = json.loads(DIGESTS.read_text()) if DIGESTS.is_file() else {}
    same = [name for name, value in current.items() if baseline.get(name) == value]
    changed = [name for name in current if name in baseline and baseline[name] != current[name]]
    new = [name for name in current if name not in baseline]
    return same, changed, new


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="3 rounds, no ppp-pin report")
    parser.add_argument("--rounds", type=int, help="rounds (default 7, --quick 3)")
    parser.add_argument("--report-runs", type=int, default=2, help="ppp-pin report runs")
    parser.add_argument("--write-digests", action="store_true", help="record result digests")
    parser.add_argument("--json", metavar="FILE", help="also write the measurements as JSON")
    args = parser.parse_args(argv)
    rounds = args.rounds or (3 if args.quick else 7)

    info = machine()
    print("## Machine\n")
    for key, value in info.items():
        print(f"- {key}: {value}")
    robot = load_robot()
    notes: list[str] = []
    found = discover(notes)
    issue, issue_objects = issue_cases(robot)
    os_refs = [Case(r.label, r.run, r.steps) for r in mujoco_reference.operational_references()]
    cases = [c for item in found for c in (item.case, item.simulation)]
    cases += [c for item in found for c in (item.reference, item.floor) if c is not None]
    cases += issue + os_refs
    print(f"\ntiming {len(cases)} cases, {rounds} rounds, interleaved ...", file=sys.stderr)
    time_rounds(cases, rounds)
    pd_reference = next((i.reference for i in found if i.name == "joint_pd_gravity"), None)

    print(f"\n## Simulation ({rounds} rounds, best of each)\n")
    print(table(found, issue + os_refs, pd_reference))
    print("\nPinocchio calls per step (recorded):")
    for item in found:
        calls = ", ".join(f"{name} {count:.2f}" for name, count in item.calls_per_step.items())
        print(f"- {item.name}: {calls}")
    if notes:
        print("\nSkipped:")
        for note in notes:
            print(f"- {note}")

    print("\n## Correctness (same plant, same law)\n")
    for line in correctness(found, issue_objects, robot):
        print(f"- {line}")

    load_times = []
    for _ in range(20):
        start = time.perf_counter()
        load_robot()
        load_times.append(time.perf_counter() - start)
    imports = import_time(5 if not args.quick else 3)
    report = None if args.quick else report_time(args.report_runs)
    print("\n## End to end\n")
    print(
        f"- load_robot() (inside every experiments.run): "
        f"{1e3 * statistics.median(load_times):.2f} ms"
    )
    print(
        f"- import ppp_pin: {1e3 * imports['seconds']:.0f} ms over bare python "
        f"({1e3 * imports['python_seconds']:.0f} ms); heavy modules loaded: "
        f"{imports['heavy_modules_loaded']}"
    )
    print(
        "- heaviest packages under import ppp_pin (-X importtime, cumulative ms): "
        + ", ".join(f"{name} {us / 1e3:.0f}" for us, name in imports["top_level_imports_us"])
    )
    if report is not None:
        shown = ", ".join(f"{t:.1f} s" for t in report["times"])
        print(
            f"- ppp-pin report: {shown or 'no complete run'}"
            + (f"; {report['failure']}" if report["failure"] else "")
        )

    digests = check_digests(found, args.write_digests)
    print("\n## Targets\n")
    for line in targets(found, pd_reference, issue, report, imports, digests):
        print(f"    {line}")
    print(f"\nload average at the end: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")

    if args.json:
        payload = {
            "machine": info,
            "rounds": rounds,
            "cases": {c.label: {"steps": c.steps, "times": c.times} for c in cases},
            "imports": imports,
            "report": report,
        }
        Path(args.json).write_text(json.dumps(payload, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
