"""The meshcat web and ZeroMQ server, bound to one host and dying with the process that started it.

meshcat 0.3.2's own launcher (``meshcat.Visualizer()``) has two defects for a command-line tool:
its web server calls ``listen(port)`` without an address, so it listens on every interface
(anyone on the network can watch the scene and push commands through its websocket), and it
starts the server in a session of its own, so a hang-up or a hard kill of the parent leaves the
server running. This module runs meshcat's own server class with both fixed: the web server and
the ZeroMQ socket bind ``--host`` only, and the server exits when its parent does (Linux
``PR_SET_PDEATHSIG``, which also covers SIGKILL, plus a watchdog on the parent's pid).

It also serves pusupu's own page (:func:`pusupu.visualization.static_html.live_html`: the
legend, the arrow toggle and the playback of the standalone page) at :data:`PAGE_PATH`, read
from its standard input at start.

Run by :func:`start`; ``python -m pusupu.visualization.meshcat_server --host H [--port P]
--parent PID [--page]`` prints ``zmq_url=...``, ``web_url=...`` (and ``page_url=...``) and
serves until terminated.
"""

from __future__ import annotations

import argparse
import contextlib
import ctypes
import functools
import os
import signal
import subprocess
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from ..errors import PusupuError

#: Host the viewer binds unless told otherwise.
LOOPBACK = "127.0.0.1"

#: First port the web server tries (meshcat's); a busy port is skipped for the next one.
DEFAULT_PORT = 7000

#: Where the server serves pusupu's page.
PAGE_PATH = "/pusupu/"

#: Watchdog period on the parent's pid [ms].
WATCHDOG_MS = 250

_PR_SET_PDEATHSIG = 1


def _die_with_parent(parent: int) -> None:
    """Ask the kernel to send SIGTERM when the parent exits; quit if it already has."""
    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)
    if os.getppid() != parent:
        sys.exit(0)


def _serve(host: str, port: int, parent: int, page: bytes | None) -> None:
    import tornado.ioloop
    import tornado.web
    from meshcat.servers.zmqserver import DEFAULT_FILESERVER_PORT, ZMQWebSocketBridge

    bound: list[int] = []

    class Page(tornado.web.RequestHandler):
        def get(self) -> None:
            self.set_header("Content-Type", "text/html; charset=utf-8")
            self.set_header("Cache-Control", "no-store")
            self.write(page or b"")

    class Bridge(ZMQWebSocketBridge):
        def make_app(self) -> Any:
            app = super().make_app()
            if page is not None:
                app.add_handlers(r".*", [(PAGE_PATH, Page)])
            listen = functools.partial(app.listen, address=host)  # not every interface

            def listen_from(tried: int, **kwargs: Any) -> Any:
                # meshcat tries 7000, 7001, ... until one is free: try port, port + 1, ...
                actual = tried - DEFAULT_FILESERVER_PORT + port
                server = listen(actual, **kwargs)
                bound.append(actual)
                return server

            app.listen = listen_from
            return app

    bridge = Bridge(host=host)
    bridge.fileserver_port = bound[-1]
    bridge.web_url = f"http://{host}:{bound[-1]}/static/"
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)
    if page is not None:
        print(f"page_url={bridge.web_url.rsplit('/static/', 1)[0]}{PAGE_PATH}", flush=True)
    # Nobody reads our output from here on: keep a full pipe from ever blocking the server.
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)
    os.dup2(devnull, 2)

    def stop(*_: object) -> None:
        bridge.ioloop.add_callback_from_signal(bridge.ioloop.stop)

    def watchdog() -> None:
        if os.getppid() != parent:
            bridge.ioloop.stop()

    for sig in (signal.SIGTERM, signal.SIGINT, signal.SIGHUP):
        signal.signal(sig, stop)
    tornado.ioloop.PeriodicCallback(watchdog, WATCHDOG_MS).start()
    bridge.run()


def main(argv: Sequence[str] | None = None) -> None:
    """Entry point of the server process."""
    parser = argparse.ArgumentParser(description="pusupu's meshcat server")
    parser.add_argument("--host", default=LOOPBACK)
    parser.add_argument("--port", type=int, default=DEFAULT_PORT, help="first port tried")
    parser.add_argument("--parent", type=int, required=True)
    parser.add_argument("--page", action="store_true", help="serve the page read from stdin")
    args = parser.parse_args(argv)
    page = sys.stdin.buffer.read() if args.page else None
    _die_with_parent(args.parent)
    _serve(args.host, args.port, args.parent, page)


@dataclass(frozen=True, eq=False)
class ServerProcess:
    """A started server.

    Attributes:
        process: The server process.
        zmq_url: Its ZeroMQ command socket (tcp://HOST:PORT).
        web_url: meshcat's own viewer page (http://HOST:PORT/static/).
        page_url: pusupu's page (http://HOST:PORT/pusupu/), or ``""`` when none was given.
    """

    process: subprocess.Popen
    zmq_url: str
    web_url: str
    page_url: str = ""


def _read_urls(proc: subprocess.Popen, page: str | None) -> dict[str, str]:
    """Hand the server its page and read the addresses it prints."""
    assert proc.stdout is not None and proc.stdin is not None
    with contextlib.suppress(BrokenPipeError):
        if page is not None:
            proc.stdin.write(page)
        proc.stdin.close()
    urls: dict[str, str] = {}
    lines: list[str] = []
    wanted = 3 if page is not None else 2
    while len(urls) < wanted:
        line = proc.stdout.readline()
        if not line:
            proc.wait()
            raise PusupuError(f"the meshcat server exited with code {proc.returncode} before "
                              f"it served: {''.join(lines).strip()[-500:]}")
        lines.append(line)
        key, _, value = line.strip().partition("=")
        if key in ("zmq_url", "web_url", "page_url"):
            urls[key] = value
    proc.stdout.close()
    return urls


def start(host: str = LOOPBACK, page: str | None = None, port: int = DEFAULT_PORT
          ) -> ServerProcess:
    """Start a server bound to ``host`` that ends when this process ends.

    Args:
        host: The address both sockets bind.
        port: The first port the web server tries; a busy one is skipped for the next free
            one (the URLs returned name the port bound).
        page: An HTML page to serve at :data:`PAGE_PATH` (its script may load meshcat's viewer
            from ``/static/main.min.js`` and connect to the websocket at ``/``).

    Raises:
        PusupuError: The server exited before printing its addresses (its message is quoted).
    """
    cmd = [sys.executable, "-u", "-m", __name__, "--host", host, "--port", str(port),
           "--parent", str(os.getpid())]
    proc = subprocess.Popen(cmd + (["--page"] if page is not None else []),
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    try:
        urls = _read_urls(proc, page)
    except BaseException:
        # A Ctrl-C while the server starts: end it now, not once it notices we are gone.
        proc.kill()
        proc.wait()
        raise
    return ServerProcess(process=proc, zmq_url=urls["zmq_url"], web_url=urls["web_url"],
                         page_url=urls.get("page_url", ""))


if __name__ == "__main__":  # pragma: no cover - the server process
    main()
