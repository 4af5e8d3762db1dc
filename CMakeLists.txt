cmake_minimum_required(VERSION 3.16)
project(tabletop_segmentation)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()
add_compile_options(-Wall -Wextra)
# Installed binaries find our own libraries next to them (lib/ for the libraries and the nodelets,
# lib/<package>/ for the executables) without LD_LIBRARY_PATH; the build tree keeps CMake's own RPATH.
set(CMAKE_INSTALL_RPATH "$ORIGIN:$ORIGIN/..")
# scripts/ (setup, demo, test) and bench/ (run, trace, leakcheck) are run from the source tree by
# developers and CI; they are not part of the installed package.
#catkin_lint: ignore UNINSTALLED_SCRIPT
find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

set(TABLETOP_CATKIN_DEPS
  roscpp nodelet bondcpp nodelet_topic_tools pluginlib dynamic_reconfigure
  pcl_conversions pcl_msgs sensor_msgs geometry_msgs shape_msgs visualization_msgs std_msgs std_srvs
  actionlib actionlib_msgs
  message_generation message_runtime message_filters
  tf2 tf2_msgs tf2_ros tf2_eigen diagnostic_updater rosbag)
# message_runtime is run-only (package.xml exec_depend): catkin refuses it find_package()-ed.
set(TABLETOP_BUILD_DEPS ${TABLETOP_CATKIN_DEPS})
list(REMOVE_ITEM TABLETOP_BUILD_DEPS message_runtime)
find_package(catkin REQUIRED COMPONENTS ${TABLETOP_BUILD_DEPS})
find_package(PCL REQUIRED COMPONENTS common io kdtree search features filters sample_consensus segmentation surface)
find_package(yaml-cpp REQUIRED)
find_package(Eigen3 REQUIRED)

# ---- messages and dynamic_reconfigure (owned by the nodelet suite) ----
include(cmake/interfaces.cmake OPTIONAL)

# message_generation is a build-only dependency: catkin_package() refuses it as a run dependency.
set(TABLETOP_RUN_DEPS ${TABLETOP_CATKIN_DEPS})
list(REMOVE_ITEM TABLETOP_RUN_DEPS message_generation)
catkin_package(
  INCLUDE_DIRS include
  LIBRARIES tabletop_core tabletop_fusion
  CATKIN_DEPENDS ${TABLETOP_RUN_DEPS}
)

# Private headers (the core's internals, the nodelets' support code, the tools') are included by
# their path under src/ ("nodelets/stage_nodelet.h"); include/ holds the public API only.
include_directories(BEFORE ${PROJECT_SOURCE_DIR}/src)

# ---- core: ROS-free, links PCL and yaml-cpp only ----
add_library(tabletop_core
  src/core/params.cpp
  src/core/point_types.cpp
  src/core/voxel_grid.cpp
  src/core/crop_box.cpp
  src/core/normals.cpp
  src/core/parallel.cpp
  src/core/table_plane.cpp
  src/core/table_search.cpp
  src/core/surfaces.cpp
  src/core/table_hull.cpp
  src/core/prism.cpp
  src/core/clusters.cpp
  src/core/refine.cpp
  src/core/part_merge.cpp
  src/core/objects.cpp
  src/core/filters.cpp
  src/core/steps.cpp
  src/core/step_run.cpp
  src/core/pipeline.cpp
  src/core/primitives.cpp
  src/core/mesh.cpp
  src/core/tracker.cpp
)
# PCL's and Eigen's include paths come with their imported targets.
target_include_directories(tabletop_core PUBLIC include)
target_compile_definitions(tabletop_core PUBLIC ${PCL_DEFINITIONS})
target_link_libraries(tabletop_core PUBLIC ${PCL_LIBRARIES} Eigen3::Eigen yaml-cpp)

# TABLETOP_CORE_ONLY: build just the core and its unit tests (fast iteration on the algorithms).
option(TABLETOP_CORE_ONLY "Build only tabletop_core and its unit tests" OFF)
if(NOT TABLETOP_CORE_ONLY)
  include(cmake/scene.cmake OPTIONAL)
  include(cmake/tools.cmake OPTIONAL)
  include(cmake/nodelets.cmake OPTIONAL)
  include(cmake/frames.cmake OPTIONAL)
  include(cmake/planning_tests.cmake OPTIONAL)
  # The benchmarks are built only when asked (bench/run configures its own build with this ON).
  option(TABLETOP_BUILD_BENCH "Build the benchmarks in bench/" OFF)
  if(TABLETOP_BUILD_BENCH)
    # The benchmarks are development tools, never installed (catkin_lint would want them installed).
    #catkin_lint: skip
    include(cmake/bench.cmake OPTIONAL)
  endif()
endif()
include(cmake/install.cmake)

if(CATKIN_ENABLE_TESTING)
  include(cmake/core_tests.cmake OPTIONAL)
endif()
