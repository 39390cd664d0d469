"""The report page around its sections: the style sheet, the contents, the summary at the top
and the page itself."""

from __future__ import annotations

import re
from collections.abc import Sequence
from typing import Any

from ppp_pin.report.html import esc

_STYLE = """
body { font-family: system-ui, sans-serif; max-width: 1200px; margin: 2em auto; padding: 0 1em;
       color: #1d1d1f; line-height: 1.45; }
table { border-collapse: collapse; margin: 0.6em 0; font-size: 0.88em; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.5em; vertical-align: top; }
table.verification td:nth-child(2) { overflow-wrap: anywhere; min-width: 6em; }
table.verification td:nth-child(1), table.verification td:nth-child(6),
table.verification td:nth-child(7), table.verification td:nth-child(8) { white-space: nowrap; }
mtable.bracket { padding: 0.1em 0.45em; margin: 0 0.2em;
  border-left: 1.5px solid; border-right: 1.5px solid;
  background: linear-gradient(currentColor, currentColor) left top / 0.35em 1.5px no-repeat,
    linear-gradient(currentColor, currentColor) left bottom / 0.35em 1.5px no-repeat,
    linear-gradient(currentColor, currentColor) right top / 0.35em 1.5px no-repeat,
    linear-gradient(currentColor, currentColor) right bottom / 0.35em 1.5px no-repeat; }
mtable.bracket mtd { padding: 0.05em 0.45em; }
th { background: #f2f2f2; }
code { background: #f5f5f5; padding: 0 0.2em; }
math[display=block] { margin: 0.4em 0 0.4em 1em; text-align: left; }
.gains math { display: inline-block; margin-right: 2em; }
figure img { max-width: 100%; border: 1px solid #ddd; }
iframe.animation { width: 100%; height: 480px; border: 1px solid #ccc; }
.pass { color: #137333; font-weight: bold; } .erratum { color: #b06000; font-weight: bold; }
.fail { color: #c5221f; font-weight: bold; } .note { background: #fff8e1; padding: 0.3em; }
.skipped { color: #5f6368; font-weight: bold; }
.none-failed { color: #137333; }
nav#toc { background: #f7f7f9; border: 1px solid #ddd; padding: 0.4em 1em; margin: 1em 0; }
nav#toc ol { margin: 0.2em 0; padding-left: 1.4em; } nav#toc li { margin: 0.1em 0; }
blockquote.report-caption { margin: 0.4em 0 0 0; padding: 0.3em 0.8em; border-left: 3px solid #999;
  background: #fafafa; font-style: italic; }
p.top { text-align: right; margin: 0.3em 0; font-size: 0.9em; }
a#to-top { position: fixed; right: 1em; bottom: 1em; background: #fff; border: 1px solid #ccc;
  border-radius: 4px; padding: 0.2em 0.6em; text-decoration: none; font-size: 0.9em; }
"""


BACK_TO_TOP = '<p class="top"><a href="#top">↑ back to top</a></p>'


# A browser keeps about 16 WebGL contexts per page: an animation is loaded only while its frame is
# near the view, and unloaded when it leaves, so scrolling through every experiment keeps working.
_LOAD_NEAR_VIEW = """
const frames = document.querySelectorAll("iframe.animation[data-src]");
const observer = new IntersectionObserver((entries) => {
  for (const entry of entries) {
    const frame = entry.target;
    if (entry.isIntersecting) {
      if (!frame.getAttribute("src")) frame.setAttribute("src", frame.dataset.src);
    } else if (frame.getAttribute("src")) {
      frame.removeAttribute("src");
    }
  }
}, { rootMargin: "300px 0px" });
frames.forEach((frame) => observer.observe(frame));
"""


#: The heading of a robot page's last section (where the PPP's page has its errata).
NOT_RUN = "Families not run on this robot"


def verification_heading(robot: str | None) -> str:
    return "Verification: every printed number" if robot is None else "Verification: every check"


def page_html(
    model: str,
    experiments: str,
    verification: str,
    errata: str,
    summary: str,
    toc: str,
    robot: str | None = None,
) -> str:
    """The whole page; ``robot``: the name of another robot the page is for (None: the PPP's
    report)."""
    if robot is None:
        title = "ppp-pin: the PPP report reproduced and verified"
        heading = "The PPP manipulator: report reproduced and verified by ppp-pin"
        runs = (
            "Sections 6-15: control experiments (and, beyond the report, the same code on a "
            "UR5 and a Panda)"
        )
    else:
        title = f"ppp-pin: the report's sections 1-15 on {esc(robot)}"
        heading = (
            f"{esc(robot)}: the report's sections 1-15 on set-ups derived from it, verified "
            "by ppp-pin"
        )
        runs = "Sections 6-15: control experiments"
    return (
        "<!DOCTYPE html>\n<html lang='en'><head><meta charset='utf-8'>"
        "<meta name='viewport' content='width=device-width, initial-scale=1'>"
        f"<title>{title}</title>"
        f"<style>{_STYLE}</style></head><body>"
        f'<h1 id="top">{heading}</h1>'
        f'{summary}<nav id="toc"><b>Contents</b>{toc}</nav>{model}'
        f'<section id="experiments"><h2>{runs}</h2>{experiments}'
        f"</section>{verification}{errata}"
        '<a id="to-top" href="#top" title="back to the top">↑ top</a>'
        f"<script>{_LOAD_NEAR_VIEW}</script></body></html>\n"
    )


def toc_html(model: str, experiments_toc: str, errata: str, robot: str | None = None) -> str:
    """Links to every model subsection, experiment section and experiment, the verification
    and every erratum (for another ``robot``: the families not run on it)."""
    headings = re.findall(r'<h3 id="(s\d+-\d+)">([^<]+)</h3>', model)
    model_links = ", ".join(f'<a href="#{anchor}">{esc(text)}</a>' for anchor, text in headings)
    entries = re.findall(r'<h3 id="(e\d+)">(E\d+)\.', errata)
    errata_links = " ".join(f'<a href="#{anchor}">{label}</a>' for anchor, label in entries)
    return (
        "<ol>"
        f'<li><a href="#model">Sections 1-5: the model</a>: {model_links}</li>'
        f'<li><a href="#experiments">Sections 6-15: control experiments</a>{experiments_toc}</li>'
        f'<li><a href="#verification">{verification_heading(robot)}</a></li>'
        + (
            f'<li><a href="#errata">Errata</a>: {errata_links}</li>'
            if robot is None
            else f'<li><a href="#errata">{NOT_RUN}</a></li>'
        )
        + "</ol>"
    )


def summary_html(
    checks: Sequence[Any],
    counts: dict[str, int],
    errata: str,
    experiments: int,
    seconds: float,
    robot: str | None = None,
    not_run: int = 0,
) -> str:
    """The header line: the checks' verdicts and how they relate to the list of errata (for
    another ``robot``: the verdicts, and how many families do not fit it)."""
    if robot is not None:
        failed = counts.get("fail", 0)
        return (
            f'<p id="summary">{len(checks)} checks of {esc(robot)}\'s model (two derivations of '
            "each quantity) and of every run (its theory, its equations of motion): "
            f'<span class="pass">{counts.get("pass", 0)} pass</span>, '
            f'<span class="{"fail" if failed else "none-failed"}">{failed} fail</span>'
            + (f", {counts['skipped']} skipped (not compared: the symbolic time budget ran "
               "out; neither pass nor fail)" if counts.get("skipped") else "")
            + f". {not_run} of the report's families do not fit this robot (listed at the end). "
            f"{experiments} experiments, built in {seconds:.1f} s.</p>"
        )
    listed = re.findall(r'<h3 id="e\d+">(E\d+)\.', errata)
    confirmed = sorted(
        {c.erratum for c in checks if c.status == "erratum" and c.erratum},
        key=lambda label: int(label[1:]) if label[1:].isdigit() else 0,
    )
    failed = counts.get("fail", 0)
    span = f" ({listed[0]}-{listed[-1]})" if listed else ""
    return (
        f'<p id="summary">{len(checks)} checks of the numbers the report prints: '
        f'<span class="pass">{counts.get("pass", 0)} pass</span>, '
        f'<span class="erratum">{counts.get("erratum", 0)} confirm an erratum</span>, '
        f'<span class="{"fail" if failed else "none-failed"}">{failed} fail</span>. '
        f"The errata section lists {len(listed)} errata{span}: the "
        f"{counts.get('erratum', 0)} erratum checks confirm {len(confirmed)} of them "
        f"({', '.join(confirmed) or 'none'}); the others are errors in equations, labels or "
        "set-ups that no printed number shows, each with the test that shows it. "
        f"{experiments} experiments, built in {seconds:.1f} s.</p>"
    )
