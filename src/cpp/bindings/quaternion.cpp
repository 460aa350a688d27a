// Python bindings of quaternions, (x, y, z, w) (ur5_block_sorter.ur5_motion).
#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cmath>
#include <optional>
#include <sstream>
#include <stdexcept>

#include "ur5_block_sorter/quaternion.hpp"
#include "conversions.hpp"
#include "modules.hpp"

namespace py = pybind11;

namespace ur5_bindings {

void bindQuaternion(py::module_& m) {
  // ---- quaternions, (x, y, z, w) ----
  m.def(
      "slerp",
      [](const Eigen::VectorXd& q0, const Eigen::VectorXd& q1, double s) {
        return fromQuaternion(ur5::slerp(toQuaternion(q0), toQuaternion(q1), s));
      },
      py::arg("q0"), py::arg("q1"), py::arg("s"),
      "Spherical linear interpolation of unit quaternions (x, y, z, w), shorter arc.");
  m.def(
      "orientation_error",
      [](const Eigen::VectorXd& q_d, const Eigen::VectorXd& q_e) {
        return Eigen::Vector3d(ur5::orientationError(toQuaternion(q_d), toQuaternion(q_e)));
      },
      py::arg("q_desired"), py::arg("q_current"),
      "Vector part of q_d * q_e^-1 (scalar part >= 0): the quaternion orientation error.");
  m.def(
      "tool_down_orientation",
      [](double yaw) { return fromQuaternion(ur5::toolDownOrientation(yaw)); }, py::arg("yaw"),
      "Quaternion (x, y, z, w), base frame, of the tool pointing down with flange x at yaw.");

}

}  // namespace ur5_bindings
