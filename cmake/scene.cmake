# ---- synthetic scene generator: ROS-free, PCL common/io + Eigen only (no tabletop_core) ----
add_library(tabletop_scene src/scene/scene_generator.cpp src/scene/clutter.cpp src/scene/shelves.cpp)
target_include_directories(tabletop_scene PUBLIC ${PROJECT_SOURCE_DIR}/include)
target_compile_definitions(tabletop_scene PUBLIC ${PCL_DEFINITIONS})
target_link_libraries(tabletop_scene PUBLIC ${PCL_COMMON_LIBRARIES} ${PCL_IO_LIBRARIES} Eigen3::Eigen)

add_executable(tabletop_make_scene src/tools/make_scene_main.cpp)
target_link_libraries(tabletop_make_scene tabletop_scene)
set_target_properties(tabletop_make_scene PROPERTIES
  RUNTIME_OUTPUT_DIRECTORY ${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_BIN_DESTINATION})

install(TARGETS tabletop_make_scene tabletop_scene
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})

if(CATKIN_ENABLE_TESTING)
  catkin_add_gtest(test_scene_generator test/test_scene_generator.cpp)
  if(TARGET test_scene_generator)
    target_link_libraries(test_scene_generator tabletop_scene)
  endif()
endif()
