// The pick-and-place planner of the report's section 3, in the UR5 base frame.
//
// The tool travels pointing down with its flange at STD_HEIGHT (base z = 0.4 m, i.e. 0.4 m below
// the base: world z 1.35; the TCP 0.13 m lower, world z 1.22) and changes height only above the
// block and above where it releases it (its class's slot on the strip, or the request's
// explicit place). Between two places at that height it goes to the nearest of 40 equally
// spaced points of a circle around the base axis, along the circle in the shorter direction to
// the circle point nearest the goal, and out to the goal, which keeps the wrist away from the
// singular region under the base. (STD_HEIGHT is taken as the flange's height: the report's end
// effector carried no 0.13 m tool.)
// With the tool vertical the wrist centre lies d4 = 0.133 m off the arm's plane, so a TCP closer
// than about that to the base axis is out of reach: there the tool leans (at most max_tilt_rad)
// so that the wrist centre stays near_axis_wrist_radius_m from the axis, and further (wrist radius
// 0.20, 0.23, 0.26 m) where the folded arm's elbow would otherwise swing into the back wall. A
// block grasped with a leaning tool is held tilted in the gripper: the release leans the tool the
// same way relative to the block so that the block stands upright in its slot, and the grasp is
// raised so that the lower pad stays above the table. Where that raise would lift the pads
// off a thin (Z1) block, each wrist radius is tried again leaning about the fingers' closing
// line (the pads stay level; the wrist moves at right angles to the fingers). Where none of
// those fits both the pads and the wall (the arm is most folded, its elbow nearest the wall,
// at the travel height), each is tried once more leaning as it says above the block only: on
// the lowest lean_turn_m of the way down the tool turns to the largest share of that lean that
// keeps the pads on the body (the wrist still near_axis_wrist_radius_m out), and back on the
// way up. Next to the strip the gripper housing (0.146 m across the fingers' direction, its
// lower face 0.10 m above the TCP) would reach over the strip below its top: there the tool
// leans, housing away from the strip, as little as clears it (about flange y, fingers level, by
// 0.2 or 0.35 rad; else about the strip's edge, base x, by 0.15, 0.3 or 0.45 rad). A start
// from which the tool cannot rise straight (far from pointing down) first goes to home_q in
// joint space. The plan (report steps):
//   4 up to STD_HEIGHT above the start; 5-7 around the circle to above the block; 8 open;
//   9 down to the grasp; 10 close; 11 up; 12-15 around the circle to above the slot; 16 down to
//   the release; 17 open; 18 up.
// An explicit place (a free spot on the table, a reject tray) replaces the slot in steps 12-18
// and nothing else: the release yaw is the place's yaw modulo the footprint's symmetry, the
// test that keeps a square block's opened fingers off the neighbouring slots is skipped (a
// place has no neighbours), and every collision check (gripper vs strip and back wall, the
// forearm's wall clearance) still runs. The release leans the tool as the grasp did, so the
// block stands upright there too: a place that needs a lean of its own (nearer the base axis
// than about near_axis_wrist_radius_m) is reached only where the grasp's lean happens to fit.
// Each Cartesian segment is tracked by the closed-loop differential kinematics at a fine step.
// Where two segments meet at an angle, the corner is rounded in joint space (corner_blend_m /
// corner_blend_rad). Each run of arm motion between two gripper steps is then timed
// time-optimally from rest to rest within the joints' speed and acceleration limits and the
// TCP's (time_optimal.hpp): the arm stops only where the fingers move. The output keeps
// consecutive points at most a few degrees / centimetres / a tenth of a second apart, and a
// point wherever a joint's speed has changed by out_max_speed_change.
#pragma once

#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "ur5_block_sorter/differential_kinematics.hpp"
#include "ur5_block_sorter/types.hpp"
#include "ur5_block_sorter/ur5_model.hpp"

namespace ur5 {

// A request the planner cannot serve although it is well formed (unreachable pose, limits).
class PlanningError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// How far below the robot's joint-speed limit (Ur5Model::max_joint_speed) plans stay (rad/s).
constexpr double kPlanJointSpeedMarginRadS = 0.01;

struct PlannerParams {
  double std_height_m = 0.4;         // STD_HEIGHT: base z of the flange while travelling (m; base
                                     // z points down); the TCP travels tool_length lower
  double near_axis_wrist_radius_m = 0.16;  // the wrist centre (TCP - (d6 + tool) z_tool) kept at
                                     // least this far from the base axis by leaning the tool
  double max_tilt_rad = 0.45;        // at most this lean from vertical (rad)
  double max_pad_tilt_rad = 0.035;   // at the grasp the fingers' closing line stays within this
                                     // of level (rad): pads leaning more turn the upright block
                                     // to them as they squeeze, lifting one edge, and it is
                                     // carried and released tilted
  double min_pad_overlap_m = 0.004;  // the grasp TCP at least this far below the block's top
  double lean_turn_m = 0.10;         // where the grasp leans less than the tool above the block
                                     // (a thin block near the axis), the tool turns from one lean
                                     // to the other on this lowest part of the way down and up (m)
  double gripper_clearance_m = 0.003;  // housing and fingers stay this far off the strip/wall
                                       // (< 0: no collision check of the gripper)
  double wall_clearance_m = 0.065;    // the elbow and wrist 1 stay this far in front of the back
                                     // wall (the forearm's collision radius is about 0.06 m); near
                                     // the base axis the tool leans further until they do
                                     // (< 0: no wall check)
  double circle_radius_m = 0.26;     // radius of the circle around the base axis (m): the tool,
                                     // a held block and the wrist stay clear of the back wall
                                     // (base y = 0.37) at base y <= 0.33
  int circle_points = 40;
  bool polar_route = true;           // between two places at least circle_radius_m from the base
                                     // axis, travel changing radius and azimuth together (the
                                     // base turns all the way) where that route keeps off the
                                     // back wall; false: always the report's circle route
  // rad/s, every arm joint: the robot's limit (Ur5Model, SPEC: the course's 3.14, UR5's 180 deg/s
  // rounded) less kPlanJointSpeedMarginRadS, so that a plan's rounding never reaches it.
  double max_joint_speed = Ur5Model::course().max_joint_speed - kPlanJointSpeedMarginRadS;
  double max_joint_accel = 20.0;     // rad/s^2, base, shoulder and elbow (README: where it
                                     // comes from)
  double max_wrist_accel = 40.0;     // rad/s^2, the three wrist joints
  double max_tcp_speed = 1.5;        // m/s, the TCP's speed
  double max_tcp_accel = 8.0;        // m/s^2, each axis of the TCP
  double max_tcp_angular_speed = 6.0;  // rad/s of the tool's turning (the wrists' speeds bound
                                     // it too; this keeps a held block under a turn a second)
  double corner_blend_m = 0.15;      // where two arm segments meet at an angle, the corner is
                                     // rounded over legs of at most this much TCP travel (m) ...
  double corner_blend_rad = 0.8;    // ... and this much in any joint (rad); <= 0 m: sharp
  double finger_speed = kFingerSpeedMS * 0.95;  // m/s used for gripper steps
  double grip_settle_s = 0.12;      // still time after the fingers close on the block (s): the
                                     // pads must squeeze it (the simulation forms its grasp
                                     // after 0.1 s of two-pad contact) before the arm lifts
  double release_settle_s = 0.15;    // still time after the fingers open at the slot (s)
                                     // (none after the opening above the block: the descent
                                     // takes far longer than the fingers lag)
  double fine_step_m = 0.002;        // CLIK sample spacing along the path (m)
  double fine_step_rad = 0.01;       // CLIK sample spacing in orientation (rad)
  double out_max_joint_step = 0.05;  // output points at most this far apart in every joint (rad)
  double out_max_tcp_step_m = 0.02;  // ... and this far apart at the TCP (m)
  double out_max_dt_s = 0.1;         // ... and this far apart in time (s)
  double out_max_speed_change = 0.25;  // ... and a new point where any joint's speed has
                                     // changed by this much (rad/s) since the last one, so that
                                     // the points' finite differences keep the accelerations
  double grasp_min_above_table_m = 0.012;  // TCP never lower than table top + this at the grasp
  double release_above_slot_m = 0.005;     // block centre at slot centre z + this at the release
                                           // (the TCP there, for a block grasped at its centre)
  double track_tolerance_m = 0.004;        // tracking error that makes a pose "unreachable"
  double track_tolerance_rad = 0.03;
  // Bounds on any request's work: samples of one tracked segment (at fine_step_m, 10 m), and
  // wall time of a whole plan (a plan takes about 2 ms; its retries with more lean, tens).
  double max_segment_samples = 5000;
  double max_planning_s = 1.0;
  double limit_margin_rad = 0.3;     // the arc direction and the wrist turn are chosen so that the
                                     // predicted pan / wrist 3 stay this far inside their limits
  // Where the arm goes first, in joint space, when the tool cannot go straight up from the start
  // (a start far from tool-down): world.HOME_Q_RAD.
  Vector6d home_q = (Vector6d() << -0.32, -0.78, -2.56, -1.63, -1.57, 3.49).finished();
  ClikParams clik;
};

// The plan's segments, in order; kSegmentReportStep gives the report's step number of each.
enum class Segment : int {
  kUpToStd = 0, kToCircle, kCircle, kToBlock, kOpen, kDownToBlock, kClose, kUpFromBlock,
  kToCircle2, kCircle2, kToSlot, kDownToSlot, kRelease, kUpFromSlot, kCount
};
extern const char* const kSegmentNames[static_cast<int>(Segment::kCount)];
extern const int kSegmentReportStep[static_cast<int>(Segment::kCount)];

struct PickPlaceRequest {
  Vector6d q_start;                  // current arm joints (rad)
  Eigen::Vector2d fingers_start;     // current finger joints (m)
  Eigen::Vector3d block_position;    // block centre, base frame (m)
  double block_yaw;                  // angle of the block's local x about base z (rad)
  std::string block_class;           // class name, e.g. "X1-Y2-Z2"
  // Optional explicit place, instead of the class's slot (members last, with defaults, so that
  // {q, fingers, position, yaw, class} still means "to the slot"). Like the slot's, the release
  // holds the block centre release_above_slot_m (or release_above_m) above place_position
  // (world up = base -z).
  bool has_place = false;
  Eigen::Vector3d place_position = Eigen::Vector3d::Zero();  // block centre resting at the
                                     // place, base frame (m)
  double place_yaw = 0.0;            // the block's local x there about base z (rad), modulo the
                                     // class's yawSymmetryRad() (world yaw w: base yaw -w)
  // Optional, with a place: the TCP's yaw at the release (flange x about base z, rad, modulo
  // pi; the fingers close across it), one the place's yaw allows (place_yaw plus a multiple of
  // the footprint's symmetry). Where blocks stand beside the place (a structure), the opened
  // fingers must come down on the side clear of them; NaN: any the class allows.
  double place_tool_yaw = std::numeric_limits<double>::quiet_NaN();
  // Optional: how far above where it rests the block's centre is let go (m, world up), instead
  // of params.release_above_slot_m; 0 .. kMaxReleaseAboveM. A block set on hollow blocks is let
  // go just above them: dropped from the slot's 5 mm, its walls land fast enough to sink into
  // the lower block's 1.2 mm top plate in one physics step, and the contact pushes it sideways
  // (into its neighbours). NaN: params.release_above_slot_m.
  double release_above_m = std::numeric_limits<double>::quiet_NaN();
  // Optional: the most the pads may lean off upright at the grasp (rad, 0 ..
  // kMaxPadTiltLimitRad), with no fallback: a grasp that needs more is refused. A block squeezed
  // between leaning pads turns to them in the grasp (up to about 2 deg at the default
  // params.max_pad_tilt_rad) and is carried so tilted; a block to be set on the studs of other
  // blocks, with 1 mm of clearance around them, then lands on their tops. NaN:
  // params.max_pad_tilt_rad, and where no grasp keeps to it, one with leaning pads.
  double max_pad_tilt_rad = std::numeric_limits<double>::quiet_NaN();
};

// The highest max_pad_tilt_rad a request may ask (rad).
constexpr double kMaxPadTiltLimitRad = 0.1;

// The highest release_above_m a request may ask (m): above this a block falls too far to land
// where it was set.
constexpr double kMaxReleaseAboveM = 0.02;

// The planned path: N points of 8 joints (6 arm in rad, 2 fingers in m) with strictly increasing
// times, and for evaluation the desired TCP pose at every point (base frame).
struct JointPath {
  std::vector<std::string> joint_names;  // kArmJointNames, then kFingerJointNames
  Eigen::MatrixXd positions;             // N x 8
  Eigen::VectorXd times;                 // N, seconds from the start, times[0] = 0
  Eigen::MatrixXd desired_tcp;           // N x 7: position (m), quaternion (x, y, z, w)
  std::vector<int> segment;              // N, the Segment of each point
  double grasp_yaw = 0.0;                // chosen TCP yaw at the grasp (rad, base z)
  double release_yaw = 0.0;              // chosen TCP yaw at the release (rad, base z)
  double grasp_tilt = 0.0;               // lean of the tool from vertical at the grasp (rad)
};

// Base z (m) of the TCP while travelling: std_height_m + the tool length.
double tcpTravelZ(const PlannerParams& params);

// The 40 (circle_points) circle points at the TCP travel height, point k at angle 2 pi k / n from base x.
std::vector<Eigen::Vector3d> circlePoints(const PlannerParams& params);

// Index of the circle point nearest p (base frame; only x, y matter).
int nearestCirclePoint(const Eigen::Vector3d& p, const PlannerParams& params);

// Signed number of circle steps from index a to index b along the shorter direction
// (positive = counter-clockwise about base z), in [-n/2, n/2].
int shorterCircleSteps(int a, int b, int n);

// Plans the whole pick-and-place of one block. Throws std::invalid_argument for bad input
// (non-finite numbers, a non-finite place_position / place_yaw with has_place, unknown class)
// and PlanningError when the block or its slot (or place) cannot be reached within the joint
// limits and clear of the strip and the back wall.
JointPath planPickAndPlace(const Ur5Model& model, const PickPlaceRequest& request,
                           const PlannerParams& params = PlannerParams());

}  // namespace ur5
