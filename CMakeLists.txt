cmake_minimum_required(VERSION 3.16)
project(tabletop_segmentation)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()
add_compile_options(-Wall -Wextra)
find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

set(TABLETOP_CATKIN_DEPS
  roscpp nodelet nodelet_topic_tools pluginlib dynamic_reconfigure
  pcl_ros pcl_conversions pcl_msgs sensor_msgs geometry_msgs shape_msgs visualization_msgs std_msgs std_srvs
  actionlib actionlib_msgs
  message_generation message_runtime message_filters
  tf2 tf2_ros tf2_eigen tf2_sensor_msgs diagnostic_updater rosbag)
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
  LIBRARIES tabletop_core
  CATKIN_DEPENDS ${TABLETOP_RUN_DEPS}
)

# ---- core: ROS-free, links PCL and yaml-cpp only ----
add_library(tabletop_core
  src/core/params.cpp
  src/core/point_types.cpp
  src/core/voxel_grid.cpp
  src/core/crop_box.cpp
  src/core/normals.cpp
  src/core/parallel.cpp
  src/core/table_plane.cpp
  src/core/table_hull.cpp
  src/core/prism.cpp
  src/core/clusters.cpp
  src/core/refine.cpp
  src/core/objects.cpp
  src/core/pipeline.cpp
  src/core/primitives.cpp
  src/core/mesh.cpp
  src/core/tracker.cpp
)
target_include_directories(tabletop_core PUBLIC include ${PCL_INCLUDE_DIRS} ${EIGEN3_INCLUDE_DIR})
target_compile_definitions(tabletop_core PUBLIC ${PCL_DEFINITIONS})
target_link_libraries(tabletop_core PUBLIC ${PCL_LIBRARIES} yaml-cpp)

# TABLETOP_CORE_ONLY: build just the core and its unit tests (fast iteration on the algorithms).
option(TABLETOP_CORE_ONLY "Build only tabletop_core and its unit tests" OFF)
if(NOT TABLETOP_CORE_ONLY)
  include(cmake/scene.cmake OPTIONAL)
  include(cmake/tools.cmake OPTIONAL)
  include(cmake/nodelets.cmake OPTIONAL)
  include(cmake/frames.cmake OPTIONAL)
  include(cmake/planning_tests.cmake OPTIONAL)
  include(cmake/bench.cmake OPTIONAL)
endif()

if(CATKIN_ENABLE_TESTING)
  include(cmake/core_tests.cmake OPTIONAL)
endif()
