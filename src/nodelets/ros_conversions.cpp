// The core's results as ROS messages and back.
#include "nodelets/ros_conversions.h"

#include <geometry_msgs/PointStamped.h>
#include <geometry_msgs/PoseArray.h>
#include <pcl/common/io.h>

#include <algorithm>
#include <cstring>
#include <limits>

namespace tabletop
{
geometry_msgs::Pose toPose(const Eigen::Isometry3f& t)
{
  geometry_msgs::Pose p;
  const Eigen::Vector3f o = t.translation();
  const Eigen::Quaternionf q(t.rotation());
  p.position.x = o.x();
  p.position.y = o.y();
  p.position.z = o.z();
  p.orientation.x = q.x();
  p.orientation.y = q.y();
  p.orientation.z = q.z();
  p.orientation.w = q.w();
  return p;
}

static Eigen::Isometry3f fromPose(const geometry_msgs::Pose& p)
{
  Eigen::Isometry3f t = Eigen::Isometry3f::Identity();
  Eigen::Quaternionf q(float(p.orientation.w), float(p.orientation.x), float(p.orientation.y), float(p.orientation.z));
  if (q.norm() < 1e-6f) q = Eigen::Quaternionf::Identity();
  t.linear() = q.normalized().toRotationMatrix();
  t.translation() = Eigen::Vector3f(float(p.position.x), float(p.position.y), float(p.position.z));
  return t;
}

geometry_msgs::Point toPoint(const Eigen::Vector3f& v)
{
  geometry_msgs::Point p;
  p.x = v.x();
  p.y = v.y();
  p.z = v.z();
  return p;
}

tabletop_segmentation::Table toTableMessage(const std_msgs::Header& header, const TablePlane& plane,
                                            const TableHull& hull, long inlier_count)
{
  tabletop_segmentation::Table t;
  t.header = header;
  t.found = plane.found;
  if (!plane.found)
  {
    t.reason = plane.reason;
    t.pose.orientation.w = 1.0;
    t.axis_source = plane.axis_source;
    return t;
  }
  for (int i = 0; i < 4; ++i) t.coefficients[i] = plane.coefficients[i];
  if (hull.valid())
  {
    t.pose = toPose(hull.pose);
    for (const auto& v : hull.vertices)
    {
      geometry_msgs::Point32 p;
      p.x = v.x();
      p.y = v.y();
      p.z = v.z();
      t.convex_hull.points.push_back(p);
    }
    t.size_x = hull.size.x();
    t.size_y = hull.size.y();
  }
  else
  {
    // No hull yet (plane stage): the foot of the origin on the plane, z along the normal.
    const Eigen::Vector3f n = plane.coefficients.head<3>();
    Eigen::Isometry3f pose = Eigen::Isometry3f::Identity();
    pose.linear() = Eigen::Quaternionf::FromTwoVectors(Eigen::Vector3f::UnitZ(), n).toRotationMatrix();
    pose.translation() = -plane.coefficients[3] * n;
    t.pose = toPose(pose);
  }
  t.axis_used.x = plane.axis_used.x();
  t.axis_used.y = plane.axis_used.y();
  t.axis_used.z = plane.axis_used.z();
  t.axis_source = plane.axis_source;
  t.inlier_count = static_cast<uint32_t>(inlier_count >= 0 ? std::size_t(inlier_count) : plane.inliers.size());
  return t;
}

std::string noTableStatus(const std::string& plane_reason, bool input_empty)
{
  if (input_empty) return "empty input";
  if (plane_reason == "no valid points") return plane_reason;
  return "no table: " + plane_reason;
}

void fromTableMessage(const tabletop_segmentation::Table& msg, TablePlane& plane, TableHull& hull)
{
  plane = TablePlane();
  hull = TableHull();
  plane.found = msg.found;
  for (int i = 0; i < 4; ++i) plane.coefficients[i] = float(msg.coefficients[i]);
  plane.axis_used = Eigen::Vector3f(float(msg.axis_used.x), float(msg.axis_used.y), float(msg.axis_used.z));
  plane.axis_source = msg.axis_source;
  if (!msg.found) plane.reason = msg.reason.empty() ? std::string("no table") : msg.reason;
  for (const auto& p : msg.convex_hull.points) hull.vertices.emplace_back(p.x, p.y, p.z);
  hull.pose = fromPose(msg.pose);
  hull.size = Eigen::Vector2f(float(msg.size_x), float(msg.size_y));
}

geometry_msgs::PolygonStampedPtr toPolygonMessage(const std_msgs::Header& header, const TableHull& hull)
{
  auto polygon = boost::make_shared<geometry_msgs::PolygonStamped>();
  polygon->header = header;
  for (const auto& v : hull.vertices)
  {
    geometry_msgs::Point32 q;
    q.x = v.x();
    q.y = v.y();
    q.z = v.z();
    polygon->polygon.points.push_back(q);
  }
  return polygon;
}

tabletop_segmentation::Object toObjectMessage(const std_msgs::Header& header, const ObjectInfo& o)
{
  tabletop_segmentation::Object m;
  m.label = o.label;
  m.centroid = toPoint(o.centroid);
  m.centroid_stamped.header = header;
  m.centroid_stamped.point = m.centroid;
  m.box_pose = toPose(o.box_pose);
  m.box_dimensions.x = o.box_dimensions.x();
  m.box_dimensions.y = o.box_dimensions.y();
  m.box_dimensions.z = o.box_dimensions.z();
  m.aabb_min = toPoint(o.aabb_min);
  m.aabb_max = toPoint(o.aabb_max);
  m.point_count = static_cast<uint32_t>(o.point_count);
  m.surface = o.surface;
  m.has_color = o.has_color;
  m.color.r = o.r / 255.f;
  m.color.g = o.g / 255.f;
  m.color.b = o.b / 255.f;
  m.color.a = o.has_color ? 1.f : 0.f;
  m.has_intensity = o.has_intensity;
  m.intensity = o.intensity;
  m.indices.assign(o.indices.begin(), o.indices.end());
  return m;
}

sensor_msgs::PointCloud2Ptr makeLabelCloud(const CloudMessage& points, const std::vector<uint32_t>& labels)
{
  auto out = boost::make_shared<sensor_msgs::PointCloud2>();
  const sensor_msgs::PointCloud2& in = points.wire();
  out->header = points.header;
  out->height = in.height;
  out->width = in.width;
  out->is_bigendian = false;
  out->is_dense = in.is_dense;
  out->fields = in.fields;
  sensor_msgs::PointField label;
  label.name = "label";
  label.offset = in.point_step;
  label.datatype = sensor_msgs::PointField::UINT32;
  label.count = 1;
  out->fields.push_back(label);
  out->point_step = in.point_step + 4;
  out->row_step = out->point_step * out->width;
  const std::size_t n = std::size_t(in.width) * in.height;
  out->data.resize(n * out->point_step);
  const bool have_labels = labels.size() == n;
  for (std::size_t i = 0; i < n; ++i)
  {
    const std::size_t row = i / std::max<uint32_t>(in.width, 1), col = i % std::max<uint32_t>(in.width, 1);
    const uint8_t* src = &in.data[row * in.row_step + col * in.point_step];
    uint8_t* dst = &out->data[i * out->point_step];
    std::memcpy(dst, src, in.point_step);
    const uint32_t l = have_labels ? labels[i] : 0u;
    std::memcpy(dst + in.point_step, &l, 4);
  }
  return out;
}

visualization_msgs::MarkerArray makeMarkers(const std_msgs::Header& header, const std::vector<ObjectInfo>& objects,
                                            const TableHull& hull, const std::vector<TableHull>* more_hulls)
{
  visualization_msgs::MarkerArray array;
  visualization_msgs::Marker clear;
  clear.header = header;
  clear.action = visualization_msgs::Marker::DELETEALL;
  array.markers.push_back(clear);
  int id = 0;
  for (const auto& o : objects)
  {
    visualization_msgs::Marker box;
    box.header = header;
    box.ns = "objects";
    box.id = id++;
    box.type = visualization_msgs::Marker::CUBE;
    box.action = visualization_msgs::Marker::ADD;
    box.pose = toPose(o.box_pose);
    box.scale.x = std::max(1e-3f, o.box_dimensions.x());
    box.scale.y = std::max(1e-3f, o.box_dimensions.y());
    box.scale.z = std::max(1e-3f, o.box_dimensions.z());
    box.color.r = o.has_color ? o.r / 255.f : 0.2f;
    box.color.g = o.has_color ? o.g / 255.f : 0.6f;
    box.color.b = o.has_color ? o.b / 255.f : 1.0f;
    box.color.a = 0.5f;
    array.markers.push_back(box);

    visualization_msgs::Marker text;
    text.header = header;
    text.ns = "labels";
    text.id = id++;
    text.type = visualization_msgs::Marker::TEXT_VIEW_FACING;
    text.action = visualization_msgs::Marker::ADD;
    text.pose = box.pose;  // moved above the box along the table normal
    const Eigen::Vector3f up = o.box_pose.rotation().col(2) * (0.5f * o.box_dimensions.z() + 0.03f);
    text.pose.position.x += up.x();
    text.pose.position.y += up.y();
    text.pose.position.z += up.z();
    text.scale.z = 0.04;
    text.color.r = text.color.g = text.color.b = text.color.a = 1.f;
    text.text = std::to_string(o.label);
    array.markers.push_back(text);
  }
  // The table in green, the other surfaces in yellow, one namespace each (shown or hidden apart in RViz).
  auto addOutline = [&](const TableHull& h, const std::string& ns, float red)
  {
    if (!h.valid()) return;
    visualization_msgs::Marker outline;
    outline.header = header;
    outline.ns = ns;
    outline.id = id++;
    outline.type = visualization_msgs::Marker::LINE_STRIP;
    outline.action = visualization_msgs::Marker::ADD;
    outline.pose.orientation.w = 1.0;
    outline.scale.x = 0.01;
    outline.color.r = red;
    outline.color.g = 1.f;
    outline.color.a = 1.f;
    for (const auto& v : h.vertices) outline.points.push_back(toPoint(v));
    outline.points.push_back(toPoint(h.vertices.front()));
    array.markers.push_back(outline);
  };
  addOutline(hull, "table", 0.f);
  if (more_hulls)
    for (std::size_t k = 0; k < more_hulls->size(); ++k)
      addOutline((*more_hulls)[k], "surface_" + std::to_string(k + 1), 1.f);
  return array;
}

}  // namespace tabletop
