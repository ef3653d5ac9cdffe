r"""Where the delay bites: force-PI's stability limit in K_I at a transport delay, two ways.

The delay study's fuzzy-PI loop barely passes through the delay (its feedback is the T–S
estimate on a pose branches 1-5 hold), so its robustness to the Smith model proves nothing. The
force-PI loop does: branch 6's measured force is fed back, the command reaches the actuator
tau later. This study finds the integral gain at which that loop loses stability,

* **predicted** from the linear branch-6 loop: the PI (the controller's own discretisation,
  backward Euler, K_P fixed) on the delay-free branch-6 model
  (:func:`~pusupu.controllers.smith_model.branch6_linear_model`, exact zero-order hold) behind
  an exact delay of tau/dt samples; the limit is where the closed loop's spectral radius
  reaches 1 (:func:`~pusupu.controllers.smith_predictor.closed_loop`), by bisection. Beside it
  the continuous loop's phase margin, crossover and delay margin at each gain of the sweep, the
  delay as the exact :math:`e^{-j\omega\tau}` (numpy frequency response: python-control has
  no exact delay);
* **simulated** in the nonlinear closed loop (the whole robot, both force-PI's sensor path and
  the five position servos): the robot held at home, a 20 N step disturbance added to the
  branch-6 command (after the PI) at 0.5 s; a gain is unstable when the run diverges or the
  RMS of branch 6's force error over the last third exceeds both that over the middle third (a
  growing oscillation) and
  :data:`FLOOR` of the step (so that a settled loop's round-off is no growth); the limit by
  bisection.

They agree if branch 6 behaves like its linear model inside the loop; where they differ, the
inner position loops or the mechanism's coupling are why (the predicted model ignores both).
"""

from __future__ import annotations

import dataclasses
import math
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from ..controllers.delay import delay_samples
from ..controllers.pid import PIController, PIGains
from ..controllers.smith_model import branch6_continuous, branch6_linear_model
from ..controllers.smith_predictor import closed_loop, spectral_radius
from ..description.robot import Robot
from ..errors import DivergenceError, InputError
from ..simulation import SimulationSettings, simulate

#: The force step that excites the simulated loop: (time [s], amplitude [N]).
STEP = (0.5, 20.0)
#: Relative width at which the bisections stop [-].
RTOL = 0.01
#: Share of the step below which a last-third RMS error counts as settled [-].
FLOOR = 0.05


@dataclass(frozen=True)
class MarginRow:
    """The linear loop at one integral gain, and the simulated run beside it.

    Attributes:
        ki: Integral gain [1/s].
        crossover: Gain-crossover frequency of the continuous loop [rad/s] (NaN if none).
        phase_margin: Phase margin [deg] (NaN without a crossover).
        delay_margin: Extra delay the loop tolerates, phase margin / crossover [s].
        spectral_radius: Of the discrete closed loop with the exact delay [-].
        growth: Simulated RMS error ratio, last over middle third [-] (inf: diverged).
        last_rms: Simulated RMS error over the last third [N] (inf: diverged).
        unstable: Whether the simulated run diverged or grew (see the module doc).
    """

    ki: float
    crossover: float
    phase_margin: float
    delay_margin: float
    spectral_radius: float
    growth: float
    last_rms: float
    unstable: bool

    def to_dict(self) -> dict:
        """Plain dict; NaN and inf as ``None``."""
        return {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                for k, v in dataclasses.asdict(self).items()}


@dataclass(frozen=True)
class DelayLimitStudy:
    """Force-PI's K_I stability limit at one delay, predicted and simulated.

    Attributes:
        delay: Transport delay in the branch-6 command [s].
        kp: Proportional gain, fixed [-].
        ki_limit_predicted: Limit of the linear branch-6 loop [1/s].
        ki_limit_simulated: Limit of the nonlinear closed loop [1/s].
        quarter_wave: pi / (2 tau), the first estimate for a small K_P [1/s].
        rows: The sweep (linear margins and simulated growth per gain).
    """

    delay: float
    kp: float
    ki_limit_predicted: float
    ki_limit_simulated: float
    quarter_wave: float
    rows: tuple[MarginRow, ...]

    @property
    def relative_difference(self) -> float:
        """(simulated - predicted) / predicted [-]."""
        return (self.ki_limit_simulated - self.ki_limit_predicted) / self.ki_limit_predicted

    def table(self) -> str:
        """Markdown table of the sweep, the two limits under it."""
        lines = ["| K_I [1/s] | crossover [rad/s] | phase margin [deg] | delay margin [s] | "
                 "spectral radius | simulated growth | last-third RMS [N] | simulated |",
                 "|---|---|---|---|---|---|---|---|"]
        for r in self.rows:
            lines.append(f"| {r.ki:.3g} | {r.crossover:.3g} | {r.phase_margin:.1f} | "
                         f"{r.delay_margin:.3g} | {r.spectral_radius:.5f} | {r.growth:.3g} | "
                         f"{r.last_rms:.3g} | {'unstable' if r.unstable else 'stable'} |")
        lines.append(f"\nK_I limit at tau = {self.delay:g} s, K_P = {self.kp:g}: predicted "
                     f"{self.ki_limit_predicted:.3g} 1/s, simulated {self.ki_limit_simulated:.3g}"
                     f" 1/s ({100 * self.relative_difference:+.1f} %); pi / (2 tau) = "
                     f"{self.quarter_wave:.3g} 1/s.")
        return "\n".join(lines)

    def to_dict(self) -> dict:
        """JSON-friendly dict with the keys ``ki_limit_predicted``, ``ki_limit_simulated``."""
        return {"delay_s": self.delay, "kp": self.kp,
                "ki_limit_predicted": self.ki_limit_predicted,
                "ki_limit_simulated": self.ki_limit_simulated,
                "relative_difference": self.relative_difference,
                "quarter_wave_ki": self.quarter_wave, "sweep": [r.to_dict() for r in self.rows]}


def _margins(robot: Robot, kp: float, ki: float, delay: float) -> tuple[float, float, float]:
    """(crossover [rad/s], phase margin [deg], delay margin [s]) of C(s) G(s) e^{-s tau}."""
    A, b, c, d = branch6_continuous(robot)
    w = np.logspace(-3, 4, 4000)
    eye = np.eye(A.shape[0])
    # One batched solve over the frequencies (numpy calls the same gesv per matrix).
    g = (c @ np.linalg.solve(1j * w[:, None, None] * eye - A, np.broadcast_to(b, (w.size,
                                                                               *b.shape)))
         + d)[:, 0, 0]
    loop = (kp + ki / (1j * w)) * g * np.exp(-1j * w * delay)
    mag = np.abs(loop)
    cross = np.flatnonzero((mag[:-1] >= 1.0) & (mag[1:] < 1.0))
    if cross.size == 0:
        return math.nan, math.nan, math.nan
    i = int(cross[0])
    f = (0.0 - np.log(mag[i])) / (np.log(mag[i + 1]) - np.log(mag[i]))
    wc = float(np.exp(np.log(w[i]) + f * (np.log(w[i + 1]) - np.log(w[i]))))
    gc = (c @ np.linalg.solve(1j * wc * eye - A, b) + d)[0, 0]
    lc = (kp + ki / (1j * wc)) * gc * np.exp(-1j * wc * delay)
    pm = 180.0 + math.degrees(math.atan2(lc.imag, lc.real))
    pm = (pm + 180.0) % 360.0 - 180.0
    return wc, pm, math.radians(pm) / wc


def _radius(robot: Robot, kp: float, ki: float, delay: float, dt: float) -> float:
    plant = branch6_linear_model(robot, dt)
    pi = PIController(PIGains(kp=kp, ki=ki), dt)
    return spectral_radius(closed_loop(plant, pi.to_state_space(), delay_samples(delay, dt)))


def tuned_robot(robot: Robot, kp: float, ki: float) -> Robot:
    """``robot`` with force-PI's gains K_P [-] and K_I [1/s] replaced."""
    p = robot.params
    gains = dataclasses.replace(p.controller, force_kp=kp, force_ki=ki)
    return Robot.from_params(dataclasses.replace(p, controller=gains))


def predicted_limit(robot: Robot, kp: float, delay: float, dt: float) -> float:
    """The linear loop's K_I limit [1/s] at K_P ``kp``, ``delay`` [s] and period ``dt`` [s].

    Raises:
        InputError: A delay <= 0, or the loop stable up to 100 pi / (2 tau).
    """
    if not delay > 0.0:
        raise InputError(f"predicted_limit: delay must be > 0 s, got {delay!r}")
    quarter = math.pi / (2.0 * delay)
    hi = quarter
    while _radius(robot, kp, hi, delay, dt) < 1.0:
        hi *= 2.0
        if hi > 100.0 * quarter:
            raise InputError(f"delay_limit_study: the linear loop is stable up to K_I = {hi:g}")
    return _bisect(lambda ki: _radius(robot, kp, ki, delay, dt) >= 1.0, 0.0, hi)


def _growth(robot: Robot, kp: float, ki: float, delay: float, base: SimulationSettings,
            engine: str | None) -> tuple[float, float, bool]:
    """(growth, last-third RMS [N], unstable) of the simulated step response."""
    tuned = tuned_robot(robot, kp, ki)
    s = dataclasses.replace(base, controller="force-pi", delay=delay, trajectory="hold",
                            excitation6=STEP)
    try:
        r = simulate(tuned, s, engine=engine)
    except DivergenceError:
        return math.inf, math.inf, True
    # The step enters after the PI: a disturbance the loop rejects, so the error is F6 - F6*.
    e = r.forces_actual[:, 5] - r.forces_theory[:, 5]
    n = e.size // 3
    middle = float(np.sqrt(np.mean(e[n:2 * n] ** 2)))
    last = float(np.sqrt(np.mean(e[2 * n:] ** 2)))
    growth = last / middle if middle > 0 else math.inf
    return growth, last, growth > 1.0 and last > FLOOR * abs(STEP[1])


def _bisect(unstable, lo: float, hi: float) -> float:
    """The boundary between a stable ``lo`` and an unstable ``hi`` to :data:`RTOL`."""
    while hi - lo > RTOL * hi:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if unstable(mid) else (mid, hi)
    return 0.5 * (lo + hi)


def delay_limit_study(robot: Robot, delay: float = 0.2, kp: float | None = None,
                      sweep: tuple[float, ...] | None = None,
                      base: SimulationSettings | None = None,
                      engine: str | None = None) -> DelayLimitStudy:
    """Force-PI's K_I limit at ``delay``, from the linear loop and from the nonlinear one.

    Args:
        robot: The robot (its force-PI K_P is used unless ``kp`` is given).
        delay: Transport delay in the branch-6 command [s], > 0.
        kp: Proportional gain [-]; ``None``: the robot's ``force_kp``.
        sweep: Integral gains [1/s] of the margin table; ``None``: the robot's K_I, and 0.5, 1,
            1.5 and 2 times pi / (2 tau).
        base: Other settings (dt, duration: default 6 s, ``delay_channel``: the delay in the
            command or in the measurement; the linear loop's stability is the same for both,
            its characteristic equation does not depend on where the delay sits); the
            controller, delay, trajectory and the excitation step are set here.
        engine: Closed-loop engine.

    Raises:
        InputError: A delay <= 0, or no unstable gain below 100 pi / (2 tau).
    """
    if not delay > 0.0:
        raise InputError(f"delay_limit_study: delay must be > 0 s, got {delay!r}")
    b = base if base is not None else SimulationSettings()
    if b.duration is None:
        b = dataclasses.replace(b, duration=6.0)
    kp = robot.params.controller.force_kp if kp is None else float(kp)
    quarter = math.pi / (2.0 * delay)
    predicted = predicted_limit(robot, kp, delay, b.dt)
    gains = sweep if sweep is not None else (robot.params.controller.force_ki,
                                             *(f * quarter for f in (0.5, 1.0, 1.5, 2.0)))
    # The sweep's runs are independent of the bisection's chain: one worker thread runs them
    # beside it (the compiled loop releases the GIL; each run is its single simulate() call).
    with ThreadPoolExecutor(max_workers=1, thread_name_prefix="pusupu-sweep") as pool:
        sweep_runs = [pool.submit(_growth, robot, kp, ki, delay, b, engine) for ki in gains]
        try:
            hi_sim = 2.0 * predicted
            while not _growth(robot, kp, hi_sim, delay, b, engine)[2]:
                hi_sim *= 1.5
                if hi_sim > 100.0 * quarter:
                    raise InputError(f"delay_limit_study: the simulated loop is stable up to "
                                     f"K_I = {hi_sim:g}")
            simulated = _bisect(lambda ki: _growth(robot, kp, ki, delay, b, engine)[2], 0.0,
                                hi_sim)
        except BaseException:
            for f in sweep_runs:
                f.cancel()
            raise
        growths = [f.result() for f in sweep_runs]
    rows = tuple(MarginRow(float(ki), *_margins(robot, kp, ki, delay),
                           _radius(robot, kp, ki, delay, b.dt), *g)
                 for ki, g in zip(gains, growths, strict=True))
    return DelayLimitStudy(delay=float(delay), kp=kp, ki_limit_predicted=predicted,
                           ki_limit_simulated=simulated, quarter_wave=quarter, rows=rows)
