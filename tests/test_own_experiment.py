"""Your own experiment (ppp_pin.Experiment): a law of the user's gets what the catalogue gets."""

from __future__ import annotations

import json
import pickle
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from ppp_pin import Experiment, analysis, cli, experiments, sweep
from ppp_pin.errors import ExperimentError, InvalidArgumentError
from ppp_pin.experiments import experiment as experiment_module
from ppp_pin.robots import resolve_robot
from ppp_pin.sim import simulate

ROOT = Path(__file__).resolve().parent.parent


def pd_gravity(state, reference, Kp=400.0, Kd=40.0):
    """tau = Kp (q_d - q) - Kd dq + g(q), written here as the report's §6 writes it."""
    return Kp * (reference.q - state.q) - Kd * state.dq + state.g


def _readme_example() -> str:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    section = text.split("## Your own controller", 1)[1].split("\n## ", 1)[0]
    return re.findall(r"```python\n(.*?)```", section, flags=re.S)[0]


def test_readme_example_through_the_command_line(tmp_path, capsys):
    """The README's file, run as a script and through run, view --html, analyze, sweep and
    report (about 20 s: the whole route a student takes, the report's model pages included)."""
    source = _readme_example()
    assert len(source.strip().splitlines()) <= 20
    (tmp_path / "my_pd.py").write_text(source, encoding="utf-8")
    script = subprocess.run([sys.executable, "my_pd.py"], cwd=tmp_path, capture_output=True,
                            text=True, timeout=120)
    assert script.returncode == 0, script.stderr
    final = np.array(json.loads(script.stdout))
    assert np.abs(final).max() < 1e-6  # gravity compensated: it rests at q_d
    assert sorted(p.name for p in (tmp_path / "my-out").iterdir()) == [
        "my_pd.json", "my_pd.npz", "my_pd.png"]

    file, out = str(tmp_path / "my_pd.py"), tmp_path / "cli"
    assert cli.main(["run", file, "--robot", "rrp", "--set", "Kp=800", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "my_pd:" in printed and "theory: settling (2 %)" in printed
    summary = json.loads((out / "my_pd.json").read_text())
    assert summary["controller"] == {"law": "pd_gravity", "Kp": 800.0, "Kd": 40.0}
    assert summary["config"]["Kp"] == 800.0 and summary["robot"] == "rrp"
    with np.load(out / "my_pd.npz") as arrays:
        np.testing.assert_allclose(arrays["q_d"][-1], [0.3, -0.2, 0.1], atol=0)
        np.testing.assert_allclose(arrays["q"][-1], [0.3, -0.2, 0.1], atol=1e-6)

    page = tmp_path / "my_pd.html"
    assert cli.main(["view", file, "--html", str(page)]) == 0
    assert "meshcat" in page.read_text(encoding="utf-8").lower()
    capsys.readouterr()

    assert cli.main(["analyze", file, "--json"]) == 0
    found = json.loads(capsys.readouterr().out)
    np.testing.assert_allclose(found["equilibrium"]["q"], [0.3, -0.2, 0.1], atol=1e-9)

    swept = tmp_path / "sweep"
    assert cli.main(["sweep", file, "--set", "Kp=200,800", "--workers", "1", "--out",
                     str(swept), "--no-progress"]) == 0
    rows = (swept / "sweep.csv").read_text().splitlines()
    assert rows[0].startswith("variant,Kp,status") and len(rows) == 3
    assert all(",ok," in row for row in rows[1:])

    report = tmp_path / "report"
    capsys.readouterr()
    assert cli.main(["report", file, "--robot", "rrp", "--out", str(report),
                     "--no-progress"]) == 0
    html = (report / "index.html").read_text(encoding="utf-8")
    section = html.split('<section class="experiment" id="my_pd">', 1)[1].split("</section>")[0]
    assert "My joint PD with gravity compensation" in section
    assert "pd_gravity" in section and 'src="my_pd.png"' in section
    assert "Closed-loop theory" in section and "my_pd.py:my_pd --robot rrp" in section
    assert (report / "my_pd.png").stat().st_size > 0


def test_an_experiment_of_a_file_travels_to_a_worker_by_its_file(tmp_path):
    """A sweep's worker process gets the experiment by its file and fields (pickle), so the
    user's functions need not be importable there."""
    (tmp_path / "mine.py").write_text(_readme_example(), encoding="utf-8")
    (loaded,) = experiment_module.load(tmp_path / "mine.py")
    changed = loaded.with_fields(Kp=800.0, duration=0.5, robot="ppp")
    copy = pickle.loads(pickle.dumps(changed))
    assert copy.settable() == changed.settable() and copy.robot == "ppp"
    assert copy.law is not changed.law  # the function of the file read again
    assert copy.law.__module__ == changed.law.__module__


def test_its_scope_shows_its_signals_in_the_robots_units():
    result = Experiment(name="mine", robot="rrp", law=pd_gravity, reference=[0.3, -0.2, 0.1],
                        duration=0.5).run()
    figure = result.plot()
    labels = [(ax.get_ylabel(), [line.get_label() for line in ax.get_lines()])
              for ax in figure.axes]
    assert [label for label, _ in labels] == ["q1 [rad]", "q2 [rad]", "d3 [m]", "τ1 [N m]",
                                              "τ2 [N m]", "τ3 [N]"]
    assert all(f"$q_{{d,{i}}}$" in lines for i, (_, lines) in enumerate(labels[:3], 1))
    assert "q_d[d3] [m]" in result.to_pandas().columns


def test_a_law_of_ones_own_runs_as_the_catalogues_pd():
    """The §6 law written out by the user, on the PPP with the report's set-up, gives the
    catalogue's run of joint_pd_gravity (another path: JointPD bound by the catalogue)."""
    catalogue = experiments.run("joint_pd_gravity")
    config = catalogue.config
    mine = Experiment(name="mine", robot="ppp", law=pd_gravity, reference=config.q_d,
                      params={"Kp": config.Kp, "Kd": config.Kd}, duration=config.duration,
                      torque_limit=config.torque_limit).run()
    for key in ("q", "dq", "tau", "tau_command", "x"):
        np.testing.assert_allclose(getattr(mine.sim, key), getattr(catalogue.sim, key),
                                   rtol=0, atol=1e-9)
    assert mine.summary()["metrics"]["settled"] == catalogue.summary()["metrics"]["settled"]


def test_its_analysis_is_the_linearised_pd_by_finite_differences():
    """At q_d the gravity compensated PD's loop is [[0, I], [-B⁻¹Kp, -B⁻¹(Kd + F_v)]]
    (g cancels to first order), B from Pinocchio's CRBA: the eigenvalues agree."""
    robot = resolve_robot("rrp")
    q_d = np.array([0.3, -0.2, 0.1])
    found = analysis.analyze(Experiment(name="mine", robot="rrp", law=pd_gravity,
                                        reference=q_d, params={"Kd": 30.0}))
    B = pin.crba(robot.model, robot.data, q_d)
    B = np.triu(B) + np.triu(B, 1).T
    damping = np.diag(np.asarray(robot.model.damping, float))
    n = robot.nv
    A = np.block([[np.zeros((n, n)), np.eye(n)],
                  [-np.linalg.solve(B, 400.0 * np.eye(n)),
                   -np.linalg.solve(B, 30.0 * np.eye(n) + damping)]])
    expected = np.sort_complex(np.linalg.eigvals(A))
    np.testing.assert_allclose(np.sort_complex(found.eigenvalues), expected, rtol=1e-5)
    np.testing.assert_allclose(found.equilibrium["q"], q_d, atol=1e-9)
    assert found.jacobian_check["analytical"] is False
    assert found.name == "mine"


def test_a_sweep_over_its_law_parameters():
    own = Experiment(name="mine", robot="rrp", law=pd_gravity, reference=[0.3, -0.2, 0.1],
                     duration=1.0)
    table = sweep.sweep(own, grid={"Kp": [200.0, 800.0]}, workers=1, progress=False)
    assert table.name == "mine" and [row["Kp"] for row in table.rows] == [200.0, 800.0]
    assert all(row["status"] == "ok" for row in table.rows)
    with pytest.raises(ExperimentError, match="unknown override"):
        sweep.variants(own, {"Kq": [1.0]})


def test_a_controller_function_logs_its_own_signals(tmp_path):
    def damped(t, q, dq, h_e):
        return -5.0 * dq, {"speed": np.array([np.linalg.norm(dq)])}

    result = Experiment(name="mine", robot="rrp", controller=damped, q0=[0.2, 0.1, 0.05],
                        duration=0.2).run()
    paths = result.save(tmp_path)
    with np.load(paths["npz"]) as arrays:
        np.testing.assert_allclose(arrays["speed"][:, 0], np.linalg.norm(arrays["dq"], axis=1))
    assert json.loads(paths["json"].read_text())["controller"] == {"law": damped.__qualname__}
    with pytest.raises(InvalidArgumentError, match="give law= and reference="):
        analysis.analyze(result.config)


def test_a_bare_simulation_is_a_result_like_any_other(tmp_path):
    robot = resolve_robot("rrp")
    sim = simulate(robot, lambda t, q, dq, h_e: -dq, [0.1, 0.0, 0.05], duration=0.1)
    result = sim.shown()
    assert isinstance(result, experiments.ExperimentResult) and result.name == "simulate"
    paths = result.save(tmp_path)
    assert json.loads(paths["json"].read_text())["config"]["duration"] == 0.1
    assert paths["png"].stat().st_size > 0


@pytest.mark.parametrize(
    ("fields", "message"),
    [
        ({"name": "joint_pd_gravity", "law": pd_gravity, "reference": [0.0] * 3},
         "name of a catalogue experiment"),
        ({"name": "x", "law": pd_gravity, "controller": print}, "needs one of law="),
        ({"name": "x", "law": pd_gravity}, "needs reference="),
        ({"name": "x", "law": pd_gravity, "reference": [0.0] * 3, "params": {"Ki": 1.0}},
         r"params \['Ki'\]"),
        ({"name": "not a word", "controller": print}, "must be a word"),
    ],
)
def test_a_bad_experiment_says_what_is_wrong(fields, message):
    with pytest.raises(InvalidArgumentError, match=message):
        Experiment(**fields)


def test_a_reference_of_the_wrong_size_is_refused():
    with pytest.raises(ExperimentError, match="reference must be 3 numbers"):
        Experiment(name="x", robot="rrp", law=pd_gravity, reference=[0.1, 0.2]).run()


@pytest.mark.parametrize(
    ("text", "status", "line"),
    [
        ("x = 1\ny = 2\n", 2, "line 2 (its end): defines no experiment"),
        ("import math\n\nraise RuntimeError('no\\ngo')\n", 1, "line 3: RuntimeError: no go"),
        ("def f(:\n", 1, "line 1: SyntaxError"),
    ],
)
def test_a_file_that_defines_none_or_raises_gets_one_line(tmp_path, capsys, text, status, line):
    file = tmp_path / "mine.py"
    file.write_text(text, encoding="utf-8")
    assert cli.main(["run", str(file), "--out", str(tmp_path)]) == status
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"ppp-pin: error: {file}, ") and line in err[0]
    assert cli.main(["run", str(tmp_path / "none.py")]) == 2
    assert "no such Python file" in capsys.readouterr().err


def test_its_fields_are_set_from_the_command_lines_text():
    own = Experiment(name="mine", robot="rrp", law=pd_gravity, reference=[0.3, -0.2, 0.1],
                     duration=0.1)
    chosen = experiments.config(own, q0="0.1,0.1,0.05", reference="[0.2, 0.1, 0.1]", Kd="60")
    assert (chosen.q0, chosen.reference, chosen.params) == ((0.1, 0.1, 0.05), (0.2, 0.1, 0.1),
                                                            {"Kd": 60.0})
    result = experiments.run(own, robot="ppp", q0=[0.05, 0.0, 0.0])
    np.testing.assert_array_equal(result.sim.q[0], [0.05, 0.0, 0.0])
    assert result.robot == "ppp" and result.summary()["config"]["robot"] == "ppp"
    with pytest.raises(ExperimentError, match="q0 must be numbers"):
        experiments.config(own, q0="abc")
