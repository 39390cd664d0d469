"""``ppp-pin list`` / ``ppp-pin run``: result files as INTERFACE.md promises, and bad input."""

from __future__ import annotations

import json

import numpy as np
import pytest

from ppp_pin import experiments
from ppp_pin.cli import main
from ppp_pin.errors import ExperimentError, ResultFileError

MINE = (
    "joint_pd_gravity",
    "joint_pd_no_gravity",
    "joint_pd_sine",
    "joint_inverse_dynamics",
    "joint_inverse_dynamics_mismatch",
    "adaptive_1dof",
    "adaptive_ppp",
)
JSON_KEYS = {
    "name",
    "section",
    "figures",
    "robot",
    "dt",
    "duration",
    "integrator",
    "torque_limit",
    "controller",
    "environment",
    "model_mismatch",
    "metrics",
}
NPZ_KEYS = {"t", "q", "dq", "tau", "x", "h_e", "q_d", "dq_d", "ddq_d"}


def test_list_shows_names_sections_figures(capsys):
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    for name in MINE:
        assert name in out
    line = next(row for row in out.splitlines() if row.startswith("joint_inverse_dynamics "))
    assert "§7" in line and "fig. 9" in line


def test_run_writes_the_three_files(tmp_path, capsys):
    status = main(
        [
            "run",
            "joint_inverse_dynamics_mismatch",
            "adaptive_1dof",
            "--out",
            str(tmp_path),
            "--set",
            "duration=0.5",
        ]
    )
    assert status == 0
    for name, section in (("joint_inverse_dynamics_mismatch", 7), ("adaptive_1dof", 8)):
        files = sorted(p.name for p in tmp_path.glob(f"{name}.*"))
        assert files == [f"{name}.json", f"{name}.npz", f"{name}.png"]
        summary = json.loads((tmp_path / f"{name}.json").read_text())
        assert set(summary) >= JSON_KEYS
        assert summary["name"] == name and summary["section"] == section
        assert summary["duration"] == 0.5 and summary["dt"] == 1e-3
        with np.load(tmp_path / f"{name}.npz") as data:
            assert set(data.files) >= NPZ_KEYS
            rows = len(data["t"])
            assert rows == 501
            assert data["q"].shape == data["tau"].shape and data["x"].shape == (rows, 3)
            np.testing.assert_allclose(
                np.abs(data["tau"]),
                np.minimum(np.abs(data["tau_command"]), summary["torque_limit"][0]),
            )
    adaptive = json.loads((tmp_path / "adaptive_1dof.json").read_text())
    assert adaptive["model_mismatch"] is None and adaptive["figures"] == []
    with np.load(tmp_path / "adaptive_1dof.npz") as data:
        assert data["theta"].shape == (3,) and data["theta_hat"].shape == (501, 3)
    mismatch = json.loads((tmp_path / "joint_inverse_dynamics_mismatch.json").read_text())
    assert mismatch["model_mismatch"]["mass_scale"] == 0.8
    assert not list(tmp_path.glob(".*"))  # no temporary files left


def test_results_are_bit_identical_run_after_run():
    first, second = (experiments.run("joint_pd_sine", duration=0.3) for _ in range(2))
    for key, value in first.npz_arrays().items():
        assert np.array_equal(value, second.npz_arrays()[key]), key


def test_unknown_name_exits_2_listing_valid_names(tmp_path, capsys):
    assert main(["run", "joint_pd_typo", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "joint_pd_typo" in err
    for name in MINE:
        assert name in err
    assert not any(tmp_path.iterdir())


@pytest.mark.parametrize(
    ("setting", "fragment"),
    [
        ("duration=abc", "duration"),
        ("duration=-1", "duration"),
        ("joint_limits=bounce", "joint_limits must be one of"),
        ("Kp=-5", "Kp"),
        ("no_such_field=1", "valid:"),
        ("mass_scale=0", "mass_scale"),
        ("Kd=[1,-1,1]", "Kd must be positive semi-definite"),
    ],
)
def test_bad_override_is_a_usage_error(tmp_path, capsys, setting, fragment):
    status = main(["run", "joint_inverse_dynamics", "--out", str(tmp_path), "--set", setting])
    err = capsys.readouterr().err
    assert status == 2
    assert fragment in err and "Traceback" not in err
    assert not any(tmp_path.iterdir())


def test_bad_override_values_raise_experiment_error():
    with pytest.raises(ExperimentError, match="qk2"):
        experiments.run("joint_inverse_dynamics", qk2=[0.0, 0.1])
    with pytest.raises(ExperimentError, match="integrator"):
        experiments.config("adaptive_1dof", integrator="leapfrog")


def test_gain_that_the_law_refuses_is_a_usage_error(tmp_path, capsys):
    # Lambda = 0 is a valid gain matrix but not positive definite, which Slotine-Li needs: the
    # configuration checks it with the law's rule, so it is bad usage (2), refused before running
    assert (
        main(
            [
                "run",
                "adaptive_1dof",
                "--out",
                str(tmp_path),
                "--set",
                "Lambda=0",
                "--set",
                "duration=0.01",
            ]
        )
        == 2
    )
    assert "Lambda must be positive definite" in capsys.readouterr().err
    assert not any(tmp_path.iterdir())


def test_unwritable_output_dir_exits_1_without_partial_files(tmp_path, capsys):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a directory")
    out = blocker / "results"
    assert main(["run", "joint_pd_gravity", "--out", str(out), "--set", "duration=0.1"]) == 1
    err = capsys.readouterr().err
    assert "cannot create output directory" in err and "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file"]


def test_failure_while_writing_leaves_no_partial_files(tmp_path, monkeypatch):
    from ppp_pin import plotting

    def broken(result, path, dpi=90):
        raise OSError("disk full")

    monkeypatch.setattr(plotting, "save_scope", broken)
    result = experiments.run("joint_pd_gravity", duration=0.1)
    with pytest.raises(ResultFileError, match="disk full"):
        result.save(tmp_path)
    assert not any(tmp_path.iterdir())


@pytest.mark.parametrize("command", ["run", "report"])
def test_an_output_path_that_is_a_file_is_refused_by_name(tmp_path, capsys, command):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a directory")
    names = ["joint_pd_gravity", "--set", "duration=0.1"] if command == "run" else ["--no-progress"]
    assert main([command, *names, "--out", str(blocker)]) == 1
    err = capsys.readouterr().err
    assert f"output directory {blocker} exists and is not a directory" in err
    assert blocker.read_text() == "not a directory"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file"]
