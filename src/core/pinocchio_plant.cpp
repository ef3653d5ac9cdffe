// pusupu.dynamics.PinocchioModel's constrained forward dynamics, on the scenario's own model.

#include "pinocchio_plant.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include <pinocchio/algorithm/constrained-dynamics.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/serialization/model.hpp>

#include "input.hpp"

namespace pusupu {

namespace {

/// Row `c` of a (c, 4, 4) array of homogeneous placements -> SE3.
pinocchio::SE3 placement(const View<double> &h, size_t c) {
  return pinocchio::SE3(Eigen::Map<const Eigen::Matrix<double, 4, 4, Eigen::RowMajor>>(
      h.data() + 16 * c));
}

}  // namespace

PinocchioPlant::PinocchioPlant(nb::handle plant) {
  if (scalar<std::string>(plant, "kind") != kind)
    throw std::invalid_argument("PinocchioPlant: a CorePlant of kind '" +
                                scalar<std::string>(plant, "kind") + "'");
  model.loadFromString(scalar<std::string>(plant, "model"));
  const View<int64_t> j1 = array<int64_t>(plant, "joint1_id");
  const size_t n = j1.size();
  const View<int64_t> j2 = array<int64_t>(plant, "joint2_id", n);
  const View<double> p1 = array<double>(plant, "joint1_placement", 16 * n),
                     p2 = array<double>(plant, "joint2_placement", 16 * n),
                     kp = array<double>(plant, "baumgarte_kp", n),
                     kd = array<double>(plant, "baumgarte_kd", n);
  for (size_t c = 0; c < n; ++c) {
    pinocchio::RigidConstraintModel cm(pinocchio::CONTACT_3D, model, size_t(j1.data()[c]),
                                       placement(p1, c), size_t(j2.data()[c]), placement(p2, c),
                                       pinocchio::LOCAL);
    cm.setBaumgarteCorrectorParameters(
        pinocchio::BaumgarteCorrectorParametersTpl<double>(kp.data()[c], kd.data()[c]));
    constraint_models.push_back(cm);
    constraint_datas.push_back(pinocchio::RigidConstraintData(cm));
  }
  prox = pinocchio::ProximalSettings(scalar<double>(plant, "accuracy"),
                                     scalar<double>(plant, "mu"),
                                     scalar<int>(plant, "max_iter"));
  platform_joint = scalar<size_t>(plant, "platform_joint_id");
  if (platform_joint == 0 || platform_joint >= size_t(model.njoints))
    throw std::invalid_argument("platform_joint_id: " + std::to_string(platform_joint) +
                                " is no joint of the model");
  platform_J = pinocchio::Data::Matrix6x::Zero(6, model.nv);
  data = std::make_unique<pinocchio::Data>(model);
  pinocchio::initConstraintDynamics(model, *data, constraint_models, constraint_datas);
}

const Eigen::VectorXd &PinocchioPlant::accelerations(const Eigen::VectorXd &q,
                                                     const Eigen::VectorXd &v,
                                                     const Eigen::VectorXd &tau) {
  return pinocchio::constraintDynamics(model, *data, q, v, tau, constraint_models,
                                       constraint_datas, prox);
}

void PinocchioPlant::platform_wrench_torques(const Eigen::VectorXd &q, const double w[6],
                                             Eigen::VectorXd &tau) {
  // pin.computeJointJacobians, then getJointJacobian(platform, LOCAL_WORLD_ALIGNED): the
  // Jacobian at O_B with frame-A axes, so the frame-A wrench applies directly. Same data as
  // the constraint solve, as in Python (constraintDynamics recomputes what it reads).
  pinocchio::computeJointJacobians(model, *data, q);
  pinocchio::getJointJacobian(model, *data, platform_joint, pinocchio::LOCAL_WORLD_ALIGNED,
                              platform_J);
  tau.noalias() = platform_J.transpose() * Eigen::Map<const Eigen::Matrix<double, 6, 1>>(w);
}

double PinocchioPlant::closure_gap() const {  // PinocchioModel.closure_gap
  double worst = 0.0;
  for (const auto &c : constraint_datas) {
    const auto &g = c.c1Mc2.translation();
    worst = std::max(worst, g[0] * g[0] + g[1] * g[1] + g[2] * g[2]);
  }
  return std::sqrt(worst);
}

std::unique_ptr<Plant> make_pinocchio_plant(nb::handle plant) {  // plant.cpp's kind table
  return std::make_unique<PinocchioPlant>(plant);
}

}  // namespace pusupu
