// FinalOutputs: one frame's final outputs, for the chain's last stage and the composite.
#include "nodelets/final_outputs.h"

#include <geometry_msgs/PointStamped.h>
#include <geometry_msgs/PoseArray.h>
#include <pcl/common/io.h>
#include <pcl/point_types.h>

#include <limits>

namespace tabletop
{
namespace
{
std::size_t largestObject(const std::vector<ObjectInfo>& objects)
{
  std::size_t best = 0;
  for (std::size_t i = 1; i < objects.size(); ++i)
    if (objects[i].point_count > objects[best].point_count) best = i;
  return best;
}
}  // namespace

void FinalOutputs::publishCommon(const std_msgs::Header& header, const std::vector<ObjectInfo>& objects,
                                 const TablePlane& plane, const TableHull& hull, const std::string& status,
                                 long inlier_count, const MoreSurfaces& more,
                                 const std::function<void(tabletop_segmentation::ObjectArray&)>& decorate) const
{
  auto array = boost::make_shared<tabletop_segmentation::ObjectArray>();
  array->header = header;
  array->table = toTableMessage(header, plane, hull, inlier_count);
  if (plane.found) array->surfaces.push_back(array->table);
  if (plane.found && more.planes)
    for (std::size_t k = 0; k < more.planes->size(); ++k)
      array->surfaces.push_back(toTableMessage(header, (*more.planes)[k],
                                               more.hulls && k < more.hulls->size() ? (*more.hulls)[k] : TableHull()));
  array->status = status;
  for (const auto& o : objects) array->objects.push_back(toObjectMessage(header, o));
  if (decorate) decorate(*array);
  this->objects.publish(array);
  if (on_result) on_result(array);

  auto poses = boost::make_shared<geometry_msgs::PoseArray>();
  poses->header = header;
  for (const auto& o : objects)
  {
    geometry_msgs::Pose p = toPose(o.box_pose);
    p.position = toPoint(o.centroid);
    poses->poses.push_back(p);
  }
  centroids.publish(poses);

  auto point = boost::make_shared<geometry_msgs::PointStamped>();
  point->header = header;
  if (objects.empty())
    point->point.x = point->point.y = point->point.z = std::numeric_limits<double>::quiet_NaN();
  else
    point->point = toPoint(objects[largestObject(objects)].centroid);
  biggest_centroid.publish(point);

  markers.publish(boost::make_shared<visualization_msgs::MarkerArray>(makeMarkers(header, objects, hull, more.hulls)));
}

template <typename PointT>
void FinalOutputs::publish(const std_msgs::Header& header, const CloudConstPtr<PointT>& points,
                           const std::vector<uint32_t>& labels, const std::vector<ObjectInfo>& objects,
                           const TablePlane& plane, const TableHull& hull, const std::string& status, long inlier_count,
                           const MoreSurfaces& more, const StepResults& given) const
{
  auto biggest_cloud = boost::make_shared<pcl::PointCloud<PointT>>();
  if (points && !objects.empty() && biggest.getNumSubscribers() > 0)
    pcl::copyPointCloud(*points, objects[largestObject(objects)].indices, *biggest_cloud);
  if (points) biggest_cloud->header = points->header;
  biggest.publish(makeCloudMessage<PointT>(header, biggest_cloud));

  if (this->labels.getNumSubscribers() > 0)
  {
    CloudMessage wrapped;
    wrapped.header = header;
    wrapped.cloud = points ? AnyCloud(points) : AnyCloud(CloudConstPtr<PointT>(new pcl::PointCloud<PointT>()));
    this->labels.publish(makeLabelCloud(wrapped, labels));
  }
  std::function<void(tabletop_segmentation::ObjectArray&)> decorate;
  if (planning)
    decorate = [&](tabletop_segmentation::ObjectArray& array)
    { planning->apply<PointT>(header, points.get(), labels, objects, hull, array, given); };
  else if (given.primitives || given.ids || given.meshes)
    decorate = [&](tabletop_segmentation::ObjectArray& array)
    { PlanningOutputs().apply<PointT>(header, points.get(), labels, objects, hull, array, given); };
  publishCommon(header, objects, plane, hull, status, inlier_count, more, decorate);
}

void FinalOutputs::publishEmpty(const std_msgs::Header& header, const std::string& status) const
{
  publish<pcl::PointXYZ>(header, CloudConstPtr<pcl::PointXYZ>(), {}, {}, TablePlane(), TableHull(), status);
}

#define TABLETOP_INSTANTIATE_FINAL(T)                                                                                 \
  template void FinalOutputs::publish<T>(                                                                             \
      const std_msgs::Header&, const CloudConstPtr<T>&, const std::vector<uint32_t>&, const std::vector<ObjectInfo>&, \
      const TablePlane&, const TableHull&, const std::string&, long, const MoreSurfaces&, const StepResults&) const;
TABLETOP_INSTANTIATE_FINAL(pcl::PointXYZ)
TABLETOP_INSTANTIATE_FINAL(pcl::PointXYZRGB)
TABLETOP_INSTANTIATE_FINAL(pcl::PointXYZI)
TABLETOP_INSTANTIATE_FINAL(pcl::PointNormal)
TABLETOP_INSTANTIATE_FINAL(pcl::PointXYZRGBNormal)
TABLETOP_INSTANTIATE_FINAL(pcl::PointXYZINormal)

}  // namespace tabletop
