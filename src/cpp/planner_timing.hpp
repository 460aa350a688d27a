// The planner's last steps on a fine path that reaches everything: the corners between arm
// segments rounded in joint space, each run of arm motion between two gripper steps timed
// time-optimally from rest to rest (time_optimal.hpp), and the points kept for output.
//
// Units and frames as in planner.hpp: metres, radians, seconds; the UR5 base frame (z points
// down) for the TCP.
//
// Internal to the motion core, in src/cpp beside the sources rather than in include/: these
// are the planner's workings, not its installed API (planner.hpp), and change with it.
#pragma once

#include <cstddef>
#include <vector>

#include "planner_fine_path.hpp"
#include "ur5_block_sorter/planner.hpp"
#include "ur5_block_sorter/ur5_model.hpp"

namespace ur5::detail {

// True for the segments in which only the fingers move (open, close, release): they are timed
// as they are made, and the arm stands still through them.
bool isGripperSegment(int s);

// Rounds the corners where one arm segment meets the next (from sample `from` on): around
// each corner sample c, the k samples on either side are replaced by a cubic curve in joint
// space from q[c - k] to q[c + k], tangent to both segments there, so that the timing
// need not stop there (a sharp corner needs the speed to fall to almost nothing). The legs are
// at most corner_blend_m long at the TCP (corner_blend_rad in any joint) and half of either
// segment, so that a vertical move keeps its lower half straight. The desired poses there
// become those the blended joints reach; the path's checks run on the blended path. Nothing
// changes with corner_blend_m <= 0.
void blendCorners(FinePath& path, size_t from, const Ur5Model& model,
                  const PlannerParams& params);

// Samples from corner c in direction dir (+1 / -1) until the TCP has moved corner_blend_m or
// a joint corner_blend_rad, at most max_k.
size_t legSamples(const FinePath& path, size_t c, int dir, size_t max_k,
                  const PlannerParams& params);

// Times the arm's motions (the gripper's steps are timed as they are made): each run of
// samples between two gripper steps, or the path's ends, is one time-optimal profile from
// rest to rest, written into path.dt. The segment changes inside a run (the circle's ends, the
// corner at the top of a vertical move) are passed without stopping, as fast as the
// acceleration limits allow through the bend.
void timeArmRuns(FinePath& path, const PlannerParams& params);

// Interval durations (s) of samples [first, last]: the 6 joints within max_joint_speed and
// max_joint_accel (base, shoulder, elbow) / max_wrist_accel (the wrists), each TCP axis within
// max_tcp_accel, the TCP's speed within max_tcp_speed and the tool's turning (its accumulated
// rotation angle as a coordinate) within max_tcp_angular_speed (time_optimal.hpp).
std::vector<double> timeRun(const FinePath& path, size_t first, size_t last,
                            const PlannerParams& params);

// The timed fine path sampled for output: consecutive points at most out_max_joint_step,
// out_max_tcp_step_m and out_max_dt_s apart, a point wherever a joint's speed has changed by
// out_max_speed_change, and every segment's last sample. The JointPath's grasp_yaw,
// release_yaw and grasp_tilt are left 0: the planner knows them.
JointPath sampleForOutput(const FinePath& path, const PlannerParams& params);

}  // namespace ur5::detail
