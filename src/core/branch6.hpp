// The branch-6 chain of python.py's _controller and Branch6 (pusupu.simulation.scenario):
// ForceController, optionally inside the SmithPredictor, then the command sum and the transport
// delay (DelayLine); and the force sensor the loop reads.
#pragma once

#include <cmath>
#include <memory>
#include <string>

#include "delay_line.hpp"
#include "divergence.hpp"
#include "force_controller.hpp"
#include "force_sensor.hpp"
#include "input.hpp"
#include "smith_predictor.hpp"

namespace pusupu {

struct Branch6 {
  ForceController law;
  std::unique_ptr<SmithPredictor> smith;  // null: none
  double offset;
  std::unique_ptr<DelayLine> line;  // null: none
  ForceSensor sensor;
  bool model_reference;

  Branch6(nb::handle sc, double dt, double initial_force)
      : law(sc, dt),
        offset(scalar<double>(sc, "f6_offset")),
        sensor(sc, initial_force),
        model_reference(scalar<bool>(sc, "model_reference")) {
    if (scalar<bool>(sc, "has_smith")) smith = std::make_unique<SmithPredictor>(sc);
    if (scalar<bool>(sc, "has_delay"))
      line = std::make_unique<DelayLine>(scalar<size_t>(sc, "delay_samples"),
                                         scalar<double>(sc, "delay_initial"));
  }

  /// The PI (or Smith predictor) output u_k for reference, feedback and feed-forward.
  double control(double ref, double fb, const double *ff, bool ref_numpy, bool fb_numpy) {
    if (!smith) return law.step(ref, fb, ff, ref_numpy, fb_numpy);
    return smith->step(law, ref, fb, ff, ref_numpy, fb_numpy);
  }

  /// The command as it reaches the actuator: ((u + offset) + inertia) + excitation, delayed.
  double command(double u, double inertia, double excitation) {
    double cmd = u + offset + inertia;
    cmd += excitation;
    if (!line) return cmd;
    if (!std::isfinite(cmd))  // DelayLine.push's check
      throw raised("InputError: delay line (n = " + std::to_string(line->buffer.size()) +
                   " samples) got NaN or inf at sample " + std::to_string(line->count) +
                   " (0-based count of pushes since reset)");
    return line->push(cmd);
  }
};

}  // namespace pusupu
