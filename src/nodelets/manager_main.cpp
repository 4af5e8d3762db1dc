// tabletop_manager: a nodelet manager, as `nodelet manager` (the same load_nodelet, unload_nodelet
// and list services, ~num_worker_threads), that unloads every nodelet through its own unload
// service before it ends.
//
// Why not `nodelet manager`: nodelet::Loader's destructor (nodelet 1.10) destroys, in this order,
// its nodelets, its callback queue manager and then the bonds of the nodelets that were loaded
// with one. Destroying a bond breaks it, and a broken bond's callback is the loader's unload(name):
// it looks the nodelet up in the map that was already destroyed, deletes the same nodelet again
// and locks the destroyed queue manager's mutex: "terminate called after throwing an instance of
// boost::lock_error ... pthread_mutex_lock: Invalid argument". A bond is still there whenever the
// manager stops before the process that loaded a nodelet into it (nodelet load,
// tabletop_pipeline_loader) has unloaded it, and roslaunch stops all the nodes of a launch file at
// once, so in a few of every 30 start/stop cycles the manager went first (scripts/shutdown_cycles).
// The unload service removes the nodelet and its bond (broken callback cleared) while the loader is
// whole, so the destructor then finds neither; the loader is destroyed before ros::shutdown(), as a
// bond destroyed after it publishes on an invalid publisher (a ROS_ASSERT: SIGTRAP, seen in the
// same cycles). A bond left over (a load that raced the unloading) then finds no nodelet, as
// Loader::clear() destroyed them all first. When ROS was shut down from outside (rosnode kill) the
// services cannot be called: the nodelets are destroyed with clear() and the loader is left to
// the process's end rather than destroyed with its bonds.
#include <nodelet/NodeletUnload.h>
#include <nodelet/loader.h>
#include <ros/ros.h>

#include <csignal>
#include <string>
#include <vector>

namespace
{

volatile std::sig_atomic_t g_stop = 0;
void onSignal(int)
{
  g_stop = 1;
}

}  // namespace

int main(int argc, char** argv)
{
  ros::init(argc, argv, "manager", ros::init_options::NoSigintHandler);
  std::signal(SIGINT, onSignal);
  std::signal(SIGTERM, onSignal);
  ros::NodeHandle pnh("~");
  // The services and bonds are served by this spinner while the main thread waits and unloads.
  ros::AsyncSpinner spinner(1);
  auto* loader = new nodelet::Loader(pnh);
  spinner.start();
  while (!g_stop && ros::ok()) ros::WallDuration(0.05).sleep();

  if (!ros::ok())
  {
    spinner.stop();
    loader->clear();
    return 0;  // the loader (and its bonds) not destroyed: see the file comment
  }
  // The processes that loaded the nodelets are stopped at the same time and unload their own: wait
  // while they do (the list shrinks), so that two unloads of one nodelet seldom meet (the second
  // logs "Failed to find nodelet"), then unload what is left.
  std::size_t left = loader->listLoadedNodelets().size();
  for (ros::WallTime change = ros::WallTime::now(); left > 0 && (ros::WallTime::now() - change).toSec() < 0.5;)
  {
    ros::WallDuration(0.02).sleep();
    const std::size_t now_left = loader->listLoadedNodelets().size();
    if (now_left != left) change = ros::WallTime::now();
    left = now_left;
  }
  const std::string unload = pnh.resolveName("unload_nodelet");
  // Loaders may still unload (or load) while this runs: repeat until nothing is left.
  for (int round = 0; round < 3; ++round)
  {
    const std::vector<std::string> names = loader->listLoadedNodelets();
    if (names.empty()) break;
    for (auto it = names.rbegin(); it != names.rend(); ++it)
    {
      nodelet::NodeletUnload srv;
      srv.request.name = *it;
      if (!ros::service::call(unload, srv)) ROS_DEBUG("unloading %s through %s failed", it->c_str(), unload.c_str());
    }
  }
  spinner.stop();  // no service callback runs while the loader goes
  loader->clear();
  delete loader;
  ros::shutdown();
  return 0;
}
