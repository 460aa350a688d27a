#include "ur5_block_sorter/world_frames.hpp"

namespace ur5 {

Eigen::Matrix4d worldTBase() {
  // SPEC.md: the base hangs at (0.5, 0.35, 1.75), rotated by pi about world x (z down).
  Eigen::Matrix4d t;
  t << 1.0, 0.0, 0.0, 0.5,
       0.0, -1.0, 0.0, 0.35,
       0.0, 0.0, -1.0, 1.75,
       0.0, 0.0, 0.0, 1.0;
  return t;
}

Eigen::Matrix4d baseTWorld() {
  const Eigen::Matrix4d w = worldTBase();
  Eigen::Matrix4d inv = Eigen::Matrix4d::Identity();
  inv.block<3, 3>(0, 0) = w.block<3, 3>(0, 0).transpose();
  inv.block<3, 1>(0, 3) = -w.block<3, 3>(0, 0).transpose() * w.block<3, 1>(0, 3);
  return inv;
}

Eigen::Vector3d worldToBase(const Eigen::Vector3d& p_world) {
  return (baseTWorld() * p_world.homogeneous()).head<3>();
}

Eigen::Vector3d baseToWorld(const Eigen::Vector3d& p_base) {
  return (worldTBase() * p_base.homogeneous()).head<3>();
}

double worldZToBaseZ(double z_world) {
  const Eigen::Vector3d on_base_axis = baseToWorld(Eigen::Vector3d::Zero());
  return worldToBase(Eigen::Vector3d(on_base_axis.x(), on_base_axis.y(), z_world)).z();
}

}  // namespace ur5
