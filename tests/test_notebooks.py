"""The notebooks of examples/notebooks: stored without outputs, run headless, shown in Chromium.

Each notebook is executed top to bottom by nbclient on the kernel ``python3`` (ipykernel's, on
this interpreter), with Python's warnings all shown (``simplefilter("default")`` first): no
cell may raise, write to stderr or warn, and no run may warn in its summary. The executed
notebook is converted to HTML by nbconvert and opened in headless Chromium with every request
off this machine refused: each result's 3D view (an ``<iframe srcdoc>``, at most 2 MB) draws
the robot's geometry (meshcat's ``viewer.scene_tree``) and plays, and each scope is a decoded
image.
"""

from __future__ import annotations

import html
import re
from pathlib import Path

import pytest
from _browser import LocalPage, chromium_context, requires_chromium

nbformat = pytest.importorskip("nbformat", reason="the notebook tests need the test extra")
nbclient = pytest.importorskip("nbclient", reason="the notebook tests need the test extra")
nbconvert = pytest.importorskip("nbconvert", reason="the notebook tests need the test extra")

from ppp_pin import display  # noqa: E402

NOTEBOOKS = Path(__file__).resolve().parents[1] / "examples" / "notebooks"
NAMES = (
    "01_model",
    "02_joint_space",
    "03_operational_space",
    "04_interaction",
    "05_your_robot",
    "06_your_controller",
)
KERNEL = "python3"
SHOW_WARNINGS = "import warnings\nwarnings.simplefilter('default')"
VISUALS = ["meshcat", "pinocchio", "visuals"]


def test_the_six_notebooks_are_stored_without_outputs():
    assert sorted(path.stem for path in NOTEBOOKS.glob("*.ipynb")) == list(NAMES)
    for name in NAMES:
        book = nbformat.read(NOTEBOOKS / f"{name}.ipynb", as_version=4)
        nbformat.validate(book)
        assert book.metadata.kernelspec.name == KERNEL, name
        for cell in book.cells:
            if cell.cell_type == "code":
                assert cell.outputs == [], f"{name}: a committed output in {cell.source[:40]!r}"
                assert cell.execution_count is None, name


@pytest.fixture(scope="module")
def executed(tmp_path_factory):
    """``executed(name)``: the notebook run once by nbclient (cached), with its HTML file."""
    from jupyter_client.kernelspec import KernelSpecManager
    from nbconvert import HTMLExporter

    spec = KernelSpecManager().get_kernel_spec(KERNEL)
    assert spec.language == "python" and "ipykernel" in " ".join(spec.argv), spec.argv
    cache = {}

    def run(name):
        if name not in cache:
            folder = tmp_path_factory.mktemp(name)
            book = nbformat.read(NOTEBOOKS / f"{name}.ipynb", as_version=4)
            book.cells.insert(0, nbformat.v4.new_code_cell(SHOW_WARNINGS))
            client = nbclient.NotebookClient(
                book, kernel_name=KERNEL, timeout=300, resources={"metadata": {"path": str(folder)}}
            )
            client.execute()
            body, _ = HTMLExporter().from_notebook_node(book)
            page = folder / f"{name}.html"
            page.write_text(body, encoding="utf-8")
            cache[name] = (book, page)
        return cache[name]

    return run


def _results(book):
    """The HTML of every result the notebook displays (ppp-pin's rich view)."""
    return [
        output["data"]["text/html"]
        for cell in book.cells
        for output in cell.get("outputs", [])
        if "ppp-pin-result" in output.get("data", {}).get("text/html", "")
    ]


@pytest.mark.parametrize("name", NAMES)
def test_notebook_runs_without_error_or_warning(name, executed):
    book, _ = executed(name)
    for cell in book.cells:
        for output in cell.get("outputs", []):
            assert output.output_type != "error", f"{name}: {output.get('evalue')}"
            if output.output_type == "stream":
                assert output.name == "stdout", f"{name}: stderr {output.text[:300]}"
                assert "warning" not in output.text.lower(), f"{name}: {output.text[:300]}"
            plain = output.get("data", {}).get("text/plain", "")
            assert "warning" not in plain.lower(), f"{name}: {plain[:300]}"
    results = _results(book)
    assert results, f"{name} shows no result"
    for text in results:
        lines = re.findall(r'<p class="ppp-pin-line">(.*?)</p>', text)
        assert lines and not [line for line in lines if line.startswith("warning:")], lines
        views = re.findall(r'<iframe class="ppp-pin-view"[^>]* srcdoc="([^"]*)"', text)
        assert len(views) == 1, f"{name}: a result without its 3D view: {lines}"
        assert len(views[0].encode()) <= display.MAX_VIEW_BYTES
        assert "meshcat-pane" in html.unescape(views[0])


@pytest.fixture(scope="module")
def browser():
    with chromium_context() as context:
        yield context


_VISUAL_VERTICES = """(path) => {
  let node = viewer.scene_tree;
  for (const name of path) { node = node.children[name]; if (node === undefined) return []; }
  return Object.values(node.children).map((child) => {
    let count = 0;
    child.object.traverse((o) => {
      if (o.isMesh && o.geometry && o.geometry.attributes.position) {
        count += o.geometry.attributes.position.count;
      }
    });
    return count;
  });
}"""


@pytest.mark.browser
@requires_chromium
@pytest.mark.parametrize("name", NAMES)
def test_notebook_html_draws_each_scene_and_scope_in_chromium(name, executed, browser):
    book, path = executed(name)
    expected = len(_results(book))
    local = LocalPage(browser)
    try:
        page = local.page
        page.goto(path.as_uri())
        scopes = page.query_selector_all("img.ppp-pin-scope")
        views = page.query_selector_all("iframe.ppp-pin-view")
        assert len(scopes) == len(views) == expected
        for image in scopes:
            image.scroll_into_view_if_needed()
            page.wait_for_function("(image) => image.complete", arg=image)
            width, height = image.evaluate("(image) => [image.naturalWidth, image.naturalHeight]")
            assert width > 300 and height > 200  # a decoded PNG, not a broken image
        for view in views:
            view.scroll_into_view_if_needed()
            frame = view.content_frame()
            frame.wait_for_function(
                "() => window.viewer !== undefined && viewer.animator.duration > 0"
            )
            frame.wait_for_function(
                f"() => ({_VISUAL_VERTICES})({VISUALS!r}).some((n) => n > 0)", timeout=20000
            )
            counts = frame.evaluate(_VISUAL_VERTICES, VISUALS)
            assert counts and min(counts) > 0, counts  # every link's geometry is drawn
            frame.wait_for_function("() => viewer.animator.time > 0.2")  # it plays by itself
        # nbconvert's own template asks for require.js and MathJax; the results need nothing.
        from nbconvert import HTMLExporter

        template = {HTMLExporter().require_js_url, HTMLExporter().mathjax_url}
        assert set(local.blocked) <= template, local.blocked
        assert local.errors == []
    finally:
        local.close()


def test_readme_lists_every_notebook_and_how_to_open_them():
    text = (NOTEBOOKS.parents[1] / "README.md").read_text(encoding="utf-8")
    for name in NAMES:
        assert f"`{name}.ipynb`" in text, name
    assert 'pip install ".[notebooks]"' in text and "jupyter lab examples/notebooks" in text
