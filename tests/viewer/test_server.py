"""The viewer's server listens on loopback unless told otherwise, on a valid port whose URL answers.

These tests need meshcat but no browser: they read the server's listening
sockets with psutil and fetch the printed URL over HTTP.
"""

from __future__ import annotations

import socket
import urllib.request
from collections.abc import Iterator

import pytest

from ftrobot.arm.model import ArmModel
from ftrobot.cli import main
from ftrobot.exceptions import InvalidOptionError
from ftrobot.viewer import ArmViewer
from ftrobot.viewer.server import DEFAULT_HOST, MeshcatServer, check_host

psutil = pytest.importorskip("psutil")


def listening(pid: int) -> set[tuple[str, int]]:
    """(address, port) of every TCP socket process ``pid`` listens on."""
    conns = psutil.Process(pid).net_connections(kind="inet")
    return {(c.laddr.ip, c.laddr.port) for c in conns if c.status == psutil.CONN_LISTEN}


def answers(url: str) -> bool:
    """The URL serves meshcat's viewer page."""
    with urllib.request.urlopen(url, timeout=10) as reply:
        return bool(reply.status == 200 and b"MeshCat" in reply.read())


@pytest.fixture
def busy_port() -> Iterator[int]:
    """A port some other program listens on (127.0.0.1)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        yield s.getsockname()[1]


def test_every_socket_is_on_loopback_by_default(robot1: ArmModel) -> None:
    with ArmViewer(robot1) as v:
        sockets = listening(v._session.server.proc.pid)
        assert {ip for ip, _ in sockets} == {DEFAULT_HOST} == {"127.0.0.1"}
        ports = {port for _, port in sockets}
        zmq_port = int(v._session.server.zmq_url.rsplit(":", 1)[1])
        assert ports == {v.port, zmq_port}  # the web page and zmq, nothing else
        assert v.url() == f"http://127.0.0.1:{v.port}/static/" and answers(v.url())


def test_a_busy_port_moves_to_a_free_one_that_answers(busy_port: int) -> None:
    server = MeshcatServer(busy_port)
    try:
        assert server.port != busy_port and 1 <= server.port <= 65535
        assert (DEFAULT_HOST, server.port) in listening(server.proc.pid)
        assert server.web_url == f"http://127.0.0.1:{server.port}/static/"
        assert answers(server.web_url)
    finally:
        server.stop()


def test_busy_last_port_moves_to_a_valid_one(robot1: ArmModel) -> None:
    """65535 busy: the next port would be 65536, so the system picks a free one."""
    with socket.socket() as s:
        try:
            s.bind(("127.0.0.1", 65535))
        except OSError:
            pytest.skip("port 65535 is in use by another program")
        s.listen()
        with ArmViewer(robot1, port=65535) as v:
            assert 1 <= v.port < 65535
            assert v.port_notice == f"port 65535 is in use; serving on port {v.port}"
            assert {ip for ip, _ in listening(v._session.server.proc.pid)} == {"127.0.0.1"}
            assert v.url() == f"http://127.0.0.1:{v.port}/static/" and answers(v.url())


def test_host_moves_the_page_and_keeps_zmq_on_loopback() -> None:
    """127.0.0.2 is another loopback address on Linux: a host that is not the default."""
    server = MeshcatServer(7000, host="127.0.0.2")
    try:
        sockets = listening(server.proc.pid)
        assert ("127.0.0.2", server.port) in sockets
        assert {ip for ip, port in sockets if port != server.port} == {"127.0.0.1"}  # zmq
        assert server.web_url == f"http://127.0.0.2:{server.port}/static/"
        assert answers(server.web_url)
    finally:
        server.stop()


def test_ipv6_loopback_host() -> None:
    if not socket.has_ipv6:
        pytest.skip("no IPv6")
    try:
        with socket.socket(socket.AF_INET6) as s:
            s.bind(("::1", 0))
    except OSError:
        pytest.skip("no IPv6 loopback")
    assert check_host("[::1]") == "::1"
    server = MeshcatServer(7000, host="::1")
    try:
        assert {ip for ip, port in listening(server.proc.pid) if port == server.port} == {"::1"}
        assert server.web_url == f"http://[::1]:{server.port}/static/"
        assert answers(server.web_url)
    finally:
        server.stop()


@pytest.mark.parametrize("host", ["", "a b", "no-such-host.invalid", "http://x/"])
def test_check_host_refuses_what_is_no_address(host: str) -> None:
    with pytest.raises(InvalidOptionError, match="--host"):
        check_host(host)
    assert check_host(None) == "127.0.0.1"


def test_a_host_of_another_machine_is_one_error() -> None:
    """192.0.2.1 (TEST-NET-1, RFC 5737) is no address of this machine."""
    with pytest.raises(InvalidOptionError, match=r"cannot serve the viewer on --host 192\.0\.2\.1"):
        MeshcatServer(7000, host="192.0.2.1")


@pytest.mark.parametrize(
    "argv",
    [
        ["view", "robot1", "--host", "192.0.2.1", "--no-serve"],
        ["view", "robot1", "--host", "", "--no-serve"],
        ["view", "robot1", "--port", "65536", "--no-serve"],
        ["view", "robot1", "--port", "0", "--no-serve"],
        ["view", "robot1", "--port", "7e3.5", "--no-serve"],
    ],
)
def test_cli_bad_host_or_port_is_one_line(
    argv: list[str], capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("ftrobot") and err.count("\n") == 1, err


def test_cli_prints_the_url_on_the_host(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["view", "robot1", "--host", "127.0.0.2", "--no-serve"]) == 0
    assert "meshcat viewer: http://127.0.0.2:" in capsys.readouterr().out
