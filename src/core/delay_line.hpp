// pusupu.controllers.DelayLine of n samples: a ring buffer (n = 0 is the identity).
#pragma once

#include <cstddef>
#include <vector>

namespace pusupu {

struct DelayLine {
  std::vector<double> buffer;
  size_t index = 0, count = 0;

  DelayLine(size_t n, double initial) : buffer(n, initial) {}

  double push(double value) {
    ++count;
    if (buffer.empty()) return value;
    const double out = buffer[index];
    buffer[index] = value;
    index = (index + 1) % buffer.size();
    return out;
  }
};

}  // namespace pusupu
