// The UR5 as data: standard Denavit-Hartenberg parameters, joint limits and speed.
//
// The model is a plain struct passed explicitly to the kinematics functions; it owns
// no workspace. Units: metres, radians, radians per second.
#pragma once

#include <array>
#include <string>

#include "ur5_block_sorter/types.hpp"

namespace ur5 {

struct Ur5Model {
  std::string name;
  // Standard DH, joint i (0-based) maps frame i to frame i+1:
  //   T_i = Rot_z(theta_i) Trans_z(d_i) Trans_x(a_i) Rot_x(alpha_i), theta_i = q_i.
  Vector6d a;      // metres
  Vector6d d;      // metres
  Vector6d alpha;  // radians
  Vector6d q_min;  // radians
  Vector6d q_max;  // radians
  double max_joint_speed;  // rad/s, the same for every joint

  // The values of the course's simulator (the default of the whole system).
  static Ur5Model course();
  // The Universal Robots CB3 UR5 nominal parameters.
  static Ur5Model cb3();
  // By name: "course" or "cb3"; throws std::invalid_argument otherwise.
  static Ur5Model byName(const std::string& name);

  // True when every q_i lies in [q_min_i, q_max_i].
  bool withinLimits(const Vector6d& q) const;
};

// Names of the six arm joints, base to wrist, as the simulation and the paths use them.
extern const std::array<const char*, 6> kArmJointNames;

}  // namespace ur5
