// tabletop_extras_cost: what the outputs computed after the pipeline cost per frame (primitives,
// ids, meshes), on every .pcd/.ply of a directory. Each is run `--repeat` times per scene and the
// fastest run kept (the others were preempted or cold), then the median over the scenes is printed
// next to the pipeline's own (same rule). Then the same as steps of a list: the default list and the
// default list + primitives, track, mesh, run alternately on each scene (the machine's load changes
// both alike), each step's own timing kept. ROS-free.
#include <tabletop_segmentation/mesh.h>
#include <tabletop_segmentation/pipeline.h>
#include <tabletop_segmentation/primitives.h>
#include <tabletop_segmentation/tracker.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

#include "tools/cloud_io.h"
#include "tools/eval.h"

namespace
{
template <class F>
double fastestMs(int repeat, F&& f)
{
  double best = std::numeric_limits<double>::max();
  for (int r = 0; r < repeat; ++r)
  {
    const auto t0 = std::chrono::steady_clock::now();
    f();
    best = std::min(best, std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  return best;
}

double median(std::vector<double> v)
{
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}
}  // namespace

int main(int argc, char** argv)
{
  if (argc < 2 || std::string(argv[1]) == "--help")
  {
    std::printf("usage: tabletop_extras_cost DIR [--repeat N] [--limit N]\n");
    return argc < 2 ? 2 : 0;
  }
  tabletop::keepLargeBuffersMapped();
  int repeat = 5, limit = 1000;
  for (int i = 2; i + 1 < argc; i += 2)
  {
    const std::string a = argv[i];
    if (a == "--repeat")
      repeat = std::max(1, std::atoi(argv[i + 1]));
    else if (a == "--limit")
      limit = std::max(1, std::atoi(argv[i + 1]));
  }
  std::vector<std::string> files;
  for (const auto& e : std::filesystem::directory_iterator(argv[1]))
    if (e.path().extension() == ".pcd" || e.path().extension() == ".ply") files.push_back(e.path().string());
  std::sort(files.begin(), files.end(), tabletop::naturalLess);
  if (files.size() > std::size_t(limit)) files.resize(limit);
  const tabletop::TabletopPipeline pipeline;
  std::vector<double> total, prims, ids, meshes;
  std::size_t objects = 0;
  for (const auto& f : files)
  {
    const tabletop::LoadedCloud cloud = tabletop::loadCloud(f);
    tabletop::withTypedCloud(
        cloud,
        [&](const auto& typed)
        {
          using PointT = typename std::decay_t<decltype(typed)>::PointType;
          tabletop::PipelineResult<PointT> r;
          total.push_back(fastestMs(repeat, [&] { pipeline.process(typed, r); }));
          objects += r.objects.size();
          prims.push_back(fastestMs(repeat, [&] { (void)tabletop::fitPrimitives(typed, r.objects); }));
          // A tracker that has seen the scene once: the steady-state matching cost.
          tabletop::ObjectTracker tracker;
          tracker.update(r.objects);
          ids.push_back(fastestMs(repeat, [&] { (void)tracker.update(r.objects); }));
          meshes.push_back(fastestMs(repeat, [&] { (void)tabletop::objectMeshes(typed, r.objects); }));
        });
  }
  std::printf(
      "%zu scenes, %zu objects (%.1f per scene), fastest of %d runs per scene, median over scenes (ms per frame):\n",
      files.size(), objects, files.empty() ? 0.0 : double(objects) / files.size(), repeat);
  std::printf("pipeline %.3f  primitives %.3f  ids %.4f  meshes %.3f\n", median(total), median(prims), median(ids),
              median(meshes));

  // As steps: alternately the default list and the default list with the three steps after it.
  tabletop::StepList with = tabletop::StepList::defaults();
  for (const char* t : {"primitives", "track", "mesh"})
  {
    tabletop::Step step;
    step.type = tabletop::findStepType(t)->type;
    step.name = t;
    step.params = tabletop::defaultStepParams(step.type);
    with.push_back(step);
  }
  with.check();
  const tabletop::TabletopPipeline plain(tabletop::StepList::defaults()), extended(with);
  std::vector<double> plain_total, ext_total, step_prims, step_ids, step_meshes;
  for (const auto& f : files)
  {
    const tabletop::LoadedCloud cloud = tabletop::loadCloud(f);
    tabletop::withTypedCloud(cloud,
                             [&](const auto& typed)
                             {
                               using PointT = typename std::decay_t<decltype(typed)>::PointType;
                               const double inf = std::numeric_limits<double>::max();
                               double bp = inf, be = inf, bprim = inf, bid = inf, bmesh = inf;
                               for (int r = 0; r < repeat; ++r)
                               {
                                 tabletop::PipelineResult<PointT> a, b;
                                 plain.process(typed, a);
                                 extended.process(typed, b);
                                 bp = std::min(bp, a.total_ms);
                                 be = std::min(be, b.total_ms);
                                 for (const auto& t : b.timings)
                                 {
                                   if (t.name == "primitives") bprim = std::min(bprim, t.ms);
                                   if (t.name == "track") bid = std::min(bid, t.ms);
                                   if (t.name == "mesh") bmesh = std::min(bmesh, t.ms);
                                 }
                               }
                               plain_total.push_back(bp);
                               ext_total.push_back(be);
                               if (bprim < inf) step_prims.push_back(bprim);
                               if (bid < inf) step_ids.push_back(bid);
                               if (bmesh < inf) step_meshes.push_back(bmesh);
                             });
  }
  std::printf(
      "as steps, alternating lists: default %.3f  with primitives,track,mesh %.3f  steps: primitives %.3f  "
      "track %.4f  mesh %.3f (%zu scenes with objects)\n",
      median(plain_total), median(ext_total), median(step_prims), median(step_ids), median(step_meshes),
      step_prims.size());
  return 0;
}
