// The fixed frames of the world (the course's table), the one place that defines them.
//
// World frame = table frame, z up, metres. The UR5 base hangs above the table with its
// z axis pointing down. Every node converts world <-> base through these functions.
#pragma once

#include <Eigen/Geometry>

namespace ur5 {

// 4x4 transform world <- base: p_world = worldTBase() * p_base.
Eigen::Matrix4d worldTBase();
// 4x4 transform base <- world, the exact inverse of worldTBase().
Eigen::Matrix4d baseTWorld();

Eigen::Vector3d worldToBase(const Eigen::Vector3d& p_world);
Eigen::Vector3d baseToWorld(const Eigen::Vector3d& p_base);

// Base z of a world height (m): the base's z axis is world -z, so it holds wherever x, y are.
double worldZToBaseZ(double z_world);

}  // namespace ur5
