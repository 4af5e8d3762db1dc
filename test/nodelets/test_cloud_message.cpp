// Offline checks of CloudMessage's PointCloud2 decoding (no master): the one-copy decoder gives
// exactly what pcl::fromROSMsg gives, for PCL's own layouts and for foreign ones (other field
// order, padding inside points and at row ends, rgba, normals), through the wire format too.
#include <gtest/gtest.h>
#include <pcl_conversions/pcl_conversions.h>
#include <ros/serialization.h>
#include <sensor_msgs/point_cloud2_iterator.h>

#include <algorithm>
#include <cstring>
#include <random>
#include <sstream>

#include "nodelets/pointcloud2_decoder.h"

namespace
{
using tabletop::AnyCloud;
using tabletop::CloudConstPtr;
using tabletop::CloudMessage;
using tabletop::LayoutRequest;

std_msgs::Header header()
{
  std_msgs::Header h;
  h.frame_id = "camera_rgb_optical_frame";
  h.stamp = ros::Time(1797133225, 408474291);
  h.seq = 7;
  return h;
}

template <typename PointT>
pcl::PointCloud<PointT> organized(uint32_t width, uint32_t height, unsigned seed)
{
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-1.f, 1.f);
  pcl::PointCloud<PointT> c(width, height);
  for (auto& p : c.points)
  {
    p.x = u(rng);
    p.y = u(rng);
    p.z = 1.f + u(rng);
    if constexpr (pcl::traits::has_color_v<PointT>) p.rgba = static_cast<uint32_t>(rng());
    if constexpr (pcl::traits::has_intensity_v<PointT>) p.intensity = u(rng);
    if constexpr (pcl::traits::has_normal_v<PointT>)
    {
      p.normal_x = u(rng);
      p.normal_y = u(rng);
      p.normal_z = u(rng);
      p.curvature = u(rng);
    }
  }
  c.points[3].x = c.points[3].y = c.points[3].z = std::numeric_limits<float>::quiet_NaN();
  c.is_dense = false;
  return c;
}

CloudMessage rawMessage(const sensor_msgs::PointCloud2& msg)
{
  CloudMessage m;
  m.header = msg.header;
  m.raw = boost::make_shared<sensor_msgs::PointCloud2>(msg);
  return m;
}

// A message's bytes on the wire.
template <class M>
std::vector<uint8_t> wireBytes(const M& msg)
{
  std::vector<uint8_t> bytes(ros::serialization::serializationLength(msg));
  ros::serialization::OStream out(bytes.data(), static_cast<uint32_t>(bytes.size()));
  ros::serialization::serialize(out, msg);
  return bytes;
}

// The first `length` of those bytes read as a CloudMessage, as roscpp does for a subscriber.
CloudMessage readCloudMessage(std::vector<uint8_t> bytes, std::size_t length)
{
  CloudMessage m;
  ros::serialization::IStream in(bytes.data(), static_cast<uint32_t>(length));
  ros::serialization::deserialize(in, m);
  return m;
}

// The PointCloud2 serialized and read back as a CloudMessage, as it arrives from another process.
CloudMessage wireMessage(const sensor_msgs::PointCloud2& msg)
{
  std::vector<uint8_t> bytes = wireBytes(msg);
  const std::size_t length = bytes.size();
  return readCloudMessage(std::move(bytes), length);
}

template <typename PointT>
void expectSame(const pcl::PointCloud<PointT>& a, const pcl::PointCloud<PointT>& b, bool headers = true);

// Decodes msg per `request` both ways: as a raw PointCloud2 (a message held in process) and through
// the wire (decoded as it is read, from the stream's bytes); both must give the same cloud.
template <typename PointT>
CloudConstPtr<PointT> decode(const sensor_msgs::PointCloud2& msg, const std::string& request = "auto")
{
  LayoutRequest r;
  EXPECT_TRUE(tabletop::parseLayoutRequest(request, r));
  AnyCloud out;
  const std::string why = tabletop::resolveCloud(rawMessage(msg), r, out);
  EXPECT_EQ(why, "");
  EXPECT_TRUE(std::holds_alternative<CloudConstPtr<PointT>>(out)) << "decoded as " << tabletop::describe(out);
  if (!std::holds_alternative<CloudConstPtr<PointT>>(out)) return nullptr;

  const CloudMessage wire = wireMessage(msg);
  EXPECT_EQ(wire.error, "");
  EXPECT_GE(wire.decoded_layout, 0) << "a valid cloud of one of our layouts is decoded as it is read";
  EXPECT_TRUE(wire.raw && wire.raw->data.empty()) << "its bytes are not kept a second time";
  AnyCloud from_wire;
  EXPECT_EQ(tabletop::resolveCloud(wire, r, from_wire), "");
  EXPECT_TRUE(std::holds_alternative<CloudConstPtr<PointT>>(from_wire))
      << "from the wire as " << tabletop::describe(from_wire);
  if (std::holds_alternative<CloudConstPtr<PointT>>(from_wire))
  {
    SCOPED_TRACE("through the wire, point_type " + request);
    expectSame(*std::get<CloudConstPtr<PointT>>(out), *std::get<CloudConstPtr<PointT>>(from_wire));
  }
  return std::get<CloudConstPtr<PointT>>(out);
}

// Byte for byte, each field of the point type (NaN == NaN through the bytes).
template <typename PointT>
void expectSame(const pcl::PointCloud<PointT>& a, const pcl::PointCloud<PointT>& b, bool headers)
{
  ASSERT_EQ(a.width, b.width);
  ASSERT_EQ(a.height, b.height);
  EXPECT_EQ(a.is_dense, b.is_dense);
  if (headers)
  {
    EXPECT_EQ(a.header.stamp, b.header.stamp);
    EXPECT_EQ(a.header.frame_id, b.header.frame_id);
  }
  for (std::size_t i = 0; i < a.size(); ++i)
  {
    ASSERT_EQ(std::memcmp(a[i].data, b[i].data, 3 * sizeof(float)), 0) << "xyz of point " << i;
    if constexpr (pcl::traits::has_color_v<PointT>) ASSERT_EQ(a[i].rgba, b[i].rgba) << "point " << i;
    if constexpr (pcl::traits::has_intensity_v<PointT>) ASSERT_EQ(a[i].intensity, b[i].intensity) << "point " << i;
    if constexpr (pcl::traits::has_normal_v<PointT>)
    {
      ASSERT_EQ(std::memcmp(a[i].normal, b[i].normal, 3 * sizeof(float)), 0) << "normal of point " << i;
      ASSERT_EQ(a[i].curvature, b[i].curvature) << "point " << i;
    }
  }
}

template <typename PointT>
void roundTrip(const std::string& request = "auto")
{
  auto truth = organized<PointT>(64, 48, 1);
  sensor_msgs::PointCloud2 msg;
  pcl::toROSMsg(truth, msg);
  msg.header = header();
  pcl::PointCloud<PointT> reference;
  pcl::fromROSMsg(msg, reference);
  auto got = decode<PointT>(msg, request);
  ASSERT_TRUE(got);
  expectSame(reference, *got);
  expectSame(truth, *got, false);  // toROSMsg/decode keeps every value
  EXPECT_EQ(got->header.frame_id, "camera_rgb_optical_frame");
}

TEST(CloudMessageDecode, PclLayoutsEqualFromROSMsg)
{
  roundTrip<pcl::PointXYZ>();
  roundTrip<pcl::PointXYZRGB>();
  roundTrip<pcl::PointXYZI>();
  roundTrip<pcl::PointNormal>();
  roundTrip<pcl::PointXYZRGBNormal>();
  roundTrip<pcl::PointXYZINormal>();
}

// A driver's own layout: rgba first, then z y x in reverse order, a 4-byte gap, 28-byte points and
// 12 bytes of padding after each row.
sensor_msgs::PointCloud2 foreignLayout(const pcl::PointCloud<pcl::PointXYZRGB>& truth)
{
  sensor_msgs::PointCloud2 msg;
  msg.header = header();
  msg.width = truth.width;
  msg.height = truth.height;
  auto field = [](const char* name, uint32_t offset, uint8_t type)
  {
    sensor_msgs::PointField f;
    f.name = name;
    f.offset = offset;
    f.datatype = type;
    f.count = 1;
    return f;
  };
  msg.fields = {field("rgba", 0, sensor_msgs::PointField::UINT32), field("z", 8, sensor_msgs::PointField::FLOAT32),
                field("y", 12, sensor_msgs::PointField::FLOAT32), field("x", 16, sensor_msgs::PointField::FLOAT32),
                field("label", 20, sensor_msgs::PointField::UINT32)};
  msg.point_step = 28;
  msg.row_step = msg.width * msg.point_step + 12;
  msg.is_dense = false;
  msg.data.assign(std::size_t(msg.row_step) * msg.height, 0xAB);
  for (uint32_t r = 0; r < msg.height; ++r)
    for (uint32_t c = 0; c < msg.width; ++c)
    {
      const auto& p = truth.at(c, r);
      uint8_t* d = msg.data.data() + std::size_t(r) * msg.row_step + std::size_t(c) * msg.point_step;
      std::memcpy(d + 0, &p.rgba, 4);
      std::memcpy(d + 8, &p.z, 4);
      std::memcpy(d + 12, &p.y, 4);
      std::memcpy(d + 16, &p.x, 4);
      const uint32_t label = r * msg.width + c;
      std::memcpy(d + 20, &label, 4);
    }
  return msg;
}

TEST(CloudMessageDecode, ForeignLayoutWithPadding)
{
  const auto truth = organized<pcl::PointXYZRGB>(33, 17, 2);
  const auto msg = foreignLayout(truth);
  auto got = decode<pcl::PointXYZRGB>(msg);
  ASSERT_TRUE(got);
  pcl::PointCloud<pcl::PointXYZRGB> reference;
  pcl::fromROSMsg(msg, reference);
  expectSame(reference, *got);
  expectSame(truth, *got, false);
  EXPECT_EQ(got->width, 33u);
  EXPECT_EQ(got->height, 17u);

  // point_type xyz on the same bytes: only the coordinates.
  auto xyz = decode<pcl::PointXYZ>(msg, "xyz");
  ASSERT_TRUE(xyz);
  for (std::size_t i = 0; i < truth.size(); ++i)
    ASSERT_EQ(std::memcmp((*xyz)[i].data, truth[i].data, 12), 0) << "point " << i;
}

// A field of the point type that the message lacks (here a normal cloud without curvature) is left
// at its default, silently: PCL's createMapping printed "Failed to find match for field" on every frame.
TEST(CloudMessageDecode, AbsentFieldsAreQuiet)
{
  const auto truth = organized<pcl::PointNormal>(16, 8, 5);
  sensor_msgs::PointCloud2 msg;
  pcl::toROSMsg(truth, msg);
  msg.fields.erase(std::remove_if(msg.fields.begin(), msg.fields.end(),
                                  [](const sensor_msgs::PointField& f) { return f.name == "curvature"; }),
                   msg.fields.end());
  testing::internal::CaptureStderr();
  auto got = decode<pcl::PointNormal>(msg);
  const std::string err = testing::internal::GetCapturedStderr();
  EXPECT_EQ(err.find("Failed to find match"), std::string::npos) << err;
  ASSERT_TRUE(got);
  for (std::size_t i = 0; i < truth.size(); ++i)
  {
    if (i == 3) continue;  // the NaN point
    ASSERT_EQ((*got)[i].x, truth[i].x) << i;
    ASSERT_EQ((*got)[i].normal_z, truth[i].normal_z) << i;
  }
}

// Through ros::serialization, as a PointCloud2 from another process arrives.
TEST(CloudMessageDecode, FromTheWire)
{
  const auto truth = organized<pcl::PointXYZRGB>(40, 30, 3);
  const auto msg = foreignLayout(truth);
  const std::vector<uint8_t> bytes = wireBytes(msg);
  const CloudMessage m = readCloudMessage(bytes, bytes.size());
  ASSERT_EQ(m.error, "");
  EXPECT_EQ(m.header.stamp, header().stamp);
  AnyCloud cloud;
  ASSERT_EQ(tabletop::resolveCloud(m, LayoutRequest(), cloud), "");
  ASSERT_TRUE(std::holds_alternative<CloudConstPtr<pcl::PointXYZRGB>>(cloud));
  expectSame(truth, *std::get<CloudConstPtr<pcl::PointXYZRGB>>(cloud), false);

  // Cut short: the stage gets the frame with the reason, nothing throws.
  const CloudMessage cut = readCloudMessage(bytes, bytes.size() / 2);
  EXPECT_NE(cut.error.find("truncated"), std::string::npos) << cut.error;
  EXPECT_EQ(cut.header.stamp, header().stamp);
}

TEST(CloudMessageDecode, RefusesInconsistentLayouts)
{
  const auto truth = organized<pcl::PointXYZRGB>(8, 4, 4);
  auto msg = foreignLayout(truth);
  AnyCloud out;
  auto bad = msg;
  bad.point_step = 16;  // the x field ends at 20
  bad.row_step = bad.width * bad.point_step;
  EXPECT_NE(tabletop::resolveCloud(rawMessage(bad), LayoutRequest(), out).find("point_step"), std::string::npos);
  bad = msg;
  bad.data.resize(bad.data.size() - 1);
  EXPECT_NE(tabletop::resolveCloud(rawMessage(bad), LayoutRequest(), out).find("data has"), std::string::npos);
  bad = msg;
  bad.row_step = bad.width * bad.point_step - 1;
  EXPECT_NE(tabletop::resolveCloud(rawMessage(bad), LayoutRequest(), out).find("row_step"), std::string::npos);
  bad = msg;
  bad.fields[1].name = "w";
  EXPECT_NE(tabletop::resolveCloud(rawMessage(bad), LayoutRequest(), out).find("no 'z'"), std::string::npos);
  EXPECT_TRUE(std::holds_alternative<std::monostate>(out));

  // The same through the wire: not decoded on arrival, the bytes kept, the same reason for the stage.
  bad = msg;
  bad.row_step = bad.width * bad.point_step - 1;
  CloudMessage wire = wireMessage(bad);
  EXPECT_EQ(wire.decoded_layout, -1);
  EXPECT_EQ(tabletop::resolveCloud(wire, LayoutRequest(), out).find("row_step") != std::string::npos, true);
  bad = msg;
  bad.fields[1].name = "w";
  wire = wireMessage(bad);
  EXPECT_EQ(wire.decoded_layout, -1);
  EXPECT_NE(tabletop::resolveCloud(wire, LayoutRequest(), out).find("no 'z'"), std::string::npos);
  EXPECT_TRUE(std::holds_alternative<std::monostate>(out));
}

// A cloud decoded on arrival meets every point_type request as the bytes would have: xyzrgb on a cloud
// without colour is refused with the same reason; a cloud with both colour and intensity keeps its bytes
// (point_type xyzi needs the intensity that the automatic xyzrgb decoding drops).
TEST(CloudMessageDecode, RequestsOnCloudsDecodedOnArrival)
{
  auto xyzi = organized<pcl::PointXYZI>(20, 10, 4);
  sensor_msgs::PointCloud2 msg;
  pcl::toROSMsg(xyzi, msg);
  msg.header = header();
  const CloudMessage wire = wireMessage(msg);
  ASSERT_EQ(wire.decoded_layout, static_cast<int>(tabletop::PointLayout::XYZI));
  AnyCloud out;
  LayoutRequest rgb;
  ASSERT_TRUE(tabletop::parseLayoutRequest("xyzrgb", rgb));
  EXPECT_NE(tabletop::resolveCloud(wire, rgb, out).find("no rgb/rgba field"), std::string::npos);
  EXPECT_TRUE(std::holds_alternative<std::monostate>(out));
  decode<pcl::PointXYZ>(msg, "xyz");
  decode<pcl::PointXYZI>(msg, "xyzi");

  pcl::PointCloud<pcl::PointXYZRGBNormal> with_normals = organized<pcl::PointXYZRGBNormal>(20, 10, 5);
  pcl::toROSMsg(with_normals, msg);
  auto xyz_normals = decode<pcl::PointNormal>(msg, "xyz");  // normals are kept, as from the bytes
  ASSERT_TRUE(xyz_normals);
  EXPECT_EQ(std::memcmp((*xyz_normals)[7].normal, with_normals[7].normal, 12), 0);

  // rgb + intensity: bytes kept, both requests served from them.
  sensor_msgs::PointCloud2 both;
  both.header = header();
  both.height = 1;
  both.width = 3;
  sensor_msgs::PointCloud2Modifier modifier(both);
  modifier.setPointCloud2Fields(5, "x", 1, sensor_msgs::PointField::FLOAT32, "y", 1, sensor_msgs::PointField::FLOAT32,
                                "z", 1, sensor_msgs::PointField::FLOAT32, "rgb", 1, sensor_msgs::PointField::FLOAT32,
                                "intensity", 1, sensor_msgs::PointField::FLOAT32);
  modifier.resize(3);
  for (std::size_t i = 0; i < both.data.size(); ++i) both.data[i] = static_cast<uint8_t>(i * 7 % 64);
  const CloudMessage kept = wireMessage(both);
  EXPECT_EQ(kept.decoded_layout, -1);
  ASSERT_TRUE(kept.raw);
  EXPECT_EQ(kept.raw->data, both.data);
  LayoutRequest intensity;
  ASSERT_TRUE(tabletop::parseLayoutRequest("xyzi", intensity));
  EXPECT_EQ(tabletop::resolveCloud(kept, intensity, out), "");
  EXPECT_TRUE(std::holds_alternative<CloudConstPtr<pcl::PointXYZI>>(out));
}

// Every member of every point as pcl::fromROSMsg gives it, the fourth coordinates included (PCL's
// constructor sets them; the bytes after rgba or curvature are padding it leaves unset).
template <typename PointT>
void expectSameBytes(const pcl::PointCloud<PointT>& reference, const pcl::PointCloud<PointT>& got)
{
  ASSERT_EQ(reference.size(), got.size());
  EXPECT_EQ(reference.width, got.width);
  EXPECT_EQ(reference.height, got.height);
  EXPECT_EQ(reference.is_dense, got.is_dense);
  EXPECT_EQ(reference.header.stamp, got.header.stamp);
  EXPECT_EQ(reference.header.frame_id, got.header.frame_id);
  EXPECT_TRUE(got.sensor_origin_.isZero());
  EXPECT_TRUE(got.sensor_orientation_.coeffs().isApprox(Eigen::Quaternionf::Identity().coeffs()));
  for (std::size_t i = 0; i < reference.size(); ++i)
  {
    ASSERT_EQ(std::memcmp(reference[i].data, got[i].data, 4 * sizeof(float)), 0) << "x y z 1 of point " << i;
    if constexpr (pcl::traits::has_color_v<PointT>) ASSERT_EQ(reference[i].rgba, got[i].rgba) << "point " << i;
    if constexpr (pcl::traits::has_normal_v<PointT>)
    {
      ASSERT_EQ(std::memcmp(reference[i].data_n, got[i].data_n, 4 * sizeof(float)), 0) << "normal of point " << i;
      ASSERT_EQ(std::memcmp(&reference[i].curvature, &got[i].curvature, sizeof(float)), 0)
          << "curvature of point " << i;
    }
  }
}

// 640x480 clouds are decoded on the helper threads in row bands, into a cloud of an earlier frame
// when its last holder let it go: the result is still byte for byte pcl::fromROSMsg's, whatever the
// previous frame held (another layout's bytes, other values), and a cloud still held never changes.
TEST(CloudMessageDecode, FullFramesInBandsIntoRecycledClouds)
{
  using Cloud = pcl::PointCloud<pcl::PointXYZRGB>;
  auto frame = [](unsigned seed, bool foreign)
  {
    const auto truth = organized<pcl::PointXYZRGB>(640, 480, seed);
    sensor_msgs::PointCloud2 msg;
    if (foreign)
      msg = foreignLayout(truth);
    else
      pcl::toROSMsg(truth, msg);
    msg.header = header();
    msg.header.seq = seed;
    return msg;
  };
  auto decodeWire = [](const sensor_msgs::PointCloud2& msg) -> CloudConstPtr<pcl::PointXYZRGB>
  {
    const CloudMessage m = wireMessage(msg);
    EXPECT_EQ(m.error, "");
    if (!std::holds_alternative<CloudConstPtr<pcl::PointXYZRGB>>(m.cloud)) return nullptr;
    return std::get<CloudConstPtr<pcl::PointXYZRGB>>(m.cloud);
  };
  auto reference = [](const sensor_msgs::PointCloud2& msg)
  {
    Cloud c;
    pcl::fromROSMsg(msg, c);
    return c;
  };

  const sensor_msgs::PointCloud2 a = frame(11, false), b = frame(12, false), c = frame(13, true), d = frame(14, false);
  CloudConstPtr<pcl::PointXYZRGB> first = decodeWire(a);
  ASSERT_TRUE(first);
  expectSameBytes(reference(a), *first);
  const Cloud* first_address = first.get();

  // Held: the next frame gets another cloud, and the held one keeps frame a.
  CloudConstPtr<pcl::PointXYZRGB> second = decodeWire(b);
  ASSERT_TRUE(second);
  EXPECT_NE(second.get(), first_address);
  expectSameBytes(reference(b), *second);
  expectSameBytes(reference(a), *first);

  // Let go: a later frame of the same layout is decoded into one of them, and shows nothing of a or b.
  const Cloud* second_address = second.get();
  first.reset();
  second.reset();
  CloudConstPtr<pcl::PointXYZRGB> third = decodeWire(d);
  ASSERT_TRUE(third);
  EXPECT_TRUE(third.get() == first_address || third.get() == second_address) << "a cloud let go is decoded into again";
  expectSameBytes(reference(d), *third);
  third.reset();

  // Another layout (rgba first, x y z reversed, row padding) after those: still pcl's bytes.
  CloudConstPtr<pcl::PointXYZRGB> fourth = decodeWire(c);
  ASSERT_TRUE(fourth);
  expectSameBytes(reference(c), *fourth);
  fourth.reset();
  CloudConstPtr<pcl::PointXYZRGB> fifth = decodeWire(a);
  ASSERT_TRUE(fifth);
  expectSameBytes(reference(a), *fifth);

  // Held by a message of this process (resolveCloud of a raw PointCloud2 decodes the same way).
  CloudMessage held = rawMessage(b);
  AnyCloud out;
  ASSERT_EQ(tabletop::resolveCloud(held, LayoutRequest(), out), "");
  ASSERT_TRUE(std::holds_alternative<CloudConstPtr<pcl::PointXYZRGB>>(out));
  expectSameBytes(reference(b), *std::get<CloudConstPtr<pcl::PointXYZRGB>>(out));
  expectSameBytes(reference(a), *fifth);

  // A frame whose fields cover less of the point (normals without curvature) after one that covered
  // it all: the curvature is PCL's default, not the last frame's.
  const auto normals = organized<pcl::PointNormal>(640, 480, 15);
  sensor_msgs::PointCloud2 with_curvature, without;
  pcl::toROSMsg(normals, with_curvature);
  with_curvature.header = header();
  without = with_curvature;
  without.fields.erase(std::remove_if(without.fields.begin(), without.fields.end(),
                                      [](const sensor_msgs::PointField& f) { return f.name == "curvature"; }),
                       without.fields.end());
  for (int round = 0; round < 2; ++round)
    for (const sensor_msgs::PointCloud2* msg : {&with_curvature, &without})
    {
      const CloudMessage m = wireMessage(*msg);
      ASSERT_TRUE(std::holds_alternative<CloudConstPtr<pcl::PointNormal>>(m.cloud));
      pcl::PointCloud<pcl::PointNormal> ref;
      pcl::fromROSMsg(*msg, ref);
      SCOPED_TRACE(msg == &without ? "without curvature" : "with curvature");
      expectSameBytes(ref, *std::get<CloudConstPtr<pcl::PointNormal>>(m.cloud));
    }
}

// VoxelLineage: the voxel of every point survives the stages' selections (crop, prism), a wire round
// trip drops it, and only the lineage of one run pairs with that run's input.
TEST(VoxelLineage, SelectionsPairingAndWire)
{
  using tabletop::VoxelLineage;
  auto run = boost::make_shared<std::vector<int>>(std::vector<int>{0, 0, 1, -1, 2, 3, 3, 4});  // 8 points, 5 voxels
  VoxelLineage voxels;
  voxels.role = VoxelLineage::Role::voxels;
  voxels.run = run;
  voxels.voxel_count = 5;
  VoxelLineage input = voxels;
  input.role = VoxelLineage::Role::input;
  input.map = run;
  EXPECT_TRUE(input.pairs(voxels, 5, 8));
  EXPECT_FALSE(input.pairs(voxels, 4, 8)) << "an identity lineage must cover every voxel";
  EXPECT_FALSE(input.pairs(voxels, 5, 7)) << "the input's size must match its map";

  const VoxelLineage cropped = voxels.select({4, 2, 1});     // e.g. the crop box kept voxels 4, 2, 1
  const VoxelLineage above = cropped.select({2, -1, 0, 7});  // then the prism its points 2 and 0 (7: out of range)
  ASSERT_EQ(above.map->size(), 4u);
  EXPECT_EQ(above.voxelOf(0), 1);
  EXPECT_EQ(above.voxelOf(1), -1);
  EXPECT_EQ(above.voxelOf(2), 4);
  EXPECT_EQ(above.voxelOf(3), -1);
  EXPECT_EQ(above.voxelOf(4), -1);
  EXPECT_TRUE(input.pairs(above, 4, 8));
  EXPECT_FALSE(input.pairs(above, 3, 8));

  VoxelLineage other_run = input;
  other_run.run = boost::make_shared<std::vector<int>>(*run);  // same content, another run
  EXPECT_FALSE(other_run.pairs(above, 4, 8));
  EXPECT_FALSE(voxels.pairs(above, 4, 8)) << "a voxel cloud is no input";
  EXPECT_EQ(VoxelLineage().select({0, 1}).role, VoxelLineage::Role::none);

  // Copies keep it; the wire does not carry it.
  CloudMessage m;
  m.header = header();
  m.cloud = CloudConstPtr<pcl::PointXYZ>(
      boost::make_shared<pcl::PointCloud<pcl::PointXYZ>>(organized<pcl::PointXYZ>(4, 2, 1)));
  m.lineage = input;
  CloudMessage copy(m), assigned;
  assigned = m;
  EXPECT_EQ(copy.lineage.run, run);
  EXPECT_EQ(assigned.lineage.map, run);
  const std::vector<uint8_t> bytes = wireBytes(m);
  const CloudMessage back = readCloudMessage(bytes, bytes.size());
  EXPECT_EQ(back.lineage.role, VoxelLineage::Role::none);
  EXPECT_FALSE(back.lineage.run);
}

}  // namespace

// The trace line bench/trace reads: the mark, the header's seq and stamp and a wall time, on one line.
TEST(Trace, LineHoldsMarkSeqStampAndWallTime)
{
  std::FILE* f = std::tmpfile();
  ASSERT_NE(f, nullptr);
  std_msgs::Header h;
  h.seq = 42;
  h.stamp.fromNSec(1234567890123ull);
  tabletop::writeTraceLine(f, "voxel_grid", h);
  std::rewind(f);
  char buf[256] = {0};
  const std::size_t n = std::fread(buf, 1, sizeof buf - 1, f);
  std::fclose(f);
  const std::string on(buf, n);
  std::istringstream in(on);
  std::string tag, mark;
  unsigned seq = 0;
  unsigned long long stamp = 0, wall = 0;
  in >> tag >> mark >> seq >> stamp >> wall;
  EXPECT_EQ(tag, "TABLETOP_TRACE") << on;
  EXPECT_EQ(mark, "voxel_grid");
  EXPECT_EQ(seq, 42u);
  EXPECT_EQ(stamp, 1234567890123ull);
  EXPECT_GT(wall, stamp);  // now is long after 1970 + 20 minutes
  EXPECT_EQ(std::count(on.begin(), on.end(), '\n'), 1);
}
