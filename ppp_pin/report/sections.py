"""Sections 6-15 of the report page: each experiment with its scopes, the report's captions,
its animation and closed-loop theory; the verification table and the errata."""

from __future__ import annotations

import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ppp_pin.errors import ResultFileError
from ppp_pin.plotting import LAST_REPORT_SECTION
from ppp_pin.report.html import (
    breakable,
    esc,
    fmt,
    limits,
    math_matrix,
    numbers,
    readable,
    table,
)
from ppp_pin.report.style import BACK_TO_TOP, verification_heading

ANIMATIONS_DIR = "animations"


ANIMATION_FPS = 25.0


def _beyond_the_report(spec: Any) -> bool:
    """An experiment of ppp-pin's own: past the report's sections, or a report law run on a
    set-up the report does not have (``adaptive_ppp``: §8's law on the PPP); or of yours
    (section 0)."""
    return (spec.section == 0 or spec.section > LAST_REPORT_SECTION
            or "beyond the report" in spec.title.lower())


def _figures_text(section: int, figures: Sequence[int], extra: bool = False) -> str:
    """What the report shows of an experiment: its figure numbers, or why there are none."""
    if extra:
        return ("Your own experiment (ppp_pin.Experiment): not in the report" if section == 0
                else "Beyond the report: no figure of the report shows this experiment")
    if figures:
        return "Report figure" + ("s " if len(figures) > 1 else " ") + ", ".join(
            str(f) for f in figures
        )
    return f"Report figure: none numbered (the scopes of §{section} are described in its text)"


def _caption_html(section: int, figures: Sequence[int], extra: bool = False) -> str:
    from ppp_pin.report import captions

    if extra:
        return ""
    return "".join(
        f'<blockquote class="report-caption"><b>Report, {esc(source)}:</b> '
        f"“{esc(readable(text))}”</blockquote>"
        for source, text in captions.captions_for(section, tuple(figures))
    )


def _experiment_html(result: Any, animate: bool, theory: str) -> str:
    summary = result.summary()
    name = result.name
    section = result.spec.section
    extra = _beyond_the_report(result.spec)
    heading = f"§{section} " if 0 < section <= LAST_REPORT_SECTION else ""
    parts = [
        f'<section class="experiment" id="{esc(name)}">',
        f"<h4>{heading}{esc(result.title)} <code>{esc(name)}</code></h4>",
        f"<p>{esc(_figures_text(section, result.spec.figures, extra))}. Integrator "
        f"{esc(summary['integrator'])}, dt = {esc(numbers(summary['dt']))} s, duration "
        f"{esc(numbers(summary['duration']))} s, torque limit "
        f"±{esc(limits(summary['torque_limit']))}, joint limits policy "
        f"<code>{esc(summary['joint_limits'])}</code>.</p>",
    ]
    controller = summary["controller"]
    parts.append(f"<p>Law: <code>{esc(controller.get('law', ''))}</code></p>")
    gains = [
        math_matrix(key, value)
        for key, value in controller.items()
        if key != "law" and isinstance(value, list)
    ]
    scalars = [
        (key, value)
        for key, value in controller.items()
        if key != "law" and not isinstance(value, list)
    ]
    parts.append('<div class="gains">' + "".join(gains) + "</div>")
    if scalars:
        parts.append(table(["controller", "value"], ([esc(k), esc(fmt(v))] for k, v in scalars)))
    config_rows = [[esc(k), esc(numbers(v))] for k, v in summary["config"].items()]
    parts.append(
        "<details><summary>configuration</summary>"
        + table(["field", "value"], config_rows)
        + "</details>"
    )
    if summary["environment"]:
        env = summary["environment"]
        parts.append(
            f"<p>Environment: stiffness {esc(numbers(env['stiffness']))} N/m, normal "
            f"{esc(numbers(env['normal']))}, rest position "
            f"{esc(numbers(env['rest_position']))} m.</p>"
        )
    if summary["model_mismatch"]:
        parts.append(
            f"<p>Model mismatch: <code>{esc(numbers(summary['model_mismatch']))}</code></p>"
        )
    parts.append(
        f'<figure><a href="{esc(name)}.png"><img src="{esc(name)}.png" alt="scope of {esc(name)}">'
        "</a>"
        f"<figcaption>Scope of <code>{esc(name)}</code> (files: "
        f'<a href="{esc(name)}.npz">npz</a>, <a href="{esc(name)}.json">json</a>)'
        f"{_caption_html(section, result.spec.figures, extra)}</figcaption></figure>"
    )
    metric_rows = [[esc(k), esc(numbers(v))] for k, v in summary["metrics"].items()]
    parts.append(table(["metric", "value"], metric_rows, "metrics"))
    for note in summary["notes"]:
        parts.append(f'<p class="note">{esc(note)}</p>')
    if summary["limit_events"]:
        parts.append(
            table(
                ["joint", "first time [s]", "worst value", "limit", "side"],
                (
                    [
                        esc(ev["joint"]),
                        esc(fmt(ev["first_time"])),
                        esc(fmt(ev["worst_value"])),
                        esc(fmt(ev["limit"])),
                        esc(ev["side"]),
                    ]
                    for ev in summary["limit_events"]
                ),
                "limits",
            )
        )
    parts.append(theory)
    if animate:
        parts.append(
            f'<iframe class="animation" data-src="{ANIMATIONS_DIR}/{esc(name)}.html" '
            f'title="meshcat animation of {esc(name)}"></iframe>'
        )
    parts.append(f"{BACK_TO_TOP}</section>")
    return "\n".join(parts)


def _section_key(section: str) -> tuple[int, ...]:
    """``"6.1"`` -> (6, 1), for sorting checks in the report's order (6.1 before 8.2)."""
    return tuple(int(part) if part.isdigit() else 0 for part in str(section).split("."))


def verification_html(checks: Sequence[Any], robot: str | None = None) -> str:
    """The table of every check; ``robot``: the page of another robot (no printed numbers,
    no errata: its model by two derivations, its runs against their theory)."""
    rows = (
        [
            esc(c.section),
            f"<code>{esc(c.id)}</code>",
            esc(c.quantity),
            breakable(numbers(c.printed)),
            breakable(numbers(c.computed)),
            f"{c.deviation:.2e}",
            f"{c.tolerance:.0e}",
            f'<span class="{c.status}">{esc(c.status)}</span>'
            + (f' <a href="#{esc(c.erratum.lower())}">{esc(c.erratum)}</a>' if c.erratum else ""),
            breakable(numbers(c.evidence)),
        ]
        for c in sorted(checks, key=lambda c: _section_key(c.section))
    )
    intro = (
        "<p>In the report's section order. <b>pass</b>: the report is right; <b>erratum</b>: "
        "the report is wrong, as documented in the errata below (the link names the entry), "
        "and our value is confirmed by the independent reference named; <b>fail</b>: not as "
        "expected.</p>"
        if robot is None
        else f"<p>In section order, for {esc(robot)}: every model quantity by two independent "
        "derivations, every run's steady state against the theory of its recorded gains and "
        "its logged equations of motion. <b>pass</b>: within the tolerance; <b>fail</b>: "
        "not; <b>skipped</b>: not compared (the symbolic derivation ran out of its time "
        "budget), counted neither as a pass nor as a failure.</p>"
    )
    return (
        f'<section id="verification"><h2>{verification_heading(robot)}</h2>'
        + intro
        + table(
            [
                "§",
                "check",
                "quantity",
                "printed",
                "computed",
                "deviation",
                "tolerance",
                "status",
                "evidence",
            ],
            rows,
            "verification",
        )
        + f"{BACK_TO_TOP}</section>"
    )


def errata_html() -> str:
    import markdown

    from ppp_pin.robot import data_dir

    candidates = [
        data_dir().parent / "docs" / "errata.md",  # the wheel: ppp_pin/docs/errata.md
        Path(__file__).resolve().parent.parent / "docs" / "errata.md",  # the repository
    ]
    for path in candidates:
        if path.is_file():
            body = markdown.markdown(
                path.read_text(encoding="utf-8"), extensions=["tables", "fenced_code"]
            )
            # an anchor per entry ("### E12. ..." -> id="e12"), for the verification's links
            body = re.sub(r"<h3>(E\d+)\.", lambda m: f'<h3 id="{m.group(1).lower()}">'
                          f"{m.group(1)}.", body)
            return f'<section id="errata"><h2>Errata</h2>{body}{BACK_TO_TOP}</section>'
    raise ResultFileError("docs/errata.md is missing from the installation")


def _section_group(section: int) -> tuple[str, str]:
    """(anchor, heading) of the group of experiments of a report section."""
    from ppp_pin.report import captions

    if section == 0:
        return "own", "Your own experiments (ppp_pin.Experiment)"
    if section > LAST_REPORT_SECTION:
        return "extra", "Beyond the report: the same laws on other robots"
    return f"s{section}", f"§{section} {captions.SECTION_TITLES.get(section, '')}".strip()


def experiments_html(
    results: dict[str, Any], animate: bool, theories: dict[str, str]
) -> tuple[str, str]:
    """The experiments grouped by report section, and their table of contents (HTML)."""
    groups: dict[tuple[str, str], list[Any]] = {}
    for result in results.values():
        groups.setdefault(_section_group(result.spec.section), []).append(result)
    body, toc = [], []
    for (anchor, heading), members in groups.items():
        body.append(f'<h3 class="report-section" id="{anchor}">{esc(heading)}</h3>')
        body.extend(_experiment_html(r, animate, theories[r.name]) for r in members)
        links = ", ".join(f'<a href="#{esc(r.name)}">{esc(r.name)}</a>' for r in members)
        toc.append(f'<li><a href="#{anchor}">{esc(heading)}</a>: {links}</li>')
    return "\n".join(body), "<ol>" + "".join(toc) + "</ol>"
