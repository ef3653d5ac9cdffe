"""Show a robot animation in a live meshcat server on 127.0.0.1, and stop that server cleanly.

``meshcat.Visualizer()`` starts meshcat's ZeroMQ/web server as a child process and only kills
it at interpreter exit (meshcat 0.3.2's ``Visualizer.close()`` fails: its window has no
``close``). :class:`ViewerServer` ends that process and closes its socket itself.
"""

from __future__ import annotations

import contextlib
import io
import sys
import time
import webbrowser
from typing import Any, TextIO

import numpy as np

from ..robot import Robot
from .animation import RobotAnimation, animate, import_meshcat


class ViewerServer:
    """A running meshcat server that shows one animation; a context manager.

    Attributes:
        url: The viewer's web address (http://127.0.0.1:PORT/static/).
        animation: What it shows.
        pid: Process id of meshcat's server process.
    """

    def __init__(self, vis: Any, animation: RobotAnimation):
        self._vis = vis
        self.url: str = vis.url()
        self.animation = animation
        self.pid: int = vis.window.server_proc.pid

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
        proc = window.server_proc
        if proc.poll() is None:
            proc.terminate()
            try:
                proc.wait(timeout=5)
            except Exception:
                proc.kill()
                proc.wait()
        for stream in (proc.stdout, proc.stderr):
            if stream is not None:
                stream.close()

    def __enter__(self) -> ViewerServer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def serve(robot: Robot, t: np.ndarray, pose: np.ndarray,
          forces_actual: np.ndarray | None = None, forces_theory: np.ndarray | None = None,
          fps: float = 30.0, time_scale: float = 1.0, *, block: bool = True,
          open_browser: bool = False, out: TextIO | None = None) -> ViewerServer:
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

    Returns:
        The server handle (already closed when ``block`` is true).
    """
    meshcat = import_meshcat()
    anim = animate(robot, t, pose, forces_actual, forces_theory, fps=fps, time_scale=time_scale)
    with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints its own banner
        vis = meshcat.Visualizer()
    server = ViewerServer(vis, anim)
    try:
        anim.send_to(vis)
        stream = sys.stdout if out is None else out
        print(f"pusupu viewer: {server.url}  ({anim.frames} frames, {anim.duration:.2f} s; "
              "Animations panel: play / pause / time)", file=stream, flush=True)
        if open_browser:
            webbrowser.open(server.url, new=2)
        if block:
            print("Ctrl-C stops the server.", file=stream, flush=True)
            with contextlib.suppress(KeyboardInterrupt):
                while True:
                    time.sleep(0.5)
    except BaseException:
        server.close()
        raise
    if block:
        server.close()
    return server
