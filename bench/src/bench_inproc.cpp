/**
 * \file bench_inproc.cpp
 * \brief In-process benchmark of one system over a list of scenes:
 *   core: tabletop::TabletopPipeline (our core, single-threaded), labels at full resolution;
 *   pcl:  plain PCL with the same stages and parameters (VoxelGrid, PassThrough, NormalEstimationOMP
 *         with 1 thread, SACSegmentationFromNormals NORMAL_PARALLEL_PLANE, ProjectInliers,
 *         ConvexHull 2D, ExtractPolygonalPrismData, EuclideanClusterExtraction), labels back to
 *         full resolution by a kd-tree nearest-neighbour search per input point.
 *
 * Frames are fed at a fixed rate (a frame that is due while the previous one is still being
 * processed replaces any older waiting frame, as a subscriber with queue size 1; the replaced ones
 * count as dropped) or back to back (--rate 0). Latency = finish time - the frame's due time.
 * Per-frame records go to --frames-out (CSV); one summary line "key=value ..." to stdout.
 */
#include <pcl/common/io.h>
#include <pcl/features/normal_3d_omp.h>
#include <pcl/filters/passthrough.h>
#include <pcl/filters/project_inliers.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/search/kdtree.h>
#include <pcl/segmentation/extract_clusters.h>
#include <pcl/segmentation/extract_polygonal_prism_data.h>
#include <pcl/segmentation/sac_segmentation.h>
#include <pcl/surface/convex_hull.h>
#include <tabletop_segmentation/params.h>
#include <tabletop_segmentation/pipeline.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "bench_common.h"
#include "tools/cloud_io.h"

namespace
{

using PointT = pcl::PointXYZRGB;
using Cloud = pcl::PointCloud<PointT>;

const char* kUsage =
    "Usage: tabletop_bench_inproc --system core|pcl --scenes LIST [options]\n"
    "  --system S        core (TabletopPipeline) or pcl (plain PCL chain)\n"
    "  --scenes LIST     text file, one .pcd/.ply path per line\n"
    "  --config YAML     parameters (config/tabletop.yaml layout); default: the core's defaults\n"
    "  --frames N        measured frames (default 300)\n"
    "  --warmup N        unmeasured frames first (default 10)\n"
    "  --rate HZ         fixed input rate; 0 = back to back (default 0)\n"
    "  --frames-out CSV  per-frame records: frame,scene,latency_ms,objects,sent_s\n"
    "  --rss-out CSV     (soak) RSS samples: frame,vmrss_kb, every --rss-every frames (default 100)\n"
    "  --max-scenes N    load at most N scenes\n";

/// Per-stage wall time accumulator, milliseconds.
struct StageTimes
{
  std::vector<std::string> order;
  std::map<std::string, double> total_ms;
  int frames = 0;
  void add(const std::string& name, double ms)
  {
    if (!total_ms.count(name)) order.push_back(name);
    total_ms[name] += ms;
  }
};

class Lap
{
public:
  explicit Lap(StageTimes& t) : t_(t), last_(tabletop::bench::monotonicSeconds()) {}
  void operator()(const char* name)
  {
    const double now = tabletop::bench::monotonicSeconds();
    t_.add(name, (now - last_) * 1e3);
    last_ = now;
  }

private:
  StageTimes& t_;
  double last_;
};

/// The plain-PCL chain, configured once from PipelineParams, run per frame.
class PlainPcl
{
public:
  explicit PlainPcl(const tabletop::PipelineParams& p) : p_(p) {}

  /// Returns the number of objects; labels: one per input point (0 = none).
  int process(const Cloud::ConstPtr& input, const Eigen::Vector3f& axis, std::vector<uint32_t>& labels,
              StageTimes& times) const
  {
    Lap lap(times);
    labels.assign(input->size(), 0u);
    Cloud::Ptr down(new Cloud), cropped(new Cloud);
    pcl::VoxelGrid<PointT> vg;
    vg.setInputCloud(input);
    vg.setLeafSize(static_cast<float>(p_.voxel_grid.leaf_x), static_cast<float>(p_.voxel_grid.leaf_y),
                   static_cast<float>(p_.voxel_grid.leaf_z));
    vg.setMinimumPointsNumberPerVoxel(static_cast<unsigned int>(p_.voxel_grid.min_points_per_voxel));
    vg.filter(*down);
    lap("voxel_grid");

    pcl::PassThrough<PointT> pass;
    pass.setInputCloud(down);
    pass.setFilterFieldName("z");
    pass.setFilterLimits(static_cast<float>(p_.crop.min_z), static_cast<float>(p_.crop.max_z));
    pass.filter(*cropped);
    lap("crop");
    if (cropped->size() < 3) return 0;

    pcl::search::KdTree<PointT>::Ptr tree(new pcl::search::KdTree<PointT>);
    pcl::PointCloud<pcl::Normal>::Ptr normals(new pcl::PointCloud<pcl::Normal>);
    pcl::NormalEstimationOMP<PointT, pcl::Normal> ne(1);
    ne.setInputCloud(cropped);
    ne.setSearchMethod(tree);
    ne.setRadiusSearch(p_.normals.radius);
    ne.setViewPoint(input->sensor_origin_[0], input->sensor_origin_[1], input->sensor_origin_[2]);
    ne.compute(*normals);
    lap("normals");

    pcl::SACSegmentationFromNormals<PointT, pcl::Normal> seg;
    seg.setModelType(pcl::SACMODEL_NORMAL_PARALLEL_PLANE);
    seg.setMethodType(pcl::SAC_RANSAC);
    seg.setAxis(axis);
    seg.setEpsAngle(p_.plane.angle_tolerance_deg * M_PI / 180.0);
    seg.setDistanceThreshold(p_.plane.distance_threshold);
    seg.setNormalDistanceWeight(p_.plane.normal_distance_weight);
    seg.setMaxIterations(p_.plane.max_iterations);
    seg.setProbability(p_.plane.probability);
    seg.setOptimizeCoefficients(true);
    seg.setInputCloud(cropped);
    seg.setInputNormals(normals);
    pcl::PointIndices::Ptr inliers(new pcl::PointIndices);
    pcl::ModelCoefficients::Ptr coefficients(new pcl::ModelCoefficients);
    seg.segment(*inliers, *coefficients);
    lap("plane");
    if (static_cast<int>(inliers->indices.size()) < p_.plane.min_inliers || coefficients->values.size() != 4) return 0;

    Cloud::Ptr projected(new Cloud), hull_points(new Cloud);
    pcl::ProjectInliers<PointT> proj;
    proj.setModelType(pcl::SACMODEL_PLANE);
    proj.setInputCloud(cropped);
    proj.setIndices(inliers);
    proj.setModelCoefficients(coefficients);
    proj.filter(*projected);
    pcl::ConvexHull<PointT> hull;
    hull.setInputCloud(projected);
    hull.setDimension(2);
    hull.reconstruct(*hull_points);
    lap("hull");
    if (hull_points->size() < 3) return 0;

    pcl::PointIndices::Ptr above(new pcl::PointIndices);
    pcl::ExtractPolygonalPrismData<PointT> prism;
    prism.setInputCloud(cropped);
    prism.setInputPlanarHull(hull_points);
    prism.setHeightLimits(p_.prism.height_min, p_.prism.height_max);
    prism.segment(*above);
    lap("prism");
    if (above->indices.empty()) return 0;

    std::vector<pcl::PointIndices> clusters;
    pcl::search::KdTree<PointT>::Ptr cluster_tree(new pcl::search::KdTree<PointT>);
    pcl::EuclideanClusterExtraction<PointT> ec;
    ec.setClusterTolerance(p_.clusters.tolerance);
    ec.setMinClusterSize(p_.clusters.min_cluster_size);
    ec.setMaxClusterSize(p_.clusters.max_cluster_size);
    ec.setSearchMethod(cluster_tree);
    ec.setInputCloud(cropped);
    ec.setIndices(above);
    ec.extract(clusters);
    lap("clusters");

    // Labels at full resolution: the label of the nearest downsampled point, for points not
    // lower than half the prism's minimum height above the table (as the core does).
    std::vector<uint32_t> voxel_labels(cropped->size(), 0u);
    for (std::size_t k = 0; k < clusters.size(); ++k)
      for (int i : clusters[k].indices) voxel_labels[static_cast<std::size_t>(i)] = static_cast<uint32_t>(k + 1);
    Eigen::Vector4f plane(coefficients->values[0], coefficients->values[1], coefficients->values[2],
                          coefficients->values[3]);
    // orient the plane normal towards the viewpoint (objects are on the camera's side)
    const Eigen::Vector4f vp(input->sensor_origin_[0], input->sensor_origin_[1], input->sensor_origin_[2], 1.f);
    if (plane.dot(vp) < 0) plane = -plane;
    const float min_height = static_cast<float>(0.5 * p_.prism.height_min);
    pcl::KdTreeFLANN<PointT> kd;
    kd.setInputCloud(cropped);
    std::vector<int> nn(1);
    std::vector<float> d2(1);
    for (std::size_t i = 0; i < input->size(); ++i)
    {
      const PointT& q = (*input)[i];
      if (!std::isfinite(q.x) || !std::isfinite(q.y) || !std::isfinite(q.z)) continue;
      if (plane.dot(Eigen::Vector4f(q.x, q.y, q.z, 1.f)) < min_height) continue;
      if (kd.nearestKSearch(q, 1, nn, d2) == 1) labels[i] = voxel_labels[static_cast<std::size_t>(nn[0])];
    }
    lap("labels");
    return static_cast<int>(clusters.size());
  }

private:
  tabletop::PipelineParams p_;
};

struct Options
{
  std::string system, scenes, config, frames_out, rss_out;
  int frames = 300, warmup = 10, rss_every = 100, max_scenes = 0;
  double rate = 0.0;
};

Options parse(int argc, char** argv)
{
  Options o;
  for (int i = 1; i < argc; ++i)
  {
    const std::string a = argv[i];
    auto next = [&]() -> std::string
    {
      if (i + 1 >= argc) throw std::invalid_argument(a + " needs a value");
      return argv[++i];
    };
    if (a == "--system")
      o.system = next();
    else if (a == "--scenes")
      o.scenes = next();
    else if (a == "--config")
      o.config = next();
    else if (a == "--frames")
      o.frames = std::stoi(next());
    else if (a == "--warmup")
      o.warmup = std::stoi(next());
    else if (a == "--rate")
      o.rate = std::stod(next());
    else if (a == "--frames-out")
      o.frames_out = next();
    else if (a == "--rss-out")
      o.rss_out = next();
    else if (a == "--rss-every")
      o.rss_every = std::stoi(next());
    else if (a == "--max-scenes")
      o.max_scenes = std::stoi(next());
    else if (a == "--help" || a == "-h")
    {
      std::cout << kUsage;
      std::exit(0);
    }
    else
      throw std::invalid_argument("unknown argument " + a);
  }
  if (o.system != "core" && o.system != "pcl") throw std::invalid_argument("--system must be core or pcl");
  if (o.scenes.empty()) throw std::invalid_argument("--scenes is required");
  if (o.frames < 1 || o.warmup < 0 || o.rate < 0 || o.rss_every < 1) throw std::invalid_argument("bad numbers");
  return o;
}

}  // namespace

int main(int argc, char** argv)
{
  Options o;
  try
  {
    o = parse(argc, argv);
  }
  catch (const std::exception& e)
  {
    std::cerr << "tabletop_bench_inproc: " << e.what() << "\n" << kUsage;
    return 2;
  }
  namespace tb = tabletop::bench;
  try
  {
    const tabletop::PipelineParams params =
        o.config.empty() ? tabletop::PipelineParams() : tabletop::loadParamsYaml(o.config);
    tabletop::PipelineParams core_params = params;
    core_params.normals.num_threads = 1;  // single-threaded by definition of this bench
    core_params.voxel_grid.num_threads = 1;
    const tabletop::TabletopPipeline pipeline(core_params);
    const PlainPcl plain(params);

    // Load the scenes as XYZRGB; the up axis for plain PCL's SACSegmentationFromNormals is the
    // one our core estimates for the scene (untimed, once per scene), so both see the mOSD tilt.
    std::vector<Cloud::ConstPtr> scenes;
    std::vector<Eigen::Vector3f> axes;
    for (const std::string& path : tb::readLines(o.scenes))
    {
      if (o.max_scenes > 0 && static_cast<int>(scenes.size()) >= o.max_scenes) break;
      const tabletop::LoadedCloud c = tabletop::loadCloud(path);
      Cloud::Ptr cloud(new Cloud);
      tabletop::withTypedCloud(c,
                               [&](const auto& typed)
                               {
                                 pcl::copyPointCloud(typed, *cloud);
                                 return 0;
                               });
      Eigen::Vector3f axis(static_cast<float>(params.plane.axis_x), static_cast<float>(params.plane.axis_y),
                           static_cast<float>(params.plane.axis_z));
      if (o.system == "pcl")
      {
        tabletop::PipelineResult<PointT> r;
        pipeline.process(*cloud, r);
        if (r.plane.axis_used.norm() > 0.5f) axis = r.plane.axis_used.normalized();
      }
      axes.push_back(axis);
      scenes.push_back(cloud);
    }
    if (scenes.empty()) throw std::runtime_error("no scenes in " + o.scenes);

    StageTimes times;
    std::vector<uint32_t> labels;
    tabletop::PipelineResult<PointT> result;
    auto run = [&](int scene) -> int
    {
      if (o.system == "core")
      {
        pipeline.process(*scenes[scene], result);
        for (const tabletop::StageTiming& t : result.timings) times.add(t.name, t.ms);
        return static_cast<int>(result.objects.size());
      }
      return plain.process(scenes[scene], axes[scene], labels, times);
    };

    for (int i = 0; i < o.warmup; ++i) run(i % static_cast<int>(scenes.size()));
    times = StageTimes();

    std::vector<tb::FrameRecord> records;
    records.reserve(static_cast<std::size_t>(o.frames));
    std::vector<std::pair<int, long>> rss;
    const long rss_start = tb::processStatusKb(0, "VmRSS");
    const double cpu0 = tb::processCpuSeconds(0);
    const double t0 = tb::monotonicSeconds() + 0.01;
    int dropped = 0;
    long next = 0;  // index of the next input frame
    while (next < o.frames)
    {
      double due = t0;
      if (o.rate > 0)
      {
        due = t0 + static_cast<double>(next) / o.rate;
        double now = tb::monotonicSeconds();
        if (now < due)
        {
          std::this_thread::sleep_for(std::chrono::duration<double>(due - now));
          now = tb::monotonicSeconds();
        }
        // every frame that has become due since is waiting; a queue of 1 keeps the newest
        const long newest = std::min<long>(o.frames - 1, static_cast<long>(std::floor((now - t0) * o.rate)));
        if (newest > next)
        {
          dropped += static_cast<int>(newest - next);
          next = newest;
          due = t0 + static_cast<double>(next) / o.rate;
        }
      }
      else
        due = tb::monotonicSeconds();
      const int scene = static_cast<int>(next % static_cast<long>(scenes.size()));
      const int objects = run(scene);
      const double done = tb::monotonicSeconds();
      records.push_back({static_cast<int>(next), scene, (done - due) * 1e3, objects, due});
      ++times.frames;
      ++next;
      if (!o.rss_out.empty() && records.size() % static_cast<std::size_t>(o.rss_every) == 0)
        rss.emplace_back(static_cast<int>(records.size()), tb::processStatusKb(0, "VmRSS"));
    }
    const double wall = tb::monotonicSeconds() - t0;
    const double cpu = tb::processCpuSeconds(0) - cpu0;

    if (!o.frames_out.empty() && !tb::writeFrames(o.frames_out, records))
      throw std::runtime_error("cannot write " + o.frames_out);
    if (!o.rss_out.empty())
    {
      std::FILE* f = std::fopen(o.rss_out.c_str(), "w");
      if (!f) throw std::runtime_error("cannot write " + o.rss_out);
      std::fprintf(f, "frame,vmrss_kb\n");
      for (const auto& s : rss) std::fprintf(f, "%d,%ld\n", s.first, s.second);
      std::fclose(f);
    }
    std::printf(
        "system=%s frames=%zu dropped=%d wall_s=%.4f cpu_s=%.4f vmhwm_kb=%ld rss_start_kb=%ld rss_end_kb=%ld "
        "scenes=%zu",
        o.system.c_str(), records.size(), dropped, wall, cpu, tb::processStatusKb(0, "VmHWM"), rss_start,
        tb::processStatusKb(0, "VmRSS"), scenes.size());
    for (const std::string& name : times.order)
      std::printf(" stage_%s_ms=%.3f", name.c_str(), times.total_ms[name] / std::max(1, times.frames));
    std::printf("\n");
    return 0;
  }
  catch (const std::exception& e)
  {
    std::cerr << "tabletop_bench_inproc: " << e.what() << "\n";
    return 1;
  }
}
