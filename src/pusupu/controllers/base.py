"""The common interface of every discrete-time controller in pusupu."""

from __future__ import annotations

import abc

import numpy as np


class Controller(abc.ABC):
    """A discrete-time controller sampled every ``dt`` seconds.

    Subclasses hold their own state (integrators, buffers), restore it in :meth:`reset`, and
    advance it by one sample in :meth:`step`. Signals are numpy arrays (one entry per channel,
    e.g. per branch) or floats; each subclass documents its inputs and units.

    Attributes:
        dt: Control period in [s].
    """

    dt: float

    @abc.abstractmethod
    def reset(self) -> None:
        """Restore the initial state (integrators at their initial value, buffers empty)."""

    @abc.abstractmethod
    def step(self, reference: np.ndarray | float, measurement: np.ndarray | float,
             *extra: np.ndarray | float) -> np.ndarray | float:
        """Advance one sample and return the command.

        Args:
            reference: Set point (units per subclass).
            measurement: Measured value (units per subclass).
            *extra: Further measured signals a subclass needs (e.g. a velocity).

        Returns:
            The command for the next ``dt`` seconds (held constant by the caller).
        """
