// The planner's route: the desired TCP poses of each Cartesian segment (straight lines, the
// circle's arcs at the travel height, the polar route), the orientations they turn through,
// and the choices the transfer between two places at the travel height makes (which way
// round the circle, which final yaw). Nothing here tracks a path: these are the targets the
// closed-loop kinematics follows (planner.cpp).
//
// Units and frames as in planner.hpp: metres, radians, the UR5 base frame (z points down, so a
// larger base z is lower); yaws about base z, + counter-clockwise seen from above the base.
//
// Internal to the motion core: this header lives in src/cpp, beside the sources, not in
// include/, so that it is neither installed nor exported to catkin's dependants; its
// signatures follow the planner's needs and may change with it. The public API is
// planner.hpp, which also declares the circle's public functions defined in planner_route.cpp.
#pragma once

#include <functional>
#include <vector>

#include <Eigen/Geometry>

#include "ur5_block_sorter/planner.hpp"
#include "ur5_block_sorter/tool.hpp"
#include "ur5_block_sorter/ur5_model.hpp"

namespace ur5::detail {

// a wrapped into [-pi, pi] (rad).
double wrapPi(double a);

// Distance (m) from the wrist centre to the TCP along the tool axis: d6 + the tool.
double wristToTcpM(const Ur5Model& model, const PlannerParams& params);

// A TCP orientation of the plan: the tool pointing down with flange x at `yaw` about base z,
// then leaned by `tilt` (rad) about the horizontal base axis `axis` (only near the base axis,
// where a vertical tool cannot reach, and next to the strip).
struct Orient {
  double yaw = 0.0;
  double tilt = 0.0;
  Eigen::Vector3d axis = Eigen::Vector3d::UnitX();
  Eigen::Quaterniond quat() const;
};

// Orientation at fraction s between a and b: yaw and tilt turn linearly (the tilt axis is the
// one of whichever end leans). For a pure yaw change this is the slerp between the two
// tool-down orientations, taken the way yaw_b - yaw_a says (possibly more than pi).
Orient blend(const Orient& a, const Orient& b, double s);

// Samples of one tracked segment of `len` m and `turn` rad at the fine steps (at least 1);
// PlanningError beyond params.max_segment_samples: whatever the request, a segment's memory
// and tracking time stay bounded (a block at 1e6 m once asked for a billion samples and took
// the node down).
int boundedCount(double len, double turn, const PlannerParams& params);

// boundedCount for a segment of `len` m turning from a to b (yaw and tilt changes added).
int fineCount(double len, const Orient& a, const Orient& b, const PlannerParams& params);

// Each append* adds the samples of one segment, excluding its start (s = 0, where the path
// stands) and including its end, to `out`, and the segment label `label` of each to `labels`.

// A straight TCP line from a to b, the orientation blending from oa to ob.
void appendLine(std::vector<Pose>& out, std::vector<int>& labels, Segment label,
                const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Orient& oa,
                const Orient& ob, const PlannerParams& params);

// A straight TCP line from a to b, the orientation turning from qa to qb by slerp (the way up
// to the travel height from a start that may point anywhere).
void appendLineSlerp(std::vector<Pose>& out, std::vector<int>& labels, Segment label,
                     const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                     const Eigen::Quaterniond& qa, const Eigen::Quaterniond& qb,
                     const PlannerParams& params);

// The circle arc at the travel height from angle phi_a turning by dphi (rad, + =
// counter-clockwise about base z).
void appendArc(std::vector<Pose>& out, std::vector<int>& labels, Segment label, double phi_a,
               double dphi, const Orient& oa, const Orient& ob, const PlannerParams& params);

// The polar route from a to b: the distance from the base axis and the azimuth change
// together (by dphi, rad, + = counter-clockwise about base z), the base turning all the way
// instead of only on the circle.
void appendPolar(std::vector<Pose>& out, std::vector<int>& labels, Segment label,
                 const Eigen::Vector3d& a, const Eigen::Vector3d& b, double dphi, const Orient& oa,
                 const Orient& ob, const PlannerParams& params);

// A straight vertical TCP line from a to b whose orientation is oa's or ob's, whichever
// belongs to the upper end, except on the lowest lean_turn_m, where it turns (slerp) to the
// lower end's: the way down to and up from a grasp that leans less than the tool above it.
// The turn is about the TCP; a point of the gripper or the held block rho from it dips at most
// rho * (turned angle) / lean_turn_m per metre the TCP rises, less than the metre for the pads
// and a block (rho < 0.07 m) turned by at most max_tilt_rad over 0.1 m, so nothing comes lower
// than it is at the grasp.
void appendLineTurning(std::vector<Pose>& out, std::vector<int>& labels, Segment label,
                       const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Orient& oa,
                       const Orient& ob, const PlannerParams& params);

// True when the polar route from `from` to `to` (both at the travel height), turning by dphi
// about the base axis, may replace the circle route: both ends at least the circle's radius
// from the base axis (the route's radius lies between theirs, so the wrist stays as far from
// the axis as on the circle), at most one end leaning (the blend of two leans about different
// axes is not one lean), and nowhere nearer the back wall (base +y) than the nearer of its ends
// and the circle.
bool polarRouteFits(const Eigen::Vector3d& from, const Orient& o_from, const Eigen::Vector3d& to,
                    const Orient& o_to, double dphi, const PlannerParams& params);

// Predicted change of the shoulder pan, now at q1 (rad), when the TCP goes from `from` to `to`
// at std height and its azimuth turns by dphi (unwrapped): q1 = azimuth + asin(offset /
// radius), the offset being the TCP's distance from the arm's plane (constant while the tool
// points down).
double predictedPanChange(const Eigen::Vector3d& from, const Eigen::Vector3d& to, double dphi,
                          double q1);

// The azimuth change (rad, unwrapped) of the circle route from `from` to `to` that enters the
// circle at point ka and goes `steps` circle steps round it (of n): the two radial legs' own
// azimuth changes plus the arc's.
double circleRouteAzimuthChange(const Eigen::Vector3d& from, const Eigen::Vector3d& to, int ka,
                                int steps, int n);

// The ways round the circle a transfer from `from` (nearest circle point ka) to `to` (kb) tries,
// in order, as signed circle steps: the shorter direction, then the longer one, unless the
// shorter would turn the shoulder pan (now at q1) past its limits less limit_margin_rad and the
// longer would not: then the longer first. One direction only where ka == kb.
std::vector<int> circleDirections(const Eigen::Vector3d& from, const Eigen::Vector3d& to, int ka,
                                  int kb, double q1, const Ur5Model& model,
                                  const PlannerParams& params);

// The transfer's candidate final yaws, best first: yaw_target plus multiples of sym (the
// grasp's or the footprint's symmetry) near yaw_from. Ranked by whether wrist 3 (now at q6,
// predicted to turn by the yaw change less the pan's change dq1) stays limit_margin_rad inside
// its limits, then by `avoid` (false first; none when empty), then by whether the leaning tool
// (final_orient of the yaw) would move the wrist centre towards the back wall (base +y; those
// after), then by the smallest wrist turn.
std::vector<double> rankedFinalYaws(double yaw_from, double yaw_target, double sym, double dq1,
                                    double q6, const Ur5Model& model, const PlannerParams& params,
                                    const std::function<Orient(double)>& final_orient,
                                    const std::function<bool(double)>& avoid);

// The transfer's poses from `from` (orientation o_from) to `to` (o_to), both at the travel
// height, going `steps` circle steps from circle point ka (to kb): the polar route where
// allow_polar and polarRouteFits (labelled s_arc; returns true), else in to the circle (s_in),
// round it (s_arc) and out (s_out), the yaw turning in proportion to the TCP's travel (false).
bool appendTransfer(std::vector<Pose>& out, std::vector<int>& labels, Segment s_in, Segment s_arc,
                    Segment s_out, const Eigen::Vector3d& from, const Orient& o_from,
                    const Eigen::Vector3d& to, const Orient& o_to, int ka, int kb, int steps,
                    bool allow_polar, const PlannerParams& params);

}  // namespace ur5::detail
