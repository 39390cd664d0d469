"""The report page's reading aids, on the HTML of a small build (no animations).

Checked: every in-page link resolves, the table of contents links each experiment and each
section, every section leads back to the top, the report's own captions are quoted (against
the caption table, and against the report's text where that is at hand), every number in a
table has at most 6 significant digits, the checks come in section order, the header
explains the errata count and "0 fail" is not styled as an alarm.
"""

from __future__ import annotations

import html
import re
from html.parser import HTMLParser
from pathlib import Path

import pytest

from ppp_pin import captions, experiments, report
from ppp_pin.report import html as report_html

NAMES = ("joint_pd_gravity", "joint_inverse_dynamics", "adaptive_1dof", "adaptive_ppp",
         "operational_inverse_dynamics", "force_control", "ur5_impedance_contact")
REPORT_TEXT = Path("/work/shared/seed/000_6dbe09d49357f273.txt")


class _Page(HTMLParser):
    """Ids, in-page links, table cells (by table class) and the classes of spans."""

    def __init__(self) -> None:
        super().__init__()
        self.ids: list[str] = []
        self.links: list[str] = []
        self.cells: dict[str, list[list[str]]] = {}
        self._table: str | None = None
        self._cell: list[str] | None = None
        self._row: list[str] | None = None
        self.spans: list[tuple[str, str]] = []
        self._span: str | None = None
        self.sections: list[tuple[str, list[str]]] = []  # (id, hrefs inside) of <section>s

    def handle_starttag(self, tag, attrs):
        values = dict(attrs)
        if values.get("id"):
            self.ids.append(values["id"])
        if tag == "section":
            self.sections.append((values.get("id", ""), []))
        if tag == "a" and values.get("href", "").startswith("#"):
            self.links.append(values["href"][1:])
            for _, hrefs in self.sections:
                hrefs.append(values["href"])
        if tag == "table":
            self._table = values.get("class") or ""
            self.cells.setdefault(self._table, [])
        if tag == "tr" and self._table is not None:
            self._row = []
        if tag == "td" and self._row is not None:
            self._cell = []
        if tag == "span":
            self._span = values.get("class", "")
            self.spans.append((self._span, ""))

    def handle_endtag(self, tag):
        if tag == "td" and self._cell is not None and self._row is not None:
            self._row.append("".join(self._cell))
            self._cell = None
        if tag == "tr" and self._row is not None and self._table is not None:
            if self._row:
                self.cells[self._table].append(self._row)
            self._row = None
        if tag == "table":
            self._table = None
        if tag == "span":
            self._span = None

    def handle_data(self, data):
        if self._cell is not None:
            self._cell.append(data)
        if self._span is not None:
            cls, text = self.spans[-1]
            self.spans[-1] = (cls, text + data)


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    out = tmp_path_factory.mktemp("page")
    outcome = report.build_report(out, progress=False, names=NAMES, animate=False, workers=1)
    text = outcome.index.read_text(encoding="utf-8")
    page = _Page()
    page.feed(text)
    return text, page, outcome


def test_every_in_page_link_resolves_and_ids_are_unique(built):
    _, page, _ = built
    assert len(page.ids) == len(set(page.ids))
    assert sorted(set(page.links) - set(page.ids)) == []


def test_table_of_contents_links_each_experiment_and_section(built):
    text, _, _ = built
    toc = re.search(r'<nav id="toc">(.*?)</nav>', text, re.S).group(1)
    hrefs = set(re.findall(r'href="#([^"]+)"', toc))
    assert set(NAMES) <= hrefs
    sections = {f"s{experiments.get(n).section}" for n in NAMES
                if experiments.get(n).section <= 15}
    assert sections | {"extra", "model", "experiments", "verification", "errata"} <= hrefs
    assert {"s1-2", "s2-1", "s3-2", "s4-2", "s5-2"} <= hrefs  # the model's subsections
    assert {f"e{i}" for i in range(1, 21)} <= hrefs  # every erratum


def test_every_section_leads_back_to_the_top(built):
    _, page, _ = built
    assert "top" in page.ids
    checked = [sid for sid, hrefs in page.sections if sid in (*NAMES, "verification", "errata")]
    assert len(checked) == len(NAMES) + 2
    for sid, hrefs in page.sections:
        if sid in checked:
            assert "#top" in hrefs, sid


def test_the_reports_captions_are_quoted_beside_the_figures(built):
    text, _, _ = built
    for name in NAMES:
        section = re.search(rf'<section class="experiment" id="{name}">(.*?)</section>',
                            text, re.S).group(1)
        spec = experiments.get(name)
        quoted = re.findall(r'<blockquote class="report-caption">(.*?)</blockquote>', section)
        extra = spec.section > 15 or "beyond the report" in spec.title
        expected = [] if extra else captions.captions_for(spec.section, spec.figures)
        if extra:
            assert "Beyond the report" in section
        assert len(quoted) == len(expected), name
        for (source, caption), html_quote in zip(expected, quoted):
            assert source in html_quote
            # verbatim, the report's inline LaTeX read as text ($x_r$ -> x_r, \hat{\theta} -> θ̂)
            assert html.escape(report_html.readable(caption)) in html_quote
            assert "$" not in html_quote
    # §10 has no numbered figure: its text is quoted, not "Report figure(s): —"
    assert "Report figure(s): —" not in text
    assert "§10, text" in text


def test_caption_table_covers_every_reproduced_figure():
    for spec in experiments.specs():
        for figure in spec.figures:
            assert figure in captions.FIGURE_CAPTIONS, (spec.name, figure)
        if spec.section <= 15:
            assert captions.captions_for(spec.section, spec.figures), spec.name


@pytest.mark.skipif(not REPORT_TEXT.exists(), reason="the report's text is not on this machine")
def test_captions_are_verbatim_from_the_report():
    text = REPORT_TEXT.read_text(encoding="utf-8")
    for number, caption in captions.FIGURE_CAPTIONS.items():
        assert f"Figure {number}: {caption}" in text
    for caption in captions.SECTION_SCOPES.values():
        assert caption in text
    for section, title in captions.SECTION_TITLES.items():
        assert f"{section}.1 {title}" in text


def _significant_digits(token: str) -> int:
    mantissa = re.split(r"[eE]", token.lstrip("-"))[0].replace(".", "").lstrip("0")
    return len(mantissa)


def test_every_number_in_every_table_has_at_most_6_significant_digits(built):
    _, page, _ = built
    numbers = 0
    for cls, rows in page.cells.items():
        for row in rows:
            for cell in row:
                for token in re.findall(r"(?<![\w.])-?\d+\.\d+(?:[eE][-+]?\d+)?", cell):
                    numbers += 1
                    assert _significant_digits(token) <= 6, (cls, cell)
                assert not re.search(r"(?<![\w.])-0(?![\w.])", cell), (cls, cell)
    assert numbers > 100


def test_checks_come_in_the_reports_section_order(built):
    _, page, _ = built
    sections = [row[0] for row in page.cells["verification"]]
    keys = [tuple(int(p) for p in s.split(".")) for s in sections]
    assert keys == sorted(keys)
    assert keys.index((6, 1)) < keys.index((8, 2))


def test_header_explains_the_errata_count_and_zero_fail_is_calm(built):
    text, page, outcome = built
    assert outcome.counts["fail"] == 0
    summary = re.search(r'<p id="summary">(.*?)</p>', text, re.S).group(1)
    listed = len(re.findall(r"^### E\d+\.", (Path(__file__).parent.parent / "docs" / "errata.md")
                            .read_text(encoding="utf-8"), re.M))
    assert f"lists {listed} errata (E1-E{listed})" in summary
    assert f"{outcome.counts['erratum']} erratum checks confirm" in summary
    (fail,) = [cls for cls, span in page.spans if span.endswith(" fail")]
    assert fail != "fail"  # the red class is for failures only


def test_no_section_16(built):
    text, _, _ = built
    assert "§16" not in text


def test_model_section_gives_the_ppps_limits_in_metres(built):
    """The PPP's three prismatic joints (urdf/ppp.urdf): one unit, m, for all."""
    text, _, _ = built
    limits = "d1 in [-0.2, 0.2], d2 in [-0.2502, 0.1498], d3 in [-0.2, 0.2]"
    assert f"<p>Joint limits [m]: {limits}</p>" in text
