// Python bindings of the planner and the time-optimal timing (ur5_block_sorter.ur5_motion).
#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cmath>
#include <optional>
#include <sstream>
#include <stdexcept>

#include "ur5_block_sorter/planner.hpp"
#include "ur5_block_sorter/time_optimal.hpp"
#include "conversions.hpp"
#include "modules.hpp"

namespace py = pybind11;

namespace ur5_bindings {

void bindPlanner(py::module_& m) {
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
      .def_readwrite("max_pad_tilt_rad", &ur5::PlannerParams::max_pad_tilt_rad)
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
  m.attr("MAX_RELEASE_ABOVE_M") = ur5::kMaxReleaseAboveM;
  m.attr("MAX_PAD_TILT_LIMIT_RAD") = ur5::kMaxPadTiltLimitRad;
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
         const std::optional<double>& place_yaw_base,
         const std::optional<double>& place_tool_yaw_base,
         const std::optional<double>& release_above_m,
         const std::optional<double>& max_pad_tilt_rad) {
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
        if (place_tool_yaw_base) {
          if (!std::isfinite(*place_tool_yaw_base)) {
            throw std::invalid_argument("place_tool_yaw_base must be finite (or None)");
          }
          req.place_tool_yaw = *place_tool_yaw_base;
        }
        if (release_above_m) {
          if (!std::isfinite(*release_above_m)) {
            throw std::invalid_argument("release_above_m must be finite (or None)");
          }
          req.release_above_m = *release_above_m;   // its range is checked by the planner
        }
        if (max_pad_tilt_rad) {
          if (!std::isfinite(*max_pad_tilt_rad)) {
            throw std::invalid_argument("max_pad_tilt_rad must be finite (or None)");
          }
          req.max_pad_tilt_rad = *max_pad_tilt_rad;   // its range is checked by the planner
        }
        py::gil_scoped_release release;
        return ur5::planPickAndPlace(model, req, params);
      },
      py::arg("q_start"), py::arg("fingers_start"), py::arg("block_position_base"),
      py::arg("block_yaw_base"), py::arg("block_class"),
      py::arg("model") = ur5::Ur5Model::course(), py::arg("params") = ur5::PlannerParams(),
      py::arg("place_position_base") = py::none(), py::arg("place_yaw_base") = py::none(),
      py::arg("place_tool_yaw_base") = py::none(), py::arg("release_above_m") = py::none(),
      py::arg("max_pad_tilt_rad") = py::none(),
      "Plan the pick-and-place of one block (base frame). The block is released in its class's "
      "slot, or with place_position_base (block centre resting there, m) and place_yaw_base (its "
      "yaw about base z, rad, modulo the footprint's symmetry) at that place instead (both or "
      "neither). place_tool_yaw_base (with a place; rad about base z, modulo pi): the TCP's yaw "
      "at the release, the fingers closing across it, one the place's yaw allows. release_above_m "
      "(m, 0 .. MAX_RELEASE_ABOVE_M): how far above where it rests the block is let go, instead "
      "of params.release_above_slot_m. max_pad_tilt_rad (rad, 0 .. MAX_PAD_TILT_LIMIT_RAD): the "
      "most the pads may lean at the grasp, a grasp needing more refused, instead of "
      "params.max_pad_tilt_rad with leaning pads where no grasp keeps to it. Raises "
      "ValueError for bad input and PlanningError when the block or where it goes is "
      "unreachable.");

}

}  // namespace ur5_bindings
