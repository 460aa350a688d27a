// Python bindings of the block classes (ur5_block_sorter.ur5_motion).
#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cmath>
#include <optional>
#include <sstream>
#include <stdexcept>

#include "ur5_block_sorter/block_catalogue.hpp"
#include "conversions.hpp"
#include "modules.hpp"

namespace py = pybind11;

namespace ur5_bindings {

void bindBlockCatalogue(py::module_& m) {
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

}

}  // namespace ur5_bindings
