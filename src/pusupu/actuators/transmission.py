r"""A compliant ball-screw transmission between each motor and its slider, linearly implicit.

Rigid (the default), the rotor is part of the slider: its reflected inertia
:math:`m_r = J (2\pi/\mathrm{lead})^2` sits in the slider's armature and the screw force is
:math:`F_{em} - m_r \dot s`. Compliant, the motor side is its own state (position :math:`x_m`
and rate :math:`u` in slider units, :math:`x_m = \theta / (2\pi/\mathrm{lead})`), joined to the
slider by a spring-damper of axial stiffness k and damping c:

.. math::

    m_r \dot u = F_{em} - F_s, \qquad F_s = k (x_m - s) + c (u - \dot s).

The drive acts on the motor side, :math:`F_{em} = f_0 - G u^+` (the servos' affine step
force, :class:`~pusupu.actuators.ActuatorBank`), and its encoder is on the motor: the position
and speed loops read :math:`x_m` and :math:`u` (a semi-closed loop, the usual ball-screw
servo). One step of length dt is solved with the slider's new rate :math:`v^+` still unknown:
with :math:`x_m^+ = x_m + dt\,u^+`, :math:`s^+ = s + dt\,v^+`, :math:`h = k\,dt + c` and
:math:`D = m_r/dt + G + h`,

.. math::

    u^+ = \frac{m_r u/dt + f_0 - d_0 + h v^+}{D}, \quad d_0 = k (x_m - s), \qquad
    F_s = f_{0,s} - G_s v^+, \quad f_{0,s} = d_0 + h\,\frac{m_r u/dt + f_0 - d_0}{D}, \quad
    G_s = h\,\frac{m_r/dt + G}{D},

so the slider sees the same kind of affine force as a rigid drive and the plant treats
:math:`G_s` implicitly (armature :math:`dt\,G_s`, no rotor inertia on the slider). For
:math:`k \to \infty`, :math:`G_s \to m_r/dt + G`: the rigid step, the rotor back in the
armature. The spring's own mode (here about 2.4e3 rad/s) is far above the control bandwidth;
implicit Euler damps it rather than resolving it at a 1 ms step (docs/redundancy.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class TransmissionSpec:
    """The compliant transmission's constants.

    Attributes:
        stiffness: Axial stiffness k of screw, nut and bearings in series [N/m].
        damping: Axial damping c [N s/m].
        rotor_mass: Reflected rotor inertia m_r = J (2 pi / lead)^2 [kg].
        dt: Step [s].
    """

    stiffness: float
    damping: float
    rotor_mass: float
    dt: float

    def slider_gain(self, gain: np.ndarray) -> np.ndarray:
        """G_s (6,) [N s/m]: the slider's dF/dv+ for the drives' G (6,) [N s/m]."""
        h = self.stiffness * self.dt + self.damping
        inertia = self.rotor_mass / self.dt
        return h * (inertia + gain) / (inertia + gain + h)


class Transmission:
    """The six motor sides and their springs, stepped with the slider plant.

    Args:
        spec: The constants.
        sliders: Slider positions at the start (6,) [m].
        forces: Screw forces held at rest at the start (6,) [N]: the springs start deflected
            by forces / k, at rest.

    Attributes:
        position: Motor-side positions x_m (6,) [m] (what the motor encoders read).
        rate: Motor-side rates u (6,) [m/s].
    """

    def __init__(self, spec: TransmissionSpec, sliders: np.ndarray, forces: np.ndarray):
        self.spec = spec
        self.position = np.asarray(sliders, dtype=float) + np.asarray(forces) / spec.stiffness
        self.rate = np.zeros(6)
        self._h = spec.stiffness * spec.dt + spec.damping
        self._inertia = spec.rotor_mass / spec.dt

    def prepare(self, f0: np.ndarray, gain: np.ndarray,
                sliders: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The slider-side step force (f0_s, G_s) for the drives' F_em = f0 - G u+ (6,) each.

        Args:
            f0: The drives' force at zero new motor rate (6,) [N].
            gain: Their G (6,) [N s/m].
            sliders: Slider positions at the start of the step (6,) [m].
        """
        self._d0 = self.spec.stiffness * (self.position - sliders)
        self._den = self._inertia + gain + self._h
        self._num = self._inertia * self.rate + f0 - self._d0
        f0_s = self._d0 + self._h * self._num / self._den
        return f0_s, self._h * (self._inertia + gain) / self._den

    def commit(self, v_new: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Advance with the sliders' new rates (6,) [m/s]: (motor rates u+, screw forces F_s).

        Returns:
            The new motor-side rates (6,) [m/s] (for the drives' commit) and the step's screw
            forces on the sliders (6,) [N].
        """
        u_new = (self._num + self._h * v_new) / self._den
        screw = self._d0 + self._h * (u_new - v_new)
        self.position = self.position + self.spec.dt * u_new
        self.rate = u_new
        return u_new, screw
