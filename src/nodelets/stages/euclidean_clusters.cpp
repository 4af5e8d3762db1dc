// tabletop_segmentation/EuclideanClusters: ~input (PolygonalPrism's ~output) + ~table (TableHull's
// ~table) [+ ~full_resolution (the original input cloud) when ~use_full_resolution], same stamp ->
// ~objects, ~biggest, ~labels, ~centroids, ~biggest_centroid, ~markers, ~output (the clustered points).
#include <geometry_msgs/PointStamped.h>
#include <geometry_msgs/PoseArray.h>
#include <pcl/common/io.h>
#include <tabletop_segmentation/ClustersConfig.h>
#include <tabletop_segmentation/pipeline.h>
#include <tabletop_segmentation/stages.h>
#include <tabletop_segmentation/work_budget.h>
#include <visualization_msgs/MarkerArray.h>

#include <atomic>
#include <pluginlib/class_list_macros.hpp>

#include "nodelets/final_outputs.h"
#include "nodelets/stage_nodelet.h"

namespace tabletop
{

/// \brief Clusters stage: Euclidean clusters + refinement (tabletop::clusterObjects), labels carried
/// back to the full-resolution input and object properties (tabletop::computeObjects). Without the
/// full-resolution input, labels and indices refer to ~input. Labels go back through the voxel
/// index (tabletop::propagateLabels, as in the composite) when ~input and ~full_resolution carry
/// the lineage of one VoxelGrid run of this manager (see VoxelLineage); otherwise (voxels from
/// another nodelet, or over the wire) by a grid lookup (tabletop::propagateLabelsByGrid), which
/// gives the same labels for the same grid.
///
/// The voxel grid leaf sizes (for the label propagation) and the prism's height_min (labels need
/// 0.5 * height_min above the table, as in TabletopPipeline) are read, cached, from the sibling
/// stages' namespaces ~voxel_grid_ns (default "voxel_grid") and ~prism_ns (default "prism"),
/// which their dynamic_reconfigure servers keep up to date.
class EuclideanClustersNodelet : public StageNodelet
{
protected:
  void initParams() override
  {
    params_ = makeParams<ClusterParams, tabletop_segmentation::ClustersConfig>("clusters");
    pnh_->param("use_full_resolution", use_full_resolution_, false);
    pnh_->param<std::string>("voxel_grid_ns", voxel_grid_ns_, "voxel_grid");
    pnh_->param<std::string>("prism_ns", prism_ns_, "prism");
  }
  void advertiseOutputs() override
  {
    out_ = advertiseFinalOutputs();
    output_pub_ = advertiseOutput<CloudMessage>("output");
  }
  void subscribe() override
  {
    if (use_full_resolution_)
      sync3_.start(*pnh_, "input", "table", "full_resolution", queue_size_, approximate_sync_,
                   [this](const CloudMessageConstPtr& c, const tabletop_segmentation::TableConstPtr& t,
                          const CloudMessageConstPtr& full) { onInput(c, t, full); });
    else
      sync2_.start(*pnh_, "input", "table", queue_size_, approximate_sync_,
                   [this](const CloudMessageConstPtr& c, const tabletop_segmentation::TableConstPtr& t)
                   { onInput(c, t, CloudMessageConstPtr()); });
  }
  void unsubscribe() override
  {
    sync2_.stop();
    sync3_.stop();
  }
  void addDiagnostics(diagnostic_updater::Updater& updater) override
  {
    if (!use_full_resolution_) return;
    updater.add(
        "labels",
        [this](diagnostic_updater::DiagnosticStatusWrapper& stat)
        {
          stat.summary(diagnostic_msgs::DiagnosticStatus::OK, "full-resolution labels");
          stat.add("frames labelled through the voxel index (one voxel grid run, in this manager)", by_index_.load());
          stat.add("frames labelled by a grid lookup (voxels from elsewhere, or over the wire)", by_grid_.load());
        });
  }

private:
  /// The voxel grid's leaf sizes and the prism's height_min, from the sibling namespaces.
  void siblingParams(VoxelGridParams& grid, double& height_min)
  {
    ros::NodeHandle parent(*nh_);
    parent.getParamCached(voxel_grid_ns_ + "/leaf_x", grid.leaf_x);
    parent.getParamCached(voxel_grid_ns_ + "/leaf_y", grid.leaf_y);
    parent.getParamCached(voxel_grid_ns_ + "/leaf_z", grid.leaf_z);
    height_min = PrismParams().height_min;
    parent.getParamCached(prism_ns_ + "/height_min", height_min);
  }

  void onInput(const CloudMessageConstPtr& msg, const tabletop_segmentation::TableConstPtr& table,
               const CloudMessageConstPtr& full)
  {
    FrameTimer timer(stats_);
    traceMark("clusters", msg->header);
    publishAddress(*msg, true);
    const ClusterParams p = params_->get();
    TablePlane plane;
    TableHull hull;
    fromTableMessage(*table, plane, hull);
    AnyCloud in, full_cloud;
    // An unreadable full-resolution cloud is the input the voxel grid refused (it passes it on so that
    // this stage says "invalid input" too); the voxel grid warned about it already.
    if (!resolveInput(*msg, in) || (full && !resolveCloud(*full, layout_request_, full_cloud).empty()))
    {
      publishEmptyFrame(msg->header, "invalid input");
      timer.done(true);
      return;
    }
    bool done = false;
    visitNormalTypes(
        in,
        [&](const auto& cloud)
        {
          using PointNT = typename std::decay_t<decltype(*cloud)>::PointType;
          std::vector<std::vector<int>> clusters;
          std::string over_budget;
          if (plane.found)
          {
            try
            {
              clusters = clusterObjects(*cloud, std::vector<int>(), p, &plane);
            }
            catch (const OverBudget& e)  // an empty result that says why (work_budget.h)
            {
              over_budget = e.what();
              warnFrame(over_budget);
            }
          }
          traceMark("clusters_clustered", msg->header);
          std::vector<uint32_t> voxel_labels(cloud->size(), 0u);
          for (std::size_t k = 0; k < clusters.size(); ++k)
            for (int i : clusters[k]) voxel_labels[i] = static_cast<uint32_t>(k + 1);
          const auto num = static_cast<uint32_t>(clusters.size());
          const std::string status = !plane.found           ? noTableStatus(plane.reason, false)
                                     : !over_budget.empty() ? over_budget
                                     : num == 0             ? "ok (no objects)"
                                                            : "ok";

          if (output_pub_.getNumSubscribers() > 0)
          {
            std::vector<int> clustered;
            for (const auto& c : clusters) clustered.insert(clustered.end(), c.begin(), c.end());
            auto points = boost::make_shared<pcl::PointCloud<PointNT>>();
            pcl::copyPointCloud(*cloud, clustered, *points);
            output_pub_.publish(
                CloudMessageConstPtr(makeCloudMessage<PointNT>(msg->header, CloudConstPtr<PointNT>(points))));
          }

          if (!full)
          {
            const std::vector<ObjectInfo> objects = computeObjects(*cloud, voxel_labels, num, plane, hull);
            out_.publish<PointNT>(msg->header, cloud, voxel_labels, objects, plane, hull, status, table->inlier_count);
            done = true;
            return;
          }
          VoxelGridParams grid;
          double height_min = 0;
          siblingParams(grid, height_min);
          done = visitInputTypes(
              full_cloud,
              [&](const auto& input)
              {
                using PointT = typename std::decay_t<decltype(*input)>::PointType;
                std::vector<uint32_t> labels;
                const float min_height = static_cast<float>(0.5 * height_min);
                const VoxelLineage& voxels = msg->lineage;
                if (full->lineage.pairs(voxels, cloud->size(), input->size()))
                {
                  // Both come from one voxel grid run in this manager: labels through the voxel index.
                  std::vector<uint32_t> run_labels(voxels.voxel_count, 0u);
                  for (std::size_t i = 0; i < voxel_labels.size(); ++i)
                  {
                    const int v = voxels.voxelOf(i);
                    if (v >= 0 && voxel_labels[i] != 0) run_labels[v] = voxel_labels[i];
                  }
                  propagateLabels(*input, *full->lineage.map, run_labels, plane, min_height, labels);
                  ++by_index_;
                }
                else
                {
                  propagateLabelsByGrid(*input, *cloud, voxel_labels, grid, plane, min_height, labels);
                  ++by_grid_;
                }
                traceMark("clusters_labelled", msg->header);
                const std::vector<ObjectInfo> objects = computeObjects(*input, labels, num, plane, hull);
                traceMark("clusters_objects", msg->header);
                // Only the full-resolution input tells an empty input from one without valid points.
                out_.publish<PointT>(msg->header, input, labels, objects, plane, hull,
                                     !plane.found && input->empty() ? noTableStatus(plane.reason, true) : status,
                                     table->inlier_count);
                traceMark("clusters_out", msg->header);
              });
        });
    if (!done)
    {
      warnFrame("clusters: unexpected input types " + describe(in) + " / " + describe(full_cloud) +
                " (expected a cloud with normals and a full-resolution cloud without)");
      publishEmptyFrame(msg->header, "invalid input");
    }
    timer.done(!done);
  }

  void publishEmptyFrame(const std_msgs::Header& header, const std::string& status)
  {
    out_.publishEmpty(header, status);
    output_pub_.publish(CloudMessageConstPtr(
        makeCloudMessage<pcl::PointNormal>(header, boost::make_shared<pcl::PointCloud<pcl::PointNormal>>())));
  }

  std::unique_ptr<ReconfigurableParams<ClusterParams, tabletop_segmentation::ClustersConfig>> params_;
  bool use_full_resolution_ = false;
  std::atomic<uint64_t> by_index_{0}, by_grid_{0};
  std::string voxel_grid_ns_, prism_ns_;
  SyncedInputs2<CloudMessage, tabletop_segmentation::Table> sync2_;
  SyncedInputs3<CloudMessage, tabletop_segmentation::Table, CloudMessage> sync3_;
  FinalOutputs out_;
  ros::Publisher output_pub_;
};

}  // namespace tabletop

PLUGINLIB_EXPORT_CLASS(tabletop::EuclideanClustersNodelet, nodelet::Nodelet)
