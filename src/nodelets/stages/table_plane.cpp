// tabletop_segmentation/TablePlane: ~input (cloud with normals) -> ~inliers (pcl_msgs/PointIndices),
// ~model (pcl_msgs/ModelCoefficients), ~output (the inlier points), ~table (tabletop_segmentation/Table,
// no hull yet).
#include <pcl/common/io.h>
#include <pcl_msgs/ModelCoefficients.h>
#include <pcl_msgs/PointIndices.h>
#include <tabletop_segmentation/PlaneConfig.h>
#include <tabletop_segmentation/stages.h>

#include <pluginlib/class_list_macros.hpp>

#include "nodelets/final_outputs.h"
#include "nodelets/stage_nodelet.h"

namespace tabletop
{

/// \brief Table plane stage: RANSAC with the normal-parallel-plane model (tabletop::segmentTablePlane).
class TablePlaneNodelet : public StageNodelet
{
protected:
  void initParams() override { params_ = makeParams<PlaneParams, tabletop_segmentation::PlaneConfig>("plane"); }
  void advertiseOutputs() override
  {
    inliers_pub_ = advertiseOutput<pcl_msgs::PointIndices>("inliers");
    model_pub_ = advertiseOutput<pcl_msgs::ModelCoefficients>("model");
    output_pub_ = advertiseOutput<CloudMessage>("output");
    table_pub_ = advertiseOutput<tabletop_segmentation::Table>("table");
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
    traceMark("plane", msg->header);
    publishAddress(*msg, true);
    const PlaneParams p = params_->get();
    TablePlane plane;
    CloudMessagePtr out;
    AnyCloud in;
    if (resolveInput(*msg, in) &&
        !visitNormalTypes(in,
                          [&](const auto& cloud)
                          {
                            using PointNT = typename std::decay_t<decltype(*cloud)>::PointType;
                            plane = segmentTablePlane(*cloud, p);
                            if (cloud->empty())
                              plane.reason = "no valid points";  // the pipeline's words when nothing reaches the plane
                            auto inliers = boost::make_shared<pcl::PointCloud<PointNT>>();
                            if (plane.found) pcl::copyPointCloud(*cloud, plane.inliers, *inliers);
                            inliers->header = cloud->header;
                            out = makeCloudMessage<PointNT>(msg->header, CloudConstPtr<PointNT>(inliers));
                          }))
      warnFrame("plane: input of type " + describe(in) + " has no normals (run NormalEstimation first)");
    const bool bad = !out;
    if (!out)
      out = makeCloudMessage<pcl::PointNormal>(msg->header, boost::make_shared<pcl::PointCloud<pcl::PointNormal>>());
    if (!bad && !plane.found && !plane.reason.empty()) warnFrame("plane: no table: " + plane.reason);

    auto indices = boost::make_shared<pcl_msgs::PointIndices>();
    indices->header = msg->header;
    indices->indices.assign(plane.inliers.begin(), plane.inliers.end());
    auto model = boost::make_shared<pcl_msgs::ModelCoefficients>();
    model->header = msg->header;
    if (plane.found) model->values.assign(plane.coefficients.data(), plane.coefficients.data() + 4);
    auto table = boost::make_shared<tabletop_segmentation::Table>(toTableMessage(msg->header, plane, TableHull()));

    inliers_pub_.publish(indices);
    model_pub_.publish(model);
    publishAddress(*out, false);
    output_pub_.publish(CloudMessageConstPtr(out));
    table_pub_.publish(table);
    timer.done(bad);
  }

  std::unique_ptr<ReconfigurableParams<PlaneParams, tabletop_segmentation::PlaneConfig>> params_;
  ros::Subscriber sub_;
  ros::Publisher inliers_pub_, model_pub_, output_pub_, table_pub_;
};

}  // namespace tabletop

PLUGINLIB_EXPORT_CLASS(tabletop::TablePlaneNodelet, nodelet::Nodelet)
