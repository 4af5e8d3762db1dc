// tabletop_pipeline_loader: loads a step list into a nodelet manager as a chain, one
// tabletop_segmentation/Step nodelet per step, wired in order (step i's ~input is step i-1's
// ~frame, the first step's is ~input of this node), and unloads them when it stops.
//
// Parameters (in this node's namespace, e.g. /tabletop):
//   pipeline         the step list (config/pipelines/*.yaml); absent: the default list
//   <step name>/...  each step's parameters (the list's own values are written here first)
// Private parameters:
//   ~manager         the manager to load into (a relative name resolves in this node's namespace)
//   ~input           the topic the first step subscribes to
//   ~bond            true: bond every nodelet to this node, as `nodelet load` does (default true)
//   ~manager_timeout seconds to wait for the manager's services before giving up (default 30)
//   ~step_params     a map of parameters every step gets (lazy, point_type, debug_addresses, ...)
//   ~input_queue_size ~queue_size of the first step (default 5)
//   ~outputs_public  true: the last step's final outputs in the namespace (objects, labels, ...,
//                    collision_scene, mesh_markers, label_image), its ~segment service and its
//                    ~find_objects action, not under the step's name (default true)
// The last step gets the list in ~chain, to run a cloud given in a ~segment request through it, and
// the chain's input in ~chain_input (named in the status of a request that timed out).
#include <bondcpp/bond.h>
#include <nodelet/NodeletLoad.h>
#include <nodelet/NodeletUnload.h>
#include <ros/ros.h>

#include <csignal>
#include <memory>
#include <string>
#include <vector>

#include "nodelets/step_params_ros.h"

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
  ros::init(argc, argv, "pipeline_loader", ros::init_options::NoSigintHandler);
  std::signal(SIGINT, onSignal);
  std::signal(SIGTERM, onSignal);
  ros::NodeHandle nh;  // the chain's namespace
  ros::NodeHandle pnh("~");
  ros::AsyncSpinner spinner(1);
  spinner.start();

  std::string manager, input;
  bool use_bond = true;
  double manager_timeout = 30.0;
  pnh.param<std::string>("manager", manager, "");
  pnh.param<std::string>("input", input, "input");
  pnh.param("bond", use_bond, true);
  pnh.param("manager_timeout", manager_timeout, 30.0);
  int input_queue_size = 5;
  bool outputs_public = true;
  pnh.param("input_queue_size", input_queue_size, 5);
  pnh.param("outputs_public", outputs_public, true);
  if (manager.empty())
  {
    ROS_FATAL("%s: ~manager is not set (the nodelet manager to load the steps into)", pnh.getNamespace().c_str());
    return 1;
  }
  manager = nh.resolveName(manager);
  input = nh.resolveName(input);

  tabletop::StepList list;
  try
  {
    list = tabletop::loadStepListParam(nh, "pipeline");
  }
  catch (const std::exception& e)
  {
    ROS_FATAL("%s: %s", nh.resolveName("pipeline").c_str(), e.what());
    return 1;
  }
  for (const auto& note : list.notes()) ROS_INFO("%s", note.c_str());

  XmlRpc::XmlRpcValue common;
  const bool have_common = pnh.getParam("step_params", common) && common.getType() == XmlRpc::XmlRpcValue::TypeStruct;

  const std::string load_service = manager + "/load_nodelet";
  const std::string unload_service = manager + "/unload_nodelet";
  if (!ros::service::waitForService(load_service, ros::Duration(manager_timeout)))
  {
    ROS_FATAL("no nodelet manager answers at %s within %.0f s (is ~manager right? a relative name resolves in %s)",
              load_service.c_str(), manager_timeout, nh.getNamespace().c_str());
    return 1;
  }

  std::vector<std::string> loaded;
  std::vector<std::unique_ptr<bond::Bond>> bonds;
  std::string previous_output = input;
  bool failed = false;
  for (std::size_t i = 0; i < list.size() && !g_stop; ++i)
  {
    const tabletop::Step& step = list[i];
    const std::string name = nh.resolveName(step.name);
    ros::NodeHandle step_nh(nh, step.name);
    step_nh.setParam("step_type", std::string(step.info().name));
    step_nh.setParam("final", i + 1 == list.size());
    if (i + 1 == list.size())
    {
      step_nh.setParam("chain", list.toYaml());
      step_nh.setParam("chain_input", input);  // what a ~segment request waits for, in its status
    }
    if (have_common)
      for (auto it = common.begin(); it != common.end(); ++it) step_nh.setParam(it->first, it->second);
    if (i == 0) step_nh.setParam("queue_size", input_queue_size);

    nodelet::NodeletLoad srv;
    srv.request.name = name;
    srv.request.type = "tabletop_segmentation/Step";
    srv.request.remap_source_args.push_back(name + "/input");
    srv.request.remap_target_args.push_back(previous_output);
    if (outputs_public && i + 1 == list.size())
      for (const char* topic :
           {"objects", "biggest", "labels", "centroids", "biggest_centroid", "markers", "collision_scene",
            "mesh_markers", "label_image", "segment", "find_objects/goal", "find_objects/cancel", "find_objects/status",
            "find_objects/feedback", "find_objects/result"})
      {
        srv.request.remap_source_args.push_back(name + "/" + topic);
        srv.request.remap_target_args.push_back(nh.resolveName(topic));
      }
    if (use_bond)
    {
      srv.request.bond_id = name + "_" + std::to_string(ros::WallTime::now().toNSec());
      bonds.push_back(std::make_unique<bond::Bond>(manager + "/bond", srv.request.bond_id));
      bonds.back()->start();
    }
    if (!ros::service::call(load_service, srv) || !srv.response.success)
    {
      ROS_FATAL("%s: loading step %zu '%s' (%s) into %s failed (see the manager's log)", pnh.getNamespace().c_str(),
                i + 1, step.name.c_str(), step.info().name, manager.c_str());
      failed = true;
      break;
    }
    loaded.push_back(name);
    previous_output = name + "/frame";
  }
  if (!failed)
    ROS_INFO("%s: loaded %s into %s, input %s, final outputs under %s", pnh.getNamespace().c_str(),
             list.describe().c_str(), manager.c_str(), input.c_str(),
             outputs_public ? nh.getNamespace().c_str() : loaded.back().c_str());

  // Until stopped, or until every bond is broken (the manager went, or everything was unloaded by
  // someone else). One broken bond is one nodelet unloaded from outside: it is not unloaded again,
  // and the others stay (ending here would break their bonds and unload them all).
  std::vector<bool> gone(loaded.size(), false);
  while (!failed && !g_stop && ros::ok())
  {
    std::size_t broken = 0;
    for (std::size_t i = 0; i < bonds.size(); ++i)
      if (bonds[i]->isBroken())
      {
        if (!gone[i]) ROS_INFO("%s: %s was unloaded", pnh.getNamespace().c_str(), loaded[i].c_str());
        gone[i] = true;
        ++broken;
      }
    if (!bonds.empty() && broken == bonds.size())
    {
      ROS_WARN("%s: every bond to %s is broken (the manager stopped?); exiting", pnh.getNamespace().c_str(),
               manager.c_str());
      return 0;
    }
    ros::WallDuration(0.2).sleep();
  }
  for (std::size_t i = loaded.size(); i-- > 0;)
  {
    if (i < gone.size() && gone[i]) continue;
    nodelet::NodeletUnload srv;
    srv.request.name = loaded[i];
    ros::service::call(unload_service, srv);
  }
  // Destroyed (and so broken) while ROS is up: a bond destroyed after ros::shutdown() publishes on an
  // invalid publisher.
  bonds.clear();
  ros::shutdown();
  return failed ? 1 : 0;
}
