# ---- install space: what the nodelets, the tools and a downstream package need at run time ----
# The areas' own .cmake files install their targets; this file installs what they all share: the
# core (every nodelet and tool links it), the fusion library (the frames nodelets link it) and the
# public headers, so that find_package(catkin COMPONENTS tabletop_segmentation) works from an install.
# The generated message and dynamic_reconfigure headers are installed by genmsg and
# dynamic_reconfigure themselves.
install(TARGETS tabletop_core
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  RUNTIME DESTINATION ${CATKIN_GLOBAL_BIN_DESTINATION})
if(TARGET tabletop_fusion)
  install(TARGETS tabletop_fusion
    ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
    LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
    RUNTIME DESTINATION ${CATKIN_GLOBAL_BIN_DESTINATION})
endif()
install(DIRECTORY include/${PROJECT_NAME}/
  DESTINATION ${CATKIN_PACKAGE_INCLUDE_DESTINATION}
  FILES_MATCHING PATTERN "*.h")

# The install test (test/install/test_install.sh): builds with testing and the benchmarks off in a
# build folder next to this one (same depth, so ccache reuses this build's objects), installs into a
# temporary prefix and runs the package from there alone. Its JUnit result joins the others.
if(CATKIN_ENABLE_TESTING AND NOT TABLETOP_CORE_ONLY)
  set(_tabletop_install_result ${CATKIN_TEST_RESULTS_DIR}/${PROJECT_NAME}/install-test_install.xml)
  catkin_run_tests_target(install test_install install-test_install.xml
    COMMAND "${PROJECT_SOURCE_DIR}/test/install/test_install.sh ${PROJECT_SOURCE_DIR} ${CMAKE_BINARY_DIR}-install-test ${_tabletop_install_result}")
endif()

# The tree's own checks (test/house/check_tree.sh): formatting, and rosrun from the install space
# that scripts/setup makes.
if(CATKIN_ENABLE_TESTING)
  set(_tabletop_tree_result ${CATKIN_TEST_RESULTS_DIR}/${PROJECT_NAME}/tree-check_tree.xml)
  catkin_run_tests_target(tree check_tree tree-check_tree.xml
    COMMAND "${PROJECT_SOURCE_DIR}/test/house/check_tree.sh ${PROJECT_SOURCE_DIR} ${CMAKE_INSTALL_PREFIX} ${_tabletop_tree_result}")
endif()
