// Python bindings of the differential kinematics (CLIK) (ur5_block_sorter.ur5_motion).
#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cmath>
#include <optional>
#include <sstream>
#include <stdexcept>

#include "ur5_block_sorter/differential_kinematics.hpp"
#include "conversions.hpp"
#include "modules.hpp"

namespace py = pybind11;

namespace ur5_bindings {

void bindDifferentialKinematics(py::module_& m) {
  // ---- differential kinematics ----
  py::class_<ur5::DampingParams>(m, "DampingParams", "Nakamura's variable damping.")
      .def(py::init<>())
      .def_readwrite("lambda0", &ur5::DampingParams::lambda0)
      .def_readwrite("w_threshold", &ur5::DampingParams::w_threshold);
  py::class_<ur5::JointLimitTaskParams>(m, "JointLimitTaskParams")
      .def(py::init<>())
      .def_readwrite("k0", &ur5::JointLimitTaskParams::k0)
      .def_readwrite("q_bar", &ur5::JointLimitTaskParams::q_bar)
      .def_readwrite("q_range", &ur5::JointLimitTaskParams::q_range)
      .def_readwrite("enabled", &ur5::JointLimitTaskParams::enabled);
  py::class_<ur5::ClikParams>(m, "ClikParams", "Gains (1/s), step (s) and tool of the CLIK.")
      .def(py::init<>())
      .def_readwrite("kp", &ur5::ClikParams::kp)
      .def_readwrite("ko", &ur5::ClikParams::ko)
      .def_readwrite("dt", &ur5::ClikParams::dt)
      .def_readwrite("max_joint_step", &ur5::ClikParams::max_joint_step)
      .def_readwrite("tool_length_m", &ur5::ClikParams::tool_length_m)
      .def_readwrite("damping", &ur5::ClikParams::damping)
      .def_readwrite("joint_limit_task", &ur5::ClikParams::joint_limit_task);
  m.def("manipulability",
        [](const Eigen::MatrixXd& j) { return ur5::manipulability(toMatrix6(j)); },
        py::arg("jacobian"), "w = sqrt(det(J J^T)).");
  m.def("nakamura_damping", &ur5::nakamuraDamping, py::arg("w"), py::arg("params"),
        "lambda0 (1 - w / w_t)^2 for w < w_t, else 0.");
  m.def("damped_pseudo_inverse",
        [](const Eigen::MatrixXd& j, double lambda) {
          return ur5::dampedPseudoInverse(toMatrix6(j), lambda);
        },
        py::arg("jacobian"), py::arg("damping"), "J^T (J J^T + lambda I)^-1.");
  m.def("null_space_projector",
        [](const Eigen::MatrixXd& j, double rel_tol) {
          return ur5::nullSpaceProjector(toMatrix6(j), rel_tol);
        },
        py::arg("jacobian"), py::arg("rel_tol") = 1e-6, "I - J+ J (Moore-Penrose).");
  m.def("joint_limit_task_velocity",
        [](const Eigen::VectorXd& q, const ur5::JointLimitTaskParams& p) {
          return ur5::Vector6d(ur5::jointLimitTaskVelocity(toJointVector(q), p));
        },
        py::arg("q"), py::arg("params") = ur5::JointLimitTaskParams(),
        "The secondary task's joint velocity -k0 dw/dq (rad/s).");
  m.def(
      "clik_velocity",
      [](const Eigen::VectorXd& q, const Eigen::VectorXd& p_d, const Eigen::VectorXd& quat_d,
         const Eigen::VectorXd& twist_d, const ur5::ClikParams& params,
         const ur5::Ur5Model& model) {
        if (twist_d.size() != 6) throw std::invalid_argument("expected a 6-vector twist");
        const ur5::ClikStep s = ur5::clikVelocity(
            model, toJointVector(q), {toPoint(p_d), toQuaternion(quat_d)}, twist_d, params);
        py::dict d;
        d["q_dot"] = ur5::Vector6d(s.q_dot);
        d["pos_error"] = Eigen::Vector3d(s.pos_error);
        d["rot_error"] = Eigen::Vector3d(s.rot_error);
        d["manipulability"] = s.manipulability;
        d["damping"] = s.damping;
        return d;
      },
      py::arg("q"), py::arg("position"), py::arg("quaternion"), py::arg("twist"),
      py::arg("params") = ur5::ClikParams(), py::arg("model") = ur5::Ur5Model::course(),
      "One evaluation of the CLIK law (base frame; twist: m/s then rad/s).");
  m.def(
      "track_path",
      [](const Eigen::VectorXd& q_start, const Eigen::MatrixXd& positions,
         const Eigen::MatrixXd& quats, const ur5::ClikParams& params,
         const ur5::Ur5Model& model) {
        const ur5::TrackResult r =
            ur5::trackPath(model, toJointVector(q_start), toPoses(positions, quats), params);
        Eigen::MatrixXd q(r.q.size(), 6);
        for (size_t i = 0; i < r.q.size(); ++i) q.row(i) = r.q[i].transpose();
        py::dict d;
        d["q"] = q;
        d["max_pos_error_m"] = r.max_pos_error_m;
        d["max_rot_error_rad"] = r.max_rot_error_rad;
        d["final_pos_error_m"] = r.final_pos_error_m;
        d["final_rot_error_rad"] = r.final_rot_error_rad;
        d["min_manipulability"] = r.min_manipulability;
        return d;
      },
      py::arg("q_start"), py::arg("positions"), py::arg("quaternions"),
      py::arg("params") = ur5::ClikParams(), py::arg("model") = ur5::Ur5Model::course(),
      "Track TCP samples (N x 3 m, N x 4 (x, y, z, w), base frame, one per params.dt) in closed "
      "loop; returns q (N x 6) and the tracking errors.");

}

}  // namespace ur5_bindings
