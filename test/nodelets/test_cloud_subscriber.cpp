// subscribeCloud() in one process (rostest: it needs a master, but no nodelet): a PointCloud2
// published by another nodelet of the same manager reaches the stage without a copy (after the
// first cloud, which tells the input the publisher's type), a CloudMessage of our own stages as the
// very same object, and a topic with publishers of both types delivers every cloud exactly once,
// each read as what it is.
#include <gtest/gtest.h>
#include <pcl_conversions/pcl_conversions.h>
#include <ros/ros.h>

#include <chrono>
#include <condition_variable>
#include <map>
#include <mutex>

#include "nodelets/cloud_subscriber.h"

namespace
{
using tabletop::CloudMessage;
using tabletop::CloudMessageConstPtr;

pcl::PointCloud<pcl::PointXYZRGB> smallCloud(float offset)
{
  pcl::PointCloud<pcl::PointXYZRGB> c(8, 4);
  for (std::size_t i = 0; i < c.size(); ++i)
  {
    c.points[i].x = offset + 0.01f * static_cast<float>(i);
    c.points[i].y = -0.02f * static_cast<float>(i);
    c.points[i].z = 1.f;
    c.points[i].rgba = 0xff000000u | static_cast<uint32_t>(i * 977);
  }
  return c;
}

/// A PointCloud2 (XYZRGB) whose x of point 0 is `offset`; with `intensity`, a cloud that is kept as it
/// arrives instead of decoded (colour and intensity both: CloudMessage::raw holds the message).
sensor_msgs::PointCloud2Ptr cloud2(float offset, uint32_t seq, bool intensity)
{
  auto msg = boost::make_shared<sensor_msgs::PointCloud2>();
  pcl::toROSMsg(smallCloud(offset), *msg);
  if (intensity)
  {
    sensor_msgs::PointField f;
    f.name = "intensity";
    f.offset = 12;  // the padding after x y z in PCL's XYZRGB layout
    f.datatype = sensor_msgs::PointField::FLOAT32;
    f.count = 1;
    msg->fields.push_back(f);
  }
  msg->header.frame_id = "camera";
  msg->header.seq = seq;
  msg->header.stamp = ros::Time(100, seq);
  return msg;
}

struct Received
{
  std::mutex mutex;
  std::condition_variable cv;
  std::vector<CloudMessageConstPtr> messages;

  void add(const CloudMessageConstPtr& m)
  {
    std::lock_guard<std::mutex> lock(mutex);
    messages.push_back(m);
    cv.notify_all();
  }
  bool waitCount(std::size_t n, double seconds = 10.0)
  {
    std::unique_lock<std::mutex> lock(mutex);
    return cv.wait_for(lock, std::chrono::duration<double>(seconds), [&] { return messages.size() >= n; });
  }
  std::size_t size()
  {
    std::lock_guard<std::mutex> lock(mutex);
    return messages.size();
  }
};

/// A stage input (subscribeCloud) on `topic` that keeps every cloud it receives.
struct Input : Received
{
  Input(const std::string& topic, uint32_t queue)
      : sub(tabletop::subscribeCloud(nh, topic, queue, [this](const CloudMessageConstPtr& m) { add(m); }))
  {
  }
  ros::NodeHandle nh;
  ros::Subscriber sub;
};

/// A publisher that knows when a subscriber connected (roscpp's connect callback), so that the test
/// waits on that event instead of polling the subscriber count.
template <class M>
struct Publisher
{
  Publisher(ros::NodeHandle& nh, const std::string& topic, uint32_t queue)
  {
    pub = nh.advertise<M>(topic, queue,
                          [this](const ros::SingleSubscriberPublisher&)
                          {
                            std::lock_guard<std::mutex> lock(mutex);
                            ++connections;
                            cv.notify_all();
                          });
  }
  bool waitConnected(double seconds = 10.0)
  {
    std::unique_lock<std::mutex> lock(mutex);
    return cv.wait_for(lock, std::chrono::duration<double>(seconds), [&] { return connections > 0; });
  }
  template <class P>
  void publish(const P& m) const
  {
    pub.publish(m);
  }

  ros::Publisher pub;
  std::mutex mutex;
  std::condition_variable cv;
  int connections = 0;
};

float firstX(const CloudMessage& m)
{
  if (const auto* c = std::get_if<tabletop::CloudConstPtr<pcl::PointXYZRGB>>(&m.cloud)) return (*c)->points[0].x;
  if (m.raw && m.raw->data.size() >= 4)
  {
    float x;
    std::memcpy(&x, m.raw->data.data(), 4);
    return x;
  }
  return -1000.f;
}
}  // namespace

// A camera driver's PointCloud2 in the same process: the first cloud arrives serialized (and tells
// the input which type its publisher has); every later one is the publisher's own object.
TEST(CloudSubscriber, PointCloud2InProcessWithoutCopy)
{
  Input got("/cs/pc2", 10);
  ros::NodeHandle nh;
  Publisher<sensor_msgs::PointCloud2> pub(nh, "/cs/pc2", 10);
  ASSERT_TRUE(pub.waitConnected());
  std::vector<sensor_msgs::PointCloud2Ptr> sent;
  for (uint32_t i = 0; i < 5; ++i)
  {
    sent.push_back(cloud2(static_cast<float>(i), i, true));
    pub.publish(sent.back());
    ASSERT_TRUE(got.waitCount(i + 1)) << "cloud " << i << " did not arrive";
  }
  // An XYZRGB cloud, decoded once into the typed cloud from the publisher's bytes; it is also the
  // sentinel: one publisher's clouds arrive in order, so once it arrived as the sixth, every cloud
  // before it came exactly once.
  auto plain = cloud2(7.f, 9, false);
  pub.publish(plain);
  ASSERT_TRUE(got.waitCount(6));
  ASSERT_EQ(got.size(), 6u) << "each cloud exactly once";
  ASSERT_EQ(got.messages[5]->header.seq, 9u) << "each cloud exactly once, the sentinel last";
  for (std::size_t i = 0; i < 5; ++i)
  {
    SCOPED_TRACE("cloud " + std::to_string(i));
    const CloudMessage& m = *got.messages[i];
    EXPECT_EQ(m.header.seq, i);
    EXPECT_EQ(m.header.stamp, sent[i]->header.stamp);
    ASSERT_TRUE(m.raw) << "a cloud with colour and intensity is kept as it came";
    EXPECT_EQ(firstX(m), static_cast<float>(i));
    if (i >= 1)
    {
      EXPECT_EQ(m.raw.get(), sent[i].get()) << "handed over in process, the publisher's PointCloud2 itself";
    }
  }
  const CloudMessage& m = *got.messages[5];
  ASSERT_TRUE(std::holds_alternative<tabletop::CloudConstPtr<pcl::PointXYZRGB>>(m.cloud))
      << tabletop::describe(m.cloud);
  const auto& c = *std::get<tabletop::CloudConstPtr<pcl::PointXYZRGB>>(m.cloud);
  const auto expected = smallCloud(7.f);
  ASSERT_EQ(c.size(), expected.size());
  EXPECT_EQ(c.width, 8u);
  EXPECT_EQ(c.height, 4u);
  for (std::size_t i = 0; i < c.size(); ++i)
  {
    EXPECT_EQ(c.points[i].x, expected.points[i].x);
    EXPECT_EQ(c.points[i].y, expected.points[i].y);
    EXPECT_EQ(c.points[i].rgba, expected.points[i].rgba);
  }
  EXPECT_EQ(m.header.seq, 9u);
}

// One of our stages' CloudMessage in the same process: the very same object, from the first on.
TEST(CloudSubscriber, CloudMessageInProcessIsTheSameObject)
{
  Input got("/cs/ours", 10);
  ros::NodeHandle nh;
  Publisher<CloudMessage> pub(nh, "/cs/ours", 10);
  ASSERT_TRUE(pub.waitConnected());
  std::vector<tabletop::CloudMessagePtr> sent;
  for (uint32_t i = 0; i < 4; ++i)
  {
    std_msgs::Header h;
    h.seq = i;
    h.stamp = ros::Time(200, i);
    h.frame_id = "camera";
    sent.push_back(tabletop::makeCloudMessage<pcl::PointXYZRGB>(
        h, boost::make_shared<pcl::PointCloud<pcl::PointXYZRGB>>(smallCloud(static_cast<float>(i)))));
    pub.publish(tabletop::CloudMessageConstPtr(sent.back()));
    ASSERT_TRUE(got.waitCount(i + 1));
  }
  // A fifth cloud as the sentinel: once it arrived fifth, each of the four came exactly once.
  std_msgs::Header last;
  last.seq = 99;
  last.stamp = ros::Time(200, 99);
  pub.publish(tabletop::CloudMessageConstPtr(tabletop::makeCloudMessage<pcl::PointXYZRGB>(
      last, boost::make_shared<pcl::PointCloud<pcl::PointXYZRGB>>(smallCloud(99.f)))));
  ASSERT_TRUE(got.waitCount(5));
  ASSERT_EQ(got.size(), 5u);
  ASSERT_EQ(got.messages[4]->header.stamp, last.stamp) << "each cloud exactly once, the sentinel last";
  for (std::size_t i = 0; i < 4; ++i)
    EXPECT_EQ(got.messages[i].get(), sent[i].get()) << "cloud " << i << ": a copy, not the publisher's object";
}

// Publishers of both types on one topic: every cloud once, each read as what it is (the input
// settles after at most two switches; the clouds it then takes serialized are still right).
TEST(CloudSubscriber, BothTypesOnOneTopic)
{
  Input got("/cs/mixed", 50);
  ros::NodeHandle nh;
  Publisher<sensor_msgs::PointCloud2> pc2(nh, "/cs/mixed", 50);
  Publisher<CloudMessage> ours(nh, "/cs/mixed", 50);
  ASSERT_TRUE(pc2.waitConnected());
  ASSERT_TRUE(ours.waitConnected());
  const int n = 20;
  for (int i = 0; i < n; ++i)
  {
    if (i % 2 == 0)
      pc2.publish(cloud2(static_cast<float>(i), static_cast<uint32_t>(i), i % 4 == 0));
    else
    {
      std_msgs::Header h;
      h.seq = static_cast<uint32_t>(i);
      h.stamp = ros::Time(100, static_cast<uint32_t>(i));
      h.frame_id = "camera";
      ours.publish(tabletop::CloudMessageConstPtr(tabletop::makeCloudMessage<pcl::PointXYZRGB>(
          h, boost::make_shared<pcl::PointCloud<pcl::PointXYZRGB>>(smallCloud(static_cast<float>(i))))));
    }
    ASSERT_TRUE(got.waitCount(static_cast<std::size_t>(i + 1))) << "cloud " << i << " did not arrive";
  }
  // A sentinel from each publisher (each one's clouds arrive in order): once both arrived, every
  // cloud before them has, and the count says whether one came twice.
  pc2.publish(cloud2(1000.f, 1000, false));
  std_msgs::Header last;
  last.seq = 1001;
  last.stamp = ros::Time(100, 1001);
  ours.publish(tabletop::CloudMessageConstPtr(tabletop::makeCloudMessage<pcl::PointXYZRGB>(
      last, boost::make_shared<pcl::PointCloud<pcl::PointXYZRGB>>(smallCloud(1001.f)))));
  ASSERT_TRUE(got.waitCount(static_cast<std::size_t>(n + 2)));
  ASSERT_EQ(got.size(), static_cast<std::size_t>(n + 2)) << "each cloud exactly once";
  for (int k = 0; k < 2; ++k)
  {
    const auto stamp = got.messages[static_cast<std::size_t>(n + k)]->header.stamp;
    EXPECT_TRUE(stamp == ros::Time(100, 1000) || stamp == ros::Time(100, 1001)) << "the sentinels last";
  }
  for (int i = 0; i < n; ++i)
  {
    const CloudMessage& m = *got.messages[i];
    // (the stamp names the cloud: roscpp renumbers header.seq of the clouds it serializes)
    EXPECT_EQ(m.header.stamp, ros::Time(100, static_cast<uint32_t>(i)));
    EXPECT_EQ(m.error, "") << "cloud " << i;
    EXPECT_EQ(firstX(m), static_cast<float>(i)) << "cloud " << i;
  }
}

int main(int argc, char** argv)
{
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_cloud_subscriber");
  ros::AsyncSpinner spinner(2);
  spinner.start();
  const int rc = RUN_ALL_TESTS();
  spinner.stop();
  return rc;
}
