// Unit tests of the planner's clearances (planner_clearance.hpp): the leans keep the wrist
// centre at the asked radius from the base axis, the strip leans move the wrist away from the
// strip and the wall, the grasp's lowest TCP keeps the pads off the top the block stands on, and
// the gripper and forearm checks find what comes near the strip and the back wall. Units:
// metres, radians; the UR5 base frame (z down) unless a name says world.
#include <gtest/gtest.h>

#include <cmath>

#include "planner_clearance.hpp"
#include "ur5_block_sorter/kinematics.hpp"
#include "ur5_block_sorter/world_frames.hpp"

namespace {

using ur5::PlannerParams;
using ur5::detail::Orient;

// The wrist centre of a TCP at p with orientation o: reach back up the tool axis.
Eigen::Vector3d wristCentre(const Eigen::Vector3d& p, const Orient& o, const ur5::Ur5Model& model,
                            const PlannerParams& params) {
  return p - ur5::detail::wristToTcpM(model, params) * (o.quat() * Eigen::Vector3d::UnitZ());
}

TEST(PlannerClearance, ALeanKeepsTheWristCentreAtTheRadius) {
  const ur5::Ur5Model model = ur5::Ur5Model::course();
  const PlannerParams params;
  // (0.16 - r) / reach below sin(max_tilt_rad): the lean reaches the radius (reach = 0.21 m)
  for (double r : {0.08, 0.1, 0.12, 0.15}) {
    for (double phi : {-2.5, -0.3, 1.0, 2.9}) {
      const Eigen::Vector3d p(r * std::cos(phi), r * std::sin(phi), 0.85);
      const Orient o = ur5::detail::lean(p, 0.16, model, params);
      ASSERT_GT(o.tilt, 0.0);
      ASSERT_LT(o.tilt, params.max_tilt_rad);
      EXPECT_NEAR(wristCentre(p, o, model, params).head<2>().norm(), 0.16, 1e-9) << r << " " << phi;
      // the tip leans towards the axis: the wrist centre stands out along the TCP's radius
      EXPECT_GT(wristCentre(p, o, model, params).head<2>().dot(p.head<2>()), 0.0);
    }
  }
  // nearer the axis, at most max_tilt_rad, the wrist as far out as that takes it
  const Eigen::Vector3d near_axis(0.02, 0.0, 0.85);
  const Orient capped = ur5::detail::lean(near_axis, 0.16, model, params);
  EXPECT_EQ(capped.tilt, params.max_tilt_rad);
  EXPECT_NEAR(wristCentre(near_axis, capped, model, params).x(),
              0.02 + ur5::detail::wristToTcpM(model, params) * std::sin(params.max_tilt_rad), 1e-9);
  // far enough out: no lean
  EXPECT_EQ(ur5::detail::lean(Eigen::Vector3d(0.2, 0.0, 0.85), 0.16, model, params).tilt, 0.0);
  EXPECT_EQ(ur5::detail::lean(Eigen::Vector3d::Zero(), 0.26, model, params).tilt, params.max_tilt_rad);
}

TEST(PlannerClearance, ALevelLeanKeepsTheFingersLevelAndTheWristAtTheRadius) {
  const ur5::Ur5Model model = ur5::Ur5Model::course();
  const PlannerParams params;
  const Eigen::Vector3d p(0.08, -0.05, 0.85);
  for (double yaw : {0.0, 0.7, 1.5, -2.0}) {
    const Orient o = ur5::detail::leanLevel(p, 0.16, yaw, model, params);
    EXPECT_EQ(o.yaw, yaw);
    ASSERT_GT(o.tilt, 0.0);
    if (o.tilt < params.max_tilt_rad) {
      EXPECT_NEAR(wristCentre(p, o, model, params).head<2>().norm(), 0.16, 1e-9) << yaw;
    }
    // flange y, the line the fingers close along, stays horizontal
    EXPECT_NEAR((o.quat() * Eigen::Vector3d::UnitY()).z(), 0.0, 1e-12) << yaw;
  }
  EXPECT_EQ(ur5::detail::leanLevel(Eigen::Vector3d(0.3, 0.1, 0.85), 0.16, 0.4, model, params).tilt, 0.0);
}

TEST(PlannerClearance, ThePadTiltIsTheLeanOfTheClosingLineAlone) {
  Orient down;
  down.yaw = 0.6;
  EXPECT_NEAR(ur5::detail::padTiltRad(down), 0.0, 1e-12);  // tool down: pads upright
  Orient o = down;
  o.tilt = 0.3;
  o.axis = down.quat() * Eigen::Vector3d::UnitY();  // leaning about the closing line: upright
  EXPECT_NEAR(o.axis.z(), 0.0, 1e-12);
  EXPECT_NEAR(ur5::detail::padTiltRad(o), 0.0, 1e-9);
  o.axis = Eigen::Vector3d::UnitZ().cross(down.quat() * Eigen::Vector3d::UnitY()).normalized();
  EXPECT_NEAR(ur5::detail::padTiltRad(o), 0.3, 1e-9);  // leaning across it: the whole lean
}

TEST(PlannerClearance, StripLeansMoveTheWristAwayFromTheStripWithinTheTiltLimit) {
  const ur5::Ur5Model model = ur5::Ur5Model::course();
  const PlannerParams params;
  const Orient vertical{M_PI / 2};  // flange y along base -x: both kinds of strip lean apply
  EXPECT_EQ(ur5::detail::withStripLean(vertical, 0, params).tilt, 0.0);
  const Eigen::Vector3d p(0.2, 0.25, 0.85);
  for (int level = 1; level < ur5::detail::kStripLevels; ++level) {
    const Orient o = ur5::detail::withStripLean(vertical, level, params);
    EXPECT_GT(o.tilt, 0.0) << level;
    EXPECT_LE(o.tilt, params.max_tilt_rad + 1e-9) << level;
    // the strip and the wall lie at larger base y: the wrist (and flange) moves to smaller y
    EXPECT_LT(wristCentre(p, o, model, params).y(), wristCentre(p, vertical, model, params).y()) << level;
  }
  EXPECT_NEAR(ur5::detail::withStripLean(vertical, 4, params).tilt, 0.3, 1e-12);
  // flange y along base y: leaning about it would not move the housing off the strip
  EXPECT_THROW(ur5::detail::withStripLean(Orient{0.0}, 1, params), ur5::PlanningError);
  // with a near-axis lean about the same line, the sum would pass max_tilt_rad
  const Orient leaning{0.0, 0.4, Eigen::Vector3d(-1.0, 0.0, 0.0)};
  EXPECT_THROW(ur5::detail::withStripLean(leaning, 5, params), ur5::PlanningError);
}

TEST(PlannerClearance, TheGraspStopsHighEnoughForTheLowerPad) {
  const PlannerParams params;
  const Eigen::Vector3d on_table = ur5::worldToBase(Eigen::Vector3d(0.3, 0.6, 0.889));
  const Eigen::Vector3d on_strip = ur5::worldToBase(Eigen::Vector3d(0.3, 0.08, 1.044));
  EXPECT_FALSE(ur5::detail::blockOnStrip(on_table));
  EXPECT_TRUE(ur5::detail::blockOnStrip(on_strip));
  EXPECT_NEAR(ur5::detail::surfaceBaseZ(on_table), ur5::worldZToBaseZ(ur5::kTableTopZM), 1e-12);
  EXPECT_NEAR(ur5::detail::surfaceBaseZ(on_strip), ur5::worldZToBaseZ(ur5::kStripTopZM), 1e-12);
  EXPECT_EQ(ur5::detail::graspMinAboveSurfaceM(on_table, params), params.grasp_min_above_table_m);
  EXPECT_GE(ur5::detail::graspMinAboveSurfaceM(on_strip, params),
            ur5::kPadHeightM / 2 + params.gripper_clearance_m);
  // vertical: the pads' lower edge 2 mm above the table, or grasp_min_above_table_m
  const double open = 0.03;
  const double vertical = ur5::detail::graspZLimit(Orient{0.3}, open, on_table, params);
  EXPECT_NEAR(vertical,
              ur5::detail::surfaceBaseZ(on_table) -
                  std::max(params.grasp_min_above_table_m, ur5::kPadHeightM / 2 + 0.002),
              1e-12);
  // leaning about flange x dips the lower pad: the grasp stops higher (smaller base z), more so
  // with the fingers wider open
  const Orient tilted{0.0, 0.3, Eigen::Vector3d::UnitX()};
  const double leaning = ur5::detail::graspZLimit(tilted, open, on_table, params);
  EXPECT_LT(leaning, vertical - 0.005);
  EXPECT_LT(ur5::detail::graspZLimit(tilted, 0.05, on_table, params), leaning);
}

TEST(PlannerClearance, OnlyASquareBlockOpenedAlongTheStripReachesItsNeighbours) {
  const ur5::BlockClassInfo& square = ur5::blockClass("X2-Y2-Z2");
  const ur5::BlockClassInfo& long_block = ur5::blockClass("X1-Y4-Z2");
  const double open = ur5::fingerPositionOpen(square.widthM());
  EXPECT_TRUE(ur5::detail::fingersReachNeighbourSlots(square, M_PI / 2, open));   // along
  EXPECT_FALSE(ur5::detail::fingersReachNeighbourSlots(square, 0.0, open));       // across
  EXPECT_FALSE(ur5::detail::fingersReachNeighbourSlots(long_block, M_PI / 2, open));
  EXPECT_FALSE(ur5::detail::fingersReachNeighbourSlots(square, M_PI / 2, 0.0));  // closed
}

TEST(PlannerClearance, TheHousingIsOverTheStripOnlyNextToIt) {
  const PlannerParams params;
  const Eigen::Vector3d far = ur5::worldToBase(Eigen::Vector3d(0.4, 0.5, 0.889));
  const Eigen::Vector3d near = ur5::worldToBase(Eigen::Vector3d(0.4, 0.2, 0.889));
  for (double yaw : {0.0, 0.8, M_PI / 2}) EXPECT_FALSE(ur5::detail::housingOverStrip(far, yaw, params));
  // 45 mm in front of the strip: the housing's long side (fingers' direction, 146 mm) across
  // the strip reaches over it, its short side (50 mm) does not
  EXPECT_TRUE(ur5::detail::housingOverStrip(near, 0.0, params));
  EXPECT_FALSE(ur5::detail::housingOverStrip(near, M_PI / 2, params));
}

TEST(PlannerClearance, TheForearmCheckTakesTheFarthestSampleTowardsTheWall) {
  const ur5::Ur5Model model = ur5::Ur5Model::course();
  PlannerParams params;
  ur5::detail::FinePath path;
  ur5::Vector6d q = params.home_q;
  const Eigen::Vector2d fingers = Eigen::Vector2d::Zero();
  for (int i = 0; i < 5; ++i) {
    q(0) = params.home_q(0) + 0.4 * i;  // the base turns: the forearm sweeps round
    path.push(q, fingers, ur5::toolPose(model, q), 0.0, ur5::Segment::kCircle);
  }
  double worst = -1e9;
  for (const auto& qi : path.q) worst = std::max(worst, ur5::detail::forearmMaxBaseY(model, qi));
  EXPECT_EQ(ur5::detail::forearmMaxBaseY(model, path, 0), worst);
  EXPECT_LE(ur5::detail::forearmMaxBaseY(model, path, 3), worst);
  EXPECT_EQ(ur5::detail::forearmMaxBaseY(model, path, 5), -std::numeric_limits<double>::infinity());
  // the elbow (DH frame 2) is one of the points checked
  const Eigen::Matrix4d elbow = ur5::dhTransform(q(0), model.d(0), model.a(0), model.alpha(0)) *
                                ur5::dhTransform(q(1), model.d(1), model.a(1), model.alpha(1));
  EXPECT_GE(ur5::detail::forearmMaxBaseY(model, q), elbow(1, 3));
  // the wall's base y: world y = kBackWallYM, seen from the base hanging at world y 0.35, z down
  EXPECT_NEAR(ur5::detail::wallBaseY(), 0.35 - ur5::kBackWallYM, 1e-12);
  params.wall_clearance_m = 0.065;
  EXPECT_TRUE(ur5::detail::forearmClearsWall(ur5::detail::wallBaseY() - 0.065, params));
  EXPECT_FALSE(ur5::detail::forearmClearsWall(ur5::detail::wallBaseY() - 0.064, params));
  EXPECT_NE(ur5::detail::wallMessage(ur5::detail::wallBaseY() - 0.01, Eigen::Vector3d(0.1, 0.2, 0.8),
                                     "setting it down at the place")
                .find("within 10 mm of the back wall setting it down at the place (block at base"),
            std::string::npos);
}

TEST(PlannerClearance, TheGripperCheckFindsTheReleaseNextToTheStripAndNotTheTravel) {
  const ur5::Ur5Model model = ur5::Ur5Model::course();
  PlannerParams params;
  ur5::PickPlaceRequest req;
  req.q_start = params.home_q;
  req.fingers_start = Eigen::Vector2d::Zero();
  req.block_position = ur5::worldToBase(Eigen::Vector3d(0.7, 0.6, 0.889));
  req.block_yaw = 0.8;
  req.block_class = "X1-Y1-Z2";
  const ur5::JointPath plan = ur5::planPickAndPlace(model, req, params);
  ur5::detail::FinePath path;
  for (Eigen::Index i = 0; i < plan.positions.rows(); ++i) {
    const ur5::Vector6d q = plan.positions.row(i).head<6>().transpose();
    path.push(q, plan.positions.row(i).tail<2>().transpose(), ur5::toolPose(model, q), 0.0,
              static_cast<ur5::Segment>(plan.segment[i]));
  }
  EXPECT_EQ(ur5::detail::gripperHit(path, 0, model, params), ur5::detail::kNoHit);  // as planned
  // 5 cm of clearance: the pads at the slot, 5 mm above the strip, are too near it, and no
  // sample before the way down to the slot is (the block stands far from the strip)
  params.gripper_clearance_m = 0.05;
  const size_t hit = ur5::detail::gripperHit(path, 0, model, params);
  ASSERT_NE(hit, ur5::detail::kNoHit);
  EXPECT_TRUE(ur5::detail::hitNearRelease(path, hit));
  EXPECT_EQ(plan.segment[hit], static_cast<int>(ur5::Segment::kDownToSlot));
  // a check from a later sample finds nothing earlier; switched off, nothing
  EXPECT_GE(ur5::detail::gripperHit(path, hit + 1, model, params), hit + 1);
  params.gripper_clearance_m = -1.0;
  EXPECT_EQ(ur5::detail::gripperHit(path, 0, model, params), ur5::detail::kNoHit);
}

}  // namespace
