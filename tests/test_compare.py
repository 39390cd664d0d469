"""``ppp-pin compare``: saved runs of one family overlaid, metric differences read back from
the two json files, mixed families and non-results refused with exit 2."""

from __future__ import annotations

import json

import pytest

from ppp_pin import compare, experiments
from ppp_pin.cli import main
from ppp_pin.errors import ExperimentError

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    """joint_pd_gravity at Kp 100 and 400, and compliance_free, each saved in its folder."""
    root = tmp_path_factory.mktemp("saved")
    runs = {"soft": ("joint_pd_gravity", {"Kp": 100.0}), "stiff": ("joint_pd_gravity", {}),
            "other": ("compliance_free", {})}
    for folder, (name, overrides) in runs.items():
        experiments.run(name, duration=0.5, **overrides).save(root / folder, plot=False)
    return root


def _table(text: str) -> dict[str, list[str]]:
    lines = text.strip().splitlines()
    return {line.split()[0]: line.split()[1:] for line in lines[2:] if line.strip()}


def test_compare_prints_the_differences_of_the_json_metrics(saved, tmp_path, capsys):
    figure = tmp_path / "cmp.png"
    soft, stiff = saved / "soft", saved / "stiff" / "joint_pd_gravity.npz"
    assert main(["compare", str(soft), str(stiff), "-o", str(figure)]) == 0
    out = capsys.readouterr().out
    header = out.splitlines()[0].split()
    assert header[:3] == ["metric", "soft", "stiff"]
    table = _table(out.split("\nwrote")[0])
    a = json.loads((saved / "soft" / "joint_pd_gravity.json").read_text())["metrics"]
    b = json.loads((saved / "stiff" / "joint_pd_gravity.json").read_text())["metrics"]
    checked = 0
    for key in a:
        if isinstance(a[key], bool):  # a flag (settled), printed as it is
            continue
        values = [(f"{key}[{i}]", x, y) for i, (x, y) in enumerate(zip(a[key], b[key]))] \
            if isinstance(a[key], list) else [(key, a[key], b[key])]
        for metric, x, y in values:
            first, second, difference = (float(cell) for cell in table[metric])
            assert first == pytest.approx(x, rel=1e-5, abs=1e-12)
            assert second == pytest.approx(y, rel=1e-5, abs=1e-12)
            assert difference == pytest.approx(y - x, rel=1e-5, abs=1e-9)
            checked += 1
    flags = sum(isinstance(value, bool) for value in a.values())
    assert checked + flags == len(table) and checked >= 10
    assert any(float(row[2]) != 0.0 for row in table.values())  # Kp 100 vs 400 do differ
    assert figure.read_bytes()[:8] == PNG


def test_compare_refuses_mixed_families(saved, tmp_path, capsys):
    figure = tmp_path / "never.png"
    status = main(["compare", str(saved / "soft"), str(saved / "other"), "-o", str(figure)])
    assert status == 2
    err = capsys.readouterr().err
    assert "one experiment family" in err and "joint_pd_gravity (section 6" in err
    assert "compliance_free (section 11" in err
    assert not figure.exists()


@pytest.mark.parametrize("case", ["one", "missing", "json gone"])
def test_compare_refuses_what_is_not_two_runs(saved, tmp_path, capsys, case):
    if case == "one":
        args = [str(saved / "soft")]
    elif case == "missing":
        args = [str(saved / "soft"), str(tmp_path / "nothing.npz")]
    else:
        lonely = tmp_path / "lonely"
        lonely.mkdir()
        (lonely / "joint_pd_gravity.npz").write_bytes(
            (saved / "stiff" / "joint_pd_gravity.npz").read_bytes()
        )
        args = [str(saved / "soft"), str(lonely)]
    assert main(["compare", *args, "-o", str(tmp_path / "x.png")]) == 2
    assert "ppp-pin: error:" in capsys.readouterr().err
    assert not (tmp_path / "x.png").exists()


def test_python_api_table_and_labels(saved):
    runs = compare.load([saved / "soft", saved / "stiff"])
    assert [run.label for run in runs] == ["soft", "stiff"]
    rows = {row.metric: row for row in compare.metric_table(runs)}
    a = json.loads((saved / "soft" / "joint_pd_gravity.json").read_text())["metrics"]
    b = json.loads((saved / "stiff" / "joint_pd_gravity.json").read_text())["metrics"]
    assert rows["final_error_norm"].differences == (b["final_error_norm"] - a["final_error_norm"],)
    with pytest.raises(ExperimentError, match="at least two"):
        compare.load([saved / "soft"])
