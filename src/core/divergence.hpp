// What stops the loop: pusupu.simulation.recording.Divergence, and the wording of the errors
// the Python blocks raise inside the loop.
#pragma once

#include <cmath>
#include <string>

#include <nanobind/nanobind.h>
#include <nanobind/stl/string.h>

namespace pusupu {

namespace nb = nanobind;

/// A check that fired inside the loop (kind, value, branch, detail); thrown, and caught once
/// around the loop.
struct Stop {
  std::string kind;
  double value;
  int branch;
  std::string detail;
};

/// An exception python.py's blocks raise inside the loop (kind "exception"): its
/// "Type: message" detail, worded as the Python code words it.
inline Stop raised(const std::string &type_and_message) {
  return {"exception", NAN, -1, type_and_message};
}

/// Python's repr of a float or of numpy.float64 (messages of the non-finite-input errors).
inline std::string repr(double x, bool numpy_scalar) {
  nb::gil_scoped_acquire gil;
  nb::object v = numpy_scalar ? nb::module_::import_("numpy").attr("float64")(x) : nb::float_(x);
  return nb::cast<std::string>(nb::repr(v));
}

/// Python's str of a float.
inline std::string str(double x) {
  nb::gil_scoped_acquire gil;
  return nb::cast<std::string>(nb::str(nb::float_(x)));
}

}  // namespace pusupu
