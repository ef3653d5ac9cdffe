// The compiled core's input: fields of a pusupu.simulation.core_scenario.CoreScenario (and of
// its CorePlant), read by name. Every read in src/core goes through these four helpers, whose
// first argument is `sc` (a CoreScenario) or `plant` (a CorePlant), so that
// tests/test_core_scenario.py can list the names the C++ reads and compare them with the
// dataclasses' fields.
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>
#include <type_traits>

#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/string.h>

namespace pusupu {

namespace nb = nanobind;

/// A read-only view of a C-contiguous numpy array on the CPU.
template <class T>
using View = nb::ndarray<const T, nb::c_contig, nb::device::cpu>;

/// in.<name>: a Python float, int, bool or str.
template <class T>
T scalar(nb::handle in, const char *name) {
  return nb::cast<T>(in.attr(name));
}

/// in.<name>: a C-contiguous float64 (T = double) or int64 array, viewed without a copy (a
/// wrong dtype or order is an error: core_scenario() makes every array so).
template <class T>
View<T> array(nb::handle in, const char *name) {
  static_assert(std::is_same_v<T, double> || std::is_same_v<T, int64_t>);
  View<T> a;
  if (!nb::try_cast(in.attr(name), a, /*convert=*/false))
    throw std::invalid_argument(std::string(name) + ": expected a C-contiguous " +
                                (std::is_same_v<T, double> ? "float64" : "int64") + " array");
  return a;
}

/// in.<name> as above, of `size` values.
template <class T>
View<T> array(nb::handle in, const char *name, size_t size) {
  View<T> a = array<T>(in, name);
  if (a.size() != size)
    throw std::invalid_argument(std::string(name) + ": expected " + std::to_string(size) +
                                " values, got " + std::to_string(a.size()));
  return a;
}

/// in.<name>: a Python object (the CorePlant, the feedback callable), possibly None.
inline nb::object object(nb::handle in, const char *name) { return in.attr(name); }

}  // namespace pusupu
