"""Options of one closed-loop run (:class:`SimulationSettings`)."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from ..errors import SettingError
from ..options import ALL_POSITION_CONTROLLERS
from ..schema import SETTINGS

#: Fields a settings table written before they existed may lack (their defaults are neutral).
ADDED_LATER = ("assembly_error", "sensor_gain", "plant_link_mass_scale",
               "plant_platform_mass_scale", "force_gain_scale", "smith_filter",
               "theory_rotor_share", "theory_slider_weight_share", "theory_internal_force",
               "plant_integrator")
#: Most control steps per recorded sample (beyond it a run records next to nothing).
MAX_RECORD_RATIO = 1e9


def _declared(name: str) -> Any:
    """The dataclass field of a setting declared in :data:`pusupu.schema.SETTINGS`."""
    option = SETTINGS[name]
    return dataclasses.field(default=option.default, metadata={"option": option})


@dataclass(frozen=True)
class SimulationSettings:
    """Options of one closed-loop run.

    Each field's type, default, unit and domain is declared once, in
    :data:`pusupu.schema.SETTINGS` (the command line and the sweep SPEC read the same
    declaration); a field of the wrong type or outside its domain raises
    :class:`~pusupu.errors.SettingError` naming it.

    Attributes:
        controller: ``"fuzzy-pi"`` (T–S model of F6 on the measured pose in the feedback, the
            paper's proposal), ``"force-pi"`` (measured branch-6 force in the feedback, the
            paper's "traditional PI"), or ``"feedforward"`` (no PI: the theoretical force only);
            or, beyond the paper, ``"position"`` (all six sliders on the cascaded position
            servos from the nominal inverse kinematics: the baseline that fights a geometric
            misfit) or ``"internal-force"`` (the same plus a PI on the internal force
            n . F measured by six slider force sensors, applied only along n).
        dt: Control period and integration step [s].
        trajectory: ``"reference"``, ``"validation"`` or ``"hold"`` (rest at home), or the
            path of a TOML or CSV file of timed poses or waypoints
            (:mod:`pusupu.description.trajectory_file`).
        duration: Simulated time [s]; ``None`` means the trajectory's length.
        force_entry: Where the force PI enters: ``"feedforward"`` (corrects F6*) or ``"current"``.
        delay: Transport delay in the branch-6 command [s] (paper: 0.2 s), >= 0.
        delay_initial: What the delay line outputs before its first command arrives:
            ``"hold"`` (the static command: the robot was at rest before t = 0) or ``"zero"``
            (Simulink's Transport Delay default: no branch-6 force for the first tau seconds).
        delay_channel: Where the delay sits: ``"command"`` (between the force law and the
            actuator, the paper's Fig. 8) or ``"measurement"`` (between the feedback, the force
            sensor's reading or the T–S estimate, and the force law).
        smith: Wrap the force controller in a Smith predictor.
        smith_delay_ratio: Model delay / true delay of the predictor [-].
        smith_gain_ratio: Model gain / true gain of the predictor [-].
        smith_filter: Time constant T_f of the *filtered* Smith predictor's first-order
            low-pass on the model error (Normey-Rico and Camacho), [s]; 0 (default) is the
            plain predictor. Needs ``smith``.
        delay_preview: Send the branch-6 feed-forward (F6*, and the inertia term) early by the
            (model) delay: the trajectory is planned, so its theoretical force is known ahead.
            With the Smith predictor the previewed F6* is also the PI's reference (the
            predictor makes the loop act on the undelayed force); without it the PI compares
            the current F6* with the delayed measurement. Beyond the paper; off by default.
        force_noise: Standard deviation of white noise on the measured branch-6 force that the
            force-PI feedback reads [N] (0: an ideal sensor). Seeded by ``seed``.
        seed: Seed of the sensor noise.
        excitation6: Optional step (time [s], amplitude [N]) added to the branch-6 command
            before the delay: an identification experiment for the Smith model.
        record_dt: Sampling period of the recorded result [s] (a multiple of dt).
        speed_feedforward: Feed the reference slider speed forward in branches 1-5.
        inertia_feedforward: Add branch 6's own rotor inertia times its reference slider
            acceleration, J (2 pi/lead)^2 s6'', to the branch-6 command, so that the screw (not
            the motor) delivers F6*. Off by default (the issue's i_ref6 = (F6* + PI)/k_f).
        max_closure_m: Divergence bound on the loop-closure residual [m].
        max_force_n: Divergence bound on any slider force [N].
        max_current_a: Divergence bound on any q-axis current [A].
        reading: How the fuzzy-PI reads the paper's Fig. 4: ``"model-feedback"`` (the T–S
            model of F6 on the measured pose is the PI's feedback, e = F6* - F6_hat; today's
            default) or ``"model-reference"`` (the T–S model is the PI's reference and the
            measured force the feedback, e = F6_hat - F6_meas, and the feed-forward is F6_hat).
            ``force_entry = "current"`` removes the feed-forward from either (reading (c)).
            Only the fuzzy-PI controller reads it.
        sensor_bandwidth: First-order low-pass bandwidth of the branch-6 force sensor [Hz]
            (0: no filter, the ideal sensor).
        sensor_bias: Constant offset of the branch-6 force sensor [N].
        sensor_gain: Gain of the branch-6 force sensor [-]: the reading is
            ``sensor_gain`` times the (filtered) force, plus noise and bias (1: calibrated).
        sensor_quantum: Quantisation step of the branch-6 force sensor [N] (0: none).
        friction_viscous: Viscous friction coefficient on each slider, plant only [N s/m].
        friction_coulomb: Coulomb friction force on each slider, plant only [N]
            (``F_c tanh(v / friction_speed)``).
        friction_speed: Velocity scale of the smoothed Coulomb friction [m/s].
        speed_scale: Trajectory speed factor [-]: the desired path is run ``speed_scale``
            times faster (and lasts ``1 / speed_scale`` as long).
        amplitude_scale: Trajectory amplitude factor [-], about the home pose.
        assembly_error: Random assembly errors of the plant, (size [m], seed), or ``None``
            (the plant as given): :meth:`pusupu.description.assembly.AssemblyErrors.random` draws
            every
            component uniform in [-size, size] and replaces the plant's own errors; the
            controllers, trajectory and theory keep the model robot. The command-line form
            ``SIZE_MM[,SEED]`` is read by :func:`pusupu.description.assembly.parse_assembly_error`.
        internal_kp: Proportional gain of the ``internal-force`` controller's PI on n . F [-].
        internal_ki: Its integral gain [1/s]. The defaults (0.5, 20 1/s) hold the internal
            force of a 0.3 mm rail misfit at about 3 N after the start-up transient, against
            about 70 N with the paper's branch-6 gains (0.05, 1.2 1/s); 1000 1/s diverges
            (measured 2026-12-23, docs/redundancy.md).
        saturation: Bound every drive's current reference by its current limit and its bus
            voltage less the back-EMF (``motor.peak_current``, ``motor.bus_voltage``), with
            the speed integrators frozen while saturated (anti-windup). Off by default (the
            paper's drives never saturate; earlier results stay bit for bit).
        compliance: Compliant ball-screw transmissions between motors and sliders
            (``motor.screw_stiffness``, ``motor.screw_damping``): each motor side becomes a
            state of its own, the servos read the motor encoder
            (:mod:`pusupu.actuators.transmission`). Off by default (rigid, the paper's model).
        wrench: A constant external wrench on the platform in frame A, (fx, fy, fz [N] at O_B,
            mx, my, mz [N m] about O_B), or ``None``. Plant only: the controllers, the theory
            forces and the models do not know it.
        wrench_file: A TOML or CSV time profile of the wrench (:mod:`pusupu.wrench_file`),
            added to ``wrench``; or ``None``.
        tool_mass: A point mass carried at the platform origin O_B [kg] (plant only: its
            weight and its inertia; 0 for none).
        plant_link_mass_scale: Factor on the mass of the six links in the plant only [-]
            (with their inertia, scaled alike); the controllers, theory and models keep the
            model's masses.
        plant_platform_mass_scale: Factor on the platform's mass (and inertia) in the plant
            only [-].
        force_gain_scale: Factor on both gains of the branch-6 force PI [-] (the calibration
            study's "gain units" hypothesis: 388 N/A reads gains meant in A/N as N/N).
        theory_rotor_share: Share of the motors' reflected rotor inertia
            J (2 pi/l)^2 booked in the theory forces [-] (0..1): F* gains
            ``share`` J (2 pi/l)^2 s''_ref on every branch (the calibration study's H1b, "the
            reference booked differently"). F* is branch 6's force reference and what Table
            1's E is measured against; the plant, the T–S model and the servos are unchanged.
        theory_slider_weight_share: Share of the sliders' weight m_H g left out of the theory
            forces [-] (-1..1): F* loses ``share`` m_H g on every (vertical) rail (H1b's
            other family). As above, only F* changes.
        theory_internal_force: Internal force c added to the theory forces along the unit
            internal-force direction n [N]: F* + c n. Every force distribution of the same
            platform wrench differs from the minimum-norm one by such a term (the null space
            of J^T is n's line), so a constant c stands for "a distribution other than
            min-norm" (H1b's third family). Only F* changes.
        plant: The simulated mechanism: ``"pinocchio"`` (constrained dynamics, the reference;
            both engines), ``"minimal"`` (the pose and its rates, Kane's terms, no closures to
            solve; both engines) or ``"mujoco"`` (MuJoCo's soft closures; the Python
            engine only, needs the ``mujoco`` extra). Controllers, theory and models are the
            same.
        plant_integrator: The minimal plant's integrator: ``"euler"`` (semi-implicit Euler, the
            servos' damping G and the friction's slope implicit through the armature; the
            Pinocchio plant's scheme, the default) or ``"rk4"`` (classical fourth-order
            Runge-Kutta within the control step, the controller's output held and the slider
            force f0 - G s' + F_f(s') evaluated at each stage; stable up to dt of about 1.4 ms
            with the paper's servos, docs/simulation.md). Only ``plant = "minimal"`` has it, and
            ``"rk4"`` excludes ``compliance``.
    """

    controller: str = _declared("controller")
    dt: float = _declared("dt")
    trajectory: str = _declared("trajectory")
    duration: float | None = _declared("duration")
    force_entry: str = _declared("force_entry")
    delay: float = _declared("delay")
    delay_initial: str = _declared("delay_initial")
    delay_channel: str = _declared("delay_channel")
    smith: bool = _declared("smith")
    smith_delay_ratio: float = _declared("smith_delay_ratio")
    smith_gain_ratio: float = _declared("smith_gain_ratio")
    smith_filter: float = _declared("smith_filter")
    delay_preview: bool = _declared("delay_preview")
    force_noise: float = _declared("force_noise")
    seed: int = _declared("seed")
    excitation6: tuple[float, float] | None = _declared("excitation6")
    record_dt: float = _declared("record_dt")
    speed_feedforward: bool = _declared("speed_feedforward")
    inertia_feedforward: bool = _declared("inertia_feedforward")
    max_closure_m: float = _declared("max_closure_m")
    max_force_n: float = _declared("max_force_n")
    max_current_a: float = _declared("max_current_a")
    reading: str = _declared("reading")
    sensor_bandwidth: float = _declared("sensor_bandwidth")
    sensor_bias: float = _declared("sensor_bias")
    sensor_gain: float = _declared("sensor_gain")
    sensor_quantum: float = _declared("sensor_quantum")
    friction_viscous: float = _declared("friction_viscous")
    friction_coulomb: float = _declared("friction_coulomb")
    friction_speed: float = _declared("friction_speed")
    speed_scale: float = _declared("speed_scale")
    amplitude_scale: float = _declared("amplitude_scale")
    assembly_error: tuple[float, int] | None = _declared("assembly_error")
    internal_kp: float = _declared("internal_kp")
    internal_ki: float = _declared("internal_ki")
    saturation: bool = _declared("saturation")
    compliance: bool = _declared("compliance")
    wrench: tuple[float, float, float, float, float, float] | None = _declared("wrench")
    wrench_file: str | None = _declared("wrench_file")
    tool_mass: float = _declared("tool_mass")
    plant_link_mass_scale: float = _declared("plant_link_mass_scale")
    plant_platform_mass_scale: float = _declared("plant_platform_mass_scale")
    force_gain_scale: float = _declared("force_gain_scale")
    theory_rotor_share: float = _declared("theory_rotor_share")
    theory_slider_weight_share: float = _declared("theory_slider_weight_share")
    theory_internal_force: float = _declared("theory_internal_force")
    plant: str = _declared("plant")
    plant_integrator: str = _declared("plant_integrator")

    def __post_init__(self) -> None:
        # Each field by its declaration (type, domain; canonical type: 1 -> 1.0, list -> tuple).
        for f in dataclasses.fields(self):
            object.__setattr__(self, f.name, f.metadata["option"].check(getattr(self, f.name)))
        ratio = self.record_dt / self.dt
        if not ratio <= MAX_RECORD_RATIO:
            raise SettingError("record_dt", f"{self.record_dt:g} s is more than "
                               f"{MAX_RECORD_RATIO:g} steps of dt = {self.dt:g} s")
        if abs(ratio - round(ratio)) > 1e-9 * ratio or round(ratio) < 1:
            raise SettingError("record_dt", f"must be a multiple of dt ({self.dt:g} s), got "
                               f"{self.record_dt:g} s")
        if self.duration is not None and self.duration < self.record_dt * (1 - 1e-9):
            raise SettingError("duration", f"{self.duration:g} s is shorter than one recording "
                               f"period (record_dt = {self.record_dt:g} s): the run would record "
                               f"nothing after t = 0")
        if self.controller in ALL_POSITION_CONTROLLERS:
            for name in ("delay", "smith", "excitation6", "delay_preview",
                         "inertia_feedforward"):
                if getattr(self, name) not in (0.0, False, None):
                    raise SettingError(name, f"acts on the branch-6 force command; controller "
                                       f"{self.controller!r} servos all six sliders and has none")
        if self.delay_channel == "measurement" and self.delay_preview:
            raise SettingError("delay_preview", "sends the feed-forward ahead of a delayed "
                               "command; with delay_channel 'measurement' the command is not "
                               "delayed")
        if self.smith_filter > 0 and not self.smith:
            raise SettingError("smith_filter", "filters the Smith predictor's model error; it "
                               "needs smith = true")
        if self.smith and self.delay == 0:
            raise SettingError("smith", "true needs a delay > 0 s (the predictor compensates "
                               "a delay)")
        if self.plant_integrator != "euler" and self.plant != "minimal":
            raise SettingError("plant_integrator", f"{self.plant_integrator!r} integrates the "
                               f"minimal-coordinate plant; plant {self.plant!r} has its own "
                               f"integrator (use plant = 'minimal')")
        if self.plant_integrator == "rk4" and self.compliance:
            raise SettingError("plant_integrator", "'rk4' holds the servos' damping G as a "
                               "continuous law within the step; the compliant transmission is "
                               "stepped by the loop's implicit Euler and hands the plant a "
                               "discrete-time slider gain G_s (k dt + c and m_r / dt in it): use "
                               "'euler' with compliance")
        if (self.controller == "fuzzy-pi" and self.reading == "model-reference"
                and self.delay_preview):
            raise SettingError("reading", "'model-reference' takes the T-S estimate on the "
                               "measured pose as reference and feed-forward, which cannot be "
                               "sent ahead: it excludes delay_preview")

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], source: str = "settings") -> SimulationSettings:
        """Settings from a complete dict of every field (as written by :meth:`to_dict`).

        Args:
            data: Field name -> value, every field present and no other key (a field of
                :data:`ADDED_LATER` that a table written before it existed lacks reads as its
                default).
            source: What the dict came from, quoted in errors (e.g. a file name).

        Raises:
            SettingError: Missing or unknown keys (all named), or a field of the wrong type or
                outside its domain.
        """
        if not isinstance(data, Mapping):
            raise SettingError(source, f"expected a table of settings, got {type(data).__name__}")
        names = [f.name for f in dataclasses.fields(cls)]
        # Fields added after results were first written: a table without them reads as
        # their neutral defaults (no assembly errors, a calibrated sensor, nominal masses).
        data = {**{n: SETTINGS[n].default for n in ADDED_LATER}, **data}
        missing = [n for n in names if n not in data]
        unknown = sorted(str(k) for k in data if k not in names)
        if missing or unknown:
            parts = ([f"missing {missing}"] if missing else []) + (
                [f"unknown {unknown}"] if unknown else [])
            raise SettingError(source, f"settings keys: {'; '.join(parts)} (expected exactly "
                               f"the fields of SimulationSettings)")
        return cls(**{n: data[n] for n in names})

    def to_dict(self) -> dict:
        """Plain dict (JSON-serialisable)."""
        return dataclasses.asdict(self)


def as_settings(value: object, name: str = "settings") -> SimulationSettings:
    """``value`` if it is a :class:`SimulationSettings`, the defaults for ``None``.

    Raises:
        SettingError: Any other type (a dict, a string, ...), naming ``name``.
    """
    if value is None:
        return SimulationSettings()
    if not isinstance(value, SimulationSettings):
        raise SettingError(name, f"expected a SimulationSettings (or None), got "
                           f"{type(value).__name__} {value!r:.60}")
    return value
