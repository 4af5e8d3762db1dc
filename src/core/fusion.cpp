// ViewFusion: voxel-merged accumulation of views in one frame (see fusion.h).
#include <tabletop_segmentation/fusion.h>

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <type_traits>

namespace tabletop
{

namespace
{

constexpr int64_t kHalfRange = int64_t(1) << 20;  // voxel indices in [-2^20, 2^20) per axis

template <typename PointT>
constexpr bool hasColor()
{
  return std::is_same_v<PointT, pcl::PointXYZRGB>;
}

template <typename PointT>
constexpr bool hasIntensity()
{
  return std::is_same_v<PointT, pcl::PointXYZI>;
}

template <typename Sum>
void combine(Sum& into, const Sum& from)
{
  into.x += from.x;
  into.y += from.y;
  into.z += from.z;
  into.r += from.r;
  into.g += from.g;
  into.b += from.b;
  into.intensity += from.intensity;
  into.count += from.count;
}

/// Sorts by key and sums the entries with equal keys.
template <typename Sum>
void sortAndReduce(std::vector<Sum>& sums)
{
  std::sort(sums.begin(), sums.end(), [](const Sum& a, const Sum& b) { return a.key < b.key; });
  std::size_t out = 0;
  for (std::size_t i = 0; i < sums.size(); ++i)
  {
    if (out > 0 && sums[out - 1].key == sums[i].key)
      combine(sums[out - 1], sums[i]);
    else
      sums[out++] = sums[i];
  }
  sums.resize(out);
}

/// Merges two key-sorted, reduced vectors into one.
template <typename Sum>
std::vector<Sum> mergeSorted(const std::vector<Sum>& a, const std::vector<Sum>& b)
{
  std::vector<Sum> out;
  out.reserve(a.size() + b.size());
  std::size_t i = 0, j = 0;
  while (i < a.size() || j < b.size())
  {
    if (j == b.size() || (i < a.size() && a[i].key < b[j].key))
      out.push_back(a[i++]);
    else if (i == a.size() || b[j].key < a[i].key)
      out.push_back(b[j++]);
    else
    {
      out.push_back(a[i++]);
      combine(out.back(), b[j++]);
    }
  }
  return out;
}

}  // namespace

std::string checkFusionParams(const FusionParams& params)
{
  std::ostringstream why;
  if (!std::isfinite(params.leaf_size) || params.leaf_size < 0.0005 || params.leaf_size > 1.0)
    why << "leaf_size must be in [0.0005, 1] m (got " << params.leaf_size << ")";
  else if (params.max_views < 0 || params.max_views > 10000)
    why << "max_views must be in [0, 10000] (0 = all since reset; got " << params.max_views << ")";
  return why.str();
}

template <typename PointT>
ViewFusion<PointT>::ViewFusion(const FusionParams& params)
{
  setParams(params);
}

template <typename PointT>
void ViewFusion<PointT>::setParams(const FusionParams& params)
{
  const std::string why = checkFusionParams(params);
  if (!why.empty()) throw std::invalid_argument("fusion: " + why);
  const bool keep =
      params.leaf_size == params_.leaf_size &&
      (params.max_views == params_.max_views || (params_.max_views > 0 && params.max_views > params_.max_views));
  params_ = params;
  if (!keep) reset();
}

template <typename PointT>
std::size_t ViewFusion<PointT>::addView(const pcl::PointCloud<PointT>& view)
{
  const double inv = 1.0 / params_.leaf_size;
  std::vector<VoxelSum> sums;
  sums.reserve(view.size() / 4 + 1);
  std::size_t used = 0;
  for (const PointT& p : view.points)
  {
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) continue;
    const double fx = std::floor(p.x * inv), fy = std::floor(p.y * inv), fz = std::floor(p.z * inv);
    if (std::abs(fx) >= kHalfRange || std::abs(fy) >= kHalfRange || std::abs(fz) >= kHalfRange) continue;
    const auto ix = static_cast<uint64_t>(static_cast<int64_t>(fx) + kHalfRange);
    const auto iy = static_cast<uint64_t>(static_cast<int64_t>(fy) + kHalfRange);
    const auto iz = static_cast<uint64_t>(static_cast<int64_t>(fz) + kHalfRange);
    VoxelSum s;
    s.key = (ix << 42) | (iy << 21) | iz;
    s.x = p.x;
    s.y = p.y;
    s.z = p.z;
    if constexpr (hasColor<PointT>())
    {
      s.r = p.r;
      s.g = p.g;
      s.b = p.b;
    }
    if constexpr (hasIntensity<PointT>()) s.intensity = p.intensity;
    s.count = 1;
    sums.push_back(s);
    ++used;
  }
  sortAndReduce(sums);
  points_ += used;
  if (params_.max_views == 0)
  {
    all_ = mergeSorted(all_, sums);
    ++all_views_;
  }
  else
  {
    views_.push_back(std::move(sums));
    view_points_.push_back(used);
    while (views_.size() > static_cast<std::size_t>(params_.max_views))
    {
      points_ -= view_points_.front();
      views_.pop_front();
      view_points_.pop_front();
    }
  }
  return used;
}

template <typename PointT>
void ViewFusion<PointT>::reset()
{
  views_.clear();
  view_points_.clear();
  all_.clear();
  all_views_ = 0;
  points_ = 0;
}

template <typename PointT>
std::size_t ViewFusion<PointT>::viewCount() const
{
  return params_.max_views == 0 ? all_views_ : views_.size();
}

template <typename PointT>
std::size_t ViewFusion<PointT>::pointCount() const
{
  return points_;
}

template <typename PointT>
void ViewFusion<PointT>::fused(pcl::PointCloud<PointT>& out) const
{
  std::vector<VoxelSum> merged;
  if (params_.max_views == 0)
    merged = all_;
  else
  {
    std::size_t total = 0;
    for (const auto& v : views_) total += v.size();
    merged.reserve(total);
    for (const auto& v : views_) merged.insert(merged.end(), v.begin(), v.end());
    sortAndReduce(merged);
  }
  out.clear();
  out.reserve(merged.size());
  for (const VoxelSum& s : merged)
  {
    const double n = s.count;
    PointT p;
    p.x = static_cast<float>(s.x / n);
    p.y = static_cast<float>(s.y / n);
    p.z = static_cast<float>(s.z / n);
    if constexpr (hasColor<PointT>())
    {
      p.r = static_cast<uint8_t>(std::lround(s.r / n));
      p.g = static_cast<uint8_t>(std::lround(s.g / n));
      p.b = static_cast<uint8_t>(std::lround(s.b / n));
      p.a = 255;
    }
    if constexpr (hasIntensity<PointT>()) p.intensity = static_cast<float>(s.intensity / n);
    out.push_back(p);
  }
  out.width = static_cast<uint32_t>(out.size());
  out.height = 1;
  out.is_dense = true;
}

template class ViewFusion<pcl::PointXYZ>;
template class ViewFusion<pcl::PointXYZRGB>;
template class ViewFusion<pcl::PointXYZI>;

}  // namespace tabletop
