/**
 * \file planning_outputs.h
 * \brief What a robot's planner and 2D pipelines take from a result, on top of the objects: stable
 * ids, collision primitives, meshes, the label image. The composite nodelet and the chain's last
 * step own one and hand it to their FinalOutputs; what the list's primitives, track and mesh steps
 * made (StepResults) is used as it is. Everything here costs nothing while it is off and nobody
 * subscribes to its topic.
 *
 * Parameters (private namespace of the nodelet; the composite turns the three switches into the
 * steps they stand for and gives PlanningOutputs the rest, for its topics' subscribers):
 * - `~primitives` (bool, false): fill each Object's primitive (box or cylinder) and the Table's box
 * - `~primitive/table_thickness` (double, 0.02 m, > 0)
 * - `~track_ids` (bool, false): fill each Object's id and age (ObjectTracker, in the cloud's frame,
 *   i.e. ~target_frame when set)
 * - `~tracker/max_distance` (double, 0.05 m, > 0), `~tracker/hold_frames` (int, 15, >= 0)
 * - `~meshes` (bool, false): fill each Object's mesh
 * - `~mesh/max_edge` (double, 0.02 m, > 0), `~mesh/pixel_step` (int, 1, 1..16),
 *   `~mesh/search_radius` (double, 0.025 m, > 0; unorganized input)
 *
 * Topics: `~collision_scene` (MarkerArray: the table's and the objects' primitives),
 * `~mesh_markers` (MarkerArray: one TRIANGLE_LIST per object), `~label_image` (sensor_msgs/Image
 * mono16, organized input only: each pixel's object label, 0 none).
 */
#pragma once

#include <ros/ros.h>
#include <sensor_msgs/Image.h>
#include <std_msgs/Header.h>
#include <tabletop_segmentation/ObjectArray.h>
#include <tabletop_segmentation/mesh.h>
#include <tabletop_segmentation/primitives.h>
#include <tabletop_segmentation/tracker.h>
#include <visualization_msgs/MarkerArray.h>

#include <mutex>
#include <vector>

namespace tabletop
{

/// \brief The parameters of PlanningOutputs (see the file's description).
struct PlanningParams
{
  bool primitives = false;
  bool track_ids = false;
  bool meshes = false;
  PrimitiveParams primitive;
  TrackerParams tracker;
  MeshParams mesh;
};

/// \brief What the list's primitives, track and mesh steps made for a frame (steps.h); null where
/// the list has no such step. PlanningOutputs::apply() takes these instead of computing its own.
struct StepResults
{
  const std::vector<Primitive>* primitives = nullptr;  ///< one per object
  const Primitive* table_primitive = nullptr;
  const std::vector<TrackedId>* ids = nullptr;        ///< one per object
  const std::vector<TriangleMesh>* meshes = nullptr;  ///< one per object
};

/// \brief Reads PlanningParams from `pnh`. \throws InvalidParameter naming the bad one
PlanningParams readPlanningParams(ros::NodeHandle& pnh);

/// \brief Label image of an organized result: width x height mono16, pixel = label (0 none).
/// Empty image (0 x 0) when labels.size() != width * height or the cloud is not organized.
sensor_msgs::ImagePtr makeLabelImage(const std_msgs::Header& header, uint32_t width, uint32_t height,
                                     const std::vector<uint32_t>& labels);

/// \brief The primitives as RViz / planning markers: DELETEALL, the table (ns "table") and one
/// CUBE or CYLINDER per object (ns "objects", id = the object's id when tracked, else its label).
visualization_msgs::MarkerArray makeCollisionMarkers(const std_msgs::Header& header,
                                                     const tabletop_segmentation::ObjectArray& array);

/// \brief The object meshes as RViz markers: DELETEALL, one TRIANGLE_LIST per non-empty mesh.
visualization_msgs::MarkerArray makeMeshMarkers(const std_msgs::Header& header,
                                                const tabletop_segmentation::ObjectArray& array);

/// \brief Ids, primitives, meshes and the label image of each result (see the file's description).
class PlanningOutputs
{
public:
  explicit PlanningOutputs(const PlanningParams& params = PlanningParams());

  ros::Publisher collision_scene;  ///< visualization_msgs/MarkerArray
  ros::Publisher mesh_markers;     ///< visualization_msgs/MarkerArray
  ros::Publisher label_image;      ///< sensor_msgs/Image

  /// \brief Adds what is switched on (or listened to) to `array` (its objects in the order of
  /// `objects`) and publishes the three topics when they have subscribers. `points` (may be
  /// null) is the cloud that `labels` and the objects' indices refer to. What `given` holds (the
  /// list's steps made it) is used as it is, not computed again. Thread-safe.
  template <typename PointT>
  void apply(const std_msgs::Header& header, const pcl::PointCloud<PointT>* points, const std::vector<uint32_t>& labels,
             const std::vector<ObjectInfo>& objects, const TableHull& hull, tabletop_segmentation::ObjectArray& array,
             const StepResults& given = StepResults());

private:
  PlanningParams params_;
  std::mutex tracker_mutex_;
  ObjectTracker tracker_;
  std::string tracker_frame_;  ///< the frame the tracks are in; another frame starts them over
  ros::Time last_stamp_;       ///< a stamp going backwards (looped bag) starts them over
};

}  // namespace tabletop
