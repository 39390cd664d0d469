"""``ppp-pin show``, ``--version``, the run summary and the list's sections.

References: ``dataclasses.fields`` of each experiment's configuration (the keys ``--set``
accepts), ``importlib.metadata`` for the version, and the run's own arrays recomputed here for
the summary (final error, saturation fraction, rest).
"""

from __future__ import annotations

import dataclasses
import json
from importlib.metadata import version

import numpy as np
import pytest

from ppp_pin import experiments, experiments_help, run_summary
from ppp_pin.cli import main


@pytest.mark.parametrize("name", experiments.names())
def test_every_field_of_every_experiment_has_a_unit_and_a_meaning(name):
    config = experiments.config(name)
    rows = experiments_help.describe(name)
    # every field of the set-up (those of a set-up derived for another robot only there)
    assert [row.name for row in rows] == list(config.to_dict())
    for row in rows:
        assert row.unit and row.meaning
        assert json.loads(row.default) == json.loads(json.dumps(getattr(config, row.name)))


def test_units_follow_the_law():
    """K_P is a stiffness in a PD law, a squared frequency in an inverse-dynamics law."""
    units = {row.name: row.unit for row in experiments_help.describe("joint_pd_gravity")}
    assert units["Kp"] == "N/m" and units["Kd"] == "N s/m"
    units = {row.name: row.unit for row in experiments_help.describe("joint_inverse_dynamics")}
    assert units["Kp"] == "1/s²" and units["Kd"] == "1/s"


def test_show_prints_every_key_with_default_and_unit(capsys):
    assert main(["show", "force_control"]) == 0
    out = capsys.readouterr().out
    lines = out.splitlines()
    config = experiments.config("force_control")
    for field in dataclasses.fields(config):
        if field.name not in config.to_dict():
            continue  # a field of a derived set-up
        (row,) = [line for line in lines if line.split()[:1] == [field.name]]
        assert json.dumps(getattr(config, field.name)) in row
    (kf,) = [line for line in lines if line.startswith("Kf ")]
    assert "m/N" in kf


def test_show_unknown_name_is_bad_usage(capsys):
    assert main(["show", "nope"]) == 2
    assert "valid names" in capsys.readouterr().err


def test_version_is_the_installed_distribution(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["--version"])
    assert exit_info.value.code == 0
    assert capsys.readouterr().out.strip() == f"ppp-pin {version('ppp-pin')}"


def test_list_calls_the_extra_experiments_extra_not_section_16(capsys):
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    assert "§16" not in out
    (line,) = [row for row in out.splitlines() if row.startswith("ur5_impedance_contact ")]
    assert "extra" in line


def test_run_prints_a_summary_of_a_good_run(tmp_path, capsys):
    assert main(["run", "joint_pd_gravity", "--out", str(tmp_path), "--no-plot"]) == 0
    captured = capsys.readouterr()
    result = experiments.run("joint_pd_gravity")
    sim = result.sim
    over = np.abs(sim.tau_command) > sim.torque_limit
    fraction = np.mean(np.any(over, axis=1))
    summary_line = captured.out.splitlines()[1]
    assert f"{100 * fraction:.1f} % of samples" in summary_line
    final = np.linalg.norm(sim.signals["q_d"][-1] - sim.q[-1])
    assert f"final error {final:.3g} m" in summary_line
    assert ", settled," in summary_line
    assert "joint-limit events: none" in summary_line
    assert "warning" not in captured.err


def test_run_warns_when_it_saturates_most_of_the_time_and_never_settles(tmp_path, capsys):
    """Kp = 1e9 N/m: a bang-bang limit cycle at the 50 N limit."""
    status = main(["run", "joint_pd_gravity", "--set", "Kp=1e9", "--out", str(tmp_path),
                   "--no-plot"])
    assert status == 0
    captured = capsys.readouterr()
    result = experiments.run("joint_pd_gravity", Kp=1e9)
    last = result.sim.dq[-len(result.sim.t) // 10 :]
    assert np.abs(last).max() > 0.1  # still moving fast: not at rest
    assert "NOT settled" in captured.out
    assert "saturates the torque on 100 %" in captured.err
    assert "does not settle" in captured.err


def test_summary_reports_limit_events_and_force_errors():
    result = experiments.run("joint_inverse_dynamics")
    summary = run_summary.summarize(result)
    assert len(summary.limit_events) == len(result.sim.limit_events) >= 1
    assert "d2 upper limit 0.1498" in summary.limit_events[0]
    force = run_summary.summarize(experiments.run("force_control"))
    assert force.unit == "N" and force.final_error < 1e-3 and force.settled


def test_a_run_cut_short_does_not_settle():
    result = experiments.run("operational_pd_gravity", duration=0.3)
    summary = run_summary.summarize(result)
    assert not summary.settled
    assert any("does not settle" in w for w in summary.warnings())
