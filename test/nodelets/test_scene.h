/**
 * \file test_scene.h
 * \brief A ray-cast 640x480 RGB-D frame of a table seen at a slant (rolled camera, so the table is
 * tilted in the image) with three boxes of known size: two standing on it, one held above it.
 * Built inside the tests: no files, no downloads, exact ground truth.
 */
#pragma once

#include <sensor_msgs/PointCloud2.h>
#include <sensor_msgs/point_cloud2_iterator.h>

#include <Eigen/Geometry>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

namespace tabletop_test
{

/// \brief One box in the table frame (z up, table top at z = 0).
struct Box
{
  Eigen::Vector3f center;  ///< meters
  Eigen::Vector3f size;    ///< meters, along the box axes
  float yaw;               ///< radians about the table normal
  uint8_t r, g, b;
  float top() const { return center.z() + 0.5f * size.z(); }
  float bottom() const { return center.z() - 0.5f * size.z(); }
};

/// \brief The scene: camera pose, table, boxes.
struct Scene
{
  Eigen::Isometry3f table_in_camera;  ///< table frame -> camera optical frame
  float table_half_x = 0.5f, table_half_y = 0.4f;
  std::vector<Box> boxes;

  /// \brief The table's up normal in the camera frame.
  Eigen::Vector3f normalInCamera() const { return table_in_camera.linear() * Eigen::Vector3f::UnitZ(); }
};

/// \brief The default scene: camera 0.75 m above the table, 0.85 m back, pitched down ~40 deg and
/// rolled 12 deg; boxes 0.08 x 0.08 x 0.15 (red) and 0.12 x 0.06 x 0.10 (green, yaw 30 deg) standing,
/// 0.10 x 0.10 x 0.12 (blue) held 0.25 m above the table. The tallest object is the held one.
inline Scene defaultScene()
{
  Scene s;
  // Camera in the table frame: position and optical axes (x right, y down, z forward).
  const Eigen::Vector3f eye(0.f, -0.85f, 0.75f), target(0.f, 0.1f, 0.f);
  const Eigen::Vector3f f = (target - eye).normalized();
  Eigen::Vector3f r = f.cross(Eigen::Vector3f::UnitZ()).normalized();
  Eigen::Vector3f d = f.cross(r);
  const float roll = 12.f * float(M_PI) / 180.f;
  const Eigen::AngleAxisf rollRot(roll, f);
  r = rollRot * r;
  d = rollRot * d;
  Eigen::Matrix3f cam_in_table;
  cam_in_table.col(0) = r;
  cam_in_table.col(1) = d;
  cam_in_table.col(2) = f;
  Eigen::Isometry3f camera_in_table = Eigen::Isometry3f::Identity();
  camera_in_table.linear() = cam_in_table;
  camera_in_table.translation() = eye;
  s.table_in_camera = camera_in_table.inverse();
  s.boxes.push_back(
      Box{Eigen::Vector3f(-0.22f, 0.05f, 0.075f), Eigen::Vector3f(0.08f, 0.08f, 0.15f), 0.f, 200, 30, 30});
  s.boxes.push_back(
      Box{Eigen::Vector3f(0.20f, 0.12f, 0.05f), Eigen::Vector3f(0.12f, 0.06f, 0.10f), float(M_PI) / 6.f, 30, 200, 30});
  s.boxes.push_back(Box{Eigen::Vector3f(0.0f, 0.20f, 0.31f), Eigen::Vector3f(0.10f, 0.10f, 0.12f), 0.f, 30, 30, 200});
  return s;
}

/// \brief Ray / box intersection in the box frame (slabs); returns the entry distance or +inf.
inline float hitBox(const Box& b, const Eigen::Vector3f& origin_t, const Eigen::Vector3f& dir_t)
{
  const Eigen::AngleAxisf yaw(-b.yaw, Eigen::Vector3f::UnitZ());
  const Eigen::Vector3f o = yaw * (origin_t - b.center), d = yaw * dir_t;
  float t0 = 0.f, t1 = std::numeric_limits<float>::infinity();
  for (int a = 0; a < 3; ++a)
  {
    const float h = 0.5f * b.size[a];
    if (std::fabs(d[a]) < 1e-9f)
    {
      if (o[a] < -h || o[a] > h) return std::numeric_limits<float>::infinity();
      continue;
    }
    float ta = (-h - o[a]) / d[a], tb = (h - o[a]) / d[a];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
    if (t0 > t1) return std::numeric_limits<float>::infinity();
  }
  return t0 > 0.f ? t0 : std::numeric_limits<float>::infinity();
}

/// \brief Renders the scene as an organized 640x480 PointCloud2 (x y z rgb, FLOAT32; misses are NaN),
/// in `frame_id`, camera intrinsics f = 525, c = (319.5, 239.5).
inline sensor_msgs::PointCloud2 render(const Scene& s, const std::string& frame_id = "camera_rgb_optical_frame")
{
  const int W = 640, H = 480;
  const float fx = 525.f, cx = 319.5f, cy = 239.5f;
  sensor_msgs::PointCloud2 msg;
  msg.header.frame_id = frame_id;
  sensor_msgs::PointCloud2Modifier mod(msg);
  mod.setPointCloud2FieldsByString(2, "xyz", "rgb");
  mod.resize(W * H);
  msg.width = W;
  msg.height = H;
  msg.row_step = W * msg.point_step;
  msg.is_dense = false;
  sensor_msgs::PointCloud2Iterator<float> it(msg, "x");
  sensor_msgs::PointCloud2Iterator<uint8_t> rgb(msg, "rgb");
  const Eigen::Isometry3f cam_to_table = s.table_in_camera.inverse();
  const Eigen::Vector3f origin_t = cam_to_table.translation();
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (int v = 0; v < H; ++v)
    for (int u = 0; u < W; ++u, ++it, ++rgb)
    {
      const Eigen::Vector3f ray_c((u - cx) / fx, (v - cy) / fx, 1.f);
      const Eigen::Vector3f dir_t = cam_to_table.linear() * ray_c;
      float best = std::numeric_limits<float>::infinity();
      uint8_t r = 0, g = 0, b = 0;
      if (dir_t.z() < -1e-6f)
      {
        const float t = -origin_t.z() / dir_t.z();
        const Eigen::Vector3f p = origin_t + t * dir_t;
        if (std::fabs(p.x()) <= s.table_half_x && std::fabs(p.y()) <= s.table_half_y)
        {
          best = t;
          r = g = b = 140;
        }
      }
      for (const Box& box : s.boxes)
      {
        const float t = hitBox(box, origin_t, dir_t);
        if (t < best)
        {
          best = t;
          r = box.r;
          g = box.g;
          b = box.b;
        }
      }
      if (std::isfinite(best))
      {
        const Eigen::Vector3f p = best * ray_c;  // z of ray_c is 1: the point in the camera frame
        it[0] = p.x();
        it[1] = p.y();
        it[2] = p.z();
      }
      else
        it[0] = it[1] = it[2] = nan;
      rgb[0] = b;  // PCL's packed rgb: b g r a in memory
      rgb[1] = g;
      rgb[2] = r;
      rgb[3] = 255;
    }
  return msg;
}

}  // namespace tabletop_test
