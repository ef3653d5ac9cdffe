"""Sensor models that turn a simulated run into a measured log (``pusupu simulate --log``).

The log has the schema of :mod:`pusupu.measured_data`: the time, the six slider encoders
(quantised), the six q-axis currents (white noise) and six load cells between nut and slider
(a constant bias per cell and white noise), all at the run's ``record_dt``. The platform pose
is not logged (a real robot does not measure it); the loader recovers it from the encoders.
"""

from __future__ import annotations

import csv
import io
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .description.robot import Robot
from .dynamics import KaneModel
from .errors import InputError
from .io import atomic_write_text
from .measured_data import MeasuredData, load_measured_data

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


#: Sensors that measure exactly (2^52 counts: the encoders' quantum is below double precision
#: at the stroke; no current or load-cell noise or bias).
IDEAL_SENSORS = SensorModels(encoder_counts=2 ** 52, current_noise=0.0, load_cell_bias=0.0,
                             load_cell_noise=0.0)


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


@dataclass(frozen=True)
class NoiseFloor:
    """What the sensors' noise adds to a model's residual on a log, and that residual.

    Attributes:
        floor: RMS per branch (6,) [N] of the noise's own contribution: the residual of the
            model on the log minus its residual on the same run measured by ideal sensors,
            both through the loader's filter and projected off n. It holds the load cells'
            bias and white noise through the smoother and the encoders' quantum through the
            differentiators and the model.
        rmse: The model's RMS residual per branch (6,) [N] on the log.
        ideal_rmse: Its RMS residual per branch (6,) [N] on the ideal log (model and filter
            error, no noise).
        corr_acceleration: Correlation per branch (6,) of the residual with the slider's
            acceleration [-].
        corr_velocity: Same with the slider's velocity [-].
    """

    floor: np.ndarray
    rmse: np.ndarray
    ideal_rmse: np.ndarray
    corr_acceleration: np.ndarray
    corr_velocity: np.ndarray

    @property
    def ratio(self) -> float:
        """Mean residual over mean floor [-]."""
        return float(self.rmse.mean() / self.floor.mean())

    def to_dict(self) -> dict:
        """JSON-friendly dict."""
        return {"floor_N": self.floor.tolist(), "mean_floor_N": float(self.floor.mean()),
                "rmse_N": self.rmse.tolist(), "mean_rmse_N": float(self.rmse.mean()),
                "ideal_sensors_rmse_N": self.ideal_rmse.tolist(),
                "mean_ideal_sensors_rmse_N": float(self.ideal_rmse.mean()),
                "ratio": self.ratio,
                "residual_correlation": {"slider_acceleration": self.corr_acceleration.tolist(),
                                         "slider_velocity": self.corr_velocity.tolist()}}


def noise_floor(robot: Robot, t: np.ndarray, sliders: np.ndarray, currents: np.ndarray,
                forces: np.ndarray, sensors: SensorModels,
                predict: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray],
                window: int, order: int) -> NoiseFloor:
    """The noise floor of a run's log for a model, and the model's residual there.

    The run is measured twice, by ``sensors`` and by :data:`IDEAL_SENSORS`; both logs go
    through the file and the loader (:func:`~pusupu.measured_data.load_measured_data`) with
    the same filter. Residuals are of the forces projected off n, as
    ``identify --data`` scores them.

    Args:
        robot: The model robot.
        t: The run's times (M,) [s].
        sliders: Its true slider positions (M, 6) [m].
        currents: Its true currents (M, 6) [A].
        forces: Its true screw forces (M, 6) [N].
        sensors: The log's sensors.
        predict: The model: (pose, rate, acceleration), each (N, 5), to forces (N, 6) [N].
        window: Savitzky–Golay window [samples].
        order: Its order.
    """
    kane = KaneModel(robot)

    def residual(log: MeasuredData) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        _, _, mot = kane.generalized_forces(log.poses, log.vel, log.acc)
        n = kane.inverse_dynamics(log.poses, log.vel, log.acc).internal_direction
        e = log.forces - predict(log.poses, log.vel, log.acc)
        return e - np.einsum("nk,nk->n", e, n)[:, None] * n, mot.sliders_ddot, mot.sliders_dot

    with tempfile.TemporaryDirectory(prefix="pusupu-floor-") as tmp:
        out = []
        for name, sens in (("noisy", sensors), ("ideal", IDEAL_SENSORS)):
            path = Path(tmp) / f"{name}.csv"
            write_log(path, measure(robot, t, sliders, currents, forces, sens))
            out.append(residual(load_measured_data(path, robot, window, order)))
    (r, acc, vel), (r0, _, _) = out

    def rms(x: np.ndarray) -> np.ndarray:
        return np.sqrt(np.mean(x * x, axis=0))

    def corr(x: np.ndarray) -> np.ndarray:
        return np.array([np.corrcoef(r[:, i], x[:, i])[0, 1] for i in range(6)])

    return NoiseFloor(floor=rms(r - r0), rmse=rms(r), ideal_rmse=rms(r0),
                      corr_acceleration=corr(acc), corr_velocity=corr(vel))
