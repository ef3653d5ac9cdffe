// pusupu.identification.rule_tables.RuleTables.evaluate: the branch-6 T–S model on the same
// arrays (CoreScenario's ts_* fields).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <vector>

#include "input.hpp"

namespace pusupu {

struct RuleTables {
  size_t n_inputs, na, corners, n_rules;
  bool product, all_active, dense;
  View<int64_t> active, km2, strides, corner_offsets, rules, lookup;
  View<double> lower, upper, inv_span, tolerance, km1, corner_regressors, present, nodes,
      consequents;
  std::vector<double> xa, t, phi, w, g;
  std::vector<int64_t> j0, pos;

  explicit RuleTables(nb::handle sc)
      : n_inputs(scalar<size_t>(sc, "ts_n_inputs")),
        active(array<int64_t>(sc, "ts_active")),
        rules(array<int64_t>(sc, "ts_rules")),
        lookup(array<int64_t>(sc, "ts_lookup")) {
    if (n_inputs != 5) throw std::invalid_argument("the branch-6 T-S model must take the pose");
    na = active.size();
    corners = size_t(1) << na;
    n_rules = rules.size();
    product = scalar<bool>(sc, "ts_product");
    all_active = na == n_inputs;
    dense = lookup.size() > 0;
    km2 = array<int64_t>(sc, "ts_km2", na);
    strides = array<int64_t>(sc, "ts_strides", na);
    corner_offsets = array<int64_t>(sc, "ts_corner_offsets", corners);
    lower = array<double>(sc, "ts_lower", na);
    upper = array<double>(sc, "ts_upper", na);
    inv_span = array<double>(sc, "ts_inv_span", na);
    tolerance = array<double>(sc, "ts_tolerance", na);
    km1 = array<double>(sc, "ts_km1", na);
    corner_regressors = array<double>(sc, "ts_corner_regressors", corners * (na + 1));
    present = array<double>(sc, "ts_present", lookup.size());
    nodes = array<double>(sc, "ts_nodes", n_rules * na);
    consequents = array<double>(sc, "ts_consequents", n_rules * (na + 1));
    xa.resize(na), t.resize(na), phi.resize(corners * (na + 1)), w.resize(corners);
    g.resize(na), j0.resize(na), pos.resize(corners);
  }

  void active_inputs(const double *x) {
    for (size_t i = 0; i < na; ++i) xa[i] = all_active ? x[i] : x[active.data()[i]];
  }

  /// RuleTables.excess: excursion of each active input beyond the training range.
  void excess(const double *x, double *out) {
    active_inputs(x);
    for (size_t i = 0; i < na; ++i)
      out[i] = std::max(std::max(lower.data()[i] - xa[i], xa[i] - upper.data()[i]), 0.0);
  }

  /// RuleTables.evaluate: the model output at the pose x (5,); sets clamped / uncovered.
  double evaluate(const double *x, bool &clamped, bool &uncovered) {
    const double *lo = lower.data(), *hi = upper.data(), *tol = tolerance.data();
    active_inputs(x);
    double umin = std::numeric_limits<double>::infinity(), umax = -umin;
    for (size_t i = 0; i < na; ++i) {
      t[i] = (xa[i] - lo[i]) * inv_span.data()[i];  // u, then s - j0 below
      umin = std::min(umin, t[i]);
      umax = std::max(umax, t[i]);
    }
    clamped = false;
    if (umin < 0.0 || umax > 1.0) {
      for (size_t i = 0; i < na; ++i) {
        clamped = clamped || xa[i] < lo[i] - tol[i] || xa[i] > hi[i] + tol[i];
        t[i] = std::clamp(t[i], 0.0, 1.0);
      }
    }
    int64_t base = 0;
    for (size_t i = 0; i < na; ++i) {
      const double s = t[i] * km1.data()[i];
      j0[i] = std::min(static_cast<int64_t>(s), km2.data()[i]);
      t[i] = s - static_cast<double>(j0[i]);
      base += j0[i] * strides.data()[i];
    }
    const size_t width = na + 1;
    const double *creg = corner_regressors.data();
    double den = 0.0;
    for (size_t c = 0; c < corners; ++c) {
      const int64_t idx = base + corner_offsets.data()[c];
      double found;
      if (dense) {
        pos[c] = lookup.data()[idx];
        found = present.data()[idx];
      } else {  // np.searchsorted(rules, idx), clipped to the last rule
        const int64_t *r0 = rules.data();
        pos[c] = std::min<int64_t>(std::lower_bound(r0, r0 + n_rules, idx) - r0,
                                   int64_t(n_rules) - 1);
        found = r0[pos[c]] == idx ? 1.0 : 0.0;
      }
      double *ph = &phi[c * width];
      ph[0] = 1.0 - creg[c * width];
      double m = 1.0;
      for (size_t i = 0; i < na; ++i) {
        ph[i + 1] = t[i] - creg[c * width + i + 1];
        const double mem = 1.0 - std::abs(ph[i + 1]);
        m = i == 0 ? mem : (product ? m * mem : std::min(m, mem));
      }
      w[c] = m * found;
      den += w[c];
    }
    const double *th = consequents.data();
    if (den <= 0.0) {  // uncovered cell: the local model of the nearest stored rule
      uncovered = true;
      double gg = 0.0;
      for (size_t i = 0; i < na; ++i) {
        g[i] = static_cast<double>(j0[i]) + t[i];
        gg += g[i] * g[i];
      }
      size_t best = 0;
      double best_d2 = std::numeric_limits<double>::infinity();
      for (size_t r = 0; r < n_rules; ++r) {
        const double *nd = nodes.data() + r * na;
        double ng = 0.0, nn = 0.0;
        for (size_t i = 0; i < na; ++i) {
          ng += nd[i] * g[i];
          nn += nd[i] * nd[i];
        }
        const double d2 = gg - 2.0 * ng + nn;
        if (d2 < best_d2) best_d2 = d2, best = r;
      }
      const double *tb = th + best * width, *nd = nodes.data() + best * na;
      double sum = 0.0;
      for (size_t i = 0; i < na; ++i) sum += tb[i + 1] * (g[i] - nd[i]);
      return tb[0] + sum;
    }
    uncovered = false;
    double y = 0.0;
    for (size_t c = 0; c < corners; ++c) {
      const double wc = w[c] / den;
      const double *tc = th + pos[c] * width;
      for (size_t j = 0; j < width; ++j) y += phi[c * width + j] * wc * tc[j];
    }
    return y;
  }
};

}  // namespace pusupu
