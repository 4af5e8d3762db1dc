// Outlier removal and passthrough: the filters a step list may add anywhere before the clusters.
#include <pcl/kdtree/kdtree_flann.h>
#include <tabletop_segmentation/stages.h>

#include <cmath>

#include "point_access.h"

namespace tabletop
{

template <typename PointT>
std::vector<int> outlierRemovalIndices(const pcl::PointCloud<PointT>& input, const OutlierRemovalParams& params)
{
  validate(params);
  std::vector<int> finite;
  finite.reserve(input.size());
  for (std::size_t i = 0; i < input.size(); ++i)
    if (detail::finiteXYZ(input[i])) finite.push_back(static_cast<int>(i));
  std::vector<int> kept;
  if (finite.empty()) return kept;
  // The tree gets a non-owning pointer: the cloud outlives the search.
  typename pcl::PointCloud<PointT>::ConstPtr cloud(&input, [](const pcl::PointCloud<PointT>*) {});
  auto indices = std::make_shared<const pcl::Indices>(finite.begin(), finite.end());
  pcl::KdTreeFLANN<PointT> tree;
  tree.setInputCloud(cloud, indices);
  pcl::Indices nn;
  std::vector<float> d2;
  if (params.method == "radius")
  {
    // At most min_neighbors + 1 answers (the point itself among them): enough to decide.
    const unsigned max_nn = static_cast<unsigned>(params.min_neighbors) + 1;
    for (int i : finite)
    {
      const int found = tree.radiusSearch(input[i], params.radius, nn, d2, max_nn);
      const bool inlier = found - 1 >= params.min_neighbors;
      if (inlier != params.negative) kept.push_back(i);
    }
    return kept;
  }
  // Statistical: mean distance to the mean_k nearest other points, against the cloud's spread of it.
  const int k = std::min<int>(params.mean_k + 1, static_cast<int>(finite.size()));
  std::vector<double> mean_distance(finite.size(), 0.0);
  double sum = 0, sum2 = 0;
  for (std::size_t j = 0; j < finite.size(); ++j)
  {
    const int found = tree.nearestKSearch(input[finite[j]], k, nn, d2);
    double m = 0;
    int n = 0;
    for (int q = 0; q < found; ++q)
      if (nn[q] != finite[j])
      {
        m += std::sqrt(static_cast<double>(d2[q]));
        ++n;
      }
    mean_distance[j] = n > 0 ? m / n : 0.0;
    sum += mean_distance[j];
    sum2 += mean_distance[j] * mean_distance[j];
  }
  const double count = static_cast<double>(finite.size());
  const double mean = sum / count;
  const double sigma = std::sqrt(std::max(0.0, sum2 / count - mean * mean));
  const double limit = mean + params.stddev * sigma;
  for (std::size_t j = 0; j < finite.size(); ++j)
    if ((mean_distance[j] <= limit) != params.negative) kept.push_back(finite[j]);
  return kept;
}

namespace
{

/// The value of a named field of p, or false when PointT has no such field.
template <typename PointT>
bool fieldValue(const PointT& p, const std::string& field, float& v)
{
  if (field == "x") return v = p.x, true;
  if (field == "y") return v = p.y, true;
  if (field == "z") return v = p.z, true;
  if constexpr (detail::hasColor<PointT>())
  {
    if (field == "r") return v = p.r, true;
    if (field == "g") return v = p.g, true;
    if (field == "b") return v = p.b, true;
  }
  if constexpr (detail::hasIntensity<PointT>())
    if (field == "intensity") return v = p.intensity, true;
  if constexpr (pcl::traits::has_field<PointT, pcl::fields::normal_x>::value)
  {
    if (field == "normal_x") return v = p.normal_x, true;
    if (field == "normal_y") return v = p.normal_y, true;
    if (field == "normal_z") return v = p.normal_z, true;
    if (field == "curvature") return v = p.curvature, true;
  }
  return false;
}

}  // namespace

template <typename PointT>
bool passthroughIndices(const pcl::PointCloud<PointT>& input, const PassthroughParams& params, std::vector<int>& out,
                        std::string& why)
{
  validate(params);
  out.clear();
  float probe = 0;
  if (!fieldValue(PointT(), params.field, probe))
  {
    why = "the cloud has no field '" + params.field + "'";
    return false;
  }
  out.reserve(input.size());
  for (std::size_t i = 0; i < input.size(); ++i)
  {
    const PointT& p = input[i];
    float v = 0;
    if (!detail::finiteXYZ(p) || !fieldValue(p, params.field, v) || !std::isfinite(v)) continue;
    const bool inside = v >= params.min && v <= params.max;
    if (inside != params.negative) out.push_back(static_cast<int>(i));
  }
  return true;
}

#define TABLETOP_INSTANTIATE(T)                                                                               \
  template std::vector<int> outlierRemovalIndices<T>(const pcl::PointCloud<T>&, const OutlierRemovalParams&); \
  template bool passthroughIndices<T>(const pcl::PointCloud<T>&, const PassthroughParams&, std::vector<int>&, \
                                      std::string&);
TABLETOP_FOR_ALL_TYPES(TABLETOP_INSTANTIATE)
#undef TABLETOP_INSTANTIATE

}  // namespace tabletop
