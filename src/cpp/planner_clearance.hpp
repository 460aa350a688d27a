// The planner's clearances: how the tool leans where a vertical tool cannot reach (near the
// base axis) or would bring the gripper over the strip, how low the grasp may go above the top
// the block stands on, and the checks of a planned fine path against the strip and the back
// wall (the gripper's housing and pads, the forearm). Each is a function of what it is given:
// the robot model, the planner's parameters, the block, the fine path.
//
// Units and frames as in planner.hpp: metres, radians, the UR5 base frame (z points down, so a
// larger base z is lower) unless a name says world (the table frame, z up; world_frames.hpp).
//
// Internal to the motion core, in src/cpp beside the sources rather than in include/: these
// are the planner's workings, not its installed API (planner.hpp), and change with it.
#pragma once

#include <cstddef>
#include <limits>
#include <string>

#include <Eigen/Core>

#include "planner_fine_path.hpp"
#include "planner_route.hpp"
#include "ur5_block_sorter/block_catalogue.hpp"
#include "ur5_block_sorter/planner.hpp"
#include "ur5_block_sorter/ur5_model.hpp"

namespace ur5::detail {

// How the tool leans near the base axis (lean and leanLevel).
enum class LeanMode { kRadial, kLevelFingers };

// One way of leaning tried near the base axis: the mode and the distance (m) from the axis the
// wrist centre is to keep above the block. With less_lean_at_grasp that lean is the tool's
// above the block only: lower down it leans less, as much as keeps the pads on the block, at
// the grasp (the planner's pickAndPlace).
struct LeanChoice {
  LeanMode mode;
  double wrist_r;
  bool less_lean_at_grasp = false;
};

// The lean a TCP at p needs: none unless the wrist centre of a vertical tool would come closer
// than wrist_radius (m) to the base axis; then the tool tip leans towards the axis (about
// r x z) so that the wrist centre moves out to that radius, by at most max_tilt_rad.
Orient lean(const Eigen::Vector3d& p, double wrist_radius, const Ur5Model& model,
            const PlannerParams& params);

// The lean of `lean`, but about the line the fingers close along at TCP yaw `yaw`: the pads
// stay level. The wrist centre moves at right angles to the fingers, on whichever side points
// away from the axis, until it is wrist_radius from the axis (or the tilt reaches
// max_tilt_rad). Where the fingers point along the radius this needs more tilt for the same
// wrist radius than leaning towards the axis does.
Orient leanLevel(const Eigen::Vector3d& p, double wrist_radius, double yaw, const Ur5Model& model,
                 const PlannerParams& params);

// Strip leans, tried in this order until the gripper clears the strip: none (level 0); about
// flange y (the fingers stay level) by 0.2 and 0.35 rad; about base -x (the strip's edge) by
// 0.15, 0.3 and 0.45 rad. Each moves the flange towards base -y (world +y, away from the strip
// and the wall); with the near-axis lean of o it makes one rotation. PlanningError where the
// flange y lean would not move the housing off the strip, or the two together would lean more
// than max_tilt_rad.
constexpr int kStripLevels = 6;
Orient withStripLean(Orient o, int level, const PlannerParams& params);

// The first sample of `path` from `from` on where the gripper housing or a finger plate comes
// within gripper_clearance_m of the strip or the back wall; kNoHit where none does (and always
// with gripper_clearance_m < 0: the check switched off).
constexpr size_t kNoHit = std::numeric_limits<size_t>::max();
size_t gripperHit(const FinePath& path, size_t from, const Ur5Model& model,
                  const PlannerParams& params);

// True when sample k lies on the way down to, at or up from the release (the slot or the
// place): a gripper collision there is reported next to it, any other next to the block
// (travelling at STD_HEIGHT the gripper is far above the strip).
bool hitNearRelease(const FinePath& path, size_t k);

// True when, released at TCP yaw `yaw` (base frame), the fingers opened to `open` (m) would lie
// along the strip (world x) and come within 15 mm of the widest block (2 units) in the next
// slot, 1/11 m away. Only a square block can be released either way round; a 62 mm one opened
// along the strip leaves its pads 6 mm from a 62 mm neighbour, and e2e episodes saw such
// releases push the neighbour off its slot.
bool fingersReachNeighbourSlots(const BlockClassInfo& cls, double yaw, double open);

// True when a vertical tool at TCP yaw `yaw` above the block (centre block_position, base
// frame) would hold the gripper housing over the strip's front edge (of a square block's four
// grasps, those turned across it rank first).
bool housingOverStrip(const Eigen::Vector3d& block_position, double yaw,
                      const PlannerParams& params);

// Base y (m) of the farther of the elbow and wrist 1 (DH frames 2 and 3) towards the wall,
// which lies at larger base y: at q, and over the samples of `path` from `from` on (-inf for
// none).
double forearmMaxBaseY(const Ur5Model& model, const Vector6d& q);
double forearmMaxBaseY(const Ur5Model& model, const FinePath& path, size_t from);
// The sample of `path` from `from` on where the forearm comes nearest the wall (from itself
// for no later sample).
size_t forearmNearestWallSample(const Ur5Model& model, const FinePath& path, size_t from);

// Base y (m) of the back wall's front face.
double wallBaseY();

// True when a forearm reaching base y forearm_y keeps wall_clearance_m off the wall.
bool forearmClearsWall(double forearm_y, const PlannerParams& params);

// The planner's message for a forearm reaching base y forearm_y, the block at block_position;
// `where` says where along the path (e.g. "while setting it down at the place").
std::string wallMessage(double forearm_y, const Eigen::Vector3d& block_position, const std::string& where);

// True when the block (centre block_position, base frame) stands on the strip (its centre over
// the strip's footprint and above its top): a client picks a block knocked off its slot there
// to set it again.
bool blockOnStrip(const Eigen::Vector3d& block_position);

// Base z of the top the block stands on: the table's, or the strip's.
double surfaceBaseZ(const Eigen::Vector3d& block_position);

// How far the fingers' closing line (tool y) leans from level at orientation o (rad).
double padTiltRad(const Orient& o);

// The TCP's least height (m) over that top at the grasp: grasp_min_above_table_m, and on the
// strip as much as keeps the pads' lower ends gripper_clearance_m (and 0.5 mm) above it, as the
// gripper check asks of every sample.
double graspMinAboveSurfaceM(const Eigen::Vector3d& block_position, const PlannerParams& params);

// Lowest TCP (largest base z) at the grasp that keeps the lower finger pad, open to
// finger_open (m), 2 mm above the top the block stands on, for the grasp orientation o.
double graspZLimit(const Orient& o, double finger_open, const Eigen::Vector3d& block_position,
                   const PlannerParams& params);

}  // namespace ur5::detail
