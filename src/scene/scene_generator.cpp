/**
 * \file scene_generator.cpp
 * \brief Synthetic tabletop scenes: world generation, camera placement, ray casting, ground truth output.
 */
#include "scene/scene_generator.h"

#include <pcl/io/pcd_io.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <limits>
#include <random>
#include <sstream>
#include <stdexcept>

#include "scene/random.h"

namespace tabletop
{
namespace scene
{
namespace
{

constexpr float kPi = 3.14159265358979323846f;

float deg2rad(float d)
{
  return d * kPi / 180.f;
}

// ---------------------------------------------------------------- 2D footprints (table frame)

struct Footprint
{
  bool circle = false;
  Eigen::Vector2f c = Eigen::Vector2f::Zero();
  float radius = 0.f;
  std::array<Eigen::Vector2f, 4> v;  // counter-clockwise corners for boxes
};

Eigen::Vector2f rot2(float yaw, const Eigen::Vector2f& p)
{
  const float c = std::cos(yaw), s = std::sin(yaw);
  return {c * p.x() - s * p.y(), s * p.x() + c * p.y()};
}

Footprint makeFootprint(bool is_box, const Eigen::Vector2f& c, float yaw, const Eigen::Vector3f& dims)
{
  Footprint f;
  f.c = c;
  if (!is_box)
  {
    f.circle = true;
    f.radius = 0.5f * dims.x();
    return f;
  }
  const float hx = 0.5f * dims.x(), hy = 0.5f * dims.y();
  f.v[0] = c + rot2(yaw, {hx, hy});
  f.v[1] = c + rot2(yaw, {-hx, hy});
  f.v[2] = c + rot2(yaw, {-hx, -hy});
  f.v[3] = c + rot2(yaw, {hx, -hy});
  return f;
}

float segmentPointDistance(const Eigen::Vector2f& a, const Eigen::Vector2f& b, const Eigen::Vector2f& p)
{
  const Eigen::Vector2f ab = b - a;
  const float len2 = ab.squaredNorm();
  float t = len2 > 0.f ? (p - a).dot(ab) / len2 : 0.f;
  t = std::clamp(t, 0.f, 1.f);
  return (a + t * ab - p).norm();
}

float cross2(const Eigen::Vector2f& a, const Eigen::Vector2f& b)
{
  return a.x() * b.y() - a.y() * b.x();
}

bool insidePolygon(const Footprint& poly, const Eigen::Vector2f& p)
{
  for (int i = 0; i < 4; ++i)
    if (cross2(poly.v[(i + 1) % 4] - poly.v[i], p - poly.v[i]) < 0.f) return false;
  return true;
}

float polygonBoundaryDistance(const Footprint& poly, const Eigen::Vector2f& p)
{
  float d = std::numeric_limits<float>::max();
  for (int i = 0; i < 4; ++i) d = std::min(d, segmentPointDistance(poly.v[i], poly.v[(i + 1) % 4], p));
  return d;
}

/// Signed distance between two footprints: gap when apart, minus the penetration depth when overlapping.
float footprintDistance(const Footprint& a, const Footprint& b)
{
  if (a.circle && b.circle) return (a.c - b.c).norm() - a.radius - b.radius;
  if (a.circle || b.circle)
  {
    const Footprint& circ = a.circle ? a : b;
    const Footprint& poly = a.circle ? b : a;
    const float d = polygonBoundaryDistance(poly, circ.c);
    return insidePolygon(poly, circ.c) ? -(d + circ.radius) : d - circ.radius;
  }
  // Two rectangles: separating axis test, then the exact gap from vertex-edge distances.
  float min_overlap = std::numeric_limits<float>::max();
  bool separated = false;
  for (const Footprint* f : {&a, &b})
  {
    for (int e = 0; e < 2; ++e)
    {
      const Eigen::Vector2f edge = f->v[e + 1] - f->v[e];
      const Eigen::Vector2f axis = Eigen::Vector2f(-edge.y(), edge.x()).normalized();
      float amin = std::numeric_limits<float>::max(), amax = -amin, bmin = amin, bmax = -amin;
      for (int i = 0; i < 4; ++i)
      {
        const float pa = axis.dot(a.v[i]), pb = axis.dot(b.v[i]);
        amin = std::min(amin, pa);
        amax = std::max(amax, pa);
        bmin = std::min(bmin, pb);
        bmax = std::max(bmax, pb);
      }
      const float overlap = std::min(amax, bmax) - std::max(amin, bmin);
      if (overlap < 0.f) separated = true;
      min_overlap = std::min(min_overlap, overlap);
    }
  }
  if (!separated) return -min_overlap;
  float d = std::numeric_limits<float>::max();
  for (int i = 0; i < 4; ++i)
  {
    d = std::min(d, polygonBoundaryDistance(b, a.v[i]));
    d = std::min(d, polygonBoundaryDistance(a, b.v[i]));
  }
  return d;
}

bool footprintInsideRect(const Footprint& f, float rx, float ry)
{
  if (f.circle) return std::fabs(f.c.x()) + f.radius <= rx && std::fabs(f.c.y()) + f.radius <= ry;
  for (const auto& p : f.v)
    if (std::fabs(p.x()) > rx || std::fabs(p.y()) > ry) return false;
  return true;
}

/// An object being placed, in the table frame (z up from the table top).
struct Placed
{
  bool is_box = true;
  Eigen::Vector2f c = Eigen::Vector2f::Zero();
  float yaw = 0.f;
  Eigen::Vector3f dims = Eigen::Vector3f::Zero();
  float z_bottom = 0.f;
  int support = -1;  // index of the object below, -1 = table
  bool has_top = false;
  std::vector<int> touching;
  Footprint fp;
};

void hsvToRgb(float h, float s, float v, uint8_t& r, uint8_t& g, uint8_t& b)
{
  h = std::fmod(h, 360.f);
  if (h < 0.f) h += 360.f;
  const float c = v * s;
  const float x = c * (1.f - std::fabs(std::fmod(h / 60.f, 2.f) - 1.f));
  const float m = v - c;
  float rf = 0, gf = 0, bf = 0;
  if (h < 60)
    rf = c, gf = x;
  else if (h < 120)
    rf = x, gf = c;
  else if (h < 180)
    gf = c, bf = x;
  else if (h < 240)
    gf = x, bf = c;
  else if (h < 300)
    rf = x, bf = c;
  else
    rf = c, bf = x;
  auto to8 = [m](float f) { return static_cast<uint8_t>(std::lround(std::clamp(f + m, 0.f, 1.f) * 255.f)); };
  r = to8(rf);
  g = to8(gf);
  b = to8(bf);
}

void validateSpec(const WorldSpec& s)
{
  std::ostringstream err;
  if (s.min_objects < 0 || s.min_objects > kMaxObjects)
    err << "min_objects " << s.min_objects << " outside [0, " << kMaxObjects << "]";
  else if (s.max_objects < s.min_objects || s.max_objects > kMaxObjects)
    err << "max_objects " << s.max_objects << " outside [min_objects=" << s.min_objects << ", " << kMaxObjects << "]";
  else if (!(s.stacked_probability >= 0.0 && s.stacked_probability <= 1.0))
    err << "stacked_probability " << s.stacked_probability << " outside [0, 1]";
  else if (!(s.touching_probability >= 0.0 && s.touching_probability <= 1.0))
    err << "touching_probability " << s.touching_probability << " outside [0, 1]";
  else if (!(s.clearance >= 0.005 && s.clearance <= 0.2))
    err << "clearance " << s.clearance << " m outside [0.005, 0.2]";
  if (!err.str().empty()) throw std::invalid_argument("WorldSpec: " + err.str());
}

// Object sizes, meters.
constexpr float kMinSize = 0.04f;
constexpr float kMaxBoxSize = 0.25f;
constexpr float kMinCylDiameter = 0.04f, kMaxCylDiameter = 0.14f;
constexpr float kMinCylHeight = 0.05f, kMaxCylHeight = 0.25f;
constexpr float kMaxStackBottomHeight = 0.20f;  // a box taller than this gets nothing on top
constexpr float kMaxStackHeight = 0.30f;        // top of a stack above the table
constexpr float kContactTolerance = 1e-4f;      // touching objects: allowed gap / penetration

/// Tries to place the objects of one world. Returns the placed objects (maybe fewer than asked).
std::vector<Placed> placeObjects(const WorldSpec& spec, Rng& rng, int n, float rx, float ry)
{
  std::vector<Placed> placed;
  const float clearance = static_cast<float>(spec.clearance);
  int attempts = 0;
  while (static_cast<int>(placed.size()) < n && attempts < 400 * std::max(n, 1))
  {
    ++attempts;
    const float scale = (attempts % 400) > 200 ? 0.6f : 1.f;  // shrink when it gets crowded
    Placed cand;
    int partner = -1;

    std::vector<int> supports, on_table;
    for (int i = 0; i < static_cast<int>(placed.size()); ++i)
    {
      const Placed& p = placed[i];
      if (p.support >= 0) continue;
      on_table.push_back(i);
      if (p.is_box && !p.has_top && p.dims.z() <= kMaxStackBottomHeight && kMaxStackHeight - p.dims.z() >= kMinSize)
        supports.push_back(i);
    }

    const bool try_stack = spec.allow_stacked && !supports.empty() && rng.uniform() < spec.stacked_probability;
    const bool try_touch =
        !try_stack && spec.allow_touching && !on_table.empty() && rng.uniform() < spec.touching_probability;

    if (try_stack)
    {
      const Placed& bot = placed[supports[rng.uniformInt(0, static_cast<int>(supports.size()) - 1)]];
      cand.is_box = true;
      cand.support = static_cast<int>(&bot - placed.data());
      cand.dims.x() = rng.uniform(kMinSize, std::max(kMinSize, bot.dims.x()));
      cand.dims.y() = rng.uniform(kMinSize, std::max(kMinSize, bot.dims.y()));
      cand.dims.z() = rng.uniform(kMinSize, std::min(kMaxBoxSize, kMaxStackHeight - bot.dims.z()));
      const float rel_yaw = rng.uniform() < 0.5 ? 0.f : rng.uniform(-0.6f, 0.6f);
      cand.yaw = bot.yaw + rel_yaw;
      const Eigen::Vector2f off(rng.uniform(-0.5f, 0.5f) * (bot.dims.x() - cand.dims.x()),
                                rng.uniform(-0.5f, 0.5f) * (bot.dims.y() - cand.dims.y()));
      cand.c = bot.c + rot2(bot.yaw, off);
      cand.z_bottom = bot.z_bottom + bot.dims.z();
      cand.fp = makeFootprint(true, cand.c, cand.yaw, cand.dims);
      // No overhang: every corner of the top lies on the bottom's top face.
      bool on_face = true;
      for (const auto& corner : cand.fp.v)
      {
        const Eigen::Vector2f local = rot2(-bot.yaw, corner - bot.c);
        if (std::fabs(local.x()) > 0.5f * bot.dims.x() + 1e-5f || std::fabs(local.y()) > 0.5f * bot.dims.y() + 1e-5f)
          on_face = false;
      }
      if (!on_face) continue;
    }
    else
    {
      cand.is_box = rng.uniform() < 0.6;
      if (cand.is_box)
        cand.dims = Eigen::Vector3f(rng.uniform(kMinSize, std::max(kMinSize, kMaxBoxSize * scale)),
                                    rng.uniform(kMinSize, std::max(kMinSize, kMaxBoxSize * scale)),
                                    rng.uniform(kMinSize, std::max(kMinSize, kMaxBoxSize * scale)));
      else
      {
        const float d = rng.uniform(kMinCylDiameter, std::max(kMinCylDiameter, kMaxCylDiameter * scale));
        cand.dims = Eigen::Vector3f(d, d, rng.uniform(kMinCylHeight, kMaxCylHeight));
      }
      if (try_touch)
      {
        partner = on_table[rng.uniformInt(0, static_cast<int>(on_table.size()) - 1)];
        const Placed& p = placed[partner];
        if (p.is_box)
        {
          const int axis = rng.uniformInt(0, 1);
          const float sign = rng.uniform() < 0.5 ? -1.f : 1.f;
          const Eigen::Vector2f e = rot2(p.yaw, axis == 0 ? Eigen::Vector2f(1, 0) : Eigen::Vector2f(0, 1));
          const Eigen::Vector2f f = rot2(p.yaw, axis == 0 ? Eigen::Vector2f(0, 1) : Eigen::Vector2f(1, 0));
          const float hp = 0.5f * p.dims[axis], lp = 0.5f * p.dims[1 - axis];
          if (cand.is_box)
          {
            cand.yaw = p.yaw;  // parallel faces, in contact
            const float hn = 0.5f * cand.dims[axis], ln = 0.5f * cand.dims[1 - axis];
            const float lat = std::max(0.f, lp + ln - 0.03f);
            cand.c = p.c + sign * (hp + hn) * e + rng.uniform(-lat, lat) * f;
          }
          else
          {
            const float lat = std::max(0.f, lp - 0.005f);
            cand.yaw = rng.uniform(-kPi, kPi);
            cand.c = p.c + sign * (hp + 0.5f * cand.dims.x()) * e + rng.uniform(-lat, lat) * f;
          }
        }
        else
        {
          const float rp = 0.5f * p.dims.x();
          const float alpha = rng.uniform(-kPi, kPi);
          const Eigen::Vector2f u(std::cos(alpha), std::sin(alpha)), w(-std::sin(alpha), std::cos(alpha));
          if (cand.is_box)
          {
            cand.yaw = alpha;  // the box's -x face is tangent to the cylinder
            const float lat = std::max(0.f, 0.5f * cand.dims.y() - 0.005f);
            cand.c = p.c + (rp + 0.5f * cand.dims.x()) * u + rng.uniform(-lat, lat) * w;
          }
          else
          {
            cand.yaw = rng.uniform(-kPi, kPi);
            cand.c = p.c + (rp + 0.5f * cand.dims.x()) * u;
          }
        }
      }
      else
      {
        cand.c = Eigen::Vector2f(rng.uniform(-rx, rx), rng.uniform(-ry, ry));
        cand.yaw = rng.uniform(-kPi, kPi);
      }
      cand.fp = makeFootprint(cand.is_box, cand.c, cand.yaw, cand.dims);
      if (!footprintInsideRect(cand.fp, rx, ry)) continue;
    }

    bool ok = true;
    for (int j = 0; j < static_cast<int>(placed.size()) && ok; ++j)
    {
      if (j == cand.support) continue;
      const float d = footprintDistance(cand.fp, placed[j].fp);
      if (j == partner)
        ok = d >= -kContactTolerance && d <= kContactTolerance;
      else
        ok = d >= clearance;
    }
    if (!ok) continue;

    const int idx = static_cast<int>(placed.size());
    if (cand.support >= 0) placed[cand.support].has_top = true;
    if (partner >= 0)
    {
      cand.touching.push_back(partner);
      placed[partner].touching.push_back(idx);
    }
    placed.push_back(cand);
  }
  return placed;
}

Eigen::Isometry3f lookAt(const Eigen::Vector3f& pos, const Eigen::Vector3f& target, const Eigen::Vector3f& up,
                         float roll)
{
  const Eigen::Vector3f z = (target - pos).normalized();
  Eigen::Vector3f x = z.cross(up);
  if (x.norm() < 1e-6f) x = z.unitOrthogonal();
  x.normalize();
  const Eigen::Vector3f y = z.cross(x);
  Eigen::Matrix3f r;
  r.col(0) = x;
  r.col(1) = y;
  r.col(2) = z;
  Eigen::Isometry3f t = Eigen::Isometry3f::Identity();
  t.linear() = r * Eigen::AngleAxisf(roll, Eigen::Vector3f::UnitZ()).toRotationMatrix();
  t.translation() = pos;
  return t;
}

/// One camera looking at target from the horizontal direction azimuth (in the table's plane).
///
/// The ranges follow the mOSD learn scenes (Kinect on a tripod/robot): there the camera is 0.59-0.61 m
/// above the table, the visible table's centroid 0.81-0.98 m away, the table normal 34-43 deg from the
/// camera's -y, and 167k-209k of the 307k pixels are valid.
Camera placeCamera(const World& world, Rng& rng, float azimuth, const Eigen::Vector3f& target)
{
  const Eigen::Matrix3f rt = world.table_pose.linear();
  const Eigen::Vector3f up = rt.col(2);
  const float dist = rng.uniform(0.7f, 1.2f);
  const float pitch = deg2rad(rng.uniform(32.f, 48.f));
  const float roll = deg2rad(rng.uniform(-3.f, 3.f));
  // Horizontal viewing direction, in the base frame, projected into the table plane.
  Eigen::Vector3f fwd(std::cos(azimuth), std::sin(azimuth), 0.f);
  fwd = (fwd - fwd.dot(up) * up).normalized();
  const Eigen::Vector3f pos = target - dist * std::cos(pitch) * fwd + dist * std::sin(pitch) * up;
  Camera cam;
  cam.pose_in_base = lookAt(pos, target, up, roll);
  return cam;
}

struct Primitive
{
  int kind = 0;          // 0 table rectangle, 1 box, 2 upright cylinder (local z axis)
  Eigen::Matrix3f r;     // camera -> local rotation
  Eigen::Vector3f o;     // camera origin in local coordinates
  Eigen::Vector3f half;  // table: half sizes; box: half extents; cylinder: radius, radius, half height
  uint32_t label = 0;
  uint8_t cr = 0, cg = 0, cb = 0;
  int u0 = 0, u1 = std::numeric_limits<int>::max();  // pixel columns that can see it (inclusive)
  int v0 = 0, v1 = std::numeric_limits<int>::max();  // pixel rows that can see it (inclusive)
};

/// Ray o + t d (local frame). Returns the smallest t > 0 of an entry hit, or +inf.
inline float intersect(const Primitive& p, const Eigen::Vector3f& d)
{
  constexpr float inf = std::numeric_limits<float>::infinity();
  const Eigen::Vector3f& o = p.o;
  if (p.kind == 0)
  {
    if (std::fabs(d.z()) < 1e-9f) return inf;
    const float t = -o.z() / d.z();
    if (t <= 0.f) return inf;
    const float x = o.x() + t * d.x(), y = o.y() + t * d.y();
    return (std::fabs(x) <= p.half.x() && std::fabs(y) <= p.half.y()) ? t : inf;
  }
  if (p.kind == 1)
  {
    float tmin = 0.f, tmax = inf;
    for (int i = 0; i < 3; ++i)
    {
      if (std::fabs(d[i]) < 1e-12f)
      {
        if (std::fabs(o[i]) > p.half[i]) return inf;
        continue;
      }
      const float inv = 1.f / d[i];
      float t1 = (-p.half[i] - o[i]) * inv, t2 = (p.half[i] - o[i]) * inv;
      if (t1 > t2) std::swap(t1, t2);
      tmin = std::max(tmin, t1);
      tmax = std::min(tmax, t2);
      if (tmin > tmax) return inf;
    }
    return tmin > 0.f ? tmin : inf;
  }
  // Cylinder: side, then the cap facing the ray.
  float best = inf;
  const float r = p.half.x(), hh = p.half.z();
  const float a = d.x() * d.x() + d.y() * d.y();
  if (a > 1e-12f)
  {
    const float b = o.x() * d.x() + o.y() * d.y();
    const float c = o.x() * o.x() + o.y() * o.y() - r * r;
    const float disc = b * b - a * c;
    if (disc >= 0.f)
    {
      const float t = (-b - std::sqrt(disc)) / a;
      if (t > 0.f && std::fabs(o.z() + t * d.z()) <= hh) best = t;
    }
  }
  if (std::fabs(d.z()) > 1e-12f)
  {
    const float zc = o.z() > 0.f ? hh : -hh;
    const float t = (zc - o.z()) / d.z();
    if (t > 0.f && t < best)
    {
      const float x = o.x() + t * d.x(), y = o.y() + t * d.y();
      if (x * x + y * y <= r * r) best = t;
    }
  }
  return best;
}

std::string jsonNum(double v)
{
  if (!std::isfinite(v)) return "null";
  std::ostringstream s;
  s << std::setprecision(9) << v;
  return s.str();
}

std::string jsonPose(const Eigen::Isometry3f& pose)
{
  const Eigen::Quaternionf q(pose.linear());
  const Eigen::Vector3f t = pose.translation();
  std::ostringstream s;
  s << "{\"position\": [" << jsonNum(t.x()) << ", " << jsonNum(t.y()) << ", " << jsonNum(t.z())
    << "], \"orientation_xyzw\": [" << jsonNum(q.x()) << ", " << jsonNum(q.y()) << ", " << jsonNum(q.z()) << ", "
    << jsonNum(q.w()) << "]}";
  return s.str();
}

}  // namespace

// ---------------------------------------------------------------- world

World generateWorld(const WorldSpec& spec)
{
  validateSpec(spec);
  for (uint32_t world_attempt = 0; world_attempt < 20; ++world_attempt)
  {
    Rng rng(mixSeed(spec.seed, 1000u + world_attempt));
    World w;
    w.seed = spec.seed;
    w.table_size = Eigen::Vector2f(rng.uniform(0.8f, 1.6f), rng.uniform(0.6f, 1.0f));
    w.table_height = rng.uniform(0.6f, 0.9f);
    // The robot (base origin) faces the table's long side: table x along base y, near edge 0.35-0.55 m ahead.
    const float near_edge = rng.uniform(0.35f, 0.55f);
    const float yaw = 0.5f * kPi + rng.uniform(-0.15f, 0.15f);
    w.table_pose = Eigen::Isometry3f::Identity();
    w.table_pose.translation() =
        Eigen::Vector3f(near_edge + 0.5f * w.table_size.y(), rng.uniform(-0.15f, 0.15f), w.table_height);
    w.table_pose.linear() = Eigen::AngleAxisf(yaw, Eigen::Vector3f::UnitZ()).toRotationMatrix();
    // Low saturation table color (wood, grey, white), like mOSD's (225, 209, 204).
    hsvToRgb(rng.uniform(0.f, 60.f), rng.uniform(0.02f, 0.2f), rng.uniform(0.55f, 0.9f), w.table_r, w.table_g,
             w.table_b);

    const int n = rng.uniformInt(spec.min_objects, spec.max_objects);
    // Objects stay in a central region of the table, so that a camera can see most of them.
    const float rx = std::min(0.5f * w.table_size.x() - 0.04f, 0.45f);
    const float ry = std::min(0.5f * w.table_size.y() - 0.04f, 0.32f);
    std::vector<Placed> placed = placeObjects(spec, rng, n, rx, ry);
    if (static_cast<int>(placed.size()) < spec.min_objects) continue;

    // Distinct saturated colors: hues spread evenly, in random order, with a little jitter.
    const int m = static_cast<int>(placed.size());
    std::vector<int> slots(m);
    for (int i = 0; i < m; ++i) slots[i] = i;
    for (int i = m - 1; i > 0; --i) std::swap(slots[i], slots[rng.uniformInt(0, i)]);
    const float hue0 = rng.uniform(0.f, 360.f);
    const float spacing = 360.f / std::max(m, 1);

    for (int i = 0; i < m; ++i)
    {
      const Placed& p = placed[i];
      Object o;
      o.label = kFirstObjectLabel + kLabelStep * static_cast<uint32_t>(i);
      o.shape = p.is_box ? "box" : "cylinder";
      Eigen::Isometry3f in_table = Eigen::Isometry3f::Identity();
      in_table.translation() = Eigen::Vector3f(p.c.x(), p.c.y(), p.z_bottom + 0.5f * p.dims.z());
      in_table.linear() = Eigen::AngleAxisf(p.yaw, Eigen::Vector3f::UnitZ()).toRotationMatrix();
      o.pose = w.table_pose * in_table;
      o.dimensions = p.dims;
      hsvToRgb(hue0 + spacing * slots[i] + rng.uniform(-0.15f, 0.15f) * spacing, rng.uniform(0.75f, 1.f),
               rng.uniform(0.7f, 1.f), o.r, o.g, o.b);
      o.stacked = p.support >= 0;
      o.supported_by = o.stacked ? kFirstObjectLabel + kLabelStep * static_cast<uint32_t>(p.support) : 0;
      o.touching = !p.touching.empty();
      for (int t : p.touching) o.touching_labels.push_back(kFirstObjectLabel + kLabelStep * static_cast<uint32_t>(t));
      w.objects.push_back(o);
    }
    return w;
  }
  throw std::runtime_error("generateWorld: could not place " + std::to_string(spec.min_objects) + " objects for seed " +
                           std::to_string(spec.seed));
}

// ---------------------------------------------------------------- cameras

bool projectToImage(const Camera& camera, const Eigen::Vector3f& p_base, Eigen::Vector2f& pixel)
{
  const Eigen::Vector3f p = camera.pose_in_base.inverse(Eigen::Isometry) * p_base;
  if (p.z() <= 1e-6f) return false;
  pixel = Eigen::Vector2f(static_cast<float>(camera.fx * p.x() / p.z() + camera.cx),
                          static_cast<float>(camera.fy * p.y() / p.z() + camera.cy));
  return true;
}

Camera defaultCamera(const World& world, uint32_t seed)
{
  Rng rng(mixSeed(seed, 2000u));
  const Eigen::Vector3f center = world.table_pose.translation();
  const Eigen::Matrix3f rt = world.table_pose.linear();
  // The robot looks from the base origin towards the table.
  Eigen::Vector3f to_table = center;
  to_table.z() = 0.f;
  const float base_azimuth = to_table.norm() > 1e-3f ? std::atan2(to_table.y(), to_table.x()) : 0.f;

  Camera best;
  int best_in_view = -1;
  const int n = static_cast<int>(world.objects.size());
  for (int attempt = 0; attempt < 60; ++attempt)
  {
    const Eigen::Vector3f target = center + rt.col(0) * rng.uniform(-0.08f, 0.08f) * world.table_size.x() +
                                   rt.col(1) * rng.uniform(-0.08f, 0.08f) * world.table_size.y();
    Camera cam = placeCamera(world, rng, base_azimuth + rng.uniform(-0.25f, 0.25f), target);
    int in_view = 0;
    for (const Object& o : world.objects)
    {
      Eigen::Vector2f px;
      if (projectToImage(cam, o.pose.translation(), px) && px.x() >= 0.f && px.x() <= cam.width - 1 && px.y() >= 0.f &&
          px.y() <= cam.height - 1)
        ++in_view;
    }
    if (in_view > best_in_view)
    {
      best = cam;
      best_in_view = in_view;
    }
    if (10 * in_view >= 8 * n)  // most objects in view
      break;
  }
  return best;
}

std::vector<Camera> viewpointsAround(const World& world, int n, uint32_t seed)
{
  std::vector<Camera> cams;
  if (n <= 0) return cams;
  if (n > kMaxViewpoints)
    throw std::invalid_argument("viewpointsAround: n = " + std::to_string(n) + " above " +
                                std::to_string(kMaxViewpoints));
  Rng rng(mixSeed(seed, 3000u));
  const Eigen::Vector3f center = world.table_pose.translation();
  const Eigen::Matrix3f rt = world.table_pose.linear();
  const float az0 = rng.uniform(-kPi, kPi);
  for (int k = 0; k < n; ++k)
  {
    const float az = az0 + 2.f * kPi * static_cast<float>(k) / static_cast<float>(n) + rng.uniform(-0.1f, 0.1f);
    const Eigen::Vector3f target =
        center + rt.col(0) * rng.uniform(-0.03f, 0.03f) + rt.col(1) * rng.uniform(-0.03f, 0.03f);
    cams.push_back(placeCamera(world, rng, az, target));
  }
  return cams;
}

// ---------------------------------------------------------------- rendering

Eigen::Vector4f tablePlaneInCamera(const World& world, const Camera& camera)
{
  const Eigen::Isometry3f cam_from_base = camera.pose_in_base.inverse(Eigen::Isometry);
  const Eigen::Vector3f n = (cam_from_base.linear() * world.table_pose.linear().col(2)).normalized();
  const Eigen::Vector3f p = cam_from_base * world.table_pose.translation();
  return Eigen::Vector4f(n.x(), n.y(), n.z(), -n.dot(p));
}

float topAboveTable(const World& world, const Object& object)
{
  const Eigen::Isometry3f in_table = world.table_pose.inverse(Eigen::Isometry) * object.pose;
  const Eigen::Vector3f zrow = in_table.linear().row(2).transpose();  // table z of each local axis
  float half;
  if (object.shape == "cylinder")
  {
    const float az = std::fabs(zrow.z());
    half = az * 0.5f * object.dimensions.z() + std::sqrt(std::max(0.f, 1.f - az * az)) * 0.5f * object.dimensions.x();
  }
  else
    half = 0.5f * (std::fabs(zrow.x()) * object.dimensions.x() + std::fabs(zrow.y()) * object.dimensions.y() +
                   std::fabs(zrow.z()) * object.dimensions.z());
  return in_table.translation().z() + half;
}

namespace
{

/// Focal length (px) times baseline (m) of the stereo noise model: disparity = this / depth.
constexpr float kStereoFocalBaseline = 525.f * 0.12f;

/// A smooth standard-normal field over the image: independent values on a grid of cells, bilinear in between.
class NoiseField
{
public:
  NoiseField() = default;
  NoiseField(int w, int h, int cell, uint32_t seed) : cell_(cell), gw_(w / cell + 2), gh_(h / cell + 2)
  {
    Rng rng(seed);
    values_.resize(static_cast<size_t>(gw_) * gh_);
    for (auto& v : values_) v = static_cast<float>(rng.normal());
  }
  float at(int u, int v) const
  {
    if (values_.empty()) return 0.f;
    const float fu = static_cast<float>(u) / cell_, fv = static_cast<float>(v) / cell_;
    const int iu = std::min(static_cast<int>(fu), gw_ - 2), iv = std::min(static_cast<int>(fv), gh_ - 2);
    const float a = fu - iu, b = fv - iv;
    const auto g = [this](int x, int y) { return values_[static_cast<size_t>(y) * gw_ + x]; };
    // Bilinear blending shrinks the variance; 1.5 brings the field's sigma near 1 again.
    return 1.5f * ((1 - a) * (1 - b) * g(iu, iv) + a * (1 - b) * g(iu + 1, iv) + (1 - a) * b * g(iu, iv + 1) +
                   a * b * g(iu + 1, iv + 1));
  }

private:
  int cell_ = 8, gw_ = 0, gh_ = 0;
  std::vector<float> values_;
};

/// Time-of-flight mixed pixels: a pixel at a depth edge (a 4-neighbour more than 4 cm away) sees
/// both surfaces and, half of the time, gets a depth in between; its label stays its own surface's.
void addFlyingPixels(pcl::PointCloud<pcl::PointXYZRGBL>& cloud, uint32_t seed)
{
  const int w = static_cast<int>(cloud.width), h = static_cast<int>(cloud.height);
  std::vector<float> depth(cloud.size());
  for (size_t i = 0; i < cloud.size(); ++i) depth[i] = cloud.points[i].z;  // NaN when invalid
  Rng rng(seed);
  const int du[4] = {1, -1, 0, 0}, dv[4] = {0, 0, 1, -1};
  for (int v = 0; v < h; ++v)
    for (int u = 0; u < w; ++u)
    {
      const size_t i = static_cast<size_t>(v) * w + u;
      const float z = depth[i];
      if (!std::isfinite(z)) continue;
      for (int k = 0; k < 4; ++k)
      {
        const int uu = u + du[k], vv = v + dv[k];
        if (uu < 0 || vv < 0 || uu >= w || vv >= h) continue;
        const float zn = depth[static_cast<size_t>(vv) * w + uu];
        if (!std::isfinite(zn) || std::fabs(zn - z) <= 0.04f) continue;
        if (rng.uniform() < 0.5)
        {
          const float z2 = z + rng.uniform(0.1f, 0.9f) * (zn - z);
          pcl::PointXYZRGBL& p = cloud.points[i];
          p.x *= z2 / z;
          p.y *= z2 / z;
          p.z = z2;
        }
        break;
      }
    }
}

}  // namespace

const char* noiseModelName(NoiseModel m)
{
  switch (m)
  {
    case NoiseModel::kinect:
      return "kinect";
    case NoiseModel::stereo:
      return "stereo";
    case NoiseModel::tof:
      return "tof";
  }
  return "kinect";
}

NoiseModel noiseModelFromName(const std::string& name)
{
  for (NoiseModel m : {NoiseModel::kinect, NoiseModel::stereo, NoiseModel::tof})
    if (name == noiseModelName(m)) return m;
  throw std::invalid_argument("unknown noise model '" + name + "' (kinect, stereo or tof)");
}

Scene render(const World& world, const Camera& camera, const RenderSpec& spec)
{
  if (camera.width <= 0 || camera.height <= 0 || camera.width > 8192 || camera.height > 8192)
    throw std::invalid_argument("render: camera size " + std::to_string(camera.width) + "x" +
                                std::to_string(camera.height) + " outside [1, 8192]");
  if (!(camera.fx > 0.0) || !(camera.fy > 0.0) || !std::isfinite(camera.fx) || !std::isfinite(camera.fy) ||
      !std::isfinite(camera.cx) || !std::isfinite(camera.cy))
    throw std::invalid_argument("render: focal lengths must be positive and the principal point finite");
  if (!(spec.min_range >= 0.f) || !(spec.max_range > spec.min_range))
    throw std::invalid_argument("render: need 0 <= min_range < max_range");

  Scene scene;
  scene.camera = camera;
  scene.world = world;
  const Eigen::Isometry3f cam_from_base = camera.pose_in_base.inverse(Eigen::Isometry);

  std::vector<Primitive> prims;
  auto addPrimitive = [&](int kind, const Eigen::Isometry3f& pose_base, const Eigen::Vector3f& half, uint32_t label,
                          uint8_t r, uint8_t g, uint8_t b)
  {
    const Eigen::Isometry3f local_from_cam = (cam_from_base * pose_base).inverse(Eigen::Isometry);
    Primitive p;
    p.kind = kind;
    p.r = local_from_cam.linear();
    p.o = local_from_cam.translation();
    p.half = half;
    p.label = label;
    p.cr = r;
    p.cg = g;
    p.cb = b;
    if (kind != 0)
    {
      // Image rectangle of the projected bounding box, when all its corners are in front of the camera
      // (the projection of a convex solid lies inside the hull of its bounding box's projected corners).
      const Eigen::Isometry3f cam_from_local = cam_from_base * pose_base;
      float umin = std::numeric_limits<float>::max(), umax = -umin, vmin = umin, vmax = -umin;
      bool in_front = true;
      for (int c = 0; c < 8; ++c)
      {
        const Eigen::Vector3f corner((c & 1) ? half.x() : -half.x(), (c & 2) ? half.y() : -half.y(),
                                     (c & 4) ? half.z() : -half.z());
        const Eigen::Vector3f q = cam_from_local * corner;
        if (q.z() < 0.01f)
        {
          in_front = false;
          break;
        }
        const float pu = static_cast<float>(camera.fx * q.x() / q.z() + camera.cx);
        const float pv = static_cast<float>(camera.fy * q.y() / q.z() + camera.cy);
        umin = std::min(umin, pu);
        umax = std::max(umax, pu);
        vmin = std::min(vmin, pv);
        vmax = std::max(vmax, pv);
      }
      if (in_front)
      {
        const float big = 1e6f;  // keeps the casts in range for corners far outside the image
        p.u0 = static_cast<int>(std::floor(std::clamp(umin, -big, big))) - 1;
        p.u1 = static_cast<int>(std::ceil(std::clamp(umax, -big, big))) + 1;
        p.v0 = static_cast<int>(std::floor(std::clamp(vmin, -big, big))) - 1;
        p.v1 = static_cast<int>(std::ceil(std::clamp(vmax, -big, big))) + 1;
      }
      else
        p.u0 = p.v0 = std::numeric_limits<int>::min();
    }
    prims.push_back(p);
  };
  addPrimitive(0, world.table_pose, Eigen::Vector3f(0.5f * world.table_size.x(), 0.5f * world.table_size.y(), 0.f),
               kTableLabel, world.table_r, world.table_g, world.table_b);
  for (const Object& o : world.objects)
  {
    const bool cyl = o.shape == "cylinder";
    const Eigen::Vector3f half =
        cyl ? Eigen::Vector3f(0.5f * o.dimensions.x(), 0.5f * o.dimensions.x(), 0.5f * o.dimensions.z())
            : Eigen::Vector3f(0.5f * o.dimensions);
    addPrimitive(cyl ? 2 : 1, o.pose, half, o.label, o.r, o.g, o.b);
    Object oc = o;
    oc.pose = cam_from_base * o.pose;
    scene.objects_camera.push_back(oc);
  }
  scene.table_plane_camera = tablePlaneInCamera(world, camera);

  auto& cloud = scene.cloud;
  const int w = camera.width, h = camera.height;
  cloud.width = static_cast<uint32_t>(w);
  cloud.height = static_cast<uint32_t>(h);
  cloud.is_dense = false;
  cloud.points.resize(static_cast<size_t>(w) * static_cast<size_t>(h));

  const float nan = std::numeric_limits<float>::quiet_NaN();
  auto setInvalid = [nan](pcl::PointXYZRGBL& p)
  {
    p.x = p.y = p.z = nan;
    p.rgba = 0;
    p.label = kInvalidLabel;
  };

  Rng noise_rng(mixSeed(spec.seed, 4000u));
  // Stereo's disparity errors come in patches (the matching window), not per pixel.
  NoiseField stereo_field;
  if (spec.noise && spec.noise_model == NoiseModel::stereo)
    stereo_field = NoiseField(w, h, 8, mixSeed(spec.seed, 4100u));
  const size_t np = prims.size();
  std::vector<Eigen::Vector3f> row_dir(np);
  std::vector<size_t> active;
  active.reserve(np);
  for (int v = 0; v < h; ++v)
  {
    const float y = static_cast<float>((v - camera.cy) / camera.fy);
    active.clear();
    for (size_t k = 0; k < np; ++k)
    {
      row_dir[k] = prims[k].r.col(2) + prims[k].r.col(1) * y;
      if (v >= prims[k].v0 && v <= prims[k].v1) active.push_back(k);
    }
    for (int u = 0; u < w; ++u)
    {
      const float x = static_cast<float>((u - camera.cx) / camera.fx);
      float best_t = std::numeric_limits<float>::infinity();
      int best = -1;
      for (size_t k : active)
      {
        if (u < prims[k].u0 || u > prims[k].u1) continue;
        const Eigen::Vector3f d = row_dir[k] + prims[k].r.col(0) * x;
        const float t = intersect(prims[k], d);
        if (t < best_t)
        {
          best_t = t;
          best = static_cast<int>(k);
        }
      }
      pcl::PointXYZRGBL& pt = cloud.points[static_cast<size_t>(v) * w + u];
      if (best < 0)
      {
        setInvalid(pt);
        continue;
      }
      // The ray direction has z = 1 in the camera frame, so t is the depth z.
      float z = best_t;
      const Primitive& prim = prims[best];
      int r = prim.cr, g = prim.cg, b = prim.cb;
      if (spec.noise)
      {
        if (spec.noise_model == NoiseModel::kinect)
        {
          const float sigma = 0.0012f + 0.0019f * (z - 0.4f) * (z - 0.4f);
          z += sigma * noise_rng.normalFast();
        }
        else if (spec.noise_model == NoiseModel::stereo)
        {
          float d = kStereoFocalBaseline / z;
          d += 0.15f * stereo_field.at(u, v) + 0.08f * noise_rng.normalFast();
          d = std::round(d * 8.f) / 8.f;
          z = d > 0.f ? kStereoFocalBaseline / d : std::numeric_limits<float>::infinity();
        }
        else
          z += (0.0015f + 0.0015f * z) * noise_rng.normalFast();
        const auto jitter = [&noise_rng](int c)
        { return std::clamp(c + static_cast<int>(std::lround(3.f * noise_rng.normalBytes())), 0, 255); };
        r = jitter(r);
        g = jitter(g);
        b = jitter(b);
      }
      if (!(z >= spec.min_range && z <= spec.max_range))
      {
        setInvalid(pt);
        continue;
      }
      pt.x = x * z;
      pt.y = y * z;
      pt.z = z;
      pt.r = static_cast<uint8_t>(r);
      pt.g = static_cast<uint8_t>(g);
      pt.b = static_cast<uint8_t>(b);
      pt.a = 255;
      pt.label = prim.label;
    }
  }

  if (spec.noise && spec.noise_model == NoiseModel::tof) addFlyingPixels(cloud, mixSeed(spec.seed, 4200u));

  if (spec.nan_holes)
  {
    Rng hole_rng(mixSeed(spec.seed, 5000u));
    const int holes = hole_rng.uniformInt(3, 8);
    for (int i = 0; i < holes; ++i)
    {
      const float cu = hole_rng.uniform(0.f, static_cast<float>(w));
      const float cv = hole_rng.uniform(0.f, static_cast<float>(h));
      const float ru = hole_rng.uniform(3.f, 14.f), rv = hole_rng.uniform(3.f, 14.f);
      const int u0 = std::max(0, static_cast<int>(std::floor(cu - ru)));
      const int u1 = std::min(w - 1, static_cast<int>(std::ceil(cu + ru)));
      const int v0 = std::max(0, static_cast<int>(std::floor(cv - rv)));
      const int v1 = std::min(h - 1, static_cast<int>(std::ceil(cv + rv)));
      for (int v = v0; v <= v1; ++v)
        for (int u = u0; u <= u1; ++u)
        {
          const float du = (u - cu) / ru, dv = (v - cv) / rv;
          if (du * du + dv * dv <= 1.f) setInvalid(cloud.points[static_cast<size_t>(v) * w + u]);
        }
    }
  }

  scene.visible_points.assign(world.objects.size(), 0);
  for (const auto& p : cloud.points)
  {
    if (p.label == kTableLabel)
      ++scene.table_points;
    else if (p.label >= kFirstObjectLabel && (p.label - kFirstObjectLabel) % kLabelStep == 0)
    {
      const size_t i = (p.label - kFirstObjectLabel) / kLabelStep;
      if (i < scene.visible_points.size()) ++scene.visible_points[i];
    }
  }
  return scene;
}

Scene generateScene(uint32_t seed)
{
  WorldSpec ws;
  ws.seed = seed;
  const World world = generateWorld(ws);
  const Camera cam = defaultCamera(world, seed);
  RenderSpec rs;
  rs.seed = seed;
  return render(world, cam, rs);
}

// ---------------------------------------------------------------- output

void writeScenePcd(const Scene& scene, const std::string& path)
{
  if (scene.cloud.empty()) throw std::runtime_error("writeScenePcd: empty cloud, nothing written to " + path);
  int rc = -1;
  try
  {
    pcl::PCDWriter writer;
    rc = writer.writeBinaryCompressed(path, scene.cloud);
  }
  catch (const std::exception& e)
  {
    std::string why = e.what();
    while (!why.empty() && (why[0] == ':' || why[0] == ' ')) why.erase(0, 1);
    throw std::runtime_error("writeScenePcd: cannot write " + path + ": " + why);
  }
  if (rc < 0) throw std::runtime_error("writeScenePcd: cannot write " + path);
}

bool writeGroundTruthJson(const Scene& scene, const std::string& path)
{
  std::ofstream out(path);
  if (!out) return false;
  const Camera& c = scene.camera;
  const World& w = scene.world;
  const Eigen::Vector4f& pl = scene.table_plane_camera;
  out << "{\n";
  out << "  \"seed\": " << w.seed << ",\n";
  out << "  \"labels\": {\"invalid\": " << kInvalidLabel << ", \"table\": " << kTableLabel
      << ", \"first_object\": " << kFirstObjectLabel << ", \"step\": " << kLabelStep << "},\n";
  out << "  \"camera\": {\"width\": " << c.width << ", \"height\": " << c.height << ", \"fx\": " << jsonNum(c.fx)
      << ", \"fy\": " << jsonNum(c.fy) << ", \"cx\": " << jsonNum(c.cx) << ", \"cy\": " << jsonNum(c.cy)
      << ", \"pose_in_base\": " << jsonPose(c.pose_in_base) << "},\n";
  out << "  \"table\": {\"plane_camera\": [" << jsonNum(pl[0]) << ", " << jsonNum(pl[1]) << ", " << jsonNum(pl[2])
      << ", " << jsonNum(pl[3]) << "], \"size\": [" << jsonNum(w.table_size.x()) << ", " << jsonNum(w.table_size.y())
      << "], \"height\": " << jsonNum(w.table_height) << ", \"pose_base\": " << jsonPose(w.table_pose)
      << ", \"color\": [" << int(w.table_r) << ", " << int(w.table_g) << ", " << int(w.table_b)
      << "], \"visible_points\": " << scene.table_points << "},\n";
  out << "  \"objects\": [";
  for (size_t i = 0; i < w.objects.size(); ++i)
  {
    const Object& o = w.objects[i];
    const Eigen::Isometry3f pose_cam = i < scene.objects_camera.size()
                                           ? scene.objects_camera[i].pose
                                           : c.pose_in_base.inverse(Eigen::Isometry) * o.pose;
    const int visible = i < scene.visible_points.size() ? scene.visible_points[i] : 0;
    out << (i ? ",\n" : "\n") << "    {\"label\": " << o.label << ", \"shape\": \"" << o.shape
        << "\", \"pose_camera\": " << jsonPose(pose_cam) << ", \"pose_base\": " << jsonPose(o.pose)
        << ", \"dimensions\": [" << jsonNum(o.dimensions.x()) << ", " << jsonNum(o.dimensions.y()) << ", "
        << jsonNum(o.dimensions.z()) << "], \"color\": [" << int(o.r) << ", " << int(o.g) << ", " << int(o.b)
        << "], \"visible_points\": " << visible << ", \"stacked\": " << (o.stacked ? "true" : "false")
        << ", \"supported_by\": " << o.supported_by << ", \"touching\": " << (o.touching ? "true" : "false")
        << ", \"touching_labels\": [";
    for (size_t k = 0; k < o.touching_labels.size(); ++k) out << (k ? ", " : "") << o.touching_labels[k];
    out << "]}";
  }
  out << (w.objects.empty() ? "]\n" : "\n  ]\n") << "}\n";
  out.flush();
  return static_cast<bool>(out);
}

}  // namespace scene
}  // namespace tabletop
