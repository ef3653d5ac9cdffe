// pusupu.kinematics.middle_pose: the platform pose (5,) [m, rad] from the middle branch's
// joints (theta1, theta2, d, theta4, theta5) at q indices mq.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>

#include <Eigen/Core>

namespace pusupu {

inline void middle_pose(const Eigen::VectorXd &q, const int64_t *mq, double pose[5]) {
  const double th1 = q[mq[0]], th2 = q[mq[1]], d = q[mq[2]], th4 = q[mq[3]], th5 = q[mq[4]];
  const double s1 = std::sin(th1), c1 = std::cos(th1), s2 = std::sin(th2), c2 = std::cos(th2);
  const double bb = th2 + th4;
  const double sb = std::sin(bb), cb = std::cos(bb), s5 = std::sin(th5), c5 = std::cos(th5);
  const double r02 = sb * c5;
  const double r12 = -c1 * s5 - s1 * cb * c5;
  const double r22 = c1 * cb * c5 - s1 * s5;
  pose[0] = -d * s2;
  pose[1] = d * s1 * c2;
  pose[2] = -d * c1 * c2;
  pose[3] = std::atan2(-r12, r22);
  pose[4] = std::asin(std::max(-1.0, std::min(1.0, r02)));
}

}  // namespace pusupu
