"""`ppp-pin report`: the whole report into one folder, checked on disk and in a real browser."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from html.parser import HTMLParser
from pathlib import Path

import pytest
from _browser import LocalPage, chromium_context, requires_chromium

from ppp_pin import experiments


class _Links(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.ids: set[str] = set()
        self.references: list[tuple[str, str]] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        values = dict(attrs)
        if values.get("id"):
            self.ids.add(values["id"])
        for key in ("src", "data-src", "href"):
            if values.get(key):
                self.references.append((tag, values[key]))


@pytest.fixture(scope="module")
def report_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    script = Path(sys.executable).with_name("ppp-pin")  # the installed command, as the README
    command = [str(script)] if script.exists() else [sys.executable, "-m", "ppp_pin"]
    completed = subprocess.run(
        [*command, "report", "--out", str(out)],
        cwd=tmp_path_factory.mktemp("cwd"),
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert completed.returncode == 0, completed.stderr[-3000:]
    assert str(out / "index.html") in completed.stdout
    return out


@pytest.fixture(scope="module")
def page_links(report_dir):
    parser = _Links()
    parser.feed((report_dir / "index.html").read_text(encoding="utf-8"))
    return parser


def test_page_has_every_section_and_experiment(page_links):
    assert {"model", "experiments", "verification", "errata"} <= page_links.ids
    missing = [name for name in experiments.names() if name not in page_links.ids]
    assert missing == []


def test_every_referenced_file_exists(report_dir, page_links):
    local = [ref for _, ref in page_links.references if not ref.startswith("#")]
    assert local, "the page references no file"
    assert not [ref for ref in local if re.match(r"^[a-z]+://", ref)], "non-local reference"
    missing = [ref for ref in local if not (report_dir / ref).is_file()]
    assert missing == []
    images = [ref for tag, ref in page_links.references if tag == "img"]
    frames = [ref for tag, ref in page_links.references if tag == "iframe"]
    assert len(images) == len(frames) == len(experiments.names())


def test_result_files_of_every_experiment(report_dir):
    for name in experiments.names():
        for suffix in (".npz", ".json", ".png"):
            assert (report_dir / f"{name}{suffix}").is_file(), name + suffix
        summary = json.loads((report_dir / f"{name}.json").read_text())
        assert summary["name"] == name
    assert not list(report_dir.glob(".*.tmp")), "temporary files left behind"


def test_verification_has_no_failure_and_covers_the_report(report_dir):
    verification = json.loads((report_dir / "verification.json").read_text())
    statuses = [check["status"] for check in verification["checks"]]
    assert statuses.count("fail") == 0
    assert verification["counts"]["fail"] == 0
    assert verification["counts"]["pass"] == statuses.count("pass")
    sections = {check["section"].split(".")[0] for check in verification["checks"]}
    assert {str(section) for section in range(1, 16)} <= sections


def test_errata_are_on_the_page(report_dir):
    text = (report_dir / "index.html").read_text(encoding="utf-8")
    errata = text[text.index('id="errata"') :]
    assert "B_T_0" in errata and "E2." in errata


@requires_chromium
def test_page_renders_offline_without_errors(report_dir):
    with chromium_context() as context:
        page = LocalPage(context)
        console_errors: list[str] = []
        page.page.on(
            "console", lambda m: console_errors.append(m.text) if m.type == "error" else None
        )
        page.page.goto((report_dir / "index.html").as_uri(), wait_until="load")
        images = page.page.evaluate(
            "() => Array.from(document.images).map(i => [i.getAttribute('src'), i.naturalWidth])"
        )
        first = experiments.names()[0]
        page.page.locator("iframe.animation").first.scroll_into_view_if_needed()
        page.page.wait_for_function(
            f"() => document.querySelector('iframe.animation').src.endsWith('{first}.html')"
        )
        deadline = 600
        animation = None
        while animation is None and deadline > 0:
            animation = next(
                (f for f in page.page.frames if f.url.endswith(f"animations/{first}.html")), None
            )
            page.page.wait_for_timeout(100)
            deadline -= 1
        assert animation is not None, "the first animation never loaded"
        animation.wait_for_function(
            "() => typeof viewer !== 'undefined' && viewer.scene_tree !== undefined",
            timeout=60_000,
        )
        drawn = animation.evaluate("() => Object.keys(viewer.scene_tree.children).length")
        page.page.locator("#errata").scroll_into_view_if_needed()  # past every animation
        page.page.wait_for_timeout(500)
        loaded = page.page.evaluate(
            "() => Array.from(document.querySelectorAll('iframe.animation'))"
            ".filter(f => f.getAttribute('src')).length"
        )
        frames = page.page.locator("iframe.animation").count()
        maths = page.page.locator("math").count()
        matrices = page.page.evaluate(
            "() => Array.from(document.querySelectorAll('mtable')).map(m => [m.className,"
            " getComputedStyle(m).borderLeftStyle, m.getBoundingClientRect().height])"
        )
        page.page.set_viewport_size({"width": 1200, "height": 900})
        overflow = page.page.evaluate(
            "() => document.documentElement.scrollWidth - document.documentElement.clientWidth"
        )
        page.close()
    # every matrix has its brackets (drawn by CSS: an <mo>[</mo> needs a MATH font to stretch)
    assert matrices and all(c == "bracket" and b == "solid" and h > 0 for c, b, h in matrices)
    assert overflow <= 0, f"the page is {overflow} px wider than a 1200 px window"
    assert page.blocked == [] and page.errors == [] and console_errors == []
    assert len(images) == len(experiments.names())
    assert [src for src, width in images if width == 0] == []
    assert frames == len(experiments.names())
    assert maths > 20
    assert drawn > 0
    assert loaded <= 4, f"{loaded} animations stay loaded out of view (WebGL context limit)"
