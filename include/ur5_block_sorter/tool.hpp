// The gripper mounted on the flange: tool length and finger positions, defined here once (the
// Python module ur5_block_sorter.gripper reads them through the bindings).
//
// Tool frame = flange frame translated by kToolLengthM along flange z; its origin is the tool
// centre point (TCP), between the finger pads. Finger joint position = distance (m) of a pad's
// inner face from the tool axis; both fingers move together (left on flange +y, right on -y).
#pragma once

#include <Eigen/Geometry>

#include "ur5_block_sorter/types.hpp"
#include "ur5_block_sorter/ur5_model.hpp"

namespace ur5 {

constexpr double kToolLengthM = 0.13;      // flange origin -> TCP along flange z (m)
constexpr double kFingerMaxM = 0.06;       // fully open (m)
constexpr double kFingerSpeedMS = 0.2;     // finger travel speed limit (m/s)
constexpr double kPadHeightM = 0.02;       // pad extent along tool z, centred on the TCP (m)
constexpr double kPadWidthM = 0.02;        // pad extent along flange x (m)
constexpr double kPadThicknessM = 0.008;   // pad extent along flange y (m)
constexpr double kOpenMarginM = 0.015;     // each side: pad stand-off before closing (m)
constexpr double kSqueezeM = 0.003;        // each side: closure past the block face (m)
// The gripper housing of the simulation's robot model (ur5_block_sorter.sim.ur5_urdf): a box on
// the flange, centred on its axis, from the flange face to kHousingHeightM along flange z.
constexpr double kHousingSizeXM = 0.05;
constexpr double kHousingSizeYM = 2 * (kFingerMaxM + 0.008) + 0.01;
constexpr double kHousingHeightM = 0.03;
constexpr int kNumFingerJoints = 2;
extern const char* const kFingerJointNames[kNumFingerJoints];

// Finger joint position (m) wide enough to pass around a block block_width_m wide.
double fingerPositionOpen(double block_width_m);
// Finger joint position (m) that presses the pads on a block block_width_m wide.
double fingerPositionClosed(double block_width_m);

// A pose in the UR5 base frame: position (m) and unit quaternion.
struct Pose {
  Eigen::Vector3d position;
  Eigen::Quaterniond orientation;
};

// Pose of the TCP (flange + tool_length_m along flange z) in the base frame.
Pose toolPose(const Ur5Model& model, const Vector6d& q, double tool_length_m = kToolLengthM);

// 6x6 geometric Jacobian of the TCP, base frame, linear rows first: the flange Jacobian with the
// linear rows shifted by omega x (R_flange * [0, 0, tool_length_m]).
Matrix6d toolJacobian(const Ur5Model& model, const Vector6d& q,
                      double tool_length_m = kToolLengthM);

}  // namespace ur5
