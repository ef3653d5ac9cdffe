// pusupu.simulation.recording.Recorder: the recorded samples, the T–S counts and the output
// dict engines/core.py turns into an EngineOutput.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <initializer_list>
#include <limits>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>

#include "divergence.hpp"

namespace pusupu {

/// A float64 (or int64) numpy array of the given shape that owns `values` (moved in).
template <class T>
nb::ndarray<nb::numpy, T> to_numpy(std::vector<T> &&values, std::initializer_list<size_t> shape) {
  auto *heap = new std::vector<T>(std::move(values));
  nb::capsule owner(heap, [](void *p) noexcept { delete static_cast<std::vector<T> *>(p); });
  return nb::ndarray<nb::numpy, T>(heap->data(), shape, owner);
}

struct Recorder {
  size_t k = 0, clamped_steps = 0, uncovered_steps = 0;
  std::vector<double> t, pose, sliders, forces, command6, currents, closure, max_excess;
  // Recorder.feedback: the Smith predictor's y_fb and y-hat (empty unless asked).
  size_t n_feedback = 0;
  std::vector<double> feedback, model_output;
  std::vector<int64_t> saturated_steps = std::vector<int64_t>(6, 0);
  std::vector<double> first_saturation =
      std::vector<double>(6, std::numeric_limits<double>::infinity());

  /// Room for m samples; with `with_feedback` also for the Smith predictor's feedback.
  Recorder(size_t m, bool with_feedback)
      : t(m), pose(5 * m), sliders(6 * m), forces(6 * m), command6(m), currents(6 * m),
        closure(m), feedback(with_feedback ? m : 0), model_output(with_feedback ? m : 0) {}

  void add(double time, const double p[5], const Eigen::VectorXd &q, const int64_t *sq,
           const double f[6], double cmd6, const double cur[6], double gap) {
    t[k] = time;
    std::copy_n(p, 5, &pose[5 * k]);
    for (int i = 0; i < 6; ++i) sliders[6 * k + i] = q[sq[i]];
    std::copy_n(f, 6, &forces[6 * k]);
    command6[k] = cmd6;
    std::copy_n(cur, 6, &currents[6 * k]);
    closure[k] = gap;
    ++k;
  }

  /// Recorder.feedback: y_fb [N] and y-hat [N] of a step that starts at a recording instant.
  void add_feedback(double fb, double yhat) {
    feedback[n_feedback] = fb;
    model_output[n_feedback] = yhat;
    ++n_feedback;
  }

  void clamped(const std::vector<double> &excess) {
    ++clamped_steps;
    if (max_excess.empty()) max_excess = excess;
    for (size_t i = 0; i < excess.size(); ++i)
      max_excess[i] = std::max(max_excess[i], excess[i]);
  }

  /// Recorder.saturated: a step at time t [s] in which `branches` (6,) sat on a drive limit.
  void saturated(double time, const bool branches[6]) {
    for (int i = 0; i < 6; ++i)
      if (branches[i]) {
        ++saturated_steps[i];
        if (std::isinf(first_saturation[i])) first_saturation[i] = time;
      }
  }

  /// The output dict; `stop` (with its time [s]) when the run diverged.
  nb::dict output(const Stop *stop, double stop_time, double loop_s) {
    const size_t m = k, na = max_excess.size();
    auto rows = [m](std::vector<double> &v, size_t width) {
      v.resize(m * width);
      return std::move(v);
    };
    nb::dict out;
    out["t"] = to_numpy(rows(t, 1), {m});
    out["pose"] = to_numpy(rows(pose, 5), {m, 5});
    out["sliders"] = to_numpy(rows(sliders, 6), {m, 6});
    out["forces"] = to_numpy(rows(forces, 6), {m, 6});
    out["command6"] = to_numpy(rows(command6, 1), {m});
    out["currents"] = to_numpy(rows(currents, 6), {m, 6});
    out["closure"] = to_numpy(rows(closure, 1), {m});
    const size_t mf = n_feedback;
    feedback.resize(mf), model_output.resize(mf);
    out["feedback"] = to_numpy(std::move(feedback), {mf});
    out["model_output"] = to_numpy(std::move(model_output), {mf});
    out["clamped_steps"] = clamped_steps;
    out["uncovered_steps"] = uncovered_steps;
    out["max_excess"] = to_numpy(std::move(max_excess), {na});
    out["saturated_steps"] = to_numpy(std::move(saturated_steps), {6});
    out["first_saturation"] = to_numpy(std::move(first_saturation), {6});
    out["loop_s"] = loop_s;
    if (stop)
      out["divergence"] = nb::make_tuple(stop_time, stop->kind, stop->value, stop->branch,
                                         stop->detail);
    else out["divergence"] = nb::none();
    return out;
  }
};

}  // namespace pusupu
