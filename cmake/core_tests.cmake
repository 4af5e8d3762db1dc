# Core unit tests: gtest, no ROS master, clouds built inside the tests.
catkin_add_gtest(test_core_params test/core/test_params.cpp)
target_link_libraries(test_core_params tabletop_core gtest_main)
catkin_add_gtest(test_core_stages test/core/test_stages.cpp)
target_link_libraries(test_core_stages tabletop_core gtest_main)
catkin_add_gtest(test_core_pipeline test/core/test_pipeline.cpp)
target_link_libraries(test_core_pipeline tabletop_core gtest_main)

# Accuracy on the project's own generated scenes (needs the scene generator and the metric).
if(TARGET tabletop_scene AND TARGET tabletop_metrics)
  catkin_add_gtest(test_generated_accuracy test/core/test_generated_accuracy.cpp)
  target_link_libraries(test_generated_accuracy tabletop_core tabletop_scene tabletop_metrics gtest_main)
endif()

# The clusters stage's work budget under hostile parameter sets, on a generated scene.
if(TARGET tabletop_scene)
  catkin_add_gtest(test_work_budget test/core/test_work_budget.cpp)
  target_link_libraries(test_work_budget tabletop_core tabletop_scene gtest_main)
endif()
