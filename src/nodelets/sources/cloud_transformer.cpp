// tabletop_segmentation/CloudTransformer (library tabletop_frames_nodelets, frames_plugins.xml):
//
// tabletop_segmentation/CloudTransformer: ~input (PointCloud2, any supported layout) -> ~output,
//   the same cloud in ~target_frame (tf2 at the cloud's stamp, waiting at most ~tf_timeout wall
//   seconds without blocking, in order; frames without a transform are dropped, warned about and
//   counted in diagnostics).
//   Lazy (~lazy, default true). Put it in front of the composite or the chain to run the pipeline
//   in a robot frame (then plane axis_mode fixed, axis = the frame's up).
#include <diagnostic_updater/diagnostic_updater.h>
#include <nodelet/nodelet.h>
#include <nodelet_topic_tools/nodelet_lazy.h>
#include <ros/ros.h>
#include <std_srvs/Empty.h>
#include <std_srvs/Trigger.h>
#include <tabletop_segmentation/cloud_message.h>
#include <tabletop_segmentation/fusion.h>

#include <boost/make_shared.hpp>
#include <memory>
#include <mutex>
#include <pluginlib/class_list_macros.hpp>
#include <stdexcept>
#include <string>

#include "nodelets/cloud_subscriber.h"
#include "nodelets/lazy_input.h"
#include "nodelets/pointcloud2_decoder.h"
#include "nodelets/transform_gate.h"

namespace tabletop
{

/// \brief ~input -> ~output in ~target_frame (see the file comment).
class CloudTransformerNodelet : public LazyInputNodelet
{
public:
  ~CloudTransformerNodelet() override
  {
    diagnostics_timer_.stop();
    sub_.shutdown();
  }

protected:
  void onInit() override
  {
    NodeletLazy::onInit();
    try
    {
      layout_ = readLayoutParam(*pnh_, getName());
      pnh_->param("queue_size", queue_size_, queue_size_);
      if (queue_size_ < 1) throw std::invalid_argument("~queue_size must be >= 1");
      gate_.init(*nh_, *pnh_, getName());
      if (gate_.targetFrame().empty()) throw std::invalid_argument("~target_frame is required");
    }
    catch (const std::exception& e)
    {
      NODELET_FATAL_STREAM(getName() << ": " << e.what() << "; the nodelet does nothing");
      return;
    }
    pub_ = advertise<CloudMessage>(*pnh_, "output", queue_size_);
    updater_ = std::make_unique<diagnostic_updater::Updater>(*nh_, *pnh_, getName());
    updater_->setHardwareID("none");
    updater_->add("tf", &gate_, &TransformGate::report);
    addInputDiagnostics(*updater_);
    diagnostics_timer_ =
        pnh_->createWallTimer(ros::WallDuration(1.0), [this](const ros::WallTimerEvent&) { updater_->force_update(); });
    onInitPostProcess();
  }

  void subscribe() override
  {
    sub_ = subscribeCloud(*pnh_, "input", queue_size_, [this](const CloudMessageConstPtr& m) { onCloud(m); });
  }
  void unsubscribe() override { sub_.shutdown(); }

private:
  void onCloud(const CloudMessageConstPtr& msg)
  {
    gate_.apply(msg, layout_,
                [this](const CloudMessageConstPtr& out)
                {
                  if (out) pub_.publish(out);
                });
  }

  TransformGate gate_;
  LayoutRequest layout_;
  int queue_size_ = 10;
  ros::Subscriber sub_;
  ros::Publisher pub_;
  std::unique_ptr<diagnostic_updater::Updater> updater_;
  ros::WallTimer diagnostics_timer_;
};

}  // namespace tabletop

PLUGINLIB_EXPORT_CLASS(tabletop::CloudTransformerNodelet, nodelet::Nodelet)
