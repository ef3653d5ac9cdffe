"""Show a robot animation in a live meshcat server on 127.0.0.1, and stop that server cleanly.

The server is :mod:`pusupu.visualization.meshcat_server` (meshcat's own server bound to one host
and dying with this process), not meshcat's launcher, which listens on every interface and
outlives a killed parent. :class:`ViewerServer` ends the process and closes its socket.
"""

from __future__ import annotations

import contextlib
import io
import os
import signal
import subprocess
import sys
import time
import warnings
import webbrowser
from typing import Any, TextIO

import numpy as np

from ..description.robot import Robot
from .animation import RobotAnimation, animate, import_meshcat
from .meshcat_server import DEFAULT_PORT, LOOPBACK, start
from .static_html import live_html

#: Host names that only this machine can reach.
LOOPBACK_HOSTS = ("127.0.0.1", "localhost", "::1")


class ViewerServer:
    """A running meshcat server that shows one animation; a context manager.

    Attributes:
        url: pusupu's viewer page (http://127.0.0.1:PORT/pusupu/: the legend, the arrow toggle
            and the playback of the standalone page; meshcat's bare page stays at /static/).
        animation: What it shows.
        pid: Process id of the server process.
    """

    def __init__(self, vis: Any, process: subprocess.Popen, url: str,
                 animation: RobotAnimation):
        self._vis = vis
        self._proc = process
        self.url = url
        self.animation = animation
        self.pid: int = process.pid

    @property
    def closed(self) -> bool:
        """Whether the server process has been ended."""
        return self._vis is None

    def close(self) -> None:
        """End the server process and close the client socket (idempotent)."""
        if self._vis is None:
            return
        window, self._vis = self._vis.window, None
        window.zmq_socket.close(linger=0)
        proc = self._proc
        if proc.poll() is None:
            proc.terminate()
            try:
                proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()

    def __enter__(self) -> ViewerServer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def serve(robot: Robot, t: np.ndarray, pose: np.ndarray,
          forces_actual: np.ndarray | None = None, forces_theory: np.ndarray | None = None,
          fps: float = 30.0, time_scale: float = 1.0, *, block: bool = True,
          open_browser: bool = False, out: TextIO | None = None,
          host: str = LOOPBACK, arrows: str = "deviation", magnify: float = 1.0,
          loop: bool = False, title: str = "pusupu: 6PUS-UPU", port: int = DEFAULT_PORT,
          run: str = "", controller: str = "") -> ViewerServer:
    """Start a meshcat server on 127.0.0.1, print its URL and play the motion in it.

    Args:
        robot: The robot to draw.
        t: Sample times of shape (N,) [s].
        pose: Poses of shape (N, 5) [m, rad].
        forces_actual: Optional actual slider forces of shape (N, 6) [N].
        forces_theory: Optional theoretical slider forces of shape (N, 6) [N].
        fps: Animation frames per second of playback time.
        time_scale: Playback speed relative to the simulation (0.5 = half speed).
        block: Wait for Ctrl-C, then stop the server (for a command line). With ``False`` the
            server keeps running; close the returned handle (or use it in a ``with``).
        open_browser: Also open the URL in the default browser.
        out: Where the URL is printed (standard output by default).
        host: Address the server binds (web page and ZeroMQ socket). The default, 127.0.0.1,
            is reachable from this machine only; any other host is warned about.
        arrows: Arrow group shown first, ``"deviation"`` or ``"total"``.
        magnify: Motion magnification about the first pose (1 = true motion).
        loop: Repeat the playback.
        title: Page title, also shown in the legend.
        port: The first port the web page tries (7000); a busy one is skipped for the next
            free one, and the URL printed names the port bound.
        run: The run's name, shown on the page.
        controller: The run's controller, shown on the page.

    Returns:
        The server handle (already closed when ``block`` is true).

    Warns:
        UserWarning: ``host`` is not a loopback address.
    """
    if host not in LOOPBACK_HOSTS:
        warnings.warn(f"the viewer listens on {host}: anyone who can reach that address can "
                      "watch the scene and send commands to it", UserWarning, stacklevel=2)
    meshcat = import_meshcat()
    anim = animate(robot, t, pose, forces_actual, forces_theory, fps=fps, time_scale=time_scale,
                   arrows=arrows, magnify=magnify, loop=loop)
    srv = start(host, live_html(anim, title, run=run, controller=controller), port=port)
    try:
        with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints its own banner
            vis = meshcat.Visualizer(zmq_url=srv.zmq_url)
    except BaseException:
        srv.process.kill()
        srv.process.wait()
        raise
    server = ViewerServer(vis, srv.process, srv.page_url, anim)
    try:
        anim.send_to(vis)
        stream = sys.stdout if out is None else out
        print(f"pusupu viewer: {server.url}  ({anim.frames} frames, {anim.duration:.2f} s; "
              "Animations panel: play / pause / time)", file=stream, flush=True)
        if open_browser:
            webbrowser.open(server.url, new=2)
        if block:
            # A shell's `cmd &` without job control starts cmd with SIGINT ignored, and Python
            # keeps it so: Ctrl-C would do nothing, SIGTERM still ends the server.
            ignored = signal.getsignal(signal.SIGINT) is signal.SIG_IGN
            # The stop request is awaited from the line that announces it on: a signal sent
            # as soon as the line is read must end the server as asked (exit 0), not 130.
            with contextlib.suppress(KeyboardInterrupt):
                print(f"SIGINT is ignored here (started in the background): `kill "
                      f"{os.getpid()}` stops the server." if ignored else
                      "Ctrl-C stops the server.", file=stream, flush=True)
                while True:
                    time.sleep(0.5)
    except BaseException:
        server.close()
        raise
    if block:
        server.close()
    return server
