// Conversions of the Python module's arguments (numpy arrays) to the Eigen core's types, with the
// size and finiteness checks every binding shares: a bad argument raises std::invalid_argument
// (ValueError in Python) saying what was expected.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <vector>

#include "ur5_block_sorter/tool.hpp"
#include "ur5_block_sorter/types.hpp"

namespace ur5_bindings {

ur5::Vector6d toJointVector(const Eigen::VectorXd& q);
Eigen::Vector3d toPoint(const Eigen::VectorXd& p);
// (x, y, z, w) numpy <-> Eigen quaternion; a quaternion must have unit norm (1e-6).
Eigen::Quaterniond toQuaternion(const Eigen::VectorXd& c);
Eigen::Vector4d fromQuaternion(const Eigen::Quaterniond& q);
ur5::Matrix6d toMatrix6(const Eigen::MatrixXd& m);
std::vector<ur5::Pose> toPoses(const Eigen::MatrixXd& positions, const Eigen::MatrixXd& quats);

}  // namespace ur5_bindings
