// pusupu.controllers.ForceController: the branch-6 force PI (CoreScenario's law_* fields), and
// the internal-force PI (internal_force.hpp).
#pragma once

#include <cmath>

#include "divergence.hpp"
#include "input.hpp"

namespace pusupu {

struct ForceController {
  double kp, ki_dt, integral;
  bool feedforward_entry;

  ForceController(nb::handle sc, double dt)
      : kp(scalar<double>(sc, "law_kp")),
        ki_dt(scalar<double>(sc, "law_ki") * dt),
        integral(scalar<double>(sc, "law_initial_integral")),
        feedforward_entry(scalar<bool>(sc, "law_feedforward_entry")) {}
  /// ForceController(ForceGains(kp, ki), dt, entry, initial_integral).
  ForceController(double kp_, double ki, double dt, bool feedforward_entry_, double integral_)
      : kp(kp_), ki_dt(ki * dt), integral(integral_), feedforward_entry(feedforward_entry_) {}

  /// ForceController.step. `ref_numpy`, `fb_numpy`: whether Python's reference and
  /// measurement are numpy.float64 (for the wording of the error only).
  double step(double ref, double fb, const double *ff, bool ref_numpy, bool fb_numpy) {
    const double e = ref - fb;
    if (!std::isfinite(e))
      throw raised("InputError: force controller got a non-finite reference " +
                   repr(ref, ref_numpy) + " or measurement " + repr(fb, fb_numpy));
    integral += ki_dt * e;
    const double correction = kp * e + integral;
    return feedforward_entry ? (ff ? *ff : ref) + correction : correction;
  }
};

}  // namespace pusupu
