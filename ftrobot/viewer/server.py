"""meshcat's zmq/web server in a subprocess, and a visualizer connected to it.

The server is meshcat-python's ``ZMQWebSocketBridge`` with its bundled
viewer (no internet needed). Every socket it opens listens on loopback
(127.0.0.1) unless a host is given: the zmq port the visualizer talks to is
always on 127.0.0.1, and the web page (and its websocket) on the host, by
default 127.0.0.1 too. meshcat's own bridge starts its web server on every
address, so the subprocess replaces the bridge's ``listen`` with one that
binds the host.

A busy web port moves to the next free one, never past 65535; when
:data:`PORT_TRIES` ports in a row are busy, the system picks a free one. The
server prints the URL that works. It exits when its parent dies, so a killed
viewer leaves no server behind. meshcat is imported by the server process
and, here, only when a :class:`MeshcatSession` is made.
"""

from __future__ import annotations

import contextlib
import io
import queue
import socket
import subprocess
import sys
import threading
import time
import warnings
import weakref
from typing import Any

from ftrobot.exceptions import InvalidOptionError, ViewerError

#: Web port meshcat tries first (it moves up to the next free one).
DEFAULT_PORT = 7000

#: Address the web page listens on unless the user gives another: this machine only.
DEFAULT_HOST = "127.0.0.1"

#: Busy web ports tried in a row (up to 65535) before the system picks a free one.
PORT_TRIES = 100

# meshcat's bridge with its web server bound to the host (argv[2]) instead of
# every address, the first free web port from argv[1] (argv[3] ports in a row,
# never past 65535, then one the system picks), and the URL of that port. It
# prints "error=..." and exits 2 when the host cannot be listened on. It exits
# when its parent dies.
_SERVER_CODE = r"""
import errno, os, sys, threading, time
import tornado.httpserver, tornado.netutil
import meshcat.servers.zmqserver as z

first, host, tries = int(sys.argv[1]), sys.argv[2], int(sys.argv[3])
parent = os.getppid()
def watch():
    while os.getppid() == parent:
        time.sleep(1.0)
    os._exit(0)
threading.Thread(target=watch, daemon=True).start()

BUSY = (errno.EADDRINUSE, errno.EACCES)

def bind_web(first):
    for port in [*range(first, min(first + tries, 65536)), 0]:
        try:
            return tornado.netutil.bind_sockets(port, address=host)
        except OSError as e:
            if e.errno not in BUSY or port == 0:
                raise

class Bridge(z.ZMQWebSocketBridge):
    def make_app(self):
        app = super().make_app()
        def listen(port, **kwargs):
            sockets = bind_web(port)
            server = tornado.httpserver.HTTPServer(app, **kwargs)
            server.add_sockets(sockets)
            self.web_port = sockets[0].getsockname()[1]
            return server
        app.listen = listen
        return app

try:
    bridge = Bridge(host="127.0.0.1", port=first)
except OSError as e:
    busy = e.errno in BUSY
    print(f"error={'busy' if busy else 'host'}:{e.strerror or e}", flush=True)
    sys.exit(2)
shown = {"0.0.0.0": "127.0.0.1", "::": "::1"}.get(host, host)
shown = f"[{shown}]" if ":" in shown else shown
bridge.fileserver_port = bridge.web_port
bridge.web_url = f"http://{shown}:{bridge.web_port}/static/"
print("zmq_url=" + bridge.zmq_url, flush=True)
print(f"web_port={bridge.web_port}", flush=True)
print("web_url=" + bridge.web_url, flush=True)
try:
    bridge.run()
except KeyboardInterrupt:
    pass
"""


class MeshcatServer:
    """meshcat's zmq/web server in a subprocess, from a chosen first web port.

    Args:
        port: First web port to try; a busy one moves to the next free one.
        host: Address the web page listens on (see :func:`check_host`); zmq
            listens on 127.0.0.1 whatever it is.
        timeout: Give up when the server has not printed its URLs after this long [s].

    Attributes:
        proc: The server process.
        log: Lines the server has printed so far.
        host: The web page's listening address.
        zmq_url: Address the visualizer connects to.
        web_url: Address of the viewer page (on 127.0.0.1 when the host is 0.0.0.0).
        port: The web port actually used.

    Raises:
        InvalidOptionError: ``host`` is not an address of this machine.
        ViewerError: The server exited or did not start within ``timeout``.
    """

    def __init__(self, port: int, host: str = DEFAULT_HOST, timeout: float = 20.0) -> None:
        self.host = host
        cmd = [sys.executable, "-u", "-c", _SERVER_CODE, str(port), host, str(PORT_TRIES)]
        self.proc = subprocess.Popen(
            cmd,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
        self.log: list[str] = []
        self._lines: queue.Queue[str | None] = queue.Queue()
        # A thread reads the output (so the server never blocks on a full pipe).
        threading.Thread(target=self._read, daemon=True).start()
        found: dict[str, str] = {}
        deadline = time.monotonic() + timeout
        while "web_url" not in found:
            try:
                line = self._lines.get(timeout=max(deadline - time.monotonic(), 0.0))
            except queue.Empty:
                self.stop()
                raise ViewerError(f"meshcat server did not start within {timeout:.0f} s") from None
            if line is None:
                self.stop()
                last = self.log[-1] if self.log else "no output"
                raise ViewerError(f"meshcat server exited: {last}")
            key, sep, value = line.partition("=")
            if sep and key == "error":
                self.stop()
                kind, _, reason = value.partition(":")
                if kind == "host":
                    raise InvalidOptionError(
                        f"cannot serve the viewer on --host {host}: {reason}; give an address "
                        "of this machine, such as 127.0.0.1 (the default) or 0.0.0.0"
                    )
                raise ViewerError(f"no free port for the viewer on {host}: {reason}")
            if sep and key in ("zmq_url", "web_port", "web_url"):
                found[key] = value
        self.zmq_url, self.web_url = found["zmq_url"], found["web_url"]
        self.port = int(found["web_port"])

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for raw in self.proc.stdout:
            line = raw.decode(errors="replace").rstrip()
            self.log.append(line)
            self._lines.put(line)
        self._lines.put(None)

    def stop(self) -> None:
        """Stop the server (see :func:`stop_process`)."""
        stop_process(self.proc)


def stop_process(proc: subprocess.Popen[bytes]) -> None:
    """Terminate ``proc`` if it still runs; kill it when it ignores that for 5 s."""
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def check_port(port: int | None) -> int:
    """The first web port to try: ``port``, or :data:`DEFAULT_PORT` for ``None``.

    Raises:
        InvalidOptionError: ``port`` is not in 1..65535.
    """
    first = DEFAULT_PORT if port is None else int(port)
    if not 1 <= first <= 65535:
        raise InvalidOptionError(f"port must be in 1..65535, got {port}")
    return first


def check_host(host: str | None) -> str:
    """The address the web page listens on: ``host``, or :data:`DEFAULT_HOST` for ``None``.

    ``[::1]`` is taken as ``::1``; ``0.0.0.0`` (or ``::``) listens on every
    interface, which lets anyone on the network open the page.

    Raises:
        InvalidOptionError: Empty, or neither an address nor a host name that resolves.
    """
    if host is None:
        return DEFAULT_HOST
    text = host.strip()
    if text.startswith("[") and text.endswith("]"):
        text = text[1:-1]
    if not text or any(c.isspace() or c in "/[]" for c in text):
        raise InvalidOptionError(
            f"--host must be an address such as 127.0.0.1 or a host name; got {host!r}"
        )
    try:
        socket.getaddrinfo(text, None, type=socket.SOCK_STREAM, flags=socket.AI_PASSIVE)
    except (OSError, UnicodeError) as e:
        raise InvalidOptionError(
            f"--host {host!r} is neither an address nor a known host name ({e}); "
            "give an address of this machine, such as 127.0.0.1 (the default) or 0.0.0.0"
        ) from e
    return text


def connection_errors() -> tuple[type[Exception], ...]:
    """Exceptions meaning a visualizer cannot talk to the server (zmq's among them)."""
    import zmq

    return (zmq.ZMQError, OSError, RuntimeError, ValueError)


def connection_error(e: Exception) -> ViewerError:
    """The :class:`ViewerError` for one of :func:`connection_errors`."""
    return ViewerError(f"cannot talk to the meshcat server: {e}")


class MeshcatSession:
    """A :class:`MeshcatServer` and a ``meshcat.Visualizer`` connected to it.

    Args:
        first: First web port to try (see :func:`check_port`); a busy one
            moves to the next free one, and :attr:`port_notice` says so.
        host: Address the web page listens on (see :func:`check_host`).

    Attributes:
        server: The server.
        vis: The connected ``meshcat.Visualizer`` (``None`` once closed).
        port: The web port actually used.
        port_notice: One line when the port moved, else ``None``.

    Raises:
        InvalidOptionError: ``host`` is not an address of this machine.
        ViewerError: The server did not start, or the visualizer cannot reach it.
    """

    def __init__(self, first: int, host: str = DEFAULT_HOST) -> None:
        with warnings.catch_warnings():  # meshcat imports zmq.eventloop.ioloop (deprecated)
            warnings.simplefilter("ignore", DeprecationWarning)
            import meshcat
            import meshcat.visualizer

        self.vis: Any = None
        self.server = MeshcatServer(first, host)
        self._finalizer = weakref.finalize(self, stop_process, self.server.proc)
        self.port = self.server.port
        self.port_notice = (
            None if self.port == first else f"port {first} is in use; serving on port {self.port}"
        )
        try:
            with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints the URL
                window = meshcat.visualizer.ViewerWindow(
                    zmq_url=self.server.zmq_url, start_server=False, server_args=[]
                )
            self.vis = meshcat.Visualizer(window=window)
        except connection_errors() as e:
            self.close()
            raise connection_error(e) from e

    def close(self) -> None:
        """Close the connection and stop the server (idempotent)."""
        if self.vis is not None:
            self.vis.window.zmq_socket.close(linger=0)
            self.vis = None
        self._finalizer()
