// pybind11 module ur5_block_sorter.ur5_motion: converts numpy arrays and forwards to the
// Eigen core. Only size checks and conversions live here.
#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cmath>
#include <optional>
#include <sstream>
#include <stdexcept>

#include "ur5_block_sorter/block_catalogue.hpp"
#include "ur5_block_sorter/differential_kinematics.hpp"
#include "ur5_block_sorter/kinematics.hpp"
#include "ur5_block_sorter/planner.hpp"
#include "ur5_block_sorter/quaternion.hpp"
#include "ur5_block_sorter/time_optimal.hpp"
#include "ur5_block_sorter/tool.hpp"
#include "ur5_block_sorter/ur5_model.hpp"
#include "ur5_block_sorter/world_frames.hpp"

namespace py = pybind11;

namespace {

ur5::Vector6d toJointVector(const Eigen::VectorXd& q) {
  if (q.size() != 6) {
    std::ostringstream msg;
    msg << "expected 6 joint positions (rad), got " << q.size();
    throw std::invalid_argument(msg.str());
  }
  if (!q.allFinite()) throw std::invalid_argument("joint positions must be finite");
  return q;
}

Eigen::Vector3d toPoint(const Eigen::VectorXd& p) {
  if (p.size() != 3) {
    std::ostringstream msg;
    msg << "expected a 3-vector (m), got " << p.size() << " elements";
    throw std::invalid_argument(msg.str());
  }
  if (!p.allFinite()) throw std::invalid_argument("point coordinates must be finite");
  return p;
}

// (x, y, z, w) numpy <-> Eigen quaternion; a quaternion must have unit norm (1e-6).
Eigen::Quaterniond toQuaternion(const Eigen::VectorXd& c) {
  if (c.size() != 4) {
    std::ostringstream msg;
    msg << "expected a quaternion (x, y, z, w), got " << c.size() << " elements";
    throw std::invalid_argument(msg.str());
  }
  if (!c.allFinite()) throw std::invalid_argument("quaternion must be finite");
  if (std::abs(c.norm() - 1.0) > 1e-6) {
    std::ostringstream msg;
    msg << "quaternion must have unit norm, got norm " << c.norm();
    throw std::invalid_argument(msg.str());
  }
  return Eigen::Quaterniond(c(3), c(0), c(1), c(2));
}

Eigen::Vector4d fromQuaternion(const Eigen::Quaterniond& q) { return q.coeffs(); }

ur5::Matrix6d toMatrix6(const Eigen::MatrixXd& m) {
  if (m.rows() != 6 || m.cols() != 6) {
    std::ostringstream msg;
    msg << "expected a 6x6 matrix, got " << m.rows() << "x" << m.cols();
    throw std::invalid_argument(msg.str());
  }
  return m;
}

std::vector<ur5::Pose> toPoses(const Eigen::MatrixXd& positions, const Eigen::MatrixXd& quats) {
  if (positions.cols() != 3 || quats.cols() != 4 || positions.rows() != quats.rows()) {
    throw std::invalid_argument("expected positions N x 3 (m) and quaternions N x 4 (x, y, z, w)");
  }
  std::vector<ur5::Pose> poses;
  poses.reserve(positions.rows());
  for (Eigen::Index i = 0; i < positions.rows(); ++i) {
    poses.push_back({toPoint(positions.row(i).transpose()), toQuaternion(quats.row(i).transpose())});
  }
  return poses;
}

}  // namespace

PYBIND11_MODULE(ur5_motion, m) {
  m.doc() = "UR5 kinematics and motion planning (C++/Eigen core).";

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

  // ---- blocks ----
  m.attr("UNIT_XY_M") = ur5::kUnitXYM;
  m.attr("SIDE_GAP_M") = ur5::kSideGapM;
  m.attr("UNIT_Z_M") = ur5::kUnitZM;
  m.attr("HEIGHT_GAP_M") = ur5::kHeightGapM;
  m.attr("STUD_HEIGHT_M") = ur5::kStudHeightM;
  m.attr("STRIP_X_RANGE_M") = py::make_tuple(ur5::kStripXMinM, ur5::kStripXMaxM);
  m.attr("STRIP_Y_RANGE_M") = py::make_tuple(ur5::kStripYMinM, ur5::kStripYMaxM);
  m.attr("TABLE_TOP_Z_M") = ur5::kTableTopZM;
  m.attr("STRIP_TOP_Z_M") = ur5::kStripTopZM;
  m.attr("SLOT_Y_M") = ur5::kSlotYM;
  m.attr("BACK_WALL_Y_M") = ur5::kBackWallYM;
  m.attr("SLOT_YAW_RAD") = ur5::kSlotYawRad;
  m.def("block_classes", []() {
    py::list out;
    for (const auto& c : ur5::blockClasses()) {
      py::dict d;
      d["index"] = c.index;
      d["name"] = c.name;
      d["width_m"] = c.widthM();
      d["length_m"] = c.lengthM();
      d["height_m"] = c.heightM();
      d["yaw_symmetry_rad"] = c.yawSymmetryRad();
      d["slot_position_m"] = Eigen::Vector3d(c.slotPositionWorld());
      out.append(d);
    }
    return out;
  }, "The C++ core's table of the 11 block classes (list of dicts, metres).");

  // ---- the planner ----
  py::register_exception<ur5::PlanningError>(m, "PlanningError", PyExc_RuntimeError);
  py::class_<ur5::PlannerParams>(m, "PlannerParams", "Numbers of the section-3 planner.")
      .def(py::init<>())
      .def_readwrite("std_height_m", &ur5::PlannerParams::std_height_m)
      .def_readwrite("circle_radius_m", &ur5::PlannerParams::circle_radius_m)
      .def_readwrite("polar_route", &ur5::PlannerParams::polar_route)
      .def_readwrite("circle_points", &ur5::PlannerParams::circle_points)
      .def_readwrite("near_axis_wrist_radius_m", &ur5::PlannerParams::near_axis_wrist_radius_m)
      .def_readwrite("max_tilt_rad", &ur5::PlannerParams::max_tilt_rad)
      .def_readwrite("wall_clearance_m", &ur5::PlannerParams::wall_clearance_m)
      .def_readwrite("gripper_clearance_m", &ur5::PlannerParams::gripper_clearance_m)
      .def_readwrite("min_pad_overlap_m", &ur5::PlannerParams::min_pad_overlap_m)
      .def_readwrite("lean_turn_m", &ur5::PlannerParams::lean_turn_m)
      .def_readwrite("limit_margin_rad", &ur5::PlannerParams::limit_margin_rad)
      .def_readwrite("max_joint_speed", &ur5::PlannerParams::max_joint_speed)
      .def_readwrite("max_joint_accel", &ur5::PlannerParams::max_joint_accel)
      .def_readwrite("max_wrist_accel", &ur5::PlannerParams::max_wrist_accel)
      .def_readwrite("max_tcp_speed", &ur5::PlannerParams::max_tcp_speed)
      .def_readwrite("max_tcp_accel", &ur5::PlannerParams::max_tcp_accel)
      .def_readwrite("max_tcp_angular_speed", &ur5::PlannerParams::max_tcp_angular_speed)
      .def_readwrite("corner_blend_m", &ur5::PlannerParams::corner_blend_m)
      .def_readwrite("corner_blend_rad", &ur5::PlannerParams::corner_blend_rad)
      .def_readwrite("finger_speed", &ur5::PlannerParams::finger_speed)
      .def_readwrite("grip_settle_s", &ur5::PlannerParams::grip_settle_s)
      .def_readwrite("release_settle_s", &ur5::PlannerParams::release_settle_s)
      .def_readwrite("fine_step_m", &ur5::PlannerParams::fine_step_m)
      .def_readwrite("fine_step_rad", &ur5::PlannerParams::fine_step_rad)
      .def_readwrite("out_max_joint_step", &ur5::PlannerParams::out_max_joint_step)
      .def_readwrite("out_max_tcp_step_m", &ur5::PlannerParams::out_max_tcp_step_m)
      .def_readwrite("out_max_dt_s", &ur5::PlannerParams::out_max_dt_s)
      .def_readwrite("out_max_speed_change", &ur5::PlannerParams::out_max_speed_change)
      .def_readwrite("grasp_min_above_table_m", &ur5::PlannerParams::grasp_min_above_table_m)
      .def_readwrite("release_above_slot_m", &ur5::PlannerParams::release_above_slot_m)
      .def_readwrite("track_tolerance_m", &ur5::PlannerParams::track_tolerance_m)
      .def_readwrite("max_segment_samples", &ur5::PlannerParams::max_segment_samples)
      .def_readwrite("max_planning_s", &ur5::PlannerParams::max_planning_s)
      .def_readwrite("track_tolerance_rad", &ur5::PlannerParams::track_tolerance_rad)
      .def_readwrite("home_q", &ur5::PlannerParams::home_q)
      .def_readwrite("clik", &ur5::PlannerParams::clik);
  m.attr("SEGMENT_NAMES") = py::cast(std::vector<std::string>(
      ur5::kSegmentNames, ur5::kSegmentNames + static_cast<int>(ur5::Segment::kCount)));
  m.attr("SEGMENT_REPORT_STEPS") = py::cast(std::vector<int>(
      ur5::kSegmentReportStep, ur5::kSegmentReportStep + static_cast<int>(ur5::Segment::kCount)));
  m.def("circle_points",
        [](const ur5::PlannerParams& p) {
          const auto pts = ur5::circlePoints(p);
          Eigen::MatrixXd out(pts.size(), 3);
          for (size_t i = 0; i < pts.size(); ++i) out.row(i) = pts[i].transpose();
          return out;
        },
        py::arg("params") = ur5::PlannerParams(), "The circle points (n x 3, base frame, m).");
  m.def("nearest_circle_point",
        [](const Eigen::VectorXd& p, const ur5::PlannerParams& params) {
          return ur5::nearestCirclePoint(toPoint(p), params);
        },
        py::arg("p_base"), py::arg("params") = ur5::PlannerParams());
  m.def("shorter_circle_steps", &ur5::shorterCircleSteps, py::arg("a"), py::arg("b"),
        py::arg("n"), "Signed steps from circle point a to b the shorter way (+ = ccw).");

  m.def(
      "time_optimal_intervals",
      [](const Eigen::MatrixXd& samples, const Eigen::VectorXd& max_speed,
         const Eigen::VectorXd& max_accel, const std::vector<std::tuple<int, int, double>>& norm_speed) {
        ur5::TimingLimits limits{max_speed, max_accel, {}};
        for (const auto& [first, count, speed] : norm_speed) limits.norm_speed.push_back({first, count, speed});
        return ur5::timeOptimalIntervals(samples, limits);
      },
      py::arg("samples"), py::arg("max_speed"), py::arg("max_accel"),
      py::arg("norm_speed") = std::vector<std::tuple<int, int, double>>(),
      "Durations (s) of the N-1 intervals of the fastest rest-to-rest timing of a path sampled at "
      "N rows of k coordinates, within per-coordinate speed and acceleration limits and the norm "
      "speed limits (first, count, max speed) of groups of coordinates: time_optimal.hpp.");
  py::class_<ur5::JointPath>(m, "JointPath", "A planned path (see planner.hpp).")
      .def_readonly("joint_names", &ur5::JointPath::joint_names)
      .def_readonly("positions", &ur5::JointPath::positions, "N x 8 (rad x 6, m x 2)")
      .def_readonly("times", &ur5::JointPath::times, "N, seconds from the start")
      .def_readonly("desired_tcp", &ur5::JointPath::desired_tcp,
                    "N x 7 desired TCP (m, quaternion x y z w), base frame")
      .def_readonly("segment", &ur5::JointPath::segment, "N segment indices (SEGMENT_NAMES)")
      .def_readonly("grasp_yaw", &ur5::JointPath::grasp_yaw, "TCP yaw at the grasp (rad, base)")
      .def_readonly("release_yaw", &ur5::JointPath::release_yaw, "TCP yaw at the release")
      .def_readonly("grasp_tilt", &ur5::JointPath::grasp_tilt, "tool lean at the grasp (rad)");
  m.def(
      "plan_pick_and_place",
      [](const Eigen::VectorXd& q_start, const Eigen::VectorXd& fingers_start,
         const Eigen::VectorXd& block_position_base, double block_yaw_base,
         const std::string& block_class, const ur5::Ur5Model& model,
         const ur5::PlannerParams& params,
         const std::optional<Eigen::VectorXd>& place_position_base,
         const std::optional<double>& place_yaw_base) {
        if (fingers_start.size() != 2) {
          throw std::invalid_argument("expected 2 finger positions (m)");
        }
        ur5::PickPlaceRequest req{toJointVector(q_start), fingers_start,
                                  toPoint(block_position_base), block_yaw_base, block_class};
        if (place_position_base.has_value() != place_yaw_base.has_value()) {
          throw std::invalid_argument(
              "place_position_base and place_yaw_base go together: give both (release at that "
              "place) or neither (release in the class's slot)");
        }
        if (place_position_base) {
          if (place_position_base->size() != 3) {
            std::ostringstream msg;
            msg << "place_position_base: expected a 3-vector (m), got "
                << place_position_base->size() << " elements";
            throw std::invalid_argument(msg.str());
          }
          // finiteness is checked (naming the field) by the planner
          req.has_place = true;
          req.place_position = *place_position_base;
          req.place_yaw = *place_yaw_base;
        }
        py::gil_scoped_release release;
        return ur5::planPickAndPlace(model, req, params);
      },
      py::arg("q_start"), py::arg("fingers_start"), py::arg("block_position_base"),
      py::arg("block_yaw_base"), py::arg("block_class"),
      py::arg("model") = ur5::Ur5Model::course(), py::arg("params") = ur5::PlannerParams(),
      py::arg("place_position_base") = py::none(), py::arg("place_yaw_base") = py::none(),
      "Plan the pick-and-place of one block (base frame). The block is released in its class's "
      "slot, or with place_position_base (block centre resting there, m) and place_yaw_base (its "
      "yaw about base z, rad, modulo the footprint's symmetry) at that place instead (both or "
      "neither). Raises ValueError for bad input and PlanningError when the block or where it "
      "goes is unreachable.");

  m.def("world_T_base", &ur5::worldTBase, "4x4 transform world <- base.");
  m.def("base_T_world", &ur5::baseTWorld, "4x4 transform base <- world.");
  m.def(
      "world_to_base", [](const Eigen::VectorXd& p) { return ur5::worldToBase(toPoint(p)); },
      py::arg("p_world"), "A point (m) from the world frame to the base frame.");
  m.def(
      "base_to_world", [](const Eigen::VectorXd& p) { return ur5::baseToWorld(toPoint(p)); },
      py::arg("p_base"), "A point (m) from the base frame to the world frame.");
}
