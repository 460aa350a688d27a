// Closed-loop differential kinematics of the TCP (report, section 2).
//
// q_dot = J#(q) (v_d + K e) + (I - J+ J) q0_dot, with
//   J      the 6x6 geometric Jacobian of the TCP (base frame, linear rows first),
//   J#     its damped pseudo-inverse J^T (J J^T + lambda I)^-1 with Nakamura's variable damping
//          lambda = lambda0 (1 - w / w_t)^2 for w < w_t, else 0, w = sqrt(det(J J^T)),
//   v_d    the desired TCP twist (m/s, rad/s), e = (position error, quaternion orientation error),
//   K      diag(kp, kp, kp, ko, ko, ko) (1/s),
//   J+     the Moore-Penrose pseudo-inverse (SVD), so the projector never disturbs the TCP,
//   q0_dot = -k0 dw0/dq, dw0/dq_i = (q_i - q_bar_i) / (n (q_iM - q_im)^2): the joint-limit task.
// Units: metres, radians, seconds. Frames: the UR5 base frame throughout.
#pragma once

#include <vector>

#include "ur5_block_sorter/tool.hpp"
#include "ur5_block_sorter/types.hpp"
#include "ur5_block_sorter/ur5_model.hpp"

namespace ur5 {

// Nakamura's variable damping.
struct DampingParams {
  double lambda0 = 0.002;     // largest damping, reached at w = 0 (units of J J^T)
  double w_threshold = 0.003; // w_t: no damping for w >= w_t (units of sqrt(det(J J^T)))
};

// The joint-limit secondary task, the report's numbers.
struct JointLimitTaskParams {
  double k0 = 20.0;                                   // gain (1/s)
  Vector6d q_bar = Vector6d::Zero();                  // centre of each joint's range (rad)
  Vector6d q_range = Vector6d::Constant(2.0 * M_PI);  // q_iM - q_im (rad)
  bool enabled = true;
};

struct ClikParams {
  double kp = 300.0;   // position gain (1/s)
  double ko = 300.0;   // orientation gain (1/s)
  double dt = 1e-3;    // integration step (s) of the nominal timing (see trackPath)
  double max_joint_step = 0.005;  // an Euler step that would move a joint further (rad) is split
  double tool_length_m = kToolLengthM;
  DampingParams damping;
  JointLimitTaskParams joint_limit_task;
};

// w = sqrt(det(J J^T)) (0 for a singular J).
double manipulability(const Matrix6d& jac);

// lambda = lambda0 (1 - w / w_t)^2 for w < w_t, else 0.
double nakamuraDamping(double w, const DampingParams& params);

// J^T (J J^T + lambda I)^-1 (6x6); lambda >= 0 (lambda = 0 needs a regular J).
Matrix6d dampedPseudoInverse(const Matrix6d& jac, double lambda);

// I - J+ J with J+ the Moore-Penrose pseudo-inverse (singular values below rel_tol * sigma_max
// count as zero). Zero for a regular J; it projects on the null space of a singular one.
Matrix6d nullSpaceProjector(const Matrix6d& jac, double rel_tol = 1e-6);

// The secondary task's joint velocity -k0 dw0/dq (rad/s), 6.
Vector6d jointLimitTaskVelocity(const Vector6d& q, const JointLimitTaskParams& params);

// One evaluation of the control law at q.
struct ClikStep {
  Vector6d q_dot;              // rad/s
  Eigen::Vector3d pos_error;   // desired - current TCP position (m), base frame
  Eigen::Vector3d rot_error;   // orientationError(desired, current), base frame
  double manipulability;       // w at q
  double damping;              // lambda at q
};

// q_dot of the control law for the desired TCP pose and twist (v_d: 3 linear m/s, 3 angular
// rad/s, base frame).
ClikStep clikVelocity(const Ur5Model& model, const Vector6d& q, const Pose& desired,
                      const Vector6d& desired_twist, const ClikParams& params);

// The result of tracking a sampled Cartesian path.
struct TrackResult {
  std::vector<Vector6d> q;       // joint positions at every sample (rad); q[0] = q_start
  double max_pos_error_m = 0.0;  // largest |p_d - p(q)| over the samples
  double max_rot_error_rad = 0.0;  // largest rotation angle between desired and reached
  double final_pos_error_m = 0.0;
  double final_rot_error_rad = 0.0;
  double min_manipulability = 0.0;
};

// Tracks the TCP path `desired` (samples k = 0..N-1, base frame) from q_start in closed loop,
// Euler-integrating the control law with step params.dt: sample k is the desired pose at time
// k * dt, its twist is the finite difference to sample k + 1. A step that would move a joint by
// more than params.max_joint_step is split into sub-steps along the interpolated desired pose. The time is a nominal one: the
// planner re-times the joint path afterwards within the robot's limits.
TrackResult trackPath(const Ur5Model& model, const Vector6d& q_start,
                      const std::vector<Pose>& desired, const ClikParams& params);

}  // namespace ur5
