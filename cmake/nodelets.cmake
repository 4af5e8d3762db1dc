# ---- nodelet suite: thin ROS glue over tabletop_core ----
# Heavy PCL conversion templates live in the support files (cloud_message, pointcloud2_decoder,
# final_outputs) only; each stage's .cpp calls the core's explicitly instantiated stages.
add_library(tabletop_nodelets
  # support: the cloud message and its decoder, subscription, frames, parameters, outputs
  src/nodelets/cloud_message.cpp
  src/nodelets/pointcloud2_check.cpp
  src/nodelets/pointcloud2_decoder.cpp
  src/nodelets/cloud_subscriber.cpp
  src/nodelets/tf_listener.cpp
  src/nodelets/transform_gate.cpp
  src/nodelets/viewpoint_source.cpp
  src/nodelets/stage_nodelet.cpp
  src/nodelets/step_params_ros.cpp
  src/nodelets/ros_conversions.cpp
  src/nodelets/final_outputs.cpp
  src/nodelets/planning_outputs.cpp
  src/nodelets/segment_service.cpp
  # the stages: the chain's Step nodelet, the composite, the fixed-stage nodelets
  src/nodelets/stages/step_nodelet.cpp
  src/nodelets/stages/composite.cpp
  src/nodelets/stages/voxel_grid.cpp
  src/nodelets/stages/crop_box.cpp
  src/nodelets/stages/normal_estimation.cpp
  src/nodelets/stages/table_plane.cpp
  src/nodelets/stages/table_hull.cpp
  src/nodelets/stages/polygonal_prism.cpp
  src/nodelets/stages/euclidean_clusters.cpp
  src/nodelets/sources/cloud_file_source.cpp
)
# The nodelet headers include roscpp's, so what links tabletop_nodelets in this build (the frames
# nodelets, the tests) needs roscpp's include path too; no other package links it through CMake.
#catkin_lint: ignore_once EXTERNAL_INTERFACE_PATH
target_include_directories(tabletop_nodelets PUBLIC include ${catkin_INCLUDE_DIRS})
target_link_libraries(tabletop_nodelets PUBLIC tabletop_core ${catkin_LIBRARIES})
# CloudFileSource's ~file: generated:SEED renders the scene generator's scene.
target_link_libraries(tabletop_nodelets PRIVATE tabletop_scene)
# An unresolved template instance must fail the build, not the manager at the first frame that needs it.
target_link_options(tabletop_nodelets PRIVATE -Wl,--no-undefined)
add_dependencies(tabletop_nodelets ${PROJECT_NAME}_generate_messages_cpp ${PROJECT_NAME}_gencfg)

# Every nodelet also runs as its own node (one small main, the nodelet type compiled in).
add_custom_target(tabletop_nodes)
set(TABLETOP_STANDALONE_TARGETS)
function(tabletop_add_standalone exe type)
  string(REPLACE "tabletop_" "" node_name ${exe})
  add_executable(${exe} src/nodelets/standalone_main.cpp)
  target_compile_definitions(${exe} PRIVATE TABLETOP_NODELET_TYPE="${type}" TABLETOP_NODELET_NAME="${node_name}")
  target_include_directories(${exe} PRIVATE ${catkin_INCLUDE_DIRS})
  target_link_libraries(${exe} ${catkin_LIBRARIES})
  set_target_properties(${exe} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_BIN_DESTINATION})
  add_dependencies(tabletop_nodes ${exe})
  set(TABLETOP_STANDALONE_TARGETS ${TABLETOP_STANDALONE_TARGETS} ${exe} PARENT_SCOPE)
endfunction()
tabletop_add_standalone(tabletop_voxel_grid ${PROJECT_NAME}/VoxelGrid)
tabletop_add_standalone(tabletop_crop_box ${PROJECT_NAME}/CropBox)
tabletop_add_standalone(tabletop_normal_estimation ${PROJECT_NAME}/NormalEstimation)
tabletop_add_standalone(tabletop_table_plane ${PROJECT_NAME}/TablePlane)
tabletop_add_standalone(tabletop_table_hull ${PROJECT_NAME}/TableHull)
tabletop_add_standalone(tabletop_polygonal_prism ${PROJECT_NAME}/PolygonalPrism)
tabletop_add_standalone(tabletop_euclidean_clusters ${PROJECT_NAME}/EuclideanClusters)
tabletop_add_standalone(tabletop_segmentation_node ${PROJECT_NAME}/TabletopSegmentation)
tabletop_add_standalone(tabletop_cloud_file_source ${PROJECT_NAME}/CloudFileSource)

# Loads a step list into a manager as a chain of Step nodelets (launch/tabletop.launch).
add_executable(tabletop_pipeline_loader src/nodelets/pipeline_loader_main.cpp)
target_link_libraries(tabletop_pipeline_loader tabletop_nodelets ${catkin_LIBRARIES})
set_target_properties(tabletop_pipeline_loader PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_BIN_DESTINATION})
add_dependencies(tabletop_nodes tabletop_pipeline_loader)

# A nodelet manager that unloads its nodelets (and so their bonds) before it ends (the file's comment).
add_executable(tabletop_manager src/nodelets/manager_main.cpp)
target_include_directories(tabletop_manager PRIVATE ${catkin_INCLUDE_DIRS})
target_link_libraries(tabletop_manager ${catkin_LIBRARIES})
set_target_properties(tabletop_manager PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_BIN_DESTINATION})
add_dependencies(tabletop_nodes tabletop_manager)

install(TARGETS tabletop_nodelets tabletop_pipeline_loader tabletop_manager ${TABLETOP_STANDALONE_TARGETS}
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
install(FILES nodelet_plugins.xml DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
install(DIRECTORY config launch rviz DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})

if(CATKIN_ENABLE_TESTING)
  find_package(rostest REQUIRED)
  # One rostest client binary; each .test file picks its cases with --gtest_filter.
  add_executable(test_nodelets EXCLUDE_FROM_ALL test/nodelets/test_nodelets.cpp)
  target_include_directories(test_nodelets PRIVATE ${GTEST_INCLUDE_DIRS} ${catkin_INCLUDE_DIRS} ${EIGEN3_INCLUDE_DIR})
  target_link_libraries(test_nodelets ${GTEST_LIBRARIES} ${catkin_LIBRARIES})
  add_dependencies(test_nodelets ${PROJECT_NAME}_generate_messages_cpp)
  if(TARGET tests)
    add_dependencies(tests test_nodelets tabletop_nodelets tabletop_nodes)
  endif()
  set(TABLETOP_ROSTEST_DEPS test_nodelets tabletop_nodelets tabletop_nodes ${PROJECT_NAME}_generate_messages)
  foreach(t chain_composite reconfigure zero_copy two_process bad_input lazy unload file_source sim_time_diagnostics)
    if(EXISTS "${PROJECT_SOURCE_DIR}/test/nodelets/${t}.test")
      add_rostest(test/nodelets/${t}.test DEPENDENCIES ${TABLETOP_ROSTEST_DEPS})
    endif()
  endforeach()

  # The composite's ~segment service and its ids / primitives / meshes / collision scene / label image.
  add_executable(test_planning_outputs EXCLUDE_FROM_ALL test/nodelets/test_planning_outputs.cpp)
  target_include_directories(test_planning_outputs PRIVATE ${GTEST_INCLUDE_DIRS} ${catkin_INCLUDE_DIRS} ${EIGEN3_INCLUDE_DIR})
  target_link_libraries(test_planning_outputs ${GTEST_LIBRARIES} ${catkin_LIBRARIES})
  add_dependencies(test_planning_outputs ${PROJECT_NAME}_generate_messages_cpp)
  set_target_properties(test_planning_outputs PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_BIN_DESTINATION})
  if(TARGET tests)
    add_dependencies(tests test_planning_outputs)
  endif()
  add_rostest(test/nodelets/segment_service.test DEPENDENCIES test_planning_outputs tabletop_nodelets ${PROJECT_NAME}_generate_messages)
  # The same client against the chain, primitives / track / mesh as steps: ~segment and ~find_objects on its last step.
  add_rostest(test/nodelets/segment_chain.test DEPENDENCIES test_planning_outputs tabletop_nodelets tabletop_pipeline_loader ${PROJECT_NAME}_generate_messages)

  # subscribeCloud() in one process (a master, no nodelet): both types handed over without a copy.
  add_rostest_gtest(test_cloud_subscriber test/nodelets/cloud_subscriber.test test/nodelets/test_cloud_subscriber.cpp)
  if(TARGET test_cloud_subscriber)
    target_link_libraries(test_cloud_subscriber tabletop_nodelets ${catkin_LIBRARIES})
    set_target_properties(test_cloud_subscriber PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_BIN_DESTINATION})
  endif()

  # The shipped step lists in the chain, the composite and the core: the same objects.
  add_rostest_gtest(test_pipelines test/nodelets/pipelines.test test/nodelets/test_pipelines.cpp)
  if(TARGET test_pipelines)
    target_include_directories(test_pipelines PRIVATE ${catkin_INCLUDE_DIRS})
    target_link_libraries(test_pipelines tabletop_core tabletop_scene ${catkin_LIBRARIES})
    add_dependencies(test_pipelines ${PROJECT_NAME}_generate_messages_cpp tabletop_nodelets tabletop_nodes)
    set_target_properties(test_pipelines PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_BIN_DESTINATION})
  endif()

  # No false clock jumps in SyncedInputs and TransformGate under several threads (a master, no nodelet).
  add_rostest_gtest(test_clock_jumps test/nodelets/clock_jumps.test test/nodelets/test_clock_jumps.cpp)
  if(TARGET test_clock_jumps)
    target_link_libraries(test_clock_jumps tabletop_nodelets ${catkin_LIBRARIES})
    set_target_properties(test_clock_jumps PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_BIN_DESTINATION})
  endif()

  # The frame on its way at a clock jump back keeps its transform (sim time driven by the test).
  add_rostest_gtest(test_tf_clock_jump test/nodelets/tf_clock_jump.test test/nodelets/test_tf_clock_jump.cpp)
  if(TARGET test_tf_clock_jump)
    target_link_libraries(test_tf_clock_jump tabletop_nodelets ${catkin_LIBRARIES})
    set_target_properties(test_tf_clock_jump PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_BIN_DESTINATION})
  endif()

  # YAML defaults == .cfg defaults/ranges == the core's parameterTable() (no ROS master needed).
  catkin_add_gtest(test_param_consistency test/nodelets/test_param_consistency.cpp)
  if(TARGET test_param_consistency)
    target_include_directories(test_param_consistency PRIVATE ${catkin_INCLUDE_DIRS})
    target_link_libraries(test_param_consistency tabletop_core ${catkin_LIBRARIES} yaml-cpp)
    target_compile_definitions(test_param_consistency PRIVATE TABLETOP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
    add_dependencies(test_param_consistency ${PROJECT_NAME}_gencfg)
  endif()

  # Offline checks of the message conversions (no master).
  catkin_add_gtest(test_cloud_message test/nodelets/test_cloud_message.cpp)
  if(TARGET test_cloud_message)
    target_link_libraries(test_cloud_message tabletop_nodelets gtest_main)
  endif()
endif()

# Fuzzers against the running pipelines (test/fuzz/): seeded malformed PointCloud2 streams
# (tabletop_fuzz_messages is the long run, scripts/fuzz_messages; fuzz_messages.test a short one)
# and random / extreme reconfigures of every server while frames flow (fuzz_params.test).
if(TARGET tabletop_scene)
  add_library(tabletop_message_fuzzer STATIC test/fuzz/cloud_mutator.cpp test/fuzz/message_fuzzer.cpp test/fuzz/param_fuzzer.cpp)
  # ROS's include paths are the users' own (each adds them PRIVATE), not this library's interface.
  target_include_directories(tabletop_message_fuzzer PUBLIC include PRIVATE ${catkin_INCLUDE_DIRS})
  target_link_libraries(tabletop_message_fuzzer PUBLIC tabletop_scene ${catkin_LIBRARIES} ${PCL_LIBRARIES})
  add_dependencies(tabletop_message_fuzzer ${PROJECT_NAME}_generate_messages_cpp)
  # The long message fuzz run, installed with its launch files (as tabletop_fuzz_files is) so that
  # a lab can fuzz the package it deployed: roslaunch tabletop_segmentation fuzz_messages.launch.
  add_executable(tabletop_fuzz_messages test/fuzz/fuzz_messages_main.cpp)
  target_include_directories(tabletop_fuzz_messages PRIVATE ${catkin_INCLUDE_DIRS})
  target_link_libraries(tabletop_fuzz_messages tabletop_message_fuzzer)
  set_target_properties(tabletop_fuzz_messages PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_BIN_DESTINATION})
  install(TARGETS tabletop_fuzz_messages RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
  install(FILES test/fuzz/fuzz_messages.launch test/fuzz/pipelines.launch
    DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION}/test/fuzz)
  if(CATKIN_ENABLE_TESTING)
    # The mutator alone (no master): stamps at ros::Time's edges, a seeded stream without an exception.
    catkin_add_gtest(test_cloud_mutator test/fuzz/test_cloud_mutator.cpp)
    if(TARGET test_cloud_mutator)
      target_include_directories(test_cloud_mutator PRIVATE ${catkin_INCLUDE_DIRS})
      target_link_libraries(test_cloud_mutator tabletop_message_fuzzer gtest_main)
    endif()
    add_rostest_gtest(test_fuzz_messages test/fuzz/fuzz_messages.test test/fuzz/test_fuzz_messages.cpp)
    if(TARGET test_fuzz_messages)
      target_include_directories(test_fuzz_messages PRIVATE ${catkin_INCLUDE_DIRS})
      target_link_libraries(test_fuzz_messages tabletop_message_fuzzer)
      add_dependencies(test_fuzz_messages tabletop_nodelets tabletop_nodes)
      set_target_properties(test_fuzz_messages PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_BIN_DESTINATION})
    endif()
    # Every frame that enters the chain answered or counted as dropped, under load (wall and sim time).
    add_rostest_gtest(test_counted_drops test/nodelets/counted_drops.test test/nodelets/test_counted_drops.cpp)
    if(TARGET test_counted_drops)
      target_link_libraries(test_counted_drops tabletop_message_fuzzer)
      add_dependencies(test_counted_drops tabletop_nodelets tabletop_nodes)
      set_target_properties(test_counted_drops PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_BIN_DESTINATION})
      add_rostest(test/nodelets/counted_drops_sim.test DEPENDENCIES test_counted_drops)
    endif()
    # Three start / stream / SIGINT cycles of the chain (scripts/shutdown_cycles; 100 is the long run).
    catkin_add_gtest(test_shutdown_cycles test/nodelets/test_shutdown_cycles.cpp)
    if(TARGET test_shutdown_cycles)
      target_compile_definitions(test_shutdown_cycles PRIVATE TABLETOP_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                 TABLETOP_BUILD_DIR="${CMAKE_BINARY_DIR}")
      target_link_libraries(test_shutdown_cycles gtest_main)
      add_dependencies(test_shutdown_cycles tabletop_nodelets tabletop_nodes tabletop_make_scene)
    endif()
    add_rostest_gtest(test_fuzz_params test/fuzz/fuzz_params.test test/fuzz/test_fuzz_params.cpp)
    if(TARGET test_fuzz_params)
      target_link_libraries(test_fuzz_params tabletop_message_fuzzer)
      add_dependencies(test_fuzz_params tabletop_nodelets tabletop_nodes)
      set_target_properties(test_fuzz_params PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_BIN_DESTINATION})
    endif()
  endif()
endif()
