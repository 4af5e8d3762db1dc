// tabletop_segmentation/TableHull: ~input (the table's inlier points, TablePlane's ~output) + ~plane
// (TablePlane's ~table), same stamp -> ~polygon (PolygonStamped), ~output (hull vertices as a cloud),
// ~table (Table with the hull and the table frame).
#include <geometry_msgs/PolygonStamped.h>
#include <tabletop_segmentation/HullConfig.h>
#include <tabletop_segmentation/stages.h>

#include <numeric>
#include <pluginlib/class_list_macros.hpp>

#include "nodelets/final_outputs.h"
#include "nodelets/stage_nodelet.h"

namespace tabletop
{

/// \brief Table hull stage (tabletop::computeTableHull), scaled and padded.
class TableHullNodelet : public StageNodelet
{
protected:
  void initParams() override { params_ = makeParams<HullParams, tabletop_segmentation::HullConfig>("hull"); }
  void advertiseOutputs() override
  {
    polygon_pub_ = advertiseOutput<geometry_msgs::PolygonStamped>("polygon");
    output_pub_ = advertiseOutput<CloudMessage>("output");
    table_pub_ = advertiseOutput<tabletop_segmentation::Table>("table");
  }
  void subscribe() override
  {
    sync_.start(*pnh_, "input", "plane", queue_size_, approximate_sync_,
                [this](const CloudMessageConstPtr& c, const tabletop_segmentation::TableConstPtr& t)
                { onInput(c, t); });
  }
  void unsubscribe() override { sync_.stop(); }

private:
  void onInput(const CloudMessageConstPtr& msg, const tabletop_segmentation::TableConstPtr& table_in)
  {
    FrameTimer timer(stats_);
    traceMark("hull", msg->header);
    publishAddress(*msg, true);
    const HullParams p = params_->get();
    TablePlane plane;
    TableHull unused, hull;
    fromTableMessage(*table_in, plane, unused);
    plane.inliers.clear();
    AnyCloud in;
    bool bad = false;
    if (!resolveInput(*msg, in))
      bad = true;
    else if (plane.found)
    {
      if (!visitNormalTypes(in,
                            [&](const auto& cloud)
                            {
                              std::vector<int> all(cloud->size());
                              std::iota(all.begin(), all.end(), 0);
                              hull = computeTableHull(*cloud, all, plane, p);
                              plane.inliers = std::move(all);
                            }))
      {
        warnFrame("hull: input of type " + describe(in) + " has no normals (expected TablePlane's ~output)");
        bad = true;
      }
    }
    if (plane.found && !hull.valid() && !bad) warnFrame("hull: fewer than 3 distinct table points, no hull");

    auto vertices = boost::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
    for (const auto& v : hull.vertices) vertices->push_back(pcl::PointXYZ(v.x(), v.y(), v.z()));
    auto table = boost::make_shared<tabletop_segmentation::Table>(
        toTableMessage(msg->header, plane, hull, table_in->inlier_count));
    if (plane.found && !hull.valid()) table->found = false;  // a plane without a hull is no usable table

    polygon_pub_.publish(toPolygonMessage(msg->header, hull));
    auto out = makeCloudMessage<pcl::PointXYZ>(msg->header, CloudConstPtr<pcl::PointXYZ>(vertices));
    publishAddress(*out, false);
    output_pub_.publish(CloudMessageConstPtr(out));
    table_pub_.publish(table);
    timer.done(bad);
  }

  std::unique_ptr<ReconfigurableParams<HullParams, tabletop_segmentation::HullConfig>> params_;
  SyncedInputs2<CloudMessage, tabletop_segmentation::Table> sync_;
  ros::Publisher polygon_pub_, output_pub_, table_pub_;
};

}  // namespace tabletop

PLUGINLIB_EXPORT_CLASS(tabletop::TableHullNodelet, nodelet::Nodelet)
