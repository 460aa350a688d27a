#include "ur5_block_sorter/kinematics.hpp"

#include <array>
#include <cmath>

namespace ur5 {

Eigen::Matrix4d dhTransform(double theta, double d, double a, double alpha) {
  const double ct = std::cos(theta), st = std::sin(theta);
  const double ca = std::cos(alpha), sa = std::sin(alpha);
  Eigen::Matrix4d t;
  t << ct, -st * ca, st * sa, a * ct,
       st, ct * ca, -ct * sa, a * st,
       0.0, sa, ca, d,
       0.0, 0.0, 0.0, 1.0;
  return t;
}

namespace {

// Frames 0..6 (base to flange) as transforms from the base.
std::array<Eigen::Matrix4d, 7> chain(const Ur5Model& model, const Vector6d& q) {
  std::array<Eigen::Matrix4d, 7> frames;
  frames[0].setIdentity();
  for (int i = 0; i < 6; ++i) {
    frames[i + 1] = frames[i] * dhTransform(q[i], model.d[i], model.a[i], model.alpha[i]);
  }
  return frames;
}

}  // namespace

Eigen::Matrix4d directKinematics(const Ur5Model& model, const Vector6d& q) {
  return chain(model, q)[6];
}

Matrix6d geometricJacobian(const Ur5Model& model, const Vector6d& q) {
  return flangeKinematics(model, q).jacobian;
}

FlangeKinematics flangeKinematics(const Ur5Model& model, const Vector6d& q) {
  const auto frames = chain(model, q);
  const Eigen::Vector3d p_e = frames[6].block<3, 1>(0, 3);
  Matrix6d jac;
  for (int i = 0; i < 6; ++i) {
    // Joint i turns about z of frame i, through the origin of frame i.
    const Eigen::Vector3d z = frames[i].block<3, 1>(0, 2);
    const Eigen::Vector3d p = frames[i].block<3, 1>(0, 3);
    jac.block<3, 1>(0, i) = z.cross(p_e - p);
    jac.block<3, 1>(3, i) = z;
  }
  return {frames[6], jac};
}

}  // namespace ur5
