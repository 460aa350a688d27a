// Unit tests of the planner's route (planner_route.hpp): the circle at the travel height, the
// shorter way round it, the sample counts and the poses of lines, arcs, the polar route and the
// transfer, and the transfer's choice of direction and final yaw. Units: metres, radians; the
// UR5 base frame (z down).
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "planner_route.hpp"
#include "ur5_block_sorter/quaternion.hpp"

namespace {

using ur5::PlannerParams;
using ur5::Pose;
using ur5::Segment;
using ur5::detail::Orient;

TEST(PlannerRoute, CirclePointsLieOnTheCircleAtTheTravelHeightEquallySpaced) {
  PlannerParams params;
  const auto pts = ur5::circlePoints(params);
  ASSERT_EQ(static_cast<int>(pts.size()), params.circle_points);
  EXPECT_NEAR(ur5::tcpTravelZ(params), params.std_height_m + params.clik.tool_length_m, 1e-15);
  const double chord = 2.0 * params.circle_radius_m * std::sin(M_PI / params.circle_points);
  for (size_t k = 0; k < pts.size(); ++k) {
    EXPECT_NEAR(pts[k].head<2>().norm(), params.circle_radius_m, 1e-12) << k;
    EXPECT_EQ(pts[k].z(), ur5::tcpTravelZ(params)) << k;
    EXPECT_NEAR((pts[(k + 1) % pts.size()] - pts[k]).norm(), chord, 1e-12) << k;
  }
  EXPECT_NEAR(pts[0].x(), params.circle_radius_m, 1e-12);  // point 0 on base +x
  EXPECT_GT(pts[1].y(), 0.0);                             // then counter-clockwise
}

TEST(PlannerRoute, TheNearestCirclePointIsNoFartherThanAnyOther) {
  const PlannerParams params;
  const auto pts = ur5::circlePoints(params);
  for (int i = 0; i < 50; ++i) {
    const double phi = 0.37 * i - 3.0, r = 0.05 + 0.013 * i;
    const Eigen::Vector3d p(r * std::cos(phi), r * std::sin(phi), 0.7);  // z does not matter
    const int k = ur5::nearestCirclePoint(p, params);
    for (const auto& other : pts) {
      EXPECT_LE((pts[k] - p).head<2>().norm(), (other - p).head<2>().norm() + 1e-12) << i;
    }
  }
}

TEST(PlannerRoute, TheShorterDirectionReachesTheGoalInAtMostHalfTheCircle) {
  for (int n : {4, 7, 40}) {
    for (int a = 0; a < n; ++a) {
      for (int b = 0; b < n; ++b) {
        const int steps = ur5::shorterCircleSteps(a, b, n);
        EXPECT_LE(std::abs(steps), n / 2);
        EXPECT_EQ(((a + steps) % n + n) % n, b);
        EXPECT_LE(std::abs(steps), n - std::abs(steps));  // no longer than the other way
      }
    }
  }
  EXPECT_EQ(ur5::shorterCircleSteps(38, 2, 40), 4);   // across point 0, counter-clockwise
  EXPECT_EQ(ur5::shorterCircleSteps(2, 38, 40), -4);  // and back, clockwise
}

TEST(PlannerRoute, SampleCountsFollowTheFineStepsAndAreBounded) {
  PlannerParams params;
  EXPECT_EQ(ur5::detail::boundedCount(0.0, 0.0, params), 1);  // a segment has a sample
  EXPECT_EQ(ur5::detail::boundedCount(0.1, 0.0, params), 50);
  EXPECT_EQ(ur5::detail::boundedCount(0.001, 0.5, params), 50);  // the turn needs more
  EXPECT_THROW(ur5::detail::boundedCount(11.0, 0.0, params), ur5::PlanningError);
  EXPECT_THROW(ur5::detail::boundedCount(std::nan(""), 0.0, params), ur5::PlanningError);
  params.max_segment_samples = 10;
  EXPECT_EQ(ur5::detail::boundedCount(0.02, 0.0, params), 10);
  EXPECT_THROW(ur5::detail::boundedCount(0.0201, 0.0, params), ur5::PlanningError);
  const Orient a{0.0, 0.0}, b{0.3, 0.2};
  EXPECT_EQ(ur5::detail::fineCount(0.0, a, b, params = PlannerParams()), 50);  // yaw + tilt
}

TEST(PlannerRoute, BlendGoesFromOneOrientationToTheOther) {
  const Orient a{0.2, 0.0}, b{-1.0, 0.3, Eigen::Vector3d::UnitY()};
  EXPECT_LT(ur5::angleBetween(ur5::detail::blend(a, b, 0.0).quat(), a.quat()), 1e-12);
  EXPECT_LT(ur5::angleBetween(ur5::detail::blend(a, b, 1.0).quat(), b.quat()), 1e-12);
  const Orient mid = ur5::detail::blend(a, b, 0.5);
  EXPECT_NEAR(mid.yaw, -0.4, 1e-15);
  EXPECT_NEAR(mid.tilt, 0.15, 1e-15);
  EXPECT_EQ(mid.axis, b.axis);  // the leaning end's axis
  // a vertical tool: the quaternion turns base z into itself
  EXPECT_LT(((a.quat() * Eigen::Vector3d::UnitZ()) - Eigen::Vector3d::UnitZ()).norm(), 1e-12);
}

TEST(PlannerRoute, ALineEndsAtItsGoalInFineStepsWithoutItsStart) {
  const PlannerParams params;
  std::vector<Pose> out;
  std::vector<int> labels;
  const Eigen::Vector3d a(0.3, 0.1, 0.53), b(0.3, 0.1, 0.8);
  ur5::detail::appendLine(out, labels, Segment::kDownToBlock, a, b, Orient{0.4}, Orient{0.4}, params);
  ASSERT_EQ(out.size(), labels.size());
  ASSERT_EQ(static_cast<int>(out.size()), ur5::detail::boundedCount(0.27, 0.0, params));
  EXPECT_GT((out.front().position - a).norm(), 1e-6);
  EXPECT_LT((out.back().position - b).norm(), 1e-12);
  Eigen::Vector3d prev = a;
  for (size_t i = 0; i < out.size(); ++i) {
    EXPECT_LE((out[i].position - prev).norm(), params.fine_step_m + 1e-12) << i;
    EXPECT_EQ(labels[i], static_cast<int>(Segment::kDownToBlock));
    prev = out[i].position;
  }
}

TEST(PlannerRoute, AnArcStaysOnTheCircleAtTheTravelHeight) {
  const PlannerParams params;
  std::vector<Pose> out;
  std::vector<int> labels;
  const double phi_a = 0.5, dphi = -1.2;
  ur5::detail::appendArc(out, labels, Segment::kCircle, phi_a, dphi, Orient{0.0}, Orient{1.0}, params);
  ASSERT_FALSE(out.empty());
  Eigen::Vector3d prev(params.circle_radius_m * std::cos(phi_a), params.circle_radius_m * std::sin(phi_a),
                       ur5::tcpTravelZ(params));
  for (const Pose& p : out) {
    EXPECT_NEAR(p.position.head<2>().norm(), params.circle_radius_m, 1e-12);
    EXPECT_EQ(p.position.z(), ur5::tcpTravelZ(params));
    EXPECT_LE((p.position - prev).norm(), params.fine_step_m + 1e-9);
    prev = p.position;
  }
  EXPECT_NEAR(std::atan2(out.back().position.y(), out.back().position.x()), phi_a + dphi, 1e-12);
  // the yaw turned by 1 rad: the last orientation is the goal's
  EXPECT_LT(ur5::angleBetween(out.back().orientation, Orient{1.0}.quat()), 1e-12);
}

TEST(PlannerRoute, ThePolarRouteChangesRadiusAndAzimuthTogether) {
  const PlannerParams params;
  const double z = ur5::tcpTravelZ(params);
  const Eigen::Vector3d a(0.5, -0.1, z), b(-0.1, -0.3, z);
  const double dphi = std::atan2(b.y(), b.x()) - std::atan2(a.y(), a.x()) + 2.0 * M_PI;  // the long way
  std::vector<Pose> out;
  std::vector<int> labels;
  ur5::detail::appendPolar(out, labels, Segment::kCircle, a, b, dphi, Orient{}, Orient{}, params);
  EXPECT_LT((out.back().position - b).norm(), 1e-12);
  double prev_r = a.head<2>().norm();
  for (const Pose& p : out) {
    const double r = p.position.head<2>().norm();
    EXPECT_LE(r, prev_r + 1e-12);  // from the farther end to the nearer, monotonically
    EXPECT_GE(r, b.head<2>().norm() - 1e-12);
    prev_r = r;
  }
}

TEST(PlannerRoute, ThePolarRouteFitsOnlyOutsideTheCircleAndOffTheWall) {
  const PlannerParams params;
  const double z = ur5::tcpTravelZ(params);
  const Orient vertical, leaning{0.0, 0.2};
  const Eigen::Vector3d a(0.4, -0.2, z), b(-0.4, -0.2, z);
  const double front = -(std::atan2(a.y(), a.x()) - std::atan2(b.y(), b.x()));  // via base -y
  ASSERT_LT(front, 0.0);
  EXPECT_TRUE(ur5::detail::polarRouteFits(a, vertical, b, vertical, front, params));
  EXPECT_TRUE(ur5::detail::polarRouteFits(a, leaning, b, vertical, front, params));
  EXPECT_FALSE(ur5::detail::polarRouteFits(a, leaning, b, leaning, front, params));
  // the other way round passes base +y, beyond the circle: towards the back wall
  EXPECT_FALSE(ur5::detail::polarRouteFits(a, vertical, b, vertical, front + 2.0 * M_PI, params));
  const Eigen::Vector3d inside(0.1, -0.1, z);  // nearer the axis than the circle
  EXPECT_FALSE(ur5::detail::polarRouteFits(a, vertical, inside, vertical, -0.5, params));
}

TEST(PlannerRoute, ThePanTurnsWithTheAzimuthWhereTheTcpLiesInTheArmsPlane) {
  const double q1 = 0.7;
  // the TCP on the arm's plane (offset 0): the pan turns exactly as the azimuth does
  const Eigen::Vector3d from(0.4 * std::cos(q1), 0.4 * std::sin(q1), 0.53), to(0.1, -0.5, 0.53);
  EXPECT_NEAR(ur5::detail::predictedPanChange(from, to, 1.3, q1), 1.3, 1e-12);
  // an offset the same at both ends and the same radius: again the azimuth's change
  const Eigen::Vector3d off(0.3, 0.2, 0.53);
  const Eigen::Vector3d rotated = Eigen::AngleAxisd(-0.9, Eigen::Vector3d::UnitZ()) * off;
  EXPECT_NEAR(ur5::detail::predictedPanChange(off, rotated, -0.9, q1), -0.9, 1e-12);
}

TEST(PlannerRoute, TheCircleDirectionsAreTheShorterThenTheLongerWayRound) {
  const PlannerParams params;
  const ur5::Ur5Model model = ur5::Ur5Model::course();
  const double z = ur5::tcpTravelZ(params);
  const Eigen::Vector3d from(0.4, -0.1, z), to(-0.3, 0.2, z);
  const int ka = ur5::nearestCirclePoint(from, params), kb = ur5::nearestCirclePoint(to, params);
  const auto dirs = ur5::detail::circleDirections(from, to, ka, kb, 0.0, model, params);
  ASSERT_EQ(dirs.size(), 2u);
  EXPECT_EQ(dirs[0], ur5::shorterCircleSteps(ka, kb, params.circle_points));
  EXPECT_EQ(std::abs(dirs[0] - dirs[1]), params.circle_points);
  // a pan near its upper limit turns the other way first, where the shorter way goes past it
  const double near_limit = model.q_max(0) - params.limit_margin_rad - 0.05;
  const auto turned = ur5::detail::circleDirections(from, to, ka, kb, dirs[0] > 0 ? near_limit : -near_limit,
                                                    model, params);
  ASSERT_EQ(turned.size(), 2u);
  EXPECT_EQ(turned[0], dirs[1]);
  // the same circle point: one direction, no turn
  EXPECT_EQ(ur5::detail::circleDirections(from, from, ka, ka, 0.0, model, params), std::vector<int>{0});
}

TEST(PlannerRoute, TheFinalYawsAreTheTargetModuloItsSymmetryBestFirst) {
  const PlannerParams params;
  const ur5::Ur5Model model = ur5::Ur5Model::course();
  auto vertical = [](double yaw) { return Orient{yaw}; };
  const double sym = M_PI / 2, target = 0.3, from = 2.0;
  const auto yaws = ur5::detail::rankedFinalYaws(from, target, sym, 0.0, 0.0, model, params, vertical, nullptr);
  ASSERT_EQ(yaws.size(), 17u);
  for (double y : yaws) {
    const double k = (y - target) / sym;
    EXPECT_NEAR(k, std::round(k), 1e-9) << y;
  }
  for (size_t i = 1; i < yaws.size(); ++i) {  // all inside the limits here: the smallest turn first
    EXPECT_LE(std::abs(yaws[i - 1] - from), std::abs(yaws[i] - from) + 1e-12);
  }
  EXPECT_LE(std::abs(yaws[0] - from), sym / 2 + 1e-12);
  // avoided yaws rank after every other
  auto avoid = [&](double y) { return std::abs(y - yaws[0]) < 1e-9; };
  const auto avoided = ur5::detail::rankedFinalYaws(from, target, sym, 0.0, 0.0, model, params, vertical, avoid);
  EXPECT_EQ(avoided[0], yaws[1]);
  // wrist 3 0.1 rad inside its upper limit (and margin): the smallest turn, +0.17 rad from 1.7,
  // would pass it, so the turn of -1.4 rad the other way ranks first
  const double q6 = model.q_max(5) - params.limit_margin_rad - 0.1;
  const auto free = ur5::detail::rankedFinalYaws(1.7, target, sym, 0.0, 0.0, model, params, vertical, nullptr);
  EXPECT_NEAR(free[0], target + sym, 1e-12);
  const auto limited = ur5::detail::rankedFinalYaws(1.7, target, sym, 0.0, q6, model, params, vertical, nullptr);
  EXPECT_NEAR(limited[0], target, 1e-12);
}

TEST(PlannerRoute, ATransferGoesInRoundAndOutOrPolar) {
  const PlannerParams params;
  const double z = ur5::tcpTravelZ(params);
  const Eigen::Vector3d from(0.45, -0.05, z), to(-0.1, -0.4, z);
  const int ka = ur5::nearestCirclePoint(from, params), kb = ur5::nearestCirclePoint(to, params);
  const int steps = ur5::shorterCircleSteps(ka, kb, params.circle_points);
  const Orient o_from{0.0}, o_to{1.0};
  std::vector<Pose> out;
  std::vector<int> labels;
  EXPECT_FALSE(ur5::detail::appendTransfer(out, labels, Segment::kToCircle, Segment::kCircle,
                                           Segment::kToBlock, from, o_from, to, o_to, ka, kb, steps,
                                           false, params));
  EXPECT_LT((out.back().position - to).norm(), 1e-12);
  EXPECT_LT(ur5::angleBetween(out.back().orientation, o_to.quat()), 1e-12);
  for (size_t i = 1; i < labels.size(); ++i) EXPECT_GE(labels[i], labels[i - 1]);  // in, round, out
  for (size_t i = 0; i < out.size(); ++i) {
    EXPECT_EQ(out[i].position.z(), z);
    if (labels[i] == static_cast<int>(Segment::kCircle)) {
      EXPECT_NEAR(out[i].position.head<2>().norm(), params.circle_radius_m, 1e-12);
    }
  }
  EXPECT_EQ(labels.front(), static_cast<int>(Segment::kToCircle));
  EXPECT_EQ(labels.back(), static_cast<int>(Segment::kToBlock));
  // allowed, the polar route: one segment, never nearer the axis than the nearer end
  out.clear();
  labels.clear();
  EXPECT_TRUE(ur5::detail::appendTransfer(out, labels, Segment::kToCircle, Segment::kCircle,
                                          Segment::kToBlock, from, o_from, to, o_to, ka, kb, steps,
                                          true, params));
  EXPECT_LT((out.back().position - to).norm(), 1e-12);
  for (size_t i = 0; i < out.size(); ++i) {
    EXPECT_EQ(labels[i], static_cast<int>(Segment::kCircle));
    EXPECT_GE(out[i].position.head<2>().norm(), std::min(from.head<2>().norm(), to.head<2>().norm()) - 1e-12);
  }
}

TEST(PlannerRoute, AnUnequalLeanTurnsOnlyNearTheLowerEnd) {
  const PlannerParams params;
  const Eigen::Vector3d top(0.1, 0.05, 0.53), bottom(0.1, 0.05, 0.85);
  const Orient high{0.3, 0.4, Eigen::Vector3d::UnitX()}, low{0.3, 0.1, Eigen::Vector3d::UnitX()};
  std::vector<Pose> out;
  std::vector<int> labels;
  ur5::detail::appendLineTurning(out, labels, Segment::kDownToBlock, top, bottom, high, low, params);
  for (const Pose& p : out) {
    const double above_low = bottom.z() - p.position.z();
    if (above_low >= params.lean_turn_m) {
      EXPECT_LT(ur5::angleBetween(p.orientation, high.quat()), 1e-9) << above_low;
    }
  }
  EXPECT_LT(ur5::angleBetween(out.back().orientation, low.quat()), 1e-9);
  // and up again: the same turn the other way
  out.clear();
  labels.clear();
  ur5::detail::appendLineTurning(out, labels, Segment::kUpFromBlock, bottom, top, low, high, params);
  EXPECT_LT(ur5::angleBetween(out.back().orientation, high.quat()), 1e-9);
  EXPECT_LT((out.back().position - top).norm(), 1e-12);
}

}  // namespace
