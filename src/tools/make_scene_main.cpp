/**
 * \file make_scene_main.cpp
 * \brief tabletop_make_scene: writes a synthetic tabletop scene (organized PCD) and its ground truth (JSON).
 */
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "scene/scene_generator.h"

namespace
{

const char* kUsage =
    "Usage: tabletop_make_scene --seed N --output SCENE.pcd [options]\n"
    "       tabletop_make_scene --seed N --views K --output-prefix P [options]\n"
    "Writes a synthetic 640x480 tabletop RGB-D scene (binary_compressed PCD, fields x y z rgba label,\n"
    "camera optical frame; labels: 0 invalid, 1 table, 20, 30, ... objects) with exact ground truth.\n"
    "Options:\n"
    "  --seed N            world, camera and noise seed (0 .. 4294967295), required\n"
    "  --output FILE       PCD of the default (robot) view\n"
    "  --json FILE         ground truth JSON of the default view\n"
    "  --objects MIN:MAX   number of objects (default 3:7, at most 12)\n"
    "  --no-stacked        no box stands on another box\n"
    "  --no-touching       no objects in contact side by side\n"
    "  --no-noise          exact depth and color\n"
    "  --noise MODEL       depth noise: kinect (default), stereo or tof\n"
    "  --no-holes          no blobs of invalid pixels\n"
    "  --views K           also K views around the table (1 .. 64): P<k>.pcd and P<k>.json, k = 0..K-1\n"
    "  --output-prefix P   prefix of the view files (required with --views)\n"
    "  --time-render R     render the default view R more times and print the time per render\n"
    "  --help              this text\n";

struct Options
{
  bool have_seed = false;
  uint32_t seed = 0;
  std::string output, json, prefix;
  int min_objects = 3, max_objects = 7;
  bool stacked = true, touching = true, noise = true, holes = true;
  tabletop::scene::NoiseModel noise_model = tabletop::scene::NoiseModel::kinect;
  int views = 0;
  int time_render = 0;
};

bool parseUnsigned(const std::string& s, unsigned long long max, unsigned long long& out)
{
  if (s.empty() || s.size() > 20 || s.find_first_not_of("0123456789") != std::string::npos) return false;
  try
  {
    out = std::stoull(s);
  }
  catch (const std::exception&)
  {
    return false;
  }
  return out <= max;
}

/// Throws std::invalid_argument with a one-line message on bad arguments. Returns false for --help.
bool parseArgs(int argc, char** argv, Options& o)
{
  std::vector<std::string> args(argv + 1, argv + argc);
  for (size_t i = 0; i < args.size(); ++i)
  {
    const std::string& a = args[i];
    auto value = [&](const char* what) -> std::string
    {
      if (i + 1 >= args.size()) throw std::invalid_argument(a + " needs " + what);
      return args[++i];
    };
    unsigned long long n = 0;
    if (a == "--help" || a == "-h")
      return false;
    else if (a == "--seed")
    {
      const std::string v = value("a number");
      if (!parseUnsigned(v, std::numeric_limits<uint32_t>::max(), n))
        throw std::invalid_argument("--seed '" + v + "' is not an integer in [0, 4294967295]");
      o.seed = static_cast<uint32_t>(n);
      o.have_seed = true;
    }
    else if (a == "--output")
      o.output = value("a file name");
    else if (a == "--json")
      o.json = value("a file name");
    else if (a == "--output-prefix")
      o.prefix = value("a prefix");
    else if (a == "--objects")
    {
      const std::string v = value("MIN:MAX");
      const size_t colon = v.find(':');
      unsigned long long lo = 0, hi = 0;
      if (colon == std::string::npos || !parseUnsigned(v.substr(0, colon), 1000, lo) ||
          !parseUnsigned(v.substr(colon + 1), 1000, hi) || lo > hi ||
          hi > static_cast<unsigned long long>(tabletop::scene::kMaxObjects))
        throw std::invalid_argument("--objects '" + v + "' must be MIN:MAX with 0 <= MIN <= MAX <= " +
                                    std::to_string(tabletop::scene::kMaxObjects));
      o.min_objects = static_cast<int>(lo);
      o.max_objects = static_cast<int>(hi);
    }
    else if (a == "--no-stacked")
      o.stacked = false;
    else if (a == "--no-touching")
      o.touching = false;
    else if (a == "--no-noise")
      o.noise = false;
    else if (a == "--noise")
      o.noise_model = tabletop::scene::noiseModelFromName(value("kinect, stereo or tof"));
    else if (a == "--no-holes")
      o.holes = false;
    else if (a == "--views")
    {
      const std::string v = value("a number");
      if (!parseUnsigned(v, 64, n) || n < 1)
        throw std::invalid_argument("--views '" + v + "' must be an integer in [1, 64]");
      o.views = static_cast<int>(n);
    }
    else if (a == "--time-render")
    {
      const std::string v = value("a number");
      if (!parseUnsigned(v, 10000, n) || n < 1)
        throw std::invalid_argument("--time-render '" + v + "' must be an integer in [1, 10000]");
      o.time_render = static_cast<int>(n);
    }
    else
      throw std::invalid_argument("unknown argument '" + a + "' (see --help)");
  }
  if (!o.have_seed) throw std::invalid_argument("--seed is required (see --help)");
  if (o.views > 0 && o.prefix.empty()) throw std::invalid_argument("--views needs --output-prefix");
  if (o.views == 0 && !o.prefix.empty()) throw std::invalid_argument("--output-prefix needs --views");
  if (o.output.empty() && o.views == 0)
    throw std::invalid_argument("--output is required (or --views with --output-prefix)");
  if (!o.json.empty() && o.output.empty())
    throw std::invalid_argument("--json goes with --output (the views write their own JSON)");
  return true;
}

void printScene(const tabletop::scene::Scene& s)
{
  const auto& w = s.world;
  const Eigen::Vector3f n = s.table_plane_camera.head<3>();
  const double tilt = std::acos(std::clamp(-n.y(), -1.f, 1.f)) * 180.0 / M_PI;
  std::printf(
      "table: label 1, %.1f x %.1f cm, height %.1f cm, plane (%.4f %.4f %.4f %.4f), %.1f deg from camera -y, "
      "camera %.2f m above it, %d points\n",
      100.0 * w.table_size.x(), 100.0 * w.table_size.y(), 100.0 * w.table_height, n.x(), n.y(), n.z(),
      s.table_plane_camera[3], tilt, std::fabs(s.table_plane_camera[3]), s.table_points);
  for (size_t i = 0; i < w.objects.size(); ++i)
  {
    const auto& o = w.objects[i];
    std::string rel;
    if (o.stacked) rel += ", on " + std::to_string(o.supported_by);
    for (uint32_t t : o.touching_labels) rel += ", touches " + std::to_string(t);
    std::printf("object: label %u, %s, %.1f x %.1f x %.1f cm, color (%d %d %d), %d points%s\n", o.label,
                o.shape.c_str(), 100.0 * o.dimensions.x(), 100.0 * o.dimensions.y(), 100.0 * o.dimensions.z(), int(o.r),
                int(o.g), int(o.b), s.visible_points[i], rel.c_str());
  }
}

void writeOrThrow(const tabletop::scene::Scene& s, const std::string& pcd, const std::string& json)
{
  tabletop::scene::writeScenePcd(s, pcd);
  std::printf("wrote %s\n", pcd.c_str());
  if (!json.empty())
  {
    if (!tabletop::scene::writeGroundTruthJson(s, json)) throw std::runtime_error("cannot write " + json);
    std::printf("wrote %s\n", json.c_str());
  }
}

}  // namespace

int main(int argc, char** argv)
{
  Options opt;
  try
  {
    if (!parseArgs(argc, argv, opt))
    {
      std::cout << kUsage;
      return 0;
    }
  }
  catch (const std::invalid_argument& e)
  {
    std::cerr << "tabletop_make_scene: " << e.what() << "\n";
    return 2;
  }

  try
  {
    tabletop::scene::WorldSpec ws;
    ws.seed = opt.seed;
    ws.min_objects = opt.min_objects;
    ws.max_objects = opt.max_objects;
    ws.allow_stacked = opt.stacked;
    ws.allow_touching = opt.touching;
    const tabletop::scene::World world = tabletop::scene::generateWorld(ws);
    tabletop::scene::RenderSpec rs;
    rs.seed = opt.seed;
    rs.noise = opt.noise;
    rs.noise_model = opt.noise_model;
    rs.nan_holes = opt.holes;

    if (!opt.output.empty())
    {
      const tabletop::scene::Camera cam = tabletop::scene::defaultCamera(world, opt.seed);
      const tabletop::scene::Scene s = tabletop::scene::render(world, cam, rs);
      printScene(s);
      writeOrThrow(s, opt.output, opt.json);
      if (opt.time_render > 0)
      {
        double total = 0, best = std::numeric_limits<double>::max();
        for (int i = 0; i < opt.time_render; ++i)
        {
          const auto t0 = std::chrono::steady_clock::now();
          const tabletop::scene::Scene again = tabletop::scene::render(world, cam, rs);
          const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
          total += ms;
          best = std::min(best, ms);
          if (again.cloud.size() != s.cloud.size()) throw std::runtime_error("render changed size");
        }
        std::printf("render %dx%d: %.1f ms mean, %.1f ms best over %d runs\n", cam.width, cam.height,
                    total / opt.time_render, best, opt.time_render);
      }
    }
    if (opt.views > 0)
    {
      const auto cams = tabletop::scene::viewpointsAround(world, opt.views, opt.seed);
      for (size_t k = 0; k < cams.size(); ++k)
      {
        tabletop::scene::RenderSpec vs = rs;
        vs.seed = opt.seed + static_cast<uint32_t>(k) + 1;  // independent noise per view
        const tabletop::scene::Scene s = tabletop::scene::render(world, cams[k], vs);
        std::printf("view %zu:\n", k);
        printScene(s);
        writeOrThrow(s, opt.prefix + std::to_string(k) + ".pcd", opt.prefix + std::to_string(k) + ".json");
      }
    }
  }
  catch (const std::exception& e)
  {
    std::cerr << "tabletop_make_scene: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
