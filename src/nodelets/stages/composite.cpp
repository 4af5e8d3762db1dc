// tabletop_segmentation/TabletopSegmentation: a whole step list in one nodelet
// (tabletop::TabletopPipeline). ~input -> the final outputs (~objects, ~biggest, ~labels, ~centroids,
// ~biggest_centroid, ~markers) and the intermediates under ~<stage>/... (voxel_grid/output,
// crop/output, normals/output, plane/{output,inliers,model,table}, hull/{output,polygon,table},
// prism/{output,indices}). ~pipeline: the step list (config/pipelines/*.yaml; default: the list of
// config/tabletop.yaml's stages); each step's parameters are reconfigurable in ~<step name>/.
#include <geometry_msgs/PointStamped.h>
#include <geometry_msgs/PolygonStamped.h>
#include <geometry_msgs/PoseArray.h>
#include <pcl/common/io.h>
#include <pcl_msgs/ModelCoefficients.h>
#include <pcl_msgs/PointIndices.h>
#include <tabletop_segmentation/pipeline.h>
#include <visualization_msgs/MarkerArray.h>

#include <pluginlib/class_list_macros.hpp>

#include "nodelets/final_outputs.h"
#include "nodelets/planning_outputs.h"
#include "nodelets/segment_service.h"
#include "nodelets/stage_nodelet.h"
#include "nodelets/step_params_ros.h"
#include "nodelets/transform_gate.h"

namespace tabletop
{

/// \brief The composite nodelet: same outputs and parameters as the chain, in one callback.
class TabletopSegmentationNodelet : public StageNodelet
{
protected:
  void initParams() override
  {
    std::string target_frame;
    pnh_->param<std::string>("target_frame", target_frame, "");
    if (!target_frame.empty())
    {
      frames_.init(*nh_, *pnh_, getName());  // throws std::invalid_argument for a bad ~tf_timeout
      use_frames_ = true;
    }
    // ~viewpoint_frame (unused when empty): the same tf listener as ~target_frame's.
    viewpoint_.init(*nh_, *pnh_, getName(), frames_.listener());
    steps_ = loadStepListParam(*pnh_);                    // throws InvalidParameter naming the step
    PlanningParams planning = readPlanningParams(*pnh_);  // throws InvalidParameter
    appendDeprecatedSteps(planning);
    if (!layout_request_.automatic) steps_.check(layout_request_.layout);
    for (const auto& note : steps_.notes()) NODELET_INFO("%s", note.c_str());
    for (const Step& step : steps_.steps())
    {
      step_params_.push_back(makeStepParamsRos(step.type, step.name, ros::NodeHandle(*pnh_, step.name), config_mutex_));
      StepParamsRos* raw = step_params_.back().get();
      startLater([raw] { raw->start(); });
    }
    NODELET_INFO("pipeline: %s", steps_.describe().c_str());
    currentSteps();  // every step's parameters valid together
    planning_ = std::make_shared<PlanningOutputs>(planning);
    // A misspelt key right in ~ (target_frme, a section clustres/) would be ignored: refuse it. Known
    // here: the nodelet's own parameters, the list, each step's namespace, the default list's stage
    // sections (a config for another list), and the planning outputs'.
    std::vector<std::string> known = nodeletParameterNames();
    for (const char* k : {"pipeline", "primitives", "track_ids", "meshes", "primitive", "tracker", "mesh",
                          "segment_timeout", "find_objects", "segment"})
      known.push_back(k);
    for (const Step& step : steps_.steps()) known.push_back(step.name);
    const StepList default_list = StepList::defaults();
    for (const Step& step : default_list.steps()) known.push_back(step.name);
    checkNamespaceKeys(*pnh_, known);
  }

  void advertiseOutputs() override
  {
    out_ = advertiseFinalOutputs();
    voxel_pub_ = advertiseOutput<CloudMessage>("voxel_grid/output");
    crop_pub_ = advertiseOutput<CloudMessage>("crop/output");
    normals_pub_ = advertiseOutput<CloudMessage>("normals/output");
    plane_output_pub_ = advertiseOutput<CloudMessage>("plane/output");
    plane_inliers_pub_ = advertiseOutput<pcl_msgs::PointIndices>("plane/inliers");
    plane_model_pub_ = advertiseOutput<pcl_msgs::ModelCoefficients>("plane/model");
    plane_table_pub_ = advertiseOutput<tabletop_segmentation::Table>("plane/table");
    hull_output_pub_ = advertiseOutput<CloudMessage>("hull/output");
    hull_polygon_pub_ = advertiseOutput<geometry_msgs::PolygonStamped>("hull/polygon");
    hull_table_pub_ = advertiseOutput<tabletop_segmentation::Table>("hull/table");
    prism_output_pub_ = advertiseOutput<CloudMessage>("prism/output");
    prism_indices_pub_ = advertiseOutput<pcl_msgs::PointIndices>("prism/indices");
    planningOutputs();
  }

  void subscribe() override
  {
    sub_ = subscribeCloud(*pnh_, "input", queue_size_, [this](const CloudMessageConstPtr& m) { onCloud(m); });
  }
  void unsubscribe() override { sub_.shutdown(); }

private:
  /// ~primitives, ~track_ids and ~meshes (before the steps existed) append the step they stand for
  /// to the list, named after the namespace of its parameters (~primitive/, ~tracker/, ~mesh/), so
  /// old launch files keep working with one implementation; the list's own step wins.
  void appendDeprecatedSteps(PlanningParams& planning)
  {
    struct Old
    {
      bool* on;
      const char* param;
      StepType type;
      const char* name;
      unsigned capability;
    };
    const Old olds[] = {{&planning.primitives, "~primitives", StepType::Primitives, "primitive", kPrimitives},
                        {&planning.track_ids, "~track_ids", StepType::Track, "tracker", kIds},
                        {&planning.meshes, "~meshes", StepType::Mesh, "mesh", kMeshes}};
    for (const Old& old : olds)
    {
      if (!*old.on) continue;
      *old.on = false;
      const char* type = stepTypeInfo(old.type).name;
      if (steps_.provides() & old.capability)
      {
        NODELET_WARN("%s is deprecated and ignored: ~pipeline has a %s step already", old.param, type);
        continue;
      }
      NODELET_WARN(
          "%s is deprecated: add a %s step to ~pipeline (- {name: %s, %s: {}}); appended one now, "
          "its parameters in ~%s/",
          old.param, type, old.name, type, old.name);
      Step step;
      step.type = old.type;
      step.name = old.name;
      step.params = defaultStepParams(old.type);
      steps_.push_back(step);
      try
      {
        steps_.check();
      }
      catch (const InvalidParameter& e)
      {
        throw InvalidParameter(std::string(old.param) + ": " + e.what());
      }
    }
  }

  /// The list with the parameters in force (taken under the lock; checked together).
  StepList currentSteps()
  {
    boost::recursive_mutex::scoped_lock lock(config_mutex_);
    StepList list = steps_;
    for (std::size_t i = 0; i < list.size(); ++i) list.setParams(list[i].name, step_params_[i]->get());
    return list;
  }

  void onCloud(const CloudMessageConstPtr& in_msg)
  {
    // ~viewpoint_frame: normals face that frame's origin (tf2 at the stamp), or the frame is dropped.
    auto withViewpoint = [this](const CloudMessageConstPtr& moved)
    {
      if (moved)
        viewpoint_.apply(moved, layout_request_,
                         [this](const CloudMessageConstPtr& msg)
                         {
                           if (msg) process(msg);
                         });
    };
    // ~target_frame: the cloud is moved into it with tf2 at its stamp (waiting at most ~tf_timeout,
    // not blocking, frames kept in order), or the frame is dropped and counted (warning throttled)
    // when there is no transform.
    if (use_frames_)
      frames_.apply(in_msg, layout_request_, withViewpoint);
    else
      withViewpoint(in_msg);
  }

  void process(const CloudMessageConstPtr& msg)
  {
    FrameTimer timer(stats_);
    publishAddress(*msg, true);
    AnyCloud in;
    bool ok = resolveInput(*msg, in);
    if (ok)
    {
      try
      {
        const TabletopPipeline pipeline(currentSteps());  // the parameters were validated one by one already
        ok = visitInputTypes(in, [&](const auto& cloud) { run(pipeline, msg->header, cloud); });
        if (!ok) warnFrame("composite: input of type " + describe(in) + " has normals; expected xyz, xyzrgb or xyzi");
      }
      catch (const InvalidParameter& e)
      {
        warnFrame(std::string("composite: parameters rejected: ") + e.what());
        ok = false;
      }
    }
    if (!ok) publishEmpty(msg->header);
    timer.done(!ok);
  }

  template <typename PointT>
  void run(const TabletopPipeline& pipeline, const std_msgs::Header& header, const CloudConstPtr<PointT>& cloud)
  {
    using PointNT = typename WithNormal<PointT>::type;
    auto result = boost::make_shared<PipelineResult<PointT>>();
    pipeline.process(std::shared_ptr<const pcl::PointCloud<PointT>>(cloud.get(), [cloud](const void*) {}), *result);
    if (result->status != "ok" && result->status != "ok (no objects)") warnFrame("composite: " + result->status);
    // Intermediates: aliases into the one result object, no copies.
    voxel_pub_.publish(
        CloudMessageConstPtr(makeCloudMessage<PointT>(header, CloudConstPtr<PointT>(result, &result->voxels->cloud))));
    crop_pub_.publish(
        CloudMessageConstPtr(makeCloudMessage<PointT>(header, CloudConstPtr<PointT>(result, result->cropped.get()))));
    normals_pub_.publish(
        CloudMessageConstPtr(makeCloudMessage<PointNT>(header, CloudConstPtr<PointNT>(result, result->normals.get()))));
    if (plane_output_pub_.getNumSubscribers() > 0)
    {
      auto inliers = boost::make_shared<pcl::PointCloud<PointNT>>();
      if (result->plane.found) pcl::copyPointCloud(*result->normals, result->plane.inliers, *inliers);
      plane_output_pub_.publish(
          CloudMessageConstPtr(makeCloudMessage<PointNT>(header, CloudConstPtr<PointNT>(inliers))));
    }
    auto indices = boost::make_shared<pcl_msgs::PointIndices>();
    indices->header = header;
    indices->indices.assign(result->plane.inliers.begin(), result->plane.inliers.end());
    plane_inliers_pub_.publish(indices);
    auto model = boost::make_shared<pcl_msgs::ModelCoefficients>();
    model->header = header;
    if (result->plane.found)
      model->values.assign(result->plane.coefficients.data(), result->plane.coefficients.data() + 4);
    plane_model_pub_.publish(model);
    plane_table_pub_.publish(
        boost::make_shared<tabletop_segmentation::Table>(toTableMessage(header, result->plane, TableHull())));

    auto vertices = boost::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
    for (const auto& v : result->hull.vertices) vertices->push_back(pcl::PointXYZ(v.x(), v.y(), v.z()));
    hull_polygon_pub_.publish(toPolygonMessage(header, result->hull));
    hull_output_pub_.publish(
        CloudMessageConstPtr(makeCloudMessage<pcl::PointXYZ>(header, CloudConstPtr<pcl::PointXYZ>(vertices))));
    hull_table_pub_.publish(
        boost::make_shared<tabletop_segmentation::Table>(toTableMessage(header, result->plane, result->hull)));

    if (prism_output_pub_.getNumSubscribers() > 0)
    {
      auto above = boost::make_shared<pcl::PointCloud<PointNT>>();
      pcl::copyPointCloud(*result->normals, result->above, *above);
      prism_output_pub_.publish(CloudMessageConstPtr(makeCloudMessage<PointNT>(header, CloudConstPtr<PointNT>(above))));
    }
    auto prism_indices = boost::make_shared<pcl_msgs::PointIndices>();
    prism_indices->header = header;
    prism_indices->indices.assign(result->above.begin(), result->above.end());
    prism_indices_pub_.publish(prism_indices);

    const unsigned provided = pipeline.steps().provides();
    StepResults given;
    if (provided & kPrimitives)
    {
      given.primitives = &result->primitives;
      given.table_primitive = &result->table_primitive;
    }
    if (provided & kIds) given.ids = &result->ids;
    if (provided & kMeshes) given.meshes = &result->meshes;
    out_.publish<PointT>(header, cloud, result->labels, result->objects, result->plane, result->hull, result->status,
                         -1, MoreSurfaces{&result->more_planes, &result->more_hulls}, given);
  }

  void publishEmpty(const std_msgs::Header& header)
  {
    auto empty = makeCloudMessage<pcl::PointXYZ>(header, boost::make_shared<pcl::PointCloud<pcl::PointXYZ>>());
    for (ros::Publisher* pub : {&voxel_pub_, &crop_pub_, &hull_output_pub_}) pub->publish(CloudMessageConstPtr(empty));
    auto empty_normals =
        makeCloudMessage<pcl::PointNormal>(header, boost::make_shared<pcl::PointCloud<pcl::PointNormal>>());
    for (ros::Publisher* pub : {&normals_pub_, &plane_output_pub_, &prism_output_pub_})
      pub->publish(CloudMessageConstPtr(empty_normals));
    auto indices = boost::make_shared<pcl_msgs::PointIndices>();
    indices->header = header;
    plane_inliers_pub_.publish(indices);
    prism_indices_pub_.publish(indices);
    auto model = boost::make_shared<pcl_msgs::ModelCoefficients>();
    model->header = header;
    plane_model_pub_.publish(model);
    auto table = boost::make_shared<tabletop_segmentation::Table>(toTableMessage(header, TablePlane(), TableHull()));
    plane_table_pub_.publish(table);
    hull_table_pub_.publish(table);
    auto polygon = boost::make_shared<geometry_msgs::PolygonStamped>();
    polygon->header = header;
    hull_polygon_pub_.publish(polygon);
    out_.publishEmpty(header, "invalid input");
  }

  StepList steps_;  ///< the list's types and names (parameters: step_params_, one per step)
  std::vector<std::unique_ptr<StepParamsRos>> step_params_;
  ros::Subscriber sub_;
  FinalOutputs out_;
  ros::Publisher voxel_pub_, crop_pub_, normals_pub_, plane_output_pub_, plane_inliers_pub_, plane_model_pub_,
      plane_table_pub_, hull_output_pub_, hull_polygon_pub_, hull_table_pub_, prism_output_pub_, prism_indices_pub_;

  TransformGate frames_;  ///< ~target_frame (unused when empty)
  bool use_frames_ = false;
  ViewpointSource viewpoint_;  ///< ~viewpoint_frame (unused when empty)

  // ---- results a robot uses directly: ids, primitives, meshes, label image, ~segment ----
  std::shared_ptr<PlanningOutputs> planning_;
  SegmentService segment_;

public:
  ~TabletopSegmentationNodelet() override
  {
    segment_.stop();  // before the members its requests use go
    out_.on_result = nullptr;
  }

private:
  void planningOutputs()
  {
    planning_->collision_scene = advertiseOutput<visualization_msgs::MarkerArray>("collision_scene");
    planning_->mesh_markers = advertiseOutput<visualization_msgs::MarkerArray>("mesh_markers");
    planning_->label_image = advertiseOutput<sensor_msgs::Image>("label_image");
    out_.planning = planning_;
    out_.on_result = [this](const tabletop_segmentation::ObjectArrayConstPtr& a) { segment_.onResult(a); };
    segment_.start(
        *pnh_, pnh_->resolveName("input"), [this](const CloudMessageConstPtr& m) { onCloud(m); },
        [this](bool on) { holdInput(on); });
  }

  void addDiagnostics(diagnostic_updater::Updater& updater) override
  {
    if (use_frames_) updater.add("tf", &frames_, &TransformGate::report);
    if (!viewpoint_.frame().empty()) updater.add("viewpoint", &viewpoint_, &ViewpointSource::report);
  }
};

}  // namespace tabletop

PLUGINLIB_EXPORT_CLASS(tabletop::TabletopSegmentationNodelet, nodelet::Nodelet)
