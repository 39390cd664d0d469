"""Every override is used or refused: for every experiment on the PPP (its own set-ups), the
RRP and the UR5 (the set-ups derived for them), each key that ``ppp-pin show NAME --robot R``
lists either changes some array of a (short) run or is refused with an ExperimentError (exit
2) that names the key, why, and what to set instead. NAME.json records the configuration the
run used, its derived values recomputed from the overrides (x_0 = FK(q_start), the predicted
steady states)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from ppp_pin import experiments, kinematics
from ppp_pin.cli import main
from ppp_pin.errors import ExperimentError
from ppp_pin.experiments import derived
from ppp_pin.experiments_help import describe
from ppp_pin.robots import resolve_robot

DURATION = 0.05  # s: 50 steps, enough for every gain, reference and plane to show
#: Keys that act through the contact force (the plane, the compliant frame, the force gain):
#: perturbed on a run in contact from its start.
CONTACT = ("stiffness", "normal", "rest_position", "Mt", "Kdt", "Kpt", "Kf")
#: Keys that matter only together with another (the perturbation also moves the other).
COMPANIONS = {"x_d_ramp": "x_d"}
#: Keys whose effect on the arrays needs a joint at its limit (tests/test_end_stops.py,
#: test_sim.py): here the run's own settings must carry the value.
SETTINGS_ONLY = ("joint_limits",)


def _cases():
    for name in experiments.names():
        yield pytest.param(name, None, id=f"ppp-{name}")
    for robot in ("rrp", "ur5"):
        for name in derived.families():
            if name == "adaptive_1dof":
                continue  # link1dof's own experiment: on another robot it is adaptive_ppp
            yield pytest.param(name, robot, id=f"{robot}-{name}")


def _perturbed(key, value):
    """A valid value of ``key`` other than ``value`` that the run must feel."""
    if key == "dt":
        return value / 2
    if key == "duration":
        return DURATION + 0.01
    if key == "torque_limit":
        return 1.0  # saturates every law at its first sample
    if key == "singular_threshold":
        return 1e3  # the damped inverse everywhere
    if key == "min_sin_theta":
        return 1.0  # refused by every pose reference (the refusal names the key)
    if key == "integrator":
        return "rk4" if value == "euler" else "euler"
    if key == "velocities":
        return "heuristic" if value == "continuous" else "continuous"
    if key == "arm":
        return "panda" if value == "ur5" else "ur5"
    if key in ("robot", "ee", "setup"):
        return "ur5" if key == "robot" else ({} if key == "setup" else "ee")
    if isinstance(value, bool):
        return not value
    if value is None:
        return 0.5 if key.startswith("q") else [0.001, 0.002, 0.003]
    if isinstance(value, (int, float)):
        return value * 1.1 + 0.01
    if isinstance(value, dict):
        return {}
    if value and isinstance(value[0], list):  # a matrix, or way points (kept near their own)
        scale = 1.0 if key.endswith("waypoints") else 1.1
        return [[v * scale + 0.001 for v in row] for row in value]
    if key == "times":
        return [v * 1.1 for v in value]
    if key == "columns":  # another inertial parameter in place of the last one
        return [*value[:-1], value[-1] + 1]
    return [v * 1.1 + 0.001 for v in value]


def _arrays(result):
    return {key: np.asarray(value) for key, value in result.npz_arrays().items()}


def _differ(a, b):
    return set(a) != set(b) or any(
        a[k].shape != b[k].shape or not np.array_equal(a[k], b[k], equal_nan=True) for k in a
    )


def _touching(name, robot, base):
    """The plane moved to 1.3 mm behind the start position x(0): in contact from t = 0, so the
    keys that act through the contact force show within the short run."""
    config = experiments.config(name, robot=robot, **base)
    normal = np.asarray(config.normal, dtype=float)
    x0 = experiments.run(name, robot=robot, **base).sim.x[0]
    return {**base, "rest_position": (x0 - 0.0013 * normal / np.linalg.norm(normal)).tolist()}


def _run_or_refusal(name, robot, overrides, key):
    try:
        return _arrays(experiments.run(name, robot=robot, **overrides)), None
    except ExperimentError as error:
        return None, str(error)


@pytest.mark.parametrize(("name", "robot"), list(_cases()))
def test_every_key_changes_the_run_or_is_refused(name, robot):
    kwargs = {} if robot is None else {"robot": robot}
    base = {"duration": DURATION}
    plain = _arrays(experiments.run(name, **kwargs, **base))
    touching = None
    ignored = []
    for field in describe(name, **kwargs):
        key = field.name
        if key in SETTINGS_ONLY:
            value = "record" if json.loads(field.default) != "record" else "error"
            run = experiments.run(name, **kwargs, **base, **{key: value})
            if getattr(run.sim.settings, key) != value:
                ignored.append(f"{key} = {value!r} did not reach the simulator")
            continue
        if key in ("robot", "ee"):  # run()'s own arguments: refused by the command line
            args = ["run", name, "--robot", robot, "--set", f"{key}=x", "--out", "unused"]
            if main(args) != 2:
                ignored.append(f"--set {key}=x was not refused")
            continue
        start = base
        if key in CONTACT:
            touching = touching or _touching(name, robot, base)
            start = touching
        value = json.loads(field.default) if key not in start else start[key]
        changed = {**start, key: _perturbed(key, value)}
        if key in COMPANIONS:
            companion = COMPANIONS[key]
            moved = _perturbed(companion, json.loads(
                next(f.default for f in describe(name, **kwargs) if f.name == companion)))
            start, changed = {**start, companion: moved}, {**changed, companion: moved}
        reference = plain if start is base else _run_or_refusal(name, robot, start, key)[0]
        arrays, refusal = _run_or_refusal(name, robot, changed, key)
        if refusal is not None:
            if key not in refusal:
                ignored.append(f"{key}: refused without naming it: {refusal}")
            continue
        if not _differ(reference, arrays):
            ignored.append(f"{key} = {changed[key]!r} changed no array")
    assert not ignored, "\n".join(ignored)


def test_a_refused_override_exits_2_naming_why_and_what_to_set(tmp_path, capsys):
    for args, key, instead in (
        (["joint_inverse_dynamics", "--set", "q_start=[0,0,0]"], "q_start", "waypoints"),
        (["joint_inverse_dynamics", "--set", "qk1=[0,0.1,0.2,0.3]"], "qk1", "waypoints"),
        (["operational_pd_gravity", "--set", "x_0=[0.5,0.2,0.2]"], "x_0", "q_start"),
        (["joint_pd_gravity", "--set", "setup={}"], "setup", "q_start"),
    ):
        code = main(["run", *args[:1], "--robot", "rrp", "--out", str(tmp_path), *args[1:]])
        err = capsys.readouterr().err
        assert code == 2, err
        assert f"{key} cannot be set" in err and instead in err and "Traceback" not in err
    assert list(tmp_path.iterdir()) == []


def test_NAME_json_records_x_0_and_the_prediction_from_the_start_it_used(tmp_path):
    # force_control on the RRP from another start: x_0 = FK(q_start) (the RRP's planar arm:
    # x = a1 cos q1 + a2 cos(q1 + q2), y = a1 sin q1 + a2 sin(q1 + q2), z = d1 − d3), and
    # the predicted steady x_e is x_0 moved along n onto the plane plus f_d / K.
    rrp = resolve_robot("rrp")
    q_start = [0.5, 0.5, 0.1]
    result = experiments.run("force_control", robot="rrp", q_start=q_start, duration=0.1)
    result.save(tmp_path, plot=False)
    summary = json.loads((tmp_path / "force_control.json").read_text())
    config = summary["config"]
    a1, a2, d1 = 0.35, 0.3, 0.4
    x_0 = [a1 * np.cos(0.5) + a2 * np.cos(1.0), a1 * np.sin(0.5) + a2 * np.sin(1.0), d1 - 0.1]
    np.testing.assert_allclose(config["x_0"], x_0, atol=1e-12)
    np.testing.assert_allclose(kinematics.forward(rrp, np.array(q_start))[:3, 3], x_0, atol=1e-12)
    assert config["q_start"] == q_start
    n = np.asarray(config["normal"]) / np.linalg.norm(config["normal"])
    x_r, f_d = np.asarray(config["rest_position"]), np.asarray(config["f_d"])
    K = config["stiffness"]
    predicted = np.asarray(x_0) + (n @ (x_r - x_0) + (n @ f_d) / K) * n
    np.testing.assert_allclose(summary["metrics"]["predicted_steady_x_e"], predicted, atol=1e-12)


def test_NAME_json_setup_does_not_contradict_an_overridden_start(tmp_path):
    # operational_pd_gravity on the RRP from q_start = (0.3, 0.6, 0.1): config.x_0 is
    # FK(q_start) (the planar closed form above); the setup record, made at the derivation's
    # own start, says it was made before the overrides and no longer gives a start, a Δ or an
    # x_0 that the run did not use. Without overrides the record is the derivation's, whole.
    q_start = [0.3, 0.6, 0.1]
    experiments.run("operational_pd_gravity", robot="rrp", q_start=q_start,
                    duration=0.01).save(tmp_path, plot=False)
    summary = json.loads((tmp_path / "operational_pd_gravity.json").read_text())
    config, setup = summary["config"], summary["setup"]
    a1, a2, d1 = 0.35, 0.3, 0.4
    x_0 = [a1 * np.cos(0.3) + a2 * np.cos(0.9), a1 * np.sin(0.3) + a2 * np.sin(0.9), d1 - 0.1]
    np.testing.assert_allclose(config["x_0"], x_0, atol=1e-12)
    assert config["q_start"] == q_start
    assert setup["before_overrides"] == ["duration", "q_start"]
    assert "q_start" not in setup and "delta" not in setup and "x_0" not in setup["task"]
    assert setup["task"]["x_d"] == config["x_d"]  # not overridden: still the run's
    plain = experiments.config("operational_pd_gravity", robot="rrp").setup
    assert "before_overrides" not in plain and "q_start" in plain and "x_0" in plain["task"]


def test_show_on_a_derived_set_up_does_not_call_qk_the_ppp_s_joints():
    # On the RRP (q1, q2 in rad, d3 in m) qk1..3 are not "waypoints of joint d1 [m]": the
    # derived set-up's way points are `waypoints`; on the PPP they are d1, d2, d3 in m.
    for robot in ("rrp", "ur5"):
        rows = {row.name: row for row in describe("joint_inverse_dynamics", robot=robot)}
        for key in ("qk1", "qk2", "qk3"):
            assert "joint d" not in rows[key].meaning and rows[key].unit != "m", rows[key]
            assert "waypoints" in rows[key].meaning
    ppp = {row.name: row for row in describe("joint_inverse_dynamics")}
    assert ppp["qk1"].unit == "m" and "joint d1" in ppp["qk1"].meaning
