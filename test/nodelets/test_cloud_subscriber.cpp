// subscribeCloud() in one process (rostest: it needs a master, but no nodelet): a PointCloud2
// published by another nodelet of the same manager reaches the stage without a copy (after the
// first cloud, which tells the input the publisher's type), a CloudMessage of our own stages as the
// very same object, and a topic with publishers of both types delivers every cloud exactly once,
// each read as what it is.
#include <tabletop_segmentation/nodelets/cloud_subscriber.h>

#include <gtest/gtest.h>
#include <pcl_conversions/pcl_conversions.h>
#include <ros/ros.h>

#include <chrono>
#include <condition_variable>
#include <map>
#include <mutex>
#include <thread>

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

template <class Pub>
bool waitConnected(const Pub& pub, double seconds = 10.0)
{
  const ros::WallTime end = ros::WallTime::now() + ros::WallDuration(seconds);
  while (pub.getNumSubscribers() == 0 && ros::WallTime::now() < end)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  return pub.getNumSubscribers() > 0;
}

float firstX(const CloudMessage& m)
{
  if (const auto* c = std::get_if<tabletop::CloudConstPtr<pcl::PointXYZRGB>>(&m.cloud))
    return (*c)->points[0].x;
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
  ros::Publisher pub = nh.advertise<sensor_msgs::PointCloud2>("/cs/pc2", 10);
  ASSERT_TRUE(waitConnected(pub));
  std::vector<sensor_msgs::PointCloud2Ptr> sent;
  for (uint32_t i = 0; i < 5; ++i)
  {
    sent.push_back(cloud2(static_cast<float>(i), i, true));
    pub.publish(sent.back());
    ASSERT_TRUE(got.waitCount(i + 1)) << "cloud " << i << " did not arrive";
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  ASSERT_EQ(got.size(), 5u) << "each cloud exactly once";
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
  // An XYZRGB cloud is decoded once into the typed cloud, from the publisher's bytes.
  auto plain = cloud2(7.f, 9, false);
  pub.publish(plain);
  ASSERT_TRUE(got.waitCount(6));
  const CloudMessage& m = *got.messages[5];
  ASSERT_TRUE(std::holds_alternative<tabletop::CloudConstPtr<pcl::PointXYZRGB>>(m.cloud)) << tabletop::describe(m.cloud);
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
  ros::Publisher pub = nh.advertise<CloudMessage>("/cs/ours", 10);
  ASSERT_TRUE(waitConnected(pub));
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
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  ASSERT_EQ(got.size(), 4u);
  for (std::size_t i = 0; i < 4; ++i)
    EXPECT_EQ(got.messages[i].get(), sent[i].get()) << "cloud " << i << ": a copy, not the publisher's object";
}

// Publishers of both types on one topic: every cloud once, each read as what it is (the input
// settles after at most two switches; the clouds it then takes serialized are still right).
TEST(CloudSubscriber, BothTypesOnOneTopic)
{
  Input got("/cs/mixed", 50);
  ros::NodeHandle nh;
  ros::Publisher pc2 = nh.advertise<sensor_msgs::PointCloud2>("/cs/mixed", 50);
  ros::Publisher ours = nh.advertise<CloudMessage>("/cs/mixed", 50);
  ASSERT_TRUE(waitConnected(pc2));
  ASSERT_TRUE(waitConnected(ours));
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
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  ASSERT_EQ(got.size(), static_cast<std::size_t>(n)) << "each cloud exactly once";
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
