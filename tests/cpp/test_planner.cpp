// Unit tests of the pick-and-place planner (gtest): a plan of a reachable block keeps the
// joint limits and speeds, passes through every segment in order, grasps at the block and
// releases over its class's slot; bad input is refused. Units: metres, radians, seconds.
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include "ur5_block_sorter/kinematics.hpp"
#include "ur5_block_sorter/planner.hpp"
#include "ur5_block_sorter/world_frames.hpp"

namespace {

ur5::PickPlaceRequest requestFor(const Eigen::Vector3d& block_world, double yaw_world, const std::string& cls) {
  const ur5::PlannerParams params;
  ur5::PickPlaceRequest req;
  req.q_start = params.home_q;
  req.fingers_start = Eigen::Vector2d::Zero();
  req.block_position = ur5::worldToBase(block_world);
  req.block_yaw = -yaw_world;  // base z points down: a world yaw w is the base yaw -w
  req.block_class = cls;
  return req;
}

TEST(Planner, APlanKeepsTheLimitsAndVisitsEverySegmentInOrder) {
  const ur5::Ur5Model model = ur5::Ur5Model::course();
  const ur5::PlannerParams params;
  const ur5::JointPath path = ur5::planPickAndPlace(model, requestFor({0.3, 0.55, 0.889}, 0.4, "X1-Y2-Z2"));
  const Eigen::Index n = path.positions.rows();
  ASSERT_GT(n, 10);
  ASSERT_EQ(path.times.size(), n);
  EXPECT_EQ(path.times(0), 0.0);
  for (Eigen::Index i = 1; i < n; ++i) {
    const double dt = path.times(i) - path.times(i - 1);
    ASSERT_GT(dt, 0.0) << "times must increase at point " << i;
    const ur5::Vector6d q = path.positions.row(i).head<6>().transpose();
    EXPECT_TRUE(model.withinLimits(q)) << "point " << i;
    const double speed = ((path.positions.row(i) - path.positions.row(i - 1)).head<6>().cwiseAbs() / dt).maxCoeff();
    EXPECT_LE(speed, params.max_joint_speed * (1 + 1e-6)) << "point " << i;
  }
  for (Eigen::Index i = 1; i < n; ++i) {
    EXPECT_GE(path.segment[i], path.segment[i - 1]) << "segments out of order at point " << i;
  }
  EXPECT_EQ(path.segment.front(), static_cast<int>(ur5::Segment::kUpToStd));
  EXPECT_EQ(path.segment.back(), static_cast<int>(ur5::Segment::kUpFromSlot));
}

TEST(Planner, TheReleaseIsOverTheClassSlot) {
  const ur5::Ur5Model model = ur5::Ur5Model::course();
  const ur5::JointPath path = ur5::planPickAndPlace(model, requestFor({0.7, 0.6, 0.889}, -0.8, "X1-Y1-Z2"));
  // the last point of the release segment: the TCP over slot 0 (world x = 0.5 / 11, y = 0.075)
  Eigen::Index last_release = -1;
  for (Eigen::Index i = 0; i < path.positions.rows(); ++i) {
    if (path.segment[i] == static_cast<int>(ur5::Segment::kRelease)) last_release = i;
  }
  ASSERT_GE(last_release, 0);
  const Eigen::Vector3d tcp_world = ur5::baseToWorld(path.desired_tcp.row(last_release).head<3>().transpose());
  EXPECT_NEAR(tcp_world.x(), 0.5 / 11.0, 1e-3);
  EXPECT_NEAR(tcp_world.y(), 0.075, 1e-3);
}

// How far the fingers' closing line (tool y) leans from level at the first point of the close
// (rad), from the planned joints.
double padTiltAtGrasp(const ur5::JointPath& path) {
  const ur5::Ur5Model model = ur5::Ur5Model::course();
  for (Eigen::Index i = 0; i < path.positions.rows(); ++i) {
    if (path.segment[i] != static_cast<int>(ur5::Segment::kClose)) continue;
    const ur5::Vector6d q = path.positions.row(i).head<6>().transpose();
    const Eigen::Vector3d closing = ur5::directKinematics(model, q).block<3, 1>(0, 1);
    return std::asin(std::abs(closing.z()));
  }
  ADD_FAILURE() << "no close segment";
  return NAN;
}

TEST(Planner, NearTheBaseAxisThePadsStayUprightAtTheGraspWhereTheyCan) {
  // A block near the base axis whose yaw makes the lean towards the axis tilt its pads: 16 deg
  // from upright, the squeeze turned the block to them (one edge lifted 3.7 mm) and it was
  // released tilted, dropping 8 mm. The lean about the closing line keeps them upright.
  const ur5::Ur5Model model = ur5::Ur5Model::course();
  const ur5::PickPlaceRequest req = requestFor({0.4045, 0.4846, 0.8887}, -2.222, "X1-Y3-Z2");
  ur5::PlannerParams params;
  EXPECT_LE(padTiltAtGrasp(ur5::planPickAndPlace(model, req, params)), params.max_pad_tilt_rad + 1e-6);
  params.max_pad_tilt_rad = M_PI / 2;  // no limit: the lean towards the axis, pads tilted
  EXPECT_GT(padTiltAtGrasp(ur5::planPickAndPlace(model, req, params)), 0.2);
}

TEST(Planner, ARequestsPadLimitHoldsWithoutFallback) {
  // A structure's block asks for pads within 0.005 rad of upright: kept even where the
  // planner's own limit is lifted, and out of its range refused naming it.
  const ur5::Ur5Model model = ur5::Ur5Model::course();
  ur5::PickPlaceRequest req = requestFor({0.4045, 0.4846, 0.8887}, -2.222, "X1-Y3-Z2");
  ur5::PlannerParams params;
  params.max_pad_tilt_rad = M_PI / 2;
  req.max_pad_tilt_rad = 0.005;
  EXPECT_LE(padTiltAtGrasp(ur5::planPickAndPlace(model, req, params)), 0.005 + 1e-6);
  req.max_pad_tilt_rad = ur5::kMaxPadTiltLimitRad + 0.01;
  try {
    ur5::planPickAndPlace(model, req, params);
    ADD_FAILURE() << "an out-of-range max_pad_tilt_rad was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("max_pad_tilt_rad"), std::string::npos) << e.what();
  }
}

TEST(Planner, BadInputIsRefused) {
  const ur5::Ur5Model model = ur5::Ur5Model::course();
  ur5::PickPlaceRequest req = requestFor({0.3, 0.55, 0.889}, 0.0, "NO-SUCH-CLASS");
  EXPECT_THROW(ur5::planPickAndPlace(model, req), std::invalid_argument);
  req = requestFor({0.3, 0.55, 0.889}, 0.0, "X1-Y2-Z2");
  req.block_position.x() = std::nan("");
  EXPECT_THROW(ur5::planPickAndPlace(model, req), std::invalid_argument);
}

}  // namespace
