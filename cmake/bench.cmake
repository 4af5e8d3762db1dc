# ---- benchmarks (bench/): built with the package, never run by the tests ----
# tabletop_bench_inproc: our core vs plain PCL in one process (ROS-free).
add_executable(tabletop_bench_inproc bench/src/bench_inproc.cpp)
target_link_libraries(tabletop_bench_inproc PRIVATE tabletop_tools tabletop_core ${PCL_LIBRARIES})

# tabletop_extras_cost: per-frame cost of primitives, ids and meshes after the pipeline (ROS-free).
add_executable(tabletop_extras_cost bench/src/extras_cost.cpp)
target_link_libraries(tabletop_extras_cost PRIVATE tabletop_tools tabletop_core)
set_target_properties(tabletop_extras_cost PROPERTIES
  RUNTIME_OUTPUT_DIRECTORY ${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_BIN_DESTINATION})

# tabletop_latency_probe: how late the machine wakes a thread that only sleeps 1 ms (bench/run --probe).
add_executable(tabletop_latency_probe bench/src/latency_probe.cpp)

# tabletop_host_check: the machine's memory bandwidth, memory latency and core speed right now, on
# work that is not ours (bench/run runs it before every system's round).
add_executable(tabletop_host_check bench/src/host_check.cpp)

# tabletop_bench_driver: a ROS node that feeds clouds to a nodelet manager and records result stamps.
if(TARGET tabletop_nodelets AND EXISTS ${PROJECT_SOURCE_DIR}/bench/src/bench_driver.cpp)
  add_executable(tabletop_bench_driver bench/src/bench_driver.cpp)
  target_include_directories(tabletop_bench_driver PRIVATE include ${catkin_INCLUDE_DIRS})
  target_link_libraries(tabletop_bench_driver PRIVATE tabletop_tools ${catkin_LIBRARIES})
  add_dependencies(tabletop_bench_driver ${PROJECT_NAME}_generate_messages_cpp)
  # tabletop_bench_feeder: the same driver as a nodelet in the manager measured (bench/run --feed manager,
  # bench/feeder_plugins.xml).
  add_library(tabletop_bench_feeder SHARED bench/src/feeder_nodelet.cpp)
  target_include_directories(tabletop_bench_feeder PRIVATE include ${catkin_INCLUDE_DIRS})
  target_link_libraries(tabletop_bench_feeder PRIVATE tabletop_tools ${catkin_LIBRARIES})
  add_dependencies(tabletop_bench_feeder ${PROJECT_NAME}_generate_messages_cpp)
  set_target_properties(tabletop_bench_feeder PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${CATKIN_DEVEL_PREFIX}/lib)
  set(TABLETOP_BENCH_TARGETS tabletop_bench_inproc tabletop_latency_probe tabletop_host_check tabletop_bench_driver)
else()
  set(TABLETOP_BENCH_TARGETS tabletop_bench_inproc tabletop_latency_probe tabletop_host_check)
endif()
set_target_properties(${TABLETOP_BENCH_TARGETS} PROPERTIES
  RUNTIME_OUTPUT_DIRECTORY ${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_BIN_DESTINATION})
add_custom_target(tabletop_bench DEPENDS ${TABLETOP_BENCH_TARGETS})
if(TARGET tabletop_bench_feeder)
  add_dependencies(tabletop_bench tabletop_bench_feeder)
endif()
