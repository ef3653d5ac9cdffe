r"""An exact discrete transport delay :math:`e^{-\tau s}` sampled every ``dt``: a ring buffer."""

from __future__ import annotations

import math
from typing import Literal

import numpy as np

from ..errors import InputError

DelayRounding = Literal["exact", "nearest"]

#: Relative tolerance, in samples, within which ``delay / dt`` counts as a whole number.
SAMPLE_TOLERANCE = 1e-9


def delay_samples(delay: float, dt: float, rounding: DelayRounding = "exact") -> int:
    """Number of samples n that represents a transport delay.

    Args:
        delay: Transport delay tau in [s], >= 0.
        dt: Sampling period in [s], > 0.
        rounding: ``"exact"`` (default) requires tau / dt to be a whole number (to a relative
            :data:`SAMPLE_TOLERANCE`, which absorbs floating-point noise such as
            0.2 / 0.001 = 200.00000000000003); ``"nearest"`` rounds tau / dt to the nearest
            sample, half-way values upwards, so the realised delay n dt is within dt / 2 of tau.

    Returns:
        n >= 0.

    Raises:
        InputError: tau < 0 or not finite, dt <= 0, an unknown rounding mode, or (with
            ``"exact"``) tau not a multiple of dt.
    """
    if not (math.isfinite(dt) and dt > 0.0):
        raise InputError(f"sampling period dt must be finite and > 0 [s], got {dt}")
    if not (math.isfinite(delay) and delay >= 0.0):
        raise InputError(f"transport delay must be finite and >= 0 [s], got {delay}")
    ratio = delay / dt
    nearest = math.floor(ratio + 0.5)
    if rounding == "nearest":
        return nearest
    if rounding != "exact":
        raise InputError(f"rounding must be 'exact' or 'nearest', got {rounding!r}")
    if abs(ratio - nearest) > SAMPLE_TOLERANCE * max(1.0, ratio):
        raise InputError(
            f"delay {delay} s is {ratio:.6g} samples of dt = {dt} s, not a whole number; "
            "pick a multiple of dt or pass rounding='nearest'"
        )
    return nearest


class DelayLine:
    r"""Exact discrete transport delay of n = tau / dt samples (a ring buffer).

    ``push(x_k)`` returns :math:`x_{k-n}`; for k < n it returns the initial value. With n = 0
    the line is the identity: ``push`` returns the very object it was given. Values are
    scalars or arrays of one fixed shape (set by the first push); units are the caller's.

    Attributes:
        dt: Sampling period in [s].
        samples: Delay n in samples.
    """

    def __init__(self, delay: float, dt: float, *, initial: float | np.ndarray | None = None,
                 rounding: DelayRounding = "exact"):
        """Create an empty delay line.

        Args:
            delay: Transport delay tau in [s], >= 0.
            dt: Sampling period in [s].
            initial: Output for the first n pushes, broadcast to the shape of the first value;
                ``None`` (default) means zeros of that shape.
            rounding: How a tau that is not a multiple of dt is handled, see
                :func:`delay_samples`.
        """
        self.samples = delay_samples(delay, dt, rounding)
        self.dt = float(dt)
        self._requested = float(delay)
        if initial is not None:
            initial = np.array(initial, dtype=float)
            if not np.all(np.isfinite(initial)):
                raise InputError("initial value of the delay line holds NaN or inf values")
        self._initial = initial
        self._buffer: np.ndarray | None = None
        self._index = 0
        self._count = 0

    @property
    def delay(self) -> float:
        """Realised delay n dt in [s] (differs from the requested one only when rounded)."""
        return self.samples * self.dt

    @property
    def requested_delay(self) -> float:
        """Delay tau in [s] the line was asked for."""
        return self._requested

    def reset(self) -> None:
        """Empty the buffer: the next n pushes return the initial value again."""
        self._buffer = None
        self._index = 0
        self._count = 0

    def push(self, value: float | np.ndarray) -> float | np.ndarray:
        """Insert the sample x_k and return x_{k-n}.

        Args:
            value: The sample x_k, a float or an array (same shape at every push).

        Returns:
            x_{k-n} (the initial value while k < n): a float for scalar input, else a new
            array; with n = 0, ``value`` itself.

        Raises:
            InputError: ``value`` holds NaN or inf, or its shape changed.
        """
        array = np.asarray(value, dtype=float)
        if not np.all(np.isfinite(array)):
            raise InputError(
                f"delay line (n = {self.samples} samples) got NaN or inf at sample "
                f"{self._count} (0-based count of pushes since reset)"
            )
        self._count += 1
        if self.samples == 0:
            return value
        if self._buffer is None:
            self._buffer = self._allocate(array.shape)
        elif array.shape != self._buffer.shape[1:]:
            raise InputError(
                f"delay line holds samples of shape {self._buffer.shape[1:]}, "
                f"got shape {array.shape} at sample {self._count - 1}"
            )
        out = self._buffer[self._index].copy()
        self._buffer[self._index] = array
        self._index = (self._index + 1) % self.samples
        return float(out) if out.ndim == 0 else out

    def _allocate(self, shape: tuple[int, ...]) -> np.ndarray:
        buffer = np.zeros((self.samples, *shape))
        if self._initial is not None:
            try:
                buffer[...] = np.broadcast_to(self._initial, shape)
            except ValueError as exc:
                raise InputError(
                    f"initial value of shape {self._initial.shape} does not broadcast to the "
                    f"sample shape {shape}"
                ) from exc
        return buffer
