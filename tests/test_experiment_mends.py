"""Inputs the experiment layer used to accept and then ignore, and the errors of a file of
one's own raised while it runs: each is refused, or reported in one line."""

from __future__ import annotations

import numpy as np
import pytest

import ppp_pin
from ppp_pin import analysis, cli, experiments
from ppp_pin.errors import ExperimentError, InvalidArgumentError
from ppp_pin.robot.catalog import resolve_robot


def _hold(t, q, dq, h_e):
    return np.zeros_like(q)


def test_run_with_a_config_refuses_robot_ee_and_derive_it_would_ignore():
    config = experiments.config("joint_pd_gravity", duration=0.05)
    for given in ({"robot": "rrp"}, {"ee": "nonexistent"}, {"derive": True}):
        with pytest.raises(ExperimentError, match=f"takes no {next(iter(given))}"):
            experiments.run("joint_pd_gravity", config=config, **given)
    on_rrp = experiments.config("joint_pd_gravity", robot="rrp", duration=0.05)
    result = experiments.run("joint_pd_gravity", config=on_rrp)  # its robot is in it
    assert result.robot == "rrp"


@pytest.mark.parametrize("name", ["adaptive_1dof", "ur5_joint_inverse_dynamics"])
def test_own_robot_families_refuse_another_robot(name):
    spec = experiments.get(name)
    with pytest.raises(ExperimentError, match="runs on its own robot only"):
        spec.run(spec.config(), resolve_robot("rrp"))


def test_unknown_override_lists_only_settable_keys():
    with pytest.raises(ExperimentError) as caught:
        experiments.config("joint_pd_gravity", Kpp=1.0)
    valid = str(caught.value).split("valid:")[1]
    assert "'Kp'" in valid and "'duration'" in valid
    for refused in ("robot", "ee", "q_start", "setup"):
        assert f"'{refused}'" not in valid


def test_a_controller_experiment_takes_no_reference():
    with pytest.raises(InvalidArgumentError, match="keeps its own reference"):
        ppp_pin.Experiment(name="held", robot="rrp", controller=_hold, reference=(9, 9, 9))
    held = ppp_pin.Experiment(name="held", robot="rrp", controller=_hold)
    assert "reference" not in held.settable()
    with pytest.raises(ExperimentError, match="unknown override"):
        held.configured(reference="1,2,3")


def _pd(state, reference, Kp=400.0, Kd=40.0):
    q_d, dq_d = reference[0], reference[1]
    return Kp * (q_d - state.q) + Kd * (dq_d - state.dq) + state.g


def test_own_experiment_home_and_theory_beside():
    mine = ppp_pin.Experiment(name="mine", robot="rrp", law=_pd, reference=(0.1, 0.1, 0.1),
                              duration=0.5)
    assert mine.home == "rrp"
    assert experiments.home_robot(mine) == "rrp"
    beside = analysis.beside(mine.run())
    assert "unknown experiment" not in beside.line()
    assert beside.analysis is not None  # the finite-difference analysis of its own loop


def test_memory_probe_counts_a_derived_set_up_of_another_class():
    config = experiments.config("adaptive_1dof", robot="rrp")
    assert type(config) is not type(experiments.get("adaptive_1dof").config())
    assert experiments.logged_columns("adaptive_1dof", config) is not None


def test_a_law_of_a_file_that_raises_while_running_is_one_line(tmp_path, capsys):
    path = tmp_path / "runtime.py"
    path.write_text(
        "import ppp_pin\n"
        "def bad(state, reference):\n"
        "    return 1 / 0\n"
        "e = ppp_pin.Experiment(name='bad', robot='rrp', law=bad, reference=(0.1, 0.1, 0.1),\n"
        "                       duration=0.05)\n"
    )
    assert cli.main(["run", str(path), "--out", str(tmp_path / "out")]) == 1
    err = capsys.readouterr().err
    assert f"{path}, line 3: ZeroDivisionError" in err and "Traceback" not in err
    assert not (tmp_path / "out" / "bad.json").exists()


def test_report_of_a_file_is_the_page_of_its_robot(tmp_path, monkeypatch):
    path = tmp_path / "mine.py"
    path.write_text(
        "import ppp_pin\n"
        "def pd(state, reference, Kp=400.0):\n"
        "    return Kp * (reference[0] - state.q) - 40.0 * state.dq + state.g\n"
        "a = ppp_pin.Experiment(name='a', robot='rrp', law=pd, reference=(0.1, 0.1, 0.1))\n"
    )
    from ppp_pin import report

    seen = []
    monkeypatch.setattr(report, "build_report", lambda *a, **k: seen.append(k) or 1 / 0)
    with pytest.raises(ZeroDivisionError):
        cli.main(["--debug", "report", str(path), "--out", str(tmp_path / "r")])
    assert seen[-1]["robot"] == "rrp"
    other = tmp_path / "two.py"
    other.write_text(path.read_text() + "b = ppp_pin.Experiment(name='b', robot='rpr', law=pd, "
                     "reference=(0.1, 0.1, 0.1))\n")
    assert cli.main(["report", str(other), "--out", str(tmp_path / "r2")]) == 2
    assert len(seen) == 1  # refused before the report was built
