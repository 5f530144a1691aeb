"""The meshcat server, started by voltarm as a child process that listens on one address.

meshcat's own server listens for the browser on every interface (tornado's ``listen(port)``),
although it prints ``127.0.0.1``. This module runs the same server bound to one address
(``127.0.0.1`` by default; ``0.0.0.0`` opens it deliberately). The child runs in its own process
group and session, asks the kernel to terminate it when its parent dies (``PR_SET_PDEATHSIG`` on
Linux, so a ``kill -9`` of ``voltarm play`` does not leave it orphaned), and is terminated by the
parent at exit and on SIGTERM.

Run as ``python -m voltarm.viz.server HOST``; it prints ``zmq_url=...`` and ``web_url=...``.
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

_PR_SET_PDEATHSIG = 1


def _die_with_parent(parent: int) -> None:
    with contextlib.suppress(Exception):
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)
    if os.getppid() != parent:  # the parent died before the prctl
        sys.exit(0)


def serve(host: str) -> None:  # pragma: no cover - runs in the child
    """Run the meshcat server bound to ``host``."""
    import tornado.web
    from meshcat.servers import zmqserver

    listen = tornado.web.Application.listen

    def bound(self: Any, port: int, address: str = "", **kwargs: Any) -> Any:
        return listen(self, port, address=host, **kwargs)

    tornado.web.Application.listen = bound  # type: ignore[method-assign,assignment]
    bridge = zmqserver.ZMQWebSocketBridge(host="127.0.0.1" if host == "0.0.0.0" else host)
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)
    with contextlib.suppress(KeyboardInterrupt):
        bridge.run()


class Server:
    """A meshcat server child process bound to ``host``."""

    def __init__(self, host: str = "127.0.0.1", timeout: float = 20.0) -> None:
        env = dict(os.environ)
        self.proc = subprocess.Popen(
            [sys.executable, "-u", "-m", "voltarm.viz.server", host, str(os.getpid())],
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
    serve(sys.argv[1] if len(sys.argv) > 1 else "127.0.0.1")
