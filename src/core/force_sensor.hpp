// pusupu.actuators.ForceSensor: the branch-6 force reading (low-pass, noise, bias, quantum).
#pragma once

#include <cmath>

#include "input.hpp"

namespace pusupu {

struct ForceSensor {
  double pole, one_minus_pole, bias, quantum, gain, state;

  /// The sensor of CoreScenario's sensor_* fields, its low-pass at `initial_force` [N].
  ForceSensor(nb::handle sc, double initial_force)
      : pole(scalar<double>(sc, "sensor_pole")),
        one_minus_pole(1.0 - pole),
        bias(scalar<double>(sc, "sensor_bias")),
        quantum(scalar<double>(sc, "sensor_quantum")),
        gain(scalar<double>(sc, "sensor_gain")),
        state(initial_force) {}

  /// ForceSensor.read: low-pass state (or the last force), x gain, + noise, + bias,
  /// quantised [N].
  double read(double force, double noise) const {
    double y = pole > 0.0 ? state : force;
    if (gain != 1.0) y = gain * y;
    y = y + noise;
    if (bias != 0.0) y = y + bias;
    if (quantum > 0.0) y = quantum * std::nearbyint(y / quantum);
    return y;
  }
  /// Whether python.py's reading is a numpy.float64 (unquantised) rather than a float.
  bool reading_numpy() const { return !(quantum > 0.0); }

  /// ForceSensor.update: feed the step's screw force through the low-pass.
  void update(double force) {
    if (pole > 0.0) state = pole * state + one_minus_pole * force;
  }
};

}  // namespace pusupu
