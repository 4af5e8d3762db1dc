// subscribeCloud(): a cloud input that takes our CloudMessage and others' PointCloud2 without a copy.
#include "nodelets/cloud_subscriber.h"

#include <ros/console.h>
#include <ros/serialization.h>
#include <ros/subscribe_options.h>
#include <ros/subscription_callback_helper.h>
#include <ros/this_node.h>

#include <atomic>
#include <mutex>
#include <typeinfo>

namespace tabletop
{
namespace
{
/// roscpp's interface to one subscriber callback, for a callback that takes either C++ type.
class CloudCallbackHelper : public ros::SubscriptionCallbackHelper
{
public:
  CloudCallbackHelper(const CloudCallback& callback, std::string topic) : callback_(callback), topic_(std::move(topic))
  {
  }

  /// A serialized cloud: from another process, or from a publisher here whose type is not ours now.
  ros::VoidConstPtr deserialize(const ros::SubscriptionCallbackHelperDeserializeParams& params) override
  {
    auto msg = boost::make_shared<CloudMessage>();
    ros::serialization::IStream stream(params.buffer, params.length);
    ros::serialization::deserialize(stream, *msg);  // never throws: what is wrong goes to msg->error
    if (params.connection_header)
    {
      const auto caller = params.connection_header->find("callerid");
      if (caller != params.connection_header->end() && caller->second == ros::this_node::getName())
        publisherOfTheOtherType();
    }
    return msg;
  }

  void call(ros::SubscriptionCallbackHelperCallParams& params) override
  {
    const ros::VoidConstPtr message = params.event.getConstMessage();
    if (!message) return;
    if (CloudMessage::isLive(message.get()))
      callback_(boost::static_pointer_cast<const CloudMessage>(message));
    else  // handed over in process while the input took PointCloud2
      callback_(wrapPointCloud2(boost::static_pointer_cast<const sensor_msgs::PointCloud2>(message)));
  }

  const std::type_info& getTypeInfo() override
  {
    return point_cloud2_.load() ? typeid(sensor_msgs::PointCloud2) : typeid(CloudMessage);
  }
  bool isConst() override { return true; }
  bool hasHeader() override { return true; }

private:
  void publisherOfTheOtherType()
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (switches_ < 2)
    {
      ++switches_;
      point_cloud2_ = !point_cloud2_.load();
      ROS_DEBUG("%s: a publisher in this process sends %s: taking that type without a copy from now on", topic_.c_str(),
                point_cloud2_ ? "sensor_msgs::PointCloud2" : "tabletop::CloudMessage");
    }
    else if (!warned_)
    {
      warned_ = true;
      ROS_WARN(
          "%s: publishers in this process send more than one C++ type (or one that is neither "
          "sensor_msgs::PointCloud2 nor a tabletop_segmentation stage's): the clouds of some of them are "
          "serialized and read back (a copy each)",
          topic_.c_str());
    }
  }

  CloudCallback callback_;
  std::string topic_;
  std::atomic<bool> point_cloud2_{false};
  std::mutex mutex_;
  int switches_ = 0;
  bool warned_ = false;
};
}  // namespace

ros::Subscriber subscribeCloud(ros::NodeHandle& nh, const std::string& topic, uint32_t queue_size,
                               const CloudCallback& callback, const ros::TransportHints& hints)
{
  ros::SubscribeOptions ops;
  ops.topic = topic;
  ops.queue_size = queue_size;
  ops.md5sum = ros::message_traits::md5sum<sensor_msgs::PointCloud2>();
  ops.datatype = ros::message_traits::datatype<sensor_msgs::PointCloud2>();
  ops.helper = boost::make_shared<CloudCallbackHelper>(callback, nh.resolveName(topic));
  ops.transport_hints = hints;
  return nh.subscribe(ops);
}

CloudMessagePtr wrapPointCloud2(const boost::shared_ptr<const sensor_msgs::PointCloud2>& msg)
{
  auto m = boost::make_shared<CloudMessage>();
  m->header = msg->header;
  traceMark("decode", m->header);
  auto meta = boost::make_shared<sensor_msgs::PointCloud2>();
  meta->header = msg->header;
  meta->height = msg->height;
  meta->width = msg->width;
  meta->fields = msg->fields;
  meta->is_bigendian = msg->is_bigendian;
  meta->point_step = msg->point_step;
  meta->row_step = msg->row_step;
  meta->is_dense = msg->is_dense;
  if (decodeOnArrival(meta, msg->data.data(), msg->data.size(), *m))
  {
    traceMark("decoded", m->header);
    return m;
  }
  m->raw = msg;  // as it is: the stage converts it per its point_type, or says what is wrong
  return m;
}

}  // namespace tabletop
