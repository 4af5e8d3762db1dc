// Validation of a sensor_msgs/PointCloud2 and its conversion into one of the six typed pcl clouds.
// The one translation unit that instantiates pcl's PointCloud2 -> typed cloud conversions.
#include "nodelets/pointcloud2_decoder.h"

#include <pcl/common/io.h>
#include <pcl_conversions/pcl_conversions.h>
#include <sensor_msgs/point_cloud2_iterator.h>

#include <algorithm>
#include <cstring>
#include <memory>
#include <mutex>
#include <sstream>
#include <unordered_set>

#include "core/parallel.h"

namespace tabletop
{
namespace
{
template <typename T>
struct Tag
{
  using type = T;
};

// One field mapping over `n` points: a memcpy of a size known at compile time for the usual sizes
// (inlined to a few moves; a memcpy call of a runtime size per point and field costs more than the copy).
template <std::size_t Size>
void copyFixed(const uint8_t* src, uint32_t src_step, uint8_t* dst, std::size_t dst_step, uint32_t n)
{
  for (uint32_t i = 0; i < n; ++i, src += src_step, dst += dst_step) std::memcpy(dst, src, Size);
}

void copyField(const pcl::detail::FieldMapping& m, const uint8_t* src, uint32_t src_step, uint8_t* dst,
               std::size_t dst_step, uint32_t n)
{
  src += m.serialized_offset;
  dst += m.struct_offset;
  switch (m.size)
  {
    case 4:
      return copyFixed<4>(src, src_step, dst, dst_step, n);
    case 8:
      return copyFixed<8>(src, src_step, dst, dst_step, n);
    case 12:
      return copyFixed<12>(src, src_step, dst, dst_step, n);
    case 16:
      return copyFixed<16>(src, src_step, dst, dst_step, n);
    case 20:
      return copyFixed<20>(src, src_step, dst, dst_step, n);
    case 32:
      return copyFixed<32>(src, src_step, dst, dst_step, n);
    default:
      for (uint32_t i = 0; i < n; ++i, src += src_step, dst += dst_step) std::memcpy(dst, src, m.size);
  }
}

// Decoded clouds of one point type whose last holder let go, kept for the next frame of the same
// size and field mapping: a 640x480 frame is then decoded into a cloud whose points exist already
// (a new cloud's 9.8 MB would first be constructed, on one thread, then overwritten), so the
// decoding is one parallel copy. A cloud comes back only when its last shared_ptr is gone, so no
// holder ever sees it change. The bytes the mapping does not write (padding, fields the message
// lacks) keep what PCL's constructor put there, because a kept cloud is reused only for the same
// mapping. At most kKept clouds per type are kept (2 x 9.8 MB for 640x480 XYZRGB).
template <typename PointT>
class Recycler
{
public:
  static Recycler& instance()
  {
    static Recycler* r = new Recycler;  // never destroyed: clouds may come back during static destruction
    return *r;
  }

  boost::shared_ptr<pcl::PointCloud<PointT>> acquire(std::size_t points, uint64_t mapping)
  {
    std::unique_ptr<pcl::PointCloud<PointT>> cloud;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      for (auto it = kept_.begin(); it != kept_.end(); ++it)
        if (it->mapping == mapping && it->cloud->points.size() == points)
        {
          cloud = std::move(it->cloud);
          kept_.erase(it);
          break;
        }
    }
    if (!cloud)
    {
      cloud.reset(new pcl::PointCloud<PointT>);
      cloud->points.resize(points);
    }
    return boost::shared_ptr<pcl::PointCloud<PointT>>(cloud.release(), GiveBack{mapping});
  }

private:
  static constexpr std::size_t kKept = 2;
  struct Kept
  {
    std::unique_ptr<pcl::PointCloud<PointT>> cloud;
    uint64_t mapping;
  };
  struct GiveBack
  {
    uint64_t mapping;
    void operator()(pcl::PointCloud<PointT>* cloud) const { instance().keep(cloud, mapping); }
  };

  void keep(pcl::PointCloud<PointT>* cloud, uint64_t mapping)
  {
    std::unique_ptr<pcl::PointCloud<PointT>> owned(cloud);
    std::lock_guard<std::mutex> lock(mutex_);
    if (kept_.size() == kKept) kept_.erase(kept_.begin());  // the oldest goes
    kept_.push_back(Kept{std::move(owned), mapping});
  }

  std::mutex mutex_;
  std::vector<Kept> kept_;
};

uint64_t mappingKey(const pcl::MsgFieldMap& map)
{
  uint64_t key = 1469598103934665603ull;  // FNV-1a over the mapping's numbers
  for (const auto& m : map)
    for (uint64_t v : {uint64_t(m.serialized_offset), uint64_t(m.struct_offset), uint64_t(m.size)})
      key = (key ^ v) * 1099511628211ull;
  return key;
}

constexpr std::size_t kMinPointsPerDecodeTask = 32768;

/// One mapping per field of PointT that the message has (the name, or rgb for rgba, with the same
/// type and count: pcl::FieldMatches). PCL's own mapper does the same but prints "Failed to find
/// match for field" for each absent one, on every frame; the stages warn once, throttled.
template <typename PointT>
struct QuietFieldMapper
{
  const std::vector<pcl::PCLPointField>& fields;
  pcl::MsgFieldMap& map;
  template <typename Tag>
  void operator()()
  {
    for (const auto& f : fields)
      if (pcl::FieldMatches<PointT, Tag>()(f))
      {
        pcl::detail::FieldMapping m;
        m.serialized_offset = f.offset;
        m.struct_offset = pcl::traits::offset<PointT, Tag>::value;
        m.size = sizeof(typename pcl::traits::datatype<PointT, Tag>::type);
        map.push_back(m);
        return;
      }
  }
};

/// pcl::createMapping without its warnings: the same mapping, with fields adjacent both in the
/// message and in PointT (padding between them allowed) merged into one copy.
template <typename PointT>
void quietMapping(const std::vector<pcl::PCLPointField>& fields, pcl::MsgFieldMap& map)
{
  map.clear();
  pcl::for_each_type<typename pcl::traits::fieldList<PointT>::type>(QuietFieldMapper<PointT>{fields, map});
  std::sort(map.begin(), map.end(),
            [](const pcl::detail::FieldMapping& a, const pcl::detail::FieldMapping& b)
            { return a.serialized_offset < b.serialized_offset; });
  for (std::size_t i = 0; i + 1 < map.size();)
  {
    pcl::detail::FieldMapping& a = map[i];
    const pcl::detail::FieldMapping& b = map[i + 1];
    if (b.serialized_offset - a.serialized_offset == b.struct_offset - a.struct_offset)
    {
      a.size = (b.struct_offset + b.size) - a.struct_offset;
      map.erase(map.begin() + static_cast<std::ptrdiff_t>(i + 1));
    }
    else
      ++i;
  }
}

// The PointCloud2's bytes straight into the typed cloud: one copy, in row bands on the process's
// helper threads. (pcl::fromROSMsg first copies the whole message into a pcl::PCLPointCloud2 and
// then converts that: a second 10 MB copy and allocation per 640x480 frame.) The field matching is
// PCL's own (createMapping: same names, rgb for rgba, adjacent fields coalesced); checkPointCloud2Layout() has
// already bounded every offset.
template <typename PointT>
std::string convert(const sensor_msgs::PointCloud2& raw, const uint8_t* data, AnyCloud& out)
{
  std::vector<pcl::PCLPointField> fields;
  pcl_conversions::toPCL(raw.fields, fields);
  pcl::MsgFieldMap map;
  quietMapping<PointT>(fields, map);

  const std::size_t points = std::size_t(raw.width) * raw.height;
  boost::shared_ptr<pcl::PointCloud<PointT>> cloud = Recycler<PointT>::instance().acquire(points, mappingKey(map));
  pcl_conversions::toPCL(raw.header, cloud->header);
  cloud->width = raw.width;
  cloud->height = raw.height;
  cloud->is_dense = raw.is_dense != 0;
  cloud->sensor_origin_.setZero();
  cloud->sensor_orientation_.setIdentity();
  const auto copyRows = [&](uint32_t first, uint32_t last)
  {
    for (uint32_t row = first; row < last; ++row)
    {
      auto* dst = reinterpret_cast<uint8_t*>(cloud->points.data() + std::size_t(row) * raw.width);
      const uint8_t* src = data + std::size_t(row) * raw.row_step;
      for (const auto& m : map) copyField(m, src, raw.point_step, dst, sizeof(PointT), raw.width);
    }
  };
  const int tasks =
      static_cast<int>(std::min<std::size_t>({std::size_t(raw.height), points / kMinPointsPerDecodeTask + 1, 8}));
  if (tasks <= 1)
    copyRows(0, raw.height);
  else
    detail::parallelFor(detail::resolveThreads(0), tasks,
                        [&](int t)
                        {
                          copyRows(static_cast<uint32_t>(uint64_t(raw.height) * t / tasks),
                                   static_cast<uint32_t>(uint64_t(raw.height) * (t + 1) / tasks));
                        });
  out = CloudConstPtr<PointT>(cloud);
  return "";
}

}  // namespace

namespace
{

std::string convertTo(PointLayout layout, bool normals, const sensor_msgs::PointCloud2& raw, const uint8_t* data,
                      AnyCloud& out)
{
  switch (layout)
  {
    case PointLayout::XYZ:
      return normals ? convert<pcl::PointNormal>(raw, data, out) : convert<pcl::PointXYZ>(raw, data, out);
    case PointLayout::XYZRGB:
      return normals ? convert<pcl::PointXYZRGBNormal>(raw, data, out) : convert<pcl::PointXYZRGB>(raw, data, out);
    case PointLayout::XYZI:
      return normals ? convert<pcl::PointXYZINormal>(raw, data, out) : convert<pcl::PointXYZI>(raw, data, out);
  }
  return "unknown layout";
}

// x y z (and normals) of a typed cloud, for a point_type xyz request on a cloud decoded on arrival.
AnyCloud xyzOf(const AnyCloud& cloud, bool normals)
{
  return std::visit(
      [&](const auto& c) -> AnyCloud
      {
        using C = std::decay_t<decltype(c)>;
        if constexpr (std::is_same_v<C, std::monostate>)
          return std::monostate();
        else
        {
          using PointT = typename C::element_type::PointType;
          if (normals && pcl::traits::has_normal_v<PointT>)
          {
            auto out = boost::make_shared<pcl::PointCloud<pcl::PointNormal>>();
            pcl::copyPointCloud(*c, *out);
            return CloudConstPtr<pcl::PointNormal>(out);
          }
          auto out = boost::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
          pcl::copyPointCloud(*c, *out);
          return CloudConstPtr<pcl::PointXYZ>(out);
        }
      },
      cloud);
}
}  // namespace

bool decodeOnArrival(const boost::shared_ptr<sensor_msgs::PointCloud2>& meta, const uint8_t* data, uint64_t length,
                     CloudMessage& m)
{
  if (!checkPointCloud2Layout(*meta, length).empty()) return false;
  // A cloud with both colour and intensity keeps its bytes: point_type xyzi would need the intensity
  // the automatic (xyzrgb) decoding drops.
  if ((findField(*meta, "rgb") || findField(*meta, "rgba")) && findField(*meta, "intensity")) return false;
  PointLayout found, layout;
  bool normals = false;
  if (!chooseLayout(*meta, LayoutRequest(), found, layout, normals).empty()) return false;
  AnyCloud cloud;
  if (!convertTo(layout, normals, *meta, data, cloud).empty()) return false;
  m.cloud = cloud;
  m.raw = meta;  // its fields, without the bytes
  m.decoded_layout = static_cast<int>(found);
  return true;
}

std::string resolveCloud(const CloudMessage& msg, const LayoutRequest& request, AnyCloud& out)
{
  out = std::monostate();
  if (!msg.error.empty()) return msg.error;
  if (!std::holds_alternative<std::monostate>(msg.cloud))
  {
    if (msg.cloudAddress() == 0) return "null cloud";
    if (msg.decoded_layout >= 0 && !request.automatic && msg.raw)
    {
      // Decoded on arrival with the automatic layout: the request is met as if from the bytes.
      PointLayout found, layout;
      bool normals = false;
      const std::string why = chooseLayout(*msg.raw, request, found, layout, normals);
      if (!why.empty()) return why;
      if (layout != static_cast<PointLayout>(msg.decoded_layout))
      {
        if (layout != PointLayout::XYZ)  // decodeOnArrival keeps the bytes of clouds where this could happen
          return "cannot give point_type " + std::to_string(int(layout)) + " of a cloud decoded on arrival";
        out = xyzOf(msg.cloud, normals);
        return "";
      }
    }
    out = msg.cloud;
    return "";
  }
  if (!msg.raw) return "no cloud in the message";
  const sensor_msgs::PointCloud2& raw = *msg.raw;
  const std::string invalid = checkPointCloud2(raw);
  if (!invalid.empty()) return invalid;
  PointLayout found, layout;
  bool normals = false;
  const std::string why = chooseLayout(raw, request, found, layout, normals);
  if (!why.empty()) return why;
  return convertTo(layout, normals, raw, raw.data.data(), out);
}

}  // namespace tabletop
