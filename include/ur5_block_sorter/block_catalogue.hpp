// The 11 block classes and the numbers of the scene the planner needs: their one definition.
// The Python modules ur5_block_sorter.block_classes and ur5_block_sorter.world read them
// through the bindings (ur5_motion.UNIT_XY_M, TABLE_TOP_Z_M, block_classes(), ...).
//
// World frame = table frame, z up, metres. Block frame: origin at the body centre, local x along
// the long side, local y along the short side (the block's width), z up.
#pragma once

#include <algorithm>

#include <string>
#include <vector>

#include <Eigen/Core>

namespace ur5 {

// The course's blocks: a side of n units is n * kUnitXYM - kSideGapM, a body of n units
// n * kUnitZM - kHeightGapM; studs (not part of the body height) stand kStudHeightM on top.
constexpr double kUnitXYM = 0.032;        // footprint pitch (m)
constexpr double kSideGapM = 0.001;       // what a side lacks of whole pitches (m)
constexpr double kUnitZM = 0.019;         // height pitch (m)
constexpr double kHeightGapM = 0.0005;    // what a body lacks of whole pitches (m)
constexpr double kStudHeightM = 0.0195;   // stud height above the body (m)
constexpr double kTableTopZM = 0.87;      // world z of the table top
constexpr double kStripTopZM = 1.025;     // world z of the elevated strip's top
constexpr double kStripXMinM = 0.0, kStripXMaxM = 1.0;    // strip footprint, world x
constexpr double kStripYMinM = 0.005, kStripYMaxM = 0.155;  // strip footprint, world y
constexpr double kSlotYM = 0.075;         // world y of every slot centre
constexpr double kBackWallYM = -0.02;     // world y of the back wall's front face
constexpr double kSlotYawRad = M_PI / 2;  // slot yaw: long side along world y
constexpr int kNumBlockClasses = 11;

struct BlockClassInfo {
  int index;         // 0-based, the slot number
  std::string name;  // e.g. "X1-Y2-Z2-CHAMFER"
  int nx, ny, nz;    // footprint units (short side, long side), height units
  double widthM() const { return nx * kUnitXYM - kSideGapM; }    // short side (m)
  double lengthM() const { return ny * kUnitXYM - kSideGapM; }   // long side (m)
  double heightM() const { return nz * kUnitZM - kHeightGapM; }  // body height without studs (m)
  // The footprint looks the same after this turn about z: pi/2 for squares, pi otherwise.
  double yawSymmetryRad() const { return nx == ny ? M_PI / 2 : M_PI; }
  // True for a CHAMFER, FILLET or TWINFILLET top (a name of four parts).
  bool slopedTop() const { return std::count(name.begin(), name.end(), '-') == 3; }
  // The grasp may turn by this and still close on faces of the same kind: the footprint's
  // symmetry, except for a square with a sloped top (X2-Y2-Z2-FILLET), which is grasped across
  // its slope (vision gives its yaw along the slope): closing along it, one pad would meet only
  // the low end's 9.5 mm face and push the block through the grasp.
  double graspSymmetryRad() const { return nx == ny && !slopedTop() ? M_PI / 2 : M_PI; }
  // World position (m) of the body centre standing in its slot on the strip.
  Eigen::Vector3d slotPositionWorld() const;
};

// The 11 classes in slot order.
const std::vector<BlockClassInfo>& blockClasses();

// The class called `name`; throws std::invalid_argument naming the known classes otherwise.
const BlockClassInfo& blockClass(const std::string& name);

}  // namespace ur5
