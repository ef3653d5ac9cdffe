r"""A TOML file of simulation settings (``pusupu simulate/compare --settings FILE``).

The file is one table of setting names (the fields of
:class:`~pusupu.simulation.SimulationSettings`, spelled as in Python, ``sensor_bias``, or as the
flag without its dashes, ``sensor-bias``) and values; each value is checked by its declaration
in :data:`pusupu.schema.SETTINGS`, the same one the flags and the settings object use. A name
absent from the file keeps its default (TOML has no null: an optional setting such as
``duration`` or ``wrench`` is absent for ``None``). Command-line flags override the file.

Example (``pusupu calibrate`` writes one such file per hypothesis)::

    # pusupu settings file
    sensor_bias = 42.5
    speed_scale = 1.3
    assembly_error = [0.0003, 2]
"""

from __future__ import annotations

import difflib
import math
import sys
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from ..description.params import read_text_file
from ..errors import SettingError
from ..io import atomic_write_text
from ..schema import SETTINGS
from .settings import SimulationSettings

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

#: The first line of a settings file pusupu writes.
SETTINGS_FILE_MARKER = "# pusupu settings file"


def _error(message: str, path: Path) -> SettingError:
    return SettingError("--settings", f"{path}: {message}")


def read_settings_file(path: str | Path) -> dict[str, Any]:
    """The settings a TOML settings file sets, each checked by its declaration.

    Args:
        path: The file.

    Returns:
        Setting name -> its checked value (canonical type), for the names the file holds.

    Raises:
        SettingError: An unreadable file, bad TOML (with its line), a nested table, an unknown
            name (with the closest known one) or a value of the wrong type or outside its domain
            (naming the setting); nothing is read partially.
    """
    p = Path(path)
    text = read_text_file(p, _error, "settings file")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise _error(f"not valid TOML: {exc}", p) from None
    out: dict[str, Any] = {}
    for key, value in data.items():
        name = key.replace("-", "_")
        if name not in SETTINGS:
            close = difflib.get_close_matches(name, SETTINGS, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise _error(f"unknown setting {key!r}{hint}; the names are the fields of "
                         f"SimulationSettings", p)
        if name in out:
            raise _error(f"setting {name!r} is given twice ({key!r})", p)
        if isinstance(value, dict):
            raise _error(f"setting {key!r}: expected a value, got a table", p)
        try:
            out[name] = SETTINGS[name].check(value)
        except SettingError as exc:
            raise _error(f"setting {name!r}: {exc.reason}", p) from None
    return out


def merge_settings(file_values: Mapping[str, Any], flags: Mapping[str, Any],
                   given: Iterable[str], fixed: Mapping[str, Any] | None = None,
                   command: str = "") -> SimulationSettings:
    """The settings of a command: its flags' defaults, then the file, then the given flags.

    Args:
        file_values: What the settings file sets (:func:`read_settings_file`).
        flags: Every setting the command has a flag for -> its parsed value (a default when
            the flag was not given).
        given: The names of the flags given on the command line (they override the file).
        fixed: Settings the command sets itself (e.g. ``compare`` runs both controllers);
            the file may not set them.
        command: The command's name, quoted in errors.

    Raises:
        SettingError: The file sets a setting the command fixes, or the merged settings are
            inconsistent (the settings object's own checks).
    """
    fixed = dict(fixed or {})
    clash = sorted(set(file_values) & set(fixed))
    if clash:
        raise SettingError("--settings", f"sets {clash}, which 'pusupu {command}' sets itself")
    given = set(given)
    kw = dict(flags)
    kw.update({k: v for k, v in file_values.items() if k not in given})
    kw.update(fixed)
    return SimulationSettings(**kw)


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)  # the shortest repr reads back as the same double
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, tuple):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    raise TypeError(f"no TOML spelling for {type(value).__name__}")


def settings_toml(settings: SimulationSettings, comment: str = "",
                  only_changed: bool = False) -> str:
    """The text of a settings file that reads back as ``settings`` exactly.

    Args:
        settings: The settings.
        comment: Lines written as TOML comments after the marker line.
        only_changed: Write only the fields that differ from their defaults (else every field
            that is not ``None``; ``None`` is spelled by absence).
    """
    lines = [SETTINGS_FILE_MARKER]
    lines += [f"# {line}" if line else "#" for line in comment.splitlines()]
    for name, value in ((n, getattr(settings, n)) for n in SETTINGS):
        if value is None or (only_changed and value == SETTINGS[name].default):
            continue
        lines.append(f"{name} = {_toml_value(value)}")
    return "\n".join(lines) + "\n"


def write_settings_file(settings: SimulationSettings, path: str | Path, comment: str = "",
                        only_changed: bool = False) -> Path:
    """Write :func:`settings_toml` of ``settings`` to ``path`` (atomically); returns the path."""
    p = Path(path)
    atomic_write_text(p, settings_toml(settings, comment, only_changed))
    return p
