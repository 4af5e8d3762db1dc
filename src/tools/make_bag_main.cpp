// tabletop_make_bag: writes a rosbag of tabletop scenes with the cloud topic, /tf and /tf_static,
// for a static camera or a camera moving through viewpoints around the table, stamps increasing at
// --rate. Scenes come from the synthetic generator (tabletop_scene) or from a folder of PCD files.
//
// tf tree: <base> -> <camera>_link (on /tf at every frame's stamp; on /tf_static with --static-tf)
//          <camera>_link -> <cloud frame> (the optical frame; /tf_static, latched)
// With --truth FILE the ground truth of generated scenes is written as text, one record a line:
//   frame <index> <sec> <nsec> <tf 0|1> <camera x y z>      (camera position in the base frame)
//   visible <index> <label> <points> <x y z>                (mean of the label's valid points, base frame)
//   object <label> <shape> <x y z> <dx dy dz>               (solid's center in the base frame, dimensions)
//   table <height> <size_x> <size_y>
#include <geometry_msgs/TransformStamped.h>
#include <pcl/PCLPointCloud2.h>
#include <pcl/conversions.h>
#include <pcl/io/pcd_io.h>
#include <pcl_conversions/pcl_conversions.h>
#include <ros/time.h>
#include <rosbag/bag.h>
#include <sensor_msgs/PointCloud2.h>
#include <tf2_msgs/TFMessage.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "scene/scene_generator.h"

namespace
{

const char* kUsage = R"(usage: tabletop_make_bag --out FILE.bag [options]
Scenes:
  --seed N             world seed of the generated scenes (default 1)
  --pcd-dir DIR        use the *.pcd files of DIR (sorted by name) instead of generated scenes
  --frames N           number of clouds (default 6; with --pcd-dir: the number of files)
  --camera MODE        static | moving (default static): moving cycles through --views
                       viewpoints around the table (generated scenes only)
  --views N            viewpoints of the moving camera (default 3)
  --simple             objects apart: no stacked or touching objects
  --no-noise           render without depth/color noise and holes
Timing and frames:
  --rate HZ            clouds per second (default 2)
  --start SEC          stamp of the first cloud, seconds (default 1000)
  --lead-in SEC        the bag starts (with /tf_static) SEC before the first cloud (default 1)
  --topic NAME         cloud topic (default /camera/depth_registered/points)
  --base-frame NAME    (default base_link)
  --camera-frame NAME  optical frame of the clouds (default camera_rgb_optical_frame); its parent
                       is NAME with "_rgb_optical_frame"/"_optical_frame" replaced by "_link"
  --camera-pose "x y z qx qy qz qw"  optical frame in the base frame for --pcd-dir
                       (default: 1 m above the base, looking forward and 45 deg down)
  --static-tf          static camera: base -> camera on /tf_static instead of /tf
  --missing-tf-first K the first K clouds have no /tf (they cannot be transformed)
Output:
  --truth FILE         write the ground truth (generated scenes) as text
  --compress           lz4-compress the bag
)";

struct Options
{
  std::string out, pcd_dir, truth, topic = "/camera/depth_registered/points", base = "base_link",
                                   camera_frame = "camera_rgb_optical_frame", camera_mode = "static";
  uint32_t seed = 1;
  int frames = 6, views = 3, missing_first = 0;
  double rate = 2.0, start = 1000.0, lead_in = 1.0;
  bool simple = false, noise = true, static_tf = false, compress = false;
  bool have_pose = false;
  Eigen::Isometry3f pose = Eigen::Isometry3f::Identity();
};

[[noreturn]] void fail(const std::string& why)
{
  std::cerr << "tabletop_make_bag: " << why << "\n";
  std::exit(2);
}

double toNumber(const std::string& flag, const std::string& text)
{
  try
  {
    std::size_t used = 0;
    const double v = std::stod(text, &used);
    if (used != text.size() || !std::isfinite(v)) throw std::invalid_argument(text);
    return v;
  }
  catch (const std::exception&)
  {
    fail(flag + " expects a number, got '" + text + "'");
  }
}

int toInt(const std::string& flag, const std::string& text, int lo, int hi)
{
  const double v = toNumber(flag, text);
  if (v != std::floor(v) || v < lo || v > hi)
    fail(flag + " expects an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got '" + text + "'");
  return static_cast<int>(v);
}

Options parse(int argc, char** argv)
{
  Options o;
  for (int i = 1; i < argc; ++i)
  {
    const std::string a = argv[i];
    auto value = [&]() -> std::string
    {
      if (i + 1 >= argc) fail(a + " needs a value");
      return argv[++i];
    };
    if (a == "-h" || a == "--help")
    {
      std::cout << kUsage;
      std::exit(0);
    }
    else if (a == "--out")
      o.out = value();
    else if (a == "--seed")
      o.seed = static_cast<uint32_t>(toInt(a, value(), 0, 1 << 30));
    else if (a == "--pcd-dir")
      o.pcd_dir = value();
    else if (a == "--frames")
      o.frames = toInt(a, value(), 1, 100000);
    else if (a == "--camera")
    {
      o.camera_mode = value();
      if (o.camera_mode != "static" && o.camera_mode != "moving")
        fail("--camera must be static or moving, got '" + o.camera_mode + "'");
    }
    else if (a == "--views")
      o.views = toInt(a, value(), 1, tabletop::scene::kMaxViewpoints);
    else if (a == "--simple")
      o.simple = true;
    else if (a == "--no-noise")
      o.noise = false;
    else if (a == "--rate")
    {
      o.rate = toNumber(a, value());
      if (!(o.rate > 0.0 && o.rate <= 1000.0)) fail("--rate must be in (0, 1000] Hz");
    }
    else if (a == "--start")
    {
      o.start = toNumber(a, value());
      if (!(o.start >= 1.0 && o.start < 4e9)) fail("--start must be in [1, 4e9) s");
    }
    else if (a == "--lead-in")
    {
      o.lead_in = toNumber(a, value());
      if (!(o.lead_in >= 0.0 && o.lead_in <= 60.0)) fail("--lead-in must be in [0, 60] s");
    }
    else if (a == "--topic")
      o.topic = value();
    else if (a == "--base-frame")
      o.base = value();
    else if (a == "--camera-frame")
      o.camera_frame = value();
    else if (a == "--camera-pose")
    {
      std::istringstream in(value());
      float v[7];
      for (float& x : v)
        if (!(in >> x)) fail("--camera-pose expects \"x y z qx qy qz qw\"");
      Eigen::Quaternionf q(v[6], v[3], v[4], v[5]);
      if (!(q.norm() > 1e-6f)) fail("--camera-pose: the quaternion is zero");
      o.pose = Eigen::Translation3f(v[0], v[1], v[2]) * q.normalized();
      o.have_pose = true;
    }
    else if (a == "--static-tf")
      o.static_tf = true;
    else if (a == "--missing-tf-first")
      o.missing_first = toInt(a, value(), 0, 100000);
    else if (a == "--truth")
      o.truth = value();
    else if (a == "--compress")
      o.compress = true;
    else
      fail("unknown option '" + a + "' (see --help)");
  }
  if (o.out.empty()) fail("--out FILE.bag is required (see --help)");
  if (o.base.empty() || o.camera_frame.empty() || o.topic.empty())
    fail("--base-frame, --camera-frame and --topic must not be empty");
  if (o.base == o.camera_frame) fail("--base-frame and --camera-frame must differ");
  if (!o.pcd_dir.empty() && o.camera_mode == "moving") fail("--camera moving needs generated scenes (no --pcd-dir)");
  if (!o.pcd_dir.empty() && !o.truth.empty()) fail("--truth needs generated scenes (no --pcd-dir)");
  if (o.static_tf && o.camera_mode == "moving") fail("--static-tf is for a static camera");
  return o;
}

std::string linkFrame(const std::string& optical)
{
  for (const std::string suffix : {"_rgb_optical_frame", "_depth_optical_frame", "_optical_frame"})
    if (optical.size() > suffix.size() && optical.compare(optical.size() - suffix.size(), suffix.size(), suffix) == 0)
      return optical.substr(0, optical.size() - suffix.size()) + "_link";
  return optical + "_link";
}

/// Optical frame in the camera link frame (REP-103: optical z = link x, x = -link y, y = -link z).
Eigen::Isometry3f opticalInLink()
{
  Eigen::Matrix3f r;
  r.col(0) = Eigen::Vector3f(0, -1, 0);
  r.col(1) = Eigen::Vector3f(0, 0, -1);
  r.col(2) = Eigen::Vector3f(1, 0, 0);
  Eigen::Isometry3f t = Eigen::Isometry3f::Identity();
  t.linear() = r;
  return t;
}

geometry_msgs::TransformStamped toTransform(const Eigen::Isometry3f& pose, const std::string& parent,
                                            const std::string& child, const ros::Time& stamp)
{
  geometry_msgs::TransformStamped t;
  t.header.stamp = stamp;
  t.header.frame_id = parent;
  t.child_frame_id = child;
  t.transform.translation.x = pose.translation().x();
  t.transform.translation.y = pose.translation().y();
  t.transform.translation.z = pose.translation().z();
  const Eigen::Quaternionf q(pose.linear());
  t.transform.rotation.x = q.x();
  t.transform.rotation.y = q.y();
  t.transform.rotation.z = q.z();
  t.transform.rotation.w = q.w();
  return t;
}

Eigen::Isometry3f defaultPcdPose()
{
  // Optical frame 1 m above the base, looking along base x, pitched 45 degrees down.
  const Eigen::Isometry3f link =
      Eigen::Translation3f(0, 0, 1.0f) * Eigen::AngleAxisf(static_cast<float>(M_PI / 4), Eigen::Vector3f::UnitY());
  return link * opticalInLink();
}

}  // namespace

int main(int argc, char** argv)
{
  const Options o = parse(argc, argv);
  ros::Time::init();

  std::vector<std::string> pcds;
  if (!o.pcd_dir.empty())
  {
    std::error_code ec;
    for (const auto& entry : std::filesystem::directory_iterator(o.pcd_dir, ec))
      if (entry.path().extension() == ".pcd") pcds.push_back(entry.path().string());
    if (ec) fail("cannot read the folder '" + o.pcd_dir + "': " + ec.message());
    std::sort(pcds.begin(), pcds.end());
    if (pcds.empty()) fail("no .pcd file in '" + o.pcd_dir + "'");
  }
  const int frames = pcds.empty() ? o.frames : static_cast<int>(pcds.size());

  tabletop::scene::World world;
  std::vector<tabletop::scene::Camera> cameras;
  if (pcds.empty())
  {
    tabletop::scene::WorldSpec spec;
    spec.seed = o.seed;
    if (o.simple)
    {
      spec.allow_stacked = false;
      spec.allow_touching = false;
      spec.clearance = 0.06;
    }
    try
    {
      world = tabletop::scene::generateWorld(spec);
      if (o.camera_mode == "moving")
        cameras = tabletop::scene::viewpointsAround(world, o.views, o.seed);
      else
        cameras.push_back(tabletop::scene::defaultCamera(world, o.seed));
    }
    catch (const std::exception& e)
    {
      fail(std::string("scene generation failed: ") + e.what());
    }
  }

  rosbag::Bag bag;
  try
  {
    bag.open(o.out, rosbag::bagmode::Write);
    if (o.compress) bag.setCompression(rosbag::compression::LZ4);
  }
  catch (const std::exception& e)
  {
    fail("cannot write '" + o.out + "': " + e.what());
  }
  std::ofstream truth;
  if (!o.truth.empty())
  {
    truth.open(o.truth);
    if (!truth) fail("cannot write '" + o.truth + "'");
    truth << std::fixed;
    truth.precision(6);
    truth << "table " << world.table_height << " " << world.table_size.x() << " " << world.table_size.y() << "\n";
    for (const auto& obj : world.objects)
    {
      const Eigen::Vector3f c = obj.pose.translation();
      truth << "object " << obj.label << " " << obj.shape << " " << c.x() << " " << c.y() << " " << c.z() << " "
            << obj.dimensions.x() << " " << obj.dimensions.y() << " " << obj.dimensions.z() << "\n";
    }
  }

  const std::string link = linkFrame(o.camera_frame);
  const ros::Time start(o.start);
  auto latched = boost::make_shared<ros::M_string>();
  (*latched)["callerid"] = "/tabletop_make_bag";
  (*latched)["latching"] = "1";
  // A given connection header is stored as is: it must name the type itself.
  (*latched)["topic"] = "/tf_static";
  (*latched)["type"] = ros::message_traits::datatype<tf2_msgs::TFMessage>();
  (*latched)["md5sum"] = ros::message_traits::md5sum<tf2_msgs::TFMessage>();
  (*latched)["message_definition"] = ros::message_traits::definition<tf2_msgs::TFMessage>();

  // /tf_static: link -> optical (and, with --static-tf, base -> link), once, before the first cloud.
  const Eigen::Isometry3f optical_in_link = opticalInLink();
  auto cameraLink = [&](int i)
  {
    const Eigen::Isometry3f optical_in_base = pcds.empty()
                                                  ? cameras[static_cast<std::size_t>(i) % cameras.size()].pose_in_base
                                                  : (o.have_pose ? o.pose : defaultPcdPose());
    return Eigen::Isometry3f(optical_in_base * optical_in_link.inverse());
  };
  tf2_msgs::TFMessage statics;
  statics.transforms.push_back(toTransform(optical_in_link, link, o.camera_frame, start));
  if (o.static_tf) statics.transforms.push_back(toTransform(cameraLink(0), o.base, link, start));
  const ros::Duration lead(std::min(0.01, 0.25 / o.rate));
  // The bag starts --lead-in seconds before the first cloud (with /tf_static), as a recording that
  // was started before the camera: listeners that connect late still get every cloud.
  bag.write("/tf_static", start - lead - ros::Duration(o.lead_in), statics, latched);

  for (int i = 0; i < frames; ++i)
  {
    const ros::Time stamp = start + ros::Duration(i / o.rate);
    const bool has_tf = !o.static_tf && i >= o.missing_first;
    if (has_tf)
    {
      tf2_msgs::TFMessage tf;
      tf.transforms.push_back(toTransform(cameraLink(i), o.base, link, stamp));
      bag.write("/tf", stamp - lead, tf);
    }
    sensor_msgs::PointCloud2 msg;
    Eigen::Vector3f camera_position = cameraLink(i).translation();
    if (pcds.empty())
    {
      tabletop::scene::RenderSpec render;
      render.noise = o.noise;
      render.nan_holes = o.noise;
      render.seed = o.seed * 1000u + static_cast<uint32_t>(i);
      const auto& camera = cameras[static_cast<std::size_t>(i) % cameras.size()];
      tabletop::scene::Scene scene;
      try
      {
        scene = tabletop::scene::render(world, camera, render);
      }
      catch (const std::exception& e)
      {
        fail(std::string("rendering failed: ") + e.what());
      }
      pcl::PCLPointCloud2 pc2;
      pcl::toPCLPointCloud2(scene.cloud, pc2);
      pcl_conversions::fromPCL(pc2, msg);
      if (truth.is_open())
      {
        truth << "frame " << i << " " << stamp.sec << " " << stamp.nsec << " " << (has_tf || o.static_tf ? 1 : 0) << " "
              << camera_position.x() << " " << camera_position.y() << " " << camera_position.z() << "\n";
        std::map<uint32_t, std::pair<Eigen::Vector3d, int>> sums;
        for (const auto& p : scene.cloud.points)
        {
          if (p.label < tabletop::scene::kFirstObjectLabel || !std::isfinite(p.x)) continue;
          const Eigen::Vector3f b = camera.pose_in_base * Eigen::Vector3f(p.x, p.y, p.z);
          auto it = sums.find(p.label);
          if (it == sums.end())
            it = sums.emplace(p.label, std::make_pair(Eigen::Vector3d::Zero().eval(), 0))
                     .first;  // Eigen does not zero-initialize
          auto& s = it->second;
          s.first += b.cast<double>();
          ++s.second;
        }
        for (const auto& entry : sums)
        {
          const Eigen::Vector3d c = entry.second.first / entry.second.second;
          truth << "visible " << i << " " << entry.first << " " << entry.second.second << " " << c.x() << " " << c.y()
                << " " << c.z() << "\n";
        }
      }
    }
    else
    {
      pcl::PCLPointCloud2 pc2;
      if (pcl::io::loadPCDFile(pcds[static_cast<std::size_t>(i)], pc2) < 0)
        fail("cannot read '" + pcds[static_cast<std::size_t>(i)] + "'");
      pcl_conversions::fromPCL(pc2, msg);
    }
    msg.header.stamp = stamp;
    msg.header.frame_id = o.camera_frame;
    msg.header.seq = static_cast<uint32_t>(i);
    bag.write(o.topic, stamp, msg);
  }
  bag.close();
  std::cout << "wrote " << o.out << ": " << frames << " clouds on " << o.topic << " at " << o.rate << " Hz, "
            << (o.camera_mode == "moving" ? std::to_string(cameras.size()) + " viewpoints"
                                          : std::string("static camera"))
            << ", frames " << o.base << " -> " << link << " -> " << o.camera_frame << "\n";
  return 0;
}
