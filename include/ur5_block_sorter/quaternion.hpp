// Unit-quaternion tools for orientation paths and orientation errors.
//
// Quaternions are Eigen::Quaterniond (w, x, y, z), unit norm, expressed in whatever frame the
// caller uses consistently (the planner uses the UR5 base frame). q and -q are the same rotation;
// every function here takes the shorter of the two ways.
#pragma once

#include <Eigen/Geometry>

namespace ur5 {

// Spherical linear interpolation: slerp(q0, q1, 0) = q0, slerp(q0, q1, 1) = q1 (as a rotation),
// constant angular velocity in between, along the shorter great arc (angle <= pi).
// s is unitless in [0, 1] (values outside extrapolate). Near-parallel inputs fall back to
// normalised linear interpolation.
Eigen::Quaterniond slerp(const Eigen::Quaterniond& q0, const Eigen::Quaterniond& q1, double s);

// Orientation error of the current orientation q_e with respect to the desired q_d, both from the
// same reference frame: the vector part of q_d * q_e^-1 (sign chosen so its scalar part is >= 0),
// in that reference frame. For a small error it is half the rotation vector that turns q_e into
// q_d; it is zero exactly when the two rotations coincide. (Siciliano et al., eq. 3.91.)
Eigen::Vector3d orientationError(const Eigen::Quaterniond& q_d, const Eigen::Quaterniond& q_e);

// Rotation vector (axis * angle, radians, angle in [0, pi]) of the rotation q.
Eigen::Vector3d rotationVector(const Eigen::Quaterniond& q);

// Angle (radians, in [0, pi]) of the rotation that turns q_a into q_b.
double angleBetween(const Eigen::Quaterniond& q_a, const Eigen::Quaterniond& q_b);

// The tool pointing down (flange z along base +z, i.e. world -z) with flange x at angle yaw
// (radians) about base z from base x: the rotation Rot_z(yaw) of the base frame.
Eigen::Quaterniond toolDownOrientation(double yaw_base_rad);

}  // namespace ur5
