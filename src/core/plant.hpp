// The plant the closed loop drives, one class per CorePlant.kind
// (pusupu.simulation.core_scenario.CorePlant). A new compiled plant is one more class behind
// this interface and one row of plant.cpp's kind table; the loop (engine.cpp) stays as it is.
#pragma once

#include <memory>

#include <Eigen/Core>
#include <nanobind/nanobind.h>

namespace pusupu {

/// Slider friction F_f(v) = -c_v v - F_c tanh(v / v_s) [N] at slider velocities v [m/s]
/// (pusupu.dynamics.SliderFriction).
struct SliderFriction {
  double viscous, coulomb, speed;  // c_v [N s/m], F_c [N], v_s [m/s]
};

/// What the loop asks of a plant (pusupu.dynamics.PinocchioModel's advance and closure_gap).
class Plant {
 public:
  virtual ~Plant() = default;
  /// Sizes of the tree's positions and velocities.
  virtual int nq() const = 0;
  virtual int nv() const = 0;
  /// The constrained accelerations a(q, v, tau) [m/s^2, rad/s^2]; valid until the next call.
  virtual const Eigen::VectorXd &accelerations(const Eigen::VectorXd &q,
                                               const Eigen::VectorXd &v,
                                               const Eigen::VectorXd &tau) = 0;
  /// Largest tip-to-hinge distance of the last solve [m].
  virtual double closure_gap() const = 0;
  /// Sets the armature of velocity index `i` [kg] (the friction's per-step slope, a saturated
  /// step's dt G).
  virtual void set_armature(int i, double value) = 0;
  /// The generalised forces J_P^T w (nv,) of a platform wrench w (6,) (force at O_B [N], moment
  /// about O_B [N m], frame A) at positions q, written into `tau`
  /// (PinocchioModel.platform_wrench_torques).
  virtual void platform_wrench_torques(const Eigen::VectorXd &q, const double w[6],
                                       Eigen::VectorXd &tau) = 0;
  /// This step's slider-force law u(v) = f0 - G v + F_f(v) (f0 [N], G [N s/m], (6,) each;
  /// `friction` null for none), held over the step, for a plant that evaluates it within the
  /// step (the minimal plant's RK4). The others take u at the start velocities in tau.
  virtual void hold(const double * /*f0*/, const double * /*G*/,
                    const SliderFriction * /*friction*/) {}
  /// One semi-implicit Euler step of the tree state under `tau` (PinocchioModel.advance:
  /// v += dt a(q, v, tau), q += dt v). A plant in other coordinates steps its own state and
  /// writes the sliders (q, v at the slider indices) and the middle branch's joints back.
  virtual void advance(Eigen::VectorXd &q, Eigen::VectorXd &v, const Eigen::VectorXd &tau,
                       double dt) {
    v += dt * accelerations(q, v, tau);
    q += dt * v;
  }
};

/// The plant of a CorePlant; std::invalid_argument (ValueError) naming an unknown kind.
std::unique_ptr<Plant> make_plant(nanobind::handle plant);

}  // namespace pusupu
