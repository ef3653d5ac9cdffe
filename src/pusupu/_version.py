"""The package's version, read from its installed metadata: ``pyproject.toml`` is the one source.

A module of its own at the lowest layer, so that the run manifests (:mod:`pusupu.io`) and the
package root read it without a low module importing the root.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("pusupu")
except PackageNotFoundError:  # a source tree on sys.path that was never installed
    __version__ = "0+unknown"
