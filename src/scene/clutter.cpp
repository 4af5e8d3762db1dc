#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <random>
#include <sstream>
#include <stdexcept>

#include "scene/random.h"
#include "scene/scene_clutter.h"

namespace tabletop
{
namespace scene
{
namespace
{

constexpr float kPi = 3.14159265358979323846f;

// The world's own seed streams are 1000+, 2000, 3000 (scene_generator.cpp); clutter uses 5000+.

Eigen::Vector2f rot2(float yaw, const Eigen::Vector2f& p)
{
  const float c = std::cos(yaw), s = std::sin(yaw);
  return {c * p.x() - s * p.y(), s * p.x() + c * p.y()};
}

/// An object being placed, in the table frame (z up from the table top).
struct Item
{
  bool box = true;
  Eigen::Vector2f c = Eigen::Vector2f::Zero();
  float yaw = 0.f;
  Eigen::Vector3f dims = Eigen::Vector3f::Zero();  // box x y z; cylinder d d h
  float z0 = 0.f;                                  // bottom above the table top
  int support = -1;                                // item below, -1 = the table
  int level = 1;                                   // 1 on the table, 2 on an object on the table, ...
  bool has_top = false;
  std::vector<int> touching;

  float radius() const { return 0.5f * dims.x(); }
  float top() const { return z0 + dims.z(); }
  std::array<Eigen::Vector2f, 4> corners() const
  {
    const float hx = 0.5f * dims.x(), hy = 0.5f * dims.y();
    return {c + rot2(yaw, {hx, hy}), c + rot2(yaw, {-hx, hy}), c + rot2(yaw, {-hx, -hy}), c + rot2(yaw, {hx, -hy})};
  }
};

float segmentDistance(const Eigen::Vector2f& a, const Eigen::Vector2f& b, const Eigen::Vector2f& p)
{
  const Eigen::Vector2f ab = b - a;
  const float t = std::clamp((p - a).dot(ab) / std::max(ab.squaredNorm(), 1e-12f), 0.f, 1.f);
  return (a + t * ab - p).norm();
}

/// Signed distance of a point to a box footprint (negative inside).
float boxPointDistance(const Item& b, const Eigen::Vector2f& p)
{
  const Eigen::Vector2f l = rot2(-b.yaw, p - b.c).cwiseAbs() - 0.5f * b.dims.head<2>();
  if (l.x() <= 0.f && l.y() <= 0.f) return std::max(l.x(), l.y());
  return l.cwiseMax(0.f).norm();
}

/// Distance between two footprints: the gap when apart (0 in contact), negative when they overlap.
float footprintGap(const Item& a, const Item& b)
{
  if (!a.box && !b.box) return (a.c - b.c).norm() - a.radius() - b.radius();
  if (!a.box) return boxPointDistance(b, a.c) - a.radius();
  if (!b.box) return boxPointDistance(a, b.c) - b.radius();
  // Two rectangles: separating axes first (overlap depth), then corner-to-edge distances.
  const auto ca = a.corners(), cb = b.corners();
  float max_gap = -std::numeric_limits<float>::infinity();
  for (const Item* it : {&a, &b})
    for (int k = 0; k < 2; ++k)
    {
      const Eigen::Vector2f axis = rot2(it->yaw, k == 0 ? Eigen::Vector2f(1, 0) : Eigen::Vector2f(0, 1));
      float amin = 1e9f, amax = -1e9f, bmin = 1e9f, bmax = -1e9f;
      for (int q = 0; q < 4; ++q)
      {
        amin = std::min(amin, ca[q].dot(axis)), amax = std::max(amax, ca[q].dot(axis));
        bmin = std::min(bmin, cb[q].dot(axis)), bmax = std::max(bmax, cb[q].dot(axis));
      }
      max_gap = std::max(max_gap, std::max(bmin - amax, amin - bmax));
    }
  if (max_gap < 0.f) return max_gap;
  float d = std::numeric_limits<float>::infinity();
  for (int q = 0; q < 4; ++q)
    for (int e = 0; e < 4; ++e)
    {
      d = std::min(d, segmentDistance(cb[e], cb[(e + 1) % 4], ca[q]));
      d = std::min(d, segmentDistance(ca[e], ca[(e + 1) % 4], cb[q]));
    }
  return d;
}

/// True when the footprint of top lies on the top face of the box below.
bool onTopFace(const Item& below, const Item& top)
{
  if (!top.box) return boxPointDistance(below, top.c) <= -top.radius();
  for (const auto& corner : top.corners())
    if (boxPointDistance(below, corner) > 1e-5f) return false;
  return true;
}

bool insideRegion(const Item& it, float rx, float ry)
{
  if (!it.box) return std::fabs(it.c.x()) + it.radius() <= rx && std::fabs(it.c.y()) + it.radius() <= ry;
  for (const auto& corner : it.corners())
    if (std::fabs(corner.x()) > rx || std::fabs(corner.y()) > ry) return false;
  return true;
}

void hsv(float h, float s, float v, uint8_t& r, uint8_t& g, uint8_t& b)
{
  h = std::fmod(std::fmod(h, 360.f) + 360.f, 360.f);
  const float c = v * s, x = c * (1.f - std::fabs(std::fmod(h / 60.f, 2.f) - 1.f)), m = v - c;
  const int sector = std::min(5, static_cast<int>(h / 60.f));
  const float rgb[6][3] = {{c, x, 0}, {x, c, 0}, {0, c, x}, {0, x, c}, {x, 0, c}, {c, 0, x}};
  auto to8 = [m](float f) { return static_cast<uint8_t>(std::lround(std::clamp(f + m, 0.f, 1.f) * 255.f)); };
  r = to8(rgb[sector][0]), g = to8(rgb[sector][1]), b = to8(rgb[sector][2]);
}

// Sizes, meters: smaller than generateWorld()'s, so that 25 fit on the middle of a table.
constexpr float kMinSide = 0.04f, kMaxSide = 0.13f;
constexpr float kMinHeight = 0.04f, kMaxHeight = 0.18f;
constexpr float kMinDiameter = 0.045f, kMaxDiameter = 0.10f;
constexpr float kMaxStackTop = 0.32f;  // top of a stack above the table
constexpr float kContact = 1e-4f;      // allowed gap / penetration of objects in contact
constexpr float kApart = 0.004f;       // smallest gap between objects that are not meant to touch

class Placer
{
public:
  Placer(Rng& rng, float rx, float ry, const Eigen::Vector2f& away) : rng_(rng), rx_(rx), ry_(ry), away_(away) {}

  std::vector<Item> items;

  Item randomItem(bool box)
  {
    Item it;
    it.box = box;
    if (box)
      it.dims = {rng_.uniform(kMinSide, kMaxSide), rng_.uniform(kMinSide, kMaxSide),
                 rng_.uniform(kMinHeight, kMaxHeight)};
    else
    {
      const float d = rng_.uniform(kMinDiameter, kMaxDiameter);
      it.dims = {d, d, rng_.uniform(kMinHeight + 0.01f, kMaxHeight)};
    }
    it.yaw = rng_.uniform(-kPi, kPi);
    it.c = {rng_.uniform(-rx_, rx_), rng_.uniform(-ry_, ry_)};
    return it;
  }

  /// Checks an item on the table against the others (partners: in contact) and adds it.
  bool addOnTable(Item it, const std::vector<int>& partners)
  {
    if (!insideRegion(it, rx_, ry_)) return false;
    for (int j = 0; j < static_cast<int>(items.size()); ++j)
    {
      if (items[j].support >= 0) continue;  // stacked items stand inside their support's footprint
      const float d = footprintGap(it, items[j]);
      const bool partner = std::find(partners.begin(), partners.end(), j) != partners.end();
      if (partner ? std::fabs(d) > kContact : d < kApart) return false;
    }
    add(std::move(it), partners);
    return true;
  }

  /// A random object, anywhere.
  bool free() { return addOnTable(randomItem(rng_.uniform() < 0.6), {}); }

  /// A new object against a side of an object on the table.
  bool touching()
  {
    const int p = randomOnTable();
    if (p < 0) return false;
    const Item& q = items[p];
    Item it = randomItem(rng_.uniform() < 0.55);
    if (q.box)
    {
      const int axis = rng_.uniformInt(0, 1);
      const float sign = rng_.uniform() < 0.5 ? -1.f : 1.f;
      const Eigen::Vector2f e = rot2(q.yaw, axis == 0 ? Eigen::Vector2f(1, 0) : Eigen::Vector2f(0, 1));
      const Eigen::Vector2f f = rot2(q.yaw, axis == 0 ? Eigen::Vector2f(0, 1) : Eigen::Vector2f(1, 0));
      const float hq = 0.5f * q.dims[axis], lq = 0.5f * q.dims[1 - axis];
      if (it.box)
      {
        it.yaw = q.yaw;  // faces parallel, in contact
        const float lat = std::max(0.f, lq + 0.5f * it.dims[1 - axis] - 0.025f);
        it.c = q.c + sign * (hq + 0.5f * it.dims[axis]) * e + rng_.uniform(-lat, lat) * f;
      }
      else
        it.c = q.c + sign * (hq + it.radius()) * e + rng_.uniform(-0.9f, 0.9f) * lq * f;
    }
    else
    {
      const float alpha = rng_.uniform(-kPi, kPi);
      const Eigen::Vector2f u(std::cos(alpha), std::sin(alpha)), w(-u.y(), u.x());
      if (it.box)
      {
        it.yaw = alpha;  // the box's -x face is tangent to the cylinder
        const float lat = std::max(0.f, 0.5f * it.dims.y() - 0.005f);
        it.c = q.c + (q.radius() + 0.5f * it.dims.x()) * u + rng_.uniform(-lat, lat) * w;
      }
      else
        it.c = q.c + (q.radius() + it.radius()) * u;
    }
    return addOnTable(it, {p});
  }

  /// Two boxes of the same size and orientation side by side, their faces flush.
  bool flushPair()
  {
    Item a = randomItem(true);
    a.dims.head<2>() = a.dims.head<2>().cwiseMax(0.06f);
    Item b = a;
    const int axis = rng_.uniformInt(0, 1);
    b.c = a.c + a.dims[axis] * rot2(a.yaw, axis == 0 ? Eigen::Vector2f(1, 0) : Eigen::Vector2f(0, 1));
    if (!insideRegion(b, rx_, ry_)) return false;
    const std::size_t before = items.size();
    if (!addOnTable(a, {})) return false;
    if (addOnTable(b, {static_cast<int>(before)})) return true;
    items.pop_back();
    return false;
  }

  /// An object on top of a box (which may stand on another: stacks up to three high).
  bool stacked()
  {
    std::vector<int> supports;
    for (int i = 0; i < static_cast<int>(items.size()); ++i)
      if (items[i].box && !items[i].has_top && items[i].level < 3 && items[i].top() <= kMaxStackTop - kMinHeight &&
          items[i].dims.head<2>().minCoeff() >= 0.05f)
        supports.push_back(i);
    if (supports.empty()) return false;
    const int s = supports[rng_.uniformInt(0, static_cast<int>(supports.size()) - 1)];
    const Item& below = items[s];
    Item it;
    it.box = rng_.uniform() < 0.8;
    const float room = std::min(kMaxHeight, kMaxStackTop - below.top());
    if (it.box)
    {
      it.dims = {rng_.uniform(kMinSide, below.dims.x()), rng_.uniform(kMinSide, below.dims.y()),
                 rng_.uniform(kMinHeight, std::max(kMinHeight, room))};
      it.yaw = below.yaw + (rng_.uniform() < 0.5 ? 0.f : rng_.uniform(-0.5f, 0.5f));
    }
    else
    {
      const float d = rng_.uniform(kMinSide, std::max(kMinSide, below.dims.head<2>().minCoeff()));
      it.dims = {d, d, rng_.uniform(kMinHeight, std::max(kMinHeight, room))};
    }
    const Eigen::Vector2f off(rng_.uniform(-0.5f, 0.5f) * std::max(0.f, below.dims.x() - it.dims.x()),
                              rng_.uniform(-0.5f, 0.5f) * std::max(0.f, below.dims.y() - it.dims.y()));
    it.c = below.c + rot2(below.yaw, off);
    it.z0 = below.top();
    it.support = s;
    it.level = below.level + 1;
    if (!onTopFace(below, it)) return false;
    items[s].has_top = true;
    add(std::move(it), {});
    return true;
  }

  /// A lower object just behind a taller one, as the robot sees them: partly hidden.
  bool hidden()
  {
    std::vector<int> tall;
    for (int i = 0; i < static_cast<int>(items.size()); ++i)
      if (items[i].support < 0 && items[i].dims.z() >= 0.09f) tall.push_back(i);
    if (tall.empty()) return false;
    const Item& front = items[tall[rng_.uniformInt(0, static_cast<int>(tall.size()) - 1)]];
    Item it = randomItem(rng_.uniform() < 0.5);
    it.dims.z() = std::max(kMinHeight, front.dims.z() * rng_.uniform(0.4f, 0.8f));
    const float reach = front.box ? 0.5f * front.dims.head<2>().norm() : front.radius();
    const float extent = it.box ? 0.5f * it.dims.head<2>().norm() : it.radius();
    const Eigen::Vector2f side(-away_.y(), away_.x());
    it.c = front.c + (reach + extent + rng_.uniform(0.005f, 0.03f)) * away_ + rng_.uniform(-0.03f, 0.03f) * side;
    return addOnTable(it, {});
  }

private:
  int randomOnTable()
  {
    std::vector<int> on;
    for (int i = 0; i < static_cast<int>(items.size()); ++i)
      if (items[i].support < 0) on.push_back(i);
    return on.empty() ? -1 : on[rng_.uniformInt(0, static_cast<int>(on.size()) - 1)];
  }

  void add(Item it, const std::vector<int>& partners)
  {
    const int idx = static_cast<int>(items.size());
    for (int p : partners)
    {
      it.touching.push_back(p);
      items[p].touching.push_back(idx);
    }
    items.push_back(std::move(it));
  }

  Rng& rng_;
  float rx_, ry_;
  Eigen::Vector2f away_;  // table frame: the direction away from the robot
};

/// Hues for the items: each takes, among 24 evenly spaced hues, one as far as possible from the
/// hues of the items it touches, stands on or carries, or stands within 5 cm of.
std::vector<float> spreadHues(const std::vector<Item>& items, Rng& rng)
{
  const int n = static_cast<int>(items.size());
  std::vector<std::vector<int>> near(n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < i; ++j)
    {
      const bool stacked = items[i].support == j || items[j].support == i;
      const bool same_level = items[i].support < 0 && items[j].support < 0;
      const bool close = footprintGap(items[i], items[j]) < 0.05f &&
                         std::min(items[i].top(), items[j].top()) > std::max(items[i].z0, items[j].z0) - 0.05f;
      if (stacked || (same_level && close) || close)
      {
        near[i].push_back(j);
        near[j].push_back(i);
      }
    }
  constexpr int kSlots = 24;
  const float hue0 = rng.uniform(0.f, 360.f);
  std::vector<float> hue(n, -1.f);
  for (int i = 0; i < n; ++i)
  {
    int best = 0;
    float best_d = -1.f;
    const int start = rng.uniformInt(0, kSlots - 1);
    for (int k = 0; k < kSlots; ++k)
    {
      const float h = hue0 + 360.f / kSlots * ((start + k) % kSlots);
      float d = 180.f;
      for (int j : near[i])
        if (hue[j] >= 0.f)
        {
          const float diff = std::fabs(std::fmod(h - hue[j] + 720.f, 360.f));
          d = std::min(d, std::min(diff, 360.f - diff));
        }
      if (d > best_d) best_d = d, best = (start + k) % kSlots;
    }
    hue[i] = hue0 + 360.f / kSlots * best;
  }
  return hue;
}

void validate(const ClutterSpec& s)
{
  std::ostringstream err;
  if (s.min_objects < 1 || s.min_objects > kMaxClutterObjects)
    err << "min_objects " << s.min_objects << " outside [1, " << kMaxClutterObjects << "]";
  else if (s.max_objects < s.min_objects || s.max_objects > kMaxClutterObjects)
    err << "max_objects " << s.max_objects << " outside [min_objects=" << s.min_objects << ", " << kMaxClutterObjects
        << "]";
  if (!err.str().empty()) throw std::invalid_argument("ClutterSpec: " + err.str());
}

}  // namespace

World generateClutterWorld(const ClutterSpec& spec)
{
  validate(spec);
  for (uint32_t attempt = 0; attempt < 20; ++attempt)
  {
    WorldSpec table;  // the table (size, height, pose, colour) as in generateWorld(), no objects
    table.seed = mixSeed(spec.seed, 5000u + attempt);
    table.min_objects = table.max_objects = 0;
    World w = generateWorld(table);
    w.seed = spec.seed;
    Rng rng(mixSeed(spec.seed, 6000u + attempt));

    // The robot stands at the base origin: "behind" an object is away from it, in the table frame.
    const Eigen::Matrix3f rt = w.table_pose.linear();
    Eigen::Vector2f away = (rt.transpose() * w.table_pose.translation()).head<2>();
    away = away.norm() > 1e-6f ? Eigen::Vector2f(away.normalized()) : Eigen::Vector2f(1.f, 0.f);
    const float rx = std::min(0.5f * w.table_size.x() - 0.04f, 0.36f);
    const float ry = std::min(0.5f * w.table_size.y() - 0.04f, 0.25f);

    const int n = rng.uniformInt(spec.min_objects, spec.max_objects);
    Placer placer(rng, rx, ry, away);
    const int flush_pairs = n >= 8 ? rng.uniformInt(1, 2) : 0;
    for (int k = 0, made = 0; k < 200 && made < flush_pairs && static_cast<int>(placer.items.size()) + 2 <= n; ++k)
      made += placer.flushPair();
    for (int tries = 0; tries < 300 * n && static_cast<int>(placer.items.size()) < n; ++tries)
    {
      const double r = rng.uniform();
      if (placer.items.size() < 4 || r < 0.25)
        placer.free();
      else if (r < 0.55)
        placer.touching();
      else if (r < 0.75)
        placer.stacked();
      else
        placer.hidden();
    }
    const std::vector<Item>& items = placer.items;
    if (static_cast<int>(items.size()) < spec.min_objects) continue;

    const std::vector<float> hue = spreadHues(items, rng);
    for (std::size_t i = 0; i < items.size(); ++i)
    {
      const Item& it = items[i];
      Object o;
      o.label = kFirstObjectLabel + kLabelStep * static_cast<uint32_t>(i);
      o.shape = it.box ? "box" : "cylinder";
      Eigen::Isometry3f in_table = Eigen::Isometry3f::Identity();
      in_table.translation() = Eigen::Vector3f(it.c.x(), it.c.y(), it.z0 + 0.5f * it.dims.z());
      in_table.linear() = Eigen::AngleAxisf(it.yaw, Eigen::Vector3f::UnitZ()).toRotationMatrix();
      o.pose = w.table_pose * in_table;
      o.dimensions = it.dims;
      hsv(hue[i] + rng.uniform(-3.f, 3.f), rng.uniform(0.7f, 1.f), rng.uniform(0.65f, 1.f), o.r, o.g, o.b);
      o.stacked = it.support >= 0;
      o.supported_by = o.stacked ? kFirstObjectLabel + kLabelStep * static_cast<uint32_t>(it.support) : 0;
      o.touching = !it.touching.empty();
      for (int t : it.touching) o.touching_labels.push_back(kFirstObjectLabel + kLabelStep * static_cast<uint32_t>(t));
      w.objects.push_back(o);
    }
    return w;
  }
  throw std::runtime_error("generateClutterWorld: could not place " + std::to_string(spec.min_objects) +
                           " objects for seed " + std::to_string(spec.seed));
}

Scene generateClutterScene(uint32_t seed)
{
  ClutterSpec cs;
  cs.seed = seed;
  const World world = generateClutterWorld(cs);
  const Camera cam = defaultCamera(world, seed);
  RenderSpec rs;
  rs.seed = seed;
  return render(world, cam, rs);
}

}  // namespace scene
}  // namespace tabletop
