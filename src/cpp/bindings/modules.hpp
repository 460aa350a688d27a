// The parts of the Python module ur5_block_sorter.ur5_motion, one per header of the core, called
// in this order by the module's init (bindings.cpp): a class is registered before a later part
// uses it as a default argument.
#pragma once

#include <pybind11/pybind11.h>

namespace ur5_bindings {

void bindKinematics(pybind11::module_& m);
void bindTool(pybind11::module_& m);
void bindQuaternion(pybind11::module_& m);
void bindDifferentialKinematics(pybind11::module_& m);
void bindBlockCatalogue(pybind11::module_& m);
void bindPlanner(pybind11::module_& m);

}  // namespace ur5_bindings
