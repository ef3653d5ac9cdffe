// The benchmark floors (pusupu.bench): one Pinocchio call on a CorePlant's model, timed in C++
// with the GIL released, what the engine's step is measured against.

#include "floors.hpp"

#include <chrono>
#include <cmath>
#include <stdexcept>
#include <string>

#include <Eigen/Core>
#include <pinocchio/algorithm/rnea.hpp>

#include "input.hpp"
#include "pinocchio_plant.hpp"

namespace nb = nanobind;
using Eigen::VectorXd;
using pusupu::PinocchioPlant;
using pusupu::View;

namespace {

/// Seconds per call of `fn` over `number` calls, the GIL released.
template <class Fn>
double seconds_per_call(size_t number, Fn &&fn) {
  nb::gil_scoped_release nogil;
  double check = 0.0;
  const auto t0 = std::chrono::steady_clock::now();
  for (size_t i = 0; i < number; ++i) check += fn();
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!std::isfinite(check)) throw std::runtime_error("the timed call returned NaN");
  return s / double(number);
}

VectorXd vector(const View<double> &x, int size, const char *name) {
  if (x.size() != size_t(size)) throw std::invalid_argument(std::string(name) + ": wrong size");
  return Eigen::Map<const VectorXd>(x.data(), size);
}

/// Seconds per constraintDynamics call on a CorePlant at (q, v, tau) (the engine step's floor).
double constraint_dynamics_seconds(nb::handle plant, const View<double> &q,
                                   const View<double> &v, const View<double> &tau,
                                   size_t number) {
  PinocchioPlant p(plant);
  const VectorXd qv = vector(q, p.nq(), "q"), vv = vector(v, p.nv(), "v"),
                 tv = vector(tau, p.nv(), "tau");
  return seconds_per_call(number, [&] { return p.accelerations(qv, vv, tv)[0]; });
}

/// Seconds per pinocchio::rnea call on a CorePlant's tree at (q, v, a).
double rnea_seconds(nb::handle plant, const View<double> &q, const View<double> &v,
                    const View<double> &a, size_t number) {
  PinocchioPlant p(plant);
  const VectorXd qv = vector(q, p.nq(), "q"), vv = vector(v, p.nv(), "v"),
                 av = vector(a, p.nv(), "a");
  return seconds_per_call(number,
                          [&] { return pinocchio::rnea(p.model, *p.data, qv, vv, av)[0]; });
}

}  // namespace

void bind_floors(nb::module_ &m) {
  m.def("constraint_dynamics_seconds", &constraint_dynamics_seconds, nb::arg("plant"),
        nb::arg("q"), nb::arg("v"), nb::arg("tau"), nb::arg("number"),
        "Seconds per pinocchio::constraintDynamics call on a CorePlant, timed in C++ over "
        "`number` calls.");
  m.def("rnea_seconds", &rnea_seconds, nb::arg("plant"), nb::arg("q"), nb::arg("v"),
        nb::arg("a"), nb::arg("number"),
        "Seconds per pinocchio::rnea call on a CorePlant's tree, timed in C++.");
}
