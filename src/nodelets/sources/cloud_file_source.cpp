// tabletop_segmentation/CloudFileSource: publishes a PCD or PLY file, or every such file of a
// directory (sorted by name), as a point cloud on ~output, at ~rate Hz or once (latched), optionally
// looping. The file's fields are kept as they are (e.g. x y z rgba label); the stamp is the time of
// publication, the frame_id is ~frame_id. `~file: generated:SEED` publishes the package's own
// synthetic scene for that seed (tabletop_make_scene --seed SEED), so a demo needs no data file.
#include <nodelet/nodelet.h>
#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>
#include <pcl_conversions/pcl_conversions.h>
#include <ros/ros.h>
#include <unistd.h>

#include <algorithm>
#include <boost/filesystem.hpp>
#include <cstdio>
#include <cstdlib>
#include <pluginlib/class_list_macros.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "nodelets/pointcloud2_decoder.h"
#include "scene/scene_generator.h"

namespace tabletop
{

/// \brief Point cloud file source (see the file comment). Parameters: ~file (path of a .pcd / .ply
/// file or of a directory), ~frame_id (default "camera_rgb_optical_frame"), ~rate (Hz; 0 = publish
/// each file once, latched; default 1), ~loop (start over after the last file; default true).
class CloudFileSourceNodelet : public nodelet::Nodelet
{
private:
  void onInit() override
  {
    ros::NodeHandle& pnh = getPrivateNodeHandle();
    std::string path;
    if (!pnh.getParam("file", path) || path.empty())
      fail(pnh.resolveName("file") + " is not set (a .pcd / .ply file, a directory or generated:SEED)");
    const bool generated = path.compare(0, 10, "generated:") == 0;
    if (generated) path = generatedScene(pnh, path.substr(10));
    pnh.param<std::string>("frame_id", frame_id_, "camera_rgb_optical_frame");
    pnh.param("rate", rate_, 1.0);
    pnh.param("loop", loop_, true);
    if (!(rate_ >= 0.0) || rate_ > 1000.0)
      fail(pnh.resolveName("rate") + " = " + std::to_string(rate_) + " is outside [0, 1000] Hz");

    namespace fs = boost::filesystem;
    if (fs::is_directory(path))
    {
      for (const auto& entry : fs::directory_iterator(path))
      {
        const std::string ext = entry.path().extension().string();
        if (fs::is_regular_file(entry.path()) && (ext == ".pcd" || ext == ".ply"))
          files_.push_back(entry.path().string());
      }
      std::sort(files_.begin(), files_.end());
      if (files_.empty()) fail("directory " + path + " holds no .pcd or .ply file");
    }
    else if (fs::is_regular_file(path))
      files_.push_back(path);
    else
      fail(pnh.resolveName("file") + ": no such file or directory: " + path);
    // Load the first file now, so that an unreadable one is reported at start-up.
    clouds_.resize(files_.size());
    load(0);
    if (generated) std::remove(path.c_str());  // loaded (and kept) above: the file is not needed any more

    pub_ = pnh.advertise<CloudMessage>("output", 1, rate_ == 0.0);
    if (rate_ == 0.0)
    {
      // Once, latched: the last file stays on the topic (every file once, in order).
      timer_ = pnh.createWallTimer(ros::WallDuration(0.05), &CloudFileSourceNodelet::publishAllOnce, this, true);
    }
    else
      timer_ = pnh.createWallTimer(ros::WallDuration(1.0 / rate_), &CloudFileSourceNodelet::tick, this);
    NODELET_INFO("publishing %zu file(s) from %s on %s", files_.size(), path.c_str(), pub_.getTopic().c_str());
  }

  [[noreturn]] void fail(const std::string& why)
  {
    NODELET_FATAL("%s", why.c_str());
    throw std::runtime_error(why);
  }

  /// Renders the scene of `seed` into a PCD file in $TMPDIR (else /tmp) and returns its path: it
  /// is then loaded like any file (the generator writes the same fields as tabletop_make_scene).
  std::string generatedScene(const ros::NodeHandle& pnh, const std::string& seed_text)
  {
    std::size_t used = 0;
    unsigned long seed = 0;
    try
    {
      seed = std::stoul(seed_text, &used);
    }
    catch (const std::exception&)
    {
      used = 0;
    }
    if (used == 0 || used != seed_text.size() || seed > 0xffffffffUL)
      fail(pnh.resolveName("file") + " = 'generated:" + seed_text + "': the seed must be a number (0 .. 4294967295)");
    const char* tmp = std::getenv("TMPDIR");
    const std::string path = std::string(tmp && *tmp ? tmp : "/tmp") + "/tabletop_generated_scene_" + seed_text + "_" +
                             std::to_string(::getpid()) + ".pcd";
    try
    {
      scene::writeScenePcd(scene::generateScene(static_cast<uint32_t>(seed)), path);
    }
    catch (const std::exception& e)
    {
      fail("cannot write the generated scene to " + path + ": " + e.what());
    }
    return path;
  }

  void load(std::size_t i)
  {
    if (clouds_[i]) return;
    pcl::PCLPointCloud2 blob;
    const std::string& f = files_[i];
    const bool ply = f.size() > 4 && f.compare(f.size() - 4, 4, ".ply") == 0;
    const int rc = ply ? pcl::io::loadPLYFile(f, blob) : pcl::io::loadPCDFile(f, blob);
    if (rc < 0) fail("cannot read point cloud file " + f);
    auto msg = boost::make_shared<sensor_msgs::PointCloud2>();
    pcl_conversions::moveFromPCL(blob, *msg);
    const std::string invalid = checkPointCloud2(*msg);
    if (!invalid.empty()) fail(f + ": " + invalid);
    clouds_[i] = msg;
  }

  void publish(std::size_t i)
  {
    load(i);
    auto m = boost::make_shared<CloudMessage>();
    m->header.stamp = ros::Time::now();
    m->header.frame_id = frame_id_;
    auto raw = boost::make_shared<sensor_msgs::PointCloud2>(*clouds_[i]);
    raw->header = m->header;
    m->raw = raw;
    pub_.publish(CloudMessageConstPtr(m));
  }

  void tick(const ros::WallTimerEvent&)
  {
    if (next_ >= files_.size())
    {
      if (!loop_)
      {
        timer_.stop();
        return;
      }
      next_ = 0;
    }
    try
    {
      publish(next_++);
    }
    catch (const std::exception& e)
    {
      NODELET_ERROR("%s", e.what());
    }
  }

  void publishAllOnce(const ros::WallTimerEvent&)
  {
    for (std::size_t i = 0; i < files_.size(); ++i)
    {
      try
      {
        publish(i);
      }
      catch (const std::exception& e)
      {
        NODELET_ERROR("%s", e.what());
      }
    }
  }

  std::vector<std::string> files_;
  std::vector<boost::shared_ptr<const sensor_msgs::PointCloud2>> clouds_;
  std::string frame_id_;
  double rate_ = 1.0;
  bool loop_ = true;
  std::size_t next_ = 0;
  ros::Publisher pub_;
  ros::WallTimer timer_;
};

}  // namespace tabletop

PLUGINLIB_EXPORT_CLASS(tabletop::CloudFileSourceNodelet, nodelet::Nodelet)
