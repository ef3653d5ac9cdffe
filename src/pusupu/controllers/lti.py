r"""A discrete linear time-invariant model :math:`x_{k+1} = A x_k + B u_k,\ y_k = C x_k + D u_k`."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import signal

from ..errors import InputError


def _matrix(name: str, value: object) -> np.ndarray:
    """Return ``value`` as a read-only 2-D float array, or raise :class:`InputError`."""
    array = np.array(value, dtype=float, copy=True)
    if array.ndim != 2:
        raise InputError(f"state-space matrix {name} must be 2-D, got shape {array.shape}")
    if not np.all(np.isfinite(array)):
        raise InputError(f"state-space matrix {name} holds NaN or inf values")
    array.setflags(write=False)
    return array


@dataclass(frozen=True, eq=False)
class DiscreteStateSpace:
    r"""A discrete LTI model sampled every ``dt`` seconds.

    :math:`x_{k+1} = A x_k + B u_k`, :math:`y_k = C x_k + D u_k`. The matrices are stored as
    read-only float arrays. Units are those of the signals the caller models.

    Attributes:
        a: State matrix of shape (n, n).
        b: Input matrix of shape (n, m).
        c: Output matrix of shape (p, n).
        d: Feedthrough matrix of shape (p, m).
        dt: Sampling period in [s].
    """

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    d: np.ndarray
    dt: float

    def __post_init__(self) -> None:
        a, b, c, d = (_matrix(name, getattr(self, name)) for name in "abcd")
        n = a.shape[0]
        if a.shape != (n, n) or b.shape[0] != n or c.shape[1] != n or d.shape != (
            c.shape[0],
            b.shape[1],
        ):
            raise InputError(
                "inconsistent state-space shapes: "
                f"A {a.shape}, B {b.shape}, C {c.shape}, D {d.shape}; "
                "expected A (n, n), B (n, m), C (p, n), D (p, m)"
            )
        if not (math.isfinite(self.dt) and self.dt > 0.0):
            raise InputError(f"sampling period dt must be finite and > 0 [s], got {self.dt}")
        for name, value in (("a", a), ("b", b), ("c", c), ("d", d)):
            object.__setattr__(self, name, value)
        object.__setattr__(self, "dt", float(self.dt))

    @classmethod
    def from_continuous(cls, a: object, b: object, c: object, d: object,
                        dt: float) -> DiscreteStateSpace:
        """Sample a continuous state-space model exactly under a zero-order hold.

        Args:
            a: Continuous state matrix of shape (n, n) in [1/s].
            b: Input matrix of shape (n, m).
            c: Output matrix of shape (p, n).
            d: Feedthrough matrix of shape (p, m).
            dt: Sampling period in [s].

        Returns:
            The ZOH-equivalent discrete model (``scipy.signal.cont2discrete``, method "zoh").
        """
        if not (math.isfinite(dt) and dt > 0.0):
            raise InputError(f"sampling period dt must be finite and > 0 [s], got {dt}")
        mats = (_matrix("A", a), _matrix("B", b), _matrix("C", c), _matrix("D", d))
        ad, bd, cd, dd, _ = signal.cont2discrete(mats, dt, method="zoh")
        return cls(ad, bd, cd, dd, dt)

    @classmethod
    def from_transfer_function(cls, num: Sequence[float], den: Sequence[float],
                               dt: float) -> DiscreteStateSpace:
        """Sample a continuous SISO transfer function num(s)/den(s) exactly under a ZOH.

        Args:
            num: Numerator coefficients, highest power of s first.
            den: Denominator coefficients, highest power of s first.
            dt: Sampling period in [s].

        Returns:
            The ZOH-equivalent discrete model, one input and one output.
        """
        a, b, c, d = signal.tf2ss(num, den)
        return cls.from_continuous(a, b, c, d, dt)

    @property
    def n_states(self) -> int:
        """Number of states n."""
        return self.a.shape[0]

    @property
    def n_inputs(self) -> int:
        """Number of inputs m."""
        return self.b.shape[1]

    @property
    def n_outputs(self) -> int:
        """Number of outputs p."""
        return self.c.shape[0]

    @property
    def strictly_proper(self) -> bool:
        """True when D is zero, i.e. y_k depends on inputs up to sample k - 1 only."""
        return not np.any(self.d)

    def scaled(self, gain: float | np.ndarray) -> DiscreteStateSpace:
        """Return the model with its outputs multiplied by ``gain``.

        Args:
            gain: Output gain, a float or an array of shape (p,) (one factor per output).

        Returns:
            The model with C and D scaled row by row (same poles, gain times the DC gain).

        Raises:
            InputError: ``gain`` is not real, or not broadcastable to one factor per output.
        """
        try:
            g = np.broadcast_to(np.asarray(gain, dtype=float), (self.n_outputs,))[:, None]
        except (TypeError, ValueError) as exc:
            raise InputError(f"gain: expected a real number or {self.n_outputs} of them (one "
                             f"per output), got {gain!r}") from exc
        return DiscreteStateSpace(self.a, self.b, g * self.c, g * self.d, self.dt)

    def dc_gain(self) -> np.ndarray:
        """Steady-state gain C (I - A)^-1 B + D of shape (p, m)."""
        eye = np.eye(self.n_states)
        return self.c @ np.linalg.solve(eye - self.a, self.b) + self.d
