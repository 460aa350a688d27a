// The path the planner builds, at the fine step of the closed-loop kinematics: every sample's
// arm joints (rad), finger joints (m), desired TCP pose (UR5 base frame, m; z points down), time
// step from the previous sample (s) and Segment. The clearance checks (planner_clearance.hpp),
// the corner blends and the timing (planner_timing.hpp) read or rewrite it; the planner
// (planner.cpp) appends to it.
//
// Internal to the motion core, in src/cpp beside the sources rather than in include/: it is
// not part of the installed API (planner.hpp) and changes with the planner.
#pragma once

#include <cstddef>
#include <vector>

#include <Eigen/Core>

#include "ur5_block_sorter/planner.hpp"
#include "ur5_block_sorter/tool.hpp"
#include "ur5_block_sorter/types.hpp"

namespace ur5::detail {

struct FinePath {
  std::vector<Vector6d> q;
  std::vector<Eigen::Vector2d> fingers;
  std::vector<Pose> desired;
  std::vector<double> dt;  // time from the previous sample (s); dt[0] = 0
  std::vector<int> segment;

  void push(const Vector6d& qi, const Eigen::Vector2d& f, const Pose& d, double h, Segment s) {
    q.push_back(qi);
    fingers.push_back(f);
    desired.push_back(d);
    dt.push_back(h);
    segment.push_back(static_cast<int>(s));
  }

  // Drops the path back to its first n samples.
  void truncate(size_t n) {
    q.resize(n);
    fingers.resize(n);
    desired.resize(n);
    dt.resize(n);
    segment.resize(n);
  }

  size_t size() const { return q.size(); }
};

}  // namespace ur5::detail
