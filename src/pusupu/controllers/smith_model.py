r"""The delay-free linear model of branch 6 that the Smith predictor needs (paper Sect. 5).

Derived from the actuator parameters: with the five position servos holding the mechanism,
the branch-6 screw force follows the force command through the current loop, inverter and
winding (current PI, :math:`K_n/(\tau_v s + 1)`, :math:`1/(L s + R)`), the back-EMF being
negligible at the slow slider speeds of the scenario. From the command F_cmd [N]
(:math:`i_{ref} = F_{cmd}/k_f`) to the force :math:`k_f\, i` [N] the static gain is 1:

.. math:: \hat G(s) = \frac{I(s)}{I_{ref}(s)}\Big|_{\omega = 0}.

:func:`branch6_linear_model` discretises it exactly (zero-order hold) at the control period;
``tests/test_smith_robot.py`` compares it with a simulated step of the whole robot.
"""

from __future__ import annotations

import numpy as np

from ..actuators.pmsm import electrical_state_space
from ..description.robot import Robot
from .lti import DiscreteStateSpace


def branch6_continuous(robot: Robot) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Continuous (A, B, C, D) of the branch-6 model, input F_cmd [N], output force [N]."""
    p = robot.params
    A, B = electrical_state_space(p.motor, p.controller)  # inputs (i_ref, w), state (z, u, i)
    b = B[:, :1] / p.motor.force_per_amp
    c = np.zeros((1, A.shape[0]))
    c[0, 2] = p.motor.force_per_amp
    return A, b, c, np.zeros((1, 1))


def branch6_linear_model(robot: Robot, dt: float) -> DiscreteStateSpace:
    """The branch-6 model, exact zero-order hold at the control period ``dt`` [s]."""
    A, b, c, d = branch6_continuous(robot)
    return DiscreteStateSpace.from_continuous(A, b, c, d, dt)
