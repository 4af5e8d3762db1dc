/**
 * \file params_ros.h
 * \brief The core's Params structs as ROS parameters and dynamic_reconfigure configs, generically
 * through their visit(): no field-by-field copies anywhere.
 */
#pragma once

#include <dynamic_reconfigure/Config.h>
#include <ros/ros.h>
#include <tabletop_segmentation/params.h>

#include <boost/thread/recursive_mutex.hpp>
#include <memory>
#include <set>
#include <sstream>
#include <string>
#include <type_traits>
#include <vector>

#include "nodelets/strict_reconfigure_server.h"

namespace tabletop
{

/// \brief Checks every field of p against its ParamInfo range (numbers) or choices (strings).
/// Throws InvalidParameter naming `prefix + name`, the value and the allowed range.
template <class P>
void checkRanges(P p, const std::string& prefix)
{
  p.visit(
      [&](auto& field, const ParamInfo& info)
      {
        using T = std::decay_t<decltype(field)>;
        std::ostringstream why;
        if constexpr (std::is_same_v<T, std::string>)
        {
          if (info.choices)
          {
            const std::string choices = std::string("|") + info.choices + "|";
            if (choices.find("|" + field + "|") == std::string::npos)
            {
              why << prefix << info.name << " = '" << field << "' is not one of " << info.choices;
              throw InvalidParameter(why.str());
            }
          }
        }
        else if constexpr (!std::is_same_v<T, bool>)
        {
          if (!(static_cast<double>(field) >= info.min && static_cast<double>(field) <= info.max))
          {
            why << prefix << info.name << " = " << field << " is outside [" << info.min << ", " << info.max << "]"
                << (info.unit && *info.unit ? std::string(" ") + info.unit : std::string());
            throw InvalidParameter(why.str());
          }
        }
      });
}

/// \brief Reads every field of p that is set in nh's namespace (others keep their value).
/// Throws InvalidParameter naming the fully resolved parameter when its type is wrong.
template <class P>
void readParams(const ros::NodeHandle& nh, P& p)
{
  p.visit(
      [&](auto& field, const ParamInfo& info)
      {
        using T = std::decay_t<decltype(field)>;
        if (!nh.hasParam(info.name)) return;
        T value{};
        if (!nh.getParam(info.name, value))
        {
          const char* kind = std::is_same_v<T, bool>     ? "bool"
                             : std::is_same_v<T, int>    ? "int"
                             : std::is_same_v<T, double> ? "double"
                                                         : "string";
          throw InvalidParameter(nh.resolveName(info.name) + " has the wrong type, expected " + kind);
        }
        field = value;
      });
}

/// \brief The plain ROS parameters (not the core's) that our stage nodelets read from their own
/// namespace: StageNodelet's common ones, the tf2 gate's, the viewpoint's, the clusters stage's and a
/// Step nodelet's (its type, whether it is the list's last, the list it ends, its ~segment wait).
inline const std::vector<std::string>& nodeletParameterNames()
{
  static const std::vector<std::string> names = {"lazy",
                                                 "point_type",
                                                 "approximate_sync",
                                                 "queue_size",
                                                 "debug_addresses",
                                                 "keep_buffers_mapped",
                                                 "target_frame",
                                                 "tf_timeout",
                                                 "tf_cache_time",
                                                 "viewpoint_frame",
                                                 "use_full_resolution",
                                                 "voxel_grid_ns",
                                                 "prism_ns",
                                                 "step_type",
                                                 "final",
                                                 "chain",
                                                 "chain_input",
                                                 "segment_timeout"};
  return names;
}

/// \brief Refuses a parameter set in nh's namespace that is neither a field of P nor one of
/// `others` (a misspelt key such as `tolerence` would otherwise be ignored). Throws
/// InvalidParameter naming it and listing the known keys. Sub-namespaces count by their first name.
template <class P>
void checkKnownKeys(const ros::NodeHandle& nh, P p, const std::vector<std::string>& others)
{
  std::vector<std::string> names;
  if (!nh.getParamNames(names))
    return;  // no master answer: nothing to compare with (the reads that follow fail clearly)
  std::set<std::string> known(others.begin(), others.end());
  std::string fields;
  p.visit(
      [&](auto&, const ParamInfo& info)
      {
        known.insert(info.name);
        fields += (fields.empty() ? "" : ", ") + std::string(info.name);
      });
  const std::string ns = nh.getNamespace() == "/" ? "/" : nh.getNamespace() + "/";
  for (const auto& full : names)
  {
    if (full.compare(0, ns.size(), ns) != 0) continue;
    const std::string key = full.substr(ns.size(), full.find('/', ns.size()) - ns.size());
    if (known.count(key)) continue;
    std::string rest;
    for (const auto& o : others) rest += (rest.empty() ? "" : ", ") + o;
    throw InvalidParameter(ns + key + " is not a parameter (the parameters here: " + fields +
                           (rest.empty() ? std::string() : "; and the nodelet's own: " + rest) + ")");
  }
}

/// \brief Copies the fields of p named in a dynamic_reconfigure::Config (doubles, ints, bools, strs).
template <class P>
void fromConfigMessage(const dynamic_reconfigure::Config& msg, P& p)
{
  p.visit(
      [&](auto& field, const ParamInfo& info)
      {
        using T = std::decay_t<decltype(field)>;
        if constexpr (std::is_same_v<T, bool>)
        {
          for (const auto& b : msg.bools)
            if (b.name == info.name) field = b.value;
        }
        else if constexpr (std::is_same_v<T, int>)
        {
          for (const auto& i : msg.ints)
            if (i.name == info.name) field = i.value;
        }
        else if constexpr (std::is_same_v<T, double>)
        {
          for (const auto& d : msg.doubles)
            if (d.name == info.name) field = d.value;
        }
        else
        {
          for (const auto& s : msg.strs)
            if (s.name == info.name) field = s.value;
        }
      });
}

/// \brief Writes every field of p into a dynamic_reconfigure::Config.
template <class P>
void toConfigMessage(P p, dynamic_reconfigure::Config& msg)
{
  p.visit(
      [&](auto& field, const ParamInfo& info)
      {
        using T = std::decay_t<decltype(field)>;
        if constexpr (std::is_same_v<T, bool>)
        {
          dynamic_reconfigure::BoolParameter b;
          b.name = info.name;
          b.value = field;
          msg.bools.push_back(b);
        }
        else if constexpr (std::is_same_v<T, int>)
        {
          dynamic_reconfigure::IntParameter i;
          i.name = info.name;
          i.value = field;
          msg.ints.push_back(i);
        }
        else if constexpr (std::is_same_v<T, double>)
        {
          dynamic_reconfigure::DoubleParameter d;
          d.name = info.name;
          d.value = field;
          msg.doubles.push_back(d);
        }
        else
        {
          dynamic_reconfigure::StrParameter s;
          s.name = info.name;
          s.value = field;
          msg.strs.push_back(s);
        }
      });
}

/// \brief One stage's parameters in a nodelet: read from a namespace at start-up (invalid: throws,
/// naming the parameter), then live in a dynamic_reconfigure server that shares the nodelet's
/// mutex. The callback validates the request as sent (a value outside its range is refused, not
/// clamped: StrictReconfigureServer) and either adopts it or refuses it with an error naming the
/// node; a refused request leaves the previous configuration in force, and the reconfigure
/// response carries it.
template <class P, class ConfigT>
class ReconfigurableParams
{
public:
  /// \param stage name used in messages ("voxel_grid", ...)
  /// \param mutex the nodelet's mutex, shared with the server
  ReconfigurableParams(std::string stage, boost::recursive_mutex& mutex) : stage_(std::move(stage)), mutex_(mutex) {}

  /// \brief Reads and validates the parameters in nh's namespace. Throws InvalidParameter (the
  /// message names the parameter); nothing is started.
  void load(const ros::NodeHandle& nh)
  {
    P p;
    checkKnownKeys(nh, p, nodeletParameterNames());
    readParams(nh, p);
    checkRanges(p, nh.getNamespace() + "/");
    validate(p);
    boost::recursive_mutex::scoped_lock lock(mutex_);
    params_ = p;
    nh_ = nh;
  }

  /// \brief Starts the dynamic_reconfigure server in the namespace given to load().
  void start()
  {
    ConfigT initial = ConfigT::__getDefault__();
    {
      boost::recursive_mutex::scoped_lock lock(mutex_);
      dynamic_reconfigure::Config msg;
      toConfigMessage(params_, msg);
      initial.__fromMessage__(msg);
    }
    server_ = std::make_unique<StrictReconfigureServer<ConfigT>>(mutex_, nh_, initial,
                                                                 [this](ConfigT& c) { return onReconfigure(c); });
  }

  /// \brief load() then start().
  void init(const ros::NodeHandle& nh)
  {
    load(nh);
    start();
  }

  /// \brief A copy of the parameters in force (taken under the lock).
  P get() const
  {
    boost::recursive_mutex::scoped_lock lock(mutex_);
    return params_;
  }

  /// \brief Number of reconfigure requests refused so far.
  int refused() const
  {
    boost::recursive_mutex::scoped_lock lock(mutex_);
    return refused_;
  }

private:
  bool onReconfigure(const ConfigT& config)
  {
    // The server holds mutex_ while it calls us.
    dynamic_reconfigure::Config msg;
    config.__toMessage__(msg);
    P candidate = params_;
    fromConfigMessage(msg, candidate);
    try
    {
      checkRanges(candidate, nh_.getNamespace() + "/");
      validate(candidate);
      params_ = candidate;
      return true;
    }
    catch (const InvalidParameter& e)
    {
      ++refused_;
      ROS_ERROR("%s: reconfigure refused: %s; the previous configuration stays in force", nh_.getNamespace().c_str(),
                e.what());
      return false;
    }
  }

  std::string stage_;
  boost::recursive_mutex& mutex_;
  P params_;
  int refused_ = 0;
  ros::NodeHandle nh_;
  std::unique_ptr<StrictReconfigureServer<ConfigT>> server_;
};

}  // namespace tabletop
