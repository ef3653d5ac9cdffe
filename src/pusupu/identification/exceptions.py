"""Errors and warnings of the T-S fuzzy identification layer."""

from __future__ import annotations

from ..errors import PusupuError


class IdentificationError(PusupuError, ValueError):
    """The identification problem is mis-configured or cannot be posed on the given data.

    Raised for invalid partitions, unknown methods or t-norms, a constant output, all inputs
    constant, or fewer samples than parameters for an unregularised least-squares fit. The
    message says what is wrong and what to change.
    """


class IdentificationWarning(UserWarning):
    """Base class of the warnings of the identification layer."""


class ExtrapolationWarning(IdentificationWarning):
    """An input is outside the training range; it was clamped to the range.

    The message names the input and the excess in the input's own units. In a control loop,
    silence it with ``warnings.simplefilter("ignore", ExtrapolationWarning)`` once the
    behaviour is understood: each warning costs a few microseconds.
    """


class ConstantInputWarning(IdentificationWarning):
    """An input column was constant in the training data and was dropped from the model."""


class UnderdeterminedWarning(IdentificationWarning):
    """There are fewer samples than consequent parameters; the ridge term decides the rest."""


class UncoveredInputWarning(IdentificationWarning):
    """A sample fires no stored rule; the nearest stored rule's local model was used."""
