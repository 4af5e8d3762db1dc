// tabletop_segmentation/CropBox: ~input -> ~output (points inside the box; passthrough when a box is wide on two axes).
#include <tabletop_segmentation/CropConfig.h>
#include <tabletop_segmentation/stages.h>

#include <pluginlib/class_list_macros.hpp>

#include "nodelets/stage_nodelet.h"

namespace tabletop
{

/// \brief Crop box / passthrough stage (tabletop::cropBox).
class CropBoxNodelet : public StageNodelet
{
protected:
  void initParams() override { params_ = makeParams<CropParams, tabletop_segmentation::CropConfig>("crop"); }
  void advertiseOutputs() override { pub_ = advertiseOutput<CloudMessage>("output"); }
  void subscribe() override
  {
    sub_ = subscribeCloud(*pnh_, "input", queue_size_, [this](const CloudMessageConstPtr& m) { onCloud(m); });
  }
  void unsubscribe() override { sub_.shutdown(); }

private:
  void onCloud(const CloudMessageConstPtr& msg)
  {
    FrameTimer timer(stats_);
    traceMark("crop", msg->header);
    publishAddress(*msg, true);
    const CropParams p = params_->get();
    CloudMessagePtr out;
    AnyCloud in;
    if (resolveInput(*msg, in) &&
        !visitInputTypes(in,
                         [&](const auto& cloud)
                         {
                           using PointT = typename std::decay_t<decltype(*cloud)>::PointType;
                           // A box that keeps every point (the usual wide default on voxel centroids) passes the very
                           // same cloud on: no copy.
                           const std::vector<int> kept = cropBoxIndices(*cloud, p);
                           if (cloud->is_dense && kept.size() == cloud->size())
                           {
                             out = makeCloudMessage<PointT>(msg->header, cloud);
                             out->lineage = msg->lineage;
                             return;
                           }
                           auto result = boost::make_shared<pcl::PointCloud<PointT>>();
                           cropBox(*cloud, p, *result);
                           out = makeCloudMessage<PointT>(msg->header, CloudConstPtr<PointT>(result));
                           if (msg->lineage.role == VoxelLineage::Role::voxels)
                           {
                             if (!p.keep_organized)
                               out->lineage = msg->lineage.select(kept);  // cropBox keeps the points `kept`, in order
                             else
                             {
                               std::vector<int> same(cloud->size(), -1);  // the input's layout, removed points NaN
                               for (int i : kept) same[i] = i;
                               out->lineage = msg->lineage.select(same);
                             }
                           }
                         }))
      warnFrame("crop box: input of type " + describe(in) + " has normals; expected xyz, xyzrgb or xyzi");
    const bool bad = !out;
    if (!out) out = makeCloudMessage<pcl::PointXYZ>(msg->header, boost::make_shared<pcl::PointCloud<pcl::PointXYZ>>());
    publishAddress(*out, false);
    pub_.publish(CloudMessageConstPtr(out));
    timer.done(bad);
  }

  std::unique_ptr<ReconfigurableParams<CropParams, tabletop_segmentation::CropConfig>> params_;
  ros::Subscriber sub_;
  ros::Publisher pub_;
};

}  // namespace tabletop

PLUGINLIB_EXPORT_CLASS(tabletop::CropBoxNodelet, nodelet::Nodelet)
