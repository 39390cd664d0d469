"""The live viewer's server answers only requests addressed to it, on sockets only its user
reaches (ppp_pin.viewer._server)."""

from __future__ import annotations

import http.client
import os
import socket
import stat
from pathlib import Path

import pytest
import zmq

from ppp_pin import viewer


@pytest.fixture(scope="module")
def server():
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    with viewer.LoopbackServer(port) as running:
        yield running


def _get(port: int, host: str, path: str = "/static/", upgrade: bool = False) -> int:
    connection = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
    try:
        connection.putrequest("GET", path, skip_host=True)
        connection.putheader("Host", host)
        if upgrade:
            for key, value in (
                ("Upgrade", "websocket"),
                ("Connection", "Upgrade"),
                ("Sec-WebSocket-Key", "dGhlIHNhbXBsZSBub25jZQ=="),
                ("Sec-WebSocket-Version", "13"),
            ):
                connection.putheader(key, value)
        connection.endheaders()
        response = connection.getresponse()
        response.read()
        return response.status
    finally:
        connection.close()


@pytest.mark.parametrize("host", ["127.0.0.1:{port}", "localhost:{port}"])
def test_requests_addressed_to_the_server_are_served(server, host):
    assert _get(server.port, host.format(port=server.port)) == 200
    assert _get(server.port, host.format(port=server.port), "/", upgrade=True) == 101


@pytest.mark.parametrize(
    "host",
    ["attacker.example:{port}", "attacker.example", "127.0.0.1", "127.0.0.1:{other}",
     "127.0.0.1.attacker.example:{port}", "[::1]:{port}"],
)
def test_requests_for_another_host_are_forbidden(server, host):
    """A DNS-rebound page of another site sends its own name as Host: no scene for it."""
    name = host.format(port=server.port, other=server.port + 1)
    assert _get(server.port, name) == 403
    assert _get(server.port, name, "/", upgrade=True) == 403


def test_the_command_socket_is_private_to_this_user(server):
    assert server.zmq_url.startswith("ipc://")
    path = Path(server.zmq_url.removeprefix("ipc://"))
    folder = path.parent.stat()
    assert stat.S_IMODE(folder.st_mode) == 0o700 and folder.st_uid == os.getuid()
    context = zmq.Context.instance()
    with context.socket(zmq.REQ) as client:  # this process is the one that knows the path
        client.setsockopt(zmq.LINGER, 0)
        client.setsockopt(zmq.RCVTIMEO, 10_000)
        client.connect(server.zmq_url)
        client.send_multipart([b"url"])
        assert client.recv().decode() == server.web_url
