// Direct kinematics and the geometric Jacobian of the UR5 (standard DH).
#pragma once

#include <Eigen/Geometry>

#include "ur5_block_sorter/types.hpp"
#include "ur5_block_sorter/ur5_model.hpp"

namespace ur5 {

// One standard-DH link transform Rot_z(theta) Trans_z(d) Trans_x(a) Rot_x(alpha).
Eigen::Matrix4d dhTransform(double theta, double d, double a, double alpha);

// 4x4 homogeneous transform base -> tool flange (frame 6), base frame, metres.
Eigen::Matrix4d directKinematics(const Ur5Model& model, const Vector6d& q);

// 6x6 geometric Jacobian of the flange, base frame: rows 0-2 linear velocity (m/s per rad/s),
// rows 3-5 angular velocity (rad/s per rad/s); column i belongs to joint i.
Matrix6d geometricJacobian(const Ur5Model& model, const Vector6d& q);

// Both of the above from one pass over the chain (what the differential kinematics needs).
struct FlangeKinematics {
  Eigen::Matrix4d flange;  // base -> flange, as directKinematics
  Matrix6d jacobian;       // as geometricJacobian
};
FlangeKinematics flangeKinematics(const Ur5Model& model, const Vector6d& q);

}  // namespace ur5
