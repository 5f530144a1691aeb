"""The meshcat server, started by voltarm as a child process that listens on one address.

meshcat's own server listens for the browser on every interface (tornado's ``listen(port)``),
although it prints ``127.0.0.1``. This module runs the same server with its web page bound to
one address (``127.0.0.1`` by default; what else may be asked is :func:`voltarm.listen.check_host`)
and its ZeroMQ command socket on ``127.0.0.1`` always. The child runs in its own process
group and session, asks the kernel to terminate it when its parent dies (``PR_SET_PDEATHSIG`` on
Linux, so a ``kill -9`` of ``voltarm play`` does not leave it orphaned), and is terminated by the
parent at exit and on SIGTERM.

Run as ``python -m voltarm.viz.server BIND PARENT_PID SHOWN``; it prints ``zmq_url=...`` and
``web_url=...``.
"""

from __future__ import annotations

import atexit
import contextlib
import ctypes
import os
import signal
import subprocess
import sys
from typing import Any

from voltarm.errors import VoltarmError
from voltarm.listen import LOOPBACK, check_host

_PR_SET_PDEATHSIG = 1


def _die_with_parent(parent: int) -> None:
    with contextlib.suppress(Exception):
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)
    if os.getppid() != parent:  # the parent died before the prctl
        sys.exit(0)


def serve(bind: str, shown: str) -> None:  # pragma: no cover - runs in the child
    """Run the meshcat server: its web page on ``bind`` (shown as ``shown`` in its URL), its
    command socket on 127.0.0.1."""
    import tornado.web
    from meshcat.servers import zmqserver

    listen = tornado.web.Application.listen

    def bound(self: Any, port: int, address: str = "", **kwargs: Any) -> Any:
        return listen(self, port, address=bind, **kwargs)

    tornado.web.Application.listen = bound  # type: ignore[method-assign,assignment]
    bridge = zmqserver.ZMQWebSocketBridge(host=LOOPBACK)
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url=http://{shown}:{bridge.fileserver_port}/static/", flush=True)
    with contextlib.suppress(KeyboardInterrupt):
        bridge.run()


class Server:
    """A meshcat server child process bound to ``host``."""

    def __init__(self, host: str = LOOPBACK, timeout: float = 20.0) -> None:
        spec = check_host(host)
        #: What to tell the user about where the page listens ("" on loopback).
        self.warning = spec.warning
        env = dict(os.environ)
        self.proc = subprocess.Popen(
            [sys.executable, "-u", "-m", "voltarm.viz.server", spec.bind, str(os.getpid()),
             spec.shown],
            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, env=env,
            start_new_session=True,  # its own process group: a Ctrl-C of ours is ours
        )  # fmt: skip
        atexit.register(self.close)
        _terminate_on_sigterm()
        _SERVERS.append(self)
        lines: dict[str, str] = {}
        assert self.proc.stdout is not None
        while len(lines) < 2:
            line = self.proc.stdout.readline().decode("utf-8", "replace").strip()
            if not line:
                self.close()
                raise VoltarmError(f"the meshcat server did not start (on {host!r})")
            key, _, value = line.partition("=")
            if key in ("zmq_url", "web_url"):
                lines[key] = value
        self.zmq_url, self.web_url = lines["zmq_url"], lines["web_url"]

    def close(self) -> None:
        """Terminate the server (and its process group)."""
        if self.proc.poll() is None:
            with contextlib.suppress(OSError):
                os.killpg(self.proc.pid, signal.SIGTERM)
            try:
                self.proc.wait(timeout=3)
            except subprocess.TimeoutExpired:
                with contextlib.suppress(OSError):
                    os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait()


_SERVERS: list[Server] = []
_HANDLER_SET = False


def _terminate_on_sigterm() -> None:
    """SIGTERM: close the servers, then act as Ctrl-C (the run keeps its finished ticks)."""
    global _HANDLER_SET
    if _HANDLER_SET:
        return
    previous = signal.getsignal(signal.SIGTERM)

    def handler(signum: int, frame: Any) -> None:
        for server in _SERVERS:
            server.close()
        if callable(previous):
            previous(signum, frame)
        raise KeyboardInterrupt

    with contextlib.suppress(ValueError):  # not the main thread
        signal.signal(signal.SIGTERM, handler)
        _HANDLER_SET = True


if __name__ == "__main__":  # pragma: no cover
    _die_with_parent(int(sys.argv[2]) if len(sys.argv) > 2 else os.getppid())
    serve(sys.argv[1] if len(sys.argv) > 1 else LOOPBACK,
          sys.argv[3] if len(sys.argv) > 3 else LOOPBACK)  # fmt: skip
