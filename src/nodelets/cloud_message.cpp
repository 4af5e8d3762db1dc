// CloudMessage: the registry of live messages (zero-copy hand-over) and the conversion to the wire.
#include <pcl_conversions/pcl_conversions.h>
#include <tabletop_segmentation/cloud_message.h>

#include <mutex>
#include <type_traits>
#include <unordered_set>

#include "nodelets/pointcloud2_decoder.h"

namespace tabletop
{
namespace
{
struct LiveMessages
{
  std::mutex mutex;
  std::unordered_set<const void*> addresses;
};
LiveMessages& liveMessages()
{
  static LiveMessages* live = new LiveMessages;  // never destroyed: messages may outlive static destruction
  return *live;
}
}  // namespace

void CloudMessage::track(bool alive)
{
  LiveMessages& live = liveMessages();
  std::lock_guard<std::mutex> lock(live.mutex);
  if (alive)
    live.addresses.insert(this);
  else
    live.addresses.erase(this);
}

bool CloudMessage::isLive(const void* address)
{
  LiveMessages& live = liveMessages();
  std::lock_guard<std::mutex> lock(live.mutex);
  return live.addresses.count(address) > 0;
}

const sensor_msgs::PointCloud2& CloudMessage::wire() const
{
  std::lock_guard<std::mutex> lock(wire_mutex_);
  if (!wire_)
  {
    wire_ = boost::make_shared<sensor_msgs::PointCloud2>();
    std::visit(
        [&](const auto& c)
        {
          using C = std::decay_t<decltype(c)>;
          if constexpr (!std::is_same_v<C, std::monostate>)
          {
            if (c) pcl::toROSMsg(*c, *wire_);
          }
          else if (raw)
          {
            *wire_ = *raw;
          }
        },
        cloud);
    wire_->header = header;  // the exact stamp, not the microsecond one of pcl::PCLHeader
  }
  return *wire_;
}

uint64_t CloudMessage::cloudAddress() const
{
  return std::visit(
      [](const auto& c) -> uint64_t
      {
        using C = std::decay_t<decltype(c)>;
        if constexpr (std::is_same_v<C, std::monostate>)
          return 0;
        else
          return reinterpret_cast<uint64_t>(c.get());
      },
      cloud);
}

std::size_t CloudMessage::size() const
{
  if (!std::holds_alternative<std::monostate>(cloud)) return cloudSize(cloud);
  if (raw) return static_cast<std::size_t>(raw->width) * raw->height;
  return 0;
}

}  // namespace tabletop
