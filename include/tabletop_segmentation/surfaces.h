/**
 * \file surfaces.h
 * \brief Several horizontal surfaces in one cloud (PlaneParams::max_surfaces > 1): a table, a
 * side table, a shelf board, a box lid with things on it. The table is chosen as with one surface
 * (findTablePlane); the others are the next planes parallel to the axis that have something on
 * them. Each point above a surface belongs to the nearest surface below it, so every object
 * stands on exactly one surface.
 */
#pragma once

#include <tabletop_segmentation/params.h>
#include <tabletop_segmentation/stages.h>

#include <vector>

namespace tabletop
{

/// \brief Up to params.plane.max_surfaces surfaces, the table (findTablePlane) first. A further
/// surface is a plane of segmentTablePlanes (largest first) that is not the table or a surface
/// already taken (heights within 3 distance_threshold), has a valid hull (params.hull) and at least
/// params.clusters.min_cluster_size points in its prism (params.prism). One entry, the table's
/// result, when max_surfaces is 1 or there is no table.
template <typename PointNT>
std::vector<TablePlane> findSurfaces(const pcl::PointCloud<PointNT>& cloud, const PipelineParams& params);

/// \brief The prism of every surface (planes[k] with hulls[k]), exclusive: a point in several prisms
/// goes to the surface it is lowest above. A surface inside a lower one's prism (a box lid) stays
/// in that prism, as the top of the object it belongs to; what stands on it is its own. Indices
/// in increasing order; an invalid hull gives an empty selection.
template <typename PointT>
std::vector<std::vector<int>> surfacePrisms(const pcl::PointCloud<PointT>& cloud,
                                            const std::vector<const TablePlane*>& planes,
                                            const std::vector<const TableHull*>& hulls, const PrismParams& params);

}  // namespace tabletop
