/**
 * \file strict_reconfigure_server.h
 * \brief A dynamic_reconfigure server that lets its callback refuse a request as sent.
 *
 * dynamic_reconfigure::Server clamps every request to the .cfg ranges before its callback runs
 * (`tolerance -1` reaches the callback as the minimum, 0.0005), so a value outside its range is
 * silently changed instead of refused. This server speaks the same protocol (the `set_parameters`
 * service, latched `parameter_descriptions` and `parameter_updates`, the config mirrored on the
 * parameter server) but hands the callback the request merged into the current config, unclamped;
 * the callback accepts it or refuses it, and a refused request changes nothing: the response,
 * `parameter_updates` and the parameter server keep the previous configuration.
 */
#pragma once

#include <dynamic_reconfigure/ConfigDescription.h>
#include <dynamic_reconfigure/Reconfigure.h>
#include <ros/ros.h>

#include <boost/thread/recursive_mutex.hpp>
#include <functional>
#include <string>

namespace tabletop
{

template <class ConfigT>
class StrictReconfigureServer
{
public:
  /// \brief Decides on a candidate configuration (the current one with the request applied,
  /// unclamped). Returns true to adopt it; false to refuse it (the candidate is then discarded).
  using Callback = std::function<bool(ConfigT& candidate)>;

  /// \brief Serves in nh's namespace with `initial` in force (not passed to the callback: the
  /// caller validated it). The callback runs under `mutex`.
  StrictReconfigureServer(boost::recursive_mutex& mutex, const ros::NodeHandle& nh, const ConfigT& initial,
                          Callback callback)
      : mutex_(mutex), nh_(nh), callback_(std::move(callback)), config_(initial)
  {
    boost::recursive_mutex::scoped_lock lock(mutex_);
    descriptions_ = nh_.advertise<dynamic_reconfigure::ConfigDescription>("parameter_descriptions", 1, true);
    updates_ = nh_.advertise<dynamic_reconfigure::Config>("parameter_updates", 1, true);
    dynamic_reconfigure::ConfigDescription description = ConfigT::__getDescriptionMessage__();
    ConfigT::__getMax__().__toMessage__(description.max, ConfigT::__getParamDescriptions__(),
                                        ConfigT::__getGroupDescriptions__());
    ConfigT::__getMin__().__toMessage__(description.min, ConfigT::__getParamDescriptions__(),
                                        ConfigT::__getGroupDescriptions__());
    ConfigT::__getDefault__().__toMessage__(description.dflt, ConfigT::__getParamDescriptions__(),
                                            ConfigT::__getGroupDescriptions__());
    descriptions_.publish(description);
    publish();
    service_ = nh_.advertiseService("set_parameters", &StrictReconfigureServer::onSetParameters, this);
  }

  StrictReconfigureServer(const StrictReconfigureServer&) = delete;
  StrictReconfigureServer& operator=(const StrictReconfigureServer&) = delete;

  /// \brief The configuration in force.
  ConfigT config() const
  {
    boost::recursive_mutex::scoped_lock lock(mutex_);
    return config_;
  }

private:
  bool onSetParameters(dynamic_reconfigure::Reconfigure::Request& req, dynamic_reconfigure::Reconfigure::Response& rsp)
  {
    boost::recursive_mutex::scoped_lock lock(mutex_);
    ConfigT candidate = config_;
    // false: the request names a parameter this config does not have (the generated code logs it).
    const bool known = candidate.__fromMessage__(req.config);
    if (!known)
      ROS_ERROR(
          "%s: reconfigure refused: the request names a parameter that does not exist; the previous "
          "configuration stays in force",
          nh_.getNamespace().c_str());
    if (known && callback_(candidate))
    {
      config_ = candidate;
      publish();
    }
    config_.__toMessage__(rsp.config);
    return true;
  }

  void publish()
  {
    config_.__toServer__(nh_);
    dynamic_reconfigure::Config msg;
    config_.__toMessage__(msg);
    updates_.publish(msg);
  }

  boost::recursive_mutex& mutex_;
  ros::NodeHandle nh_;
  Callback callback_;
  ConfigT config_;
  ros::Publisher descriptions_;
  ros::Publisher updates_;
  ros::ServiceServer service_;
};

}  // namespace tabletop
