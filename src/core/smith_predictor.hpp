// pusupu.controllers.SmithPredictor around pusupu.controllers.OffsetController(ForceController):
// the delay-free model, its delayed copy, in deviation variables about smith_offset; with
// smith_filter_pole > 0 the filtered predictor (the model error low-passed).
#pragma once

#include <cmath>
#include <string>
#include <vector>

#include "delay_line.hpp"
#include "divergence.hpp"
#include "force_controller.hpp"
#include "input.hpp"

namespace pusupu {

struct SmithPredictor {
  size_t n_states, sample = 0;
  std::vector<double> a, b, c, xs, xs_next;
  DelayLine yhat_line;
  double offset;
  // The model-error low-pass f_k = a f_{k-1} + (1 - a) e_k (pole 0: none), started at e_0.
  double pole, one_minus_pole, filtered = 0.0;
  bool filter_started = false;
  // SmithPredictor.feedback and .model_output: y_fb and y-hat of the last step [N].
  double feedback = 0.0, model_output = 0.0;

  /// The predictor of CoreScenario's smith_* fields.
  explicit SmithPredictor(nb::handle sc)
      : n_states(array<double>(sc, "smith_b").size()),
        a(values(array<double>(sc, "smith_a", n_states * n_states))),
        b(values(array<double>(sc, "smith_b", n_states))),
        c(values(array<double>(sc, "smith_c", n_states))),
        xs(n_states, 0.0),
        xs_next(n_states, 0.0),
        yhat_line(scalar<size_t>(sc, "smith_delay_samples"), 0.0),
        offset(scalar<double>(sc, "smith_offset")),
        pole(scalar<double>(sc, "smith_filter_pole")),
        one_minus_pole(1.0 - pole) {}
  static std::vector<double> values(const View<double> &v) {
    return std::vector<double>(v.data(), v.data() + v.size());
  }

  /// SmithPredictor.step: the law's output u_k on the predicted feedback.
  double step(ForceController &law, double ref, double fb, const double *ff, bool ref_numpy,
              bool fb_numpy) {
    if (!std::isfinite(fb))  // SmithPredictor.step's measurement check
      throw raised("InputError: Smith predictor got a NaN or inf measurement at sample " +
                   std::to_string(sample) + ": " + str(fb));
    double yhat = 0.0;
    for (size_t i = 0; i < n_states; ++i) yhat += c[i] * xs[i];
    model_output = yhat;
    feedback = fb;
    bool feedback_numpy = fb_numpy;
    if (!yhat_line.buffer.empty()) {
      double error = fb - yhat_line.push(yhat);
      if (pole > 0.0) {  // the filtered Smith predictor
        const double previous = filter_started ? filtered : error;
        error = pole * previous + one_minus_pole * error;
        filtered = error, filter_started = true;
      }
      feedback = yhat + error;
      feedback_numpy = true;
    }
    const double u = law.step(ref, feedback, ff, ref_numpy, feedback_numpy) - offset;
    for (size_t i = 0; i < n_states; ++i) {
      double ax = 0.0;
      for (size_t j = 0; j < n_states; ++j) ax += a[i * n_states + j] * xs[j];
      xs_next[i] = ax + b[i] * u;
    }
    xs.swap(xs_next);
    ++sample;
    return u;
  }
};

}  // namespace pusupu
