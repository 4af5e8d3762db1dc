// tabletop_segmentation/VoxelGrid: ~input (PointCloud2, any layout) -> ~output (downsampled cloud) and
// ~full_resolution (the input as converted once here, for the clusters stage's full-resolution labels).
#include <tabletop_segmentation/VoxelGridConfig.h>
#include <tabletop_segmentation/stages.h>

#include <pluginlib/class_list_macros.hpp>

#include "nodelets/stage_nodelet.h"

namespace tabletop
{

/// \brief Voxel grid stage: averages the points of each voxel (tabletop::voxelGrid).
class VoxelGridNodelet : public StageNodelet
{
protected:
  void initParams() override
  {
    params_ = makeParams<VoxelGridParams, tabletop_segmentation::VoxelGridConfig>("voxel_grid");
  }
  void advertiseOutputs() override
  {
    pub_ = advertiseOutput<CloudMessage>("output");
    full_pub_ = advertiseOutput<CloudMessage>("full_resolution");
  }
  void subscribe() override
  {
    sub_ = subscribeCloud(*pnh_, "input", queue_size_, [this](const CloudMessageConstPtr& m) { onCloud(m); });
  }
  void unsubscribe() override { sub_.shutdown(); }

private:
  void onCloud(const CloudMessageConstPtr& msg)
  {
    FrameTimer timer(stats_);
    traceMark("voxel_grid", msg->header);
    publishAddress(*msg, true);
    const VoxelGridParams p = params_->get();
    CloudMessagePtr out;
    AnyCloud in;
    VoxelLineage input_lineage;  // for ~full_resolution: which voxel each input point went into
    if (resolveInput(*msg, in) &&
        !visitInputTypes(in,
                         [&](const auto& cloud)
                         {
                           using PointT = typename std::decay_t<decltype(*cloud)>::PointType;
                           auto result = boost::make_shared<VoxelGridResult<PointT>>();
                           voxelGrid(*cloud, p, *result);
                           out = makeCloudMessage<PointT>(msg->header, CloudConstPtr<PointT>(result, &result->cloud));
                           out->lineage.role = VoxelLineage::Role::voxels;
                           out->lineage.run = result;
                           out->lineage.voxel_count = result->cloud.size();
                           input_lineage = out->lineage;
                           input_lineage.role = VoxelLineage::Role::input;
                           input_lineage.map =
                               boost::shared_ptr<const std::vector<int>>(result, &result->point_to_voxel);
                         }))
      warnFrame("voxel grid: input of type " + describe(in) + " has normals; expected xyz, xyzrgb or xyzi");
    const bool bad = !out;
    if (!out) out = makeCloudMessage<pcl::PointXYZ>(msg->header, boost::make_shared<pcl::PointCloud<pcl::PointXYZ>>());
    publishAddress(*out, false);
    pub_.publish(CloudMessageConstPtr(out));
    traceMark("voxel_grid_out", msg->header);
    if (full_pub_.getNumSubscribers() > 0)
    {
      if (bad)
        full_pub_.publish(msg);  // the unreadable input itself: the clusters stage then says "invalid input" too
      else
      {
        // The very same cloud (no copy), with the voxel of each point for the clusters stage.
        auto full = boost::make_shared<CloudMessage>();
        full->header = msg->header;
        full->cloud = in;
        full->lineage = input_lineage;
        full_pub_.publish(CloudMessageConstPtr(full));
      }
    }
    timer.done(bad);
  }

  std::unique_ptr<ReconfigurableParams<VoxelGridParams, tabletop_segmentation::VoxelGridConfig>> params_;
  ros::Subscriber sub_;
  ros::Publisher pub_, full_pub_;
};

}  // namespace tabletop

PLUGINLIB_EXPORT_CLASS(tabletop::VoxelGridNodelet, nodelet::Nodelet)
