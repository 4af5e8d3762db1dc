# ---- offline tools: accuracy metric, cloud file I/O, tabletop_segment, tabletop_eval ----

# The metric: pure functions over label vectors (no PCL, no ROS).
add_library(tabletop_metrics src/tools/metrics.cpp)
target_include_directories(tabletop_metrics PUBLIC include)

if(CATKIN_ENABLE_TESTING)
  catkin_add_gtest(test_metrics test/test_metrics.cpp)
  if(TARGET test_metrics)
    target_link_libraries(test_metrics tabletop_metrics gtest_main)
  endif()
endif()
