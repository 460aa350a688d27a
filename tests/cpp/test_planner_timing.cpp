// Unit tests of the planner's corner blends, timing and output sampling (planner_timing.hpp), on
// small fine paths made here: a blend rounds a corner in joint space and leaves the rest, a
// timed run is as fast as its limits allow and no faster, and the output keeps its points
// close enough together and every segment's end. Units: metres, radians, seconds.
#include <gtest/gtest.h>

#include <cmath>

#include "planner_timing.hpp"
#include "ur5_block_sorter/quaternion.hpp"

namespace {

using ur5::PlannerParams;
using ur5::Segment;
using ur5::Vector6d;
using ur5::detail::FinePath;

// Appends n samples moving the arm joints by `step` each, labelled s.
void appendMove(FinePath& path, const ur5::Ur5Model& model, const Vector6d& step, int n, Segment s) {
  for (int i = 0; i < n; ++i) {
    const Vector6d q = path.q.back() + step;
    path.push(q, path.fingers.back(), ur5::toolPose(model, q), 0.0, s);
  }
}

FinePath startAt(const ur5::Ur5Model& model, const Vector6d& q) {
  FinePath path;
  path.push(q, Eigen::Vector2d::Zero(), ur5::toolPose(model, q), 0.0, Segment::kUpToStd);
  return path;
}

Vector6d joint(int i, double step) {
  Vector6d d = Vector6d::Zero();
  d(i) = step;
  return d;
}

TEST(PlannerTiming, OnlyTheFingersSegmentsAreGripperSegments) {
  for (int s = 0; s < static_cast<int>(Segment::kCount); ++s) {
    const bool fingers = s == static_cast<int>(Segment::kOpen) || s == static_cast<int>(Segment::kClose) ||
                         s == static_cast<int>(Segment::kRelease);
    EXPECT_EQ(ur5::detail::isGripperSegment(s), fingers) << ur5::kSegmentNames[s];
  }
}

TEST(PlannerTiming, ABlendRoundsTheCornerAndLeavesTheRest) {
  const ur5::Ur5Model model = ur5::Ur5Model::course();
  const PlannerParams params;
  FinePath path = startAt(model, params.home_q);
  appendMove(path, model, joint(1, 0.005), 100, Segment::kUpToStd);   // shoulder up
  appendMove(path, model, joint(0, 0.005), 100, Segment::kToCircle);  // then the base turns
  const FinePath sharp = path;
  ur5::detail::blendCorners(path, 1, model, params);
  const size_t corner = 100;
  EXPECT_GT((path.q[corner] - sharp.q[corner]).norm(), 1e-3);  // the corner is cut
  // the ends are kept, and so is everything beyond the legs (corner_blend_rad 0.8 > 0.5 rad:
  // the legs are half of either segment here, 50 samples)
  size_t changed_lo = path.size(), changed_hi = 0;
  for (size_t i = 0; i < path.size(); ++i) {
    if (path.q[i] != sharp.q[i]) {
      changed_lo = std::min(changed_lo, i);
      changed_hi = std::max(changed_hi, i);
      // the desired pose is the one the blended joints reach
      EXPECT_LT((path.desired[i].position - ur5::toolPose(model, path.q[i]).position).norm(), 1e-12);
    }
  }
  EXPECT_GT(changed_lo, corner - 50);
  EXPECT_LT(changed_hi, corner + 50);
  // no kink left: consecutive joint steps turn by far less than the corner's right angle
  double worst = 0.0;
  for (size_t i = 1; i + 1 < path.size(); ++i) {
    const Vector6d a = path.q[i] - path.q[i - 1], b = path.q[i + 1] - path.q[i];
    worst = std::max(worst, std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)));
  }
  EXPECT_LT(worst, 0.1);
  // switched off, or with a gripper step between, nothing changes
  PlannerParams off = params;
  off.corner_blend_m = 0.0;
  FinePath unchanged = sharp;
  ur5::detail::blendCorners(unchanged, 1, model, off);
  EXPECT_EQ(unchanged.q, sharp.q);
  FinePath gripper = startAt(model, params.home_q);
  appendMove(gripper, model, joint(1, 0.005), 100, Segment::kUpToStd);
  appendMove(gripper, model, Vector6d::Zero(), 5, Segment::kOpen);
  appendMove(gripper, model, joint(0, 0.005), 100, Segment::kDownToBlock);
  const FinePath before = gripper;
  ur5::detail::blendCorners(gripper, 1, model, params);
  EXPECT_EQ(gripper.q, before.q);
}

TEST(PlannerTiming, ALegEndsAtTheBlendsJointOrTcpLength) {
  const ur5::Ur5Model model = ur5::Ur5Model::course();
  PlannerParams params;
  FinePath path = startAt(model, params.home_q);
  appendMove(path, model, joint(5, 0.01), 300, Segment::kUpToStd);  // wrist 3 only: the TCP stays
  EXPECT_EQ(ur5::detail::legSamples(path, 0, +1, 1000, params), 80u);  // 0.8 rad of 0.01 rad steps
  EXPECT_EQ(ur5::detail::legSamples(path, 300, -1, 1000, params), 80u);
  EXPECT_EQ(ur5::detail::legSamples(path, 0, +1, 30, params), 30u);  // at most max_k
  params.corner_blend_rad = 0.2;
  EXPECT_EQ(ur5::detail::legSamples(path, 0, +1, 1000, params), 20u);
  // the shoulder moves the TCP too: 0.15 m of it ends the leg first
  FinePath lift = startAt(model, params.home_q);
  appendMove(lift, model, joint(1, 0.002), 300, Segment::kUpToStd);
  params.corner_blend_rad = 10.0;
  const size_t k = ur5::detail::legSamples(lift, 0, +1, 1000, params);
  ASSERT_LT(k, 300u);
  EXPECT_LE((lift.desired[k].position - lift.desired[0].position).norm(), params.corner_blend_m);
  EXPECT_GT((lift.desired[k + 1].position - lift.desired[0].position).norm(), params.corner_blend_m);
}

TEST(PlannerTiming, ATimedRunIsTheTrapezoidOfItsLimits) {
  const ur5::Ur5Model model = ur5::Ur5Model::course();
  const PlannerParams params;
  FinePath path = startAt(model, params.home_q);
  appendMove(path, model, joint(5, 0.005), 400, Segment::kUpToStd);  // wrist 3 by 2 rad
  const std::vector<double> h = ur5::detail::timeRun(path, 0, 400, params);
  ASSERT_EQ(h.size(), 400u);
  double total = 0.0;
  for (double dt : h) {
    EXPECT_GT(dt, 0.0);
    EXPECT_LE(0.005 / dt, params.max_joint_speed * (1 + 1e-6));
    total += dt;
  }
  // The tool turns with wrist 3, so the turning's acceleration bound (max_joint_accel) is the
  // tighter one: 2 rad at 3.13 rad/s reached at 20 rad/s^2 and back, rest to rest.
  const double v = std::min(params.max_joint_speed, params.max_tcp_angular_speed);
  const double a = std::min(params.max_wrist_accel, params.max_joint_accel);
  const double trapezoid = 2.0 / v + v / a;
  EXPECT_GE(total, trapezoid * (1 - 1e-3));
  EXPECT_LE(total, trapezoid * 1.01);
}

TEST(PlannerTiming, ArmRunsAreTimedAndGripperStepsKeepTheirTimes) {
  const ur5::Ur5Model model = ur5::Ur5Model::course();
  const PlannerParams params;
  FinePath path = startAt(model, params.home_q);
  appendMove(path, model, joint(0, 0.005), 100, Segment::kToCircle);
  for (int i = 1; i <= 10; ++i) {
    path.push(path.q.back(), Eigen::Vector2d::Constant(0.003 * i), path.desired.back(), 0.015, Segment::kOpen);
  }
  appendMove(path, model, joint(1, -0.005), 100, Segment::kDownToBlock);
  ur5::detail::timeArmRuns(path, params);
  EXPECT_EQ(path.dt[0], 0.0);
  for (size_t i = 1; i < path.size(); ++i) {
    if (path.segment[i] == static_cast<int>(Segment::kOpen)) {
      EXPECT_EQ(path.dt[i], 0.015) << i;
    } else {
      EXPECT_GT(path.dt[i], 0.0) << i;
      EXPECT_LE((path.q[i] - path.q[i - 1]).cwiseAbs().maxCoeff() / path.dt[i],
                params.max_joint_speed * (1 + 1e-6)) << i;
    }
  }
  // each run starts and ends at rest: its first and last intervals are its slowest
  EXPECT_GT(path.dt[1], path.dt[50]);
  EXPECT_GT(path.dt[100], path.dt[50]);
}

TEST(PlannerTiming, TheOutputKeepsPointsCloseAndEverySegmentsEnd) {
  const ur5::Ur5Model model = ur5::Ur5Model::course();
  const PlannerParams params;
  FinePath path = startAt(model, params.home_q);
  appendMove(path, model, joint(0, 0.004), 300, Segment::kToCircle);
  appendMove(path, model, joint(2, 0.003), 200, Segment::kCircle);
  ur5::detail::timeArmRuns(path, params);
  const ur5::JointPath out = ur5::detail::sampleForOutput(path, params);
  const Eigen::Index m = out.positions.rows();
  ASSERT_GT(m, 2);
  ASSERT_LT(m, 501);  // fewer points than the fine path
  EXPECT_EQ(out.joint_names.size(), 8u);
  EXPECT_EQ(out.times(0), 0.0);
  EXPECT_EQ(out.positions.row(0).head<6>().transpose(), path.q.front());
  EXPECT_EQ(out.positions.row(m - 1).head<6>().transpose(), path.q.back());
  for (Eigen::Index i = 1; i < m; ++i) {
    EXPECT_GT(out.times(i), out.times(i - 1));
    EXPECT_LE((out.positions.row(i) - out.positions.row(i - 1)).head<6>().cwiseAbs().maxCoeff(),
              params.out_max_joint_step + 1e-12) << i;
    EXPECT_LE((out.desired_tcp.row(i) - out.desired_tcp.row(i - 1)).head<3>().norm(),
              params.out_max_tcp_step_m + 1e-12) << i;
  }
  // the last sample of the first segment (fine sample 300) is an output point
  bool kept = false;
  for (Eigen::Index i = 0; i < m; ++i) {
    kept = kept || (out.segment[i] == static_cast<int>(Segment::kToCircle) &&
                    out.positions.row(i).head<6>().transpose() == path.q[300]);
  }
  EXPECT_TRUE(kept);
  EXPECT_EQ(out.grasp_yaw, 0.0);  // the planner's to set
}

}  // namespace
