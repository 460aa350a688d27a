#include "ur5_block_sorter/differential_kinematics.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <Eigen/SVD>

#include "ur5_block_sorter/kinematics.hpp"
#include "ur5_block_sorter/quaternion.hpp"

namespace ur5 {

double manipulability(const Matrix6d& jac) {
  // For a square J, sqrt(det(J J^T)) = |det J|.
  return std::abs(jac.determinant());
}

double nakamuraDamping(double w, const DampingParams& params) {
  if (w >= params.w_threshold) return 0.0;
  const double r = 1.0 - w / params.w_threshold;
  return params.lambda0 * r * r;
}

Matrix6d dampedPseudoInverse(const Matrix6d& jac, double lambda) {
  if (lambda < 0.0) throw std::invalid_argument("damping lambda must be >= 0");
  if (lambda == 0.0) return jac.inverse();
  const Matrix6d a = jac * jac.transpose() + lambda * Matrix6d::Identity();
  return jac.transpose() * a.llt().solve(Matrix6d::Identity());
}

Matrix6d nullSpaceProjector(const Matrix6d& jac, double rel_tol) {
  Eigen::JacobiSVD<Matrix6d> svd(jac, Eigen::ComputeFullV);
  const auto& sigma = svd.singularValues();
  const double cut = rel_tol * sigma(0);
  Matrix6d proj = Matrix6d::Identity();
  for (int i = 0; i < 6; ++i) {
    if (sigma(i) > cut) proj -= svd.matrixV().col(i) * svd.matrixV().col(i).transpose();
  }
  return proj;
}

Vector6d jointLimitTaskVelocity(const Vector6d& q, const JointLimitTaskParams& params) {
  const double n = 6.0;
  const Vector6d grad =
      ((q - params.q_bar).array() / (n * params.q_range.array().square())).matrix();
  return -params.k0 * grad;
}

namespace {

struct TcpState {
  Pose pose;
  Matrix6d jac;
};

TcpState tcpState(const Ur5Model& model, const Vector6d& q, double tool_length_m) {
  const FlangeKinematics fk = flangeKinematics(model, q);
  const Eigen::Matrix3d r = fk.flange.block<3, 3>(0, 0);
  const Eigen::Vector3d offset = tool_length_m * r.col(2);
  TcpState s;
  s.pose.position = fk.flange.block<3, 1>(0, 3) + offset;
  s.pose.orientation = Eigen::Quaterniond(r);
  s.jac = fk.jacobian;
  for (int i = 0; i < 6; ++i) {
    const Eigen::Vector3d omega = s.jac.block<3, 1>(3, i);
    s.jac.block<3, 1>(0, i) += omega.cross(offset);
  }
  return s;
}

ClikStep controlLaw(const TcpState& s, const Vector6d& q, const Pose& desired,
                    const Vector6d& desired_twist, const ClikParams& params) {
  ClikStep out;
  out.pos_error = desired.position - s.pose.position;
  out.rot_error = orientationError(desired.orientation, s.pose.orientation);
  out.manipulability = manipulability(s.jac);
  out.damping = nakamuraDamping(out.manipulability, params.damping);
  Vector6d v = desired_twist;
  v.head<3>() += params.kp * out.pos_error;
  v.tail<3>() += params.ko * out.rot_error;
  if (out.damping > 0.0) {
    const Matrix6d a = s.jac * s.jac.transpose() + out.damping * Matrix6d::Identity();
    out.q_dot = s.jac.transpose() * a.llt().solve(v);
    if (params.joint_limit_task.enabled) {
      // Only a (near-)singular J has a null space; for a regular J the projector is zero.
      out.q_dot += nullSpaceProjector(s.jac) * jointLimitTaskVelocity(q, params.joint_limit_task);
    }
  } else {
    out.q_dot = s.jac.partialPivLu().solve(v);
  }
  return out;
}

}  // namespace

ClikStep clikVelocity(const Ur5Model& model, const Vector6d& q, const Pose& desired,
                      const Vector6d& desired_twist, const ClikParams& params) {
  return controlLaw(tcpState(model, q, params.tool_length_m), q, desired, desired_twist, params);
}

TrackResult trackPath(const Ur5Model& model, const Vector6d& q_start,
                      const std::vector<Pose>& desired, const ClikParams& params) {
  if (desired.empty()) throw std::invalid_argument("trackPath needs at least one desired pose");
  if (!(params.dt > 0.0)) throw std::invalid_argument("trackPath needs dt > 0");
  TrackResult out;
  out.q.reserve(desired.size());
  out.q.push_back(q_start);
  out.min_manipulability = std::numeric_limits<double>::infinity();
  Vector6d q = q_start;
  const size_t n = desired.size();
  for (size_t k = 0; k < n; ++k) {
    const TcpState s = tcpState(model, q, params.tool_length_m);
    const double pos_err = (desired[k].position - s.pose.position).norm();
    const double rot_err = angleBetween(desired[k].orientation, s.pose.orientation);
    out.max_pos_error_m = std::max(out.max_pos_error_m, pos_err);
    out.max_rot_error_rad = std::max(out.max_rot_error_rad, rot_err);
    if (k + 1 == n) {
      out.final_pos_error_m = pos_err;
      out.final_rot_error_rad = rot_err;
      out.min_manipulability = std::min(out.min_manipulability, manipulability(s.jac));
      break;
    }
    Vector6d twist;
    twist.head<3>() = (desired[k + 1].position - desired[k].position) / params.dt;
    twist.tail<3>() =
        rotationVector(desired[k + 1].orientation * desired[k].orientation.conjugate()) /
        params.dt;
    const ClikStep step = controlLaw(s, q, desired[k], twist, params);
    out.min_manipulability = std::min(out.min_manipulability, step.manipulability);
    const double move = params.dt * step.q_dot.cwiseAbs().maxCoeff();
    if (move <= params.max_joint_step) {
      q += params.dt * step.q_dot;
    } else {
      // Split the step: m sub-steps along the desired pose interpolated from k to k + 1.
      const int m = std::min(200, static_cast<int>(std::ceil(move / params.max_joint_step)));
      const double h = params.dt / m;
      q += h * step.q_dot;
      for (int j = 1; j < m; ++j) {
        const double f = static_cast<double>(j) / m;
        const Pose d{desired[k].position + f * (desired[k + 1].position - desired[k].position),
                     slerp(desired[k].orientation, desired[k + 1].orientation, f)};
        const ClikStep sub =
            controlLaw(tcpState(model, q, params.tool_length_m), q, d, twist, params);
        out.min_manipulability = std::min(out.min_manipulability, sub.manipulability);
        q += h * sub.q_dot;
      }
    }
    out.q.push_back(q);
  }
  return out;
}

}  // namespace ur5
