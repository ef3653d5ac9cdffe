// pusupu._core: the compiled core's Python module. One bind_* per concept, as Pinocchio's
// bindings call one expose* per concept: the closed-loop engine (engine.cpp, which reads a
// pusupu.simulation.core_scenario.CoreScenario), the benchmark floors (floors.cpp) and Kane's
// inverse dynamics (kane.cpp).

#include <string>

#include <nanobind/nanobind.h>
#include <nanobind/stl/string.h>
#include <Eigen/Core>
#include <pinocchio/config.hpp>

#include "engine.hpp"
#include "floors.hpp"
#include "kane.hpp"

namespace nb = nanobind;

NB_MODULE(_core, m) {
  m.doc() = "pusupu's compiled core: the closed-loop engine and Kane inverse dynamics";
  bind_engine(m);
  bind_floors(m);
  bind_kane(m);
  m.attr("pinocchio_version") = PINOCCHIO_VERSION;
  m.attr("eigen_version") = std::to_string(EIGEN_WORLD_VERSION) + "." +
                            std::to_string(EIGEN_MAJOR_VERSION) + "." +
                            std::to_string(EIGEN_MINOR_VERSION);
  m.attr("compiler") = PUSUPU_CXX_COMPILER;
}
