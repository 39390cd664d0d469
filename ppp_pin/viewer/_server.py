"""A meshcat server that listens on loopback only, run in a thread of the calling process.

meshcat 0.3.2's own server (``meshcat.servers.zmqserver``, started by ``meshcat.Visualizer()``)
binds its ZeroMQ socket to 127.0.0.1 but its web server to every interface (0.0.0.0:7000),
and it runs as a separate process that outlives a crash of its parent. This server reuses
meshcat's bridge (its ZeroMQ command handling and scene replay for new browsers) with these
changes:

- the web socket is bound to 127.0.0.1 before the bridge starts (the first free port from
  ``port`` on), and every HTTP or WebSocket request whose ``Host`` header is not
  ``127.0.0.1:PORT`` or ``localhost:PORT`` is answered 403 (a page of another site that a DNS
  rebinding points at 127.0.0.1 cannot read the scene);
- the ZeroMQ socket is an ``ipc://`` socket in a new private folder (mode 0700): no TCP port,
  and only this user's processes can reach it (this process is the only one told its path);
- it runs in a daemon thread of this process, so it can never be left behind:
  :meth:`LoopbackServer.close` (or leaving the ``with`` block) stops it, closes both sockets
  and removes the private folder.
"""

from __future__ import annotations

import asyncio
import errno
import shutil
import socket
import tempfile
import threading
from pathlib import Path
from typing import Any

from ppp_pin.errors import ViewerError
from ppp_pin.viewer import _meshcat

__all__ = ["LOOPBACK", "LoopbackServer"]

LOOPBACK = "127.0.0.1"
PORT_ATTEMPTS = 100
START_TIMEOUT = 10.0  # [s] for the server thread to bind its sockets


def _bind_loopback(first_port: int) -> tuple[list[socket.socket], int]:
    """A listening socket on 127.0.0.1 at the first free port in ``first_port``..+99 (the
    sockets tried and refused are closed, unlike tornado's ``bind_sockets``)."""
    for port in range(first_port, min(first_port + PORT_ATTEMPTS, 65536)):
        listener = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        try:
            listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            listener.bind((LOOPBACK, port))
            listener.listen(128)
            listener.setblocking(False)
        except OSError as exc:
            listener.close()
            if exc.errno not in (errno.EADDRINUSE, errno.EACCES):
                raise
            continue
        return [listener], port
    raise ViewerError(
        f"no free port on {LOOPBACK} in {first_port}..{first_port + PORT_ATTEMPTS - 1}"
    )


def _bridge_class() -> type:
    """meshcat's ZMQ/websocket bridge, serving on pre-bound loopback sockets."""
    import tornado.httpserver
    import tornado.web

    _meshcat.load()
    from meshcat.servers import zmqserver

    def check_host(handler: tornado.web.RequestHandler, port: int) -> None:
        if handler.request.host not in (f"{LOOPBACK}:{port}", f"localhost:{port}"):
            raise tornado.web.HTTPError(403, f"Host {handler.request.host!r} is not served")

    class LoopbackStaticHandler(zmqserver.StaticFileHandlerNoCache):
        """meshcat's page, only to requests addressed to this server."""

        def initialize(self, port: int, **kwargs: Any) -> None:
            self.port = port
            super().initialize(**kwargs)

        def prepare(self) -> None:
            check_host(self, self.port)

    class QuietWebSocketHandler(zmqserver.WebSocketHandler):
        """meshcat's handler, only to requests addressed to this server, without its print on
        every browser connection."""

        def initialize(self, port: int) -> None:
            self.port = port

        def prepare(self) -> None:
            check_host(self, self.port)

        def open(self) -> None:
            self.bridge.websocket_pool.add(self)
            self.bridge.send_scene(self)

        def on_close(self) -> None:
            self.bridge.websocket_pool.discard(self)

    class LoopbackApplication(tornado.web.Application):
        """An application whose ``listen`` serves the sockets it was given."""

        def __init__(self, handlers: list[Any], sockets: list[Any]) -> None:
            super().__init__(handlers)
            self.sockets = sockets
            self.http_server: tornado.httpserver.HTTPServer | None = None

        def listen(self, port: int, *args: Any, **kwargs: Any) -> Any:
            self.http_server = tornado.httpserver.HTTPServer(self)
            self.http_server.add_sockets(self.sockets)
            return self.http_server

    class LoopbackBridge(zmqserver.ZMQWebSocketBridge):
        def __init__(self, sockets: list[Any], port: int, private: Path) -> None:
            self._sockets = sockets
            self._port = port
            super().__init__(zmq_url=f"ipc://{private / 'zmq'}", host=LOOPBACK, port=port)

        def make_app(self) -> LoopbackApplication:
            handlers = [
                (
                    r"/static/(.*)",
                    LoopbackStaticHandler,
                    {
                        "path": zmqserver.VIEWER_ROOT,
                        "default_filename": zmqserver.VIEWER_HTML,
                        "port": self._port,
                    },
                ),
                (r"/", QuietWebSocketHandler, {"bridge": self, "port": self._port}),
            ]
            return LoopbackApplication(handlers, self._sockets)

    return LoopbackBridge


class LoopbackServer:
    """meshcat's web and ZeroMQ server on 127.0.0.1, in a thread; a context manager.

    Args:
        port: first web port to try [-]; the next ones are tried while they are taken.

    Attributes:
        port: the web port actually used.
        web_url: ``http://127.0.0.1:PORT/static/``, the page to open in a browser.
        zmq_url: ``ipc:///PRIVATE/zmq``, where :class:`meshcat.Visualizer` sends commands.

    Raises:
        ViewerError: no free port, or the server could not start.
    """

    def __init__(self, port: int = 7000) -> None:
        if isinstance(port, bool) or not isinstance(port, int) or not 1 <= port <= 65535:
            raise ViewerError(f"port must be an integer in 1..65535, got {port!r}")
        self._first_port = port
        self._ready = threading.Event()
        self._failure: BaseException | None = None
        self._bridge: Any = None
        self._sockets: list[socket.socket] = []
        self._private = Path(tempfile.mkdtemp(prefix="ppp-pin-meshcat-"))  # mode 0700
        self._loop: asyncio.AbstractEventLoop | None = None
        self._thread = threading.Thread(target=self._serve, name="ppp-pin-meshcat", daemon=True)
        self._thread.start()
        if not self._ready.wait(START_TIMEOUT):
            raise ViewerError(f"the meshcat server did not start within {START_TIMEOUT} s")
        if self._failure is not None:
            self._thread.join()
            shutil.rmtree(self._private, ignore_errors=True)
            if isinstance(self._failure, ViewerError):
                raise self._failure
            raise ViewerError(f"the meshcat server failed to start: {self._failure}")
        self.port: int = self._bridge.fileserver_port
        self.web_url: str = self._bridge.web_url
        self.zmq_url: str = self._bridge.zmq_url

    def _serve(self) -> None:
        loop = asyncio.new_event_loop()
        asyncio.set_event_loop(loop)
        self._loop = loop
        try:
            self._sockets, port = _bind_loopback(self._first_port)
            self._bridge = _bridge_class()(self._sockets, port, self._private)
        except BaseException as exc:  # reported to the constructor's thread
            self._failure = exc
            for listener in self._sockets:
                listener.close()
            self._ready.set()
            loop.close()
            return
        self._ready.set()
        try:
            loop.run_forever()
        finally:
            self._release()

    def _release(self) -> None:
        bridge = self._bridge
        http_server = bridge.app.http_server
        if http_server is not None:
            http_server.stop()
        for websocket in list(bridge.websocket_pool):
            websocket.close()
        bridge.zmq_stream.close(linger=0)
        for listener in self._sockets:
            listener.close()
        bridge.ioloop.close(all_fds=False)  # closes the asyncio loop too
        shutil.rmtree(self._private, ignore_errors=True)

    @property
    def browsers(self) -> int:
        """How many browser pages are connected now."""
        return 0 if self._bridge is None else len(self._bridge.websocket_pool)

    @property
    def running(self) -> bool:
        """Whether the server thread is alive."""
        return self._thread.is_alive()

    def close(self) -> None:
        """Stop the server and release its ports (idempotent)."""
        if self._loop is not None and self._thread.is_alive():
            self._loop.call_soon_threadsafe(self._loop.stop)
        self._thread.join()

    def __enter__(self) -> LoopbackServer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
