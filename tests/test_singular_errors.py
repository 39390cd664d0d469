"""Errors that say what happened: a law at a singular J_A names itself, the matrix, the time,
q, the smallest singular value and what to change; an unstable loop's analysis prints no raw
numpy warning."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from ppp_pin import analysis, experiments
from ppp_pin.cli import main
from ppp_pin.errors import SingularMatrixError


def test_a_law_at_a_singular_jacobian_says_which_law_matrix_time_and_q(tmp_path, capsys):
    # The RRP stretched out (q = 0): q1 and q2 turn about parallel vertical axes and the arm is
    # straight, so the planar Jacobian has a zero singular value there.
    args = ["run", "impedance_free", "--robot", "rrp", "--set", "q_start=[0,0,0]",
            "--out", str(tmp_path)]
    assert main(args) == 1
    err = capsys.readouterr().err
    assert "Impedance at t = 0.0000 s" in err and "J_A (3x3) is singular" in err
    assert "q = [0.0, 0.0, 0.0]" in err and "smallest singular value 0" in err
    assert "q_start" in err and "Redundancy" in err and "Traceback" not in err
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(np.linalg.LinAlgError):  # still a LinAlgError for old callers
        experiments.run("impedance_free", robot="rrp", q_start=[0, 0, 0], duration=0.01)
    with pytest.raises(SingularMatrixError):
        experiments.run("impedance_free", robot="rrp", q_start=[0, 0, 0], duration=0.01)


def test_analysis_of_an_unstable_sampled_loop_warns_in_words_not_numpy():
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # any numpy RuntimeWarning fails the test
        found = analysis.analyze("joint_pd_gravity", dt=0.1)
    assert found.spectral_radius > 1.0 and not found.valid
    assert any("unstable at dt = 0.1 s" in reason for reason in found.reasons)


def test_analysis_of_a_response_that_overflows_reports_it_in_words():
    # Force control with K_F = 10 m/N: ρ(Φ(1 ms)) > 1, the predicted response overflows to
    # ∞ / NaN within the run; the analysis stops its contact check at the overflow instead of
    # failing on a NaN configuration.
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        found = analysis.analyze("force_control", Kf=10.0)
    assert found.spectral_radius > 1.0 and not found.valid
    assert any("overflows" in reason for reason in found.reasons)
