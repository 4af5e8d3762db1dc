/**
 * \file part_merge.h
 * \brief Internal: undoing the refinement's cuts that only the noise made (see part_merge.cpp).
 */
#pragma once

#include <tabletop_segmentation/stages.h>
#include <tabletop_segmentation/work_budget.h>

#include <vector>

namespace tabletop
{
namespace detail
{

/// \brief Merges back the parts of one cluster (indices into cloud, from splitCluster) whose
/// boundary is creased only in patches (noise, not a junction of two objects), and the parts seen
/// edge-on (sheets of mixed pixels) into their neighbour. A cluster that is all one such sheet
/// gives no part. Normals must be oriented towards cloud.sensor_origin_.
template <typename PointNT>
std::vector<std::vector<int>> mergeNoiseParts(const pcl::PointCloud<PointNT>& cloud,
                                              std::vector<std::vector<int>> parts, const ClusterParams& params);

/// \brief Cuts a part where it falls into a few large regions of one colour each with little in
/// between (objects meeting flush, see part_merge.cpp); a textured or one-coloured part, or a point
/// type without colour, gives the part back whole. Its neighbour work is charged to budget (when
/// given), which throws OverBudget.
template <typename PointNT>
std::vector<std::vector<int>> splitByColour(const pcl::PointCloud<PointNT>& cloud, std::vector<int> part,
                                            const ClusterParams& params, WorkBudget* budget = nullptr);

}  // namespace detail
}  // namespace tabletop
