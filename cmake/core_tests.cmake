# Core unit tests: gtest, no ROS master, clouds built inside the tests.
catkin_add_gtest(test_core_params test/core/test_params.cpp)
target_link_libraries(test_core_params tabletop_core gtest_main)
catkin_add_gtest(test_core_stages test/core/test_stages.cpp)
target_link_libraries(test_core_stages tabletop_core gtest_main)
catkin_add_gtest(test_core_pipeline test/core/test_pipeline.cpp)
target_link_libraries(test_core_pipeline tabletop_core gtest_main)
catkin_add_gtest(test_core_table_search test/core/test_table_search.cpp)
target_link_libraries(test_core_table_search tabletop_core gtest_main)
# The nodelets' give-back of retained heap memory (src/common/malloc_tuning.h).
catkin_add_gtest(test_malloc_tuning test/core/test_malloc_tuning.cpp)
target_include_directories(test_malloc_tuning PRIVATE src)
target_link_libraries(test_malloc_tuning gtest_main)

# Accuracy on the project's own generated scenes (needs the scene generator and the metric).
if(TARGET tabletop_scene AND TARGET tabletop_metrics)
  catkin_add_gtest(test_generated_accuracy test/core/test_generated_accuracy.cpp)
  target_link_libraries(test_generated_accuracy tabletop_core tabletop_scene tabletop_metrics gtest_main)
  catkin_add_gtest(test_core_primitives test/core/test_primitives.cpp)
  target_link_libraries(test_core_primitives tabletop_core tabletop_scene gtest_main)
  catkin_add_gtest(test_core_mesh test/core/test_mesh.cpp)
  target_link_libraries(test_core_mesh tabletop_core tabletop_scene gtest_main)
  catkin_add_gtest(test_core_tracker test/core/test_tracker.cpp)
  target_link_libraries(test_core_tracker tabletop_core tabletop_scene gtest_main)
  # Several surfaces (max_surfaces) on generated shelf scenes.
  catkin_add_gtest(test_core_shelves test/core/test_shelves.cpp)
  target_link_libraries(test_core_shelves tabletop_core tabletop_scene gtest_main)
endif()

# Step lists: registry checks, the default list against the stages one by one, the new steps.
catkin_add_gtest(test_core_steps test/core/test_steps.cpp)
target_link_libraries(test_core_steps tabletop_core gtest_main)
target_compile_definitions(test_core_steps PRIVATE TABLETOP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# The steps after the objects (primitives, track, mesh) in lists, one process and chains of frames.
catkin_add_gtest(test_core_result_steps test/core/test_result_steps.cpp)
target_link_libraries(test_core_result_steps tabletop_core gtest_main)
target_compile_definitions(test_core_result_steps PRIVATE TABLETOP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# Single objects under the generator's stereo / ToF noise, and PCL's stereo mug scene (skips without ../shared).
if(TARGET tabletop_scene AND TARGET tabletop_metrics AND TARGET tabletop_tools)
  catkin_add_gtest(test_sensor_noise test/core/test_sensor_noise.cpp)
  target_link_libraries(test_sensor_noise tabletop_core tabletop_scene tabletop_metrics tabletop_tools gtest_main)
  target_compile_definitions(test_sensor_noise PRIVATE TABLETOP_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
endif()

# The clusters stage's work budget under hostile parameter sets, on a generated scene.
if(TARGET tabletop_scene)
  catkin_add_gtest(test_work_budget test/core/test_work_budget.cpp)
  target_link_libraries(test_work_budget tabletop_core tabletop_scene gtest_main)
endif()

# Cluttered generated tables: the generator's clutter mode, and the accuracy on 50 seeded scenes.
if(TARGET tabletop_scene AND TARGET tabletop_metrics)
  catkin_add_gtest(test_clutter test/core/test_clutter.cpp)
  target_link_libraries(test_clutter tabletop_core tabletop_scene tabletop_metrics gtest_main)
endif()
