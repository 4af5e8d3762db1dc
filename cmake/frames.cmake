# ---- frames: tf2 target frames, multi-view fusion, rosbag replay (owned by the frames area) ----

# ROS-free voxel-merged fusion of views already in one frame.
add_library(tabletop_fusion src/core/fusion.cpp)
target_include_directories(tabletop_fusion PUBLIC ${PROJECT_SOURCE_DIR}/include)
target_compile_definitions(tabletop_fusion PUBLIC ${PCL_DEFINITIONS})
target_link_libraries(tabletop_fusion PUBLIC ${PCL_COMMON_LIBRARIES})

if(TARGET tabletop_nodelets)
  # The CloudTransformer and CloudAccumulator nodelets (frames_plugins.xml); TransformGate is in
  # tabletop_nodelets (every stage has a ~target_frame).
  set(_tabletop_frames_sources src/nodelets/sources/cloud_transformer.cpp src/nodelets/sources/cloud_accumulator.cpp)
  add_library(tabletop_frames_nodelets ${_tabletop_frames_sources})
  target_link_libraries(tabletop_frames_nodelets PUBLIC tabletop_nodelets tabletop_fusion ${catkin_LIBRARIES})
  add_dependencies(tabletop_frames_nodelets ${PROJECT_NAME}_generate_messages_cpp)
  install(TARGETS tabletop_frames_nodelets
    ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
    LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION})
  install(FILES frames_plugins.xml DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
endif()

# Bag writer (generated scenes or a PCD folder; /tf, /tf_static, the cloud topic).
if(TARGET tabletop_scene)
  add_executable(tabletop_make_bag src/tools/make_bag_main.cpp)
  target_include_directories(tabletop_make_bag PRIVATE ${catkin_INCLUDE_DIRS})
  target_link_libraries(tabletop_make_bag tabletop_scene ${PCL_IO_LIBRARIES} ${catkin_LIBRARIES})
  set_target_properties(tabletop_make_bag PROPERTIES
    RUNTIME_OUTPUT_DIRECTORY ${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_BIN_DESTINATION})
  install(TARGETS tabletop_make_bag RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
endif()

if(CATKIN_ENABLE_TESTING)
  # Tests of the frames area: fusion units (no master) and rostests replaying generated bags.
  catkin_add_gtest(test_fusion test/frames/test_fusion.cpp)
  if(TARGET test_fusion)
    target_link_libraries(test_fusion tabletop_fusion gtest_main)
  endif()

  if(TARGET tabletop_frames_nodelets AND TARGET tabletop_make_bag)
    # The bags are generated at build time by tabletop_make_bag, never downloaded.
    set(FRAMES_BAG_DIR ${CMAKE_CURRENT_BINARY_DIR}/frames_bags)
    set(_bag_cmds
      "static:--camera static --seed 3 --frames 5 --rate 1 --simple"
      "moving:--camera moving --views 3 --seed 3 --frames 6 --rate 1 --simple"
      "missing:--camera static --seed 3 --frames 6 --rate 1 --simple --missing-tf-first 2")
    set(_bags)
    foreach(entry ${_bag_cmds})
      string(FIND "${entry}" ":" colon)
      string(SUBSTRING "${entry}" 0 ${colon} name)
      math(EXPR after "${colon} + 1")
      string(SUBSTRING "${entry}" ${after} -1 args)
      separate_arguments(args)
      add_custom_command(OUTPUT ${FRAMES_BAG_DIR}/${name}.bag ${FRAMES_BAG_DIR}/${name}.truth
        COMMAND ${CMAKE_COMMAND} -E make_directory ${FRAMES_BAG_DIR}
        COMMAND tabletop_make_bag --out ${FRAMES_BAG_DIR}/${name}.bag --truth ${FRAMES_BAG_DIR}/${name}.truth ${args}
        DEPENDS tabletop_make_bag
        COMMENT "tabletop_make_bag: ${name}.bag")
      list(APPEND _bags ${FRAMES_BAG_DIR}/${name}.bag)
    endforeach()
    add_custom_target(frames_test_bags DEPENDS ${_bags})

    # One executable for the four .test files (one case each, by --gtest_filter).
    add_executable(test_frames_replay EXCLUDE_FROM_ALL test/frames/test_replay.cpp)
    target_include_directories(test_frames_replay PRIVATE ${GTEST_INCLUDE_DIRS})
    target_link_libraries(test_frames_replay ${GTEST_LIBRARIES})
    set_target_properties(test_frames_replay PROPERTIES
      RUNTIME_OUTPUT_DIRECTORY ${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_BIN_DESTINATION})
    if(TARGET tests)
      add_dependencies(tests test_frames_replay)
    endif()
    if(TARGET test_frames_replay)
      target_link_libraries(test_frames_replay tabletop_core ${catkin_LIBRARIES})
      target_include_directories(test_frames_replay PRIVATE ${catkin_INCLUDE_DIRS})
      add_dependencies(test_frames_replay frames_test_bags tabletop_frames_nodelets tabletop_nodelets
        ${PROJECT_NAME}_generate_messages_cpp)
      target_compile_definitions(test_frames_replay PRIVATE TABLETOP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
      foreach(t static_camera moving_camera moving_camera_composite_gate moving_camera_chain looping_bag looping_bag_chain
          sync_reset_exact sync_reset_approximate missing_tf viewpoint_over_wire)
        add_rostest(test/frames/${t}.test ARGS bag_dir:=${FRAMES_BAG_DIR} DEPENDENCIES test_frames_replay)
      endforeach()
    endif()
  endif()
endif()
