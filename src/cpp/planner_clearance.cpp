// The planner's leans, grasp heights and collision checks (planner_clearance.hpp).
#include "planner_clearance.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "ur5_block_sorter/kinematics.hpp"
#include "ur5_block_sorter/quaternion.hpp"
#include "ur5_block_sorter/tool.hpp"
#include "ur5_block_sorter/world_frames.hpp"

namespace ur5::detail {

Orient lean(const Eigen::Vector3d& p, double wrist_radius, const Ur5Model& model,
            const PlannerParams& params) {
  Orient o;
  const double r = p.head<2>().norm();
  const double reach = wristToTcpM(model, params);
  if (r >= wrist_radius) return o;
  const Eigen::Vector3d radial =
      r > 1e-9 ? Eigen::Vector3d(p.x() / r, p.y() / r, 0.0) : Eigen::Vector3d::UnitX();
  o.axis = radial.cross(Eigen::Vector3d::UnitZ());
  o.tilt = std::min(params.max_tilt_rad,
                    std::asin(std::min(1.0, (wrist_radius - r) / reach)));
  return o;
}

Orient leanLevel(const Eigen::Vector3d& p, double wrist_radius, double yaw, const Ur5Model& model,
                 const PlannerParams& params) {
  Orient o;
  o.yaw = yaw;
  const Eigen::Vector2d pxy = p.head<2>();
  const double r = pxy.norm();
  if (r >= wrist_radius) return o;
  const double reach = wristToTcpM(model, params);
  Eigen::Vector3d f = toolDownOrientation(yaw) * Eigen::Vector3d::UnitY();
  f.z() = 0.0;
  f.normalize();
  // Tilting by t about axis a moves the wrist centre by reach sin(t) (z x a) in the plane.
  Eigen::Vector3d a = f;
  Eigen::Vector2d d = Eigen::Vector3d::UnitZ().cross(a).head<2>();
  if (d.dot(pxy) < 0.0) {
    a = -a;
    d = -d;
  }
  const double pd = d.dot(pxy);
  const double s = -pd + std::sqrt(pd * pd + wrist_radius * wrist_radius - r * r);
  o.axis = a;
  o.tilt = std::min(params.max_tilt_rad, std::asin(std::min(1.0, s / reach)));
  return o;
}

double padTiltRad(const Orient& o) {
  const Eigen::Vector3d closing = o.quat() * Eigen::Vector3d::UnitY();
  return std::asin(std::min(1.0, std::abs(closing.z())));
}

Orient withStripLean(Orient o, int level, const PlannerParams& params) {
  if (level == 0) return o;
  Eigen::Vector3d a;
  double tilt;
  if (level <= 2) {
    a = Eigen::Vector3d(-std::sin(o.yaw), std::cos(o.yaw), 0.0);  // flange y
    if (std::abs(a.x()) < 0.3) {
      throw PlanningError("unreachable: leaning about flange y would not clear the strip");
    }
    if (a.x() > 0.0) a = -a;
    tilt = level == 1 ? 0.2 : 0.35;
  } else {
    a = Eigen::Vector3d(-1.0, 0.0, 0.0);
    tilt = 0.15 * (level - 2);
  }
  const Eigen::AngleAxisd both(Eigen::AngleAxisd(tilt, a) * Eigen::AngleAxisd(o.tilt, o.axis));
  if (both.angle() > params.max_tilt_rad + 1e-9) {
    throw PlanningError("unreachable: the tool would lean more than max_tilt_rad");
  }
  o.tilt = both.angle();
  o.axis = both.axis();
  return o;
}

size_t gripperHit(const FinePath& path, size_t from, const Ur5Model& model,
                  const PlannerParams& params) {
  const double m = params.gripper_clearance_m;
  if (m < 0.0) return kNoHit;  // check switched off
  const double hx = kHousingSizeXM / 2, hy = kHousingSizeYM / 2, hz = kHousingHeightM;
  const double z_pad = params.clik.tool_length_m + kPadHeightM / 2;
  for (size_t k = from; k < path.q.size(); ++k) {
    const Eigen::Matrix4d t = worldTBase() * directKinematics(model, path.q[k]);
    const double f = path.fingers[k].maxCoeff() + kPadThicknessM;
    // the housing's eight corners, then the outer corners of the two pads at the TCP's height
    const Eigen::Vector3d pts[] = {
        {hx, hy, 0}, {-hx, hy, 0}, {hx, -hy, 0}, {-hx, -hy, 0},
        {hx, hy, hz}, {-hx, hy, hz}, {hx, -hy, hz}, {-hx, -hy, hz},
        {kPadWidthM / 2, f, z_pad}, {-kPadWidthM / 2, f, z_pad},
        {kPadWidthM / 2, -f, z_pad}, {-kPadWidthM / 2, -f, z_pad}};
    for (const auto& p_flange : pts) {
      const Eigen::Vector3d w = (t * p_flange.homogeneous()).head<3>();
      const bool in_strip = w.x() > kStripXMinM - m && w.x() < kStripXMaxM + m &&
                            w.y() > kStripYMinM - m && w.y() < kStripYMaxM + m &&
                            w.z() < kStripTopZM + m;
      if (in_strip || w.y() < kBackWallYM + m) return k;
    }
  }
  return kNoHit;
}

bool hitNearRelease(const FinePath& path, size_t k) {
  return path.segment[k] >= static_cast<int>(Segment::kDownToSlot);
}

bool fingersReachNeighbourSlots(const BlockClassInfo& cls, double yaw, double open) {
  constexpr double kNeighbourClearanceM = 0.015;
  const double room_m = 1.0 / kNumBlockClasses - (kUnitXYM - kSideGapM) - kNeighbourClearanceM;
  const bool along_strip = std::abs(std::sin(yaw)) > std::abs(std::cos(yaw));  // flange y ~ world x
  return cls.nx == cls.ny && along_strip && open + kPadThicknessM > room_m;
}

bool housingOverStrip(const Eigen::Vector3d& block_position, double yaw,
                      const PlannerParams& params) {
  const Eigen::Vector3d block_world = baseToWorld(block_position);
  // flange x / y in the world: base yaw -> world yaw -yaw
  const double ext = kHousingSizeYM / 2 * std::abs(std::cos(yaw)) +
                     kHousingSizeXM / 2 * std::abs(std::sin(yaw));
  return block_world.y() - ext < kStripYMaxM + params.gripper_clearance_m;
}

double forearmMaxBaseY(const Ur5Model& model, const Vector6d& q) {
  Eigen::Matrix4d t = Eigen::Matrix4d::Identity();
  double y = -std::numeric_limits<double>::infinity();
  for (int i = 0; i < 3; ++i) {
    t = t * dhTransform(q(i), model.d(i), model.a(i), model.alpha(i));
    if (i >= 1) y = std::max(y, t(1, 3));
  }
  return y;
}

double forearmMaxBaseY(const Ur5Model& model, const FinePath& path, size_t from) {
  if (from >= path.q.size()) return -std::numeric_limits<double>::infinity();
  return forearmMaxBaseY(model, path.q[forearmNearestWallSample(model, path, from)]);
}

size_t forearmNearestWallSample(const Ur5Model& model, const FinePath& path, size_t from) {
  size_t best = from;
  double y = -std::numeric_limits<double>::infinity();
  for (size_t k = from; k < path.q.size(); ++k) {
    const double yk = forearmMaxBaseY(model, path.q[k]);
    if (yk > y) {
      y = yk;
      best = k;
    }
  }
  return best;
}

double wallBaseY() { return worldToBase(Eigen::Vector3d(0.5, kBackWallYM, 1.0)).y(); }

bool forearmClearsWall(double forearm_y, const PlannerParams& params) {
  return forearm_y <= wallBaseY() - params.wall_clearance_m;
}

std::string wallMessage(double forearm_y, const Eigen::Vector3d& block_position, const std::string& where) {
  std::ostringstream msg;
  msg << "unreachable: the forearm would come within "
      << (wallBaseY() - forearm_y) * 1000 << " mm of the back wall " << where
      << " (block at base (" << block_position.transpose() << ") m)";
  return msg.str();
}

bool blockOnStrip(const Eigen::Vector3d& block_position) {
  const Eigen::Vector3d b = baseToWorld(block_position);
  return b.x() >= kStripXMinM && b.x() <= kStripXMaxM && b.y() >= kStripYMinM && b.y() <= kStripYMaxM &&
         b.z() > kStripTopZM;
}

double surfaceBaseZ(const Eigen::Vector3d& block_position) {
  return worldZToBaseZ(blockOnStrip(block_position) ? kStripTopZM : kTableTopZM);
}

double graspMinAboveSurfaceM(const Eigen::Vector3d& block_position, const PlannerParams& params) {
  if (!blockOnStrip(block_position)) return params.grasp_min_above_table_m;
  return std::max(params.grasp_min_above_table_m,
                  kPadHeightM / 2 + std::max(params.gripper_clearance_m, 0.0) + 0.0005);
}

double graspZLimit(const Orient& o, double finger_open, const Eigen::Vector3d& block_position,
                   const PlannerParams& params) {
  const Eigen::Matrix3d r = o.quat().toRotationMatrix();
  const Eigen::Vector3d down = Eigen::Vector3d::UnitZ();  // world -z in the base frame
  // how far the pads' lowest corner lies below the TCP: the tool's axes' downward parts
  const double drop = (finger_open + kPadThicknessM) * std::abs(r.col(1).dot(down)) +
                      kPadWidthM / 2 * std::abs(r.col(0).dot(down)) +
                      kPadHeightM / 2 * std::abs(r.col(2).dot(down));
  return surfaceBaseZ(block_position) -
         std::max(graspMinAboveSurfaceM(block_position, params), drop + 0.002);
}

}  // namespace ur5::detail
