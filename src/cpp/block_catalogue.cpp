#include "ur5_block_sorter/block_catalogue.hpp"

#include <sstream>
#include <stdexcept>

namespace ur5 {

Eigen::Vector3d BlockClassInfo::slotPositionWorld() const {
  return {(index + 0.5) / kNumBlockClasses, kSlotYM, kStripTopZM + heightM() / 2};
}

const std::vector<BlockClassInfo>& blockClasses() {
  static const std::vector<BlockClassInfo> classes = {
      {0, "X1-Y1-Z2", 1, 1, 2},           {1, "X1-Y2-Z1", 1, 2, 1},
      {2, "X1-Y2-Z2", 1, 2, 2},           {3, "X1-Y2-Z2-CHAMFER", 1, 2, 2},
      {4, "X1-Y2-Z2-TWINFILLET", 1, 2, 2}, {5, "X1-Y3-Z2", 1, 3, 2},
      {6, "X1-Y3-Z2-FILLET", 1, 3, 2},    {7, "X1-Y4-Z1", 1, 4, 1},
      {8, "X1-Y4-Z2", 1, 4, 2},           {9, "X2-Y2-Z2", 2, 2, 2},
      {10, "X2-Y2-Z2-FILLET", 2, 2, 2}};
  return classes;
}

const BlockClassInfo& blockClass(const std::string& name) {
  for (const auto& c : blockClasses()) {
    if (c.name == name) return c;
  }
  std::ostringstream msg;
  msg << "unknown block class '" << name << "'; known classes:";
  for (const auto& c : blockClasses()) msg << ' ' << c.name;
  throw std::invalid_argument(msg.str());
}

}  // namespace ur5
