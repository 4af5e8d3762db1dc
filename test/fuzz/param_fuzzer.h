/**
 * \file param_fuzzer.h
 * \brief Random and extreme values through dynamic_reconfigure's set_parameters service of every
 * reconfigure server under some namespaces (the composite's and each chain step's), while a valid
 * scene flows through the pipelines. Checks: the managers never die, a value outside its
 * parameter's range (or NaN) is refused (the configuration the server answers keeps the previous
 * value), every call is answered, and after the defaults are restored every pipeline answers a
 * frame "ok" again.
 */
#pragma once

#include <dynamic_reconfigure/ConfigDescription.h>
#include <ros/ros.h>
#include <sensor_msgs/PointCloud2.h>

#include <cstdint>
#include <string>
#include <vector>

namespace tabletop
{
namespace fuzz
{

struct ParamFuzzOptions
{
  std::size_t calls = 200;
  uint32_t seed = 1;
  std::string input = "/fuzz/points";
  std::vector<std::string> prefixes = {"/chain", "/composite"};  ///< servers under these, results on <prefix>/objects
  double rate_hz = 10.0;                                         ///< of the valid frames published meanwhile
  double call_timeout_s = 30.0;
};

struct ParamFuzzReport
{
  std::vector<std::string> servers;  ///< the reconfigure servers found
  std::size_t calls = 0, out_of_range = 0, refused = 0, accepted = 0;
  std::size_t unanswered_calls = 0;      ///< a call that failed or did not return in time
  std::size_t adopted_out_of_range = 0;  ///< an out-of-range value the server then reported as set
  std::size_t frames_sent = 0;
  std::vector<std::size_t> results;           ///< per prefix, results received during the run
  std::vector<bool> crashed, answered_after;  ///< per prefix
  std::vector<std::string> failures;          ///< the first 50
  bool passed() const;
  std::string summary() const;
};

/// \brief The reconfigure servers (namespaces with a set_parameters service) under `prefix`.
std::vector<std::string> reconfigureServers(const std::string& prefix);

/// \brief Runs the calls; `scene` is the valid frame published meanwhile.
ParamFuzzReport runParamFuzz(ros::NodeHandle& nh, const ParamFuzzOptions& opts, const sensor_msgs::PointCloud2& scene);

}  // namespace fuzz
}  // namespace tabletop
