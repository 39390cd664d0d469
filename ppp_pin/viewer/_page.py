"""Standalone meshcat pages: the scene and its animation baked into HTML that plays offline.

meshcat's own ``static_html()`` asks a running server for its scene. Here a
:class:`RecordingWindow` takes the place of the server connection: it keeps the scene in
memory with the server's rules (a new object replaces a node's object and properties, a
delete drops a subtree), so a page is written without any socket. The page inlines
meshcat's JavaScript bundle (three.js included, about 0.85 MB) once, followed by one
``<div>`` and ``<script>`` per scene; :func:`meshcat_script` and :func:`scene_fragment` let a
report put several scenes on one page with a single copy of the bundle.
"""

from __future__ import annotations

import base64
import html
import json
import re
from pathlib import Path
from typing import Any

from ppp_pin.viewer import _meshcat

__all__ = ["RecordingWindow", "meshcat_script", "page", "scene_fragment"]

_ELEMENT_ID = re.compile(r"^[A-Za-z][A-Za-z0-9_-]*$")

# Decodes the base64 msgpack commands and hands them to the viewer, then registers it as
# window.ppp_pin_viewers[element id].
_SCENE_SCRIPT = """<script>
(function () {{
  var element = document.getElementById({element_id});
  var viewer = new MeshCat.Viewer(element);
  var commands = {commands};
  for (var i = 0; i < commands.length; i++) {{
    var text = atob(commands[i]);
    var bytes = new Uint8Array(text.length);
    for (var j = 0; j < text.length; j++) {{ bytes[j] = text.charCodeAt(j); }}
    viewer.handle_command_bytearray(bytes);
  }}
  window.ppp_pin_viewers = window.ppp_pin_viewers || {{}};
  window.ppp_pin_viewers[{element_id}] = viewer;
}})();
</script>"""

_PAGE = """<!DOCTYPE html>
<html>
<head>
<meta charset="utf-8">
<title>{title}</title>
<style>
body {{ margin: 0; }}
#{element_id} {{ width: 100vw; height: 100vh; overflow: hidden; }}
#ppp-pin-caption {{ position: absolute; left: 10px; bottom: 10px; font: 14px sans-serif;
  color: #222; background: rgba(255, 255, 255, 0.7); padding: 4px 8px; }}
</style>
</head>
<body>
{script}
{fragment}
<div id="ppp-pin-caption">{caption}</div>
<script>var viewer = window.ppp_pin_viewers[{element_js}];</script>
</body>
</html>
"""


class RecordingWindow:
    """A stand-in for meshcat's server connection that keeps the scene in memory.

    Give it to ``meshcat.Visualizer(window=RecordingWindow())``; :meth:`commands` returns the
    scene as the msgpack commands a browser replays, in the order meshcat's server would
    replay them to a new browser (per node: object, properties, transform, animation).
    """

    def __init__(self) -> None:
        _meshcat.load()
        from meshcat.servers.tree import SceneTree

        self.tree = SceneTree()
        self.web_url = ""

    def send(self, command: Any) -> None:
        """Record one meshcat command (``SetObject``, ``SetTransform``, ...)."""
        import umsgpack
        from meshcat.servers.tree import SceneTree, find_node

        data = command.lower()
        kind = data["type"]
        path = [entry for entry in data["path"].split("/") if entry]
        packed = umsgpack.packb(data)
        if kind == "delete":
            if path:
                find_node(self.tree, path[:-1]).pop(path[-1], None)
            else:
                self.tree = SceneTree()
            return
        node = find_node(self.tree, path)
        if kind == "set_object":
            node.object = packed
            node.properties = []
        elif kind == "set_transform":
            node.transform = packed
        elif kind == "set_property":
            node.properties.append(packed)
        elif kind == "set_animation":
            node.animation = packed
        else:
            raise ValueError(f"a page cannot hold the meshcat command {kind!r}")

    def commands(self) -> list[bytes]:
        """The recorded scene as msgpack command bytes."""
        from meshcat.servers.tree import walk

        out: list[bytes] = []
        for node in walk(self.tree):
            if node.object is not None:
                out.append(node.object)
            out.extend(node.properties)
            if node.transform is not None:
                out.append(node.transform)
            if node.animation is not None:
                out.append(node.animation)
        return out

    def close(self) -> None:
        """Nothing to release (meshcat's ``Visualizer.close`` calls this)."""


def meshcat_script() -> str:
    """``<script>`` holding meshcat's viewer bundle (three.js included); once per page."""
    _meshcat.load()
    from meshcat.servers.zmqserver import VIEWER_ROOT

    bundle = (Path(VIEWER_ROOT) / "main.min.js").read_text(encoding="utf-8")
    if "</script" in bundle.lower():  # would end the inline script early
        raise RuntimeError("meshcat's bundle cannot be inlined: it contains '</script'")
    return f"<script>\n{bundle}\n</script>"


def scene_fragment(commands: list[bytes], element_id: str, style: str = "") -> str:
    """A ``<div>`` and the ``<script>`` that draws the recorded scene in it.

    Needs :func:`meshcat_script` earlier on the page. The viewer is then
    ``window.ppp_pin_viewers[element_id]``. Browsers keep about 16 WebGL contexts per page,
    so a page should not hold many more scenes than that.
    """
    if not _ELEMENT_ID.match(element_id):
        raise ValueError(
            f"element_id must start with a letter and hold letters, digits, '-' or '_', "
            f"got {element_id!r}"
        )
    encoded = [base64.b64encode(command).decode("ascii") for command in commands]
    style_attribute = f' style="{html.escape(style)}"' if style else ""
    script = _SCENE_SCRIPT.format(
        element_id=json.dumps(element_id), commands=json.dumps(encoded, separators=(",", ":"))
    )
    return f'<div id="{element_id}"{style_attribute}></div>\n{script}'


def page(commands: list[bytes], title: str, caption: str = "") -> str:
    """A complete standalone page: the bundle and one full-window scene."""
    element_id = "meshcat-pane"
    return _PAGE.format(
        title=html.escape(title),
        element_id=element_id,
        element_js=json.dumps(element_id),
        script=meshcat_script(),
        fragment=scene_fragment(commands, element_id),
        caption=html.escape(caption),
    )
