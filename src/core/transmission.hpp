// pusupu.actuators.Transmission: the six motor sides (x_m, u) and their spring-dampers to the
// sliders, stepped linearly implicitly with the plant (CoreScenario's transmission_* fields).
#pragma once

#include "input.hpp"

namespace pusupu {

struct Transmission {
  double k, dt, h, inertia;
  double position[6], rate[6];  // what the motor encoders read [m], [m/s]
  double d0[6], den[6], num[6];

  /// At rest: the springs deflected by forces / k from `sliders` (6,) [m].
  Transmission(nb::handle sc, const double sliders[6], const double forces[6])
      : k(scalar<double>(sc, "transmission_stiffness")),
        dt(scalar<double>(sc, "transmission_dt")),
        h(k * dt + scalar<double>(sc, "transmission_damping")),
        inertia(scalar<double>(sc, "transmission_rotor_mass") / dt) {
    for (int i = 0; i < 6; ++i) position[i] = sliders[i] + forces[i] / k, rate[i] = 0.0;
  }

  /// Transmission.prepare: the sliders' (f0_s, G_s) for the drives' F_em = f0 - G u+.
  void prepare(const double f0[6], const double gain[6], const double sliders[6],
               double f0_s[6], double gain_s[6]) {
    for (int i = 0; i < 6; ++i) {
      d0[i] = k * (position[i] - sliders[i]);
      den[i] = inertia + gain[i] + h;
      num[i] = inertia * rate[i] + f0[i] - d0[i];
      f0_s[i] = d0[i] + h * num[i] / den[i];
      gain_s[i] = h * (inertia + gain[i]) / den[i];
    }
  }

  /// Transmission.commit: the motor rates u+ (6,) [m/s] and the screw forces (6,) [N].
  void commit(const double v_new[6], double u_new[6], double screw[6]) {
    for (int i = 0; i < 6; ++i) {
      u_new[i] = (num[i] + h * v_new[i]) / den[i];
      screw[i] = d0[i] + h * (u_new[i] - v_new[i]);
      position[i] = position[i] + dt * u_new[i];
      rate[i] = u_new[i];
    }
  }
};

}  // namespace pusupu
