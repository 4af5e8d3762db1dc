// One executable per nodelet: loads TABLETOP_NODELET_TYPE into this process under the node's name,
// with the command line's remappings, and spins (the nodelet runs as its own node).
#include <nodelet/loader.h>
#include <ros/ros.h>

int main(int argc, char** argv)
{
  ros::init(argc, argv, TABLETOP_NODELET_NAME);
  nodelet::Loader loader;
  const nodelet::M_string remappings(ros::names::getRemappings());
  const nodelet::V_string my_argv(argv + 1, argv + argc);
  if (!loader.load(ros::this_node::getName(), TABLETOP_NODELET_TYPE, remappings, my_argv))
  {
    ROS_FATAL("could not start %s", TABLETOP_NODELET_TYPE);
    return 1;
  }
  ros::spin();
  return 0;
}
