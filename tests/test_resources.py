"""Runs too big for the machine are refused before they start (ppp_pin.resources)."""

from __future__ import annotations

import importlib
import io

import pytest

from ppp_pin import experiments, load_robot, resources
from ppp_pin.cli import main
from ppp_pin.errors import ExperimentError

NAME = "joint_pd_gravity"


@pytest.fixture
def no_simulation(monkeypatch):
    """Fail the test if any experiment is run (beyond the few steps of the column probe)."""
    from ppp_pin import sim

    real = sim.simulate

    def guarded(*args, **kwargs):
        settings = kwargs.get("settings")
        duration = kwargs["duration"] if settings is None else settings.duration
        dt = kwargs.get("dt", 1e-3) if settings is None else settings.dt
        if duration > resources.PROBE_STEPS * dt * 1.5:
            raise AssertionError("a simulation ran before the usage was checked")
        return real(*args, **kwargs)

    for module in ("joint", "adaptive", "operational", "interaction", "arms"):
        # imported here, before sim.simulate is patched: ``from ppp_pin.sim import simulate``
        # at their import would otherwise keep the guard after the test
        importlib.import_module(f"ppp_pin.experiments.{module}")
        monkeypatch.setattr(f"ppp_pin.experiments.{module}.simulate", guarded, raising=False)
    monkeypatch.setattr(sim, "simulate", guarded)


def test_columns_counted_are_those_the_law_logs():
    """joint_pd_gravity logs t, x, h_e and q, dq, tau, tau_command, q_d, dq_d, ddq_d."""
    nv = load_robot().nv
    config = experiments.config(NAME, duration=2.0)
    needed = resources.estimate(NAME, config, experiments.logged_columns)
    assert needed.exact
    assert needed.rows == 2001
    assert needed.columns == 1 + 3 + 3 + 7 * nv
    assert needed.logged == needed.rows * needed.columns * 8
    assert needed.bytes == pytest.approx(needed.logged * resources.OVERHEAD, abs=1)


def test_the_guard_is_told_the_columns_and_runs_nothing_itself():
    config = experiments.config(NAME, duration=2.0)
    asked = []

    def count(name, config):
        asked.append((name, config))
        return 40

    told = resources.estimate(NAME, config, count)
    assert asked == [(NAME, config)] and told.exact
    assert (told.rows, told.columns, told.logged) == (2001, 40, 2001 * 40 * 8)
    bound = resources.estimate(NAME, config)  # not told: t, x, h_e and 4 arrays of one joint
    assert not bound.exact and bound.columns == 1 + 3 + 3 + 4
    asked.clear()
    resources.check_run(NAME, config, count=count)  # far below the limit: nothing to count
    assert asked == []


@pytest.mark.parametrize(
    ("setting", "fragments"),
    [
        ("duration=1e6", ["duration = 1000000.0 s", "100000 s"]),
        ("duration=1e9", ["duration", "longest run"]),
        ("dt=1e-300", ["dt = 1e-300 s", "1e-06 s"]),
        ("duration=1000", ["1,000,001 rows", "28 values", "2 GiB", "max_memory", "duration"]),
    ],
)
def test_a_run_too_big_is_refused_before_it_starts(tmp_path, capsys, no_simulation, setting,
                                                   fragments):
    assert main(["run", NAME, "--out", str(tmp_path), "--set", setting]) == 2
    err = capsys.readouterr().err
    for fragment in fragments:
        assert fragment in err
    assert "Traceback" not in err and "Maximum allowed size" not in err
    assert not tmp_path.exists() or list(tmp_path.iterdir()) == []


def test_the_limit_is_settable(tmp_path, capsys):
    config = experiments.config(NAME, duration=3000.0)
    with pytest.raises(ExperimentError, match="max_memory = 2 GiB"):
        resources.check_run(NAME, config, count=experiments.logged_columns)
    assert resources.check_run(NAME, config, "64G", experiments.logged_columns).rows == 3_000_001
    # and a small limit refuses a small run, from the command line too
    args = ["run", NAME, "--out", str(tmp_path), "--set", "duration=1", "--max-memory", "1M"]
    assert main(args) == 2
    assert "max_memory = 1 MiB" in capsys.readouterr().err
    with pytest.raises(ExperimentError, match="max_memory"):
        experiments.run(NAME, duration=1.0, max_memory=1024**2)


@pytest.mark.parametrize(
    ("text", "size"), [("2G", 2 * 1024**3), ("512M", 512 * 1024**2), ("1.5GiB", 1.5 * 1024**3),
                       ("4096", 4096), (1e6, 10**6)]
)
def test_sizes_parse_in_binary_units(text, size):
    assert resources.parse_size(text) == int(size)


@pytest.mark.parametrize("text", ["0", "-1G", "lots", "nan", "inf", "2X"])
def test_bad_sizes_are_refused(text):
    with pytest.raises(ExperimentError, match="max_memory"):
        resources.parse_size(text)


@pytest.mark.parametrize(
    ("args", "fragment"),
    [
        (["--fps", "0"], "fps must be > 0"),
        (["--fps", "-5"], "fps must be > 0"),
        (["--fps", "nan"], "finite"),
        (["--fps", "inf"], "finite"),
        (["--fps", "1e9"], "sample rate 1/dt = 1000"),
        (["--port", "70000"], "1..65535"),
        (["--port", "0"], "1..65535"),
    ],
)
def test_view_usage_is_checked_before_any_simulation(tmp_path, capsys, no_simulation, args,
                                                     fragment):
    html = [] if "--port" in args else ["--html", str(tmp_path / "f.html")]
    assert main(["view", NAME, *args, *html]) == 2
    assert fragment in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_the_frame_rate_may_equal_the_data_rate():
    assert resources.check_fps(1000.0, 1e-3) == 1000.0


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_progress_is_shown_on_a_terminal_only(monkeypatch):
    import threading

    monkeypatch.setattr(resources, "PROGRESS_AFTER", 0.0)
    terminal, pipe = _Terminal(), io.StringIO()
    with resources.progress("joint_pd_gravity", 5000, terminal):
        seen = threading.Event()
        for _ in range(200):  # wait (bounded) for the first line
            if "joint_pd_gravity: running 5,000 steps" in terminal.getvalue():
                seen.set()
                break
            threading.Event().wait(0.05)
    assert seen.is_set()
    assert terminal.getvalue().endswith("\r\033[K")  # erased at the end
    with resources.progress("joint_pd_gravity", 5000, pipe):
        threading.Event().wait(0.1)
    assert pipe.getvalue() == ""
