"""``ppp_pin.sweep`` and ``ppp-pin sweep``: the variants, the rows against direct runs, the
same rows whatever runs them (one process, two workers, a Dask LocalCluster), bad variants,
refused grids, the files and Ctrl-C."""

from __future__ import annotations

import contextlib
import csv
import itertools
import json
import math
import os
import shlex
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import psutil
import pytest

from ppp_pin import experiments, sweep
from ppp_pin.cli import main
from ppp_pin.errors import ExperimentError

NAME = "joint_pd_gravity"
# 3 x 2 x 2 = 12 variants of 0.5 s; q_d = 5 m on d3 drives it out of its range [-0.2, 0.2] and
# joint_limits="error" makes those six variants fail while running.
GRID = {
    "Kp": [100, 400, [500, 400, 300]],
    "Kd": [20.0, 80.0],
    "q_d": [[0.1, 0.1, 0.15], [0.1, 0.1, 5.0]],
    "duration": [0.5],
    "joint_limits": ["error"],
}
SIZE = 3 * 2 * 2
FIXED = ("variant", "Kp", "Kd", "q_d", "duration", "joint_limits", "status", "settled",
         "saturated", "limit_events")


def _flat(metrics: dict) -> dict:
    """Vector metrics as KEY[i], written here independently of sweep.flatten_metrics."""
    flat = {}
    for key, value in metrics.items():
        if isinstance(value, list):
            flat.update({f"{key}[{i}]": v for i, v in enumerate(value)})
        elif not isinstance(value, str):
            flat[key] = value
    return flat


@pytest.fixture(scope="module", autouse=True)
def _no_helper_process_left():
    """After this module, stop the resource tracker that the worker pools started
    (multiprocessing keeps it for later pools), so later tests that count this process's
    children (tests/test_viewer.py) find none. Private calls: tests only."""
    yield
    from multiprocessing import resource_tracker

    for helper in (resource_tracker._resource_tracker,):
        stop = getattr(helper, "_stop", None)
        if stop is not None:
            stop()


@pytest.fixture(scope="module")
def one_process():
    return sweep.sweep(NAME, grid=GRID, workers=1)


@pytest.fixture(scope="module")
def two_workers(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep")
    return sweep.sweep(NAME, grid=GRID, workers=2, out=out, save_runs=True), out


def test_parse_values_scalars_vectors_and_words():
    assert sweep.parse_values("100,200") == [100, 200]
    assert sweep.parse_values("100;200.5") == [100, 200.5]
    assert sweep.parse_values("[1,2,3];[4,5,6]") == [[1, 2, 3], [4, 5, 6]]
    assert sweep.parse_values("[1,2,3]") == [[1, 2, 3]]
    assert sweep.parse_values("euler,rk4") == ["euler", "rk4"]
    assert sweep.parse_values("true") == [True]
    for bad in ("1,,2", "[1,2", "[1,2];"):
        with pytest.raises(ExperimentError):
            sweep.parse_values(bad)
    assert sweep.parse_range("-1.5:2") == (-1.5, 2.0)
    for bad in ("1", "a:b", "2:1", "1:inf"):
        with pytest.raises(ExperimentError):
            sweep.parse_range(bad)


def test_variants_are_the_product_then_the_samples():
    grid = {"Kp": [1.0, 2.0, 3.0], "Kd": [4.0, 5.0]}
    assert sweep.variants(NAME, grid) == [
        {"Kp": kp, "Kd": kd} for kp, kd in itertools.product(grid["Kp"], grid["Kd"])
    ]
    drawn = sweep.variants(NAME, {"Kp": [1.0, 2.0]}, {"Kd": (10.0, 20.0), "torque_limit": (40, 60)},
                           samples=3, seed=7)
    rng = np.random.default_rng(7)  # the keys drawn in the order given
    kd, limit = rng.uniform(10.0, 20.0, 3), rng.uniform(40.0, 60.0, 3)
    assert len(drawn) == 6
    assert [v["Kp"] for v in drawn] == [1.0] * 3 + [2.0] * 3
    np.testing.assert_array_equal([v["Kd"] for v in drawn[:3]], kd)
    np.testing.assert_array_equal([v["Kd"] for v in drawn[3:]], kd)
    np.testing.assert_array_equal([v["torque_limit"] for v in drawn[3:]], limit)
    assert all(10.0 <= v["Kd"] < 20.0 and 40.0 <= v["torque_limit"] < 60.0 for v in drawn)


def test_rows_match_direct_runs_and_a_bad_variant_carries_its_error(one_process):
    table = one_process
    assert table.complete and table.total == SIZE and len(table.rows) == SIZE
    for row, point in zip(table.rows, itertools.product(*GRID.values())):
        overrides = dict(zip(GRID, point))
        assert {key: row[key] for key in GRID} == overrides
        if overrides["q_d"][2] > 0.2:  # beyond d3's upper limit 0.2 m
            assert row["status"].startswith("SimulationError: joint 'd3' left its range")
            assert row["final_error_norm"] is None and row["settled"] is None
            continue
        assert row["status"] == "ok"
        summary = experiments.run(NAME, **overrides).summary()
        for key, value in _flat(summary["metrics"]).items():
            assert row[key] == value, key
        assert row["saturated"] == summary["saturated"]
        assert row["limit_events"] == len(summary["limit_events"])
    assert table.failed == SIZE // 2


def test_rows_are_the_same_with_two_workers(one_process, two_workers):
    table, _ = two_workers
    assert table.columns == one_process.columns
    assert table.rows == one_process.rows


def test_rows_are_the_same_on_a_dask_local_cluster(one_process, two_workers, tmp_path):
    distributed = pytest.importorskip("distributed")
    out = tmp_path / "dask"
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
        dashboard_address=None,
    ) as cluster:
        with distributed.Client(cluster) as client:
            table = sweep.sweep(NAME, grid=GRID, client=client)
        command = ["sweep", NAME, "--scheduler", cluster.scheduler_address, "--out", str(out)]
        for key, values in GRID.items():
            command += ["--set", f"{key}=" + ";".join(json.dumps(v) for v in values)]
        assert main(command) == 0
    assert table.columns == one_process.columns
    assert table.rows == one_process.rows
    assert _without_id(out / "sweep.csv") == _without_id(two_workers[1] / "sweep.csv")


def _without_id(path: Path) -> list[list[str]]:
    """The CSV's cells but its last column, the sweep's id (new at every sweep)."""
    with open(path, newline="") as stream:
        lines = list(csv.reader(stream))
    assert lines[0][-1] == "sweep_id" and len({line[-1] for line in lines[1:]}) == 1
    return [line[:-1] for line in lines]


def test_files_hold_the_table(two_workers):
    table, out = two_workers
    with open(out / "sweep.csv", newline="") as stream:
        lines = list(csv.reader(stream))
    assert lines[0][-1] == "sweep_id" and {line[-1] for line in lines[1:]} == {table.sweep_id}
    header, body = lines[0][:-1], [line[:-1] for line in lines[1:]]
    metrics = experiments.run(NAME, Kp=100, Kd=20.0, q_d=[0.1, 0.1, 0.15],
                              duration=0.5).summary()["metrics"]
    reference = _flat({k: v for k, v in metrics.items() if k != "settled"})  # a fixed column
    assert tuple(header) == FIXED + tuple(reference)
    assert len(body) == SIZE == math.prod(len(v) for v in GRID.values())
    first = dict(zip(header, body[0]))
    assert first["variant"] == "v0000" and first["status"] == "ok"
    assert json.loads(first["q_d"]) == [0.1, 0.1, 0.15]
    for key, value in reference.items():
        assert float(first[key]) == value, key
    failed = dict(zip(header, body[1]))
    assert failed["status"].startswith("SimulationError") and failed["final_error_norm"] == ""
    data = json.loads((out / "sweep.json").read_text())
    assert data["sweep_id"] == table.sweep_id and len(table.sweep_id) == 32
    assert data["complete"] is True and data["variants"] == data["done"] == SIZE
    assert data["columns"] == header and data["failed"] == SIZE // 2
    assert data["rows"][0] == {**table.rows[0]}
    assert data["spec"]["Kp"] == {"grid": GRID["Kp"]}
    for figure in ("sweep_overlay.png", "sweep_metrics.png"):
        assert (out / figure).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    saved = sorted(p.name for p in (out / "runs").iterdir())
    assert saved == [row["variant"] for row in table.rows if row["status"] == "ok"]
    run = json.loads((out / "runs" / "v0000" / f"{NAME}.json").read_text())
    assert _flat({k: v for k, v in run["metrics"].items() if k != "settled"}) == reference
    assert run["metrics"]["settled"] == (first["settled"] == "True")
    assert not list(out.glob(".*.tmp"))


def test_main_signal_by_experiment_kind():
    q, q_d = np.array([[0.0, 0.0], [1.0, 1.0]]), np.array([[3.0, 4.0], [1.0, 1.0]])
    label, s = sweep.main_signal({"q": q, "q_d": q_d, "x": np.zeros((2, 3))})
    assert label.startswith("|q_d − q|")
    np.testing.assert_allclose(s, [5.0, 0.0])
    h_e = np.array([[0.0, 0.0, 2.0], [0.0, 3.0, 0.0]])
    label, s = sweep.main_signal({"f_d": h_e, "h_e": h_e, "x": np.zeros((2, 3))},
                                 normal=[0.0, 0.0, -2.0])
    assert label == "n·h_e [N]"
    np.testing.assert_allclose(s, [-2.0, 0.0])


def _calls(monkeypatch):
    calls = []
    monkeypatch.setattr(experiments, "run", lambda *a, **k: calls.append(a) or 1 / 0)
    return calls


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--set", "Kpp=1,2"], "unknown override(s) ['Kpp']"),
        (["--set", "Kp=100,200,-5"], "variant v0002 (Kp=-5) refused"),
        (["--set", "Kp=[1,2];[3,4,5]"], "Kp"),
        (["--set", "Kp=1,2,3", "--set", "Kd=1,2", "--max-variants", "5"],
         "6 variants (3 x 2), more than the limit 5"),
        (["--set", "Kp=1,2", "--random", "Kd=1:2"], "need samples"),
        (["--set", "Kp=1", "--set", "Kp=2"], "given twice"),
        (["--set", "Kp=1", "--random", "Kp=1:2", "--samples", "2"], "both in the grid"),
    ],
)
def test_refused_sweeps_exit_2_before_anything_runs(tmp_path, monkeypatch, capsys, args,
                                                     message):
    calls = _calls(monkeypatch)
    out = tmp_path / "never"
    assert main(["sweep", NAME, *args, "--workers", "1", "--out", str(out)]) == 2
    assert message in capsys.readouterr().err
    assert calls == [] and not out.exists()


def test_a_robot_the_family_does_not_fit_is_refused_before_anything_runs(tmp_path, capsys):
    """Operational families need 3 joints or an arm of 6 or more: on the 1-joint link the sweep
    is refused (exit 2), naming why, before any variant runs or any file is written."""
    out = tmp_path / "refused"
    command = ["sweep", "operational_pd_gravity", "--set", "Kp=100,200", "--robot", "link1dof",
               "--workers", "1", "--out", str(out)]  # fmt: skip
    assert main(command) == 2
    assert "refused" in capsys.readouterr().err and not out.exists()


def test_cli_writes_the_files_and_reports_failures(tmp_path, capsys):
    out = tmp_path / "cli"
    status = main(["sweep", NAME, "--set", "Kp=100,400", "--set",
                   "q_d=[0.1,0.1,0.15];[0.1,0.1,5]", "--set", "joint_limits=error",
                   "--set", "duration=0.5", "--workers", "1", "--out", str(out)])
    assert status == 0
    assert "4 variants, 2 failed" in capsys.readouterr().out
    with open(out / "sweep.csv", newline="") as stream:
        rows = list(csv.DictReader(stream))
    assert [row["Kp"] for row in rows] == ["100", "100", "400", "400"]
    assert [json.loads(row["q_d"])[2] for row in rows] == [0.15, 5, 0.15, 5]


def test_interrupt_leaves_a_partial_table_and_no_worker(tmp_path):
    out = tmp_path / "partial"
    grid = {"Kp": list(range(100, 140)), "duration": [0.5]}

    def stop(done: int, total: int) -> None:
        if done >= 3:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        sweep.sweep(NAME, grid=grid, workers=2, out=out, on_variant=stop)
    data = json.loads((out / "sweep.json").read_text())
    assert data["complete"] is False and data["variants"] == 40
    assert 3 <= data["done"] == len(data["rows"]) < 40
    assert all(row["status"] == "ok" for row in data["rows"])
    with open(out / "sweep.csv", newline="") as stream:
        assert len(list(csv.reader(stream))) == data["done"] + 1
    assert _workers_gone()


def _workers_gone(timeout: float = 10.0) -> bool:
    """No pool worker left: no child of this process runs multiprocessing's spawn_main."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        workers = []
        for child in psutil.Process().children():
            with contextlib.suppress(psutil.Error):
                if "spawn_main" in " ".join(child.cmdline()) and child.status() != "zombie":
                    workers.append(child)
        if not workers:
            return True
        time.sleep(0.1)
    return False


def test_ctrl_c_on_the_command_exits_130_with_a_partial_table(tmp_path):
    out = tmp_path / "ctrl-c"
    process = subprocess.Popen(
        [sys.executable, "-m", "ppp_pin", "sweep", NAME, "--set", "Kp=" + ",".join(
            str(k) for k in range(100, 500)), "--workers", "2", "--out", str(out)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
    )
    tree: list[psutil.Process] = []
    try:
        parent = psutil.Process(process.pid)
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not parent.children(recursive=True)[1:]:
            time.sleep(0.05)
        time.sleep(1.0)
        tree = parent.children(recursive=True)
        os.killpg(process.pid, signal.SIGINT)  # as a terminal's Ctrl-C: the whole group
        _, stderr = process.communicate(timeout=60)
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == 130, stderr
    assert "Traceback" not in stderr and "interrupted" in stderr
    data = json.loads((out / "sweep.json").read_text())
    assert data["complete"] is False and data["done"] < data["variants"] == 400
    _, alive = psutil.wait_procs(tree, timeout=10)
    assert alive == []


def test_readme_sweep_example_runs(tmp_path):
    readme = (Path(__file__).resolve().parent.parent / "README.md").read_text()
    blocks = [b.split("```")[0] for b in readme.split("```bash\n")[1:]]
    block = next(b for b in blocks if "ppp-pin sweep" in b)
    lines = [line for line in block.splitlines() if line.strip()]
    assert len(lines) == 3
    for line in lines:
        words = shlex.split(line.split("#")[0])
        assert words[0] == "ppp-pin"
        done = subprocess.run([sys.executable, "-m", "ppp_pin", *words[1:]], cwd=tmp_path,
                              capture_output=True, text=True, timeout=300)
        assert done.returncode == 0, done.stderr
    data = json.loads((tmp_path / "sweep-pd" / "sweep.json").read_text())
    assert data["done"] == 12 and data["failed"] == 0
    assert (tmp_path / "sweep-pd" / "compare.png").exists()


@pytest.mark.parametrize("name", experiments.names())
def test_every_experiment_sweeps(name):
    table = sweep.sweep(name, grid={"duration": [0.5]}, workers=1)
    (row,) = table.rows
    assert row["status"] == "ok", row["status"]
    summary = experiments.run(name, duration=0.5).summary()
    assert {key: row[key] for key in _flat(summary["metrics"])} == _flat(summary["metrics"])
    assert row["saturated"] == summary["saturated"]
    t, s = table.traces[0]
    assert t[0] == 0.0 and len(t) <= sweep.SIGNAL_POINTS and np.all(np.isfinite(s))


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"grid": {"Kp": 100}}, "non-empty list"),
        ({"grid": {"Kp": []}}, "non-empty list"),
        ({"random": {"Kd": ("a", 2)}, "samples": 2}, "two numbers"),
        ({"random": {"Kd": (3, 2)}, "samples": 2}, "low <= high"),
        ({"random": {"Kd": (1, 2)}, "samples": 0}, "whole number >= 1"),
        ({"grid": {"Kp": [1]}, "samples": 3}, "without any random key"),
        ({"grid": {"Kp": [1, 2]}, "max_variants": 1}, "more than the limit 1"),
    ],
)
def test_python_api_refuses_bad_sweeps(kwargs, message, tmp_path, monkeypatch):
    calls = _calls(monkeypatch)
    with pytest.raises(ExperimentError, match=message):
        sweep.sweep(NAME, workers=1, out=tmp_path / "never", **kwargs)
    assert calls == [] and not (tmp_path / "never").exists()


def test_a_sweep_on_another_robot_runs_its_derived_set_up(tmp_path):
    """``--robot rrp``: every variant runs on the RRP (its derived set-up); its rows equal the
    direct runs on that robot."""
    table = sweep.sweep(
        "joint_pd_gravity", grid={"robot": ["rrp"], "Kp": [200.0, 400.0]}, workers=1
    )
    assert [row["status"] for row in table.rows] == ["ok", "ok"]
    for row in table.rows:
        direct = experiments.run("joint_pd_gravity", robot="rrp", Kp=row["Kp"]).summary()
        assert direct["robot"] != "ppp"
        assert row["final_error_norm"] == direct["metrics"]["final_error_norm"]
    out = tmp_path / "s"
    assert main(["sweep", "joint_pd_gravity", "--robot", "rrp", "--set", "Kp=200,400",
                 "--workers", "1", "--out", str(out)]) == 0  # fmt: skip
    header, first = (out / "sweep.csv").read_text().splitlines()[:2]
    assert "robot" in header.split(",") and "rrp" in first
