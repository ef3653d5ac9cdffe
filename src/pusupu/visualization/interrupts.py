"""Keep a Ctrl-C that a library swallows: raise it again once the library's code returns.

trimesh (imported by ``pinocchio.visualize``, which the viewer needs) wraps its optional imports
in ``try: ... except BaseException``, so a ``KeyboardInterrupt`` raised while scipy or networkx
import is caught, stored as a placeholder module, and the import carries on. Under load that
import takes seconds, and a Ctrl-C (or the SIGTERM/SIGHUP that ``pusupu view`` turns into one)
landing in it was lost: the viewer went on to serve until killed (docs/viewer.md).
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator

#: The signals whose Python handlers are watched (those that ``pusupu view`` stops on).
WATCHED = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


@contextlib.contextmanager
def interrupts_kept() -> Iterator[None]:
    """Re-raise, when the block returns, an exception a signal handler raised inside it.

    Each watched signal's Python handler is wrapped so that what it raises (``KeyboardInterrupt``
    for SIGINT) is noted; if the block then returns normally, the exception was swallowed on the
    way and is raised again. Ignored and default dispositions are left alone, and off the main
    thread (where no handler can be set) the block runs as it is.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    raised: list[BaseException] = []
    previous = {}
    for sig in WATCHED:
        handler = signal.getsignal(sig)
        if not callable(handler):
            continue

        def noted(signum: int, frame: object, handler=handler) -> None:
            try:
                handler(signum, frame)
            except BaseException as exc:
                raised.append(exc)
                raise

        previous[sig] = handler
        signal.signal(sig, noted)
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    if raised:
        raise raised[0]
