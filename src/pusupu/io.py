"""Writing outputs safely: atomic files, strict JSON, guarded paths and staged output folders.

* :func:`atomic_open` (and :func:`atomic_write_text`, :func:`atomic_write_bytes`) write to a
  temporary file in the target's folder, fsync it and rename it over the target
  (:func:`os.replace` is atomic on POSIX and Windows): a reader sees the old file or the new
  one, never half of one.
* :func:`dumps` writes strict JSON (RFC 8259): NumPy scalars and arrays become numbers and
  lists, and a non-finite float (NaN, inf), which has no JSON spelling, becomes ``null``.
  :func:`loads` refuses ``NaN``/``Infinity`` tokens.
* :func:`check_output_file` and :class:`OutputFolder` refuse an output that is one of the
  command's inputs, a file where a folder is expected (or the reverse), an unwritable place,
  and (without ``force``) a file pusupu did not write.
* :class:`OutputFolder` stages a command's files in a hidden sibling folder and publishes them
  at the end with a run manifest (run id, robot fingerprint, completed flag, the SHA-256 of
  every file) under the ``"manifest"`` key of ``results.json``. A run that fails or is
  interrupted publishes nothing: the folder keeps its previous, complete contents.

Every failure to write raises :class:`~pusupu.errors.OutputError` naming the path.
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import json
import math
import os
import secrets
import shutil
import tempfile
import time
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

import numpy as np

from ._version import __version__
from .errors import OutputError

#: Format tag of a run manifest.
MANIFEST_FORMAT = "pusupu.run/1"
#: The file of an output folder that holds the results and the manifest.
RESULTS_FILE = "results.json"


def _read_umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


#: The process's file-creation mask (temporary files are created 0600; outputs get 0666 & ~it).
_UMASK = _read_umask()


# --------------------------------------------------------------------------- JSON
def to_jsonable(obj: Any) -> Any:
    """``obj`` as plain JSON data: NumPy values to Python, tuples to lists, non-finite to None.

    Raises:
        TypeError: An object JSON cannot represent (the message names its type).
    """
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        x = float(obj)
        return x if math.isfinite(x) else None
    if obj is None or isinstance(obj, str):
        return obj
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


def dumps(obj: Any, indent: int | None = 2, sort_keys: bool = True) -> str:
    """Strict JSON text of ``obj`` (see :func:`to_jsonable`); never contains NaN or Infinity."""
    return json.dumps(to_jsonable(obj), indent=indent, sort_keys=sort_keys, allow_nan=False)


def _no_constant(name: str) -> Any:
    raise ValueError(f"non-standard JSON constant {name} (NaN and Infinity are not JSON)")


def loads(text: str | bytes) -> Any:
    """Parse strict JSON: ``NaN``, ``Infinity`` and ``-Infinity`` raise :class:`ValueError`."""
    return json.loads(text, parse_constant=_no_constant)


# --------------------------------------------------------------------------- atomic files
def _os_error(path: Path, exc: OSError, doing: str = "cannot write") -> OutputError:
    if isinstance(exc, (NotADirectoryError, FileExistsError)) and not path.parent.is_dir():
        return OutputError(f"{doing}: a part of its folder path is a file, not a folder", path)
    if isinstance(exc, IsADirectoryError) or path.is_dir():
        return OutputError(f"{doing}: it is a folder, a file is expected", path)
    return OutputError(f"{doing} ({exc.strerror or exc})", path)


def make_dirs(path: Path) -> Path:
    """Create folder ``path`` (and its parents) unless it exists.

    Raises:
        OutputError: ``path`` (or a parent) is a file, or cannot be created.
    """
    if path.exists() and not path.is_dir():
        raise OutputError("is a file; a folder is expected here", path)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise _os_error(path, exc, "cannot create the folder") from exc
    return path


@contextlib.contextmanager
def atomic_open(path: str | Path, mode: str = "wb", encoding: str | None = None
                ) -> Iterator[IO[Any]]:
    """Open a temporary file beside ``path``; on success it is fsynced and renamed over ``path``.

    On an exception (or Ctrl-C) the temporary file is removed and ``path`` is untouched.

    Args:
        path: The final file (its folder is created).
        mode: ``"wb"`` or ``"w"``.
        encoding: Text encoding for ``"w"`` (default UTF-8).

    Raises:
        OutputError: ``path`` is a folder, its folder cannot be created or written.
    """
    final = Path(path)
    if final.is_dir():
        raise OutputError("is a folder; a file is expected here", final)
    make_dirs(final.parent)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{final.name}.", suffix=".tmp", dir=final.parent)
    except OSError as exc:
        raise _os_error(final, exc) from exc
    try:
        text = "b" not in mode
        with os.fdopen(fd, mode, encoding=(encoding or "utf-8") if text else None,
                       newline="" if text else None) as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o666 & ~_UMASK)
        os.replace(tmp, final)
    except OSError as exc:
        Path(tmp).unlink(missing_ok=True)
        raise _os_error(final, exc) from exc
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically; returns the path."""
    with atomic_open(path, "wb") as f:
        f.write(data)
    return Path(path)


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically; returns the path."""
    with atomic_open(path, "w") as f:
        f.write(text)
    return Path(path)


def sha256(path: str | Path) -> str:
    """SHA-256 (hex) of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


# --------------------------------------------------------------------------- path guards
def _same(a: Path, b: Path) -> bool:
    try:
        return a.resolve() == b.resolve() or (a.exists() and b.exists() and os.path.samefile(a, b))
    except OSError:
        return False


def check_not_input(output: str | Path, inputs: Iterable[str | Path | None]) -> None:
    """Refuse an output path that is one of the inputs (it would replace the input).

    Raises:
        OutputError: ``output`` is (or resolves to) one of ``inputs``.
    """
    out = Path(output)
    for given in inputs:
        if given is not None and _same(out, Path(given)):
            raise OutputError(f"is also an input of this command ({given}); writing it would "
                              "replace the input: choose another output path", out)


def check_writable_dir(path: str | Path) -> Path:
    """Check that files can be created in folder ``path`` (existing or to be created).

    Raises:
        OutputError: ``path`` or a parent is a file, or the nearest existing folder is not
            writable.
    """
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise OutputError("is a file; a folder is expected here", p)
    probe = p
    while not probe.exists():
        if probe.parent == probe:
            break
        probe = probe.parent
    if probe.exists() and not probe.is_dir():
        raise OutputError(f"cannot create the folder: {probe} is a file", p)
    if not os.access(probe, os.W_OK | os.X_OK):
        raise OutputError(f"cannot write here: {probe} is not writable", p)
    return p


def check_output_file(path: str | Path, inputs: Iterable[str | Path | None] = (),
                      force: bool = False, marker: bytes | None = None) -> Path:
    """Check an output file before a command computes it.

    Args:
        path: The file to write.
        inputs: The command's input files (the output must be none of them).
        force: Overwrite an existing file that pusupu did not write.
        marker: Bytes every file of this kind that pusupu writes contains (in its first
            megabyte); an existing file without them is not overwritten unless ``force``.
            ``None``: any existing file is treated as pusupu's.

    Raises:
        OutputError: A folder where a file is expected, an input, an unwritable folder, or a
            file pusupu did not write (without ``force``).
    """
    p = Path(path)
    check_not_input(p, inputs)
    if p.is_dir():
        raise OutputError("is a folder; a file is expected here", p)
    check_writable_dir(p.parent)
    if p.exists() and marker is not None and not force:
        try:
            with open(p, "rb") as f:
                head = f.read(1 << 20)
        except OSError as exc:
            raise _os_error(p, exc, "cannot read the existing file") from exc
        if marker not in head:
            raise OutputError("exists and was not written by pusupu; choose another path or "
                              "pass --force to overwrite it", p)
    return p


# --------------------------------------------------------------------------- manifests
@dataclass(frozen=True)
class RunManifest:
    """What one run wrote into its output folder (the ``"manifest"`` of ``results.json``).

    Attributes:
        run_id: Unique id of the run (UTC time and random hex).
        command: The command that wrote it, e.g. ``"reproduce"``.
        robot_fingerprint: :func:`~pusupu.description.urdf.robot_fingerprint` of the robot it used.
        completed: Whether every file of the run is in place (``False`` while a run replaces
            the files of an older one in a folder it shares with other files).
        files: File name -> SHA-256 of every file of the run except ``results.json``.
        created: UTC time the run published its files (ISO 8601).
        version: pusupu version.
    """

    run_id: str
    command: str
    robot_fingerprint: str
    completed: bool
    files: dict[str, str] = field(default_factory=dict)
    created: str = ""
    version: str = ""

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict with its format tag."""
        return {"format": MANIFEST_FORMAT, "run_id": self.run_id, "command": self.command,
                "robot_fingerprint": self.robot_fingerprint, "completed": self.completed,
                "files": dict(sorted(self.files.items())), "created": self.created,
                "version": self.version}

    @classmethod
    def from_dict(cls, data: Any) -> RunManifest | None:
        """The manifest of a parsed ``results.json``, or ``None`` when it holds none."""
        m = data.get("manifest") if isinstance(data, dict) else None
        if not isinstance(m, dict) or m.get("format") != MANIFEST_FORMAT:
            return None
        files = m.get("files")
        if not isinstance(files, dict) or not all(isinstance(k, str) and isinstance(v, str)
                                                  for k, v in files.items()):
            return None
        return cls(run_id=str(m.get("run_id", "")), command=str(m.get("command", "")),
                   robot_fingerprint=str(m.get("robot_fingerprint", "")),
                   completed=m.get("completed") is True, files=dict(files),
                   created=str(m.get("created", "")), version=str(m.get("version", "")))


def read_manifest(folder: str | Path) -> RunManifest | None:
    """The run manifest of an output folder, or ``None`` (no ``results.json``, or not ours)."""
    p = Path(folder) / RESULTS_FILE
    try:
        return RunManifest.from_dict(loads(p.read_bytes()))
    except (OSError, ValueError):
        return None


def new_run_id() -> str:
    """A unique run id: UTC time and 8 random hex digits, e.g. ``20261215T103000Z-1a2b3c4d``."""
    return time.strftime("%Y%m%dT%H%M%SZ", time.gmtime()) + "-" + secrets.token_hex(4)


class OutputFolder:
    """A command's output folder, staged and published at the end with a run manifest.

    Files are written into :attr:`path` (a hidden staging folder beside the final one);
    :meth:`publish` writes ``results.json`` with the manifest and moves everything into place.
    When the final folder holds only files of an earlier run (as its manifest says), it is
    replaced as a whole (two renames). When it also holds other files, those are kept: the old
    manifest is first marked incomplete, the new files replace the old run's, files of the old
    run that this one did not write are removed, and the new ``results.json`` comes last.

    Args:
        final: The output folder.
        command: Name of the command (recorded in the manifest).
        force: Overwrite files pusupu did not write (else an error names them).
        inputs: The command's input files (none may be inside the output's place).
        planned: Names of the files the command will write (checked before it computes).

    Raises:
        OutputError: ``final`` is a file, is an input, cannot be written, or holds files with
            planned names that pusupu did not write (without ``force``).
    """

    def __init__(self, final: str | Path, command: str, *, force: bool = False,
                 inputs: Iterable[str | Path | None] = (), planned: Iterable[str] = ()):
        self.final = Path(final)
        self.command = command
        self.force = force
        self.run_id = new_run_id()
        check_not_input(self.final, inputs)
        check_writable_dir(self.final)
        self._check_clash(set(planned) | {RESULTS_FILE})
        self._keep = False
        self.manifest: RunManifest | None = None
        make_dirs(self.final.parent)
        self.path = self.final.parent / f".{self.final.name}.{self.run_id}.partial"
        make_dirs(self.path)

    def __enter__(self) -> OutputFolder:
        return self

    def __exit__(self, kind: object, exc: object, tb: object) -> None:
        if kind is not None and not self._keep:
            self.discard()

    def _foreign(self) -> tuple[set[str], RunManifest | None]:
        """Entries of the final folder that no earlier run recorded, and its manifest."""
        if not self.final.is_dir():
            return set(), None
        old = read_manifest(self.final)
        ours = set(old.files) | {RESULTS_FILE} if old is not None else set()
        return {e.name for e in self.final.iterdir()} - ours, old

    def _check_clash(self, names: set[str]) -> None:
        foreign, _ = self._foreign()
        clash = sorted(foreign & names)
        if clash and not self.force:
            raise OutputError(f"holds {clash}, which pusupu did not record writing (your own "
                              f"files, or a report from before run manifests); choose another "
                              f"output folder or pass --force to overwrite them", self.final)

    def discard(self) -> None:
        """Remove the staging folder (nothing is published)."""
        shutil.rmtree(self.path, ignore_errors=True)

    def publish(self, results: dict[str, Any], robot_fingerprint: str) -> Path:
        """Write ``results.json`` with the run manifest and move the run's files into place.

        Args:
            results: The command's results (a ``"manifest"`` key is added).
            robot_fingerprint: Fingerprint of the robot the run used.

        Returns:
            The final ``results.json``.

        Raises:
            OutputError: A file cannot be moved, or (without ``force``) a name clashes with a
                file pusupu did not write.
        """
        try:
            return self._publish(results, robot_fingerprint)
        except OutputError as exc:
            self._keep = True  # nothing computed is lost
            raise OutputError(f"{exc.message} (this run's files are kept in {self.path})",
                              exc.path) from exc

    def _publish(self, results: dict[str, Any], robot_fingerprint: str) -> Path:
        names = sorted(e.name for e in self.path.iterdir() if e.name != RESULTS_FILE)
        for n in names:
            if not (self.path / n).is_file():
                raise OutputError("only files can be published", self.path / n)
        self._check_clash(set(names) | {RESULTS_FILE})
        manifest = RunManifest(
            run_id=self.run_id, command=self.command, robot_fingerprint=robot_fingerprint,
            completed=True, files={n: sha256(self.path / n) for n in names},
            created=time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()), version=__version__)
        atomic_write_text(self.path / RESULTS_FILE,
                          dumps({**results, "manifest": manifest.to_dict()}) + "\n")
        self.manifest = manifest
        foreign, old = self._foreign()
        if not self.final.exists():
            self._rename(self.path, self.final)
        elif not foreign and not self._holds_cwd():
            self._swap()
        else:
            self._merge(names, old)
        return self.final / RESULTS_FILE

    def _holds_cwd(self) -> bool:
        try:
            cwd, final = Path.cwd().resolve(), self.final.resolve()
        except OSError:
            return True
        return cwd == final or final in cwd.parents

    @staticmethod
    def _rename(src: Path, dst: Path) -> None:
        try:
            os.replace(src, dst)
        except OSError as exc:
            raise _os_error(dst, exc, "cannot move the run's output into place") from exc

    def _swap(self) -> None:
        """Replace the final folder (only earlier runs' files) by the staging folder."""
        old_dir = self.final.parent / f".{self.final.name}.{self.run_id}.old"
        self._rename(self.final, old_dir)
        try:
            self._rename(self.path, self.final)
        except BaseException:
            os.replace(old_dir, self.final)  # put the previous run back
            raise
        shutil.rmtree(old_dir, ignore_errors=True)

    def _merge(self, names: list[str], old: RunManifest | None) -> None:
        """Replace an earlier run's files one by one, keeping the files that are not ours."""
        final_results = self.final / RESULTS_FILE
        if old is not None:  # first say that the folder is being rewritten
            stale = dict(loads(final_results.read_bytes()))
            stale["manifest"] = {**dataclasses.replace(old, completed=False).to_dict(),
                                 "superseded_by": self.run_id}
            atomic_write_text(final_results, dumps(stale) + "\n")
        for n in names:
            self._rename(self.path / n, self.final / n)
        for n in sorted(set(old.files) - set(names)) if old is not None else ():
            with contextlib.suppress(FileNotFoundError):
                (self.final / n).unlink()
        self._rename(self.path / RESULTS_FILE, final_results)
        self.discard()
