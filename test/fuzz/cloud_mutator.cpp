#include "cloud_mutator.h"

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl_conversions/pcl_conversions.h>

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstring>
#include <limits>

#include "scene/scene_generator.h"

namespace tabletop
{
namespace fuzz
{

namespace
{

using sensor_msgs::PointCloud2;
using sensor_msgs::PointField;

template <class P>
PointCloud2 toMessage(const pcl::PointCloud<P>& cloud)
{
  PointCloud2 msg;
  pcl::toROSMsg(cloud, msg);
  return msg;
}

uint32_t pick(std::mt19937& rng, uint32_t n)
{
  return std::uniform_int_distribution<uint32_t>(0, n - 1)(rng);
}

double uniform(std::mt19937& rng, double lo, double hi)
{
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}

bool isXYZ(const std::string& name)
{
  return name == "x" || name == "y" || name == "z";
}

uint64_t points(const PointCloud2& c)
{
  return uint64_t(c.width) * c.height;
}

int fieldIndex(const PointCloud2& c, const std::string& name)
{
  for (std::size_t i = 0; i < c.fields.size(); ++i)
    if (c.fields[i].name == name) return int(i);
  return -1;
}

uint32_t datatypeSize(uint8_t t)
{
  switch (t)
  {
    case PointField::INT8:
    case PointField::UINT8:
      return 1;
    case PointField::INT16:
    case PointField::UINT16:
      return 2;
    case PointField::INT32:
    case PointField::UINT32:
    case PointField::FLOAT32:
      return 4;
    case PointField::FLOAT64:
      return 8;
    default:
      return 0;
  }
}

/// Bytes of a point the fields claim (each field count times its datatype's size).
uint64_t extentOf(const PointCloud2& c)
{
  uint64_t e = 0;
  for (const auto& f : c.fields)
    e = std::max<uint64_t>(e, uint64_t(f.offset) + uint64_t(datatypeSize(f.datatype)) * std::max<uint32_t>(f.count, 1));
  return e;
}

bool hasXYZ(const PointCloud2& c)
{
  return fieldIndex(c, "x") >= 0 && fieldIndex(c, "y") >= 0 && fieldIndex(c, "z") >= 0;
}

/// Keeps only the first n points of an unorganized copy.
void shrinkTo(PointCloud2& c, uint32_t n)
{
  c.height = 1;
  c.width = n;
  c.row_step = n * c.point_step;
  c.data.resize(std::size_t(c.row_step));
}

// One mutation. `expect` only ever gets stricter than Any when the mutation makes the layout a lie
// that no reader may accept (a reader that does is the bug the fuzzer looks for).
void mutateOnce(PointCloud2& c, std::mt19937& rng, std::string& what, Expect& expect)
{
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  auto invalid = [&]
  {
    if (points(c) > 0) expect = Expect::Invalid;
  };
  auto any = [&]
  {
    if (expect == Expect::Valid) expect = Expect::Any;
  };
  // A mutation that rewrites the layout (or removes a field) may undo an earlier lie.
  auto relayout = [&]
  {
    if (expect == Expect::Invalid) expect = Expect::Any;
  };
  switch (pick(rng, 20))
  {
    case 0:  // a field removed
    {
      if (c.fields.empty()) break;
      const uint32_t k = pick(rng, uint32_t(c.fields.size()));
      what += " drop field " + c.fields[k].name;
      relayout();
      c.fields.erase(c.fields.begin() + k);
      if (!hasXYZ(c))
        invalid();
      else
        any();
      break;
    }
    case 1:  // a field renamed (junk, a case change, a duplicate name)
    {
      if (c.fields.empty()) break;
      const uint32_t k = pick(rng, uint32_t(c.fields.size()));
      static const char* names[] = {"X", "", "xx", "rgb", "x", "intensity", "normal_x", "\xc3\xa9", "label"};
      const std::string to = names[pick(rng, 9)];
      what += " rename field " + c.fields[k].name + " -> '" + to + "'";
      relayout();  // the field that lied may now be found under another name, or not at all
      c.fields[k].name = to;
      if (!hasXYZ(c))
        invalid();
      else
        any();
      break;
    }
    case 2:  // a field duplicated (same or another offset)
    {
      if (c.fields.empty()) break;
      PointField f = c.fields[pick(rng, uint32_t(c.fields.size()))];
      if (pick(rng, 2)) f.offset = pick(rng, std::max<uint32_t>(c.point_step, 1));
      what += " duplicate field " + f.name + " at " + std::to_string(f.offset);
      c.fields.insert(c.fields.begin() + pick(rng, uint32_t(c.fields.size()) + 1), f);
      any();
      break;
    }
    case 3:  // an offset past point_step
    {
      if (c.fields.empty()) break;
      PointField& f = c.fields[pick(rng, uint32_t(c.fields.size()))];
      f.offset = c.point_step + pick(rng, 3) * 4 + (pick(rng, 4) == 0 ? 0x7ffffff0u : 0u);
      what += " field " + f.name + " offset " + std::to_string(f.offset) + " past point_step";
      invalid();
      break;
    }
    case 4:  // point_step smaller than the fields
    {
      const uint32_t step = pick(rng, std::max<uint32_t>(c.point_step / 2, 1));
      what += " point_step " + std::to_string(c.point_step) + " -> " + std::to_string(step);
      relayout();
      c.point_step = step;
      c.row_step = c.width * step;
      c.data.resize(std::size_t(std::min<uint64_t>(uint64_t(c.row_step) * c.height, 1u << 26)));
      if (extentOf(c) > step)
        invalid();
      else
        any();
      break;
    }
    case 5:  // row_step lies
    {
      if (pick(rng, 2))
      {
        c.row_step = c.width * c.point_step - 1 - pick(rng, std::max<uint32_t>(c.row_step, 1));
        what += " row_step short (" + std::to_string(c.row_step) + ")";
      }
      else
      {
        c.row_step = c.row_step * (2 + pick(rng, 3)) + 1;
        what += " row_step long (" + std::to_string(c.row_step) + ")";
      }
      if (c.height > 0) invalid();
      break;
    }
    case 6:  // data shorter than row_step * height
    {
      if (c.data.empty()) break;
      const std::size_t n = pick(rng, uint32_t(c.data.size()));
      what += " data " + std::to_string(c.data.size()) + " -> " + std::to_string(n) + " bytes";
      c.data.resize(n);
      invalid();
      break;
    }
    case 7:  // data longer than row_step * height (trailing junk)
    {
      const std::size_t extra = 1 + pick(rng, 5000);
      what += " " + std::to_string(extra) + " junk bytes appended";
      relayout();
      for (std::size_t i = 0; i < extra; ++i) c.data.push_back(uint8_t(pick(rng, 256)));
      any();
      break;
    }
    case 8:  // width x height overflowing 32 bits (and row_step with it), the data unchanged
    {
      static const std::pair<uint32_t, uint32_t> sizes[] = {{65536u, 65537u},
                                                            {0xffffffffu, 2u},
                                                            {2u, 0xffffffffu},
                                                            {0x80000000u, 0x80000000u},
                                                            {0xffffffffu, 0xffffffffu}};
      const auto s = sizes[pick(rng, 5)];
      c.width = s.first;
      c.height = s.second;
      c.row_step = c.width * c.point_step;  // wraps, as a careless writer's would
      what += " width x height " + std::to_string(c.width) + " x " + std::to_string(c.height);
      invalid();
      break;
    }
    case 9:  // big-endian
      c.is_bigendian = true;
      what += " is_bigendian";
      invalid();
      break;
    case 10:  // counts
    {
      if (c.fields.empty()) break;
      PointField& f = c.fields[pick(rng, uint32_t(c.fields.size()))];
      static const uint32_t counts[] = {0u, 2u, 3u, 16u, 0xffffffffu};
      relayout();  // may undo an earlier lie about this field (a huge count)
      f.count = counts[pick(rng, 5)];
      what += " field " + f.name + " count " + std::to_string(f.count);
      if (f.count == 0xffffffffu)
        invalid();  // needs 16 GiB per point
      else
        any();
      break;
    }
    case 11:  // other datatypes (also unknown ones)
    {
      if (c.fields.empty()) break;
      const uint32_t k = pick(rng, uint32_t(c.fields.size()));
      PointField& f = c.fields[k];
      const uint8_t types[] = {PointField::INT8,
                               PointField::UINT8,
                               PointField::INT16,
                               PointField::UINT16,
                               PointField::INT32,
                               PointField::UINT32,
                               PointField::FLOAT64,
                               0,
                               9,
                               255};
      const uint8_t t = types[pick(rng, 10)];
      what += " field " + f.name + " datatype " + std::to_string(f.datatype) + " -> " + std::to_string(t);
      // The first field of a name is the one read.
      const bool xyz = isXYZ(f.name) && fieldIndex(c, f.name) == int(k);
      relayout();  // may undo an earlier lie about this field
      const bool changed = t != f.datatype;
      f.datatype = t;
      if (changed && (xyz || t == 0 || t > 8 || extentOf(c) > c.point_step))
        invalid();
      else
        any();
      break;
    }
    case 12:  // NaN / Inf / huge / denormal coordinates in some or all points
    {
      const int xi = fieldIndex(c, "x");
      if (xi < 0 || c.fields[xi].datatype != PointField::FLOAT32) break;
      const float values[] = {nan, inf, -inf, 1e30f, -3e38f, FLT_MAX, 1e-40f, 1e7f, -0.f};
      const float v = values[pick(rng, 9)];
      const double fraction = std::vector<double>{0.001, 0.1, 0.5, 1.0}[pick(rng, 4)];
      const int axis = int(pick(rng, 4));  // 3: all three
      std::size_t hit = 0;
      const uint64_t n = std::min<uint64_t>(points(c), c.data.size() / std::max<uint32_t>(c.point_step, 1));
      for (uint64_t i = 0; i < n; ++i)
        if (uniform(rng, 0, 1) < fraction)
          for (int a = 0; a < 3; ++a)
            if (axis == 3 || axis == a)
            {
              const std::size_t at = std::size_t(i) * c.point_step + c.fields[xi].offset + 4 * a;
              if (at + 4 <= c.data.size()) std::memcpy(&c.data[at], &v, 4), ++hit;
            }
      what += " " + std::to_string(hit) + " coordinates := " + std::to_string(v);
      any();
      break;
    }
    case 13:  // tiny clouds
    {
      const uint32_t n = pick(rng, 12);
      what += " only " + std::to_string(n) + " point(s)";
      relayout();
      shrinkTo(c, std::min<uint32_t>(n, uint32_t(points(c))));
      any();
      break;
    }
    case 14:  // random bytes, layout kept
    {
      const double fraction = std::vector<double>{0.01, 0.3, 1.0}[pick(rng, 3)];
      std::size_t flipped = 0;
      for (auto& b : c.data)
        if (uniform(rng, 0, 1) < fraction) b = uint8_t(pick(rng, 256)), ++flipped;
      what += " " + std::to_string(flipped) + " random bytes";
      any();
      break;
    }
    case 15:  // organized <-> unorganized, or width and height swapped
    {
      relayout();
      if (pick(rng, 2))
      {
        c.width = uint32_t(points(c));
        c.height = 1;
      }
      else
        std::swap(c.width, c.height);
      c.row_step = c.width * c.point_step;
      what += " reshaped " + std::to_string(c.width) + " x " + std::to_string(c.height);
      any();
      break;
    }
    case 16:  // no fields at all / an empty cloud with fields / zero-size layout
    {
      const uint32_t k = pick(rng, 3);
      if (k == 0)
      {
        c.fields.clear();
        what += " no fields";
        invalid();
      }
      else if (k == 1)
      {
        relayout();
        c.width = c.height = 0;
        c.row_step = 0;
        c.data.clear();
        what += " empty (0 x 0)";
        any();
      }
      else
      {
        c.point_step = 0;
        c.row_step = 0;
        what += " point_step 0";
        invalid();
      }
      break;
    }
    case 17:  // odd frame_ids
    {
      static const char* ids[] = {"",
                                  " ",
                                  "/",
                                  "//",
                                  "a/b/c",
                                  "/camera_rgb_optical_frame",
                                  "frame with spaces",
                                  "\xe6\x97\xa5\xe6\x9c\xac",
                                  "tab\there",
                                  "new\nline"};
      c.header.frame_id = ids[pick(rng, 10)];
      if (pick(rng, 8) == 0) c.header.frame_id = std::string(300 + pick(rng, 3000), 'f');
      what += " frame_id '" + c.header.frame_id.substr(0, 40) + "'";
      break;
    }
    case 18:  // odd stamps
    {
      static const ros::Time stamps[] = {ros::Time(0, 0), ros::Time(0, 1), ros::Time(1, 0),
                                         ros::Time(4294967295u, 999999999u), ros::Time(2147483647u, 0)};
      const uint32_t k = pick(rng, 7);
      if (k < 5)
        c.header.stamp = stamps[k];
      else if (k == 5)
        c.header.stamp = shiftedStamp(c.header.stamp, -uniform(rng, 0.001, 1000.0));  // back
      else
        c.header.stamp = shiftedStamp(c.header.stamp, uniform(rng, 3600.0, 1e6));  // far ahead
      what += " stamp " + std::to_string(c.header.stamp.sec) + "." + std::to_string(c.header.stamp.nsec);
      break;
    }
    default:  // 19: rgb / intensity of another layout
    {
      const int k = fieldIndex(c, pick(rng, 2) ? "rgb" : "intensity");
      if (k < 0) break;
      c.fields[k].name = c.fields[k].name == "rgb" ? "intensity" : "rgb";
      what += " color field renamed to " + c.fields[k].name;
      any();
      break;
    }
  }
}

}  // namespace

ros::Time shiftedStamp(const ros::Time& stamp, double seconds)
{
  const double t = std::min(std::max(stamp.toSec() + seconds, 0.0), 4294967295.0);
  return ros::Time(t);
}

const char* expectName(Expect e)
{
  switch (e)
  {
    case Expect::Valid:
      return "valid";
    case Expect::Invalid:
      return "invalid";
    default:
      return "any";
  }
}

CloudSeeds makeCloudSeeds(uint32_t scene_seed)
{
  const scene::Scene s = scene::generateScene(scene_seed);
  const int step = 4;
  pcl::PointCloud<pcl::PointXYZRGB> rgb, full;
  pcl::PointCloud<pcl::PointXYZ> xyz;
  pcl::PointCloud<pcl::PointXYZI> xyzi;
  const uint32_t w = s.cloud.width / step, h = s.cloud.height / step;
  for (uint32_t v = 0; v < h; ++v)
    for (uint32_t u = 0; u < w; ++u)
    {
      const auto& p = s.cloud.at(u * step, v * step);
      pcl::PointXYZRGB q;
      q.x = p.x, q.y = p.y, q.z = p.z, q.rgba = p.rgba;
      rgb.push_back(q);
      xyz.push_back(pcl::PointXYZ(p.x, p.y, p.z));
      pcl::PointXYZI i;
      i.x = p.x, i.y = p.y, i.z = p.z, i.intensity = float(p.r + p.g + p.b) / 3.f;
      xyzi.push_back(i);
    }
  // (push_back makes a cloud unorganized: the shape is set once the points are in)
  rgb.width = xyz.width = xyzi.width = w;
  rgb.height = xyz.height = xyzi.height = h;
  rgb.is_dense = xyz.is_dense = xyzi.is_dense = full.is_dense = false;
  for (const auto& p : s.cloud.points)
  {
    pcl::PointXYZRGB q;
    q.x = p.x, q.y = p.y, q.z = p.z, q.rgba = p.rgba;
    full.push_back(q);
  }
  full.width = s.cloud.width;
  full.height = s.cloud.height;
  CloudSeeds seeds;
  seeds.clouds = {toMessage(rgb), toMessage(xyz), toMessage(xyzi), toMessage(full)};
  seeds.kinds = {"xyzrgb " + std::to_string(rgb.width) + "x" + std::to_string(rgb.height),
                 "xyz " + std::to_string(xyz.width) + "x" + std::to_string(xyz.height),
                 "xyzi " + std::to_string(xyzi.width) + "x" + std::to_string(xyzi.height),
                 "xyzrgb " + std::to_string(full.width) + "x" + std::to_string(full.height)};
  // Huge: every point four times (2x2), the table and the objects still there.
  pcl::PointCloud<pcl::PointXYZRGB> huge;
  huge.width = full.width * 2;
  huge.height = full.height * 2;
  huge.resize(std::size_t(huge.width) * huge.height);
  for (uint32_t v = 0; v < huge.height; ++v)
    for (uint32_t u = 0; u < huge.width; ++u) huge.at(u, v) = full.at(u / 2, v / 2);
  huge.is_dense = false;
  seeds.huge = toMessage(huge);
  return seeds;
}

CloudMutant mutateCloud(const CloudSeeds& seeds, std::mt19937& rng, std::size_t index)
{
  CloudMutant m;
  // Mostly the small clouds (fast frames), now and then the 640x480 one, rarely the huge one.
  const uint32_t roll = pick(rng, 1000);
  std::size_t k = roll < 2 ? std::size_t(-1) : (roll < 60 ? 3 : pick(rng, 3));
  if (k == std::size_t(-1))
  {
    m.cloud = seeds.huge;
    m.description = "xyzrgb huge " + std::to_string(m.cloud.width) + "x" + std::to_string(m.cloud.height) + ":";
  }
  else
  {
    m.cloud = seeds.clouds[k];
    m.description = seeds.kinds[k] + ":";
  }
  m.cloud.header.frame_id = "camera_rgb_optical_frame";
  // Stamps 1/30 s apart from a fixed origin: unique per message, unless a mutation says otherwise.
  m.cloud.header.stamp = ros::Time(1700000000, 0) + ros::Duration(double(index) / 30.0);
  m.expect = Expect::Valid;
  if (pick(rng, 10) < 4)
  {
    m.description += " valid";
    return m;
  }
  const uint32_t n = 1 + pick(rng, 2);
  for (uint32_t i = 0; i < n; ++i) mutateOnce(m.cloud, rng, m.description, m.expect);
  return m;
}

}  // namespace fuzz
}  // namespace tabletop
