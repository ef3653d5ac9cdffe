// The Pinocchio constrained plant: pusupu.dynamics.PinocchioModel in C++ (its model, the six
// CONTACT_3D closures and the proximal settings; its advance's constraintDynamics).
#pragma once

#include <memory>

#include <pinocchio/algorithm/contact-info.hpp>
#include <pinocchio/algorithm/proximal.hpp>
#include <pinocchio/multibody/data.hpp>
#include <pinocchio/multibody/model.hpp>

#include "plant.hpp"

namespace pusupu {

class PinocchioPlant final : public Plant {
 public:
  static constexpr const char *kind = "pinocchio";

  /// From a CorePlant of this kind: the serialised model (armature and gravity as Python set
  /// them) and the closures rebuilt in the LOCAL frame with their Baumgarte gains.
  explicit PinocchioPlant(nanobind::handle plant);

  int nq() const override { return model.nq; }
  int nv() const override { return model.nv; }
  const Eigen::VectorXd &accelerations(const Eigen::VectorXd &q, const Eigen::VectorXd &v,
                                       const Eigen::VectorXd &tau) override;
  double closure_gap() const override;
  void set_armature(int i, double value) override { model.armature[i] = value; }
  void platform_wrench_torques(const Eigen::VectorXd &q, const double w[6],
                               Eigen::VectorXd &tau) override;

  pinocchio::Model model;
  std::unique_ptr<pinocchio::Data> data;
  pinocchio::RigidConstraintModelVector constraint_models;
  pinocchio::RigidConstraintDataVector constraint_datas;
  pinocchio::ProximalSettings prox;
  size_t platform_joint;                  // the joint whose LOCAL_WORLD_ALIGNED Jacobian is J_P
  pinocchio::Data::Matrix6x platform_J;  // 6 x nv; the columns off the support stay zero
};

}  // namespace pusupu
