"""Sensor models that turn a simulated run into a measured log (``pusupu simulate --log``).

The log has the schema of :mod:`pusupu.measured_data`: the time, the six slider encoders
(quantised), the six q-axis currents (white noise) and six load cells between nut and slider
(a constant bias per cell and white noise), all at the run's ``record_dt``. The platform pose
is not logged (a real robot does not measure it); the loader recovers it from the encoders.
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .description.robot import Robot
from .errors import InputError
from .io import atomic_write_text

#: First line of every log pusupu writes (a comment the loader skips; marks the file as ours).
LOG_MARKER = "# pusupu sensor log"


@dataclass(frozen=True)
class SensorModels:
    """The sensors of a log.

    Attributes:
        encoder_counts: Motor encoder counts per revolution [-]; a slider reads in steps of
            lead / counts (2^17 on a 10 mm lead: 76 nm).
        current_noise: Standard deviation of the current measurement [A].
        load_cell_bias: Largest constant offset of a load cell [N]; each cell's bias is drawn
            uniform in [-bias, bias].
        load_cell_noise: Standard deviation of a load cell's white noise [N].
        seed: Seed of the biases and the noise.
    """

    encoder_counts: int = 2 ** 17
    current_noise: float = 0.005
    load_cell_bias: float = 0.2
    load_cell_noise: float = 0.5
    seed: int = 0

    def __post_init__(self) -> None:
        if self.encoder_counts < 1:
            raise InputError(f"encoder_counts must be >= 1, got {self.encoder_counts}")
        for name in ("current_noise", "load_cell_bias", "load_cell_noise"):
            if not getattr(self, name) >= 0:
                raise InputError(f"{name} must be >= 0, got {getattr(self, name)}")

    def to_dict(self) -> dict:
        """JSON-friendly dict."""
        return {"encoder_counts": self.encoder_counts, "current_noise_A": self.current_noise,
                "load_cell_bias_N": self.load_cell_bias,
                "load_cell_noise_N": self.load_cell_noise, "seed": self.seed}


def measure(robot: Robot, t: np.ndarray, sliders: np.ndarray, currents: np.ndarray,
            forces: np.ndarray, sensors: SensorModels) -> dict[str, np.ndarray]:
    """Measured signals from the true ones (each (M, 6), SI units): encoders, currents, cells."""
    rng = np.random.default_rng(sensors.seed)
    quantum = robot.params.motor.screw_lead / sensors.encoder_counts
    s = np.round(np.asarray(sliders) / quantum) * quantum
    i = np.asarray(currents) + sensors.current_noise * rng.standard_normal(np.shape(currents))
    bias = rng.uniform(-sensors.load_cell_bias, sensors.load_cell_bias, 6)
    F = np.asarray(forces) + bias + sensors.load_cell_noise * rng.standard_normal(
        np.shape(forces))
    return {"t": np.asarray(t), "s": s, "i": i, "F": F}


def write_log(path: str | Path, signals: dict[str, np.ndarray]) -> Path:
    """Write measured signals as a CSV log of the :mod:`pusupu.measured_data` schema.

    The file is written atomically (complete or not at all).
    """
    p = Path(path)
    header = ["t[s]", *(f"s{k}[m]" for k in range(1, 7)), *(f"i{k}[A]" for k in range(1, 7)),
              *(f"F{k}[N]" for k in range(1, 7))]
    data = np.column_stack([signals["t"], signals["s"], signals["i"], signals["F"]])
    buf = io.StringIO()
    buf.write(LOG_MARKER + "\n")
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    w.writerows([[repr(float(v)) for v in row] for row in data])
    return atomic_write_text(p, buf.getvalue())
