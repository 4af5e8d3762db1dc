// tabletop_segmentation/PolygonalPrism: ~input (cloud with normals, the plane's input) + ~table
// (TableHull's ~table), same stamp -> ~output (points above the table inside the hull), ~indices.
#include <pcl/common/io.h>
#include <pcl_msgs/PointIndices.h>
#include <tabletop_segmentation/PrismConfig.h>
#include <tabletop_segmentation/stages.h>

#include <pluginlib/class_list_macros.hpp>

#include "nodelets/final_outputs.h"
#include "nodelets/stage_nodelet.h"

namespace tabletop
{

/// \brief Polygonal prism stage (tabletop::extractPrism): the points between height_min and
/// height_max above the table whose projection lies inside the hull.
class PolygonalPrismNodelet : public StageNodelet
{
protected:
  void initParams() override { params_ = makeParams<PrismParams, tabletop_segmentation::PrismConfig>("prism"); }
  void advertiseOutputs() override
  {
    output_pub_ = advertiseOutput<CloudMessage>("output");
    indices_pub_ = advertiseOutput<pcl_msgs::PointIndices>("indices");
  }
  void subscribe() override
  {
    sync_.start(*pnh_, "input", "table", queue_size_, approximate_sync_,
                [this](const CloudMessageConstPtr& c, const tabletop_segmentation::TableConstPtr& t)
                { onInput(c, t); });
  }
  void unsubscribe() override { sync_.stop(); }

private:
  void onInput(const CloudMessageConstPtr& msg, const tabletop_segmentation::TableConstPtr& table)
  {
    FrameTimer timer(stats_);
    traceMark("prism", msg->header);
    publishAddress(*msg, true);
    const PrismParams p = params_->get();
    TablePlane plane;
    TableHull hull;
    fromTableMessage(*table, plane, hull);
    std::vector<int> above;
    CloudMessagePtr out;
    AnyCloud in;
    if (resolveInput(*msg, in) &&
        !visitNormalTypes(in,
                          [&](const auto& cloud)
                          {
                            using PointNT = typename std::decay_t<decltype(*cloud)>::PointType;
                            if (plane.found && hull.valid()) above = extractPrism(*cloud, plane, hull, p);
                            auto result = boost::make_shared<pcl::PointCloud<PointNT>>();
                            pcl::copyPointCloud(*cloud, above, *result);
                            result->header = cloud->header;
                            out = makeCloudMessage<PointNT>(msg->header, CloudConstPtr<PointNT>(result));
                            out->lineage = msg->lineage.select(above);
                          }))
      warnFrame("prism: input of type " + describe(in) + " has no normals (expected NormalEstimation's ~output)");
    const bool bad = !out;
    if (!out)
      out = makeCloudMessage<pcl::PointNormal>(msg->header, boost::make_shared<pcl::PointCloud<pcl::PointNormal>>());

    auto indices = boost::make_shared<pcl_msgs::PointIndices>();
    indices->header = msg->header;
    indices->indices.assign(above.begin(), above.end());
    publishAddress(*out, false);
    output_pub_.publish(CloudMessageConstPtr(out));
    indices_pub_.publish(indices);
    timer.done(bad);
  }

  std::unique_ptr<ReconfigurableParams<PrismParams, tabletop_segmentation::PrismConfig>> params_;
  SyncedInputs2<CloudMessage, tabletop_segmentation::Table> sync_;
  ros::Publisher output_pub_, indices_pub_;
};

}  // namespace tabletop

PLUGINLIB_EXPORT_CLASS(tabletop::PolygonalPrismNodelet, nodelet::Nodelet)
