// See conversions.hpp.
#include "conversions.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace ur5_bindings {

ur5::Vector6d toJointVector(const Eigen::VectorXd& q) {
  if (q.size() != 6) {
    std::ostringstream msg;
    msg << "expected 6 joint positions (rad), got " << q.size();
    throw std::invalid_argument(msg.str());
  }
  if (!q.allFinite()) throw std::invalid_argument("joint positions must be finite");
  return q;
}

Eigen::Vector3d toPoint(const Eigen::VectorXd& p) {
  if (p.size() != 3) {
    std::ostringstream msg;
    msg << "expected a 3-vector (m), got " << p.size() << " elements";
    throw std::invalid_argument(msg.str());
  }
  if (!p.allFinite()) throw std::invalid_argument("point coordinates must be finite");
  return p;
}

// (x, y, z, w) numpy <-> Eigen quaternion; a quaternion must have unit norm (1e-6).
Eigen::Quaterniond toQuaternion(const Eigen::VectorXd& c) {
  if (c.size() != 4) {
    std::ostringstream msg;
    msg << "expected a quaternion (x, y, z, w), got " << c.size() << " elements";
    throw std::invalid_argument(msg.str());
  }
  if (!c.allFinite()) throw std::invalid_argument("quaternion must be finite");
  if (std::abs(c.norm() - 1.0) > 1e-6) {
    std::ostringstream msg;
    msg << "quaternion must have unit norm, got norm " << c.norm();
    throw std::invalid_argument(msg.str());
  }
  return Eigen::Quaterniond(c(3), c(0), c(1), c(2));
}

Eigen::Vector4d fromQuaternion(const Eigen::Quaterniond& q) { return q.coeffs(); }

ur5::Matrix6d toMatrix6(const Eigen::MatrixXd& m) {
  if (m.rows() != 6 || m.cols() != 6) {
    std::ostringstream msg;
    msg << "expected a 6x6 matrix, got " << m.rows() << "x" << m.cols();
    throw std::invalid_argument(msg.str());
  }
  return m;
}

std::vector<ur5::Pose> toPoses(const Eigen::MatrixXd& positions, const Eigen::MatrixXd& quats) {
  if (positions.cols() != 3 || quats.cols() != 4 || positions.rows() != quats.rows()) {
    throw std::invalid_argument("expected positions N x 3 (m) and quaternions N x 4 (x, y, z, w)");
  }
  std::vector<ur5::Pose> poses;
  poses.reserve(positions.rows());
  for (Eigen::Index i = 0; i < positions.rows(); ++i) {
    poses.push_back({toPoint(positions.row(i).transpose()), toQuaternion(quats.row(i).transpose())});
  }
  return poses;
}

}  // namespace ur5_bindings
