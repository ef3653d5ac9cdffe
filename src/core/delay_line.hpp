// pusupu.controllers.DelayLine of n samples: a ring buffer (n = 0 is the identity).
#pragma once

#include <cmath>
#include <cstddef>
#include <string>
#include <vector>

#include "divergence.hpp"

namespace pusupu {

struct DelayLine {
  std::vector<double> buffer;
  size_t index = 0, count = 0;

  DelayLine(size_t n, double initial) : buffer(n, initial) {}

  /// DelayLine.push: x_k in, x_{k-n} out (the initial value while k < n); a non-finite x_k
  /// is the Python line's InputError, with its wording.
  double push(double value) {
    if (!std::isfinite(value))
      throw raised("InputError: delay line (n = " + std::to_string(buffer.size()) +
                   " samples) got NaN or inf at sample " + std::to_string(count) +
                   " (0-based count of pushes since reset)");
    ++count;
    if (buffer.empty()) return value;
    const double out = buffer[index];
    buffer[index] = value;
    index = (index + 1) % buffer.size();
    return out;
  }
};

}  // namespace pusupu
