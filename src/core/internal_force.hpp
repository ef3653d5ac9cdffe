// The internal-force PI of the `internal-force` controller (CoreScenario's internal_* fields):
// pusupu.simulation.scenario.InternalForceLaw run by a ForceController with entry "current"
// and initial integral 0, as python.py's ClosedLoop builds it.
#pragma once

#include "force_controller.hpp"
#include "input.hpp"

namespace pusupu {

struct InternalForce {
  ForceController pi;
  View<double> reference, direction;  // (n,), (n, 6)

  InternalForce(nb::handle sc, double dt, size_t n1)
      : pi(scalar<double>(sc, "internal_kp"), scalar<double>(sc, "internal_ki"), dt,
           /*feedforward_entry=*/false, 0.0),
        reference(array<double>(sc, "internal_reference", n1)),
        direction(array<double>(sc, "internal_direction", 6 * n1)) {}

  /// python.py's step: lambda = PI(reference[k + 1], direction[k] @ forces) and the extra
  /// force command lambda * direction[k] (6,) [N]; returns lambda [N].
  double step(size_t k, const double forces[6], double extra[6]) {
    const double *n = direction.data() + 6 * k;
    double fb = 0.0;
    for (int i = 0; i < 6; ++i) fb += n[i] * forces[i];
    const double lam = pi.step(reference.data()[k + 1], fb, nullptr, /*ref_numpy=*/true,
                               /*fb_numpy=*/false);
    for (int i = 0; i < 6; ++i) extra[i] = lam * n[i];
    return lam;
  }
};

}  // namespace pusupu
