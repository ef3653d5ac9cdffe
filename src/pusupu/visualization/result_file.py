"""Read what the viewer draws from a simulation-result ``.npz`` file, and fingerprint robots.

Accepted keys (other keys, such as ``settings``, are ignored and never unpickled):

===================== ========= =========================================================
key                   shape     meaning
===================== ========= =========================================================
``t``                 (N,)      sample times [s], strictly increasing, N >= 2
``pose_actual``       (N, 5)    drawn poses (x, y, z [m], alpha, beta [rad]); preferred
``pose``              (N, 5)    used when ``pose_actual`` is absent
``forces_actual``     (N, 6)    optional: actual driving forces of the six sliders [N]
``forces_theory``     (N, 6)    optional: theoretical driving forces [N]
``robot_fingerprint`` ()        :func:`robot_fingerprint` of the simulated robot (a string);
                                a string under ``robot`` is read when this key is absent
===================== ========= =========================================================

Result writers should store ``robot_fingerprint=robot_fingerprint(robot)`` so that a file is
never drawn on a robot it was not simulated with.

When the file's folder holds a ``results.json`` with a run manifest (:mod:`pusupu.io`), the file
must be one of that run's files, unchanged, and the run must have completed: otherwise
:class:`StaleResultError` (a file left from an earlier run, or a run interrupted while it
replaced an older one's files).
"""

from __future__ import annotations

import json
import tokenize
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..description.robot import Robot
from ..description.urdf import robot_fingerprint
from ..errors import InputError
from ..io import read_manifest, sha256

#: Keys tried, in order, for the drawn poses.
POSE_KEYS = ("pose_actual", "pose")
#: Optional force keys.
FORCE_KEYS = ("forces_actual", "forces_theory")
#: Keys tried, in order, for the robot identity.
FINGERPRINT_KEYS = ("robot_fingerprint", "robot")


class ResultFileError(InputError):
    """A result file is missing, unreadable, lacks a key, or holds a badly shaped array.

    Attributes:
        path: The file that was read.
        key: The offending key, or ``None`` when the file itself is at fault.
    """

    def __init__(self, message: str, path: object, key: str | None = None):
        what = f"key '{key}': " if key else ""
        super().__init__(f"{path}: {what}{message}")
        self.path = path
        self.key = key


class RobotMismatchError(ResultFileError):
    """A result file was simulated with another robot than the one it would be drawn on.

    Attributes:
        expected: Fingerprint of the robot given to the loader.
        found: Fingerprint stored in the file.
    """

    def __init__(self, message: str, path: object, key: str, expected: str, found: str):
        super().__init__(message, path, key)
        self.expected = expected
        self.found = found


class StaleResultError(ResultFileError):
    """A result file that its folder's run manifest does not vouch for.

    Attributes:
        run_id: The run recorded in the folder's ``results.json``.
    """

    def __init__(self, message: str, path: object, run_id: str):
        super().__init__(f"{message}; pass --force (check_manifest=False) to draw it anyway",
                         path)
        self.run_id = run_id


def check_run_manifest(path: Path) -> None:
    """Check ``path`` against the run manifest of its folder, when there is one.

    Raises:
        StaleResultError: The run did not complete, the file is not one of its files, or it
            changed since the run wrote it.
    """
    m = read_manifest(path.parent)
    if m is None:
        return
    if not m.completed:
        raise StaleResultError(f"the folder's results.json says run {m.run_id} did not "
                               f"complete (interrupted while replacing an older run's files)",
                               path, m.run_id)
    digest = m.files.get(path.name)
    if digest is None:
        raise StaleResultError(f"not a file of run {m.run_id}, the run the folder's "
                               f"results.json records (left from an earlier run?)", path,
                               m.run_id)
    if sha256(path) != digest:
        raise StaleResultError(f"changed since run {m.run_id} wrote it (its SHA-256 differs "
                               f"from the one in results.json)", path, m.run_id)


def check_series(t: np.ndarray, pose: np.ndarray, forces_actual: np.ndarray | None = None,
                 forces_theory: np.ndarray | None = None, where: str = "",
                 pose_name: str = "pose"
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, np.ndarray | None]:
    """Validate and convert the viewer's input arrays (float, finite, consistent lengths).

    Args:
        t: Times of shape (N,) [s], strictly increasing, N >= 2.
        pose: Poses of shape (N, 5) [m, rad].
        forces_actual: Optional forces of shape (N, 6) [N].
        forces_theory: Optional forces of shape (N, 6) [N].
        where: Prefix naming the source in error messages (e.g. a file name).
        pose_name: Name of ``pose`` in error messages.

    Returns:
        The four arrays as float64 (``None`` stays ``None``).

    Raises:
        InputError: Naming the argument, its expected and actual shape, or the first bad sample.
    """
    pre = f"{where}: " if where else ""
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.shape[0] < 2:
        raise InputError(f"{pre}t must have shape (N,) with N >= 2, got {t.shape}")
    n = t.shape[0]
    if not np.all(np.isfinite(t)):
        k = int(np.flatnonzero(~np.isfinite(t))[0])
        raise InputError(f"{pre}t holds NaN or inf at sample {k}")
    dt = np.diff(t)
    if np.any(dt <= 0):
        k = int(np.flatnonzero(dt <= 0)[0])
        raise InputError(f"{pre}t must be strictly increasing; t[{k + 1}] = {t[k + 1]} <= "
                         f"t[{k}] = {t[k]}")
    out: list[np.ndarray | None] = []
    for name, arr, width in ((pose_name, pose, 5), ("forces_actual", forces_actual, 6),
                             ("forces_theory", forces_theory, 6)):
        if arr is None:
            out.append(None)
            continue
        a = np.asarray(arr, dtype=float)
        if a.shape != (n, width):
            raise InputError(f"{pre}{name} must have shape ({n}, {width}) to match t, got "
                             f"{a.shape}")
        bad = ~np.isfinite(a).all(axis=1)
        if bad.any():
            k = int(np.flatnonzero(bad)[0])
            raise InputError(f"{pre}{name} holds NaN or inf at sample {k} (t = {t[k]} s)")
        out.append(a)
    return t, out[0], out[1], out[2]  # type: ignore[return-value]


@dataclass(frozen=True)
class ResultSeries:
    """The arrays the viewer draws, read from a result file.

    Attributes:
        path: The file they came from.
        t: Sample times of shape (N,) [s].
        pose: Drawn poses of shape (N, 5) [m, rad].
        forces_actual: Actual slider forces of shape (N, 6) [N], or ``None``.
        forces_theory: Theoretical slider forces of shape (N, 6) [N], or ``None``.
        pose_key: The key the poses were read from (``pose_actual`` or ``pose``).
        fingerprint: The robot fingerprint stored in the file (``None`` if unchecked and absent).
        controller: The controller its ``meta`` settings name (a SimulationResult's file), or
            ``None``.
    """

    path: Path
    t: np.ndarray = field(repr=False)
    pose: np.ndarray = field(repr=False)
    forces_actual: np.ndarray | None = field(repr=False)
    forces_theory: np.ndarray | None = field(repr=False)
    pose_key: str
    fingerprint: str | None
    controller: str | None = None


def _as_text(value: np.ndarray) -> str | None:
    if value.shape != () and value.size != 1:
        return None
    v = value.reshape(()).item()
    if isinstance(v, bytes):
        return v.decode("utf-8", "replace")
    return v if isinstance(v, str) else None


def _controller(meta: np.ndarray) -> str | None:
    """The controller named in a SimulationResult's JSON ``meta`` (None when it names none)."""
    text = _as_text(meta)
    try:
        settings = json.loads(text).get("settings", {}) if text else {}
    except (ValueError, AttributeError):
        return None
    value = settings.get("controller") if isinstance(settings, dict) else None
    return value if isinstance(value, str) else None


def load_result(path: str | Path, robot: Robot, check_robot: bool = True,
                check_manifest: bool = True) -> ResultSeries:
    """Load the viewer's arrays from a simulation-result ``.npz`` (keys in the module doc).

    Args:
        path: The ``.npz`` file.
        robot: The robot it will be drawn on.
        check_robot: Require the file's ``robot_fingerprint`` to equal
            :func:`robot_fingerprint` of ``robot``. With ``False`` it is neither required nor
            compared.
        check_manifest: Require the file to be vouched for by its folder's run manifest, if
            the folder has one (see the module doc).

    Raises:
        ResultFileError: The file is missing or not an ``.npz``, a required key is missing, an
            array has the wrong shape or non-finite values.
        RobotMismatchError: The file was simulated with another robot.
        StaleResultError: The folder's run manifest does not vouch for the file.
    """
    p = Path(path)
    if not p.is_file():
        raise ResultFileError("no such file; give a result .npz written by the simulation", p)
    if check_manifest:
        check_run_manifest(p)
    try:
        npz = np.load(p, allow_pickle=False)
    except (OSError, ValueError, EOFError, SyntaxError, tokenize.TokenError,
            zipfile.BadZipFile) as exc:  # numpy's header parser raises the middle two
        raise ResultFileError(f"not a readable .npz archive ({exc})", p) from exc
    if not isinstance(npz, np.lib.npyio.NpzFile):
        raise ResultFileError("holds a single array, not an .npz archive of named arrays", p)
    with npz:
        keys = set(npz.files)

        def get(key: str) -> np.ndarray:
            try:
                return npz[key]
            except (ValueError, OSError, SyntaxError, tokenize.TokenError,
                    zipfile.BadZipFile) as exc:
                raise ResultFileError(f"cannot be read ({exc})", p, key) from exc

        if "t" not in keys:
            raise ResultFileError(f"missing key 't' (sample times); keys present: "
                                  f"{sorted(keys)}", p)
        pose_key = next((k for k in POSE_KEYS if k in keys), None)
        if pose_key is None:
            raise ResultFileError(f"missing key 'pose_actual' or 'pose' (poses of shape (N, 5)); "
                                  f"keys present: {sorted(keys)}", p)
        fp_key = next((k for k in FINGERPRINT_KEYS if k in keys), None)
        found = _as_text(get(fp_key)) if fp_key is not None else None
        if check_robot:
            expected = robot_fingerprint(robot)
            if fp_key is None or found is None:
                raise ResultFileError(
                    "missing key 'robot_fingerprint' (a string); writers should store "
                    "pusupu.visualization.robot_fingerprint(robot), or load with "
                    "check_robot=False to draw it anyway", p, fp_key or "robot_fingerprint")
            if found != expected:
                raise RobotMismatchError(
                    f"result was simulated with another robot (fingerprint {found}, this "
                    f"robot is {expected}); load the parameter file it was "
                    "simulated with", p, fp_key, expected, found)
        arrays = {k: get(k) for k in ("t", pose_key, *FORCE_KEYS) if k in keys}
        controller = _controller(get("meta")) if "meta" in keys else None
    for k, a in arrays.items():
        if not np.issubdtype(a.dtype, np.number):
            raise ResultFileError(f"expected a numeric array, got dtype {a.dtype}", p, k)
    try:
        t, pose, fa, ft = check_series(arrays["t"], arrays[pose_key], arrays.get("forces_actual"),
                                       arrays.get("forces_theory"), pose_name=pose_key)
    except InputError as exc:
        raise ResultFileError(str(exc), p) from exc
    return ResultSeries(path=p, t=t, pose=pose, forces_actual=fa, forces_theory=ft,
                        pose_key=pose_key, fingerprint=found, controller=controller)
