// The planner's corner blends, timing and output sampling (planner_timing.hpp).
#include "planner_timing.hpp"

#include <algorithm>
#include <cmath>

#include "ur5_block_sorter/differential_kinematics.hpp"
#include "ur5_block_sorter/quaternion.hpp"
#include "ur5_block_sorter/time_optimal.hpp"
#include "ur5_block_sorter/tool.hpp"

namespace ur5::detail {

namespace {
constexpr int kNumJoints = 8;  // the output's: 6 arm joints, then the 2 fingers
}  // namespace

void blendCorners(FinePath& path, size_t from, const Ur5Model& model,
                  const PlannerParams& params) {
  if (params.corner_blend_m <= 0.0) return;
  const size_t n = path.q.size();
  for (size_t c = from + 1; c + 1 < n; ++c) {
    const int s_in = path.segment[c], s_out = path.segment[c + 1];
    if (s_in == s_out || isGripperSegment(s_in) || isGripperSegment(s_out)) continue;
    const Vector6d d_in = path.q[c] - path.q[c - 1], d_out = path.q[c + 1] - path.q[c];
    if (d_in.norm() < 1e-9 || d_out.norm() < 1e-9 ||
        d_in.normalized().dot(d_out.normalized()) > std::cos(0.05)) {
      continue;  // no corner: the path goes on straight (or one side does not move)
    }
    size_t back = 0, fwd = 0;
    size_t first_in = c;  // first sample of the incoming segment's run of samples
    while (first_in > from && path.segment[first_in] == s_in) --first_in;
    size_t last_out = c + 1;
    while (last_out + 1 < n && path.segment[last_out + 1] == s_out) ++last_out;
    back = legSamples(path, c, -1, (c - first_in) / 2, params);
    fwd = legSamples(path, c, +1, (last_out - c) / 2, params);
    const size_t k = std::min(back, fwd);
    if (k < 2) continue;
    // Cubic Hermite from q[a] to q[b] with the path's own tangents there (per unit of the
    // blend's parameter: a sample step times the 2k steps), so that the joints' path has no
    // kink where the blend begins and ends.
    const size_t a = c - k, b = c + k;
    const Vector6d qa = path.q[a], qb = path.q[b];
    const Vector6d ma = (path.q[a] - path.q[a - 1]) * (2.0 * k);
    const Vector6d mb = (path.q[b + 1] - path.q[b]) * (2.0 * k);
    for (size_t i = a + 1; i < b; ++i) {
      const double t = static_cast<double>(i - a) / (2.0 * k), t2 = t * t, t3 = t2 * t;
      path.q[i] = (2 * t3 - 3 * t2 + 1) * qa + (t3 - 2 * t2 + t) * ma + (-2 * t3 + 3 * t2) * qb +
                  (t3 - t2) * mb;
      path.desired[i] = toolPose(model, path.q[i], params.clik.tool_length_m);
    }
    c += k;  // the next corner's legs start after this one's
  }
}

size_t legSamples(const FinePath& path, size_t c, int dir, size_t max_k,
                  const PlannerParams& params) {
  size_t k = 0;
  while (k < max_k) {
    const size_t i = dir > 0 ? c + k + 1 : c - k - 1;
    if ((path.desired[i].position - path.desired[c].position).norm() > params.corner_blend_m ||
        (path.q[i] - path.q[c]).cwiseAbs().maxCoeff() > params.corner_blend_rad) {
      break;
    }
    ++k;
  }
  return k;
}

bool isGripperSegment(int s) {
  return s == static_cast<int>(Segment::kOpen) || s == static_cast<int>(Segment::kClose) ||
         s == static_cast<int>(Segment::kRelease);
}

void timeArmRuns(FinePath& path, const PlannerParams& params) {
  const size_t n = path.q.size();
  size_t a = 0;
  while (a + 1 < n) {
    if (isGripperSegment(path.segment[a + 1])) {
      ++a;
      continue;
    }
    size_t b = a + 1;
    while (b + 1 < n && !isGripperSegment(path.segment[b + 1])) ++b;
    const std::vector<double> h = timeRun(path, a, b, params);
    for (size_t i = 0; i < h.size(); ++i) path.dt[a + 1 + i] = h[i];
    a = b;
  }
}

std::vector<double> timeRun(const FinePath& path, size_t first, size_t last,
                            const PlannerParams& params) {
  const Eigen::Index m = static_cast<Eigen::Index>(last - first + 1);
  Eigen::MatrixXd samples(m, 10);
  double turned = 0.0;
  for (Eigen::Index i = 0; i < m; ++i) {
    if (i > 0) {
      turned += angleBetween(path.desired[first + i - 1].orientation,
                             path.desired[first + i].orientation);
    }
    samples.row(i).head<6>() = path.q[first + i].transpose();
    samples.row(i).segment<3>(6) = path.desired[first + i].position.transpose();
    samples(i, 9) = turned;
  }
  TimingLimits limits;
  limits.max_speed.resize(10);
  limits.max_accel.resize(10);
  limits.max_speed << Eigen::VectorXd::Constant(6, params.max_joint_speed),
      Eigen::VectorXd::Constant(3, params.max_tcp_speed), params.max_tcp_angular_speed;
  // the turning's rate changes with the joints': its acceleration is bounded by theirs
  limits.max_accel << Eigen::VectorXd::Constant(3, params.max_joint_accel),
      Eigen::VectorXd::Constant(3, params.max_wrist_accel),
      Eigen::VectorXd::Constant(3, params.max_tcp_accel), params.max_joint_accel;
  limits.norm_speed.push_back({6, 3, params.max_tcp_speed});
  return timeOptimalIntervals(samples, limits);
}

JointPath sampleForOutput(const FinePath& path, const PlannerParams& params) {
  const size_t n = path.q.size();
  std::vector<size_t> keep{0};
  double t_since = 0.0;
  auto velocity = [&](size_t j) -> Vector6d { return (path.q[j] - path.q[j - 1]) / path.dt[j]; };
  Vector6d v_ref = velocity(1);  // joint velocity on the first fine interval after the last kept
  for (size_t j = 1; j < n; ++j) {
    const size_t last = keep.back();
    t_since += path.dt[j];
    const Vector6d v = velocity(j);
    const bool too_far =
        (path.q[j] - path.q[last]).cwiseAbs().maxCoeff() > params.out_max_joint_step ||
        (path.desired[j].position - path.desired[last].position).norm() >
            params.out_max_tcp_step_m ||
        t_since > params.out_max_dt_s + 1e-12 ||
        (v - v_ref).cwiseAbs().maxCoeff() > params.out_max_speed_change;
    if (too_far && j - 1 > last) {
      keep.push_back(j - 1);
      t_since = path.dt[j];
      v_ref = v;
    }
    if (j - 1 == last) v_ref = v;
    const bool seg_end = j + 1 == n || path.segment[j + 1] != path.segment[j];
    if (seg_end && keep.back() != j) {
      keep.push_back(j);
      t_since = 0.0;
    }
  }
  std::vector<double> t_abs(n, 0.0);
  for (size_t j = 1; j < n; ++j) t_abs[j] = t_abs[j - 1] + path.dt[j];

  const size_t m = keep.size();
  JointPath out;
  for (const char* name : kArmJointNames) out.joint_names.emplace_back(name);
  for (const char* name : kFingerJointNames) out.joint_names.emplace_back(name);
  out.positions.resize(m, kNumJoints);
  out.times.resize(m);
  out.desired_tcp.resize(m, 7);
  out.segment.resize(m);
  for (size_t i = 0; i < m; ++i) {
    const size_t j = keep[i];
    out.positions.row(i).head<6>() = path.q[j].transpose();
    out.positions.row(i).tail<2>() = path.fingers[j].transpose();
    out.times(i) = t_abs[j];
    out.desired_tcp.row(i).head<3>() = path.desired[j].position.transpose();
    out.desired_tcp.row(i).tail<4>() = path.desired[j].orientation.coeffs().transpose();
    out.segment[i] = path.segment[j];
  }
  return out;
}

}  // namespace ur5::detail
