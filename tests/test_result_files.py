"""NAME.npz, .json and .png of one run appear together or not at all (ppp_pin._files)."""

from __future__ import annotations

import json
import os
import subprocess
import threading
from pathlib import Path

import numpy as np
import pytest

from ppp_pin import _files, experiments
from ppp_pin.cli import main

NAME = "joint_pd_gravity"


@pytest.fixture(scope="module")
def short_run():
    return experiments.run(NAME, duration=0.05)


def _ids(folder, name=NAME):
    with np.load(folder / f"{name}.npz") as data:
        npz_id = str(data["run_id"])
        assert data["run_id"].shape == ()
    return json.loads((folder / f"{name}.json").read_text())["run_id"], npz_id


def test_json_and_npz_carry_the_same_run_id_new_at_every_save(tmp_path, short_run):
    short_run.save(tmp_path, plot=False)
    first = _ids(tmp_path)
    short_run.save(tmp_path, plot=False)
    second = _ids(tmp_path)
    assert first[0] == first[1] and second[0] == second[1]
    assert first[0] != second[0]
    assert all(len(i) == 32 and int(i, 16) >= 0 for i in (*first, *second))  # uuid4 hex


def test_no_plot_removes_a_stale_png(tmp_path):
    assert main(["run", NAME, "--out", str(tmp_path), "--set", "duration=0.05"]) == 0
    assert (tmp_path / f"{NAME}.png").is_file()
    assert main(["run", NAME, "--out", str(tmp_path), "--set", "duration=0.05", "--no-plot"]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == [f"{NAME}.json", f"{NAME}.npz"]


def test_files_are_staged_in_a_private_hidden_folder_named_by_pid(tmp_path, monkeypatch):
    from ppp_pin import plotting

    seen = {}

    def scope(result, path, dpi=90):
        seen["path"] = path
        seen["mode"] = path.parent.stat().st_mode & 0o777
        seen["beside"] = sorted(p.name for p in tmp_path.iterdir())
        path.write_bytes(b"png")

    monkeypatch.setattr(plotting, "save_scope", scope)
    experiments.run(NAME, duration=0.05).save(tmp_path)
    staged = seen["path"]
    assert staged.parent.parent == tmp_path / _files.STAGING_DIR
    assert staged.parent.name.startswith(f"{os.getpid()}-")
    assert seen["mode"] == 0o700
    assert seen["beside"] == [_files.STAGING_DIR]  # nothing half-written beside the targets
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        f"{NAME}.json",
        f"{NAME}.npz",
        f"{NAME}.png",
    ]


def test_two_writers_at_once_always_leave_one_run_s_set(tmp_path, short_run):
    other = experiments.run(NAME, duration=0.1)
    failures: list[BaseException] = []
    mixed = []
    done = threading.Event()

    def writer(result):
        try:
            for _ in range(15):
                result.save(tmp_path, plot=False)
        except BaseException as exc:  # reported below
            failures.append(exc)

    def reader():
        while not done.is_set():
            with _files.locked(tmp_path):  # a reader that respects the writers' lock
                if (tmp_path / f"{NAME}.json").exists():
                    json_id, npz_id = _ids(tmp_path)
                    duration = json.loads((tmp_path / f"{NAME}.json").read_text())["duration"]
                    with np.load(tmp_path / f"{NAME}.npz") as data:
                        rows = len(data["t"])
                    if json_id != npz_id or rows != round(duration / 1e-3) + 1:
                        mixed.append((json_id, npz_id))

    threads = [threading.Thread(target=writer, args=(r,)) for r in (short_run, other)]
    watcher = threading.Thread(target=reader)
    watcher.start()
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    done.set()
    watcher.join()
    assert failures == []
    assert mixed == []
    json_id, npz_id = _ids(tmp_path)
    assert json_id == npz_id
    assert sorted(p.name for p in tmp_path.iterdir()) == [f"{NAME}.json", f"{NAME}.npz"]


def _dead_pid() -> int:
    child = subprocess.Popen(["true"])
    child.wait()
    return child.pid


def test_a_writer_killed_while_publishing_is_rolled_back_by_the_next_writer(tmp_path):
    """The state a SIGKILL between the renames leaves: new json, old npz, journal, backups."""
    for suffix in ("npz", "json"):
        (tmp_path / f"{NAME}.{suffix}").write_text(f"old {suffix}")
    stage = tmp_path / _files.STAGING_DIR / f"{_dead_pid()}-killed"
    (stage / "backups").mkdir(parents=True)
    for suffix in ("npz", "json"):
        os.link(tmp_path / f"{NAME}.{suffix}", stage / "backups" / f"{NAME}.{suffix}")
    (stage / "publish.json").write_text(json.dumps({"targets": [f"{NAME}.npz", f"{NAME}.json"]}))
    (stage / f"{NAME}.json").write_text("new json")
    (stage / f"{NAME}.npz").write_text("new npz")
    os.replace(stage / f"{NAME}.json", tmp_path / f"{NAME}.json")  # one rename done, killed

    experiments.run("joint_pd_sine", duration=0.05).save(tmp_path, plot=False)

    assert (tmp_path / f"{NAME}.json").read_text() == "old json"
    assert (tmp_path / f"{NAME}.npz").read_text() == "old npz"
    assert not (tmp_path / _files.STAGING_DIR).exists()


def test_staging_folders_of_live_writers_are_left_alone(tmp_path):
    live = tmp_path / _files.STAGING_DIR / f"{os.getppid()}-alive"
    live.mkdir(parents=True)
    dead = tmp_path / _files.STAGING_DIR / f"{_dead_pid()}-dead"
    dead.mkdir()
    (dead / f"{NAME}.npz").write_bytes(b"x" * 1000)
    experiments.run(NAME, duration=0.05).save(tmp_path, plot=False)
    assert live.is_dir() and not dead.exists()


@pytest.mark.parametrize("where", [None, 5, "out\0dir"])
def test_an_output_folder_that_is_not_a_path_is_refused_by_name(short_run, where):
    from ppp_pin.errors import InvalidArgumentError

    with pytest.raises(InvalidArgumentError, match="output directory"):
        short_run.save(where)


def test_an_output_folder_name_too_long_is_a_result_file_error(tmp_path, short_run):
    from ppp_pin.errors import ResultFileError

    with pytest.raises(ResultFileError, match="cannot create output directory"):
        short_run.save(tmp_path / ("x" * 300))


def test_the_staging_folder_of_a_zombie_writer_is_stale(tmp_path, short_run):
    """A writer that died but is not reaped yet (the orphaned worker of a killed report) is
    dead: kill(pid, 0) still succeeds on it, /proc says Z."""
    import time

    child = subprocess.Popen(["true"])
    stat = Path(f"/proc/{child.pid}/stat")
    for _ in range(400):  # until it has exited, unreaped (bounded wait)
        if stat.read_text().rpartition(")")[2].split()[0] == "Z":
            break
        time.sleep(0.01)
    try:
        stage = tmp_path / _files.STAGING_DIR / f"{child.pid}-zombie"
        stage.mkdir(parents=True)
        short_run.save(tmp_path, plot=False)
        assert not stage.exists()
    finally:
        child.wait()
