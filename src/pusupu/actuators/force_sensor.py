r"""The branch-6 force sensor: first-order low-pass, bias, white noise and quantisation.

A strain-gauge load cell (or a piezoelectric force link) between the ball-screw nut and the
slider reads the screw force :math:`F` [N]. The model, in the order the signal passes
through a real measuring chain:

1. **Dynamics**: a first-order low-pass of bandwidth :math:`f_c` [Hz] (time constant
   :math:`\tau = 1 / (2\pi f_c)`), discretised exactly for an input held over each control
   period (the screw force of a step is its step mean): :math:`y_{k+1} = a\,y_k +
   (1 - a)\,F_k` with :math:`a = e^{-dt/\tau}`. A unit step therefore reads
   :math:`1 - e^{-k\,dt/\tau}` at the k-th sample, the continuous response exactly.
   ``bandwidth = 0`` means no filter (the ideal sensor reads :math:`F_k` itself).
2. **Bias**: a constant offset :math:`b` [N] (zero error, drift over the run neglected).
3. **Noise**: white Gaussian noise of standard deviation ``force_noise`` [N], pre-drawn by the
   scenario builder so that both engines see the same numbers.
4. **Quantisation**: rounding to the nearest multiple of the step :math:`q` [N] (an ADC;
   ties to even, numpy's ``rint`` and C's ``nearbyint``); 0 means none.

The sensor is sampled at the start of each control period and holds the force of the previous
step (1 ms old), as the ideal sensor did before this model existed; with every option off it
returns ``F_k + noise_k`` bit for bit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..schema import Option

_BANDWIDTH = Option("ForceSensor.bandwidth", float, unit="Hz", minimum=0.0)
_BIAS = Option("ForceSensor.bias", float, unit="N")
_QUANTUM = Option("ForceSensor.quantum", float, unit="N", minimum=0.0)
_GAIN = Option("ForceSensor.gain", float, unit="-", minimum=0.0, strict=True)
_DT = Option("ForceSensor.dt", float, unit="s", minimum=0.0, strict=True)


@dataclass(frozen=True)
class SensorSpec:
    """A force sensor's constants, as the engines read them.

    Attributes:
        pole: Discrete pole a = exp(-2 pi f_c dt) of the low-pass [-]; 0 means no filter.
        bias: Constant offset [N].
        quantum: Quantisation step [N] (0: none).
        gain: Gain on the (filtered) force [-] (1: calibrated).
    """

    pole: float = 0.0
    bias: float = 0.0
    quantum: float = 0.0
    gain: float = 1.0

    @classmethod
    def from_bandwidth(cls, bandwidth: float, dt: float, bias: float = 0.0,
                       quantum: float = 0.0, gain: float = 1.0) -> SensorSpec:
        """The sensor of a bandwidth [Hz], bias [N], step [N] and gain [-] at period dt [s].

        A bandwidth of 0 means no filter.

        Raises:
            SettingError: A negative bandwidth or step, a gain <= 0, a non-finite value or
                dt <= 0.
        """
        bandwidth, dt = _BANDWIDTH.check(bandwidth), _DT.check(dt)
        pole = math.exp(-2.0 * math.pi * bandwidth * dt) if bandwidth > 0 else 0.0
        return cls(pole=pole, bias=_BIAS.check(bias), quantum=_QUANTUM.check(quantum),
                   gain=_GAIN.check(gain))

    @property
    def filtered(self) -> bool:
        """Whether the low-pass is on."""
        return self.pole > 0.0

    @property
    def ideal(self) -> bool:
        """No filter, bias or quantisation (the noise is the scenario's, separately)."""
        return (not self.filtered and self.bias == 0.0 and self.quantum == 0.0
                and self.gain == 1.0)


class ForceSensor:
    """The measuring chain of :class:`SensorSpec`, stepped once per control period.

    Args:
        spec: The sensor's constants.
        initial: The force the sensor has settled on before t = 0 [N] (the static force).
    """

    def __init__(self, spec: SensorSpec, initial: float):
        self.spec = spec
        self._a = float(spec.pole)
        self._b = 1.0 - self._a
        self.state = float(initial)

    def read(self, force: float, noise: float) -> float:
        """The reading [N] at the start of a step: ``force`` is the last step's screw force."""
        s = self.spec
        x = self.state if s.filtered else force
        if s.gain != 1.0:
            x = s.gain * x
        y = x + noise
        if s.bias != 0.0:
            y = y + s.bias
        if s.quantum > 0.0:
            y = s.quantum * float(np.rint(y / s.quantum))
        return y

    def update(self, force: float) -> None:
        """Feed the screw force of the step just computed [N] through the low-pass."""
        if self.spec.filtered:
            self.state = self._a * self.state + self._b * force
