"""Each family holds its own rules (issue 26, item 1): runner, closed loop, rule for another
robot and field units are the configuration's own, not tables keyed by class or experiment
names."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from ppp_pin import analysis, experiments, experiments_help
from ppp_pin.errors import ExperimentError
from ppp_pin.experiments import RunConfig, derived
from ppp_pin.experiments.joint import JointPDConfig
from ppp_pin.robots import resolve_robot


def test_every_catalogue_family_runs_and_is_analysed_by_its_own_methods():
    for spec in experiments.specs():
        config = spec.config()
        assert type(config).run is not RunConfig.run, spec.name
        assert config.analysed, spec.name
    assert analysis.analysable() == experiments.names()


def test_a_family_unknown_to_the_analysis_module_is_analysed_through_its_loop():
    """No table of class names: a new family (here a PD of its own class, defined in the test)
    is analysed through its ``loop``, which the analysis asks for."""

    @dataclasses.dataclass(frozen=True)
    class MyPD(JointPDConfig):
        pass

    loop = analysis.config_loop(MyPD(q_d=(0.05, 0.0, 0.05)))
    np.testing.assert_array_equal(loop.set_point, [0.05, 0.0, 0.05])
    assert loop.dt == MyPD().dt and loop.duration == MyPD().duration


@pytest.mark.parametrize(
    ("free", "contact"),
    [
        ("compliance_free", "compliance_contact"),
        ("impedance_free", "impedance_contact"),
        ("admittance_free", "admittance_contact"),
    ],
)
def test_the_free_variant_on_another_robot_puts_the_plane_beyond_the_target(free, contact):
    """The variant comes from the experiment's own configuration (a plane out of reach of
    its target), not from its name: on rrp the free plane lies beyond x_d along n and the
    contact one between x_0 and x_d (rule: x_r = x_0 + 1.2 Δx or 0.6 Δx)."""
    for name, beyond in ((free, True), (contact, False)):
        config = experiments.config(name, robot="rrp")
        n = np.asarray(config.normal)
        x_0 = np.asarray(config.x_0)
        target = np.asarray(config.setup["task"]["x_d"])
        travel = n @ (target - x_0)
        assert travel > 0
        rest = n @ (np.asarray(config.rest_position) - x_0)
        assert rest == pytest.approx((1.2 if beyond else 0.6) * travel, rel=1e-12), name


def test_a_derived_set_up_is_its_familys_own_configuration():
    own = experiments.config("joint_pd_no_gravity")
    on_rrp = experiments.config("joint_pd_no_gravity", robot="rrp")
    assert type(on_rrp) is type(own)
    assert not own.robot and on_rrp.robot == "rrp"
    assert on_rrp.gravity_compensation is False  # the variant is the configuration's
    assert on_rrp.nv == resolve_robot("rrp").nv == len(on_rrp.q_d)  # sized by the robot
    assert experiments.config("joint_pd_gravity", robot="ur5").nv == 6
    assert own.nv == 3


def test_the_1dof_family_on_another_robot_is_the_regressor_family():
    config = experiments.config("adaptive_1dof", robot="rrp")
    assert type(config) is type(experiments.config("adaptive_ppp", robot="rrp"))
    assert experiments.config("adaptive_1dof").home == "link1dof"


def test_the_fields_of_a_derived_set_up_are_refused_on_the_reports():
    with pytest.raises(ExperimentError, match="--robot"):
        experiments.config("joint_pd_gravity", q_start=[0.0, 0.0, 0.0])
    rows = [row.name for row in experiments_help.describe("joint_pd_gravity")]
    assert not {"robot", "ee", "q_start", "setup"} & set(rows)
    assert "q_start" not in experiments.config("joint_pd_gravity").to_dict()
    rows = [row.name for row in experiments_help.describe("joint_pd_gravity", robot="rrp")]
    assert rows[-4:] == ["robot", "ee", "q_start", "setup"]


def test_derived_families_are_those_with_a_rule():
    assert set(derived.families()) == {
        spec.name for spec in experiments.specs() if not spec.name.startswith(("ur5_", "panda_"))
    }
    with pytest.raises(ExperimentError, match="runs on the ur5 only"):
        experiments.config("ur5_impedance_contact", robot="rrp")
