"""A sweep's four files are one set with the sweep's id in each (two sweeps into one folder,
a failure or a Ctrl-C while writing), its workers die with it however it ends, and its
parallelism is bounded by the variants, the cores and ``--max-memory`` (issue 25)."""

from __future__ import annotations

import contextlib
import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pytest
from PIL import Image

from ppp_pin import experiments, resources, sweep
from ppp_pin.cli import main
from ppp_pin.errors import ExperimentError
from ppp_pin.studies import execution, files

NAME = "joint_pd_gravity"
GRID = {"Kp": [100, 400], "duration": [0.1]}


@pytest.fixture(scope="module", autouse=True)
def _no_helper_process_left():
    """Stop the resource tracker the worker pools started (private call: tests only)."""
    yield
    from multiprocessing import resource_tracker

    stop = getattr(resource_tracker._resource_tracker, "_stop", None)
    if stop is not None:
        stop()


def _ids(folder: Path) -> dict[str, str | None]:
    """The sweep id each of the four files carries, read back independently of the writer."""
    with open(folder / "sweep.csv", newline="") as stream:
        lines = list(csv.reader(stream))
    assert lines[0][-1] == "sweep_id"
    csv_ids = {line[-1] for line in lines[1:]}
    assert len(csv_ids) == 1
    ids = {"sweep.csv": csv_ids.pop(),
           "sweep.json": json.loads((folder / "sweep.json").read_text())["sweep_id"]}
    for figure in ("sweep_overlay.png", "sweep_metrics.png"):
        with Image.open(folder / figure) as image:
            ids[figure] = image.text.get("sweep_id")
    return ids


def test_every_file_carries_the_sweep_id(tmp_path):
    table = sweep.sweep(NAME, grid=GRID, workers=1, out=tmp_path)
    assert len(table.sweep_id) == 32
    assert set(_ids(tmp_path).values()) == {table.sweep_id}
    assert not (tmp_path / ".ppp-pin-tmp").exists()


def test_a_sweep_failing_while_it_writes_leaves_the_folder_as_it_was(tmp_path, monkeypatch):
    first = sweep.sweep(NAME, grid=GRID, workers=1, out=tmp_path)
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}

    def broken(table):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(files, "metrics_figure", broken)  # the last file fails
    with pytest.raises(OSError):
        sweep.sweep(NAME, grid={"Kp": [900], "duration": [0.1]}, workers=1, out=tmp_path)
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before
    assert set(_ids(tmp_path).values()) == {first.sweep_id}


def test_ctrl_c_while_the_files_are_written_never_says_complete(tmp_path, monkeypatch):
    def interrupted(table):
        raise KeyboardInterrupt

    monkeypatch.setattr(files, "metrics_figure", interrupted)
    with pytest.raises(KeyboardInterrupt):
        sweep.sweep(NAME, grid=GRID, workers=1, out=tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == []  # no sweep.json "complete": true


def test_two_sweeps_into_one_folder_leave_one_complete_set(tmp_path):
    """Two ``ppp-pin sweep`` commands at once into one folder (twice): the folder holds the
    four files of one of them (processes, not threads: the lock is the folder's flock)."""
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1])}
    for _ in range(2):
        commands = [
            subprocess.Popen(
                [sys.executable, "-m", "ppp_pin", "sweep", NAME, "--set", f"Kp={kp}",
                 "--set", "duration=0.05", "--workers", "1", "--no-progress",
                 "--out", str(tmp_path)],
                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env,
            )
            for kp in (100, 200)
        ]
        for command in commands:
            assert command.wait(timeout=120) == 0, command.stderr.read()
            command.stderr.close()
        ids = _ids(tmp_path)
        assert len(set(ids.values())) == 1, ids
        data = json.loads((tmp_path / "sweep.json").read_text())
        assert data["complete"] is True and data["done"] == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(sweep.FILES)


def test_sweep_workers_die_when_the_sweep_is_killed(tmp_path):
    """SIGKILL of the sweep's process: every worker (and the helper processes of the pool)
    ends, and the caller's pipes are closed (no one holds them)."""
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1])}
    process = subprocess.Popen(
        [sys.executable, "-m", "ppp_pin", "sweep", NAME, "--set", "Kp=" + ",".join(
            str(k) for k in range(100, 400)), "--workers", "2", "--no-progress",
         "--out", str(tmp_path)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env, start_new_session=True,
    )
    tree: list[psutil.Process] = []
    try:
        parent = psutil.Process(process.pid)
        deadline = time.monotonic() + 60
        workers: list[psutil.Process] = []
        while time.monotonic() < deadline and len(workers) < 2:
            workers = [child for child in parent.children(recursive=True)
                       if "spawn_main" in " ".join(child.cmdline())]
            time.sleep(0.05)
        assert len(workers) == 2
        tree = parent.children(recursive=True)
        os.kill(process.pid, signal.SIGKILL)
        process.communicate(timeout=30)  # EOF: no process left holding stdout or stderr
        _, alive = psutil.wait_procs(tree, timeout=15)
        assert alive == []
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait()
        for left in tree:  # a failed test leaves nothing running either
            with contextlib.suppress(psutil.Error):
                left.kill()


def _cores() -> int:
    return len(os.sched_getaffinity(0))


def test_workers_are_capped_at_the_variants_and_the_cores(tmp_path):
    table = sweep.sweep(NAME, grid={"Kp": [100, 200, 300], "duration": [0.05]}, workers=1000)
    assert table.parallel["workers"] == min(3, _cores())
    assert table.parallel["asked"] == 1000 and "variants" in table.parallel["limited_by"]
    overs = sweep.sweep(NAME, grid={"Kp": [100, 200, 300], "duration": [0.05]}, workers=3,
                        oversubscribe=True)
    assert overs.parallel["workers"] == 3 and overs.rows == table.rows


def _columns(name: str, **overrides) -> int:
    """Float64 values one logged row holds, counted on a short run's arrays here."""
    result = experiments.run(name, **{**overrides, "duration": 0.004})
    rows = len(result.sim.t)
    return sum(int(a[0].size) for a in result.npz_arrays().values()
               if a.ndim and a.shape[0] == rows)


def test_max_memory_bounds_the_workers_at_once_times_the_run(tmp_path, capsys):
    duration, dt = 700.0, experiments.config(NAME).dt
    grid = {"Kp": [100.0 * k for k in range(1, 9)], "duration": [duration]}
    run_bytes = (round(duration / dt) + 1) * _columns(NAME) * 8 * resources.OVERHEAD
    configs = [experiments.config(NAME, Kp=kp, duration=duration) for kp in grid["Kp"]]
    for limit, fit in ((int(3.5 * run_bytes), 3), (int(8.2 * run_bytes), 8),
                       (int(1.1 * run_bytes), 1)):
        workers, run = resources.check_sweep(NAME, configs, 8, limit,
                                             count=experiments.logged_columns)
        assert workers == fit and abs(run.bytes - run_bytes) <= 1
    with pytest.raises(ExperimentError, match=r"above the limit max_memory"):
        resources.check_sweep(NAME, configs, 8, int(0.9 * run_bytes),
                              count=experiments.logged_columns)
    status = main(["sweep", NAME, "--set", "Kp=100,200", "--set", f"duration={duration}",
                   "--max-memory", str(int(0.9 * run_bytes)), "--out", str(tmp_path)])
    assert status == 2 and "above the limit max_memory" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())


def test_a_sweep_runs_fewer_workers_when_max_memory_holds_fewer(tmp_path, capsys, monkeypatch):
    grid = {"Kp": [100, 200, 300], "duration": [2.0]}
    run_bytes = (round(2.0 / experiments.config(NAME).dt) + 1) * _columns(NAME) * 8 * \
        resources.OVERHEAD
    seen = []
    real = execution._run_local
    monkeypatch.setattr(execution, "_run_local",
                        lambda *args: seen.append(args[2]) or real(*args))
    status = main(["sweep", NAME, *(f"--set={k}=" + ",".join(map(str, v))
                                    for k, v in grid.items()),
                   "--workers", "3", "--oversubscribe", "--max-memory", str(int(1.5 * run_bytes)),
                   "--no-progress", "--out", str(tmp_path)])
    assert status == 0 and seen == [1]
    err = capsys.readouterr().err
    assert "1 worker(s) at once, limited by max_memory" in err
    data = json.loads((tmp_path / "sweep.json").read_text())
    assert data["parallel"]["workers"] == 1 and data["parallel"]["limited_by"] == ["max_memory"]

