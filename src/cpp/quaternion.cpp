#include "ur5_block_sorter/quaternion.hpp"

#include <algorithm>
#include <cmath>

namespace ur5 {

Eigen::Quaterniond slerp(const Eigen::Quaterniond& q0, const Eigen::Quaterniond& q1, double s) {
  double cos_half = q0.coeffs().dot(q1.coeffs());
  Eigen::Vector4d c1 = q1.coeffs();
  if (cos_half < 0.0) {  // q1 and -q1 are one rotation: take the shorter arc
    cos_half = -cos_half;
    c1 = -c1;
  }
  Eigen::Vector4d c;
  if (cos_half > 1.0 - 1e-12) {
    c = (1.0 - s) * q0.coeffs() + s * c1;
  } else {
    const double half = std::acos(std::min(1.0, cos_half));
    const double sin_half = std::sin(half);
    c = (std::sin((1.0 - s) * half) / sin_half) * q0.coeffs() +
        (std::sin(s * half) / sin_half) * c1;
  }
  Eigen::Quaterniond out(c);  // Eigen's coeffs order is (x, y, z, w)
  out.normalize();
  return out;
}

Eigen::Vector3d orientationError(const Eigen::Quaterniond& q_d, const Eigen::Quaterniond& q_e) {
  const Eigen::Quaterniond diff = q_d * q_e.conjugate();
  return diff.w() >= 0.0 ? Eigen::Vector3d(diff.vec()) : Eigen::Vector3d(-diff.vec());
}

Eigen::Vector3d rotationVector(const Eigen::Quaterniond& q) {
  Eigen::Quaterniond u = q.normalized();
  if (u.w() < 0.0) u.coeffs() = -u.coeffs();
  const double s = u.vec().norm();
  if (s < 1e-12) return 2.0 * u.vec();
  const double angle = 2.0 * std::atan2(s, u.w());
  return u.vec() * (angle / s);
}

double angleBetween(const Eigen::Quaterniond& q_a, const Eigen::Quaterniond& q_b) {
  return rotationVector(q_b * q_a.conjugate()).norm();
}

Eigen::Quaterniond toolDownOrientation(double yaw_base_rad) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(yaw_base_rad, Eigen::Vector3d::UnitZ()));
}

}  // namespace ur5
