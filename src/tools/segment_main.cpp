// tabletop_segment: runs the tabletop pipeline on .pcd / .ply files and writes per-point labels.
#include <sys/stat.h>
#include <tabletop_segmentation/mesh.h>
#include <tabletop_segmentation/params.h>
#include <tabletop_segmentation/pipeline.h>
#include <tabletop_segmentation/primitives.h>
#include <tabletop_segmentation/tracker.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "tools/cloud_io.h"
#include "tools/eval.h"
#include "tools/pipeline_options.h"

namespace
{

namespace fs = std::filesystem;

const char* const kTool = "tabletop_segment";

void usage(std::ostream& os)
{
  os << "usage: " << kTool
     << " --input SCENE.pcd|.ply [--input ...] [--output LABELS.pcd|.ply] [--objects OBJECTS.json]\n"
        "       [--meshes DIR] [--quiet] [--pipeline FILE.yaml | --steps A,B,C] [--config FILE.yaml]\n"
        "       [--set STEP.PARAM=VALUE ...]\n"
        "  Finds the table and the objects on it. Inputs may also be given without --input, and may be\n"
        "  directories (their .pcd and .ply files). With one input file, --output and --objects are files;\n"
        "  with several inputs or a directory they are directories (created if missing) that receive\n"
        "  <name>_labels.pcd and <name>_objects.json per input.\n"
        "  The label cloud has fields x y z label (uint32: 0 = not an object, 1..N = objects) and the\n"
        "  input's width, height and point order; binary PLY when --output ends in .ply, PCD otherwise.\n"
        "  Without --output nothing is written. --objects JSON holds per object its box, its fitted\n"
        "  primitive (box or cylinder, with residuals), its id (stable over the inputs, in order) and the\n"
        "  surface it stands on (0 = the table; plane.max_surfaces > 1 finds others) with that plane.\n"
        "  --meshes DIR writes one PLY mesh per object: DIR/<name>_object_<label>.ply.\n"
        "  --list-steps prints the step types and their parameters (doc/pipelines.md's reference).\n"
        "  The pipeline:\n"
     << tabletop::PipelineOptions::help()
     << "  Exit: 0 ok, 1 an input could not be processed (nothing written for it), 2 usage or config error.\n";
}

struct Options
{
  std::vector<std::string> inputs;
  std::string output, objects, meshes;
  tabletop::PipelineOptions pipeline;
  bool quiet = false;
};

/// Formats a number for JSON (null for NaN / inf).
std::string num(double v, int precision = 6)
{
  if (!std::isfinite(v)) return "null";
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*g", precision, v);
  return buf;
}

std::string vec3(const Eigen::Vector3f& v, int precision = 6)
{
  return "[" + num(v.x(), precision) + ", " + num(v.y(), precision) + ", " + num(v.z(), precision) + "]";
}

/// `surfaces`: the plane (a b c d) of every surface, the table first (max_surfaces).
std::string objectsJson(const std::vector<tabletop::ObjectInfo>& objects, const std::vector<tabletop::Primitive>& prims,
                        const std::vector<tabletop::TrackedId>& ids, const std::vector<Eigen::Vector4f>& surfaces)
{
  std::ostringstream os;
  os << "[";
  for (std::size_t i = 0; i < objects.size(); ++i)
  {
    const auto& o = objects[i];
    const Eigen::Vector3f pos = o.box_pose.translation();
    const Eigen::Quaternionf q(o.box_pose.rotation());
    os << (i ? ",\n " : "\n ") << "{\"label\": " << o.label << ", \"point_count\": " << o.point_count
       << ", \"centroid\": " << vec3(o.centroid) << ",\n  \"box\": {\"position\": " << vec3(pos)
       << ", \"orientation\": [" << num(q.x()) << ", " << num(q.y()) << ", " << num(q.z()) << ", " << num(q.w())
       << "], \"dimensions\": " << vec3(o.box_dimensions)
       << "},\n  \"aabb_table_frame\": {\"min\": " << vec3(o.aabb_min) << ", \"max\": " << vec3(o.aabb_max)
       << "},\n  \"color\": ";
    if (o.has_color)
      os << "[" << int(o.r) << ", " << int(o.g) << ", " << int(o.b) << "]";
    else
      os << "null";
    if (o.has_intensity) os << ", \"intensity\": " << num(o.intensity);
    os << ",\n  \"surface\": " << o.surface;
    if (o.surface < surfaces.size())
    {
      const Eigen::Vector4f& c = surfaces[o.surface];
      os << ", \"surface_plane\": [" << num(c[0]) << ", " << num(c[1]) << ", " << num(c[2]) << ", " << num(c[3]) << "]";
    }
    if (i < ids.size()) os << ",\n  \"id\": " << ids[i].id << ", \"age\": " << ids[i].age;
    if (i < prims.size())
    {
      const auto& p = prims[i];
      const Eigen::Quaternionf pq(p.pose.rotation());
      os << ",\n  \"primitive\": {\"type\": \"" << p.typeName() << "\", \"position\": " << vec3(p.pose.translation())
         << ", \"orientation\": [" << num(pq.x()) << ", " << num(pq.y()) << ", " << num(pq.z()) << ", " << num(pq.w())
         << "], \"dimensions\": " << vec3(p.dimensions) << ", \"residual\": " << num(p.residual)
         << ", \"box_residual\": " << num(p.box_residual) << ", \"cylinder_residual\": " << num(p.cylinder_residual)
         << "}";
    }
    os << "}";
  }
  os << (objects.empty() ? "]\n" : "\n]\n");
  return os.str();
}

/// Wall time of the outputs computed after the pipeline, milliseconds (negative: not computed).
struct ExtraTimings
{
  double primitives = -1, ids = -1, meshes = -1;
};

template <typename PointT>
void printResult(const std::string& name, const tabletop::LoadedCloud& cloud, const tabletop::PipelineResult<PointT>& r,
                 const std::vector<tabletop::Primitive>& prims, const ExtraTimings& extra)
{
  std::printf("%s: %zu points (%ux%u, %s), status: %s\n", name.c_str(), cloud.size(), cloud.width, cloud.height,
              tabletop::toString(cloud.layout).c_str(), r.status.c_str());
  if (!cloud.warning.empty()) std::printf("  warning: %s\n", cloud.warning.c_str());
  const auto& p = r.plane;
  if (p.found)
  {
    std::printf(
        "table: plane %.4f %.4f %.4f %.4f (a b c d, m), axis (%.3f, %.3f, %.3f) %s, "
        "size %.2f x %.2f m, %zu inliers (of %zu downsampled points)\n",
        p.coefficients[0], p.coefficients[1], p.coefficients[2], p.coefficients[3], p.axis_used.x(), p.axis_used.y(),
        p.axis_used.z(), p.axis_source.c_str(), r.hull.size.x(), r.hull.size.y(), p.inliers.size(), r.normals->size());
  }
  else
  {
    std::printf("table: none (%s)\n", p.reason.empty() ? r.status.c_str() : p.reason.c_str());
  }
  for (std::size_t k = 0; k < r.more_planes.size(); ++k)
  {
    const auto& c = r.more_planes[k].coefficients;
    const Eigen::Vector2f size = k < r.more_hulls.size() ? r.more_hulls[k].size : Eigen::Vector2f::Zero();
    std::printf("surface %zu: plane %.4f %.4f %.4f %.4f (a b c d, m), size %.2f x %.2f m, %zu inliers\n", k + 1, c[0],
                c[1], c[2], c[3], size.x(), size.y(), r.more_planes[k].inliers.size());
  }
  for (const auto& o : r.objects)
  {
    std::printf("object %u: %zu points, centroid (%.3f, %.3f, %.3f) m, box %.1f x %.1f x %.1f cm", o.label,
                o.point_count, o.centroid.x(), o.centroid.y(), o.centroid.z(), 100.0 * o.box_dimensions.x(),
                100.0 * o.box_dimensions.y(), 100.0 * o.box_dimensions.z());
    if (!r.more_planes.empty()) std::printf(", on surface %u", o.surface);
    if (o.has_color) std::printf(", color (%d, %d, %d)", o.r, o.g, o.b);
    if (o.has_intensity) std::printf(", intensity %.3f", o.intensity);
    const std::size_t k = static_cast<std::size_t>(&o - r.objects.data());
    if (k < prims.size())
      std::printf(", %s %.1f x %.1f x %.1f cm (residual %.1f mm)", prims[k].typeName(), 100.0 * prims[k].dimensions.x(),
                  100.0 * prims[k].dimensions.y(), 100.0 * prims[k].dimensions.z(), 1000.0 * prims[k].residual);
    std::printf("\n");
  }
  std::printf("timing:");
  for (const auto& t : r.timings) std::printf(" %s %.1f", t.name.c_str(), t.ms);
  std::printf(" total %.1f ms", r.total_ms);
  if (extra.primitives >= 0) std::printf("; after it: primitives %.2f", extra.primitives);
  if (extra.ids >= 0) std::printf(" ids %.3f", extra.ids);
  if (extra.meshes >= 0) std::printf(" meshes %.2f", extra.meshes);
  std::printf("%s\n", extra.primitives >= 0 || extra.ids >= 0 || extra.meshes >= 0 ? " ms" : "");
}

bool isDirectory(const std::string& p)
{
  std::error_code ec;
  return fs::is_directory(p, ec);
}

/// .pcd and .ply files of a directory, natural order.
std::vector<std::string> cloudFilesIn(const std::string& dir)
{
  std::vector<std::string> names;
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec))
  {
    std::string ext = it->path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    if ((ext == ".pcd" || ext == ".ply") && it->is_regular_file(ec)) names.push_back(it->path().filename().string());
  }
  std::sort(names.begin(), names.end(), tabletop::naturalLess);
  std::vector<std::string> out;
  for (const auto& n : names) out.push_back((fs::path(dir) / n).string());
  return out;
}

bool sameFile(const std::string& a, const std::string& b)
{
  std::error_code ec;
  return fs::exists(a, ec) && fs::exists(b, ec) && fs::equivalent(a, b, ec);
}

double msSince(std::chrono::steady_clock::time_point t0)
{
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

/// Processes one file; returns the number of objects, or -1 after printing the error. The
/// tracker gives the objects ids over the inputs, in the order they are processed.
int processOne(const tabletop::TabletopPipeline& pipeline, tabletop::ObjectTracker& tracker, const std::string& input,
               const std::string& labels_out, const std::string& objects_out, const std::string& meshes_dir,
               bool verbose, double* total_ms)
{
  try
  {
    if (!labels_out.empty() && sameFile(input, labels_out))
      throw tabletop::CloudIoError("--output would overwrite the input");
    const tabletop::LoadedCloud cloud = tabletop::loadCloud(input);
    int n = 0;
    tabletop::withTypedCloud(
        cloud,
        [&](const auto& typed)
        {
          using PointT = typename std::decay_t<decltype(typed)>::PointType;
          tabletop::PipelineResult<PointT> r;
          pipeline.process(typed, r);
          // The list's primitives, track and mesh steps give theirs (timed with the
          // steps); without such a step, primitives and ids are computed when printed
          // or written, meshes only for --meshes.
          const unsigned provided = pipeline.steps().provides();
          ExtraTimings extra;
          std::vector<tabletop::Primitive> prims = std::move(r.primitives);
          std::vector<tabletop::TrackedId> ids = std::move(r.ids);
          if ((verbose || !objects_out.empty()) && !(provided & tabletop::kPrimitives))
          {
            const auto t0 = std::chrono::steady_clock::now();
            prims = tabletop::fitPrimitives(typed, r.objects);
            extra.primitives = msSince(t0);
          }
          if ((verbose || !objects_out.empty()) && !(provided & tabletop::kIds))
          {
            const auto t0 = std::chrono::steady_clock::now();
            ids = tracker.update(r.objects);
            extra.ids = msSince(t0);
          }
          std::vector<tabletop::TriangleMesh> meshes;
          if (!meshes_dir.empty())
          {
            if (provided & tabletop::kMeshes)
              meshes = std::move(r.meshes);
            else
            {
              const auto t0 = std::chrono::steady_clock::now();
              meshes = tabletop::objectMeshes(typed, r.objects);
              extra.meshes = msSince(t0);
            }
          }
          if (verbose) printResult(fs::path(input).filename().string(), cloud, r, prims, extra);
          if (r.labels.size() != cloud.size())
            throw tabletop::CloudIoError("internal: pipeline returned " + std::to_string(r.labels.size()) +
                                         " labels for " + std::to_string(cloud.size()) + " points");
          if (!labels_out.empty())
          {
            tabletop::writeLabelCloudAtomic(labels_out, tabletop::makeLabelCloud(typed, r.labels));
            if (verbose) std::printf("wrote %s\n", labels_out.c_str());
          }
          if (!objects_out.empty())
          {
            std::vector<Eigen::Vector4f> surfaces{r.plane.coefficients};
            for (const auto& p : r.more_planes) surfaces.push_back(p.coefficients);
            tabletop::writeTextAtomic(objects_out, objectsJson(r.objects, prims, ids, surfaces));
            if (verbose) std::printf("wrote %s\n", objects_out.c_str());
          }
          const std::string stem = fs::path(input).stem().string();
          for (std::size_t k = 0; k < meshes.size(); ++k)
          {
            const std::string path =
                (fs::path(meshes_dir) / (stem + "_object_" + std::to_string(r.objects[k].label) + ".ply")).string();
            tabletop::writeMeshPlyAtomic(path, meshes[k]);
            if (verbose)
              std::printf("wrote %s (%zu vertices, %zu triangles)\n", path.c_str(), meshes[k].vertices.size(),
                          meshes[k].triangles.size());
          }
          n = static_cast<int>(r.objects.size());
          if (total_ms) *total_ms = r.total_ms;
        });
    return n;
  }
  catch (const std::exception& e)
  {
    std::fflush(stdout);
    std::cerr << kTool << ": " << input << ": " << e.what() << std::endl;
    return -1;
  }
}

bool ensureDirectory(const std::string& dir, const char* what)
{
  std::error_code ec;
  if (fs::is_directory(dir, ec)) return true;
  if (fs::exists(dir, ec))
  {
    std::cerr << kTool << ": " << dir << ": " << what << " must be a directory with several inputs" << std::endl;
    return false;
  }
  if (!fs::create_directories(dir, ec))
  {
    std::cerr << kTool << ": " << dir << ": cannot create directory: " << ec.message() << std::endl;
    return false;
  }
  return true;
}

}  // namespace

int main(int argc, char** argv)
{
  tabletop::keepLargeBuffersMapped();
  Options opt;
  for (int i = 1; i < argc; ++i)
  {
    const std::string a = argv[i];
    auto value = [&](const char* name) -> std::string
    {
      if (i + 1 >= argc)
      {
        std::cerr << kTool << ": " << name << " needs a value" << std::endl;
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "-h" || a == "--help")
    {
      usage(std::cout);
      return 0;
    }
    else if (a == "--list-steps")
    {
      std::cout << tabletop::stepReferenceMarkdown();
      return 0;
    }
    else if (a == "--input" || a == "-i")
      opt.inputs.push_back(value("--input"));
    else if (a == "--output" || a == "-o")
      opt.output = value("--output");
    else if (a == "--objects")
      opt.objects = value("--objects");
    else if (a == "--meshes")
      opt.meshes = value("--meshes");
    else if (a == "--quiet" || a == "-q")
      opt.quiet = true;
    else if (a.size() > 1 && a[0] == '-')
    {
      bool taken = false;
      try
      {
        taken = opt.pipeline.take(argc, argv, i);
      }
      catch (const std::exception& e)
      {
        std::cerr << kTool << ": " << e.what() << std::endl;
        return 2;
      }
      if (taken) continue;
      std::cerr << kTool << ": unknown option " << a << " (see --help)" << std::endl;
      return 2;
    }
    else
      opt.inputs.push_back(a);
  }
  if (opt.inputs.empty())
  {
    std::cerr << kTool << ": no input (see --help)" << std::endl;
    return 2;
  }

  std::unique_ptr<tabletop::TabletopPipeline> pipeline;
  try
  {
    pipeline = std::make_unique<tabletop::TabletopPipeline>(opt.pipeline.build());
  }
  catch (const std::exception& e)
  {
    std::cerr << kTool << ": " << e.what() << std::endl;
    return 2;
  }
  if (!opt.quiet)
  {
    std::printf("pipeline: %s\n", pipeline->steps().describe().c_str());
    for (const auto& note : pipeline->steps().notes()) std::printf("  note: %s\n", note.c_str());
  }

  if (!opt.meshes.empty() && !ensureDirectory(opt.meshes, "--meshes")) return 2;
  tabletop::ObjectTracker tracker;

  // Expand directories.
  bool multi = opt.inputs.size() > 1;
  std::vector<std::string> files;
  for (const auto& in : opt.inputs)
  {
    if (isDirectory(in))
    {
      multi = true;
      const auto listed = cloudFilesIn(in);
      if (listed.empty()) std::cerr << kTool << ": " << in << ": no .pcd or .ply files" << std::endl;
      files.insert(files.end(), listed.begin(), listed.end());
    }
    else
      files.push_back(in);
  }
  if (files.empty()) return 1;

  if (!multi)
  {
    // An existing directory as --output / --objects receives <name>_labels.pcd / <name>_objects.json.
    const std::string stem = fs::path(files[0]).stem().string();
    const std::string labels_out =
        isDirectory(opt.output) ? (fs::path(opt.output) / (stem + "_labels.pcd")).string() : opt.output;
    const std::string objects_out =
        isDirectory(opt.objects) ? (fs::path(opt.objects) / (stem + "_objects.json")).string() : opt.objects;
    const int n = processOne(*pipeline, tracker, files[0], labels_out, objects_out, opt.meshes, !opt.quiet, nullptr);
    return n < 0 ? 1 : 0;
  }

  // Several inputs: outputs are directories, one file per input.
  if (!opt.output.empty() && !ensureDirectory(opt.output, "--output")) return 2;
  if (!opt.objects.empty() && !ensureDirectory(opt.objects, "--objects")) return 2;
  std::set<std::string> stems;
  for (const auto& f : files)
  {
    if (!stems.insert(fs::path(f).stem().string()).second)
    {
      std::cerr << kTool << ": " << f << ": two inputs named " << fs::path(f).stem().string()
                << " would write the same output" << std::endl;
      return 2;
    }
  }
  int failed = 0;
  for (std::size_t i = 0; i < files.size(); ++i)
  {
    const std::string stem = fs::path(files[i]).stem().string();
    const std::string labels_out = opt.output.empty() ? "" : (fs::path(opt.output) / (stem + "_labels.pcd")).string();
    const std::string objects_out =
        opt.objects.empty() ? "" : (fs::path(opt.objects) / (stem + "_objects.json")).string();
    double ms = 0.0;
    const int n = processOne(*pipeline, tracker, files[i], labels_out, objects_out, opt.meshes, false, &ms);
    if (n < 0)
    {
      ++failed;
      continue;
    }
    if (!opt.quiet)
      std::printf("[%zu/%zu] %s: %d objects, %.0f ms\n", i + 1, files.size(), fs::path(files[i]).filename().c_str(), n,
                  ms);
    std::fflush(stdout);
  }
  if (!opt.quiet && !opt.output.empty())
    std::printf("wrote %zu label files to %s\n", files.size() - failed, opt.output.c_str());
  if (failed) std::cerr << kTool << ": " << failed << " of " << files.size() << " inputs failed" << std::endl;
  return failed ? 1 : 0;
}
