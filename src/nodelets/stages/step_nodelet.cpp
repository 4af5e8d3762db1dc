// tabletop_segmentation/Step: one step of a step list (~step_type, parameters in the private namespace,
// live in dynamic_reconfigure). ~input -> ~frame: the working cloud, carrying in process the frame of
// everything earlier steps provided (steps.h), so a step never matches two topics by stamp; the next
// step's ~input. A cloud that comes without a frame (the list's first step, or over the wire) starts
// one. ~output: what the step made (the working cloud; plane: the table's inliers; hull: its
// vertices; prism: the points above the table; clusters: the clustered points). Extras, lazily:
// plane ~inliers ~model ~table; hull ~polygon ~table; prism ~indices. With ~final (the list's last
// step) also the final outputs (~objects, ~labels, ~markers, ...), one set per frame, the outputs a
// robot uses directly (~collision_scene, ~mesh_markers, ~label_image: primitives, meshes and ids come
// from the list's primitives, track and mesh steps) and the results on request: the ~segment
// service and the ~find_objects action (segment_service.h). A cloud in a request runs through the
// whole list here, with the parameters every step has now (~chain: the list, set by the loader).
#include <geometry_msgs/PolygonStamped.h>
#include <pcl_msgs/ModelCoefficients.h>
#include <pcl_msgs/PointIndices.h>
#include <ros/names.h>
#include <tabletop_segmentation/steps.h>

#include <pluginlib/class_list_macros.hpp>

#include "nodelets/final_outputs.h"
#include "nodelets/frame_queue.h"
#include "nodelets/segment_service.h"
#include "nodelets/stage_nodelet.h"
#include "nodelets/stages/step_extra_outputs.h"
#include "nodelets/step_params_ros.h"
#include "nodelets/transform_gate.h"

namespace tabletop
{

using step_detail::layoutOf;
using step_detail::toBoost;
using step_detail::toStd;

/// \brief One step of a list as a nodelet: the stage base around tabletop::runStep().
class StepNodelet : public StageNodelet
{
public:
  ~StepNodelet() override
  {
    // The queue's thread ends (after the frame in hand) before the publishers and the service it
    // uses go; then the service's requests, before the members they use.
    viewpoint_.stop();  // a frame waiting for its viewpoint transform gets no answer: the thread ends
    queue_.stop();
    segment_.stop();
    out_.on_result = nullptr;
  }

protected:
  void initParams() override
  {
    std::string type_name;
    if (!pnh_->getParam("step_type", type_name))
      throw InvalidParameter(pnh_->resolveName("step_type") + " is not set (a step type: voxel_grid, crop, ...)");
    const StepTypeInfo* info = findStepType(type_name);
    if (!info) throw InvalidParameter(pnh_->resolveName("step_type") + ": unknown step type '" + type_name + "'");
    const std::string full = getName();
    name_ = full.substr(full.rfind('/') + 1);
    mark_out_ = name_ + "_out";
    type_ = info->type;
    step_.name = name_;
    step_.type = type_;  // (its state, the track step's tracks, lives as long as the nodelet)
    pnh_->param("final", final_, false);
    pnh_->param<std::string>("chain", chain_, "");
    pnh_->param<std::string>("chain_input", chain_input_, "");
    params_ = makeStepParamsRos(type_, name_, *pnh_, config_mutex_);
    StepParamsRos* raw = params_.get();
    startLater([raw] { raw->start(); });
    if (type_ == StepType::Normals)
      viewpoint_.init(*nh_, *pnh_, getName());  // ~viewpoint_frame; throws for a bad ~tf_timeout
  }

  void advertiseOutputs() override
  {
    frame_pub_ = advertiseOutput<CloudMessage>("frame");
    output_pub_ = advertiseOutput<CloudMessage>("output");
    if (type_ == StepType::Plane)
    {
      extras_.inliers_pub = advertiseOutput<pcl_msgs::PointIndices>("inliers");
      extras_.model_pub = advertiseOutput<pcl_msgs::ModelCoefficients>("model");
      extras_.table_pub = advertiseOutput<tabletop_segmentation::Table>("table");
    }
    if (type_ == StepType::Hull)
    {
      extras_.polygon_pub = advertiseOutput<geometry_msgs::PolygonStamped>("polygon");
      extras_.table_pub = advertiseOutput<tabletop_segmentation::Table>("table");
    }
    if (type_ == StepType::Prism) extras_.indices_pub = advertiseOutput<pcl_msgs::PointIndices>("indices");
    if (final_)
    {
      out_ = advertiseFinalOutputs();                       // with a publisher queue (stage_nodelet.h)
      auto planning = std::make_shared<PlanningOutputs>();  // the list's steps fill what is on
      planning->collision_scene = advertiseOutput<visualization_msgs::MarkerArray>("collision_scene");
      planning->mesh_markers = advertiseOutput<visualization_msgs::MarkerArray>("mesh_markers");
      planning->label_image = advertiseOutput<sensor_msgs::Image>("label_image");
      out_.planning = planning;
      out_.on_result = [this](const tabletop_segmentation::ObjectArrayConstPtr& a) { segment_.onResult(a); };
      if (chain_.empty())
        segment_.refuseGivenClouds(pnh_->resolveName("chain") +
                                   " is not set (the list this step ends): only requests without a cloud, for the "
                                   "next one the chain gets");
      segment_.start(
          *pnh_, chain_input_.empty() ? pnh_->resolveName("input") : chain_input_,
          [this](const CloudMessageConstPtr& m) { onGivenCloud(m); }, [this](bool on) { holdInput(on); });
    }
  }

  void addDiagnostics(diagnostic_updater::Updater& updater) override
  {
    updater.add("input queue", this, &StepNodelet::reportQueue);
    if (!viewpoint_.frame().empty()) updater.add("viewpoint", &viewpoint_, &ViewpointSource::report);
  }

  void subscribe() override
  {
    queue_.start(std::size_t(queue_size_),
                 [this](const CloudMessageConstPtr& m)
                 {
                   try
                   {
                     onCloud(m);
                   }
                   catch (const std::exception& e)
                   {
                     NODELET_ERROR("frame %u.%09u: %s", m->header.stamp.sec, m->header.stamp.nsec, e.what());
                   }
                 });
    // The callback only queues the frame (frame_queue.h): roscpp's own queue, which drops without a
    // count, empties as fast as the manager's threads run; its size only covers their delays.
    sub_ = subscribeCloud(*pnh_, "input", uint32_t(std::max(queue_size_, kTransportQueue)),
                          [this](const CloudMessageConstPtr& m)
                          {
                            if (queue_.push(m)) warnDropped();
                          });
  }
  void unsubscribe() override { sub_.shutdown(); }

private:
  static constexpr int kTransportQueue = 100;

  const char* dropReason() const
  {
    return queue_size_ == 1 ? "superseded by a newer frame (~queue_size 1)" : "input queue full while busy";
  }

  /// One warning per 5 s per step naming it, the reason and the total so far.
  void warnDropped()
  {
    const ros::WallTime now = ros::WallTime::now();
    {
      std::lock_guard<std::mutex> lock(warn_mutex_);
      if (!last_drop_warning_.isZero() && (now - last_drop_warning_).toSec() < 5.0) return;
      last_drop_warning_ = now;
    }
    const auto c = queue_.counts();
    NODELET_WARN("%s: frame(s) dropped, %s (~queue_size %d): %llu of %llu so far", name_.c_str(), dropReason(),
                 queue_size_, static_cast<unsigned long long>(c.dropped), static_cast<unsigned long long>(c.in));
  }

  /// Diagnostics task "input queue": every frame that reached the step is done, waiting, in hand or
  /// counted as dropped (in == done + dropped + dropped at stop + waiting + in hand).
  void reportQueue(diagnostic_updater::DiagnosticStatusWrapper& stat)
  {
    const auto c = queue_.counts();
    if (c.dropped > 0)
      stat.summary(diagnostic_msgs::DiagnosticStatus::WARN, std::string("frames dropped: ") + dropReason());
    else
      stat.summary(diagnostic_msgs::DiagnosticStatus::OK, "ok");
    stat.add("capacity", c.capacity);
    stat.add("frames in", c.in);
    stat.add("frames done", c.done);
    stat.add(queue_size_ == 1 ? "frames dropped (superseded)" : "frames dropped (queue full while busy)", c.dropped);
    stat.add("frames dropped (stopping)", c.dropped_stopped);
    stat.add("frames waiting", c.waiting);
    stat.add("frame in hand", c.busy ? 1 : 0);
  }

  void onCloud(const CloudMessageConstPtr& in_msg)
  {
    const CloudMessageConstPtr& msg = in_msg;
    FrameTimer timer(stats_);
    traceMark(name_.c_str(), msg->header);
    publishAddress(*msg, true);
    Step step = step_;
    step.params = params_->get();
    bool done = false;
    if (msg->frame)
    {
      switch (static_cast<PointLayout>(msg->frame_layout))
      {
        case PointLayout::XYZ:
          done = runOn<pcl::PointXYZ>(step, *msg);
          break;
        case PointLayout::XYZRGB:
          done = runOn<pcl::PointXYZRGB>(step, *msg);
          break;
        case PointLayout::XYZI:
          done = runOn<pcl::PointXYZI>(step, *msg);
          break;
      }
    }
    else
    {
      AnyCloud in;
      if (!resolveInput(*msg, in))  // (resolveInput warned with the reason)
        publishStopped(msg->header, "invalid input");
      else if (!visitInputTypes(in,
                                [&](const auto& cloud)
                                {
                                  using PointT = typename std::decay_t<decltype(*cloud)>::PointType;
                                  runAndPublish(step, Frame<PointT>::begin(toStd(cloud)), msg->header);
                                }))
      {
        warnFrame(name_ + ": input of type " + describe(in) + " has normals; a list starts from xyz, xyzrgb or xyzi");
        publishStopped(msg->header, "invalid input");
      }
      else
        done = true;
    }
    timer.done(!done);
  }

  template <typename PointT>
  bool runOn(const Step& step, const CloudMessage& msg)
  {
    // A copy of the frame is a copy of its shared pointers: the points stay where they are.
    Frame<PointT> frame = *static_cast<const Frame<PointT>*>(msg.frame.get());
    runAndPublish(step, std::move(frame), msg.header);
    return true;
  }

  template <typename PointT>
  void runAndPublish(const Step& step, Frame<PointT> frame, const std_msgs::Header& header)
  {
    if (!viewpoint_.frame().empty() && !frame.stopped && frame.points)
    {
      // ~viewpoint_frame: normals face that frame's origin (tf2 at the stamp), or the frame is
      // dropped (warned, counted in the "viewpoint" diagnostics).
      // The queue's thread takes its frames one at a time: it waits for the answer here.
      const CloudMessageConstPtr moved =
          viewpoint_.applyAndWait(makeCloudMessage<PointT>(header, toBoost(frame.points)), layout_request_);
      if (!moved) return;
      const auto* typed = std::get_if<CloudConstPtr<PointT>>(&moved->cloud);
      if (typed && *typed) frame.points = toStd(*typed);
    }
    const bool was_stopped = frame.stopped;
    runStep(step, frame);
    if (frame.stopped && !was_stopped) warnFrame(name_ + ": " + frame.status);
    extras_.publish(type_, frame, header);
    if (final_)
    {
      finishFrame(frame);
      const TablePlane plane = frame.plane ? *frame.plane : TablePlane();
      const TableHull hull = frame.hull ? *frame.hull : TableHull();
      StepResults given;
      given.primitives = frame.primitives.get();
      given.table_primitive = frame.table_primitive.get();
      given.ids = frame.ids.get();
      given.meshes = frame.meshes.get();
      out_.publish<PointT>(header, toBoost(frame.input), *frame.labels, *frame.objects, plane, hull, frame.status, -1,
                           MoreSurfaces{frame.more_planes.get(), frame.more_hulls.get()}, given);
    }
    auto out = boost::make_shared<CloudMessage>();
    out->header = header;
    if (frame.normals)
      out->cloud = toBoost(frame.normals);
    else
      out->cloud = toBoost(frame.points);
    out->frame_layout = static_cast<int>(layoutOf<PointT>());
    auto held = std::make_shared<const Frame<PointT>>(std::move(frame));
    out->frame = held;
    publishAddress(*out, false);
    frame_pub_.publish(CloudMessageConstPtr(out));
    publishOutput(*held, out);
    traceMark(mark_out_.c_str(), header);
  }

  /// ~output: what the step made, as the fixed-stage nodelets publish it (the table's inliers, the
  /// hull's vertices, the points above the table, the clustered points), else the working cloud
  /// itself (the frame's message, no copy). Subsets are copied only while someone listens.
  template <typename PointT>
  void publishOutput(const Frame<PointT>& f, const CloudMessagePtr& frame_msg)
  {
    const bool subset =
        type_ == StepType::Plane || type_ == StepType::Hull || type_ == StepType::Prism || type_ == StepType::Clusters;
    if (!subset)
    {
      output_pub_.publish(CloudMessageConstPtr(frame_msg));
      return;
    }
    if (output_pub_.getNumSubscribers() == 0) return;
    std::vector<int> idx;
    if (type_ == StepType::Hull)
    {
      auto vertices = boost::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
      if (f.hull)
        for (const auto& v : f.hull->vertices) vertices->push_back(pcl::PointXYZ(v.x(), v.y(), v.z()));
      output_pub_.publish(CloudMessageConstPtr(makeCloudMessage<pcl::PointXYZ>(frame_msg->header, vertices)));
      return;
    }
    if (type_ == StepType::Plane && f.plane)
      idx = f.plane->inliers;
    else if (type_ == StepType::Prism && f.selection)
      idx = *f.selection;
    else if (type_ == StepType::Clusters && f.clusters)
      for (const auto& c : *f.clusters) idx.insert(idx.end(), c.begin(), c.end());
    auto pick = [&](const auto& cloud)
    {
      using P = typename std::decay_t<decltype(*cloud)>::PointType;
      auto part = boost::make_shared<pcl::PointCloud<P>>();
      if (cloud && !f.stopped)
        for (int i : idx) part->push_back((*cloud)[i]);
      output_pub_.publish(CloudMessageConstPtr(makeCloudMessage<P>(frame_msg->header, part)));
    };
    if (f.normals)
      pick(f.normals);
    else
      pick(f.points);
  }

  /// A frame that could not start (unusable input): every later step passes it on, the last one
  /// answers it with an empty result saying why.
  void publishStopped(const std_msgs::Header& header, const std::string& status)
  {
    Frame<pcl::PointXYZ> frame = Frame<pcl::PointXYZ>::begin(std::make_shared<const pcl::PointCloud<pcl::PointXYZ>>());
    frame.stopped = true;
    frame.status = status;
    extras_.publish(type_, frame, header);
    if (final_) out_.publishEmpty(header, status);
    auto out = boost::make_shared<CloudMessage>();
    out->header = header;
    out->cloud = toBoost(frame.points);
    out->frame_layout = static_cast<int>(PointLayout::XYZ);
    out->frame = std::make_shared<const Frame<pcl::PointXYZ>>(std::move(frame));
    frame_pub_.publish(CloudMessageConstPtr(out));
    output_pub_.publish(CloudMessageConstPtr(out));
  }

  /// A cloud of a ~segment request (on the service's thread): the steps of ~chain before this one
  /// with the parameters in their namespaces now, then this step as for any frame, so that its
  /// final outputs (and the request) get the result.
  void onGivenCloud(const CloudMessageConstPtr& msg)
  {
    StepList list;
    try
    {
      list = StepList::fromYaml(chain_, pnh_->resolveName("chain"));
      readStepParams(ros::NodeHandle(ros::names::parentNamespace(pnh_->getNamespace())), list);
      if (list.steps().back().name != name_ || list.steps().back().type != type_)
        throw InvalidParameter(pnh_->resolveName("chain") + ": its last step is '" + list.steps().back().name +
                               "', not this one ('" + name_ + "')");
    }
    catch (const std::exception& e)
    {
      warnFrame(std::string("~segment: ") + e.what());
      out_.publishEmpty(msg->header, std::string("invalid chain: ") + e.what());
      return;
    }
    Step step = step_;
    step.params = params_->get();
    AnyCloud in;
    if (!resolveInput(*msg, in) || !visitInputTypes(in,
                                                    [&](const auto& cloud)
                                                    {
                                                      using PointT = typename std::decay_t<decltype(*cloud)>::PointType;
                                                      auto frame = Frame<PointT>::begin(toStd(cloud));
                                                      for (std::size_t i = 0; i + 1 < list.size(); ++i)
                                                        runStep(list[i], frame);
                                                      runAndPublish(step, std::move(frame), msg->header);
                                                    }))
      out_.publishEmpty(msg->header, "invalid input");
  }

  std::string name_, mark_out_;  ///< the step's name; its latency-trace mark at the exit
  Step step_;                    ///< name and type; its state lives from frame to frame
  std::string chain_;            ///< ~chain: the list this step ends (YAML), for clouds given in requests
  std::string chain_input_;      ///< ~chain_input: the chain's first input (for messages)
  SegmentService segment_;       ///< ~segment, ~find_objects (the list's last step only)
  StepType type_ = StepType::VoxelGrid;
  bool final_ = false;
  std::unique_ptr<StepParamsRos> params_;
  ViewpointSource viewpoint_;
  ros::Subscriber sub_;
  FrameQueue<CloudMessageConstPtr> queue_;
  std::mutex warn_mutex_;
  ros::WallTime last_drop_warning_;
  ros::Publisher frame_pub_, output_pub_;
  StepExtraOutputs extras_;
  FinalOutputs out_;
};

}  // namespace tabletop

PLUGINLIB_EXPORT_CLASS(tabletop::StepNodelet, nodelet::Nodelet)
