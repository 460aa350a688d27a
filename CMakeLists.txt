cmake_minimum_required(VERSION 3.16)
project(ur5_block_sorter LANGUAGES CXX)

if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

# catkin writes its Python package and its setup files under the prefix given when the build is
# configured, whatever `cmake --install --prefix` says later: such an install would be split
# between two prefixes and its commands would not find the package. Refused first, before any
# file is installed; choose the prefix at configure time (-DCMAKE_INSTALL_PREFIX=DIR).
install(CODE "
  get_filename_component(_ur5bs_asked \"\${CMAKE_INSTALL_PREFIX}\" ABSOLUTE)
  get_filename_component(_ur5bs_configured \"${CMAKE_INSTALL_PREFIX}\" ABSOLUTE)
  if(NOT _ur5bs_asked STREQUAL _ur5bs_configured)
    message(FATAL_ERROR \"ur5_block_sorter: this build was configured for the install prefix \${_ur5bs_configured}; \"
      \"an install to \${_ur5bs_asked} would put catkin's Python package and setup files under the first and the \"
      \"rest under the second. Configure for it instead: cmake -S . -B build -DCMAKE_INSTALL_PREFIX=\${_ur5bs_asked}, \"
      \"then cmake --build build and cmake --install build.\")
  endif()")

find_package(catkin REQUIRED COMPONENTS
  message_generation std_msgs geometry_msgs sensor_msgs trajectory_msgs)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)

catkin_python_setup()

add_message_files(FILES Path.msg BlockClasses.msg StripBlock.msg StripSlot.msg)
add_service_files(FILES GetBlocks.srv GetStrip.srv MovementHandler.srv MovementHandlerFrom.srv MovementHandlerTo.srv SimReset.srv SimGroundTruth.srv SimPushBlock.srv)
generate_messages(DEPENDENCIES std_msgs geometry_msgs sensor_msgs trajectory_msgs)

catkin_package(
  INCLUDE_DIRS include
  LIBRARIES ur5_motion_core
  CATKIN_DEPENDS message_runtime std_msgs geometry_msgs sensor_msgs trajectory_msgs)

# --- The motion core: Eigen only, no ROS, no Python. ---
add_library(ur5_motion_core STATIC
  src/cpp/ur5_model.cpp
  src/cpp/kinematics.cpp
  src/cpp/world_frames.cpp
  src/cpp/quaternion.cpp
  src/cpp/tool.cpp
  src/cpp/differential_kinematics.cpp
  src/cpp/block_catalogue.cpp
  src/cpp/planner.cpp
  src/cpp/planner_route.cpp
  src/cpp/planner_clearance.cpp
  src/cpp/planner_timing.cpp
  src/cpp/time_optimal.cpp)
target_include_directories(ur5_motion_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(ur5_motion_core PUBLIC Eigen3::Eigen)
target_compile_options(ur5_motion_core PRIVATE -Wall -Wextra)

# --- The Python module ur5_block_sorter.ur5_motion (pybind11), in the devel space. ---
execute_process(
  COMMAND ${PYTHON_EXECUTABLE} -m pybind11 --cmakedir
  OUTPUT_VARIABLE PYBIND11_CMAKE_DIR OUTPUT_STRIP_TRAILING_WHITESPACE
  RESULT_VARIABLE PYBIND11_FOUND_RC)
if(NOT PYBIND11_FOUND_RC EQUAL 0)
  message(FATAL_ERROR "pybind11 not importable by ${PYTHON_EXECUTABLE}: run scripts/setup")
endif()
find_package(pybind11 CONFIG REQUIRED PATHS ${PYBIND11_CMAKE_DIR} NO_DEFAULT_PATH)
pybind11_add_module(ur5_motion src/cpp/bindings.cpp
  src/cpp/bindings/conversions.cpp src/cpp/bindings/kinematics.cpp src/cpp/bindings/tool.cpp
  src/cpp/bindings/quaternion.cpp src/cpp/bindings/differential_kinematics.cpp
  src/cpp/bindings/block_catalogue.cpp src/cpp/bindings/planner.cpp)
target_include_directories(ur5_motion PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src/cpp)
target_link_libraries(ur5_motion PRIVATE ur5_motion_core)
set_target_properties(ur5_motion PROPERTIES
  LIBRARY_OUTPUT_DIRECTORY ${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_PYTHON_DESTINATION})

# --- Install space: the Python package (catkin_python_setup above), its C++ module, the
# nodes, the models and the launch file (ur5_block_sorter.paths finds them there). ---
install(TARGETS ur5_motion LIBRARY DESTINATION ${CATKIN_PACKAGE_PYTHON_DESTINATION})
# The nodes and the user's commands (rosrun ur5_block_sorter start_system ...); the developer's
# scripts (setup, test, dataset and training) stay in the source tree.
catkin_install_python(PROGRAMS
  scripts/sim_node scripts/vision_node scripts/movement_node scripts/client_node scripts/rosout_node
  scripts/start_system scripts/save_camera_view scripts/export_block_meshes
  DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
install(DIRECTORY models launch rviz DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})

# C++ unit tests of the motion core (Debian's libgtest-dev, which scripts/setup installs); run
# by scripts/test through ctest. No ROS and no Python in them, as in the core.
find_package(GTest REQUIRED)
enable_testing()
add_executable(ur5_motion_core_tests tests/cpp/test_kinematics.cpp tests/cpp/test_planner.cpp
  tests/cpp/test_planner_route.cpp tests/cpp/test_planner_clearance.cpp tests/cpp/test_planner_timing.cpp)
# src/cpp too: the planner's internal headers (planner_route.hpp ...) live beside its sources.
target_include_directories(ur5_motion_core_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src/cpp)
target_link_libraries(ur5_motion_core_tests PRIVATE ur5_motion_core GTest::gtest_main)
target_compile_options(ur5_motion_core_tests PRIVATE -Wall -Wextra)
add_test(NAME ur5_motion_core_tests COMMAND ur5_motion_core_tests)
