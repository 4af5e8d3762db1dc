// runStep(): what each step type does to a frame. One implementation for the offline tools, the
// composite nodelet and the chain's step nodelets.
#include <pcl/common/io.h>
#include <tabletop_segmentation/pipeline.h>
#include <tabletop_segmentation/steps.h>
#include <tabletop_segmentation/surfaces.h>
#include <tabletop_segmentation/table_search.h>
#include <tabletop_segmentation/work_budget.h>

#include <chrono>
#include <mutex>

#include "point_access.h"

namespace tabletop
{

struct StepState
{
  std::mutex mutex;
  std::unique_ptr<ObjectTracker> tracker;  ///< the track step's, made at its first frame
  std::string frame_id;                    ///< the frame its tracks are in
  uint64_t stamp = 0;                      ///< the last frame's stamp (pcl: microseconds)
};

std::shared_ptr<StepState> makeStepState()
{
  return std::make_shared<StepState>();
}

namespace
{

template <class T>
using Ptr = std::shared_ptr<const T>;

template <typename PointT>
void stop(Frame<PointT>& f, const std::string& why)
{
  f.stopped = true;
  f.status = why;
}

/// The points of `cloud` at `kept`, in that order, with its header and viewpoint.
template <typename PointT>
Ptr<pcl::PointCloud<PointT>> subCloud(const pcl::PointCloud<PointT>& cloud, const std::vector<int>& kept)
{
  auto out = std::make_shared<pcl::PointCloud<PointT>>();
  out->header = cloud.header;
  out->sensor_origin_ = cloud.sensor_origin_;
  out->sensor_orientation_ = cloud.sensor_orientation_;
  out->reserve(kept.size());
  for (int i : kept) out->push_back(cloud[i]);
  out->width = static_cast<uint32_t>(out->size());
  out->height = 1;
  return out;
}

/// Working point i of the frame after a filter kept `kept` (indices into the working cloud) is the
/// base point origin[kept[i]].
template <typename PointT>
Ptr<std::vector<int>> composeOrigin(const Frame<PointT>& f, const std::vector<int>& kept)
{
  auto origin = std::make_shared<std::vector<int>>(kept.size());
  for (std::size_t i = 0; i < kept.size(); ++i) (*origin)[i] = f.origin ? (*f.origin)[kept[i]] : kept[i];
  return origin;
}

/// A filter step: `indicesOf(cloud)` gives the indices of the kept points of a cloud (or false and a
/// reason). Before a table the working cloud shrinks to the kept points; from a table on (whose
/// inliers index the working cloud) the selection shrinks instead, and the cloud stays as it is.
template <typename PointT, class IndicesOf>
void filterStep(Frame<PointT>& f, const char* what, IndicesOf&& indicesOf)
{
  std::string why;
  auto apply = [&](const auto& cloud)
  {
    using CloudT = std::decay_t<decltype(cloud)>;
    std::vector<int> kept;
    if (f.plane || f.selection)
    {
      // Filter the selected points only, then map back.
      std::vector<int> sel;
      if (f.selection)
        sel = *f.selection;
      else
      {
        sel.resize(cloud.size());
        for (std::size_t i = 0; i < sel.size(); ++i) sel[i] = static_cast<int>(i);
      }
      const Ptr<CloudT> part = subCloud(cloud, sel);
      if (!indicesOf(*part, kept, why)) return false;
      auto narrowed = std::make_shared<std::vector<int>>(kept.size());
      for (std::size_t i = 0; i < kept.size(); ++i) (*narrowed)[i] = sel[kept[i]];
      f.selection = narrowed;
      return true;
    }
    if (!indicesOf(cloud, kept, why)) return false;
    f.origin = composeOrigin(f, kept);
    using P = typename CloudT::PointType;
    if constexpr (std::is_same_v<P, PointT>)
      f.points = subCloud(cloud, kept);
    else
      f.normals = subCloud(cloud, kept);
    return true;
  };
  const bool ok = f.normals ? apply(*f.normals) : apply(*f.points);
  if (!ok) stop(f, std::string(what) + ": " + why);
}

/// The plane of surface s (0 the table, else f.more_planes[s - 1]).
template <typename PointT>
const TablePlane* surfacePlane(const Frame<PointT>& f, uint32_t s)
{
  return s == 0 ? f.plane.get() : &(*f.more_planes)[s - 1];
}

/// Full-resolution labels: each input point takes the label of its base point, unless it lies
/// lower than frame.label_min_height above the table (with several surfaces: above the surface its
/// object stands on, surface_of[label - 1]).
template <typename PointT>
void labelInput(const Frame<PointT>& f, const std::vector<std::vector<int>>& clusters,
                const std::vector<uint32_t>& surface_of, std::vector<uint32_t>& labels)
{
  const pcl::PointCloud<PointT>& input = *f.input;
  std::vector<uint32_t> base_labels(f.base_size, 0u);
  for (std::size_t k = 0; k < clusters.size(); ++k)
    for (int i : clusters[k])
    {
      const int b = f.origin ? (*f.origin)[i] : i;
      if (b >= 0 && static_cast<std::size_t>(b) < base_labels.size()) base_labels[b] = static_cast<uint32_t>(k + 1);
    }
  if (f.input_to_base && f.plane && !f.more_planes)
  {
    // The common case (a voxel grid, then a table): the same loop as propagateLabels.
    propagateLabels(input, *f.input_to_base, base_labels, *f.plane, f.label_min_height, labels);
    return;
  }
  labels.assign(input.size(), 0u);
  if (f.more_planes)
  {
    const float min_height =
        std::isfinite(f.label_min_height) ? f.label_min_height : -std::numeric_limits<float>::max();
    for (std::size_t j = 0; j < input.size(); ++j)
    {
      const int b = f.input_to_base ? (j < f.input_to_base->size() ? (*f.input_to_base)[j] : -1) : static_cast<int>(j);
      if (b < 0 || static_cast<std::size_t>(b) >= base_labels.size() || base_labels[b] == 0) continue;
      const PointT& p = input[j];
      const TablePlane* plane = surfacePlane(f, surface_of[base_labels[b] - 1]);
      if (!(plane->height(Eigen::Vector3f(p.x, p.y, p.z)) >= min_height)) continue;
      labels[j] = base_labels[b];
    }
    return;
  }
  const bool height_test = f.plane && std::isfinite(f.label_min_height);
  const Eigen::Vector4f coefficients = f.plane ? f.plane->coefficients : Eigen::Vector4f::Zero();
  const Eigen::Vector3f n = coefficients.head<3>();
  const float d = coefficients[3];
  for (std::size_t j = 0; j < input.size(); ++j)
  {
    const int b = f.input_to_base ? (j < f.input_to_base->size() ? (*f.input_to_base)[j] : -1) : static_cast<int>(j);
    if (b < 0 || static_cast<std::size_t>(b) >= base_labels.size() || base_labels[b] == 0) continue;
    const PointT& p = input[j];
    if (height_test && !(n.x() * p.x + n.y() * p.y + n.z() * p.z + d >= f.label_min_height)) continue;
    labels[j] = base_labels[b];
  }
}

/// Objects on the surfaces after the table: their boxes in their own surface's frame.
template <typename PointT>
void objectsOnSurfaces(const Frame<PointT>& f, const std::vector<uint32_t>& labels,
                       const std::vector<uint32_t>& surface_of, std::vector<ObjectInfo>& objects)
{
  for (std::size_t s = 1; s <= f.more_planes->size(); ++s)
  {
    if (std::find(surface_of.begin(), surface_of.end(), s) == surface_of.end()) continue;
    std::vector<uint32_t> own(labels.size(), 0u);
    for (std::size_t j = 0; j < labels.size(); ++j)
      if (labels[j] && surface_of[labels[j] - 1] == s) own[j] = labels[j];
    const TableHull hull = f.more_hulls && s <= f.more_hulls->size() ? (*f.more_hulls)[s - 1] : TableHull();
    std::vector<ObjectInfo> on_s =
        computeObjects(*f.input, own, static_cast<uint32_t>(objects.size()), (*f.more_planes)[s - 1], hull);
    for (std::size_t k = 0; k < objects.size() && k < on_s.size(); ++k)
      if (surface_of[k] == s)
      {
        objects[k] = std::move(on_s[k]);
        objects[k].surface = static_cast<uint32_t>(s);
      }
  }
}

template <typename PointT>
void clustersStep(Frame<PointT>& f, const ClusterParams& params)
{
  using PointNT = typename WithNormal<PointT>::type;
  auto clusters = std::make_shared<std::vector<std::vector<int>>>();
  std::vector<uint32_t> surface_of;  // per cluster: the surface it stands on
  // With several surfaces each one's selection is clustered on its own, with its own plane; the
  // table's objects come first.
  const std::size_t surfaces = f.more_selections ? 1 + f.more_selections->size() : 1;
  try
  {
    for (std::size_t s = 0; s < surfaces; ++s)
    {
      const Ptr<std::vector<int>> held =
          s == 0 ? f.selection : Ptr<std::vector<int>>(f.more_selections, &(*f.more_selections)[s - 1]);
      if (held && held->empty()) continue;  // (empty indices mean "all points")
      const std::vector<int> no_indices;
      const std::vector<int>& indices = held ? *held : no_indices;
      const TablePlane* plane = surfacePlane(f, static_cast<uint32_t>(s));
      std::vector<std::vector<int>> found;
      if (f.normals)
        found = clusterObjects(*f.normals, indices, params, plane);
      else
      {
        // Without normals there is nothing to refine with: plain Euclidean clusters.
        pcl::PointCloud<PointNT> points;
        pcl::copyPointCloud(*f.points, points);
        ClusterParams plain = params;
        plain.refine = false;
        found = clusterObjects(points, indices, plain, plane);
      }
      if (clusters->empty())
        *clusters = std::move(found);
      else
        for (auto& c : found) clusters->push_back(std::move(c));
      surface_of.resize(clusters->size(), static_cast<uint32_t>(s));
    }
  }
  catch (const OverBudget& e)  // an empty result that says why (work_budget.h)
  {
    clusters->clear();
    surface_of.clear();
    f.status = e.what();
  }
  const auto lap = std::chrono::steady_clock::now();
  auto labels = std::make_shared<std::vector<uint32_t>>();
  labelInput(f, *clusters, surface_of, *labels);
  const auto lap2 = std::chrono::steady_clock::now();
  TablePlane plane;
  TableHull hull;
  if (f.plane)
    plane = *f.plane;
  else
  {
    // No table: the boxes take the camera's usual up (-y) as their z.
    plane.coefficients = Eigen::Vector4f(0.f, -1.f, 0.f, 0.f);
  }
  if (f.hull) hull = *f.hull;
  auto objects = std::make_shared<std::vector<ObjectInfo>>(
      computeObjects(*f.input, *labels, static_cast<uint32_t>(clusters->size()), plane, hull));
  if (f.more_planes) objectsOnSurfaces(f, *labels, surface_of, *objects);
  const auto end = std::chrono::steady_clock::now();
  // The step's own timing is the clustering; labels and objects get theirs.
  f.timings.push_back({"labels", std::chrono::duration<double, std::milli>(lap2 - lap).count()});
  f.timings.push_back({"objects", std::chrono::duration<double, std::milli>(end - lap2).count()});
  if (clusters->empty() && f.status == "ok") f.status = "ok (no objects)";
  f.clusters = clusters;
  f.labels = labels;
  f.objects = objects;
}

/// Ids of the frame's objects from the step's tracker. Centroids are compared in the cloud's frame:
/// another frame id, or a stamp going back (a bag played again), starts the tracks over.
template <typename PointT>
void trackStep(const Step& step, Frame<PointT>& f, const TrackStepParams& params)
{
  auto ids = std::make_shared<std::vector<TrackedId>>();
  if (step.state)
  {
    StepState& st = *step.state;
    std::lock_guard<std::mutex> lock(st.mutex);
    const auto& h = f.input->header;
    if (!st.tracker)
      st.tracker = std::make_unique<ObjectTracker>(params.core());
    else
      st.tracker->setParams(params.core());  // live reconfiguration keeps the tracks
    if (h.frame_id != st.frame_id || h.stamp < st.stamp)
    {
      st.tracker->reset();
      st.frame_id = h.frame_id;
    }
    st.stamp = h.stamp;
    *ids = st.tracker->update(*f.objects);
  }
  f.ids = ids;
}

template <typename PointT>
void run(const Step& step, Frame<PointT>& f)
{
  using PointNT = typename WithNormal<PointT>::type;
  switch (step.type)
  {
    case StepType::VoxelGrid:
    {
      const auto& p = std::get<VoxelGridParams>(step.params);
      auto result = std::make_shared<VoxelGridResult<PointT>>();
      voxelGrid(*f.points, p, *result);
      const Ptr<VoxelGridResult<PointT>> held = result;
      if (f.points == f.input && !f.origin)
        f.input_to_base = Ptr<std::vector<int>>(held, &held->point_to_voxel);
      else
      {
        // The voxel grid ran on an already reduced cloud: input point -> old base -> working
        // point -> voxel.
        std::vector<int> base_to_working(f.base_size, -1);
        for (std::size_t i = 0; i < f.points->size(); ++i)
        {
          const int b = f.origin ? (*f.origin)[i] : static_cast<int>(i);
          if (b >= 0 && static_cast<std::size_t>(b) < base_to_working.size()) base_to_working[b] = static_cast<int>(i);
        }
        auto map = std::make_shared<std::vector<int>>(f.input->size(), -1);
        for (std::size_t j = 0; j < map->size(); ++j)
        {
          const int b = f.input_to_base ? (*f.input_to_base)[j] : static_cast<int>(j);
          const int w = b >= 0 && static_cast<std::size_t>(b) < base_to_working.size() ? base_to_working[b] : -1;
          (*map)[j] = w >= 0 ? held->point_to_voxel[w] : -1;
        }
        f.input_to_base = map;
      }
      f.base_size = held->cloud.size();
      f.origin.reset();
      f.voxels = held;
      f.points = Ptr<pcl::PointCloud<PointT>>(held, &held->cloud);
      break;
    }
    case StepType::Crop:
    {
      const auto& p = std::get<CropParams>(step.params);
      filterStep(f, "crop",
                 [&](const auto& cloud, std::vector<int>& kept, std::string&)
                 {
                   kept = cropBoxIndices(cloud, p);
                   return true;
                 });
      break;
    }
    case StepType::Passthrough:
    {
      const auto& p = std::get<PassthroughParams>(step.params);
      filterStep(f, "passthrough",
                 [&](const auto& cloud, std::vector<int>& kept, std::string& why)
                 { return passthroughIndices(cloud, p, kept, why); });
      break;
    }
    case StepType::OutlierRemoval:
    {
      const auto& p = std::get<OutlierRemovalParams>(step.params);
      filterStep(f, "outlier_removal",
                 [&](const auto& cloud, std::vector<int>& kept, std::string&)
                 {
                   kept = outlierRemovalIndices(cloud, p);
                   return true;
                 });
      break;
    }
    case StepType::Normals:
    {
      const auto& p = std::get<NormalParams>(step.params);
      auto normals = std::make_shared<pcl::PointCloud<PointNT>>();
      estimateNormals(*f.points, p, *normals, f.input.get());
      f.normals = normals;
      break;
    }
    case StepType::Plane:
    {
      // The next plane is tried when the largest has nothing on it (findTablePlane). What counts as
      // "something on it" is the default hull, prism and smallest object, not the list's later
      // steps: the step decides alone, the same in the chain as in one process.
      PipelineParams table_test;
      table_test.plane = std::get<PlaneParams>(step.params);
      if (table_test.plane.max_surfaces > 1)
      {
        std::vector<TablePlane> surfaces = findSurfaces(*f.normals, table_test);
        if (!surfaces.front().found)
        {
          stop(f, "no table: " + surfaces.front().reason);
          break;
        }
        f.plane = std::make_shared<TablePlane>(std::move(surfaces.front()));
        if (surfaces.size() > 1)
          f.more_planes = std::make_shared<std::vector<TablePlane>>(std::make_move_iterator(surfaces.begin() + 1),
                                                                    std::make_move_iterator(surfaces.end()));
        break;
      }
      auto plane = std::make_shared<TablePlane>(findTablePlane(*f.normals, table_test));
      if (!plane->found)
      {
        stop(f, "no table: " + plane->reason);
        break;
      }
      f.plane = plane;
      break;
    }
    case StepType::Hull:
    {
      const auto& p = std::get<HullParams>(step.params);
      auto hull = std::make_shared<TableHull>(f.normals ? computeTableHull(*f.normals, f.plane->inliers, *f.plane, p)
                                                        : computeTableHull(*f.points, f.plane->inliers, *f.plane, p));
      f.hull = hull;
      if (f.more_planes)
      {
        auto more = std::make_shared<std::vector<TableHull>>();
        for (const TablePlane& s : *f.more_planes)
          more->push_back(f.normals ? computeTableHull(*f.normals, s.inliers, s, p)
                                    : computeTableHull(*f.points, s.inliers, s, p));
        f.more_hulls = more;
      }
      break;
    }
    case StepType::Prism:
    {
      const auto& p = std::get<PrismParams>(step.params);
      f.label_min_height = static_cast<float>(0.5 * p.height_min);
      if (f.more_planes && f.more_hulls)
      {
        std::vector<const TablePlane*> planes{f.plane.get()};
        std::vector<const TableHull*> hulls{f.hull.get()};
        for (std::size_t k = 0; k < f.more_planes->size(); ++k)
          planes.push_back(&(*f.more_planes)[k]), hulls.push_back(&(*f.more_hulls)[k]);
        std::vector<std::vector<int>> all =
            f.normals ? surfacePrisms(*f.normals, planes, hulls, p) : surfacePrisms(*f.points, planes, hulls, p);
        f.selection = std::make_shared<std::vector<int>>(std::move(all.front()));
        f.more_selections = std::make_shared<std::vector<std::vector<int>>>(std::make_move_iterator(all.begin() + 1),
                                                                            std::make_move_iterator(all.end()));
        break;
      }
      auto above = std::make_shared<std::vector<int>>(f.normals ? extractPrism(*f.normals, *f.plane, *f.hull, p)
                                                                : extractPrism(*f.points, *f.plane, *f.hull, p));
      f.selection = above;
      break;
    }
    case StepType::Clusters:
      clustersStep(f, std::get<ClusterParams>(step.params));
      break;
    case StepType::Primitives:
    {
      const PrimitiveParams p = std::get<PrimitiveStepParams>(step.params).core();
      f.primitives = std::make_shared<std::vector<Primitive>>(fitPrimitives(*f.input, *f.objects, p));
      f.table_primitive = std::make_shared<Primitive>(f.hull ? tablePrimitive(*f.hull, p) : Primitive());
      break;
    }
    case StepType::Track:
      trackStep(step, f, std::get<TrackStepParams>(step.params));
      break;
    case StepType::Mesh:
      f.meshes = std::make_shared<std::vector<TriangleMesh>>(
          objectMeshes(*f.input, *f.objects, std::get<MeshStepParams>(step.params).core()));
      break;
  }
}

}  // namespace

template <typename PointT>
void runStep(const Step& step, Frame<PointT>& f)
{
  if (f.stopped) return;
  if (!f.input || !f.points)
  {
    stop(f, step.name + ": no input cloud");
    return;
  }
  const unsigned missing = step.info().needs & ~f.capabilities();
  if (missing)
  {
    stop(f, step.name + ": the frame has no " + describeCapabilities(missing));
    return;
  }
  if (step.params.index() != static_cast<std::size_t>(step.type))
  {
    stop(f, step.name + ": parameters of another step type");
    return;
  }
  const auto start = std::chrono::steady_clock::now();
  const std::size_t timing_slot = f.timings.size();
  run(step, f);
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  // Clusters add "labels" and "objects" after their own entry: the step's entry comes first.
  double others = 0;
  for (std::size_t i = timing_slot; i < f.timings.size(); ++i) others += f.timings[i].ms;
  f.timings.insert(f.timings.begin() + static_cast<std::ptrdiff_t>(timing_slot), StageTiming{step.name, ms - others});
  if (!f.stopped && f.size() == 0 && step.type != StepType::Clusters && !f.selection)
    stop(f, f.input->empty() ? "empty input" : "no valid points");
}

template <typename PointT>
void finishFrame(Frame<PointT>& f)
{
  if (!f.labels) f.labels = std::make_shared<std::vector<uint32_t>>(f.input ? f.input->size() : 0u, 0u);
  if (!f.objects) f.objects = std::make_shared<std::vector<ObjectInfo>>();
  if (!f.clusters) f.clusters = std::make_shared<std::vector<std::vector<int>>>();
}

#define TABLETOP_INSTANTIATE(T)                     \
  template void runStep<T>(const Step&, Frame<T>&); \
  template void finishFrame<T>(Frame<T>&);
TABLETOP_FOR_INPUT_TYPES(TABLETOP_INSTANTIATE)
#undef TABLETOP_INSTANTIATE

}  // namespace tabletop
