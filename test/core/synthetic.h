/**
 * \file synthetic.h
 * \brief Test-only: small exact scenes built inside the tests (no files, no downloads).
 *
 * A pinhole camera at the origin (optical frame: z forward, y down) looks at a table plane
 * whose normal is tilted `tilt_deg` from the camera's -y; boxes stand on it (or on each other).
 */
#pragma once

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <Eigen/Geometry>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

namespace tabletop_test
{

struct Box
{
  float x, y;        ///< center on the table, table frame (m)
  float sx, sy, sz;  ///< size (m)
  float yaw = 0.f;   ///< rad
  float z0 = 0.f;    ///< bottom height above the table (stacking)
  uint8_t r = 200, g = 30, b = 30;
};

struct Scene
{
  pcl::PointCloud<pcl::PointXYZRGB> cloud;  ///< organized width x height
  std::vector<uint32_t> truth;              ///< per pixel: 0 none, 1 table, 2+i box i
  Eigen::Isometry3f table;                  ///< table frame in the camera frame (z up)
  Eigen::Vector3f up;                       ///< table normal, camera frame
};

/// Table frame: origin `distance` m in front of the camera, `height` m below it, normal tilted.
inline Eigen::Isometry3f tableFrame(float tilt_deg, float distance = 1.0f)
{
  const float t = tilt_deg * static_cast<float>(M_PI) / 180.f;
  // camera-frame up tilted from -y towards -z (the table faces the camera)
  const Eigen::Vector3f up(0.f, -std::cos(t), -std::sin(t));
  const Eigen::Vector3f x = Eigen::Vector3f::UnitX();
  const Eigen::Vector3f y = up.cross(x);
  Eigen::Isometry3f T = Eigen::Isometry3f::Identity();
  T.linear().col(0) = x;
  T.linear().col(1) = y;
  T.linear().col(2) = up;
  T.translation() = Eigen::Vector3f(0.f, 0.f, distance);
  return T;
}

/// Ray cast of the table (a size_x x size_y rectangle) and the boxes; noise sigma in meters.
inline Scene render(const Eigen::Isometry3f& table, const std::vector<Box>& boxes, float noise = 0.f, int width = 640,
                    int height = 480, float table_x = 1.2f, float table_y = 0.8f, uint32_t seed = 1)
{
  Scene s;
  s.table = table;
  s.up = table.linear().col(2);
  s.cloud.width = width;
  s.cloud.height = height;
  s.cloud.resize(static_cast<std::size_t>(width) * height);
  s.cloud.is_dense = false;
  s.truth.assign(s.cloud.size(), 0);
  const float fx = 525.f, fy = 525.f, cx = (width - 1) / 2.f, cy = (height - 1) / 2.f;
  const Eigen::Isometry3f to_table = table.inverse();
  std::mt19937 rng(seed);
  std::normal_distribution<float> gauss(0.f, 1.f);
  for (int v = 0; v < height; ++v)
    for (int u = 0; u < width; ++u)
    {
      const Eigen::Vector3f dir_cam((u - cx) / fx, (v - cy) / fy, 1.f);
      // in table coordinates
      const Eigen::Vector3f o = to_table.translation();
      const Eigen::Vector3f d = to_table.linear() * dir_cam;
      float best = std::numeric_limits<float>::max();
      uint32_t label = 0;
      Eigen::Vector3f color(0, 0, 0);
      if (d.z() < 0)
      {
        const float t = -o.z() / d.z();
        const Eigen::Vector3f p = o + t * d;
        if (std::fabs(p.x()) <= table_x / 2 && std::fabs(p.y()) <= table_y / 2)
          best = t, label = 1, color = Eigen::Vector3f(180, 160, 120);
      }
      for (std::size_t k = 0; k < boxes.size(); ++k)
      {
        const Box& b = boxes[k];
        const Eigen::Matrix3f R = Eigen::AngleAxisf(b.yaw, Eigen::Vector3f::UnitZ()).toRotationMatrix();
        const Eigen::Vector3f c(b.x, b.y, b.z0 + b.sz / 2);
        const Eigen::Vector3f ob = R.transpose() * (o - c), db = R.transpose() * d;
        const Eigen::Vector3f half(b.sx / 2, b.sy / 2, b.sz / 2);
        float t0 = 0.f, t1 = std::numeric_limits<float>::max();
        bool hit = true;
        for (int a = 0; a < 3 && hit; ++a)
        {
          if (std::fabs(db[a]) < 1e-12f)
          {
            hit = std::fabs(ob[a]) <= half[a];
            continue;
          }
          float ta = (-half[a] - ob[a]) / db[a], tb = (half[a] - ob[a]) / db[a];
          if (ta > tb) std::swap(ta, tb);
          t0 = std::max(t0, ta);
          t1 = std::min(t1, tb);
          hit = t0 <= t1;
        }
        if (hit && t0 > 0 && t0 < best)
          best = t0, label = static_cast<uint32_t>(2 + k), color = Eigen::Vector3f(b.r, b.g, b.b);
      }
      pcl::PointXYZRGB& q = s.cloud.at(u, v);
      if (label == 0)
      {
        q.x = q.y = q.z = std::numeric_limits<float>::quiet_NaN();
        continue;
      }
      Eigen::Vector3f p = dir_cam * best;  // camera frame (dir_cam has z = 1, so best is the depth)
      if (noise > 0.f) p *= 1.f + noise * gauss(rng) / p.z();
      q.x = p.x(), q.y = p.y(), q.z = p.z();
      q.r = static_cast<uint8_t>(color[0]), q.g = static_cast<uint8_t>(color[1]), q.b = static_cast<uint8_t>(color[2]);
      s.truth[static_cast<std::size_t>(v) * width + u] = label;
    }
  return s;
}

}  // namespace tabletop_test
