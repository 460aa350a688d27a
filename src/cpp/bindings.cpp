// pybind11 module ur5_block_sorter.ur5_motion: converts numpy arrays and forwards to the Eigen
// core. Only size checks and conversions live in the bindings (src/cpp/bindings/, one file per
// header of the core).
#include <pybind11/pybind11.h>

#include "bindings/modules.hpp"

PYBIND11_MODULE(ur5_motion, m) {
  m.doc() = "UR5 kinematics and motion planning (C++/Eigen core).";
  ur5_bindings::bindKinematics(m);
  ur5_bindings::bindTool(m);
  ur5_bindings::bindQuaternion(m);
  ur5_bindings::bindDifferentialKinematics(m);
  ur5_bindings::bindBlockCatalogue(m);
  ur5_bindings::bindPlanner(m);
}
