"""Headless Chromium for the viewer tests: launching it, blocking the network, reading the scene.

Chromium is Debian's ``chromium`` package at /usr/bin/chromium, driven by Playwright
(Playwright's own browser download is not used). Every page gets a route that lets through
only file:, data:, blob: and http://127.0.0.1 requests and records the others, which it
aborts; a test then asserts that none was needed.
"""

from __future__ import annotations

import contextlib
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--enable-unsafe-swiftshader",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-dev-shm-usage",  # containers with a small /dev/shm
]
LOCAL_PREFIXES = ("file:", "data:", "blob:", "http://127.0.0.1:", "ws://127.0.0.1:")
VIEWPORT = {"width": 640, "height": 480}

requires_chromium = pytest.mark.skipif(
    not CHROMIUM.exists(),
    reason=f"headless Chromium not found at {CHROMIUM} (Debian package 'chromium'; "
    ".ci/run installs it)",
)


@contextlib.contextmanager
def chromium_context() -> Iterator[Any]:
    """A Playwright persistent context of /usr/bin/chromium with a fresh profile."""
    from playwright.sync_api import sync_playwright

    with tempfile.TemporaryDirectory(prefix="ppp-pin-chromium-") as profile, sync_playwright() as p:
        context = p.chromium.launch_persistent_context(
            profile,
            executable_path=str(CHROMIUM),
            headless=True,
            args=CHROMIUM_ARGS,
            viewport=VIEWPORT,
        )
        try:
            yield context
        finally:
            context.close()


class LocalPage:
    """A page whose non-local requests are aborted and recorded, with its JS errors."""

    def __init__(self, context: Any) -> None:
        self.page = context.new_page()
        self.blocked: list[str] = []
        self.errors: list[str] = []
        self.page.route("**/*", self._route)
        self.page.on("pageerror", lambda error: self.errors.append(str(error)))

    def _route(self, route: Any) -> None:
        url = route.request.url
        if url.startswith(LOCAL_PREFIXES):
            route.continue_()
        else:
            self.blocked.append(url)
            route.abort()

    def close(self) -> None:
        self.page.close()


# Node lookup without creating nodes (meshcat's scene_tree.find creates missing ones).
_LOOKUP = """
const lookup = (path) => {
  let node = viewer.scene_tree;
  for (const name of path) {
    node = node.children[name];
    if (node === undefined) return null;
  }
  return node;
};
"""

# Each node's matrix relative to the "meshcat" root (the base frame, z up), column-major.
_MATRICES = (
    "(paths) => {"
    + _LOOKUP
    + """
  const root = lookup(["meshcat"]).object;
  root.updateWorldMatrix(true, true);
  const inverse = root.matrixWorld.clone().invert();
  return paths.map((path) => {
    const node = lookup(path);
    if (node === null) return null;
    node.object.updateWorldMatrix(true, false);
    return Array.from(inverse.clone().multiply(node.object.matrixWorld).elements);
  });
}"""
)

# Number of mesh vertices under each node's "<object>" (0 while a mesh file still loads).
_VERTICES = (
    "(paths) => {"
    + _LOOKUP
    + """
  return paths.map((path) => {
    const node = lookup(path.concat(["<object>"]));
    if (node === null || node.object === undefined) return 0;
    let count = 0;
    node.object.traverse((o) => {
      if ((o.isMesh || o.isLine) && o.geometry && o.geometry.attributes.position) {
        count += o.geometry.attributes.position.count;
      }
    });
    return count;
  });
}"""
)


def node_matrices(page: Any, paths: list[list[str]]) -> list[np.ndarray | None]:
    """4x4 placement of each scene node in the base frame, or None where it is missing."""
    raw = page.evaluate(_MATRICES, paths)
    return [None if m is None else np.array(m).reshape(4, 4).T for m in raw]


def wait_for_vertices(page: Any, paths: list[list[str]], timeout_ms: float = 20000) -> list[int]:
    """Wait until every node draws geometry; return the vertex counts."""
    page.wait_for_function(
        f"(paths) => ({_VERTICES})(paths).every((n) => n > 0)", arg=paths, timeout=timeout_ms
    )
    return page.evaluate(_VERTICES, paths)


def render(page: Any) -> None:
    """Ask meshcat to redraw and wait two animation frames."""
    page.evaluate(
        "() => new Promise((done) => { viewer.set_dirty();"
        " requestAnimationFrame(() => requestAnimationFrame(done)); })"
    )


def screenshot(page: Any) -> np.ndarray:
    """The page as an (H, W, 3) uint8 array."""
    import io

    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(page.screenshot())).convert("RGB"))
