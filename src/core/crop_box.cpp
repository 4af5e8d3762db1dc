#include <tabletop_segmentation/stages.h>

#include <limits>

#include "point_access.h"

namespace tabletop
{

template <typename PointT>
std::vector<int> cropBoxIndices(const pcl::PointCloud<PointT>& input, const CropParams& params)
{
  validate(params);
  std::vector<int> idx;
  idx.reserve(input.size());
  for (std::size_t i = 0; i < input.size(); ++i)
  {
    const PointT& p = input[i];
    if (!detail::finiteXYZ(p)) continue;
    if (!params.enabled)
    {
      idx.push_back(static_cast<int>(i));
      continue;
    }
    const bool inside = p.x >= params.min_x && p.x <= params.max_x && p.y >= params.min_y && p.y <= params.max_y &&
                        p.z >= params.min_z && p.z <= params.max_z;
    if (inside != params.negative) idx.push_back(static_cast<int>(i));
  }
  return idx;
}

template <typename PointT>
void cropBox(const pcl::PointCloud<PointT>& input, const CropParams& params, pcl::PointCloud<PointT>& out)
{
  const std::vector<int> idx = cropBoxIndices(input, params);
  out.clear();
  out.header = input.header;
  out.sensor_origin_ = input.sensor_origin_;
  out.sensor_orientation_ = input.sensor_orientation_;
  if (params.keep_organized)
  {
    out.resize(input.size());
    PointT nan_point = PointT();
    nan_point.x = nan_point.y = nan_point.z = std::numeric_limits<float>::quiet_NaN();
    for (auto& p : out.points) p = nan_point;
    for (int i : idx) out[i] = input[i];
    out.width = input.width;
    out.height = input.height;
    out.is_dense = idx.size() == input.size();
    return;
  }
  out.reserve(idx.size());
  for (int i : idx) out.push_back(input[i]);
  out.width = static_cast<uint32_t>(out.size());
  out.height = 1;
  out.is_dense = true;
}

#define TABLETOP_INSTANTIATE(T)                                                              \
  template std::vector<int> cropBoxIndices<T>(const pcl::PointCloud<T>&, const CropParams&); \
  template void cropBox<T>(const pcl::PointCloud<T>&, const CropParams&, pcl::PointCloud<T>&);
TABLETOP_FOR_ALL_TYPES(TABLETOP_INSTANTIATE)
#undef TABLETOP_INSTANTIATE

}  // namespace tabletop
