"""Exceptions raised by pusupu; each carries the context needed to act on it."""

from __future__ import annotations


class PusupuError(Exception):
    """Base class of every error pusupu raises on purpose."""


class ParameterError(PusupuError, ValueError):
    """A parameter file is missing, malformed, or has a missing or invalid field.

    Attributes:
        path: The file that was read, or ``None`` for in-memory values.
        field: Dotted name of the offending field, e.g. ``"geometry.link_length"``.
    """

    def __init__(self, message: str, path: object = None, field: str | None = None):
        where = f"{path}: " if path is not None else ""
        what = f"field '{field}': " if field else ""
        super().__init__(f"{where}{what}{message}")
        self.path = path
        self.field = field


class InputError(PusupuError, ValueError):
    """An array argument has the wrong shape or holds NaN or inf values."""


class AssemblyError(ParameterError):
    """A robot with assembly errors cannot be assembled at a pose (a leg cannot reach).

    Attributes:
        legs: Indices (1-based) of the legs that cannot reach their hinges (or leave a bound).
        margin: The worst violated margin [m] (negative: how far short the leg falls).
    """

    def __init__(self, message: str, path: object = None, field: str | None = None,
                 legs: tuple[int, ...] = (), margin: float | None = None):
        super().__init__(message, path, field)
        self.legs = legs
        self.margin = margin


class SettingError(InputError):
    """A setting or option has the wrong type or is outside its declared domain.

    Attributes:
        field: Name of the setting, e.g. ``"dt"`` (``"excitation6[0]"`` for an element).
        reason: What is wrong, without the name, e.g. ``"expected a number > 0 s, got -1"``.
    """

    def __init__(self, field: str, reason: str):
        super().__init__(f"{field}: {reason}")
        self.field = field
        self.reason = reason


class OutputError(PusupuError):
    """An output cannot be written where asked, or would replace what must not be replaced.

    Unwritable folder, a file where a folder is expected (or the reverse), an output that is one
    of the command's inputs, or a file pusupu did not write (without ``--force``).

    Attributes:
        path: The offending output path.
        message: What is wrong with it (the text after the path).
    """

    def __init__(self, message: str, path: object):
        super().__init__(f"{path}: {message}")
        self.path = path
        self.message = message


class WorkspaceError(PusupuError, ValueError):
    """A pose is outside the workspace or too close to a singularity.

    Attributes:
        sample: Index of the first offending sample in the batch.
        legs: Indices (1-based) of the legs that violate a bound at that sample.
        pose: The offending pose (x, y, z [m], alpha, beta [rad]).
        margin: The violated margin (its unit is given in the message).
    """

    def __init__(self, message: str, sample: int | None = None, legs: tuple[int, ...] = (),
                 pose: object = None, margin: float | None = None):
        super().__init__(message)
        self.sample = sample
        self.legs = legs
        self.pose = pose
        self.margin = margin


class TrajectoryFileError(InputError):
    """A user's trajectory file is unreadable, malformed, or leaves what the robot can do.

    Attributes:
        path: The file.
        sample: Index (from 0) of the offending sample or waypoint of the file, or ``None``
            when the error is not about one sample (a missing column, too few samples).
        legs: Indices (1-based) of the legs that violate a bound, or ``()``.
        time: Time [s] on the path where a bound is violated, or ``None``.
    """

    def __init__(self, path: object, message: str, sample: int | None = None,
                 legs: tuple[int, ...] = (), time: float | None = None):
        super().__init__(f"{path}: {message}")
        self.path = path
        self.sample = sample
        self.legs = legs
        self.time = time


class ConvergenceError(PusupuError, RuntimeError):
    """An iterative solver (forward kinematics, QP) did not converge."""


class InfeasibleError(PusupuError, ValueError):
    """A force-distribution problem has no solution within the actuator bounds."""


class DivergenceError(PusupuError, RuntimeError):
    """A simulation left its safe envelope (closure, force, current bound or NaN).

    Attributes:
        time: Simulated time [s] at which the bound was crossed.
        quantity: Name of the quantity that crossed its bound.
        partial: The partial result up to that time (may be ``None``).
    """

    def __init__(self, message: str, time: float, quantity: str, partial: object = None):
        super().__init__(message)
        self.time = time
        self.quantity = quantity
        self.partial = partial


class CoreUnavailableError(PusupuError, ImportError):
    """The compiled core (``pusupu._core``) cannot be loaded; the message says how to rebuild it."""


class EngineMismatchError(PusupuError, ValueError):
    """Another engine's model of the robot differs from Pinocchio's (a body, a matrix).

    Attributes:
        body: Name of the offending body (URDF link) or quantity.
        quantity: What differs (``"mass"``, ``"com"``, ``"inertia"``, ...).
        error: The largest difference found (unit in the message).
    """

    def __init__(self, message: str, body: str, quantity: str, error: float):
        super().__init__(message)
        self.body = body
        self.quantity = quantity
        self.error = error


class MissingDependencyError(PusupuError, ImportError):
    """An optional dependency (an extra such as ``mujoco``) is not installed."""
