"""SIGINT and SIGTERM stop ``ppp-pin run`` and ``ppp-pin report`` cleanly (ppp_pin._signals).

Each test starts the command in its own session and process group, waits until it is busy
(its output folder shows work under way), sends the signal, then checks the exit status, that
no process of the group is left and that no temporary file remains. The waits are bounded
(a hung command fails the test) but nothing here measures a duration.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pytest

from ppp_pin import _files
from ppp_pin.cli import main

WAIT = 60.0  # [s] the longest any step here may take before the test calls it hung


def _start(args, out: Path) -> subprocess.Popen:
    root = Path(__file__).resolve().parents[1]
    env = {**os.environ, "PYTHONPATH": str(root)}
    return subprocess.Popen(
        [sys.executable, "-m", "ppp_pin", *args, "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        env=env,
        start_new_session=True,
    )


def _wait_for(condition, what: str) -> None:
    deadline = time.monotonic() + WAIT
    while not condition():
        if time.monotonic() > deadline:
            pytest.fail(f"timed out waiting for {what}")
        time.sleep(0.05)


def _group(pgid: int) -> list[psutil.Process]:
    alive = []
    for process in psutil.process_iter(["pid"]):
        try:
            if os.getpgid(process.pid) == pgid and process.status() != psutil.STATUS_ZOMBIE:
                alive.append(process)
        except (ProcessLookupError, psutil.NoSuchProcess):
            continue
    return alive


def _leftovers(out: Path) -> list[str]:
    return sorted(str(p.relative_to(out)) for p in out.rglob("*") if p.name.startswith("."))


def _simulating(process: psutil.Process) -> bool:
    """The run has its robot loaded and is inside the simulation (busy on a CPU)."""
    return process.cpu_times().user > 1.0


@pytest.mark.parametrize(("signum", "status"), [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_a_signal_stops_a_long_run_with_its_status_and_leaves_nothing(tmp_path, signum, status):
    out = tmp_path / "out"
    child = _start(["run", "joint_pd_gravity", "--set", "duration=600", "--no-plot"], out)
    _wait_for(lambda: _simulating(psutil.Process(child.pid)), "the simulation to start")
    child.send_signal(signum)
    _, err = child.communicate(timeout=WAIT)
    assert child.returncode == status, err.decode()
    assert "Traceback" not in err.decode()
    assert _group(child.pid) == []
    assert not out.exists() or _leftovers(out) == []


def test_a_signal_during_the_save_removes_the_staged_files(tmp_path, monkeypatch):
    from ppp_pin import plotting

    def scope(result, path, dpi=90):
        path.write_bytes(b"half a png")
        os.kill(os.getpid(), signal.SIGTERM)  # handled at the next bytecode: inside the save
        time.sleep(WAIT)

    monkeypatch.setattr(plotting, "save_scope", scope)
    args = ["run", "joint_pd_gravity", "--out", str(tmp_path), "--set", "duration=0.05"]
    assert main(args) == 143
    assert list(tmp_path.iterdir()) == []
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL  # main() restored the handler


def _results(out: Path) -> int:
    return len(list(out.glob("*.json"))) if out.is_dir() else 0


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT])
def test_a_signal_stops_a_report_and_its_workers(tmp_path, signum):
    out = tmp_path / "report"
    child = _start(["report", "--no-progress"], out)
    _wait_for(lambda: _results(out) >= 1, "the first result of the report")
    workers = psutil.Process(child.pid).children(recursive=True)
    assert workers, "the report runs its experiments in worker processes"
    child.send_signal(signum)
    _, err = child.communicate(timeout=WAIT)
    assert child.returncode == 128 + signum, err.decode()
    assert "Traceback" not in err.decode()
    assert _group(child.pid) == []
    assert _leftovers(out) == []
    assert not (out / "index.html").exists()


def test_workers_of_a_killed_report_exit_and_the_next_run_removes_their_files(tmp_path):
    out = tmp_path / "report"
    child = _start(["report", "--no-progress"], out)
    _wait_for(lambda: _results(out) >= 1, "the first result of the report")
    child.kill()
    child.communicate(timeout=WAIT)
    _wait_for(lambda: _group(child.pid) == [], "the workers of the killed report to exit")
    assert main(["run", "joint_pd_gravity", "--out", str(out), "--set", "duration=0.05"]) == 0
    assert not (out / _files.STAGING_DIR).exists()
