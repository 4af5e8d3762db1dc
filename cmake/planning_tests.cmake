# ---- rostests of the ids over generated bags (the composite's ~track_ids), after frames.cmake ----
# The bags are generated at build time by tabletop_make_bag (frames area), never downloaded.
if(CATKIN_ENABLE_TESTING AND TARGET tabletop_make_bag AND TARGET test_planning_outputs AND TARGET tabletop_frames_nodelets)
  set(IDS_BAG_DIR ${CMAKE_CURRENT_BINARY_DIR}/ids_bags)
  set(_ids_bag_cmds
    "ids_static:--camera static --seed 5 --frames 30 --rate 4 --simple"
    "ids_moving:--camera moving --views 12 --seed 5 --frames 24 --rate 2 --simple")
  set(_ids_bags)
  foreach(entry ${_ids_bag_cmds})
    string(FIND "${entry}" ":" colon)
    string(SUBSTRING "${entry}" 0 ${colon} name)
    math(EXPR after "${colon} + 1")
    string(SUBSTRING "${entry}" ${after} -1 args)
    separate_arguments(args)
    add_custom_command(OUTPUT ${IDS_BAG_DIR}/${name}.bag
      COMMAND ${CMAKE_COMMAND} -E make_directory ${IDS_BAG_DIR}
      COMMAND tabletop_make_bag --out ${IDS_BAG_DIR}/${name}.bag ${args}
      DEPENDS tabletop_make_bag
      COMMENT "tabletop_make_bag: ${name}.bag")
    list(APPEND _ids_bags ${IDS_BAG_DIR}/${name}.bag)
  endforeach()
  add_custom_target(ids_test_bags DEPENDS ${_ids_bags})
  add_dependencies(test_planning_outputs ids_test_bags tabletop_frames_nodelets)
  foreach(t ids_static_bag ids_moving_bag)
    add_rostest(test/nodelets/${t}.test ARGS bag_dir:=${IDS_BAG_DIR} DEPENDENCIES test_planning_outputs)
  endforeach()
endif()
