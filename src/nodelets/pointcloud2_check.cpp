// Validation of a sensor_msgs/PointCloud2's layout (fields, steps, sizes) before any byte is read,
// and the choice of the typed layout it decodes to.
#include <pcl/point_types.h>

#include <sstream>
#include <string>

#include "nodelets/pointcloud2_decoder.h"

namespace tabletop
{
namespace
{
template <typename T>
struct Tag
{
  using type = T;
};

uint32_t fieldSize(uint8_t datatype)
{
  switch (datatype)
  {
    case sensor_msgs::PointField::INT8:
    case sensor_msgs::PointField::UINT8:
      return 1;
    case sensor_msgs::PointField::INT16:
    case sensor_msgs::PointField::UINT16:
      return 2;
    case sensor_msgs::PointField::INT32:
    case sensor_msgs::PointField::UINT32:
    case sensor_msgs::PointField::FLOAT32:
      return 4;
    case sensor_msgs::PointField::FLOAT64:
      return 8;
    default:
      return 0;
  }
}

template <typename PointT>
std::string typeName(Tag<PointT>);
template <>
std::string typeName(Tag<pcl::PointXYZ>)
{
  return "xyz";
}
template <>
std::string typeName(Tag<pcl::PointXYZRGB>)
{
  return "xyzrgb";
}
template <>
std::string typeName(Tag<pcl::PointXYZI>)
{
  return "xyzi";
}
template <>
std::string typeName(Tag<pcl::PointNormal>)
{
  return "xyz+normal";
}
template <>
std::string typeName(Tag<pcl::PointXYZRGBNormal>)
{
  return "xyzrgb+normal";
}
template <>
std::string typeName(Tag<pcl::PointXYZINormal>)
{
  return "xyzi+normal";
}
}  // namespace

const sensor_msgs::PointField* findField(const sensor_msgs::PointCloud2& msg, const std::string& name)
{
  for (const auto& f : msg.fields)
    if (f.name == name) return &f;
  return nullptr;
}

bool parseLayoutRequest(const std::string& text, LayoutRequest& out)
{
  if (text == "auto")
  {
    out.automatic = true;
    return true;
  }
  out.automatic = false;
  if (text == "xyz")
    out.layout = PointLayout::XYZ;
  else if (text == "xyzrgb")
    out.layout = PointLayout::XYZRGB;
  else if (text == "xyzi")
    out.layout = PointLayout::XYZI;
  else
    return false;
  return true;
}

std::size_t cloudSize(const AnyCloud& cloud)
{
  return std::visit(
      [](const auto& c) -> std::size_t
      {
        using C = std::decay_t<decltype(c)>;
        if constexpr (std::is_same_v<C, std::monostate>)
          return 0;
        else
          return c ? c->size() : 0;
      },
      cloud);
}

std::string describe(const AnyCloud& cloud)
{
  return std::visit(
      [](const auto& c) -> std::string
      {
        using C = std::decay_t<decltype(c)>;
        if constexpr (std::is_same_v<C, std::monostate>)
          return "none";
        else
          return typeName(Tag<typename C::element_type::PointType>());
      },
      cloud);
}

// checkPointCloud2 for a message whose bytes (data_size of them) may be held elsewhere.
std::string checkPointCloud2Layout(const sensor_msgs::PointCloud2& msg, uint64_t data_size)
{
  std::ostringstream why;
  if (msg.is_bigendian) return "big-endian PointCloud2 is not supported";
  uint64_t extent = 0;
  for (const auto& f : msg.fields)
  {
    const uint32_t size = fieldSize(f.datatype);
    if (size == 0)
    {
      why << "field '" << f.name << "' has unknown datatype " << int(f.datatype);
      return why.str();
    }
    extent = std::max<uint64_t>(extent, uint64_t(f.offset) + uint64_t(size) * std::max<uint32_t>(f.count, 1));
  }
  for (const char* name : {"x", "y", "z"})
  {
    const sensor_msgs::PointField* f = findField(msg, name);
    if (!f)
    {
      why << "no '" << name << "' field (fields:";
      for (const auto& g : msg.fields) why << " " << g.name;
      why << ")";
      return why.str();
    }
    if (f->datatype != sensor_msgs::PointField::FLOAT32)
    {
      why << "field '" << name << "' is not FLOAT32";
      return why.str();
    }
  }
  const uint64_t points = uint64_t(msg.width) * msg.height;
  if (points == 0) return "";
  if (msg.point_step < extent)
  {
    why << "point_step " << msg.point_step << " is smaller than the fields (" << extent << " bytes)";
    return why.str();
  }
  if (uint64_t(msg.row_step) < uint64_t(msg.width) * msg.point_step)
  {
    why << "row_step " << msg.row_step << " < width " << msg.width << " * point_step " << msg.point_step;
    return why.str();
  }
  if (data_size < uint64_t(msg.row_step) * msg.height)
  {
    why << "data has " << data_size << " bytes, row_step * height needs " << uint64_t(msg.row_step) * msg.height;
    return why.str();
  }
  return "";
}

std::string fieldNames(const sensor_msgs::PointCloud2& raw)
{
  std::string names;
  for (const auto& f : raw.fields) names += (names.empty() ? "" : ",") + f.name;
  return names;
}

// The layout a request gives for a (checked) PointCloud2: `found` from its fields, `layout` the one
// to convert to, `normals` whether it has normals. Returns "" or why the request cannot be met.
std::string chooseLayout(const sensor_msgs::PointCloud2& raw, const LayoutRequest& request, PointLayout& found,
                         PointLayout& layout, bool& normals)
{
  const std::string names = fieldNames(raw);
  found = PointLayout::XYZ;
  if (!layoutFromFields(names, found)) return "no x/y/z fields (" + names + ")";
  normals = findField(raw, "normal_x") && findField(raw, "normal_y") && findField(raw, "normal_z");
  layout = found;
  if (!request.automatic)
  {
    layout = request.layout;
    if (layout == PointLayout::XYZRGB && found != PointLayout::XYZRGB)
      return "point_type xyzrgb requested but the cloud has no rgb/rgba field (" + names + ")";
    if (layout == PointLayout::XYZI && !findField(raw, "intensity"))
      return "point_type xyzi requested but the cloud has no intensity field (" + names + ")";
  }
  return "";
}

std::string checkPointCloud2(const sensor_msgs::PointCloud2& msg)
{
  return checkPointCloud2Layout(msg, msg.data.size());
}

}  // namespace tabletop
