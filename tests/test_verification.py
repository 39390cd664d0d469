"""The verification table: its verdict logic, and that a wrong printed value is caught."""

from __future__ import annotations

import pytest

from ppp_pin import verification
from ppp_pin.checks import printed as report_numbers


@pytest.mark.parametrize(
    ("deviation", "erratum", "status"),
    [
        (0.0, None, "pass"),
        (1.0, None, "fail"),
        (1.0, "some-erratum", "erratum"),
        (0.0, "some-erratum", "fail"),  # a known erratum that agrees is not as expected
        (float("nan"), None, "fail"),
    ],
)
def test_status_follows_deviation_and_expected_erratum(deviation, erratum, status):
    check = verification.make_check("x", "1", "q", "p", "c", deviation, 1e-9, "e", erratum)
    assert check.status == status


@pytest.fixture(scope="module")
def checks():
    return verification.model_checks()


def test_no_model_check_fails(checks):
    failing = [(c.id, c.deviation, c.tolerance) for c in checks if c.status == "fail"]
    assert failing == []


def test_every_section_of_the_model_is_checked(checks):
    sections = {c.section for c in checks}
    assert {"1.3", "1.4", "2.1", "2.2", "3.1", "3.2", "4.2", "5.1", "5.2", "6.1", "8.2"} <= sections


def test_errata_are_the_documented_ones(checks):
    errata = {c.id for c in checks if c.status == "erratum"}
    assert errata == {
        "1.3/B_T_0",
        "1.4/ik",
        "2.1/J_2",
        "2.1/J_3",
        "2.2/g0",
        "3.1/christoffel",
        "5.1/C_A",
        "8.2/regressor",
    }


def test_a_wrong_printed_value_fails(monkeypatch):
    """Were B_T_1 printed with a wrong offset, its check would fail."""
    wrong = dict(report_numbers._PRINTED_TRANSFORMS)
    text, printed, erratum = wrong["B_T_1"]
    wrong["B_T_1"] = (text, lambda q: printed(q) + 1e-3, erratum)
    monkeypatch.setattr(report_numbers, "_PRINTED_TRANSFORMS", wrong)
    by_id = {c.id: c for c in verification.model_checks()}
    assert by_id["1.3/B_T_1"].status == "fail"
    assert by_id["1.3/B_T_1"].deviation == pytest.approx(1e-3, rel=1e-6)


def test_checks_serialise(checks):
    import json

    text = json.dumps([c.to_dict() for c in checks])
    assert '"status": "erratum"' in text


def test_every_expected_erratum_is_documented(checks):
    from pathlib import Path

    errata = (Path(__file__).resolve().parent.parent / "docs" / "errata.md").read_text()
    for check in checks:
        if check.erratum is not None:
            assert f"### {check.erratum}. §{check.section.split('.')[0]}" in errata, check.id


def test_the_start_position_and_the_first_partial_jacobian_are_checked(checks):
    """§9-15 print the start [0.2; 0.2; 0.2502]; §2.1 prints J_1 (both correct)."""
    by_id = {c.id: c for c in checks}
    assert by_id["9.1/start"].status == "pass"
    assert by_id["9.1/start"].printed == "[0.2; 0.2; 0.2502]"
    assert by_id["2.1/J_1"].status == "pass"
    assert by_id["2.1/J_1"].printed == [[1, 0, 0], [0, 0, 0], [0, 0, 0]]
