// The branch-6 chain of python.py's _hybrid_forces and Branch6 (pusupu.simulation.scenario):
// the transport delay on the feedback (delay_channel "measurement") or on the command
// (DelayLine), ForceController optionally inside the SmithPredictor, the command sum; and the
// force sensor the loop reads.
#pragma once

#include <memory>

#include "delay_line.hpp"
#include "force_controller.hpp"
#include "force_sensor.hpp"
#include "input.hpp"
#include "smith_predictor.hpp"

namespace pusupu {

struct Branch6 {
  ForceController law;
  std::unique_ptr<SmithPredictor> smith;  // null: none
  double offset;
  std::unique_ptr<DelayLine> line;  // the command's delay; null: none
  std::unique_ptr<DelayLine> feedback_line;  // the feedback's delay; null: none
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
    if (scalar<bool>(sc, "has_feedback_delay"))
      feedback_line = std::make_unique<DelayLine>(scalar<size_t>(sc, "feedback_delay_samples"),
                                                  scalar<double>(sc, "feedback_delay_initial"));
  }

  /// The PI's feedback as it arrives: through the feedback's delay line when there is one
  /// (python.py: fb = float(self._fb_line.push(fb))).
  double arrive(double fb) { return feedback_line ? feedback_line->push(fb) : fb; }

  /// The PI (or Smith predictor) output u_k for reference, feedback and feed-forward.
  double control(double ref, double fb, const double *ff, bool ref_numpy, bool fb_numpy) {
    if (!smith) return law.step(ref, fb, ff, ref_numpy, fb_numpy);
    return smith->step(law, ref, fb, ff, ref_numpy, fb_numpy);
  }

  /// The command as it reaches the actuator: ((u + offset) + inertia) + excitation, delayed.
  double command(double u, double inertia, double excitation) {
    double cmd = u + offset + inertia;
    cmd += excitation;
    return line ? line->push(cmd) : cmd;
  }
};

}  // namespace pusupu
