# ---- offline tools: accuracy metric, cloud file I/O, tabletop_segment, tabletop_eval ----

# The metric: pure functions over label vectors (no PCL, no ROS).
add_library(tabletop_metrics src/tools/metrics.cpp)
target_include_directories(tabletop_metrics PUBLIC include)

# PCD/PLY loading and label writing, the dataset evaluation loop (ROS-free).
add_library(tabletop_tools
  src/tools/cloud_file_check.cpp
  src/tools/cloud_io.cpp
  src/tools/eval.cpp
  src/tools/pipeline_options.cpp
)
target_link_libraries(tabletop_tools PUBLIC tabletop_core tabletop_metrics ${PCL_LIBRARIES})

add_executable(tabletop_segment src/tools/segment_main.cpp)
target_link_libraries(tabletop_segment PRIVATE tabletop_tools)

add_executable(tabletop_eval src/tools/eval_main.cpp)
target_link_libraries(tabletop_eval PRIVATE tabletop_tools)

# tabletop_param_table: doc/nodelets.md's parameter tables from the code's parameter list.
add_executable(tabletop_param_table src/tools/param_table_main.cpp src/tools/param_docs.cpp)
target_link_libraries(tabletop_param_table PRIVATE tabletop_core)

# Put the tools where rosrun finds them.
set_target_properties(tabletop_eval tabletop_param_table tabletop_segment PROPERTIES
  RUNTIME_OUTPUT_DIRECTORY ${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_BIN_DESTINATION})
install(TARGETS tabletop_eval tabletop_param_table tabletop_segment
  RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
install(TARGETS tabletop_metrics tabletop_tools
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION})

if(CATKIN_ENABLE_TESTING)
  catkin_add_gtest(test_metrics test/test_metrics.cpp)
  if(TARGET test_metrics)
    target_link_libraries(test_metrics tabletop_metrics gtest_main)
  endif()

  catkin_add_gtest(test_cli test/test_cli.cpp)
  if(TARGET test_cli)
    target_link_libraries(test_cli tabletop_tools gtest_main)
    add_dependencies(test_cli tabletop_segment tabletop_eval)
    target_compile_definitions(test_cli PRIVATE
      TABLETOP_SEGMENT_EXE="$<TARGET_FILE:tabletop_segment>"
      TABLETOP_EVAL_EXE="$<TARGET_FILE:tabletop_eval>"
      TABLETOP_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  endif()

  # doc/nodelets.md's parameter tables == the code's parameter list.
  catkin_add_gtest(test_param_docs test/core/test_param_docs.cpp src/tools/param_docs.cpp)
  if(TARGET test_param_docs)
    target_link_libraries(test_param_docs tabletop_core gtest_main)
    target_compile_definitions(test_param_docs PRIVATE TABLETOP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  endif()

  catkin_add_gtest(test_mosd_accuracy test/test_mosd_accuracy.cpp)
  if(TARGET test_mosd_accuracy)
    target_link_libraries(test_mosd_accuracy tabletop_tools gtest_main)
    target_compile_definitions(test_mosd_accuracy PRIVATE
      TABLETOP_DEFAULT_MOSD_DIR="${CMAKE_SOURCE_DIR}/../shared/data/mosd/learn")
  endif()

  # Seed independence of the table on the mOSD learn set (short seed list; TABLETOP_PLANE_SEEDS=30
  # runs the full sweep as its own slow command).
  catkin_add_gtest(test_plane_seeds test/test_plane_seeds.cpp)
  if(TARGET test_plane_seeds)
    target_link_libraries(test_plane_seeds tabletop_tools gtest_main)
    target_compile_definitions(test_plane_seeds PRIVATE
      TABLETOP_DEFAULT_MOSD_DIR="${CMAKE_SOURCE_DIR}/../shared/data/mosd/learn")
  endif()
endif()

# The CLI's file fuzzer: seeded mutations of valid PCD / PLY files through tabletop_segment
# (test/fuzz/). tabletop_fuzz_files is the long run; test_fuzz_files a short seeded one.
if(TARGET tabletop_scene)
  add_library(tabletop_file_mutator STATIC test/fuzz/file_mutator.cpp)
  target_link_libraries(tabletop_file_mutator PUBLIC tabletop_scene ${PCL_LIBRARIES})
  target_include_directories(tabletop_file_mutator PUBLIC include)
  add_executable(tabletop_fuzz_files test/fuzz/fuzz_files_main.cpp)
  target_link_libraries(tabletop_fuzz_files PRIVATE tabletop_file_mutator)
  target_compile_definitions(tabletop_fuzz_files PRIVATE TABLETOP_SEGMENT_EXE="$<TARGET_FILE:tabletop_segment>")
  add_dependencies(tabletop_fuzz_files tabletop_segment)
  set_target_properties(tabletop_fuzz_files PROPERTIES
    RUNTIME_OUTPUT_DIRECTORY ${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_BIN_DESTINATION})
  install(TARGETS tabletop_fuzz_files RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
  if(CATKIN_ENABLE_TESTING)
    catkin_add_gtest(test_fuzz_files test/fuzz/test_fuzz_files.cpp)
    if(TARGET test_fuzz_files)
      target_link_libraries(test_fuzz_files tabletop_file_mutator gtest_main)
      add_dependencies(test_fuzz_files tabletop_segment)
      target_compile_definitions(test_fuzz_files PRIVATE TABLETOP_SEGMENT_EXE="$<TARGET_FILE:tabletop_segment>")
    endif()
  endif()
endif()
