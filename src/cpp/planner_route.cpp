// The planner's route: circle, lines, arcs, the polar route and the transfer's choices
// (planner_route.hpp), and the circle's public functions of planner.hpp.
#include "planner_route.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "ur5_block_sorter/quaternion.hpp"

namespace ur5 {

double tcpTravelZ(const PlannerParams& params) {
  return params.std_height_m + params.clik.tool_length_m;
}

std::vector<Eigen::Vector3d> circlePoints(const PlannerParams& params) {
  std::vector<Eigen::Vector3d> pts;
  pts.reserve(params.circle_points);
  for (int k = 0; k < params.circle_points; ++k) {
    const double phi = 2.0 * M_PI * k / params.circle_points;
    pts.emplace_back(params.circle_radius_m * std::cos(phi), params.circle_radius_m * std::sin(phi),
                     tcpTravelZ(params));
  }
  return pts;
}

int nearestCirclePoint(const Eigen::Vector3d& p, const PlannerParams& params) {
  const auto pts = circlePoints(params);
  int best = 0;
  double best_d = std::numeric_limits<double>::infinity();
  for (int k = 0; k < static_cast<int>(pts.size()); ++k) {
    const double d = (pts[k].head<2>() - p.head<2>()).squaredNorm();
    if (d < best_d - 1e-15) {
      best_d = d;
      best = k;
    }
  }
  return best;
}

int shorterCircleSteps(int a, int b, int n) {
  int d = ((b - a) % n + n) % n;  // counter-clockwise steps in [0, n)
  return d > n / 2 ? d - n : d;
}

namespace detail {

double wrapPi(double a) { return std::remainder(a, 2.0 * M_PI); }

double wristToTcpM(const Ur5Model& model, const PlannerParams& params) {
  return model.d(5) + params.clik.tool_length_m;
}

Eigen::Quaterniond Orient::quat() const {
  return Eigen::Quaterniond(Eigen::AngleAxisd(tilt, axis)) * toolDownOrientation(yaw);
}

Orient blend(const Orient& a, const Orient& b, double s) {
  Orient o;
  o.yaw = a.yaw + s * (b.yaw - a.yaw);
  o.tilt = a.tilt + s * (b.tilt - a.tilt);
  o.axis = b.tilt != 0.0 ? b.axis : a.axis;
  return o;
}

int boundedCount(double len, double turn, const PlannerParams& params) {
  const double n = std::ceil(std::max(len / params.fine_step_m, turn / params.fine_step_rad));
  if (!(n <= params.max_segment_samples)) {  // also refuses a NaN count
    std::ostringstream msg;
    msg << "unreachable: a segment of " << len << " m and " << turn << " rad needs more than the "
        << params.max_segment_samples << " samples the planner tracks in one segment";
    throw PlanningError(msg.str());
  }
  return std::max(1, static_cast<int>(n));
}

int fineCount(double len, const Orient& a, const Orient& b, const PlannerParams& params) {
  const double turn = std::abs(b.yaw - a.yaw) + std::abs(b.tilt - a.tilt);
  return boundedCount(len, turn, params);
}

void appendLine(std::vector<Pose>& out, std::vector<int>& labels, Segment label,
                const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Orient& oa,
                const Orient& ob, const PlannerParams& params) {
  const int n = fineCount((b - a).norm(), oa, ob, params);
  for (int i = 1; i <= n; ++i) {
    const double s = static_cast<double>(i) / n;
    out.push_back({a + s * (b - a), blend(oa, ob, s).quat()});
    labels.push_back(static_cast<int>(label));
  }
}

void appendLineSlerp(std::vector<Pose>& out, std::vector<int>& labels, Segment label,
                     const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                     const Eigen::Quaterniond& qa, const Eigen::Quaterniond& qb,
                     const PlannerParams& params) {
  const int n = boundedCount((b - a).norm(), angleBetween(qa, qb), params);
  for (int i = 1; i <= n; ++i) {
    const double s = static_cast<double>(i) / n;
    out.push_back({a + s * (b - a), slerp(qa, qb, s)});
    labels.push_back(static_cast<int>(label));
  }
}

void appendArc(std::vector<Pose>& out, std::vector<int>& labels, Segment label, double phi_a,
               double dphi, const Orient& oa, const Orient& ob, const PlannerParams& params) {
  const int n = fineCount(std::abs(dphi) * params.circle_radius_m, oa, ob, params);
  for (int i = 1; i <= n; ++i) {
    const double s = static_cast<double>(i) / n;
    const double phi = phi_a + s * dphi;
    out.push_back({Eigen::Vector3d(params.circle_radius_m * std::cos(phi),
                                   params.circle_radius_m * std::sin(phi), tcpTravelZ(params)),
                   blend(oa, ob, s).quat()});
    labels.push_back(static_cast<int>(label));
  }
}

void appendPolar(std::vector<Pose>& out, std::vector<int>& labels, Segment label,
                 const Eigen::Vector3d& a, const Eigen::Vector3d& b, double dphi, const Orient& oa,
                 const Orient& ob, const PlannerParams& params) {
  const double ra = a.head<2>().norm(), rb = b.head<2>().norm();
  const double phi_a = std::atan2(a.y(), a.x());
  const double len = std::abs(rb - ra) + std::max(ra, rb) * std::abs(dphi) + std::abs(b.z() - a.z());
  const int n = fineCount(len, oa, ob, params);
  for (int i = 1; i <= n; ++i) {
    const double s = static_cast<double>(i) / n;
    const double r = ra + s * (rb - ra), phi = phi_a + s * dphi;
    out.push_back({Eigen::Vector3d(r * std::cos(phi), r * std::sin(phi), a.z() + s * (b.z() - a.z())),
                   blend(oa, ob, s).quat()});
    labels.push_back(static_cast<int>(label));
  }
}

void appendLineTurning(std::vector<Pose>& out, std::vector<int>& labels, Segment label,
                       const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Orient& oa,
                       const Orient& ob, const PlannerParams& params) {
  const bool down = b.z() > a.z();
  const Eigen::Quaterniond q_high = (down ? oa : ob).quat(), q_low = (down ? ob : oa).quat();
  const double len = (b - a).norm();
  const double band =
      std::clamp(params.lean_turn_m, params.fine_step_m, std::max(len, params.fine_step_m));
  // samples at most fine_step_rad apart in the turn, fine_step_m along the line
  const int n = boundedCount(len, angleBetween(q_high, q_low) * len / band, params);
  for (int i = 1; i <= n; ++i) {
    const double s = static_cast<double>(i) / n;
    const double above_low = (down ? 1.0 - s : s) * len;  // m above the lower end
    out.push_back({a + s * (b - a), slerp(q_low, q_high, std::min(1.0, above_low / band))});
    labels.push_back(static_cast<int>(label));
  }
}

bool polarRouteFits(const Eigen::Vector3d& from, const Orient& o_from, const Eigen::Vector3d& to,
                    const Orient& o_to, double dphi, const PlannerParams& params) {
  const double ra = from.head<2>().norm(), rb = to.head<2>().norm();
  if (ra < params.circle_radius_m || rb < params.circle_radius_m) return false;
  if (o_from.tilt != 0.0 && o_to.tilt != 0.0) return false;
  const double y_max = std::max({from.y(), to.y(), params.circle_radius_m});
  const double phi_a = std::atan2(from.y(), from.x());
  for (int i = 1; i < 64; ++i) {
    const double s = i / 64.0;
    if ((ra + s * (rb - ra)) * std::sin(phi_a + s * dphi) > y_max + 1e-9) return false;
  }
  return true;
}

double predictedPanChange(const Eigen::Vector3d& from, const Eigen::Vector3d& to, double dphi,
                          double q1) {
  const Eigen::Vector2d z1(std::sin(q1), -std::cos(q1));
  const double offset = from.head<2>().dot(z1);
  auto beta = [&](const Eigen::Vector3d& p) {
    const double r = std::max(p.head<2>().norm(), 1e-6);
    return std::asin(std::clamp(offset / r, -1.0, 1.0));
  };
  return dphi + beta(to) - beta(from);
}

namespace {
double azimuth(const Eigen::Vector3d& p) { return std::atan2(p.y(), p.x()); }
}  // namespace

double circleRouteAzimuthChange(const Eigen::Vector3d& from, const Eigen::Vector3d& to, int ka,
                                int steps, int n) {
  const double phi_a = 2.0 * M_PI * ka / n;
  const double dphi_arc = 2.0 * M_PI * steps / n;
  return wrapPi(phi_a - azimuth(from)) + dphi_arc + wrapPi(azimuth(to) - (phi_a + dphi_arc));
}

std::vector<int> circleDirections(const Eigen::Vector3d& from, const Eigen::Vector3d& to, int ka,
                                  int kb, double q1, const Ur5Model& model,
                                  const PlannerParams& params) {
  const int n = params.circle_points;
  auto pan_change = [&](int steps) {
    return predictedPanChange(from, to, circleRouteAzimuthChange(from, to, ka, steps, n), q1);
  };
  auto pan_inside = [&](double d) {
    const double q1_end = q1 + d;
    return q1_end > model.q_min(0) + params.limit_margin_rad &&
           q1_end < model.q_max(0) - params.limit_margin_rad;
  };
  const int steps = shorterCircleSteps(ka, kb, n);
  std::vector<int> directions{steps};
  if (steps != 0) {
    const int other = steps > 0 ? steps - n : steps + n;
    if (!pan_inside(pan_change(steps)) && pan_inside(pan_change(other))) {
      directions.insert(directions.begin(), other);
    } else {
      directions.push_back(other);  // the longer way round: only if the shorter one fails
    }
  }
  return directions;
}

std::vector<double> rankedFinalYaws(double yaw_from, double yaw_target, double sym, double dq1,
                                    double q6, const Ur5Model& model, const PlannerParams& params,
                                    const std::function<Orient(double)>& final_orient,
                                    const std::function<bool(double)>& avoid) {
  const double reach = wristToTcpM(model, params);
  // A leaning tool whose wrist centre moves towards the back wall (base +y) ranks after one
  // that leans the other way (the two symmetric grasps lean opposite ways at release).
  auto towards_wall = [&](double yaw) {
    const Eigen::Vector3d z_tool = final_orient(yaw).quat() * Eigen::Vector3d::UnitZ();
    return -reach * z_tool.y() > 1e-6;
  };
  struct Candidate { double yaw, turn; bool inside, avoid, wall; };
  std::vector<Candidate> cands;
  const double base = yaw_from + wrapPi(yaw_target - yaw_from);
  for (int k = -8; k <= 8; ++k) {
    const double y = base + k * sym;
    const double turn = (y - yaw_from) - dq1;  // predicted change of wrist 3
    const double q6_end = q6 + turn;
    const bool inside = q6_end > model.q_min(5) + params.limit_margin_rad &&
                        q6_end < model.q_max(5) - params.limit_margin_rad;
    cands.push_back({y, std::abs(turn), inside, avoid ? avoid(y) : false, towards_wall(y)});
  }
  std::sort(cands.begin(), cands.end(), [](const Candidate& a, const Candidate& b) {
    if (a.inside != b.inside) return a.inside;
    if (a.avoid != b.avoid) return !a.avoid;
    if (a.wall != b.wall) return !a.wall;
    return a.turn < b.turn;
  });
  std::vector<double> yaws;
  yaws.reserve(cands.size());
  for (const Candidate& c : cands) yaws.push_back(c.yaw);
  return yaws;
}

bool appendTransfer(std::vector<Pose>& out, std::vector<int>& labels, Segment s_in, Segment s_arc,
                    Segment s_out, const Eigen::Vector3d& from, const Orient& o_from,
                    const Eigen::Vector3d& to, const Orient& o_to, int ka, int kb, int steps,
                    bool allow_polar, const PlannerParams& params) {
  const int n = params.circle_points;
  const double dphi = circleRouteAzimuthChange(from, to, ka, steps, n);
  if (allow_polar && polarRouteFits(from, o_from, to, o_to, dphi, params)) {
    appendPolar(out, labels, s_arc, from, to, dphi, o_from, o_to, params);
    return true;
  }
  const auto pts = circlePoints(params);
  const double phi_a = 2.0 * M_PI * ka / n;
  const double dphi_arc = 2.0 * M_PI * steps / n;
  const double len_in = (pts[ka] - from).norm(), len_out = (to - pts[kb]).norm();
  const double len_arc = std::abs(dphi_arc) * params.circle_radius_m;
  const double len = std::max(len_in + len_arc + len_out, 1e-9);
  // The yaw turns in proportion to the TCP's travel over the three parts; a lean at either end
  // is taken off on the way in to the circle and put on on the way out.
  const double yaw_from = o_from.yaw;
  const Orient o1{yaw_from + (o_to.yaw - yaw_from) * len_in / len, 0.0, o_from.axis};
  const Orient o2{yaw_from + (o_to.yaw - yaw_from) * (len_in + len_arc) / len, 0.0, o_to.axis};
  appendLine(out, labels, s_in, from, pts[ka], o_from, o1, params);
  appendArc(out, labels, s_arc, phi_a, dphi_arc, o1, o2, params);
  appendLine(out, labels, s_out, pts[kb], to, o2, o_to, params);
  return false;
}

}  // namespace detail
}  // namespace ur5
