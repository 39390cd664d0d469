"""A meshcat server that listens on loopback only, run in a thread of the calling process.

meshcat 0.3.2's own server (``meshcat.servers.zmqserver``, started by ``meshcat.Visualizer()``)
binds its ZeroMQ socket to 127.0.0.1 but its web server to every interface (0.0.0.0:7000),
and it runs as a separate process that outlives a crash of its parent. This server reuses
meshcat's bridge (its ZeroMQ command handling and scene replay for new browsers) with two
changes: the web sockets are bound to 127.0.0.1 before the bridge starts (the first free port
from ``port`` on), and it runs in a daemon thread of this process, so it can never be left
behind: :meth:`LoopbackServer.close` (or leaving the ``with`` block) stops it and releases
both ports.
"""

from __future__ import annotations

import asyncio
import contextlib
import errno
import io
import threading
from typing import Any

from ppp_pin.errors import ViewerError
from ppp_pin.viewer import _meshcat

__all__ = ["LOOPBACK", "LoopbackServer"]

LOOPBACK = "127.0.0.1"
PORT_ATTEMPTS = 100
START_TIMEOUT = 10.0  # [s] for the server thread to bind its sockets


def _bind_loopback(first_port: int) -> tuple[list[Any], int]:
    """Listening sockets on 127.0.0.1 at the first free port in ``first_port``..+99."""
    from tornado.netutil import bind_sockets

    for port in range(first_port, first_port + PORT_ATTEMPTS):
        try:
            return bind_sockets(port, address=LOOPBACK), port
        except OSError as exc:
            if exc.errno not in (errno.EADDRINUSE, errno.EACCES):
                raise
    raise ViewerError(
        f"no free port on {LOOPBACK} in {first_port}..{first_port + PORT_ATTEMPTS - 1}"
    )


def _bridge_class() -> type:
    """meshcat's ZMQ/websocket bridge, serving on pre-bound loopback sockets."""
    import tornado.httpserver
    import tornado.web

    _meshcat.load()
    from meshcat.servers import zmqserver

    class QuietWebSocketHandler(zmqserver.WebSocketHandler):
        """meshcat's handler without its print on every browser connection."""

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
        def __init__(self, sockets: list[Any], port: int) -> None:
            self._sockets = sockets
            super().__init__(host=LOOPBACK, port=port)

        def make_app(self) -> LoopbackApplication:
            handlers = [
                (
                    r"/static/(.*)",
                    zmqserver.StaticFileHandlerNoCache,
                    {"path": zmqserver.VIEWER_ROOT, "default_filename": zmqserver.VIEWER_HTML},
                ),
                (r"/", QuietWebSocketHandler, {"bridge": self}),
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
        zmq_url: ``tcp://127.0.0.1:ZPORT``, where :class:`meshcat.Visualizer` sends commands.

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
        self._loop: asyncio.AbstractEventLoop | None = None
        self._thread = threading.Thread(target=self._serve, name="ppp-pin-meshcat", daemon=True)
        self._thread.start()
        if not self._ready.wait(START_TIMEOUT):
            raise ViewerError(f"the meshcat server did not start within {START_TIMEOUT} s")
        if self._failure is not None:
            self._thread.join()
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
            sockets, port = _bind_loopback(self._first_port)
            # meshcat prints "Port: 6000 in use, trying another..." while it looks for a
            # free ZeroMQ port; that is not the user's business.
            with contextlib.redirect_stderr(io.StringIO()):
                self._bridge = _bridge_class()(sockets, port)
        except BaseException as exc:  # reported to the constructor's thread
            self._failure = exc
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
        bridge.ioloop.close(all_fds=False)  # closes the asyncio loop too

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
