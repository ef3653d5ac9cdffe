// Kane's-method inverse dynamics of the 6PUS-UPU robot, one batched call over N samples.
//
// A transcription of the numpy reference, per sample: pusupu.kinematics.platform_motion (the
// parts the dynamics reads), pusupu.dynamics.kane.KaneModel.generalized_forces (rods with their
// axial inertia and U-joint spin, the eight U-joint crosses),
// pusupu.dynamics.base.min_norm_solution (with pusupu.linalg's Cholesky) and the cheap
// sufficient workspace test pusupu.kinematics._valid_fast. The numpy model stays the
// reference; tests/test_kane_core.py holds the two together to 1e-12 relative.
//
// Units: pose (x, y, z [m], alpha, beta [rad]), task rates and accelerations likewise; forces
// [N], moments [N m]; G (5, 6) [-, m], rhs (5,) [N, N m].

#include "kane.hpp"

#include <algorithm>
#include <cmath>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nanobind/ndarray.h>
#include <nanobind/stl/optional.h>

#include "input.hpp"
#include "plant.hpp"

namespace nb = nanobind;

namespace {

inline void cross(const double a[3], const double b[3], double out[3]) {
  out[0] = a[1] * b[2] - a[2] * b[1];
  out[1] = a[2] * b[0] - a[0] * b[2];
  out[2] = a[0] * b[1] - a[1] * b[0];
}
inline double dot(const double a[3], const double b[3]) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

/// Lower Cholesky factor of an SPD n x n matrix (pusupu.linalg.cholesky; NaN on a bad pivot).
template <int n>
void cholesky(const double A[n][n], double L[n][n]) {
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < j; ++i) L[i][j] = 0.0;
    double s = A[j][j];
    for (int k = 0; k < j; ++k) s -= L[j][k] * L[j][k];
    L[j][j] = std::sqrt(s);
    const double inv = 1.0 / L[j][j];
    for (int i = j + 1; i < n; ++i) {
      double a = A[i][j];
      for (int k = 0; k < j; ++k) a -= L[i][k] * L[j][k];
      L[i][j] = a * inv;
    }
  }
}

using Array = nb::ndarray<nb::numpy, double>;
using In = nb::ndarray<const double, nb::c_contig, nb::device::cpu>;

Array owned(size_t count, std::initializer_list<size_t> shape, double *&data) {
  data = new double[count];
  nb::capsule owner(data, [](void *p) noexcept { delete[] static_cast<double *>(p); });
  return Array(data, shape, owner);
}

/// The robot's constants the Kane model reads (KaneModel's attributes, same names).
class Kane {
 public:
  Kane(double gravity, double platform_mass, const In &platform_inertia, double slider_mass,
       double link_mass, const In &link_inertias, double link_axial_inertia,
       const In &link_lengths, const In &rail_z_offset, double middle_upper_mass,
       double middle_lower_mass, double middle_upper_inertia, double middle_lower_inertia,
       double middle_axial_inertia, double middle_upper_length, double middle_lower_length,
       double cross_mass, double cross_inertia, const In &u_axes,
       const In &rail_xy, const In &hinge_local, double min_reach_margin, double slider_min,
       double slider_max, const In &jacobian_scale, double max_condition)
      : g_{0.0, 0.0, -gravity}, m_d_(platform_mass), m_h_(slider_mass), m_l_(link_mass),
        ia_l_(link_axial_inertia), m_zu_(middle_upper_mass), m_zl_(middle_lower_mass),
        i_zu_(middle_upper_inertia), i_zl_(middle_lower_inertia), ia_z_(middle_axial_inertia),
        l_u_(middle_upper_length),
        l_d_(middle_lower_length), m_c_(cross_mass), i_c_(cross_inertia),
        min_reach_(min_reach_margin), s_min_(slider_min), s_max_(slider_max),
        max_cond_(max_condition) {
    if (platform_inertia.size() != 9 || u_axes.size() != 18 || rail_xy.size() != 12 ||
        hinge_local.size() != 18 || jacobian_scale.size() != 5 || link_inertias.size() != 6 ||
        link_lengths.size() != 6 || rail_z_offset.size() != 6)
      throw std::invalid_argument("Kane: platform_inertia (3, 3), u_axes (6, 3), rail_xy "
                                  "(6, 2), hinge_local (6, 3), jacobian_scale (5,), "
                                  "link_inertias (6,), link_lengths (6,) and rail_z_offset (6,) "
                                  "expected");
    std::copy_n(link_inertias.data(), 6, i_l_);
    std::copy_n(link_lengths.data(), 6, L_);
    std::copy_n(rail_z_offset.data(), 6, z0_);
    std::copy_n(platform_inertia.data(), 9, &I_d_[0][0]);
    std::copy_n(u_axes.data(), 18, &ea_[0][0]);
    std::copy_n(rail_xy.data(), 12, &rail_[0][0]);
    std::copy_n(hinge_local.data(), 18, &hinge_[0][0]);
    std::copy_n(jacobian_scale.data(), 5, scale_);
  }

  /// (G (N, 5, 6), rhs (N, 5), u* (N, 6), n (N, 6), every sample passed the fast test).
  nb::tuple inverse_dynamics(const In &pose, const In &vel, const In &acc,
                             std::optional<In> force, std::optional<In> moment) const {
    const size_t n = batch(pose, vel, acc);
    if (force.has_value() != moment.has_value() ||
        (force && (force->size() != 3 * n || moment->size() != 3 * n)))
      throw std::invalid_argument("force, moment: expected (N, 3) each, or neither");
    double *G, *rhs, *u, *nd;
    Array G_a = owned(30 * n, {n, 5, 6}, G), rhs_a = owned(5 * n, {n, 5}, rhs),
          u_a = owned(6 * n, {n, 6}, u), n_a = owned(6 * n, {n, 6}, nd);
    const double *F = force ? force->data() : nullptr, *M = moment ? moment->data() : nullptr;
    bool valid = true;
    {
      nb::gil_scoped_release nogil;
      Motion m;
      for (size_t k = 0; k < n; ++k) {
        motion(&pose.data()[5 * k], &vel.data()[5 * k], &acc.data()[5 * k], m);
        dynamics(m, &pose.data()[5 * k], &vel.data()[5 * k], &acc.data()[5 * k],
                 F ? &F[3 * k] : nullptr, M ? &M[3 * k] : nullptr, &G[30 * k], &rhs[5 * k],
                 &u[6 * k], &nd[6 * k]);
        valid = valid && fast_valid(m);
      }
    }
    return nb::make_tuple(G_a, rhs_a, u_a, n_a, valid);
  }

  /// One sample of inverse_dynamics without its min-norm solution and workspace test: G (5, 6)
  /// and rhs (5,), with the sample's sliders, rates and accelerations (slider_motion's) when
  /// `s` is not null. F, M: the platform wrench (3,) each, or null.
  void terms(const double *pose, const double *vel, const double *acc, const double *F,
             const double *M, double *G, double *rhs, double *s, double *sd,
             double *sdd) const {
    Motion m;
    motion(pose, vel, acc, m);
    dynamics(m, pose, vel, acc, F, M, G, rhs, nullptr, nullptr);
    if (s) {
      std::copy_n(m.s, 6, s);
      std::copy_n(m.sd, 6, sd);
      std::copy_n(m.sdd, 6, sdd);
    }
  }

  /// terms() at acc = 0 and at each unit task acceleration e_k (rhs (6, 5): the bias and the
  /// columns of M plus it), one position-and-velocity pass for the six; G, the sliders, their
  /// rates and Jdot x' (the slider accelerations at acc = 0) from the first.
  void unit_terms(const double *pose, const double *vel, double *G, double (*rhs)[5], double *s,
                  double *sd, double *sdd) const {
    Motion m;
    Rates r;
    motion_rates(pose, vel, m, r);
    double acc[5], Gk[30];
    for (int k = 0; k < 6; ++k) {
      for (int j = 0; j < 5; ++j) acc[j] = j == k - 1 ? 1.0 : 0.0;
      motion_acc(acc, r, m);
      dynamics(m, pose, vel, acc, nullptr, nullptr, k == 0 ? G : Gk, rhs[k], nullptr, nullptr);
      if (k == 0) {
        std::copy_n(m.s, 6, s);
        std::copy_n(m.sd, 6, sd);
        std::copy_n(m.sdd, 6, sdd);
      }
    }
  }

  /// Slider positions [m], rates [m/s] and accelerations [m/s^2], (N, 6) each (the
  /// platform_motion fields sliders, sliders_dot, sliders_ddot; no workspace test).
  nb::tuple slider_motion(const In &pose, const In &vel, const In &acc) const {
    const size_t n = batch(pose, vel, acc);
    double *s, *sd, *sdd;
    Array s_a = owned(6 * n, {n, 6}, s), sd_a = owned(6 * n, {n, 6}, sd),
          sdd_a = owned(6 * n, {n, 6}, sdd);
    {
      nb::gil_scoped_release nogil;
      Motion m;
      for (size_t k = 0; k < n; ++k) {
        motion(&pose.data()[5 * k], &vel.data()[5 * k], &acc.data()[5 * k], m);
        std::copy_n(m.s, 6, &s[6 * k]);
        std::copy_n(m.sd, 6, &sd[6 * k]);
        std::copy_n(m.sdd, 6, &sdd[6 * k]);
      }
    }
    return nb::make_tuple(s_a, sd_a, sdd_a);
  }

 private:
  double g_[3], m_d_, m_h_, m_l_, ia_l_, m_zu_, m_zl_, i_zu_, i_zl_, ia_z_, l_u_, l_d_;
  double m_c_, i_c_, min_reach_, s_min_, s_max_, max_cond_;
  double I_d_[3][3], ea_[6][3], rail_[6][2], hinge_[6][3], scale_[5];
  // Per leg: link transverse inertia [kg m^2], link length [m], U-joint height minus the
  // slider coordinate [m] (an assembled robot's legs differ; robot.Robot's arrays).
  double i_l_[6], L_[6], z0_[6];

  /// What kinematics.platform_motion gives for one sample and the dynamics reads.
  struct Motion {
    double d, dd, ddd;                    // middle branch length [m] and its derivatives
    double th1, th1d, th1dd, th24dd;      // upper U's first angle; theta2'' + theta4''
    double R[3][3], W[3][5], omega[3], eps[3];
    double rho[6][3], Bd[6][3], Bdd[6][3];  // hinge offsets R r_i, hinge rates, accelerations
    double e[6][3], h[6], reach[6];       // A_i - B_i, its z, horizontal reach margin
    double s[6], sd[6], sdd[6];           // sliders and their derivatives
    double J[6][5];                       // J_H
  };

  static size_t batch(const In &pose, const In &vel, const In &acc) {
    const size_t n = pose.ndim() == 2 ? pose.shape(0) : 0;
    if (pose.ndim() != 2 || pose.shape(1) != 5 || vel.size() != 5 * n || acc.size() != 5 * n)
      throw std::invalid_argument("pose, vel, acc: expected (N, 5) each");
    return n;
  }

  /// What motion's acceleration part reads of its position and velocity part.
  struct Rates {
    double x, y, z, xd, yd, zd, rho2, rho, d, dd, th1d, rhod, num2;
    double bd, dl_d, sdl, cdl, sb, cb, Nn, Dn, h, num, hd, gd;
    double Jd[3][3], c1d[3], c2d[3];
    double t3[6][3], rel2[6];  // per leg: omega x (omega x rho_i), |B_i' - A_i'|^2
    double ey[3], ex[3], cxe[3], cwe[3], th2d, th4d, th5d;
  };

  /// kinematics.platform_motion for one sample (no workspace test).
  void motion(const double *pose, const double *vel, const double *acc, Motion &m) const {
    Rates r;
    motion_rates(pose, vel, m, r);
    motion_acc(acc, r, m);
  }

  /// The position and velocity part of motion (everything but th1dd, ddd, th24dd, eps, Bdd,
  /// sdd): the same expressions in the same order.
  void motion_rates(const double *pose, const double *vel, Motion &m, Rates &r) const {
    // ---- _middle_angles
    const double x = pose[0], y = pose[1], z = pose[2], alpha = pose[3], beta = pose[4];
    const double xd = vel[0], yd = vel[1], zd = vel[2];
    const double rho2 = y * y + z * z, rho = std::sqrt(rho2), d = std::sqrt(rho2 + x * x);
    const double th1 = std::atan2(y, -z);
    const double num1 = -z * yd + y * zd, th1d = num1 / rho2, rhod = (y * yd + z * zd) / rho;
    const double dd = (x * xd + y * yd + z * zd) / d;
    const double num2 = -rho * xd + x * rhod;
    const double th2d = num2 / (d * d);
    m.d = d, m.dd = dd, m.th1 = th1, m.th1d = th1d;
    r.x = x, r.y = y, r.z = z, r.xd = xd, r.yd = yd, r.zd = zd, r.rho2 = rho2, r.rho = rho;
    r.d = d, r.dd = dd, r.th1d = th1d, r.rhod = rhod, r.num2 = num2, r.th2d = th2d;

    // ---- _gamma: the dependent spin and its rate
    const double ad = vel[3], bd = vel[4];
    const double delta = alpha - th1, dl_d = ad - th1d;
    const double sdl = std::sin(delta), cdl = std::cos(delta), sb = std::sin(beta),
                 cb = std::cos(beta);
    const double Nn = sdl * sb, Dn = cdl;
    const double gamma = -std::atan2(Nn, Dn);
    const double Nd = cdl * sb * dl_d + sdl * cb * bd, Dd = -sdl * dl_d;
    const double h = Nn * Nn + Dn * Dn, num = Dn * Nd - Nn * Dd;
    const double hd = 2.0 * (Nn * Nd + Dn * Dd);
    const double gd = -num / h;
    const double a_delta = -sb / h, a_beta = -sdl * cdl * cb / h;
    const double grad[5] = {0.0, a_delta * z / rho2, -a_delta * y / rho2, a_delta, a_beta};
    r.bd = bd, r.dl_d = dl_d, r.sdl = sdl, r.cdl = cdl, r.sb = sb, r.cb = cb;
    r.Nn = Nn, r.Dn = Dn, r.h = h, r.num = num, r.hd = hd, r.gd = gd;

    // ---- rotation, J_d, W, omega
    const double ca = std::cos(alpha), sa = std::sin(alpha), cg = std::cos(gamma),
                 sg = std::sin(gamma);
    const double R[3][3] = {{cb * cg, -cb * sg, sb},
                            {ca * sg + sa * sb * cg, ca * cg - sa * sb * sg, -sa * cb},
                            {sa * sg - ca * sb * cg, sa * cg + ca * sb * sg, ca * cb}};
    const double Jd[3][3] = {{1.0, 0.0, sb}, {0.0, ca, -sa * cb}, {0.0, sa, ca * cb}};
    for (int i = 0; i < 3; ++i) {
      std::copy_n(R[i], 3, m.R[i]);
      std::copy_n(Jd[i], 3, r.Jd[i]);
      for (int j = 0; j < 5; ++j)
        m.W[i][j] = (j == 3 ? Jd[i][0] : j == 4 ? Jd[i][1] : 0.0) + Jd[i][2] * grad[j];
    }
    const double rates[3] = {ad, bd, gd};
    const double c1d[3] = {0.0, -sa * ad, ca * ad};
    const double c2d[3] = {cb * bd, -ca * cb * ad + sa * sb * bd, -sa * cb * ad - ca * sb * bd};
    for (int i = 0; i < 3; ++i) {
      m.omega[i] = Jd[i][0] * rates[0] + Jd[i][1] * rates[1] + Jd[i][2] * rates[2];
      r.c1d[i] = c1d[i], r.c2d[i] = c2d[i];
    }

    // ---- legs: hinges, sliders, J_H rows (n_i . (B_dot - A_dot) = 0)
    const double P[3] = {x, y, z}, Pd[3] = {xd, yd, zd};
    for (int i = 0; i < 6; ++i) {
      double *rho_i = m.rho[i], *Bd = m.Bd[i], *e = m.e[i], *t3 = r.t3[i];
      double B[3], t1[3], er[3];
      for (int k = 0; k < 3; ++k)
        rho_i[k] = R[k][0] * hinge_[i][0] + R[k][1] * hinge_[i][1] + R[k][2] * hinge_[i][2];
      cross(m.omega, rho_i, t1);
      cross(m.omega, t1, t3);
      for (int k = 0; k < 3; ++k) {
        B[k] = P[k] + rho_i[k];
        Bd[k] = Pd[k] + t1[k];
      }
      const double dx = B[0] - rail_[i][0], dy = B[1] - rail_[i][1];
      const double Li = L_[i], hi = std::sqrt(Li * Li - dx * dx - dy * dy);
      m.h[i] = hi;
      m.reach[i] = Li - std::sqrt(dx * dx + dy * dy);
      const double Az = B[2] + hi;  // the U-joint centre's height; the slider reads it less z0
      m.s[i] = Az - z0_[i];
      e[0] = rail_[i][0] - B[0], e[1] = rail_[i][1] - B[1], e[2] = Az - B[2];
      m.sd[i] = dot(e, Bd) / hi;
      const double rel[3] = {Bd[0], Bd[1], Bd[2] - m.sd[i]};
      r.rel2[i] = dot(rel, rel);
      cross(e, rho_i, er);
      for (int j = 0; j < 5; ++j)
        m.J[i][j] =
            ((j < 3 ? e[j] : 0.0) - (er[0] * m.W[0][j] + er[1] * m.W[1][j] + er[2] * m.W[2][j])) /
            hi;
    }

    // ---- lower U of the middle branch: R = Rx(th1) Ry(th2) Ry(th4) Rx(th5), its rates
    const double xhat[3] = {1.0, 0.0, 0.0}, ey[3] = {0.0, std::cos(th1), std::sin(th1)};
    const double ex[3] = {R[0][0], R[1][0], R[2][0]};
    double wrel[3], wc[3];
    for (int k = 0; k < 3; ++k) wrel[k] = m.omega[k] - th1d * xhat[k] - th2d * ey[k];
    const double th4d = dot(wrel, ey), th5d = dot(wrel, ex);
    for (int k = 0; k < 3; ++k) wc[k] = th1d * xhat[k] + (th2d + th4d) * ey[k];
    cross(xhat, ey, r.cxe);
    cross(wc, ex, r.cwe);
    std::copy_n(ey, 3, r.ey), std::copy_n(ex, 3, r.ex);
    r.th4d = th4d, r.th5d = th5d;
  }

  /// The acceleration part of motion: th1dd, ddd, th24dd, eps, Bdd, sdd.
  void motion_acc(const double *acc, const Rates &r, Motion &m) const {
    const double x = r.x, y = r.y, z = r.z, xd = r.xd, yd = r.yd, zd = r.zd, rho2 = r.rho2,
                 rho = r.rho, d = r.d, dd = r.dd, th1d = r.th1d, rhod = r.rhod;
    const double xdd = acc[0], ydd = acc[1], zdd = acc[2];
    const double th1dd = (-z * ydd + y * zdd) / rho2 - 2.0 * th1d * rho * rhod / rho2;
    const double ddd = (xd * xd + yd * yd + zd * zd + x * xdd + y * ydd + z * zdd - dd * dd) / d;
    const double rhodd = (yd * yd + zd * zd + y * ydd + z * zdd) / rho - rhod * rhod / rho;
    const double num2d = -rho * xdd + x * rhodd;
    const double th2dd = (num2d - 2.0 * r.num2 * dd / d) / (d * d);
    m.ddd = ddd, m.th1dd = th1dd;

    const double bd = r.bd, add = acc[3], bdd = acc[4];
    const double dl_d = r.dl_d, dl_dd = add - th1dd;
    const double sdl = r.sdl, cdl = r.cdl, sb = r.sb, cb = r.cb, Nn = r.Nn, Dn = r.Dn;
    const double Ndd = (-sdl * sb * (dl_d * dl_d) + cdl * sb * dl_dd + 2.0 * cdl * cb * dl_d * bd -
                        sdl * sb * (bd * bd) + sdl * cb * bdd);
    const double Ddd = -cdl * (dl_d * dl_d) - sdl * dl_dd;
    const double h = r.h, num = r.num, numd = Dn * Ndd - Nn * Ddd, hd = r.hd;
    const double gd = r.gd, gdd = -(numd * h - num * hd) / (h * h);

    const double racc[3] = {add, bdd, gdd};
    for (int i = 0; i < 3; ++i)
      m.eps[i] = (r.Jd[i][0] * racc[0] + r.Jd[i][1] * racc[1] + r.Jd[i][2] * racc[2]) +
                 r.c1d[i] * bd + r.c2d[i] * gd;

    const double Pdd[3] = {xdd, ydd, zdd};
    for (int i = 0; i < 6; ++i) {
      double *Bdd = m.Bdd[i], t2[3];
      cross(m.eps, m.rho[i], t2);
      for (int k = 0; k < 3; ++k) Bdd[k] = Pdd[k] + t2[k] + r.t3[i][k];
      m.sdd[i] = (dot(m.e[i], Bdd) - r.rel2[i]) / m.h[i];
    }

    const double xhat[3] = {1.0, 0.0, 0.0};
    double wrel2[3];
    for (int k = 0; k < 3; ++k)
      wrel2[k] = m.eps[k] - th1dd * xhat[k] -
                 (((r.th2d + r.th4d) * th1d) * r.cxe[k] + r.th5d * r.cwe[k]);
    const double th4dd = dot(wrel2, r.ey) - th2dd;
    m.th24dd = th2dd + th4dd;
  }

  /// KaneModel.generalized_forces and base.min_norm_solution for one sample (the latter
  /// skipped when u is null).
  void dynamics(const Motion &m, const double *pose, const double *vel, const double *acc,
                const double *F, const double *M, double *G, double *rhs, double *u,
                double *nvec) const {
    const double(&R)[3][3] = m.R;
    const double *omega = m.omega, *eps = m.eps;
    // ---- KaneModel.generalized_forces: platform
    double f_P[3], t_P[3], Iw[3][3], Iw_omega[3], Iw_eps[3], wIw[3];
    for (int i = 0; i < 3; ++i) f_P[i] = m_d_ * (g_[i] - acc[i]);
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) {
        double s = 0.0;  // (R I_d R^T)_ij
        for (int k = 0; k < 3; ++k)
          s += (R[i][0] * I_d_[0][k] + R[i][1] * I_d_[1][k] + R[i][2] * I_d_[2][k]) * R[j][k];
        Iw[i][j] = s;
      }
    for (int i = 0; i < 3; ++i) {
      Iw_omega[i] = dot(Iw[i], omega);
      Iw_eps[i] = dot(Iw[i], eps);
    }
    cross(omega, Iw_omega, wIw);
    for (int i = 0; i < 3; ++i) t_P[i] = -(Iw_eps[i] + wIw[i]);
    if (F)
      for (int i = 0; i < 3; ++i) f_P[i] += F[i], t_P[i] += M[i];

    // ---- sliders and the crosses they carry (only their z-force does work); links, rods from
    // A_i to B_i with angular velocity n x n' + sigma n, sigma = c q_a', c = e_a . n
    double f_A[6];
    for (int i = 0; i < 6; ++i) {
      const double *Bdd = m.Bdd[i], *ea = ea_[i], L = L_[i], i_l = i_l_[i];
      const double n[3] = {-m.e[i][0] / L, -m.e[i][1] / L, -m.e[i][2] / L};
      const double Ad[3] = {0.0, 0.0, m.sd[i]}, Add[3] = {0.0, 0.0, m.sdd[i]};
      double nd[3], ndd[3], ua[3], cnd[3], f_link[3], f_tn[3], f_B[3], rf[3];
      for (int r = 0; r < 3; ++r) {
        nd[r] = (m.Bd[i][r] - Ad[r]) / L;
        ndd[r] = (Bdd[r] - Add[r]) / L;
      }
      f_A[i] = (m_h_ + m_c_) * (g_[2] - m.sdd[i]);
      cross(ea, n, ua);
      const double c = dot(n, ea), cd = dot(nd, ea);
      const double den = 1.0 - c * c;
      const double qad = dot(nd, ua) / den;
      const double qadd = (dot(ndd, ua) + 2.0 * c * cd * qad) / den;
      const double sig = c * qad, sigd = cd * qad + c * qadd;
      const double q_a = -ia_l_ * sigd * c - i_c_ * qadd;
      const double ndn = dot(nd, nd);
      cross(n, nd, cnd);
      for (int r = 0; r < 3; ++r) {
        f_link[r] = m_l_ * (g_[r] - 0.5 * (Add[r] + Bdd[r]));
        f_tn[r] = (ia_l_ * sig * cnd[r] + (q_a / den) * ua[r] - i_l * (ndd[r] + ndn * n[r])) / L;
        f_B[r] = 0.5 * f_link[r] + f_tn[r];
      }
      f_A[i] = f_A[i] + 0.5 * f_link[2] - f_tn[2];
      cross(m.rho[i], f_B, rf);
      for (int r = 0; r < 3; ++r) f_P[r] += f_B[r], t_P[r] += rf[r];
    }

    // ---- middle UPU branch: two rods along s = P / d, spinning at sigma = theta1' s_x
    const double *P = pose, *Pd = vel, *Pdd = acc, d = m.d, dd = m.dd, ddd = m.ddd;
    double sv[3], sdv[3], sddv[3], f_u[3], f_l[3], f_s[3], t_s[3], ts_s[3];
    for (int r = 0; r < 3; ++r) {
      sv[r] = P[r] / d;
      sdv[r] = (Pd[r] - sv[r] * dd) / d;
      sddv[r] = (Pdd[r] - 2.0 * sdv[r] * dd - sv[r] * ddd) / d;
      f_u[r] = m_zu_ * (g_[r] - 0.5 * l_u_ * sddv[r]);
      f_l[r] = m_zl_ * (g_[r] - (Pdd[r] - 0.5 * l_d_ * sddv[r]));
      f_s[r] = 0.5 * (l_u_ * f_u[r] - l_d_ * f_l[r]);
    }
    const double sig_m = m.th1d * sv[0], sigd_m = m.th1dd * sv[0] + m.th1d * sdv[0];
    cross(sv, sddv, t_s);
    for (int r = 0; r < 3; ++r) t_s[r] = -(i_zu_ + i_zl_) * t_s[r] - ia_z_ * sig_m * sdv[r];
    cross(t_s, sv, ts_s);
    const double sfs = dot(sv, f_s);
    // The lower cross moves with O_B and turns at theta1' x + (theta2' + theta4') e_y; its
    // torque on e_y works through the platform's W.
    const double ey[3] = {0.0, std::cos(m.th1), std::sin(m.th1)};
    for (int r = 0; r < 3; ++r) {
      const double f_mid = f_l[r] + (f_s[r] - sv[r] * sfs) / d + ts_s[r] / d;
      f_P[r] = f_P[r] + f_mid + m_c_ * (g_[r] - Pdd[r]);
      t_P[r] = t_P[r] - (i_c_ * m.th24dd) * ey[r];
    }
    // Generalised force on theta1 (rods' spin, both crosses' turn about x), carried through
    // theta1' = (-z y' + y z') / (y^2 + z^2).
    const double q_th1 = -ia_z_ * sigd_m * sv[0] - 2.0 * i_c_ * m.th1dd;
    const double rho2 = P[1] * P[1] + P[2] * P[2];

    // ---- Kane's equation G u = F': G = J_H^T, F' = -(W^T t_P + J_H^T f_A + [f_P, 0])
    for (int j = 0; j < 5; ++j) {
      double q = m.W[0][j] * t_P[0] + m.W[1][j] * t_P[1] + m.W[2][j] * t_P[2];
      double fa = 0.0;
      for (int i = 0; i < 6; ++i) fa += f_A[i] * m.J[i][j];
      q += fa;
      if (j < 3) q += f_P[j];
      if (j == 1) q -= q_th1 * P[2] / rho2;
      if (j == 2) q += q_th1 * P[1] / rho2;
      rhs[j] = -q;
      for (int i = 0; i < 6; ++i) G[6 * j + i] = m.J[i][j];
    }

    if (!u) return;  // terms(): G and rhs only
    // ---- base.min_norm_solution: u* = G^T (G G^T)^-1 rhs, n from the sign reference
    static const double e_ref[6] = {-1.0, 1.0, -1.0, 1.0, -1.0, 1.0};
    double GGt[5][5], Lc[5][5], b[5][2], yv[5][2], xv[5][2];
    for (int i = 0; i < 5; ++i) {
      for (int j = 0; j < 5; ++j) {
        double s = 0.0;
        for (int k = 0; k < 6; ++k) s += G[6 * i + k] * G[6 * j + k];
        GGt[i][j] = s;
      }
      double ge = 0.0;
      for (int k = 0; k < 6; ++k) ge += G[6 * i + k] * e_ref[k];
      b[i][0] = rhs[i];
      b[i][1] = ge;
    }
    cholesky<5>(GGt, Lc);
    for (int c = 0; c < 2; ++c) {
      for (int i = 0; i < 5; ++i) {
        double a = b[i][c];
        for (int k = 0; k < i; ++k) a -= Lc[i][k] * yv[k][c];
        yv[i][c] = a / Lc[i][i];
      }
      for (int i = 4; i >= 0; --i) {
        double a = yv[i][c];
        for (int k = i + 1; k < 5; ++k) a -= Lc[k][i] * xv[k][c];
        xv[i][c] = a / Lc[i][i];
      }
    }
    double pe[6], pp = 0.0;
    for (int k = 0; k < 6; ++k) {
      double y0 = 0.0, y1 = 0.0;
      for (int i = 0; i < 5; ++i) y0 += G[6 * i + k] * xv[i][0], y1 += G[6 * i + k] * xv[i][1];
      u[k] = y0;
      pe[k] = e_ref[k] - y1;
      pp += pe[k] * pe[k];
    }
    const double pn = std::sqrt(pp);
    for (int k = 0; k < 6; ++k) nvec[k] = pe[k] / pn;
  }

  /// kinematics._valid_fast for one sample: reach and stroke margins, and
  /// cond(J_H) <= sqrt(tr(JtJ) tr(JtJ^-1)) below the bound (a sufficient test).
  bool fast_valid(const Motion &m) const {
    for (int i = 0; i < 6; ++i)
      if (!(m.reach[i] > min_reach_ && m.s[i] > s_min_ && m.s[i] < s_max_)) return false;
    double JtJ[5][5], Lj[5][5], tr = 0.0, tr_inv = 0.0;
    for (int i = 0; i < 5; ++i)
      for (int j = 0; j < 5; ++j) {
        double s = 0.0;
        for (int k = 0; k < 6; ++k) s += (m.J[k][i] * scale_[i]) * (m.J[k][j] * scale_[j]);
        JtJ[i][j] = s;
      }
    cholesky<5>(JtJ, Lj);
    double X[5][5] = {};  // L^-1, so tr(JtJ^-1) = ||L^-1||_F^2 (linalg.inverse_trace)
    for (int i = 0; i < 5; ++i) {
      tr += JtJ[i][i];
      X[i][i] = 1.0 / Lj[i][i];
      for (int j = 0; j < i; ++j) {
        double s = 0.0;
        for (int k = j; k < i; ++k) s += Lj[i][k] * X[k][j];
        X[i][j] = -s * X[i][i];
      }
    }
    for (int i = 0; i < 5; ++i)
      for (int j = 0; j <= i; ++j) tr_inv += X[i][j] * X[i][j];
    return std::sqrt(tr * tr_inv) < max_cond_;
  }
};

/// The plant of kind "minimal": pusupu.simulation.plants.MinimalPlant (kane="core"), its
/// operations in the same order on the same Kane terms. The state is the pose x and its rates;
/// the engine's tree vectors carry what the loop reads: the sliders at the slider indices and
/// the middle branch's joints (its closed-form inverse kinematics) at theirs. Integrator
/// "euler": the slider forces arrive in tau at the slider indices, a wrench's J_P^T w at the
/// middle branch's v indices (platform_wrench_torques writes both), the servos' dt G and the
/// friction's slope on the armature. Integrator "rk4": the step's slider-force law (hold) and
/// wrench are held and evaluated at each of the four stages, on the physical armature.
class MinimalPlant final : public pusupu::Plant {
 public:
  explicit MinimalPlant(nb::handle plant)
      : kane_obj_(pusupu::object(plant, "kane")), kane_(nb::cast<const Kane *>(kane_obj_)) {
    const auto sq = pusupu::array<int64_t>(plant, "slider_q", 6),
               sv = pusupu::array<int64_t>(plant, "slider_v", 6),
               mq = pusupu::array<int64_t>(plant, "middle_q", 5),
               mv = pusupu::array<int64_t>(plant, "middle_v", 5);
    std::copy_n(sq.data(), 6, sq_), std::copy_n(sv.data(), 6, sv_);
    std::copy_n(mq.data(), 5, mq_), std::copy_n(mv.data(), 5, mv_);
    const auto arm = pusupu::array<double>(plant, "armature");
    nv_ = int(arm.size());
    arm_.assign(arm.data(), arm.data() + nv_);
    for (int i = 0; i < 6; ++i)
      if (sq_[i] < 0 || sq_[i] >= nv_ || sv_[i] < 0 || sv_[i] >= nv_)
        throw std::invalid_argument("MinimalPlant: slider index out of the tree");
    for (int i = 0; i < 5; ++i)
      if (mq_[i] < 0 || mq_[i] >= nv_ || mv_[i] < 0 || mv_[i] >= nv_)
        throw std::invalid_argument("MinimalPlant: middle-branch index out of the tree");
    tool_ = pusupu::scalar<double>(plant, "tool_mass");
    gravity_ = pusupu::scalar<double>(plant, "gravity");
    rotor_ = pusupu::scalar<double>(plant, "rotor_inertia");
    const std::string integrator = pusupu::scalar<std::string>(plant, "integrator");
    if (integrator != "euler" && integrator != "rk4")
      throw std::invalid_argument("MinimalPlant: integrator 'euler' or 'rk4' expected, got '" +
                                  integrator + "'");
    rk4_ = integrator == "rk4";
    std::copy_n(pusupu::array<double>(plant, "pose0", 5).data(), 5, x_);
    std::fill_n(xd_, 5, 0.0);  // every built scenario starts at rest (core_scenario checks)
    zero_ = Eigen::VectorXd::Zero(nv_);
    evaluate();
  }

  int nq() const override { return nv_; }
  int nv() const override { return nv_; }
  /// Nothing to solve: the state's terms are evaluated when it is reached.
  const Eigen::VectorXd &accelerations(const Eigen::VectorXd &, const Eigen::VectorXd &,
                                       const Eigen::VectorXd &) override {
    return zero_;
  }
  double closure_gap() const override { return 0.0; }  // closed by construction
  void set_armature(int i, double value) override { arm_[size_t(i)] = value; }

  /// Euler: MinimalPlant._wrench_forces at the middle branch's v indices, the slider entries
  /// zero (the engine adds the slider forces). RK4: the wrench is kept for the stages.
  void platform_wrench_torques(const Eigen::VectorXd &, const double w[6],
                               Eigen::VectorXd &tau) override {
    tau.setZero();
    if (rk4_) {
      std::copy_n(w, 6, wrench_), has_wrench_ = true;
      return;
    }
    if (failed_) return;
    double f[5];
    wrench_forces(w, f);
    for (int j = 0; j < 5; ++j) tau[mv_[j]] = f[j];
  }

  void hold(const double *f0, const double *G, const pusupu::SliderFriction *friction) override {
    std::copy_n(f0, 6, f0_), std::copy_n(G, 6, G_);
    has_friction_ = friction != nullptr;
    if (friction) friction_ = *friction;
  }

  /// MinimalPlant.step: Euler, x'' of tau on the armature, x' += dt x'', x += dt x'; or RK4.
  void advance(Eigen::VectorXd &q, Eigen::VectorXd &v, const Eigen::VectorXd &tau,
               double dt) override {
    if (!failed_ && rk4_) {
      rk4(dt);
    } else if (!failed_) {
      double a[6], force[6], extra[5], xdd[5];
      for (int k = 0; k < 6; ++k) force[k] = tau[sv_[k]], a[k] = arm_[size_t(sv_[k])];
      for (int j = 0; j < 5; ++j) extra[j] = tau[mv_[j]];
      acceleration(force, a, extra, xdd);
      for (int j = 0; j < 5; ++j) xd_[j] = xd_[j] + dt * xdd[j];
      for (int j = 0; j < 5; ++j) x_[j] = x_[j] + dt * xd_[j];
      evaluate();
    }
    write(q, v);
  }

 private:
  static constexpr double kZero[5] = {0.0, 0.0, 0.0, 0.0, 0.0};

  /// MinimalPlant._acceleration: (M + J^T A J + m E) x'' = J^T force - bias(a) + extra (the
  /// wrench's J_P^T w, or zeros) by Cholesky; NaN on a bad pivot (the state goes NaN, the loop
  /// stops).
  void acceleration(const double force[6], const double a[6], const double extra[5],
                    double xdd[5]) const {
    double A[5][5], L[5][5], r[5], y[5];
    for (int i = 0; i < 5; ++i)  // mass_matrix(a)
      for (int j = 0; j < 5; ++j) {
        double t = 0.0;
        for (int k = 0; k < 6; ++k) t += J_[k][i] * (a[k] * J_[k][j]);
        A[i][j] = M_[i][j] + t;
      }
    for (int i = 0; i < 3; ++i) A[i][i] += tool_;
    for (int j = 0; j < 5; ++j) {  // J^T force - bias(a) + J_P^T w
      double h = 0.0, f = 0.0;
      for (int k = 0; k < 6; ++k) h += J_[k][j] * (a[k] * jd_[k]);
      h = b_[j] + h;
      if (j == 2) h += tool_ * gravity_;
      for (int k = 0; k < 6; ++k) f += J_[k][j] * force[k];
      r[j] = (f - h) + extra[j];
    }
    cholesky<5>(A, L);
    for (int i = 0; i < 5; ++i) {
      double t = r[i];
      for (int k = 0; k < i; ++k) t -= L[i][k] * y[k];
      y[i] = t / L[i][i];
    }
    for (int i = 4; i >= 0; --i) {
      double t = y[i];
      for (int k = i + 1; k < 5; ++k) t -= L[k][i] * xdd[k];
      xdd[i] = t / L[i][i];
    }
  }

  /// MinimalPlant._wrench_forces: J_P^T w = F'(x, x', 0) - F'(x, x', 0; w) (5,) at the state.
  void wrench_forces(const double w[6], double out[5]) const {
    double G[30], rhs[5];
    kane_->terms(x_, xd_, kZero, w, w + 3, G, rhs, nullptr, nullptr, nullptr);
    for (int j = 0; j < 5; ++j) out[j] = b_[j] - rhs[j];
  }

  /// MinimalPlant._rk4_step: classical RK4 of (x, x') under the held law f0 - G s' + F_f(s')
  /// (and wrench), stages at 0, dt/2, dt/2, dt on the physical armature, weights 1, 2, 2, 1 / 6.
  void rk4(double dt) {
    const double h[4] = {0.0, 0.5 * dt, 0.5 * dt, dt};
    double x0[5], v0[5], rate[4][5], acc[4][5], a[6], force[6], extra[5] = {0, 0, 0, 0, 0};
    std::copy_n(x_, 5, x0), std::copy_n(xd_, 5, v0), std::fill_n(a, 6, rotor_);
    for (int s = 0; s < 4; ++s) {
      if (s) {  // the stage's state from the previous stage's slopes
        for (int j = 0; j < 5; ++j) x_[j] = x0[j] + h[s] * rate[s - 1][j];
        for (int j = 0; j < 5; ++j) xd_[j] = v0[j] + h[s] * acc[s - 1][j];
        evaluate();
        if (failed_) return;
      }
      for (int k = 0; k < 6; ++k) force[k] = f0_[k] - G_[k] * sd_[k];
      if (has_friction_)  // SliderFriction.force
        for (int k = 0; k < 6; ++k)
          force[k] += -friction_.viscous * sd_[k] -
                      friction_.coulomb * std::tanh(sd_[k] / friction_.speed);
      if (has_wrench_) wrench_forces(wrench_, extra);
      acceleration(force, a, extra, acc[s]);
      std::copy_n(xd_, 5, rate[s]);
    }
    const double w = dt / 6.0;
    for (int j = 0; j < 5; ++j)
      x_[j] = x0[j] + w * (((rate[0][j] + 2.0 * rate[1][j]) + 2.0 * rate[2][j]) + rate[3][j]);
    for (int j = 0; j < 5; ++j)
      xd_[j] = v0[j] + w * (((acc[0][j] + 2.0 * acc[1][j]) + 2.0 * acc[2][j]) + acc[3][j]);
    evaluate();
  }

  /// MinimalPlant._evaluate: sliders, J_s, Jdot_s x', M and b at (x, x').
  void evaluate() {
    if (!(x_[2] < 0.0)) return fail();
    double G[30], rhs[6][5];
    kane_->unit_terms(x_, xd_, G, rhs, s_, sd_, jd_);
    for (int j = 0; j < 5; ++j)
      for (int i = 0; i < 6; ++i) J_[i][j] = G[6 * j + i];
    bool finite = true;
    double Mk[5][5];
    for (int i = 0; i < 5; ++i) {
      b_[i] = rhs[0][i];
      for (int k = 0; k < 5; ++k) Mk[i][k] = rhs[k + 1][i] - rhs[0][i];
    }
    for (int i = 0; i < 5; ++i) {
      finite = finite && std::isfinite(b_[i]);
      for (int j = 0; j < 5; ++j) {
        M_[i][j] = 0.5 * (Mk[i][j] + Mk[j][i]);
        finite = finite && std::isfinite(M_[i][j]);
      }
    }
    for (int i = 0; i < 6; ++i) finite = finite && std::isfinite(s_[i]) && std::isfinite(sd_[i]);
    if (!finite) fail();
  }

  void fail() {
    failed_ = true;
    std::fill_n(x_, 5, NAN), std::fill_n(xd_, 5, NAN), std::fill_n(s_, 6, NAN);
    std::fill_n(sd_, 6, NAN);
  }

  /// The loop's view: sliders and their rates, the middle branch's joints (theta1, theta2,
  /// d, theta4, theta5) of x, as kinematics.platform_motion computes them.
  void write(Eigen::VectorXd &q, Eigen::VectorXd &v) const {
    for (int i = 0; i < 6; ++i) q[sq_[i]] = s_[i], v[sv_[i]] = sd_[i];
    const double x = x_[0], y = x_[1], z = x_[2], alpha = x_[3], beta = x_[4];
    const double rho = std::sqrt(y * y + z * z), d = std::sqrt(y * y + z * z + x * x);
    const double th1 = std::atan2(y, -z), th2 = std::atan2(-x, rho);
    // R = Rx(alpha) Ry(beta) Rz(gamma), gamma the dependent spin (kinematics._gamma).
    const double delta = alpha - th1, sb = std::sin(beta), cb = std::cos(beta);
    const double gamma = -std::atan2(std::sin(delta) * sb, std::cos(delta));
    const double ca = std::cos(alpha), sa = std::sin(alpha), cg = std::cos(gamma),
                 sg = std::sin(gamma);
    const double R[3][3] = {{cb * cg, -cb * sg, sb},
                            {ca * sg + sa * sb * cg, ca * cg - sa * sb * sg, -sa * cb},
                            {sa * sg - ca * sb * cg, sa * cg + ca * sb * sg, ca * cb}};
    // Ry(th4) Rx(th5) = (Rx(th1) Ry(th2))^T R.
    const double s1 = std::sin(th1), c1 = std::cos(th1), s2 = std::sin(th2), c2 = std::cos(th2);
    const double U[3][3] = {{c2, 0.0, s2}, {s1 * s2, c1, -s1 * c2}, {-c1 * s2, s1, c1 * c2}};
    auto Mij = [&](int i, int j) {
      return U[0][i] * R[0][j] + U[1][i] * R[1][j] + U[2][i] * R[2][j];
    };
    const double th4 = std::atan2(-Mij(2, 0), Mij(0, 0));
    const double th5 = std::atan2(-Mij(1, 2), Mij(1, 1));
    const double joints[5] = {th1, th2, d, th4, th5};
    for (int j = 0; j < 5; ++j) q[mq_[j]] = failed_ ? NAN : joints[j];
  }

  nb::object kane_obj_;  // keeps the Kane alive for the run
  const Kane *kane_;
  int nv_ = 0;
  int64_t sq_[6], sv_[6], mq_[5], mv_[5];
  std::vector<double> arm_;
  double tool_ = 0.0, gravity_ = 0.0, rotor_ = 0.0;
  double x_[5], xd_[5], M_[5][5], b_[5], J_[6][5], jd_[6], s_[6], sd_[6];
  bool failed_ = false, rk4_ = false;
  // RK4's held inputs of the step: the slider-force law (hold) and the wrench [N, N m].
  double f0_[6] = {}, G_[6] = {}, wrench_[6] = {};
  bool has_friction_ = false, has_wrench_ = false;
  pusupu::SliderFriction friction_{0.0, 0.0, 1.0};
  Eigen::VectorXd zero_;
};

}  // namespace

namespace pusupu {
std::unique_ptr<Plant> make_minimal_plant(nb::handle plant) {  // plant.cpp's kind table
  if (scalar<std::string>(plant, "kind") != "minimal")
    throw std::invalid_argument("MinimalPlant: a CorePlant of kind '" +
                                scalar<std::string>(plant, "kind") + "'");
  return std::make_unique<MinimalPlant>(plant);
}
}  // namespace pusupu

void bind_kane(nb::module_ &m) {
  nb::class_<Kane>(m, "Kane", "Kane's-method inverse dynamics (pusupu.dynamics.KaneModel).")
      .def(nb::init<double, double, const In &, double, double, const In &, double, const In &,
                    const In &, double, double, double, double, double, double, double, double,
                    double, const In &, const In &, const In &, double, double, double,
                    const In &, double>(),
           nb::arg("gravity"), nb::arg("platform_mass"), nb::arg("platform_inertia"),
           nb::arg("slider_mass"), nb::arg("link_mass"), nb::arg("link_inertias"),
           nb::arg("link_axial_inertia"), nb::arg("link_lengths"), nb::arg("rail_z_offset"),
           nb::arg("middle_upper_mass"),
           nb::arg("middle_lower_mass"), nb::arg("middle_upper_inertia"),
           nb::arg("middle_lower_inertia"), nb::arg("middle_axial_inertia"),
           nb::arg("middle_upper_length"), nb::arg("middle_lower_length"),
           nb::arg("cross_mass"), nb::arg("cross_inertia"), nb::arg("u_axes"), nb::arg("rail_xy"),
           nb::arg("hinge_local"), nb::arg("min_reach_margin"), nb::arg("slider_min"),
           nb::arg("slider_max"), nb::arg("jacobian_scale"), nb::arg("max_condition"))
      .def("inverse_dynamics", &Kane::inverse_dynamics, nb::arg("pose"), nb::arg("vel"),
           nb::arg("acc"), nb::arg("force").none() = nb::none(),
           nb::arg("moment").none() = nb::none(),
           "(G (N, 5, 6), rhs (N, 5), u* (N, 6), n (N, 6), all samples pass the fast "
           "workspace test)")
      .def("slider_motion", &Kane::slider_motion, nb::arg("pose"), nb::arg("vel"),
           nb::arg("acc"), "(sliders, sliders_dot, sliders_ddot), (N, 6) each [m, m/s, m/s^2]");
}
