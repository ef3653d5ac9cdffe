"""The reference engine: the one closed loop of a :class:`~pusupu.simulation.Scenario`, any plant.

Readable, one control period per :meth:`ClosedLoop.step`, built from the project's own blocks
(:class:`~pusupu.actuators.ActuatorBank`, :class:`~pusupu.controllers.ForceController`,
:class:`~pusupu.controllers.SmithPredictor`, :class:`~pusupu.controllers.DelayLine`, the
T–S :class:`~pusupu.identification.rule_tables.RuleTables`) around a
:class:`~pusupu.simulation.plants.Plant`: Pinocchio's constrained dynamics by default, MuJoCo
with ``SimulationSettings(plant="mujoco")``, or any object of the protocol. The compiled engine
(:mod:`pusupu.simulation.engines.core`) must reproduce it on the Pinocchio plant;
``tests/test_core_engine.py`` holds the two together.
"""

from __future__ import annotations

import sys

import numpy as np

from ...actuators import ActuatorBank, ForceSensor, Transmission
from ...controllers.base import Controller
from ...controllers.delay import DelayLine
from ...controllers.force import ForceController, ForceGains, OffsetController
from ...controllers.lti import DiscreteStateSpace
from ...controllers.smith_predictor import SmithPredictor
from ..plants import Plant, make_plant
from ..recording import Divergence, EngineOutput, Recorder
from ..scenario import Scenario


def branch6_controller(sc: Scenario) -> Controller:
    """The branch-6 law of a scenario as a controller: the force PI, in a Smith predictor if any."""
    b6 = sc.branch6
    law = ForceController(ForceGains(kp=b6.law.kp, ki=b6.law.ki), sc.dt, entry=b6.law.entry,
                          initial_integral=b6.law.initial_integral)
    if b6.smith is None:
        return law
    sm = b6.smith
    model = DiscreteStateSpace(sm.a, sm.b, sm.c, np.zeros((1, 1)), sc.dt)
    return SmithPredictor(OffsetController(law, sm.offset), model, sm.delay_samples * sc.dt,
                          rounding="nearest", error_filter=sm.error_filter)


class ClosedLoop:
    """A scenario's controllers around a plant, advanced one control period per :meth:`step`.

    Args:
        sc: The scenario.
        plant: The plant, at rest at the scenario's initial state (default:
            :func:`~pusupu.simulation.plants.make_plant` of ``sc.settings.plant``).

    Attributes:
        scenario: The scenario.
        plant: The plant stepped.
        k: Control periods taken.
    """

    def __init__(self, sc: Scenario, plant: Plant | None = None):
        self.scenario = sc
        self.plant = make_plant(sc) if plant is None else plant
        b6 = sc.branch6
        self._act = ActuatorBank.from_matrices(sc.actuators, sc.actuator_state)
        self._m_rot_dt = sc.plant.rotor_inertia / sc.dt
        self._ctl = branch6_controller(sc)
        self._servoed = sc.actuators.position_branches
        self._saturation = sc.actuators.current_limit is not None
        self._tr = (None if sc.transmission is None else
                    Transmission(sc.transmission, self.plant.sliders(), sc.initial_forces))
        self._internal = (None if sc.internal is None else ForceController(
            ForceGains(kp=sc.internal.kp, ki=sc.internal.ki), sc.dt, entry="current"))
        self._line = (DelayLine(b6.delay.samples * sc.dt, sc.dt, initial=b6.delay.initial,
                                rounding="nearest") if b6.delay is not None else None)
        fd = b6.feedback_delay
        self._fb_line = (DelayLine(fd.samples * sc.dt, sc.dt, initial=fd.initial,
                                   rounding="nearest") if fd is not None else None)
        self._measure = b6.feedback == "measured"
        self._sensor = ForceSensor(b6.sensor, float(sc.initial_forces[5]))
        self.k = 0
        self._forces = sc.initial_forces.copy()
        self._currents = self._forces / sc.actuators.force_per_amp
        # The branch-6 force command, or the internal-force command along n when all six
        # sliders are servoed (none at rest: the servos hold the static forces).
        self._cmd = float(sc.initial_forces[5]) if self._servoed == 5 else 0.0
        self._record_fb = sc.record_feedback
        self._rec = Recorder(sc.n_records, sc.record_feedback)
        pl = self.plant
        self._rec.add(0.0, pl.pose(), pl.sliders(), self._forces, self._cmd, self._currents,
                      pl.closure_gap())

    @property
    def branch6_controller(self) -> Controller:
        """Branch 6's controller (the force PI, or the Smith predictor around it)."""
        return self._ctl

    def step(self) -> None:
        """Advance one control period and record when it is a recording instant.

        Raises:
            Divergence: A non-finite state, or a force, current or closure gap past its bound.
        """
        sc, pl = self.scenario, self.plant
        k = self.k
        k1 = k + 1
        sl, vs = pl.sliders(), pl.slider_velocities()
        tr = self._tr
        # What the drives' encoders read: the sliders, or the motor sides through a spring.
        enc, enc_rate = (sl, vs) if tr is None else (tr.position, tr.rate)
        speed = sc.speed_ref
        if self._servoed == 6:  # all six sliders servoed; an internal-force PI along n or none
            extra = None
            if self._internal is not None:
                law = sc.internal
                assert law is not None
                n = law.direction[k]
                lam = self._internal.step(law.reference[k1], float(n @ self._forces))
                extra = lam * n
                self._cmd = float(lam)
            f0 = self._act.prepare(sc.slider_ref[k1], enc, 0.0,
                                   speed[k1] if speed is not None else None, extra)
        else:
            f0 = self._hybrid_forces(k, enc)
        damping = None
        if self._saturation:  # the drives' limits at the start velocity (ActuatorBank.limit)
            f0 = self._act.limit(enc_rate)
            if self._act.saturated.any():
                damping = self._act.step_gain
                self._rec.saturated(k1 * sc.dt, self._act.saturated)
        if tr is not None:  # the springs turn the drives' force into the sliders'
            f0, gain = tr.prepare(f0, self._act.step_gain if damping is not None
                                  else sc.actuators.velocity_gain, sl)
            damping = gain if damping is not None else None
        self._advance(f0, vs, k1, damping)
        if self._record_fb and k % sc.record_every == 0:  # y_fb of a recording instant's step
            smith = self._ctl
            assert isinstance(smith, SmithPredictor)
            self._rec.feedback(float(smith.feedback[0]), float(smith.model_output[0]))

    def _hybrid_forces(self, k: int, sl: np.ndarray) -> np.ndarray:
        """f0 of the paper's hybrid scheme: branches 1-5 servoed, branch 6 its force law."""
        sc, pl, b6, rec = self.scenario, self.plant, self.scenario.branch6, self._rec
        k1 = k + 1
        # Branch 6: force controller (model and sensor read at the start of the step).
        estimate = None
        tables = b6.tables
        if tables is not None:
            pose = pl.pose()
            estimate, clamped, uncovered = tables.evaluate(pose)
            if clamped:
                rec.clamped(tables.excess(pose))
            if uncovered:
                rec.uncovered_steps += 1
        elif b6.model_fn is not None:
            estimate = float(b6.model_fn(pl.pose()))
        measured = self._sensor.read(self._forces[5], b6.noise[k]) if self._measure else None
        ref, fb, ff = b6.law_inputs(k1, estimate, measured)
        if self._fb_line is not None:  # delay_channel "measurement": the feedback arrives late
            fb = float(self._fb_line.push(fb))
        u = self._ctl.step(ref, fb, ff)
        cmd = float(u) + b6.offset + b6.inertia[k1]
        cmd += b6.excitation[k1]
        self._cmd = float(self._line.push(cmd)) if self._line is not None else cmd
        speed = sc.speed_ref
        return self._act.prepare(sc.slider_ref[k1], sl[:5], self._cmd,
                                 speed[k1] if speed is not None else None)

    def _advance(self, f0: np.ndarray, vs: np.ndarray, k1: int,
                 damping: np.ndarray | None) -> None:
        """The plant's step, the actuators' commit, the checks and the record."""
        sc, pl, rec = self.scenario, self.plant, self._rec
        wrench = sc.wrench
        pl.step(f0, damping, None if wrench is None else wrench[k1 - 1])
        vs_new = pl.slider_velocities()
        if self._tr is None:
            f_em, self._currents = self._act.commit(vs_new)
            self._forces = f_em - self._m_rot_dt * (vs_new - vs)
        else:  # the motor sides' new rates drive the servos; the springs' force is the screw's
            u_new, self._forces = self._tr.commit(vs_new)
            self._currents = self._act.commit(u_new)[1]
        self._sensor.update(self._forces[5])
        self.k = k1
        t1 = k1 * sc.dt
        forces, currents = self._forces, self._currents
        fmax = float(np.abs(forces).max())
        if not np.isfinite(fmax):  # with the plant's own reason when it has one
            raise Divergence(t1, "state", np.nan, -1, getattr(pl, "failure", ""))
        if fmax > sc.max_force_n:
            raise Divergence(t1, "force", fmax, int(np.argmax(np.abs(forces))))
        imax = float(np.abs(currents).max())
        if imax > sc.max_current_a:
            raise Divergence(t1, "current", imax, int(np.argmax(np.abs(currents))))
        if k1 % sc.record_every == 0:
            if not pl.finite():
                raise Divergence(t1, "state", np.nan, -1, getattr(pl, "failure", ""))
            gap = pl.closure_gap()
            if gap > sc.max_closure_m:
                raise Divergence(t1, "closure_residual", gap, -1)
            rec.add(t1, pl.pose(), pl.sliders(), forces, self._cmd, currents, gap)

    def output(self, divergence: Divergence | None = None) -> EngineOutput:
        """The samples recorded so far, and what stopped the run (``None``: nothing)."""
        return self._rec.output(divergence)


def run(sc: Scenario, progress: bool = False, plant: Plant | None = None) -> EngineOutput:
    """Run the scenario step by step.

    Args:
        sc: The scenario.
        progress: Show a progress bar on a terminal (quiet when stderr is not a TTY).
        plant: The plant (default: :func:`~pusupu.simulation.plants.make_plant` of
            ``sc.settings.plant``, at rest at the scenario's initial state).

    Returns:
        The recorded signals, and the divergence that stopped the run (if any).
    """
    loop = ClosedLoop(sc, plant)
    n, every = sc.n_steps, sc.record_every
    bar = None
    if progress and sys.stderr.isatty():
        from tqdm import tqdm

        bar = tqdm(total=n, desc=f"simulate {sc.settings.controller}", unit="step",
                   mininterval=0.25, leave=False)
    try:
        while loop.k < n:
            loop.step()
            if bar is not None and loop.k % every == 0:
                bar.update(every)
    except Divergence as div:
        return loop.output(div)
    except Exception as exc:  # any other failure inside the loop: keep what was computed
        return loop.output(Divergence((loop.k + 1) * sc.dt, "exception", np.nan, -1,
                                      f"{type(exc).__name__}: {exc}"))
    finally:
        if bar is not None:
            bar.close()
        loop.plant.close()
    return loop.output(None)
