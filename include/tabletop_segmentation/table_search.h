/**
 * \file table_search.h
 * \brief Choosing the table among the planes parallel to the axis: the largest plane that is a
 * table (enough inliers, something standing on it, not itself the top of an object on a lower plane).
 */
#pragma once

#include <tabletop_segmentation/params.h>
#include <tabletop_segmentation/stages.h>

namespace tabletop
{

/// \brief How many planes findTablePlane looks at, at most.
constexpr int kTableCandidates = 3;

/// \brief The table plane of a cloud with normals. Tries the planes of segmentTablePlanes
/// (largest first) and takes the first that has at least params.clusters.min_cluster_size points
/// in its prism (hull and prism as params.hull / params.prism) and is not the top of an object
/// standing on a lower candidate (most of its inliers in that candidate's prism). When no candidate has anything on it,
/// the largest plane is the table (an empty table is still a table). Deterministic for a given params.plane.seed.
template <typename PointNT>
TablePlane findTablePlane(const pcl::PointCloud<PointNT>& cloud, const PipelineParams& params);

}  // namespace tabletop
