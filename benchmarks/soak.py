"""Soak: many good and bad ``ppp-pin`` invocations, some killed at random, then an audit.

Runs ``--count`` invocations (default 200), ``--parallel`` at a time, into three shared
output folders (so that writers meet in one folder): short good runs with and without plots,
bad usage (exit 2), diverging runs (exit 1), long runs stopped by SIGTERM, SIGINT or SIGKILL
at a random time, a few reports stopped the same way, short sweeps (two workers, some with
``--save-runs``) into one shared ``sweep`` folder per output folder, long sweeps stopped by a
signal, and ``compare`` of the saved runs (exit 0, or 2 where a folder holds runs of several
families). Each command runs in its own session, with ``TMPDIR`` a private folder; its exit
status must be the one its kind allows, and its peak memory (``wait4``'s ``ru_maxrss``) is
recorded.

An invocation still running after 300 s is reported as hung (and its group killed).

Then one more short run into each folder and a report into each report folder (the "later
runs" that remove what a SIGKILL left), and the audit:

- no process of any invocation is alive;
- no temporary: no ``.ppp-pin-tmp`` folder, no ``*.tmp`` file, anywhere, and nothing left
  in the private ``TMPDIR``;
- every result set is consistent: each NAME.json has its NAME.npz with the same ``run_id``;
  each sweep folder holds its four files or none, all four with one ``sweep_id`` (the csv's
  last column, sweep.json, the PNGs' text chunk);
- memory bounded: the largest peak resident size of any invocation (wait4 reports the largest
  of the process and its reaped children, e.g. a report's workers) is below the default
  limit (2 GiB).

    PYTHONPATH=. python benchmarks/soak.py [--count 200] [--parallel 2] [--seed 1] [--json] [--keep]

Exit status 0 when the audit passes, 1 otherwise.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import random
import resource
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

PPP = [
    "joint_pd_gravity",
    "joint_pd_sine",
    "joint_inverse_dynamics",
    "compliance_contact",
    "impedance_contact",
    "admittance_free",
    "force_control",
    "adaptive_1dof",
]
BAD_USAGE = [
    ["run", "no_such_experiment"],
    ["run", "joint_pd_gravity", "--set", "dt=1e-300"],
    ["run", "joint_pd_gravity", "--set", "duration=1e6"],
    ["run", "joint_pd_gravity", "--set", "duration=3000"],
    ["run", "joint_pd_gravity", "--set", "Kp=banana"],
    ["run", "joint_pd_gravity", "--max-memory", "0"],
    ["view", "joint_pd_gravity", "--fps", "0"],
    ["view", "joint_pd_gravity", "--fps", "1e9", "--html", "{out}/page.html"],
    ["view", "joint_pd_gravity", "--port", "70000"],
    ["run", "joint_pd_gravity", "--robot", "rrp", "--set", "robot=rpr"],
    ["sweep", "joint_pd_gravity", "--random", "Kd=-1e308:1e308", "--samples", "2",
     "--out", "{out}/sweep"],
    ["sweep", "joint_pd_gravity", "--set", "Kp=1", "--scheduler", "", "--out", "{out}/sweep"],
    ["sweep", "joint_pd_gravity", "--set", "Kp=1,2", "--set", "duration=1e6",
     "--out", "{out}/sweep"],
    ["urdf", "{repo}/urdf/rrp.toml", "-o", "{out}"],
    ["compare", "{out}/nowhere.npz", "{out}/nowhere.npz", "-o", "{out}/compare.png"],
]
DIVERGING = [
    ["run", "joint_pd_gravity", "--set", "Kp=1e9", "--set", "Kd=0", "--set", "torque_limit=1e12"],
    ["run", "compliance_contact", "--set", "stiffness=1e9"],
]
STATUS = {"good": {0}, "usage": {2}, "diverging": {1}, "compare": {0, 2}}
SWEEP_FILES = ("sweep.csv", "sweep.json", "sweep_overlay.png", "sweep_metrics.png")
KILLS = {"SIGTERM": signal.SIGTERM, "SIGINT": signal.SIGINT, "SIGKILL": signal.SIGKILL}
HUNG = 300.0  # [s] an invocation still running then is hung: killed (group) and reported


@dataclass
class Invocation:
    kind: str
    args: list[str]
    out: Path
    kill: str | None = None
    kill_after: float = 0.0
    status: int | None = None
    peak: int = 0  # [B]
    pid: int = 0
    process: subprocess.Popen | None = field(default=None, repr=False)
    started: float = 0.0
    hung: bool = False


def _plan(rng: random.Random, count: int, folders: list[Path]) -> list[Invocation]:
    plan = []
    for _ in range(count):
        out = rng.choice(folders)
        roll = rng.random()
        if roll < 0.40:
            name = rng.choice(PPP)
            args = ["run", name, "--set", f"duration={rng.choice([0.05, 0.2, 0.5])}"]
            if rng.random() < 0.5:
                args.append("--no-plot")
            plan.append(Invocation("good", args, out))
        elif roll < 0.55:
            plan.append(Invocation("usage", list(rng.choice(BAD_USAGE)), out))
        elif roll < 0.62:
            plan.append(Invocation("diverging", list(rng.choice(DIVERGING)), out))
        elif roll < 0.70:
            kps = ",".join(str(rng.randint(50, 900)) for _ in range(rng.randint(1, 4)))
            args = ["sweep", rng.choice(PPP[:3]), "--set", f"Kp={kps}", "--set",
                    "duration=0.05", "--workers", "2", "--no-progress", "--out", "{out}/sweep"]
            if rng.random() < 0.3:
                args.append("--save-runs")
            plan.append(Invocation("good", args, out))
        elif roll < 0.76:
            kps = ",".join(str(k) for k in range(100, 300))
            args = ["sweep", "joint_pd_gravity", "--set", f"Kp={kps}", "--set", "duration=0.5",
                    "--workers", "2", "--no-progress", "--out", "{out}/sweep"]
            kill = rng.choice(list(KILLS))
            plan.append(Invocation("killed", args, out, kill, rng.uniform(0.5, 8.0)))
        elif roll < 0.80:
            plan.append(Invocation("compare", ["compare", "{out}", "-o", "{out}/compare.png"],
                                   out))
        elif roll < 0.96:
            name = rng.choice(PPP)
            args = ["run", name, "--set", f"duration={rng.choice([5, 20, 60])}"]
            if rng.random() < 0.3:
                args.append("--no-plot")
            kill = rng.choice(list(KILLS))
            plan.append(Invocation("killed", args, out, kill, rng.uniform(0.2, 3.0)))
        else:
            kill = rng.choice(list(KILLS))
            plan.append(Invocation("killed", ["report", "--no-progress"], out / "report", kill,
                                   rng.uniform(2.0, 12.0)))
    return plan


def _start(item: Invocation, env: dict[str, str]) -> None:
    item.out.mkdir(parents=True, exist_ok=True)
    repo = str(Path(__file__).resolve().parents[1])
    args = [a.replace("{out}", str(item.out)).replace("{repo}", repo) for a in item.args]
    if item.args[0] in ("run", "report"):
        args += ["--out", str(item.out)]
    item.process = subprocess.Popen(
        [sys.executable, "-m", "ppp_pin", *args],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        stdin=subprocess.DEVNULL,
        env=env,
        start_new_session=True,
    )
    item.pid = item.process.pid
    item.started = time.monotonic()


def _poll(item: Invocation) -> bool:
    """Reap ``item`` if it ended (recording status and peak memory); True when it has."""
    assert item.process is not None
    if item.kill and time.monotonic() - item.started >= item.kill_after:
        with contextlib.suppress(ProcessLookupError):  # not reaped yet: still our child
            os.kill(item.pid, KILLS[item.kill])
        item.kill_after = float("inf")  # once
    if not item.hung and time.monotonic() - item.started > HUNG:
        item.hung = True
        with contextlib.suppress(ProcessLookupError):
            os.killpg(item.pid, signal.SIGKILL)
    pid, status, usage = os.wait4(item.pid, os.WNOHANG)
    if pid == 0:
        return False
    item.status = os.waitstatus_to_exitcode(status)
    item.process.returncode = item.status
    item.peak = usage.ru_maxrss * 1024
    return True


def _allowed(item: Invocation) -> set[int]:
    if item.kind != "killed":
        return STATUS[item.kind]
    signum = KILLS[item.kill or "SIGTERM"]
    # finished before the signal (a report may fail a check; a sweep ends 0)
    ending = {0, 1} if item.args[0] == "report" else {0}
    if signum == signal.SIGKILL:
        return ending | {-9}
    # -signum: the signal came during the interpreter's start-up, before ppp-pin's main()
    # installed its handlers (nothing was written yet); counted apart in the verdict
    return ending | {128 + int(signum), -int(signum)}


def _statuses(done: list[Invocation]) -> dict[str, int]:
    counts: dict[str, int] = {}
    for item in done:
        label = f"{item.args[0]} {item.kind}{' ' + item.kill if item.kill else ''} -> "
        label += str(item.status)
        counts[label] = counts.get(label, 0) + 1
    return dict(sorted(counts.items()))


def _alive(pgids: list[int]) -> list[int]:
    import psutil

    left = []
    for process in psutil.process_iter(["pid"]):
        try:
            if os.getpgid(process.pid) in pgids and process.status() != psutil.STATUS_ZOMBIE:
                left.append(process.pid)
        except (ProcessLookupError, psutil.NoSuchProcess):
            continue
    return left


def _audit(root: Path) -> dict[str, object]:
    temporaries = sorted(
        str(p.relative_to(root))
        for p in root.rglob("*")
        if p.name == ".ppp-pin-tmp" or p.name.endswith(".tmp")
    )
    sets = inconsistent = 0
    problems = []
    sweeps, sweep_problems = 0, []
    for folder in sorted({p.parent for p in root.rglob("sweep*") if p.name in SWEEP_FILES}):
        sweeps += 1
        problem = _sweep_set_problem(folder)
        if problem:
            sweep_problems.append(f"{folder.relative_to(root)}: {problem}")
    for summary in root.rglob("*.json"):
        if summary.name in ("verification.json", "sweep.json"):
            continue
        sets += 1
        npz = summary.with_suffix(".npz")
        try:
            json_id = json.loads(summary.read_text())["run_id"]
            with np.load(npz) as data:
                npz_id = str(data["run_id"])
        except (OSError, KeyError, ValueError) as exc:
            inconsistent += 1
            problems.append(f"{summary.relative_to(root)}: {exc}")
            continue
        if json_id != npz_id:
            inconsistent += 1
            problems.append(f"{summary.relative_to(root)}: json {json_id} npz {npz_id}")
    orphans = [str(p.relative_to(root)) for p in root.rglob("*.npz")
               if not p.with_suffix(".json").exists()]
    private_tmp = root / "tmp"
    temporaries += sorted(f"tmp/{p.relative_to(private_tmp)}" for p in private_tmp.rglob("*"))
    return {"temporaries": temporaries, "sets": sets, "inconsistent": inconsistent,
            "sweep_sets": sweeps, "problems": problems + sweep_problems + [
                f"{o}: no json" for o in orphans]}


def _sweep_set_problem(folder: Path) -> str | None:
    """None when ``folder`` holds the four files of one sweep (or none of them)."""
    import csv

    from PIL import Image

    present = [name for name in SWEEP_FILES if (folder / name).exists()]
    if not present:
        return None
    if len(present) != len(SWEEP_FILES):
        return f"only {present} of the sweep's four files"
    try:
        with open(folder / "sweep.csv", newline="") as stream:
            lines = list(csv.reader(stream))
        ids = {line[-1] for line in lines[1:]} | {
            json.loads((folder / "sweep.json").read_text())["sweep_id"]}
        for figure in ("sweep_overlay.png", "sweep_metrics.png"):
            with Image.open(folder / figure) as image:
                ids.add(image.text.get("sweep_id"))
    except (OSError, KeyError, ValueError) as exc:
        return f"unreadable: {exc}"
    if lines[0][-1] != "sweep_id" or len(ids) != 1:
        return f"files of several sweeps: {sorted(map(str, ids))}"
    return None


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--count", type=int, default=200, help="invocations (default 200)")
    parser.add_argument("--parallel", type=int, default=2, help="at once (default 2)")
    parser.add_argument("--seed", type=int, default=1, help="random seed (default 1)")
    parser.add_argument("--json", action="store_true", help="print the verdict as JSON")
    parser.add_argument("--keep", action="store_true", help="keep the folder even when ok")
    args = parser.parse_args()
    from ppp_pin import resources

    rng = random.Random(args.seed)
    root = Path(tempfile.mkdtemp(prefix="ppp-pin-soak-"))
    folders = [root / f"out{i}" for i in range(3)]
    repo = Path(__file__).resolve().parents[1]
    (root / "tmp").mkdir()
    env = {**os.environ, "PYTHONPATH": str(repo), "PYTHONWARNINGS": "ignore",
           "TMPDIR": str(root / "tmp")}
    plan = _plan(rng, args.count, folders)
    start = time.monotonic()
    pending, running, done = list(plan), [], []
    while pending or running:
        while pending and len(running) < args.parallel:
            item = pending.pop(0)
            _start(item, env)
            running.append(item)
        for item in list(running):
            if _poll(item):
                running.remove(item)
                done.append(item)
        time.sleep(0.02)
    before_cleanup = _audit(root)
    later_runs = [  # the later runs that remove what a SIGKILL left behind
        Invocation("good", ["run", "joint_pd_gravity", "--set", "duration=0.05"], folder)
        for folder in folders
    ] + [
        Invocation("good", ["report", "--no-progress"], folder / "report")
        for folder in folders
        if (folder / "report").is_dir()
    ] + [
        Invocation("good", ["sweep", "joint_pd_gravity", "--set", "Kp=100", "--set",
                            "duration=0.05", "--workers", "1", "--no-progress", "--out",
                            str(folder / "sweep")], folder)
        for folder in folders
        if (folder / "sweep").is_dir()
    ]
    for later in later_runs:
        _start(later, env)
        while not _poll(later):
            time.sleep(0.02)
        done.append(later)
    time.sleep(0.5)
    audit = _audit(root)
    wrong = [
        f"{' '.join(i.args)} [{i.kind}{', ' + i.kill if i.kill else ''}] "
        f"{'hung, killed' if i.hung else 'exited'} {i.status}"
        for i in done
        if i.status not in _allowed(i) or i.hung
    ]
    left = _alive([item.pid for item in done])
    peak = max(item.peak for item in done)
    kinds: dict[str, int] = {}
    for item in plan:
        label = f"{item.args[0]} {item.kind}" + (f" {item.kill}" if item.kill else "")
        kinds[label] = kinds.get(label, 0) + 1
    verdict = {
        "invocations": len(plan),
        "kinds": kinds,
        "seconds": round(time.monotonic() - start, 1),
        "wrong_status": wrong,
        "statuses": _statuses(done),
        "later_runs": len(later_runs),
        "stopped_in_start_up": sum(
            1 for i in done if i.kill not in (None, "SIGKILL") and i.status == -KILLS[i.kill]
        ),
        "processes_left": left,
        "temporaries_before_later_run": before_cleanup["temporaries"],
        "temporaries": audit["temporaries"],
        "result_sets": audit["sets"],
        "sweep_sets": audit["sweep_sets"],
        "inconsistent_sets": audit["inconsistent"],
        "problems": audit["problems"],
        "peak_memory_bytes": peak,
        "memory_limit_bytes": resources.DEFAULT_MAX_MEMORY,
        "own_peak_memory_bytes": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024,
        "folder": str(root),
    }
    ok = not (wrong or left or audit["temporaries"] or audit["inconsistent"]
              or audit["problems"]) and peak < resources.DEFAULT_MAX_MEMORY
    verdict["ok"] = ok
    if ok and not args.keep:
        shutil.rmtree(root)
    if args.json:
        print(json.dumps(verdict, indent=2))
    else:
        for key, value in verdict.items():
            print(f"{key}: {value}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
