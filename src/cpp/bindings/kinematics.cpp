// Python bindings of the UR5 model, its direct kinematics and Jacobian, the world <-> base frames (ur5_block_sorter.ur5_motion).
#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cmath>
#include <optional>
#include <sstream>
#include <stdexcept>

#include "ur5_block_sorter/ur5_model.hpp"
#include "ur5_block_sorter/kinematics.hpp"
#include "ur5_block_sorter/world_frames.hpp"
#include "conversions.hpp"
#include "modules.hpp"

namespace py = pybind11;

namespace ur5_bindings {

void bindKinematics(py::module_& m) {
  py::class_<ur5::Ur5Model>(m, "Ur5Model", "UR5 standard-DH parameters and joint limits.")
      .def_static("course", &ur5::Ur5Model::course, "The course simulator's UR5 (default).")
      .def_static("cb3", &ur5::Ur5Model::cb3, "The Universal Robots CB3 UR5.")
      .def_static("by_name", &ur5::Ur5Model::byName, py::arg("name"),
                  "'course' or 'cb3'.")
      .def_readonly("name", &ur5::Ur5Model::name)
      .def_readonly("a", &ur5::Ur5Model::a, "DH a (m), 6")
      .def_readonly("d", &ur5::Ur5Model::d, "DH d (m), 6")
      .def_readonly("alpha", &ur5::Ur5Model::alpha, "DH alpha (rad), 6")
      .def_readonly("q_min", &ur5::Ur5Model::q_min, "lower joint limits (rad), 6")
      .def_readonly("q_max", &ur5::Ur5Model::q_max, "upper joint limits (rad), 6")
      .def_readonly("max_joint_speed", &ur5::Ur5Model::max_joint_speed, "rad/s")
      .def("within_limits",
           [](const ur5::Ur5Model& model, const Eigen::VectorXd& q) {
             return model.withinLimits(toJointVector(q));
           },
           py::arg("q"))
      .def("__repr__", [](const ur5::Ur5Model& model) {
        return "<Ur5Model '" + model.name + "'>";
      });

  m.attr("ARM_JOINT_NAMES") = py::cast(std::vector<std::string>(
      ur5::kArmJointNames.begin(), ur5::kArmJointNames.end()));

  m.def("dh_transform", &ur5::dhTransform, py::arg("theta"), py::arg("d"), py::arg("a"),
        py::arg("alpha"), "4x4 standard-DH link transform.");
  m.def(
      "direct_kinematics",
      [](const Eigen::VectorXd& q, const ur5::Ur5Model& model) {
        return ur5::directKinematics(model, toJointVector(q));
      },
      py::arg("q"), py::arg("model") = ur5::Ur5Model::course(),
      "4x4 homogeneous transform base -> tool flange (metres), q in radians.");
  m.def(
      "geometric_jacobian",
      [](const Eigen::VectorXd& q, const ur5::Ur5Model& model) {
        return ur5::geometricJacobian(model, toJointVector(q));
      },
      py::arg("q"), py::arg("model") = ur5::Ur5Model::course(),
      "6x6 geometric Jacobian of the flange, linear-velocity rows first, base frame.");


  m.def("world_T_base", &ur5::worldTBase, "4x4 transform world <- base.");
  m.def("base_T_world", &ur5::baseTWorld, "4x4 transform base <- world.");
  m.def(
      "world_to_base", [](const Eigen::VectorXd& p) { return ur5::worldToBase(toPoint(p)); },
      py::arg("p_world"), "A point (m) from the world frame to the base frame.");
  m.def(
      "base_to_world", [](const Eigen::VectorXd& p) { return ur5::baseToWorld(toPoint(p)); },
      py::arg("p_base"), "A point (m) from the base frame to the world frame.");
}

}  // namespace ur5_bindings
