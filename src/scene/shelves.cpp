/**
 * \file shelves.cpp
 * \brief Shelf scenes: several horizontal surfaces at different heights with objects on each
 * (shelves.h). The surfaces other than the table are rendered as thin boards, i.e. boxes.
 */
#include "scene/shelves.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <random>
#include <sstream>
#include <stdexcept>

namespace tabletop
{
namespace scene
{
namespace
{

constexpr float kPi = 3.14159265358979323846f;
constexpr float kBoardThickness = 0.02f;

/// std::mt19937 with our own transform (the same numbers with every standard library).
class Uniform
{
public:
  explicit Uniform(uint32_t seed) : gen_(seed) {}
  float operator()(float lo, float hi)
  {
    const double u = static_cast<double>(gen_()) / 4294967296.0;
    return lo + (hi - lo) * static_cast<float>(u);
  }
  int integer(int lo, int hi)
  {
    return hi <= lo ? lo : lo + static_cast<int>(gen_() % static_cast<uint32_t>(hi - lo + 1));
  }
  bool coin() { return (gen_() & 1u) != 0; }

private:
  std::mt19937 gen_;
};

void hsv(float h, float s, float v, uint8_t& r, uint8_t& g, uint8_t& b)
{
  h = std::fmod(std::fmod(h, 360.f) + 360.f, 360.f) / 60.f;
  const int i = static_cast<int>(h) % 6;
  const float f = h - std::floor(h), p = v * (1 - s), q = v * (1 - s * f), t = v * (1 - s * (1 - f));
  float rr = v, gg = t, bb = p;
  switch (i)
  {
    case 1:
      rr = q, gg = v, bb = p;
      break;
    case 2:
      rr = p, gg = v, bb = t;
      break;
    case 3:
      rr = p, gg = q, bb = v;
      break;
    case 4:
      rr = t, gg = p, bb = v;
      break;
    case 5:
      rr = v, gg = p, bb = q;
      break;
    default:
      break;
  }
  r = static_cast<uint8_t>(std::lround(255.f * rr));
  g = static_cast<uint8_t>(std::lround(255.f * gg));
  b = static_cast<uint8_t>(std::lround(255.f * bb));
}

Eigen::Isometry3f lookAt(const Eigen::Vector3f& pos, const Eigen::Vector3f& target)
{
  const Eigen::Vector3f z = (target - pos).normalized();
  const Eigen::Vector3f x = z.cross(Eigen::Vector3f::UnitZ()).normalized();
  Eigen::Matrix3f r;
  r.col(0) = x;
  r.col(1) = z.cross(x);
  r.col(2) = z;
  Eigen::Isometry3f t = Eigen::Isometry3f::Identity();
  t.linear() = r;
  t.translation() = pos;
  return t;
}

/// Plane of a surface's top in the camera frame.
Eigen::Vector4f planeInCamera(const Eigen::Isometry3f& top, const Camera& camera)
{
  const Eigen::Isometry3f cam_from_base = camera.pose_in_base.inverse(Eigen::Isometry);
  const Eigen::Vector3f n = (cam_from_base.linear() * top.linear().col(2)).normalized();
  const Eigen::Vector3f p = cam_from_base * top.translation();
  return Eigen::Vector4f(n.x(), n.y(), n.z(), -n.dot(p));
}

struct Footprint
{
  Eigen::Vector2f c;
  float radius;
};

/// Objects on one surface (its frame: origin at the top's center), apart from each other by at
/// least 4 cm between bounding circles and at least 4 cm inside the edges.
void placeOn(const ShelfSurface& s, int surface_index, int n, Uniform& u, World& w, std::vector<int>& surface_of)
{
  std::vector<Footprint> placed;
  for (int attempt = 0; attempt < 400 && static_cast<int>(placed.size()) < n; ++attempt)
  {
    const bool box = u.coin();
    Eigen::Vector3f dims = box ? Eigen::Vector3f(u(0.05f, 0.12f), u(0.05f, 0.12f), u(0.05f, 0.15f))
                               : Eigen::Vector3f(0, 0, u(0.06f, 0.18f));
    if (!box) dims.x() = dims.y() = u(0.05f, 0.10f);
    const float radius = box ? 0.5f * std::hypot(dims.x(), dims.y()) : 0.5f * dims.x();
    const float rx = 0.5f * s.size.x() - radius - 0.04f, ry = 0.5f * s.size.y() - radius - 0.04f;
    if (rx <= 0.f || ry <= 0.f) continue;
    const Footprint f{Eigen::Vector2f(u(-rx, rx), u(-ry, ry)), radius};
    bool free = true;
    for (const Footprint& o : placed) free = free && (f.c - o.c).norm() >= f.radius + o.radius + 0.04f;
    if (!free) continue;
    placed.push_back(f);
    Object o;
    o.shape = box ? "box" : "cylinder";
    o.dimensions = dims;
    Eigen::Isometry3f local = Eigen::Isometry3f::Identity();
    local.translation() = Eigen::Vector3f(f.c.x(), f.c.y(), 0.5f * dims.z());
    local.linear() = Eigen::AngleAxisf(u(-kPi, kPi), Eigen::Vector3f::UnitZ()).toRotationMatrix();
    o.pose = s.pose * local;
    w.objects.push_back(o);
    surface_of.push_back(surface_index);
  }
}

std::string num(double v)
{
  if (!std::isfinite(v)) return "null";
  std::ostringstream s;
  s << std::setprecision(7) << v;
  return s.str();
}

std::string poseJson(const Eigen::Isometry3f& pose)
{
  const Eigen::Vector3f t = pose.translation();
  const Eigen::Quaternionf q(pose.linear());
  return "{\"position\": [" + num(t.x()) + ", " + num(t.y()) + ", " + num(t.z()) + "], \"orientation\": [" +
         num(q.x()) + ", " + num(q.y()) + ", " + num(q.z()) + ", " + num(q.w()) + "]}";
}

}  // namespace

ShelfScene generateShelfScene(const ShelfSpec& spec)
{
  if (spec.surfaces < kMinShelfSurfaces || spec.surfaces > kMaxShelfSurfaces)
    throw std::invalid_argument("generateShelfScene: surfaces = " + std::to_string(spec.surfaces) + " outside [" +
                                std::to_string(kMinShelfSurfaces) + ", " + std::to_string(kMaxShelfSurfaces) + "]");
  if (spec.min_objects < 1 || spec.max_objects < spec.min_objects || spec.max_objects > 6)
    throw std::invalid_argument("generateShelfScene: objects per surface must be 1 <= min <= max <= 6");
  Uniform u(spec.seed * 2654435761u + 77u);

  // The table: the robot (base origin) faces its long side, table x along base y, table -y away
  // from the robot (as generateWorld()).
  World w;
  w.seed = spec.seed;
  w.table_size = Eigen::Vector2f(u(0.6f, 0.8f), u(0.5f, 0.6f));
  w.table_height = u(0.65f, 0.8f);
  w.table_pose = Eigen::Isometry3f::Identity();
  w.table_pose.linear() = Eigen::AngleAxisf(0.5f * kPi + u(-0.1f, 0.1f), Eigen::Vector3f::UnitZ()).toRotationMatrix();
  w.table_pose.translation() = Eigen::Vector3f(u(0.4f, 0.5f) + 0.5f * w.table_size.y(), u(-0.1f, 0.1f), w.table_height);
  hsv(u(0.f, 60.f), u(0.02f, 0.2f), u(0.55f, 0.9f), w.table_r, w.table_g, w.table_b);

  std::vector<ShelfSurface> surfaces(1);
  surfaces[0].label = kTableLabel;
  surfaces[0].kind = "table";
  surfaces[0].pose = w.table_pose;
  surfaces[0].size = w.table_size;
  // A side table to the left or right, lower or higher.
  {
    ShelfSurface s;
    s.label = 2;
    s.kind = "side table";
    s.size = Eigen::Vector2f(u(0.35f, 0.45f), u(0.35f, 0.45f));
    const float side = u.coin() ? 1.f : -1.f;
    // With a shelf behind (higher), the side table is lower: two surfaces at one height would be
    // one plane.
    const bool higher = u.coin() && spec.surfaces < 3;
    const float dh = (higher ? 1.f : -1.f) * u(0.12f, 0.25f);
    Eigen::Isometry3f local = Eigen::Isometry3f::Identity();
    local.translation() =
        Eigen::Vector3f(side * (0.5f * w.table_size.x() + u(0.05f, 0.08f) + 0.5f * s.size.x()), u(-0.05f, 0.05f), dh);
    s.pose = w.table_pose * local;
    surfaces.push_back(s);
  }
  // A shelf board behind the table, higher (so the camera sees over the table onto it).
  if (spec.surfaces >= 3)
  {
    ShelfSurface s;
    s.label = 3;
    s.kind = "shelf";
    s.size = Eigen::Vector2f(u(0.45f, 0.6f), u(0.3f, 0.36f));
    Eigen::Isometry3f local = Eigen::Isometry3f::Identity();
    local.translation() = Eigen::Vector3f(
        u(-0.1f, 0.1f), -(0.5f * w.table_size.y() + u(0.05f, 0.08f) + 0.5f * s.size.y()), u(0.15f, 0.28f));
    s.pose = w.table_pose * local;
    surfaces.push_back(s);
  }

  std::vector<int> surface_of;
  for (std::size_t k = 0; k < surfaces.size(); ++k)
    placeOn(surfaces[k], static_cast<int>(k), u.integer(spec.min_objects, spec.max_objects), u, w, surface_of);
  const int m = static_cast<int>(w.objects.size());
  const float hue0 = u(0.f, 360.f);
  for (int i = 0; i < m; ++i)
  {
    w.objects[i].label = kFirstObjectLabel + kLabelStep * static_cast<uint32_t>(i);
    hsv(hue0 + 360.f * static_cast<float>(i) / static_cast<float>(std::max(m, 1)), u(0.75f, 1.f), u(0.7f, 1.f),
        w.objects[i].r, w.objects[i].g, w.objects[i].b);
  }

  // The camera: as a robot's, looking down at the middle of the surfaces from the near side; of a
  // few tries the one that sees most surface corners and objects.
  Eigen::Vector3f target = Eigen::Vector3f::Zero();
  for (const ShelfSurface& s : surfaces) target += s.pose.translation();
  target /= static_cast<float>(surfaces.size());
  Eigen::Vector3f fwd = w.table_pose.linear() * Eigen::Vector3f(0.f, -1.f, 0.f);
  fwd.z() = 0.f;
  fwd.normalize();
  Camera best;
  int best_seen = -1;
  for (int attempt = 0; attempt < 30; ++attempt)
  {
    const float dist = u(1.15f, 1.45f), pitch = u(38.f, 50.f) * kPi / 180.f;
    const Eigen::Vector3f f = Eigen::AngleAxisf(u(-0.15f, 0.15f), Eigen::Vector3f::UnitZ()) * fwd;
    Camera cam;
    cam.pose_in_base =
        lookAt(target - dist * std::cos(pitch) * f + dist * std::sin(pitch) * Eigen::Vector3f::UnitZ(), target);
    int seen = 0;
    auto inView = [&](const Eigen::Vector3f& p)
    {
      Eigen::Vector2f px;
      return projectToImage(cam, p, px) && px.x() >= 0.f && px.x() <= cam.width - 1 && px.y() >= 0.f &&
             px.y() <= cam.height - 1;
    };
    for (const ShelfSurface& s : surfaces)
      for (int c = 0; c < 4; ++c)
        seen += inView(s.pose *
                       Eigen::Vector3f((c & 1 ? 0.5f : -0.5f) * s.size.x(), (c & 2 ? 0.5f : -0.5f) * s.size.y(), 0.f));
    for (const Object& o : w.objects) seen += 2 * inView(o.pose.translation());
    if (seen > best_seen) best = cam, best_seen = seen;
    if (seen == 4 * static_cast<int>(surfaces.size()) + 2 * m) break;
  }

  // The boards are boxes at the end of the world's objects while rendering, so that the objects'
  // indices match their labels; then they leave the object list.
  World rendered = w;
  for (std::size_t k = 1; k < surfaces.size(); ++k)
  {
    ShelfSurface& s = surfaces[k];
    Object board;
    hsv(u(0.f, 60.f), u(0.02f, 0.25f), u(0.45f, 0.9f), board.r, board.g, board.b);
    board.label = s.label;
    board.shape = "box";
    board.dimensions = Eigen::Vector3f(s.size.x(), s.size.y(), kBoardThickness);
    board.pose = s.pose * Eigen::Translation3f(0.f, 0.f, -0.5f * kBoardThickness);
    rendered.objects.push_back(board);
  }
  RenderSpec rs = spec.render;
  ShelfScene out;
  out.scene = render(rendered, best, rs);
  out.scene.world = w;
  out.scene.objects_camera.resize(m);
  out.scene.visible_points.resize(m);
  for (ShelfSurface& s : surfaces)
  {
    s.plane_camera = planeInCamera(s.pose, best);
    for (const auto& p : out.scene.cloud) s.visible_points += p.label == s.label;
  }
  out.surfaces = std::move(surfaces);
  out.object_surface = std::move(surface_of);
  return out;
}

bool writeShelfGroundTruthJson(const ShelfScene& s, const std::string& path)
{
  std::ofstream out(path);
  if (!out) return false;
  const Camera& c = s.scene.camera;
  out << "{\n  \"seed\": " << s.scene.world.seed << ",\n";
  out << "  \"labels\": {\"invalid\": " << kInvalidLabel << ", \"surfaces\": [";
  for (std::size_t k = 0; k < s.surfaces.size(); ++k) out << (k ? ", " : "") << s.surfaces[k].label;
  out << "], \"first_object\": " << kFirstObjectLabel << ", \"step\": " << kLabelStep << "},\n";
  out << "  \"camera\": {\"width\": " << c.width << ", \"height\": " << c.height << ", \"fx\": " << num(c.fx)
      << ", \"fy\": " << num(c.fy) << ", \"cx\": " << num(c.cx) << ", \"cy\": " << num(c.cy)
      << ", \"pose_in_base\": " << poseJson(c.pose_in_base) << "},\n";
  out << "  \"surfaces\": [";
  for (std::size_t k = 0; k < s.surfaces.size(); ++k)
  {
    const ShelfSurface& f = s.surfaces[k];
    out << (k ? ",\n" : "\n") << "    {\"index\": " << k << ", \"label\": " << f.label << ", \"kind\": \"" << f.kind
        << "\", \"plane_camera\": [" << num(f.plane_camera[0]) << ", " << num(f.plane_camera[1]) << ", "
        << num(f.plane_camera[2]) << ", " << num(f.plane_camera[3]) << "], \"size\": [" << num(f.size.x()) << ", "
        << num(f.size.y()) << "], \"height\": " << num(f.pose.translation().z())
        << ", \"pose_base\": " << poseJson(f.pose) << ", \"visible_points\": " << f.visible_points << "}";
  }
  out << "\n  ],\n  \"objects\": [";
  const World& w = s.scene.world;
  for (std::size_t i = 0; i < w.objects.size(); ++i)
  {
    const Object& o = w.objects[i];
    const int k = i < s.object_surface.size() ? s.object_surface[i] : 0;
    out << (i ? ",\n" : "\n") << "    {\"label\": " << o.label << ", \"shape\": \"" << o.shape
        << "\", \"surface\": " << k << ", \"surface_label\": " << s.surfaces[k].label
        << ", \"pose_camera\": " << poseJson(s.scene.objects_camera[i].pose) << ", \"pose_base\": " << poseJson(o.pose)
        << ", \"dimensions\": [" << num(o.dimensions.x()) << ", " << num(o.dimensions.y()) << ", "
        << num(o.dimensions.z()) << "], \"color\": [" << int(o.r) << ", " << int(o.g) << ", " << int(o.b)
        << "], \"visible_points\": " << s.scene.visible_points[i] << "}";
  }
  out << (w.objects.empty() ? "]\n" : "\n  ]\n") << "}\n";
  out.flush();
  return static_cast<bool>(out);
}

}  // namespace scene
}  // namespace tabletop
