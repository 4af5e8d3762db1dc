# Messages and dynamic_reconfigure configs of the nodelet suite.
# Included by the top-level CMakeLists.txt BEFORE catkin_package().
add_message_files(DIRECTORY msg FILES
  Table.msg
  Object.msg
  ObjectArray.msg
  CloudAddress.msg
)
add_service_files(DIRECTORY srv FILES
  Segment.srv
)
add_action_files(DIRECTORY action FILES
  FindObjects.action
)
generate_messages(DEPENDENCIES std_msgs geometry_msgs sensor_msgs shape_msgs actionlib_msgs)

# One .cfg per step type; a nodelet hosts one per step of its list, in the step's namespace.
generate_dynamic_reconfigure_options(
  cfg/VoxelGrid.cfg
  cfg/Crop.cfg
  cfg/Normals.cfg
  cfg/Plane.cfg
  cfg/Hull.cfg
  cfg/Prism.cfg
  cfg/Clusters.cfg
  cfg/Passthrough.cfg
  cfg/OutlierRemoval.cfg
  cfg/Primitives.cfg
  cfg/Track.cfg
  cfg/Mesh.cfg
)
