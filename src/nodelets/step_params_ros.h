/**
 * \file step_params_ros.h
 * \brief A step list as ROS parameters: `~pipeline` (a list of steps, as in the files of config/pipelines/)
 * read into a StepList, each step's parameters in the namespace named after the step and live in
 * dynamic_reconfigure with its type's .cfg. Used by the composite nodelet, the chain's Step
 * nodelets and the chain loader, so a list means the same in all three.
 */
#pragma once

#include <ros/ros.h>
#include <tabletop_segmentation/steps.h>

#include <boost/thread/recursive_mutex.hpp>
#include <memory>
#include <string>
#include <vector>

#include "nodelets/params_ros.h"

namespace tabletop
{

/// \brief One step's parameters in a nodelet: read and validated from a namespace (throws
/// InvalidParameter naming the parameter), then live in a dynamic_reconfigure server of the step
/// type's config that shares the nodelet's mutex.
class StepParamsRos
{
public:
  virtual ~StepParamsRos() = default;
  /// \brief The parameters in force (a copy taken under the lock).
  virtual StepParams get() const = 0;
  /// \brief Starts the dynamic_reconfigure server.
  virtual void start() = 0;
};

/// \brief The parameters of a step of type `type` called `name`, read from `nh`'s namespace.
std::unique_ptr<StepParamsRos> makeStepParamsRos(StepType type, const std::string& name, const ros::NodeHandle& nh,
                                                 boost::recursive_mutex& mutex);

/// \brief The list in the parameter `key` of `nh` (a list of steps, or a string holding one in
/// YAML). The parameters a step gives in the list are written into the parameter server at
/// `<nh>/<step name>/<param>` (where its reconfigure server then reads them, over anything loaded
/// there before); the returned list has the types and names, with the parameters read back from the
/// server. Without the parameter: the default list, parameters from `<nh>/<stage>`. Throws
/// InvalidParameter for an invalid list or parameter (the message names the step and its position).
StepList loadStepListParam(const ros::NodeHandle& nh, const std::string& key = "pipeline");

/// \brief Refuses a key set directly in nh's namespace that is none of `known` (sub-namespaces count
/// by their first name): throws InvalidParameter naming it and listing the known keys.
void checkNamespaceKeys(const ros::NodeHandle& nh, const std::vector<std::string>& known);

/// \brief Reads the parameters of every step of `list` from `<nh>/<step name>` over their values, and
/// validates (throws InvalidParameter naming the parameter).
void readStepParams(const ros::NodeHandle& nh, StepList& list);

}  // namespace tabletop
