// Python bindings of the tool and gripper (the numbers of ur5_block_sorter.gripper) (ur5_block_sorter.ur5_motion).
#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cmath>
#include <optional>
#include <sstream>
#include <stdexcept>

#include "ur5_block_sorter/tool.hpp"
#include "conversions.hpp"
#include "modules.hpp"

namespace py = pybind11;

namespace ur5_bindings {

void bindTool(py::module_& m) {
  // ---- tool and gripper (the numbers of ur5_block_sorter.gripper) ----
  m.attr("TOOL_LENGTH_M") = ur5::kToolLengthM;
  m.attr("FINGER_MAX_M") = ur5::kFingerMaxM;
  m.attr("FINGER_SPEED_M_S") = ur5::kFingerSpeedMS;
  m.attr("OPEN_MARGIN_M") = ur5::kOpenMarginM;
  m.attr("SQUEEZE_M") = ur5::kSqueezeM;
  m.attr("PAD_HEIGHT_M") = ur5::kPadHeightM;
  m.attr("PAD_WIDTH_M") = ur5::kPadWidthM;
  m.attr("PAD_THICKNESS_M") = ur5::kPadThicknessM;
  m.attr("HOUSING_SIZE_XY_M") = py::make_tuple(ur5::kHousingSizeXM, ur5::kHousingSizeYM);
  m.attr("HOUSING_HEIGHT_M") = ur5::kHousingHeightM;
  m.attr("FINGER_JOINT_NAMES") = py::cast(std::vector<std::string>(
      ur5::kFingerJointNames, ur5::kFingerJointNames + ur5::kNumFingerJoints));
  m.def("finger_position_open", &ur5::fingerPositionOpen, py::arg("block_width_m"),
        "Finger joint position (m) that passes around a block this wide (m).");
  m.def("finger_position_closed", &ur5::fingerPositionClosed, py::arg("block_width_m"),
        "Finger joint position (m) that presses the pads on a block this wide (m).");
  m.def(
      "tool_pose",
      [](const Eigen::VectorXd& q, const ur5::Ur5Model& model, double tool_length_m) {
        const ur5::Pose p = ur5::toolPose(model, toJointVector(q), tool_length_m);
        return py::make_tuple(Eigen::Vector3d(p.position), fromQuaternion(p.orientation));
      },
      py::arg("q"), py::arg("model") = ur5::Ur5Model::course(),
      py::arg("tool_length_m") = ur5::kToolLengthM,
      "(position (m), quaternion (x, y, z, w)) of the TCP in the base frame.");
  m.def(
      "tool_jacobian",
      [](const Eigen::VectorXd& q, const ur5::Ur5Model& model, double tool_length_m) {
        return ur5::toolJacobian(model, toJointVector(q), tool_length_m);
      },
      py::arg("q"), py::arg("model") = ur5::Ur5Model::course(),
      py::arg("tool_length_m") = ur5::kToolLengthM,
      "6x6 geometric Jacobian of the TCP, linear rows first, base frame.");

}

}  // namespace ur5_bindings
