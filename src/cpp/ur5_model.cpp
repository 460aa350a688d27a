#include "ur5_block_sorter/ur5_model.hpp"

#include <cmath>
#include <stdexcept>

namespace ur5 {

const std::array<const char*, 6> kArmJointNames = {
    "shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint",
    "wrist_1_joint",      "wrist_2_joint",       "wrist_3_joint"};

namespace {

// Joint limits of the course's UR5 (SPEC.md): pan +-6.14, lift [-pi, 0], elbow +-pi,
// wrists +-2 pi. Written with the rounded values of the course, 3.14 and 6.28.
void setCourseLimits(Ur5Model& m) {
  m.q_min << -6.14, -3.14, -3.14, -6.28, -6.28, -6.28;
  m.q_max << 6.14, 0.0, 3.14, 6.28, 6.28, 6.28;
  m.max_joint_speed = 3.14;
}

}  // namespace

Ur5Model Ur5Model::course() {
  Ur5Model m;
  m.name = "course";
  m.a << 0.0, -0.425, -0.3922, 0.0, 0.0, 0.0;
  m.d << 0.1625, 0.0, 0.0, 0.1333, 0.0997, 0.0996;
  m.alpha << M_PI / 2, 0.0, 0.0, M_PI / 2, -M_PI / 2, 0.0;
  setCourseLimits(m);
  return m;
}

Ur5Model Ur5Model::cb3() {
  Ur5Model m;
  m.name = "cb3";
  m.a << 0.0, -0.425, -0.39225, 0.0, 0.0, 0.0;
  m.d << 0.089159, 0.0, 0.0, 0.10915, 0.09465, 0.0823;
  m.alpha << M_PI / 2, 0.0, 0.0, M_PI / 2, -M_PI / 2, 0.0;
  setCourseLimits(m);
  return m;
}

Ur5Model Ur5Model::byName(const std::string& name) {
  if (name == "course") return course();
  if (name == "cb3") return cb3();
  throw std::invalid_argument("unknown UR5 parameter set '" + name +
                              "' (expected 'course' or 'cb3')");
}

bool Ur5Model::withinLimits(const Vector6d& q) const {
  return (q.array() >= q_min.array()).all() && (q.array() <= q_max.array()).all();
}

}  // namespace ur5
