// pusupu.actuators.ActuatorBank: five position servos and the force-commanded branch 6, the
// exact-ZOH step of BankMatrices from the state BankState (CoreScenario's bank_* fields).
#pragma once

#include <algorithm>

#include "input.hpp"

namespace pusupu {

struct ActuatorBank {
  double dt, r, fpa, kp, kv, tv, g, per_iref;
  double phi[3][3], gamma[3][2], psi2[3], lam2[2], b[6], velocity_gain[6];
  double x[6][3], xw[5], i0[6], e0[5];

  explicit ActuatorBank(nb::handle sc)
      : dt(scalar<double>(sc, "dt")),
        r(scalar<double>(sc, "bank_screw_ratio")),
        fpa(scalar<double>(sc, "bank_force_per_amp")),
        kp(scalar<double>(sc, "bank_position_kp")),
        kv(scalar<double>(sc, "bank_speed_kv")),
        tv(scalar<double>(sc, "bank_speed_tv")),
        g(scalar<double>(sc, "bank_speed_gain")),
        per_iref(scalar<double>(sc, "bank_force_per_current_ref")) {
    copy(array<double>(sc, "bank_phi", 9), &phi[0][0]);
    copy(array<double>(sc, "bank_gamma", 6), &gamma[0][0]);
    copy(array<double>(sc, "bank_psi2", 3), psi2);
    copy(array<double>(sc, "bank_lam2", 2), lam2);
    copy(array<double>(sc, "bank_current_per_velocity", 6), b);
    copy(array<double>(sc, "bank_velocity_gain", 6), velocity_gain);
    copy(array<double>(sc, "bank_electrical", 18), &x[0][0]);
    copy(array<double>(sc, "bank_speed_integral", 5), xw);
  }
  static void copy(const View<double> &a, double *out) { std::copy_n(a.data(), a.size(), out); }

  double mean_state_current(int i) const {  // x[i] @ psi2
    return x[i][0] * psi2[0] + x[i][1] * psi2[1] + x[i][2] * psi2[2];
  }

  /// ActuatorBank.prepare: f0 of F = f0 - velocity_gain * v_new [N].
  void prepare(const double *s_ref, const double *s, double f6_cmd, const double *v_ref,
               double f0[6]) {
    for (int i = 0; i < 5; ++i) {
      e0[i] = kp * r * (s_ref[i] - s[i]);
      if (v_ref) e0[i] = e0[i] + r * v_ref[i];
      i0[i] = g * e0[i] + kv * xw[i] / tv;
    }
    i0[5] = f6_cmd / fpa;
    for (int i = 0; i < 6; ++i) f0[i] = fpa * mean_state_current(i) + per_iref * i0[i];
  }

  /// ActuatorBank.commit: step-mean electromagnetic forces [N] and end-of-step currents [A].
  void commit(const double v_new[6], double force[6], double current[6]) {
    for (int i = 0; i < 6; ++i) {
      const double i_held = i0[i] - b[i] * v_new[i];
      const double w = r * v_new[i];
      const double mean_i = mean_state_current(i) + lam2[0] * i_held + lam2[1] * w;
      double xn[3];
      for (int j = 0; j < 3; ++j) {
        xn[j] = x[i][0] * phi[j][0] + x[i][1] * phi[j][1] + x[i][2] * phi[j][2];
        xn[j] += i_held * gamma[j][0];
        xn[j] += w * gamma[j][1];
      }
      std::copy_n(xn, 3, x[i]);
      if (i < 5) xw[i] = xw[i] + dt * (e0[i] - (1.0 + kp * dt) * w);
      force[i] = fpa * mean_i;
      current[i] = x[i][2];
    }
  }
};

}  // namespace pusupu
