/**
 * \file lazy_input.h
 * \brief LazyInputNodelet: nodelet_topic_tools::NodeletLazy with the "input" diagnostics task
 * that every lazy nodelet of the package reports (stages and the cloud transformer).
 */
#pragma once

#include <diagnostic_updater/diagnostic_updater.h>
#include <nodelet_topic_tools/nodelet_lazy.h>

namespace tabletop
{

class LazyInputNodelet : public nodelet_topic_tools::NodeletLazy
{
protected:
  /// Whether the input is subscribed now (always once ~lazy is false and onInit has ended).
  bool inputSubscribed()
  {
    boost::mutex::scoped_lock lock(connection_mutex_);
    return connection_status_ == nodelet_topic_tools::SUBSCRIBED;
  }

  /// Adds the "input" task: whether the (lazy) input is subscribed, which is what a test waits
  /// on before it starts a paused bag (a bag started earlier loses its first frames).
  void addInputDiagnostics(diagnostic_updater::Updater& updater)
  {
    updater.add("input",
                [this](diagnostic_updater::DiagnosticStatusWrapper& stat)
                {
                  const bool on = inputSubscribed();
                  stat.summary(diagnostic_msgs::DiagnosticStatus::OK, on ? "subscribed" : "not subscribed (lazy)");
                  stat.add("subscribed", on ? 1 : 0);
                });
  }
};

}  // namespace tabletop
