// pusupu.actuators.ActuatorBank: five (or six) position servos and the force-commanded branch 6
// (or none), the exact-ZOH step of BankMatrices from the state BankState (CoreScenario's bank_*
// fields), with the drives' current and bus-voltage limits when the scenario has them.
#pragma once

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "input.hpp"

namespace pusupu {

/// np.maximum / np.minimum of two floats (NaN propagates, as numpy's).
inline double np_max(double a, double b) { return (a >= b || std::isnan(a)) ? a : b; }
inline double np_min(double a, double b) { return (a <= b || std::isnan(a)) ? a : b; }

struct ActuatorBank {
  double dt, r, fpa, kp, kv, tv, g, per_iref;
  int p;  // position-servoed branches: 5 (branch 6 force-commanded) or 6
  bool has_limit;
  double current_limit, voltage_limit, resistance, emf_constant;
  double phi[3][3], gamma[3][2], psi2[3], lam2[2], b[6], velocity_gain[6];
  double x[6][3], xw[6], i0[6], e0[6];
  // ActuatorBank.limit's results: the branches on a limit in the last step, whether any, their
  // b without the servo part, and dF/dv+ of the step (velocity_gain unless saturated).
  bool saturated[6] = {false, false, false, false, false, false};
  bool any_saturated = false;
  double b_step[6], step_gain[6];

  explicit ActuatorBank(nb::handle sc)
      : dt(scalar<double>(sc, "dt")),
        r(scalar<double>(sc, "bank_screw_ratio")),
        fpa(scalar<double>(sc, "bank_force_per_amp")),
        kp(scalar<double>(sc, "bank_position_kp")),
        kv(scalar<double>(sc, "bank_speed_kv")),
        tv(scalar<double>(sc, "bank_speed_tv")),
        g(scalar<double>(sc, "bank_speed_gain")),
        per_iref(scalar<double>(sc, "bank_force_per_current_ref")),
        p(scalar<int>(sc, "bank_position_branches")),
        has_limit(scalar<bool>(sc, "has_saturation")),
        current_limit(scalar<double>(sc, "bank_current_limit")),
        voltage_limit(scalar<double>(sc, "bank_voltage_limit")),
        resistance(scalar<double>(sc, "bank_resistance")),
        emf_constant(scalar<double>(sc, "bank_emf_constant")) {
    if (p != 5 && p != 6)
      throw std::invalid_argument("bank_position_branches: expected 5 or 6, got " +
                                  std::to_string(p));
    copy(array<double>(sc, "bank_phi", 9), &phi[0][0]);
    copy(array<double>(sc, "bank_gamma", 6), &gamma[0][0]);
    copy(array<double>(sc, "bank_psi2", 3), psi2);
    copy(array<double>(sc, "bank_lam2", 2), lam2);
    copy(array<double>(sc, "bank_current_per_velocity", 6), b);
    copy(array<double>(sc, "bank_velocity_gain", 6), velocity_gain);
    copy(array<double>(sc, "bank_electrical", 18), &x[0][0]);
    copy(array<double>(sc, "bank_speed_integral", size_t(p)), xw);
    std::copy_n(b, 6, b_step);
    std::copy_n(velocity_gain, 6, step_gain);
  }
  static void copy(const View<double> &a, double *out) { std::copy_n(a.data(), a.size(), out); }

  double mean_state_current(int i) const {  // x[i] @ psi2
    return x[i][0] * psi2[0] + x[i][1] * psi2[1] + x[i][2] * psi2[2];
  }

  /// ActuatorBank.prepare: f0 of F = f0 - velocity_gain * v_new [N]. `s_ref`, `s`, `v_ref`: the
  /// p servoed branches'; `extra`: force commands added to every branch (6,) or null.
  void prepare(const double *s_ref, const double *s, double f6_cmd, const double *v_ref,
               const double *extra, double f0[6]) {
    for (int i = 0; i < p; ++i) {
      e0[i] = kp * r * (s_ref[i] - s[i]);
      if (v_ref) e0[i] = e0[i] + r * v_ref[i];
      i0[i] = g * e0[i] + kv * xw[i] / tv;
    }
    if (p == 5) i0[5] = f6_cmd / fpa;
    if (extra)
      for (int i = 0; i < 6; ++i) i0[i] += extra[i] / fpa;
    for (int i = 0; i < 6; ++i) f0[i] = fpa * mean_state_current(i) + per_iref * i0[i];
  }

  /// ActuatorBank.limit: bound the prepared current references by the drive's limits,
  /// predicted at the start velocities v (6,) [m/s]; rewrites f0 when a branch saturates.
  void limit(const double v[6], double f0[6]) {
    if (!has_limit) return;
    any_saturated = false;
    double pred[6], lo[6], hi[6];
    for (int i = 0; i < 6; ++i) {
      const double w = r * v[i];
      hi[i] = np_min(current_limit, (voltage_limit - emf_constant * w) / resistance);
      lo[i] = np_max(-current_limit, (-voltage_limit - emf_constant * w) / resistance);
      pred[i] = i0[i] - b[i] * v[i];
      saturated[i] = (pred[i] > hi[i]) || (pred[i] < lo[i]);
      any_saturated = any_saturated || saturated[i];
    }
    if (!any_saturated) {
      std::copy_n(velocity_gain, 6, step_gain);
      return;
    }
    for (int i = 0; i < 6; ++i) {
      if (saturated[i]) i0[i] = np_min(np_max(pred[i], lo[i]), hi[i]);  // np.clip
      b_step[i] = saturated[i] ? 0.0 : b[i];
      step_gain[i] = per_iref * b_step[i] - fpa * lam2[1] * r;
    }
    for (int i = 0; i < 6; ++i) f0[i] = fpa * mean_state_current(i) + per_iref * i0[i];
  }

  /// ActuatorBank.commit: step-mean electromagnetic forces [N] and end-of-step currents [A];
  /// a saturated branch's speed integral is frozen.
  void commit(const double v_new[6], double force[6], double current[6]) {
    const double *bb = any_saturated ? b_step : b;
    for (int i = 0; i < 6; ++i) {
      const double i_held = i0[i] - bb[i] * v_new[i];
      const double w = r * v_new[i];
      const double mean_i = mean_state_current(i) + lam2[0] * i_held + lam2[1] * w;
      double xn[3];
      for (int j = 0; j < 3; ++j) {
        xn[j] = x[i][0] * phi[j][0] + x[i][1] * phi[j][1] + x[i][2] * phi[j][2];
        xn[j] += i_held * gamma[j][0];
        xn[j] += w * gamma[j][1];
      }
      std::copy_n(xn, 3, x[i]);
      if (i < p && !(any_saturated && saturated[i]))
        xw[i] = xw[i] + dt * (e0[i] - (1.0 + kp * dt) * w);
      force[i] = fpa * mean_i;
      current[i] = x[i][2];
    }
  }
};

}  // namespace pusupu
