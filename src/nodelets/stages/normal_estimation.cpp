// tabletop_segmentation/NormalEstimation: ~input (xyz / xyzrgb / xyzi) -> ~output (the same points with
// normals: PointNormal / PointXYZRGBNormal / PointXYZINormal). Normals face the cloud's sensor origin,
// or with ~viewpoint_frame the origin of that frame at the cloud's stamp (tf2; see ViewpointSource).
#include <tabletop_segmentation/NormalsConfig.h>
#include <tabletop_segmentation/stages.h>

#include <pluginlib/class_list_macros.hpp>

#include "nodelets/stage_nodelet.h"
#include "nodelets/transform_gate.h"

namespace tabletop
{

/// \brief Normal estimation stage (tabletop::estimateNormals). Neighbours are searched among the
/// stage's own input points (use_full_resolution_surface is honoured by the composite nodelet only).
class NormalEstimationNodelet : public StageNodelet
{
protected:
  void initParams() override
  {
    params_ = makeParams<NormalParams, tabletop_segmentation::NormalsConfig>("normals");
    viewpoint_.init(*nh_, *pnh_, getName());  // ~viewpoint_frame; throws for a bad ~tf_timeout
  }
  void addDiagnostics(diagnostic_updater::Updater& updater) override
  {
    if (!viewpoint_.frame().empty()) updater.add("viewpoint", &viewpoint_, &ViewpointSource::report);
  }
  void advertiseOutputs() override { pub_ = advertiseOutput<CloudMessage>("output"); }
  void subscribe() override
  {
    sub_ = subscribeCloud(*pnh_, "input", queue_size_, [this](const CloudMessageConstPtr& m) { onCloud(m); });
  }
  void unsubscribe() override { sub_.shutdown(); }

private:
  void onCloud(const CloudMessageConstPtr& in_msg)
  {
    // ~viewpoint_frame: the viewpoint from tf2, or the frame is dropped (warned, counted).
    viewpoint_.apply(in_msg, layout_request_,
                     [this, in_msg](const CloudMessageConstPtr& msg)
                     {
                       if (msg) process(in_msg, msg);
                     });
  }

  void process(const CloudMessageConstPtr& in_msg, const CloudMessageConstPtr& msg)
  {
    FrameTimer timer(stats_);
    traceMark("normals", msg->header);
    publishAddress(*msg, true);
    const NormalParams p = params_->get();
    CloudMessagePtr out;
    AnyCloud in;
    if (resolveInput(*msg, in) &&
        !visitInputTypes(in,
                         [&](const auto& cloud)
                         {
                           using PointT = typename std::decay_t<decltype(*cloud)>::PointType;
                           using PointNT = typename WithNormal<PointT>::type;
                           auto result = boost::make_shared<pcl::PointCloud<PointNT>>();
                           estimateNormals(*cloud, p, *result);
                           out = makeCloudMessage<PointNT>(msg->header, CloudConstPtr<PointNT>(result));
                           if (result->size() == cloud->size())  // point i has the normal of input point i
                             out->lineage = in_msg->lineage;
                         }))
      warnFrame("normals: input of type " + describe(in) + " already has normals");
    const bool bad = !out;
    if (!out)
      out = makeCloudMessage<pcl::PointNormal>(msg->header, boost::make_shared<pcl::PointCloud<pcl::PointNormal>>());
    publishAddress(*out, false);
    pub_.publish(CloudMessageConstPtr(out));
    traceMark("normals_out", msg->header);
    timer.done(bad);
  }

  std::unique_ptr<ReconfigurableParams<NormalParams, tabletop_segmentation::NormalsConfig>> params_;
  ViewpointSource viewpoint_;
  ros::Subscriber sub_;
  ros::Publisher pub_;
};

}  // namespace tabletop

PLUGINLIB_EXPORT_CLASS(tabletop::NormalEstimationNodelet, nodelet::Nodelet)
