#include "ur5_block_sorter/tool.hpp"

#include <algorithm>

#include "ur5_block_sorter/kinematics.hpp"

namespace ur5 {

const char* const kFingerJointNames[kNumFingerJoints] = {"finger_left_joint",
                                                         "finger_right_joint"};

double fingerPositionOpen(double block_width_m) {
  return std::min(kFingerMaxM, block_width_m / 2 + kOpenMarginM);
}

double fingerPositionClosed(double block_width_m) {
  return std::max(0.0, block_width_m / 2 - kSqueezeM);
}

Pose toolPose(const Ur5Model& model, const Vector6d& q, double tool_length_m) {
  const Eigen::Matrix4d t = directKinematics(model, q);
  const Eigen::Matrix3d r = t.block<3, 3>(0, 0);
  Pose pose;
  pose.position = t.block<3, 1>(0, 3) + tool_length_m * r.col(2);
  pose.orientation = Eigen::Quaterniond(r);
  pose.orientation.normalize();
  return pose;
}

Matrix6d toolJacobian(const Ur5Model& model, const Vector6d& q, double tool_length_m) {
  const FlangeKinematics fk = flangeKinematics(model, q);
  Matrix6d jac = fk.jacobian;
  const Eigen::Matrix4d& t = fk.flange;
  const Eigen::Vector3d offset = tool_length_m * t.block<3, 1>(0, 2);
  for (int i = 0; i < 6; ++i) {
    const Eigen::Vector3d omega = jac.block<3, 1>(3, i);
    jac.block<3, 1>(0, i) += omega.cross(offset);
  }
  return jac;
}

}  // namespace ur5
