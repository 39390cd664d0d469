"""Bad overrides are usage errors (exit 2, the field named, nothing written) for every
experiment family; good vector overrides run; durations are whole steps; JSON stays valid;
``save`` never leaves a mix of old and new files."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from ppp_pin import _files, dynamics, experiments, load_robot
from ppp_pin.cli import main
from ppp_pin.errors import ExperimentError, ResultFileError
from ppp_pin.experiments import arms, configuration, interaction, joint, operational
from ppp_pin.jsonable import jsonable


@pytest.mark.parametrize(
    ("name", "setting", "field"),
    [
        ("compliance_contact", "Kp=[500,-400,300]", "Kp"),
        ("joint_pd_gravity", "q_d=[0.1]", "q_d"),
        ("joint_pd_gravity", "Kp=[400,400]", "Kp"),
        ("joint_pd_sine", "amplitude=5", "amplitude"),
        ("joint_pd_sine", "omega=[1,2]", "omega"),
        ("joint_inverse_dynamics", "times=[0,2,1]", "times"),
        ("joint_inverse_dynamics", "qk1=[0,0.1,NaN]", "qk1"),
        ("adaptive_1dof", "Gamma=[1,2]", "Gamma"),
        ("adaptive_ppp", "columns=[0,10,99]", "columns"),
        ("operational_pd_gravity", "Kp=-1", "Kp"),
        ("operational_pd_no_gravity", "x_d=[0.3,0.3]", "x_d"),
        ("operational_inverse_dynamics", "Kd=-1", "Kd"),
        ("operational_inverse_dynamics", "z_waypoints=[0.2]", "z_waypoints"),
        ("compliance_contact", "stiffness=-5", "stiffness"),
        ("compliance_free", "normal=[0,0,0]", "normal"),
        ("compliance_contact", "x_d=[0.3,0.3]", "x_d"),
        ("compliance_contact", "rest_position=[0.3,0.4]", "rest_position"),
        ("compliance_contact", "x_0=abc", "x_0"),
        ("impedance_contact", "Md=0", "Md"),
        ("impedance_free", "times=[0,1,1,3,3.5,4]", "times"),
        ("admittance_contact", "Mt=-1", "Mt"),
        ("admittance_free", "Kpt=[1,2]", "Kpt"),
        ("force_control", "f_d=[1,2]", "f_d"),
        ("force_control", "Ki=-0.1", "Ki"),
        ("force_control", "x_I0=[1]", "x_I0"),
        ("parallel_force_position", "x_d=[0.3]", "x_d"),
        ("parallel_force_position", "x_d_ramp=-1", "x_d_ramp"),
        ("ur5_joint_inverse_dynamics", "waypoints=[[1,2]]", "waypoints"),
        ("ur5_impedance_contact", "Md=0", "Md"),
        ("panda_force_control", "q0=[0,0]", "q0"),
        ("panda_operational_inverse_dynamics", "q_posture=[0,0]", "q_posture"),
        ("joint_pd_gravity", "duration=1", None),  # with dt=0.3 below: not a whole step count
    ],
)
def test_bad_override_exits_2_naming_the_field(tmp_path, capsys, name, setting, field):
    extra = ["--set", "dt=0.3"] if field is None else []
    status = main(["run", name, "--out", str(tmp_path), "--set", setting, *extra])
    err = capsys.readouterr().err
    assert status == 2, err
    assert "Traceback" not in err
    assert (field or "duration") in err and name in err
    assert not tmp_path.exists() or not any(tmp_path.iterdir())


def test_bad_vector_messages_say_what_was_given_and_what_is_valid():
    with pytest.raises(ExperimentError, match=r"q_d must be a list of 3 numbers.*got \(0\.1,\)"):
        experiments.config("joint_pd_gravity", q_d="[0.1]")
    with pytest.raises(ExperimentError, match=r"amplitude must be a list of 3 numbers.*got 5"):
        experiments.config("joint_pd_sine", amplitude="5")
    with pytest.raises(ExperimentError, match=r"one waypoint per time, times = \[0.0, 1.5, 3.0\]"):
        experiments.config("operational_inverse_dynamics", x_waypoints=[0.2, 0.3])
    with pytest.raises(ExperimentError, match=r"normal must be a non-zero.*got \[0.0, 0.0, 0.0\]"):
        experiments.config("compliance_contact", normal=(0, 0, 0))


def test_vector_fields_are_stored_as_floats():
    config = experiments.config("compliance_contact", x_d=np.array([0, 1, 0]), normal=[0, 2, 0])
    assert config.x_d == (0.0, 1.0, 0.0) and all(type(v) is float for v in config.x_d)
    assert config.normal == (0.0, 2.0, 0.0)


def test_every_default_configuration_is_valid_and_refuses_a_wrong_length_vector():
    # each tuple-of-numbers field of every experiment, cut to one entry, is refused by name
    for name in experiments.names():
        config = experiments.config(name)
        for f in dataclasses.fields(config):
            value = getattr(config, f.name)
            if not (isinstance(value, tuple) and value and isinstance(value[0], float)):
                continue
            with pytest.raises(ExperimentError, match=f.name):
                experiments.config(name, **{f.name: value[:1]})


@pytest.mark.parametrize(
    ("module", "config"),
    [
        (joint, operational.OperationalPDConfig()),
        (operational, joint.JointPDConfig()),
        (interaction, joint.JointPDConfig()),
        (arms, joint.JointPDConfig()),
    ],
)
def test_a_config_of_the_wrong_type_is_an_experiment_error(module, config):
    spec = module.EXPERIMENTS[0]
    with pytest.raises(ExperimentError, match=r"got a (JointPDConfig|OperationalPDConfig)"):
        spec.run(config)


def test_duration_must_be_a_whole_number_of_steps():
    with pytest.raises(ExperimentError, match=r"duration = 1.0 s.*dt = 0.3 s.*0.9 s or 1.2 s"):
        experiments.config("joint_pd_gravity", dt=0.3, duration=1.0)
    config = experiments.config("joint_pd_gravity", dt=0.3, duration=0.9)
    assert config.duration == 0.9
    # a rounding-level mismatch (2.5 / 1e-3 = 2500.0000000000005) is a whole number of steps
    assert experiments.config("joint_pd_gravity", duration=2.5).duration == 2.5


def test_recorded_duration_is_the_simulated_one(tmp_path):
    assert main(["run", "joint_pd_gravity", "--out", str(tmp_path), "--no-plot",
                 "--set", "dt=0.01", "--set", "duration=0.3"]) == 0  # fmt: skip
    summary = json.loads((tmp_path / "joint_pd_gravity.json").read_text())
    with np.load(tmp_path / "joint_pd_gravity.npz") as data:
        t = data["t"]
    assert summary["duration"] == 0.3 and summary["dt"] == 0.01
    assert t[-1] == pytest.approx(summary["duration"], abs=1e-12)
    assert len(t) == round(summary["duration"] / summary["dt"]) + 1


def test_vector_stiffness_compliance_contact_matches_the_theory_along_the_normal(tmp_path):
    assert main(["run", "compliance_contact", "--out", str(tmp_path), "--no-plot",
                 "--set", "Kp=[500,400,300]", "--set", "duration=2"]) == 0  # fmt: skip
    summary = json.loads((tmp_path / "compliance_contact.json").read_text())
    Kp = np.array(summary["controller"]["Kp"])
    np.testing.assert_array_equal(Kp, np.diag([500.0, 400.0, 300.0]))
    env = summary["environment"]
    n, K = np.array(env["normal"]), env["stiffness"]
    x_d = np.array(summary["config"]["x_d"])
    k_n = n @ Kp @ n  # 400 N/m along y
    # K_P,n (x_d,n - x_e,n) = K (x_e,n - x_r,n)
    along = (k_n * (n @ x_d) + K * (n @ np.array(env["rest_position"]))) / (k_n + K)
    with np.load(tmp_path / "compliance_contact.npz") as data:
        window = slice(-200, None)
        x_n = (data["x"][window] @ n).mean()
        force = (data["h_e"][window] @ n).mean()
    assert x_n == pytest.approx(along, abs=1e-6)
    assert force == pytest.approx(K * (along - n @ np.array(env["rest_position"])), rel=1e-4)
    assert summary["metrics"]["predicted_steady_x_e"][1] == pytest.approx(along, abs=1e-12)


def test_spring_balance_with_a_normal_that_is_no_eigenvector_of_kp():
    from ppp_pin.environment import ElasticPlane, spring_balance

    n = np.array([0.0, 1.0, 1.0]) / np.sqrt(2.0)
    plane = ElasticPlane(stiffness=1000.0, normal=tuple(n), rest_position=(0.0, 0.3, 0.3))
    Kp = np.array([[500.0, 0.0, 0.0], [0.0, 400.0, 100.0], [0.0, 100.0, 300.0]])
    x_d = np.array([0.2, 0.5, 0.4])
    x_e = spring_balance(Kp, x_d, plane)
    # the force balance it must satisfy, written independently
    np.testing.assert_allclose(Kp @ (x_d - x_e), plane.force(x_e), atol=1e-10)
    assert plane.penetration(x_e) > 0
    # out of reach: x_e = x_d
    far = ElasticPlane(stiffness=1000.0, normal=tuple(n), rest_position=(0.0, 1.0, 1.0))
    np.testing.assert_array_equal(spring_balance(Kp, x_d, far), x_d)


@pytest.mark.parametrize("name", ["joint_pd_gravity", "joint_pd_no_gravity"])
def test_joint_saturation_notes_name_the_saturated_joints(name):
    result = experiments.run(name, duration=0.5)
    robot = load_robot()
    # the independent prediction of the first command, from the recorded gains: at q = 0, dq = 0
    # tau = g(0) + Kp q_d (gravity compensated) or Kp q_d; it is the peak, the error only shrinks
    command = result.controller["Kp"] @ np.array(result.config.q_d)
    if result.config.gravity_compensation:
        command = command + dynamics.gravity(robot, np.zeros(3))
    expected = {f"joint {j}" for j, tau in zip(robot.joint_names, command) if abs(tau) > 50.0}
    assert expected == ({"joint d2", "joint d3"} if "no_gravity" not in name else {"joint d3"})
    named = {f"joint {j}" for j in robot.joint_names if f"joint {j};" in " ".join(result.notes)}
    assert named == expected


def test_jsonable_makes_non_finite_numbers_valid_json():
    value = {
        "a": np.array([1.0, np.inf, -np.inf, np.nan]),
        "b": np.float64(np.nan),
        "c": [float("inf"), (np.float32(-np.inf),)],
        "d": np.array([[np.nan, 2.0]]),
    }
    out = jsonable(value)
    text = json.dumps(out, allow_nan=False)
    assert json.loads(text) == {
        "a": [1.0, "inf", "-inf", None],
        "b": None,
        "c": ["inf", ["-inf"]],
        "d": [[None, 2.0]],
    }


def test_summary_with_non_finite_metrics_is_saved_as_valid_json(tmp_path):
    result = experiments.run("joint_pd_gravity", duration=0.1)
    result = dataclasses.replace(result, metrics={"bad": np.array([np.nan, np.inf])})
    result.save(tmp_path, plot=False)
    text = (tmp_path / "joint_pd_gravity.json").read_text()
    assert "NaN" not in text and "Infinity" not in text
    assert json.loads(text)["metrics"]["bad"] == [None, "inf"]


def _old_files(tmp_path):
    for suffix in ("npz", "json", "png"):
        (tmp_path / f"joint_pd_gravity.{suffix}").write_bytes(b"old " + suffix.encode())
    return {p.name: p.read_bytes() for p in tmp_path.iterdir()}


def test_failure_before_the_renames_leaves_the_old_files_untouched(tmp_path, monkeypatch):
    from ppp_pin import plotting

    old = _old_files(tmp_path)
    result = experiments.run("joint_pd_gravity", duration=0.1)

    def broken(result, path, dpi=90):
        raise OSError("disk full")

    monkeypatch.setattr(plotting, "save_scope", broken)
    with pytest.raises(ResultFileError, match="disk full"):
        result.save(tmp_path)
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == old


@pytest.mark.parametrize("failing", [1, 2])
def test_failure_during_the_renames_restores_the_old_files(tmp_path, monkeypatch, failing):
    old = _old_files(tmp_path)
    result = experiments.run("joint_pd_gravity", duration=0.1)
    calls = []
    real = _files.publish

    def flaky(temporary, target):
        calls.append(target.name)
        if len(calls) == failing + 1:
            raise OSError("rename failed")
        real(temporary, target)

    monkeypatch.setattr(_files, "publish", flaky)
    with pytest.raises(ResultFileError, match="rename failed"):
        result.save(tmp_path)
    assert len(calls) == failing + 1
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == old  # no temporaries either


def test_failure_during_the_renames_of_a_first_save_leaves_nothing(tmp_path, monkeypatch):
    result = experiments.run("joint_pd_gravity", duration=0.1)
    real = _files.publish
    calls = []

    def flaky(temporary, target):
        calls.append(target)
        if len(calls) == 2:
            raise OSError("rename failed")
        real(temporary, target)

    monkeypatch.setattr(_files, "publish", flaky)
    with pytest.raises(ResultFileError):
        result.save(tmp_path, plot=False)
    assert not any(tmp_path.iterdir())


def test_a_successful_save_replaces_every_old_file(tmp_path):
    _old_files(tmp_path)
    experiments.run("joint_pd_gravity", duration=0.1).save(tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "joint_pd_gravity.json",
        "joint_pd_gravity.npz",
        "joint_pd_gravity.png",
    ]
    assert json.loads((tmp_path / "joint_pd_gravity.json").read_text())["duration"] == 0.1
    assert (tmp_path / "joint_pd_gravity.png").read_bytes()[:4] == b"\x89PNG"


def test_arm_nv_matches_the_loaded_arm():
    for name, arm in arms.ARMS.items():
        assert arms.load_arm(name).nv == arm.nv


def test_an_infinite_torque_limit_is_no_saturation():
    """``--set torque_limit=inf`` (a string from the command line) means no saturation."""
    config = experiments.config("joint_pd_gravity", torque_limit="inf")
    assert config.torque_limit == float("inf")
    result = experiments.run("joint_pd_gravity", torque_limit="inf", duration=0.2)
    assert not result.sim.saturated
    # Without saturation d3 is asked Kp * 0.15 = 60 N at t = 0: more than the report's 50 N.
    assert result.sim.tau[0, 2] == pytest.approx(400.0 * 0.15)


def test_a_vector_override_as_comma_separated_numbers():
    """``--set x_d=0.3,0.25,0.2`` is the JSON list [0.3, 0.25, 0.2]; a non-number stays a
    string and is refused by the field's check."""
    assert configuration._coerce("0.3,0.25,0.2", (0.0, 0.0, 0.0)) == (0.3, 0.25, 0.2)
    assert configuration._coerce("[0.3, 0.25, 0.2]", (0.0, 0.0, 0.0)) == (0.3, 0.25, 0.2)
    config = experiments.config("operational_pd_gravity", x_d="0.3,0.25,0.2")
    assert config.x_d == (0.3, 0.25, 0.2)
    with pytest.raises(ExperimentError, match="x_d must be a list of 3 numbers"):
        experiments.config("operational_pd_gravity", x_d="0.3,a,0.2")


def test_a_derived_start_is_checked_against_the_robot():
    """A derived set-up's ``q_start`` override: nv finite numbers inside the joint box, else
    an error naming the joints and their ranges (from the URDF)."""
    robot = load_robot("urdf/ppp.urdf")
    with pytest.raises(ExperimentError, match=r"q_start must be 3 finite numbers"):
        experiments.run("joint_pd_gravity", robot="rrp", q_start="0.1,0.2")
    low, high = float(robot.q_lower[0]), float(robot.q_upper[0])
    with pytest.raises(ExperimentError, match=rf"d1 = 9 not in \[{low:g}, {high:g}\]"):
        experiments.run("joint_pd_gravity", robot="urdf/ppp.urdf", q_start="9,0,0")


def test_an_arm_start_override_moves_both_of_its_names():
    """On an arm's derived pose set-up ``q_start`` and the arm configuration's ``q0`` are one
    start: overriding either sets both, and the run starts there."""
    start = (0.7, 0.7, 0.7, 0.7, 0.7, 0.7)
    for key in ("q_start", "q0"):
        config = experiments.config("operational_pd_gravity", robot="ur5", **{key: start})
        assert config.q0 == config.q_start == start
    default = experiments.config("operational_pd_gravity", robot="ur5")
    assert default.q0 == default.q_start
    run = experiments.run("operational_pd_gravity", robot="ur5", q_start=start, duration=0.01)
    np.testing.assert_array_equal(run.sim.q[0], start)
