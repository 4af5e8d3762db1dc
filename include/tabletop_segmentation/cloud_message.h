/**
 * \file cloud_message.h
 * \brief CloudMessage: the point cloud type the nodelets exchange. Inside one nodelet manager it
 * travels as a `boost::shared_ptr<const CloudMessage>` that holds a
 * `boost::shared_ptr<const pcl::PointCloud<T>>` (zero copy: the next stage receives the very same
 * objects); over the wire it serializes to, and deserializes from, a standard sensor_msgs/PointCloud2.
 *
 * Why not pcl::PointCloud<T> itself: (1) the point type is chosen at runtime (from the input's
 * fields or ~point_type), and one subscriber must accept any of the six types; (2) pcl::PCLHeader
 * keeps stamps in microseconds, so the exact ROS header (nanoseconds) travels alongside the cloud
 * and is what goes on the wire; (3) a malformed PointCloud2 must reach the stage (which publishes an
 * empty result and says why) instead of vanishing inside roscpp's deserializer.
 */
#pragma once

#include <pcl/point_cloud.h>
#include <ros/message_traits.h>
#include <ros/serialization.h>
#include <ros/time.h>
#include <sensor_msgs/PointCloud2.h>
#include <std_msgs/Header.h>
#include <tabletop_segmentation/point_types.h>

#include <boost/make_shared.hpp>
#include <boost/shared_ptr.hpp>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <mutex>
#include <string>
#include <variant>
#include <vector>

namespace tabletop
{
/// \brief Latency trace, for finding where a frame's time goes (bench/trace):
/// when the environment variable TABLETOP_TRACE is set in the manager's environment, prints one line
/// `TABLETOP_TRACE <mark> <header.seq> <header.stamp ns> <wall clock ns>` to stderr per call. Off (one
/// test of a cached flag) otherwise. The marks are the stages' entries and exits (see bench/trace).
inline void writeTraceLine(std::FILE* out, const char* mark, const std_msgs::Header& h)
{
  std::fprintf(out, "TABLETOP_TRACE %s %u %llu %llu\n", mark, h.seq, static_cast<unsigned long long>(h.stamp.toNSec()),
               static_cast<unsigned long long>(ros::WallTime::now().toNSec()));
}

inline void traceMark(const char* mark, const std_msgs::Header& h)
{
  static const bool on = std::getenv("TABLETOP_TRACE") != nullptr;
  if (on) writeTraceLine(stderr, mark, h);
}

template <typename PointT>
using CloudConstPtr = boost::shared_ptr<const pcl::PointCloud<PointT>>;

/// \brief Any of the six supported clouds (or none).
using AnyCloud = std::variant<std::monostate, CloudConstPtr<pcl::PointXYZ>, CloudConstPtr<pcl::PointXYZRGB>,
                              CloudConstPtr<pcl::PointXYZI>, CloudConstPtr<pcl::PointNormal>,
                              CloudConstPtr<pcl::PointXYZRGBNormal>, CloudConstPtr<pcl::PointXYZINormal>>;

/// \brief Which voxel of one VoxelGrid run each point of a cloud is, so that the clusters stage maps
/// its labels back to the full-resolution input by index (as the composite does) instead of a grid
/// lookup per point. In process only: it never goes on the wire, and a cloud that arrived
/// serialized, or was made by another nodelet, has none (the clusters stage then falls back to the
/// grid lookup, with the same result).
struct VoxelLineage
{
  enum class Role
  {
    none,    ///< no lineage
    voxels,  ///< the cloud is made of voxels of the run: map[i] = voxel of point i (null map: point i is voxel i)
    input,   ///< the cloud is the run's input: map[i] = voxel point i went into, or -1
  };
  Role role = Role::none;
  boost::shared_ptr<const void> run;  ///< the voxel grid run (held, so that its address names it uniquely)
  std::size_t voxel_count = 0;        ///< points of the run's output
  boost::shared_ptr<const std::vector<int>> map;

  /// \brief Voxel of point i of a Role::voxels cloud (-1 if none or out of range).
  int voxelOf(std::size_t i) const
  {
    const int v = map ? (i < map->size() ? (*map)[i] : -1) : static_cast<int>(i);
    return v >= 0 && static_cast<std::size_t>(v) < voxel_count ? v : -1;
  }
  /// \brief The lineage of a cloud made of the points `kept` (indices into this Role::voxels cloud,
  /// -1 for a point that is none of them), in that order. Role::none stays none.
  VoxelLineage select(const std::vector<int>& kept) const
  {
    VoxelLineage out;
    if (role != Role::voxels) return out;
    out = *this;
    auto m = boost::make_shared<std::vector<int>>(kept.size());
    for (std::size_t i = 0; i < kept.size(); ++i)
      (*m)[i] = kept[i] < 0 ? -1 : voxelOf(static_cast<std::size_t>(kept[i]));
    out.map = m;
    return out;
  }
  /// \brief True when `voxels` (a Role::voxels lineage of a cloud of voxels_size points) and this
  /// (a Role::input lineage of a cloud of input_size points) come from the same run and fit.
  bool pairs(const VoxelLineage& voxels, std::size_t voxels_size, std::size_t input_size) const
  {
    return role == Role::input && voxels.role == Role::voxels && run && run == voxels.run && map &&
           map->size() == input_size && (voxels.map ? voxels.map->size() == voxels_size : voxels_size == voxel_count);
  }
};

/// \brief The message the nodelets exchange (see the file comment).
struct CloudMessage
{
  CloudMessage() { track(true); }
  CloudMessage(const CloudMessage& other)
      : header(other.header),
        cloud(other.cloud),
        raw(other.raw),
        error(other.error),
        decoded_layout(other.decoded_layout),
        lineage(other.lineage),
        frame(other.frame),
        frame_layout(other.frame_layout)
  {
    track(true);
  }
  ~CloudMessage() { track(false); }
  CloudMessage& operator=(const CloudMessage& other)
  {
    header = other.header;
    cloud = other.cloud;
    raw = other.raw;
    error = other.error;
    decoded_layout = other.decoded_layout;
    lineage = other.lineage;
    frame = other.frame;
    frame_layout = other.frame_layout;
    std::lock_guard<std::mutex> lock(wire_mutex_);
    wire_.reset();
    return *this;
  }

  std_msgs::Header header;  ///< the exact ROS header of the frame (stamp to the nanosecond)
  AnyCloud cloud;           ///< the typed cloud, when it was produced in this process
  boost::shared_ptr<const sensor_msgs::PointCloud2> raw;  ///< set when it arrived serialized (unvalidated)
  std::string error;  ///< set when the bytes could not even be read as a PointCloud2
  /// >= 0 (a PointLayout) when the cloud arrived serialized and was decoded as it was read, straight
  /// from roscpp's buffer into `cloud` with the automatic layout (one copy of the bytes instead of
  /// two); `raw` then holds the PointCloud2's header and fields but not its bytes. -1 otherwise.
  int decoded_layout = -1;
  VoxelLineage lineage;  ///< in process only (see VoxelLineage)
  /// In process only: the step-list frame (tabletop::Frame<PointT>, steps.h) whose working cloud
  /// `cloud` is, for PointT of the PointLayout frame_layout; null when the cloud came over the wire
  /// or from a nodelet that is no step (the next step then starts a frame from the cloud).
  std::shared_ptr<const void> frame;
  int frame_layout = -1;

  /// \brief The cloud as a PointCloud2 with `header`; converted once, on first use (serialization only).
  const sensor_msgs::PointCloud2& wire() const;

  /// \brief Address of the pcl::PointCloud held (0 if none): for the zero-copy test.
  uint64_t cloudAddress() const;

  /// \brief Number of points of the typed or raw cloud (width * height).
  std::size_t size() const;

  /// \brief True when a CloudMessage lives at \p address. Every CloudMessage is registered from its
  /// construction to its destruction, so that subscribeCloud() can tell the objects roscpp hands it
  /// in process (one of ours, or a sensor_msgs::PointCloud2 of another nodelet) apart.
  static bool isLive(const void* address);

private:
  void track(bool alive);

  mutable std::mutex wire_mutex_;
  mutable boost::shared_ptr<sensor_msgs::PointCloud2> wire_;
};

using CloudMessagePtr = boost::shared_ptr<CloudMessage>;
using CloudMessageConstPtr = boost::shared_ptr<const CloudMessage>;

/// \brief Wraps a typed cloud (no copy) with the exact ROS header.
template <typename PointT>
CloudMessagePtr makeCloudMessage(const std_msgs::Header& header, const CloudConstPtr<PointT>& cloud)
{
  auto m = boost::make_shared<CloudMessage>();
  m->header = header;
  m->cloud = cloud;
  return m;
}

/// \brief Used while a CloudMessage is read from the wire: when the PointCloud2 described by `meta`
/// (everything but its bytes) with the `length` bytes at `data` is valid and has one of our layouts,
/// decodes it into m.cloud (automatic layout), sets m.raw = meta and m.decoded_layout, and returns
/// true. Otherwise returns false and changes nothing (the caller then keeps the bytes in m.raw, and
/// the stage reports what is wrong with them).
bool decodeOnArrival(const boost::shared_ptr<sensor_msgs::PointCloud2>& meta, const uint8_t* data, uint64_t length,
                     CloudMessage& m);

}  // namespace tabletop

namespace ros
{
namespace message_traits
{
template <>
struct MD5Sum<tabletop::CloudMessage>
{
  static const char* value() { return MD5Sum<sensor_msgs::PointCloud2>::value(); }
  static const char* value(const tabletop::CloudMessage&) { return value(); }
};
template <>
struct DataType<tabletop::CloudMessage>
{
  static const char* value() { return DataType<sensor_msgs::PointCloud2>::value(); }
  static const char* value(const tabletop::CloudMessage&) { return value(); }
};
template <>
struct Definition<tabletop::CloudMessage>
{
  static const char* value() { return Definition<sensor_msgs::PointCloud2>::value(); }
  static const char* value(const tabletop::CloudMessage&) { return value(); }
};
template <>
struct HasHeader<tabletop::CloudMessage> : TrueType
{
};
}  // namespace message_traits

namespace serialization
{
/// Serializes as sensor_msgs/PointCloud2. Reading never throws: bytes that are not a PointCloud2 set
/// msg.error, so the stage still sees the frame (and answers it with an empty result).
template <>
struct Serializer<tabletop::CloudMessage>
{
  template <typename Stream>
  inline static void write(Stream& stream, const tabletop::CloudMessage& m)
  {
    stream.next(m.wire());
  }

  template <typename Stream>
  inline static void read(Stream& stream, tabletop::CloudMessage& m)
  {
    auto raw = boost::make_shared<sensor_msgs::PointCloud2>();
    try
    {
      stream.next(raw->header);
    }
    catch (const std::exception& e)
    {
      m.error = std::string("unreadable PointCloud2 header: ") + e.what();
      return;
    }
    m.header = raw->header;
    tabletop::traceMark("decode", m.header);
    try
    {
      stream.next(raw->height);
      stream.next(raw->width);
      stream.next(raw->fields);
      stream.next(raw->is_bigendian);
      stream.next(raw->point_step);
      stream.next(raw->row_step);
      uint32_t length = 0;
      stream.next(length);
      const uint8_t* bytes = stream.advance(length);  // throws when the message is shorter
      stream.next(raw->is_dense);
      // Straight from roscpp's buffer into the typed cloud when the layout allows it; else the bytes
      // in one copy (stream.next would first zero all of them, then copy).
      if (tabletop::decodeOnArrival(raw, bytes, length, m))
      {
        tabletop::traceMark("decoded", m.header);
        return;
      }
      raw->data.assign(bytes, bytes + length);
    }
    catch (const std::exception& e)
    {
      m.error = std::string("truncated PointCloud2: ") + e.what();
      return;
    }
    m.raw = raw;
  }

  inline static uint32_t serializedLength(const tabletop::CloudMessage& m) { return serializationLength(m.wire()); }
};
}  // namespace serialization
}  // namespace ros
