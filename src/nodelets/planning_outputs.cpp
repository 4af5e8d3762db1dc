#include "nodelets/planning_outputs.h"

#include <shape_msgs/SolidPrimitive.h>
#include <tabletop_segmentation/params.h>

#include <algorithm>
#include <cstring>

namespace tabletop
{
namespace
{
geometry_msgs::Pose toPose(const Eigen::Isometry3f& t)
{
  geometry_msgs::Pose p;
  const Eigen::Quaternionf q(t.rotation());
  p.position.x = t.translation().x();
  p.position.y = t.translation().y();
  p.position.z = t.translation().z();
  p.orientation.x = q.x();
  p.orientation.y = q.y();
  p.orientation.z = q.z();
  p.orientation.w = q.w();
  return p;
}

shape_msgs::SolidPrimitive toSolid(const Primitive& p)
{
  shape_msgs::SolidPrimitive s;
  if (p.type == Primitive::Type::Box)
  {
    s.type = shape_msgs::SolidPrimitive::BOX;
    s.dimensions = {p.dimensions.x(), p.dimensions.y(), p.dimensions.z()};
  }
  else if (p.type == Primitive::Type::Cylinder)
  {
    s.type = shape_msgs::SolidPrimitive::CYLINDER;
    s.dimensions.resize(2);
    s.dimensions[shape_msgs::SolidPrimitive::CYLINDER_HEIGHT] = p.dimensions.z();
    s.dimensions[shape_msgs::SolidPrimitive::CYLINDER_RADIUS] = 0.5 * p.dimensions.x();
  }
  return s;
}

shape_msgs::Mesh toMesh(const TriangleMesh& m)
{
  shape_msgs::Mesh out;
  out.vertices.resize(m.vertices.size());
  for (std::size_t i = 0; i < m.vertices.size(); ++i)
  {
    out.vertices[i].x = m.vertices[i].x();
    out.vertices[i].y = m.vertices[i].y();
    out.vertices[i].z = m.vertices[i].z();
  }
  out.triangles.resize(m.triangles.size());
  for (std::size_t i = 0; i < m.triangles.size(); ++i)
    out.triangles[i].vertex_indices = {m.triangles[i][0], m.triangles[i][1], m.triangles[i][2]};
  return out;
}

template <typename T>
T positive(ros::NodeHandle& pnh, const std::string& name, T def, T lo, T hi)
{
  T v = def;
  pnh.param<T>(name, v, def);
  if (!(v >= lo && v <= hi))
    throw InvalidParameter("~" + name + " = " + std::to_string(v) + " is out of range [" + std::to_string(lo) + ", " +
                           std::to_string(hi) + "]");
  return v;
}
}  // namespace

PlanningParams readPlanningParams(ros::NodeHandle& pnh)
{
  PlanningParams p;
  pnh.param("primitives", p.primitives, p.primitives);
  pnh.param("track_ids", p.track_ids, p.track_ids);
  pnh.param("meshes", p.meshes, p.meshes);
  p.primitive.table_thickness =
      static_cast<float>(positive<double>(pnh, "primitive/table_thickness", p.primitive.table_thickness, 1e-4, 1.0));
  p.tracker.max_distance =
      static_cast<float>(positive<double>(pnh, "tracker/max_distance", p.tracker.max_distance, 1e-4, 10.0));
  p.tracker.hold_frames = positive<int>(pnh, "tracker/hold_frames", p.tracker.hold_frames, 0, 100000);
  p.mesh.max_edge = static_cast<float>(positive<double>(pnh, "mesh/max_edge", p.mesh.max_edge, 1e-4, 1.0));
  p.mesh.pixel_step = positive<int>(pnh, "mesh/pixel_step", p.mesh.pixel_step, 1, 16);
  p.mesh.search_radius =
      static_cast<float>(positive<double>(pnh, "mesh/search_radius", p.mesh.search_radius, 1e-4, 1.0));
  return p;
}

sensor_msgs::ImagePtr makeLabelImage(const std_msgs::Header& header, uint32_t width, uint32_t height,
                                     const std::vector<uint32_t>& labels)
{
  auto img = boost::make_shared<sensor_msgs::Image>();
  img->header = header;
  img->encoding = "mono16";
  img->is_bigendian = 0;
  if (height <= 1 || labels.size() != std::size_t(width) * height) return img;
  img->width = width;
  img->height = height;
  img->step = width * 2;
  img->data.resize(std::size_t(img->step) * height);
  for (std::size_t i = 0; i < labels.size(); ++i)
  {
    const uint16_t v = static_cast<uint16_t>(std::min<uint32_t>(labels[i], 65535u));
    img->data[2 * i] = static_cast<uint8_t>(v & 0xff);  // little endian
    img->data[2 * i + 1] = static_cast<uint8_t>(v >> 8);
  }
  return img;
}

visualization_msgs::MarkerArray makeCollisionMarkers(const std_msgs::Header& header,
                                                     const tabletop_segmentation::ObjectArray& array)
{
  visualization_msgs::MarkerArray out;
  visualization_msgs::Marker clear;
  clear.header = header;
  clear.action = visualization_msgs::Marker::DELETEALL;
  out.markers.push_back(clear);
  auto solid = [&](const shape_msgs::SolidPrimitive& s, const geometry_msgs::Pose& pose, const std::string& ns, int id,
                   float r, float g, float b)
  {
    visualization_msgs::Marker m;
    m.header = header;
    m.ns = ns;
    m.id = id;
    m.action = visualization_msgs::Marker::ADD;
    m.pose = pose;
    if (s.type == shape_msgs::SolidPrimitive::BOX && s.dimensions.size() == 3)
    {
      m.type = visualization_msgs::Marker::CUBE;
      m.scale.x = s.dimensions[0];
      m.scale.y = s.dimensions[1];
      m.scale.z = s.dimensions[2];
    }
    else if (s.type == shape_msgs::SolidPrimitive::CYLINDER && s.dimensions.size() == 2)
    {
      m.type = visualization_msgs::Marker::CYLINDER;
      m.scale.x = m.scale.y = 2.0 * s.dimensions[shape_msgs::SolidPrimitive::CYLINDER_RADIUS];
      m.scale.z = s.dimensions[shape_msgs::SolidPrimitive::CYLINDER_HEIGHT];
    }
    else
      return;
    m.scale.x = std::max(m.scale.x, 1e-3), m.scale.y = std::max(m.scale.y, 1e-3), m.scale.z = std::max(m.scale.z, 1e-3);
    m.color.r = r, m.color.g = g, m.color.b = b, m.color.a = 0.6f;
    out.markers.push_back(m);
  };
  solid(array.table.primitive, array.table.primitive_pose, "table", 0, 0.4f, 0.4f, 0.4f);
  for (const auto& o : array.objects)
    solid(o.primitive, o.primitive_pose, "objects", static_cast<int>(o.id ? o.id : o.label),
          o.has_color ? o.color.r : 0.2f, o.has_color ? o.color.g : 0.6f, o.has_color ? o.color.b : 1.f);
  return out;
}

visualization_msgs::MarkerArray makeMeshMarkers(const std_msgs::Header& header,
                                                const tabletop_segmentation::ObjectArray& array)
{
  visualization_msgs::MarkerArray out;
  visualization_msgs::Marker clear;
  clear.header = header;
  clear.action = visualization_msgs::Marker::DELETEALL;
  out.markers.push_back(clear);
  for (const auto& o : array.objects)
  {
    if (o.mesh.triangles.empty()) continue;
    visualization_msgs::Marker m;
    m.header = header;
    m.ns = "meshes";
    m.id = static_cast<int>(o.id ? o.id : o.label);
    m.type = visualization_msgs::Marker::TRIANGLE_LIST;
    m.action = visualization_msgs::Marker::ADD;
    m.pose.orientation.w = 1.0;
    m.scale.x = m.scale.y = m.scale.z = 1.0;
    m.color.r = o.has_color ? o.color.r : 0.2f;
    m.color.g = o.has_color ? o.color.g : 0.6f;
    m.color.b = o.has_color ? o.color.b : 1.f;
    m.color.a = 1.f;
    m.points.reserve(3 * o.mesh.triangles.size());
    for (const auto& t : o.mesh.triangles)
      for (uint32_t v : t.vertex_indices) m.points.push_back(o.mesh.vertices[v]);
    out.markers.push_back(m);
  }
  return out;
}

PlanningOutputs::PlanningOutputs(const PlanningParams& params) : params_(params), tracker_(params.tracker) {}

template <typename PointT>
void PlanningOutputs::apply(const std_msgs::Header& header, const pcl::PointCloud<PointT>* points,
                            const std::vector<uint32_t>& labels, const std::vector<ObjectInfo>& objects,
                            const TableHull& hull, tabletop_segmentation::ObjectArray& array, const StepResults& given)
{
  const bool want_scene = collision_scene && collision_scene.getNumSubscribers() > 0;
  const bool want_meshes = mesh_markers && mesh_markers.getNumSubscribers() > 0;
  const bool want_image = label_image && label_image.getNumSubscribers() > 0;
  const bool have_points = points && array.objects.size() == objects.size();
  const std::size_t n = array.objects.size();
  if (given.ids && given.ids->size() == n)
  {
    for (std::size_t k = 0; k < n; ++k)
    {
      array.objects[k].id = (*given.ids)[k].id;
      array.objects[k].age = (*given.ids)[k].age;
    }
  }
  else if (params_.track_ids && array.objects.size() == objects.size())
  {
    std::lock_guard<std::mutex> lock(tracker_mutex_);
    if (header.frame_id != tracker_frame_ || header.stamp < last_stamp_)
    {
      tracker_.reset();
      tracker_frame_ = header.frame_id;
    }
    last_stamp_ = header.stamp;
    const std::vector<TrackedId> ids = tracker_.update(objects);
    for (std::size_t k = 0; k < ids.size(); ++k)
    {
      array.objects[k].id = ids[k].id;
      array.objects[k].age = ids[k].age;
    }
  }
  if (given.primitives && given.primitives->size() == n)
  {
    const Primitive table = given.table_primitive ? *given.table_primitive : Primitive();
    array.table.primitive = toSolid(table);
    array.table.primitive_pose = toPose(table.pose);
    for (std::size_t k = 0; k < n; ++k)
    {
      const Primitive& p = (*given.primitives)[k];
      array.objects[k].primitive = toSolid(p);
      array.objects[k].primitive_pose = toPose(p.pose);
      array.objects[k].primitive_residual = p.residual;
    }
  }
  else if ((params_.primitives || want_scene))
  {
    const Primitive table = tablePrimitive(hull, params_.primitive);
    array.table.primitive = toSolid(table);
    array.table.primitive_pose = toPose(table.pose);
    if (have_points)
    {
      const std::vector<Primitive> prims = fitPrimitives(*points, objects, params_.primitive);
      for (std::size_t k = 0; k < prims.size(); ++k)
      {
        array.objects[k].primitive = toSolid(prims[k]);
        array.objects[k].primitive_pose = toPose(prims[k].pose);
        array.objects[k].primitive_residual = prims[k].residual;
      }
    }
  }
  if (given.meshes && given.meshes->size() == n)
  {
    for (std::size_t k = 0; k < n; ++k) array.objects[k].mesh = toMesh((*given.meshes)[k]);
  }
  else if ((params_.meshes || want_meshes) && have_points)
  {
    const std::vector<TriangleMesh> meshes = objectMeshes(*points, objects, params_.mesh);
    for (std::size_t k = 0; k < meshes.size(); ++k) array.objects[k].mesh = toMesh(meshes[k]);
  }
  if (want_scene)
    collision_scene.publish(boost::make_shared<visualization_msgs::MarkerArray>(makeCollisionMarkers(header, array)));
  if (want_meshes)
    mesh_markers.publish(boost::make_shared<visualization_msgs::MarkerArray>(makeMeshMarkers(header, array)));
  if (want_image)
    label_image.publish(points ? makeLabelImage(header, points->width, points->height, labels)
                               : makeLabelImage(header, 0, 0, labels));
}

#define TABLETOP_INSTANTIATE_PLANNING(T)                                                                \
  template void PlanningOutputs::apply<T>(const std_msgs::Header&, const pcl::PointCloud<T>*,           \
                                          const std::vector<uint32_t>&, const std::vector<ObjectInfo>&, \
                                          const TableHull&, tabletop_segmentation::ObjectArray&, const StepResults&);
TABLETOP_INSTANTIATE_PLANNING(pcl::PointXYZ)
TABLETOP_INSTANTIATE_PLANNING(pcl::PointXYZRGB)
TABLETOP_INSTANTIATE_PLANNING(pcl::PointXYZI)
TABLETOP_INSTANTIATE_PLANNING(pcl::PointNormal)
TABLETOP_INSTANTIATE_PLANNING(pcl::PointXYZRGBNormal)
TABLETOP_INSTANTIATE_PLANNING(pcl::PointXYZINormal)

}  // namespace tabletop
