/**
 * \file refine.h
 * \brief Internal: splitting a Euclidean cluster into objects at concave creases.
 */
#pragma once

#include <tabletop_segmentation/stages.h>
#include <tabletop_segmentation/work_budget.h>

#include <vector>

namespace tabletop
{
namespace detail
{

/// \brief Disjoint sets over 0..n-1; the root of a set is its smallest member.
struct UnionFind
{
  explicit UnionFind(std::size_t n) : parent(n)
  {
    for (std::size_t i = 0; i < n; ++i) parent[i] = static_cast<int>(i);
  }
  int find(int a);
  void unite(int a, int b);
  std::vector<int> parent;
};

/// Members grouped by their set, in order of first member.
std::vector<std::vector<int>> groupsOf(UnionFind& uf, const std::vector<int>& members);

/// Largest first; ties by smallest index; each cluster sorted.
void sortLargestFirst(std::vector<std::vector<int>>& clusters);

/// \brief Splits one cluster (indices into cloud) into objects; returns the parts (one part = no split).
/// Its neighbour work and memory are charged to budget (when given), which throws OverBudget.
template <typename PointNT>
std::vector<std::vector<int>> splitCluster(const pcl::PointCloud<PointNT>& cloud, const std::vector<int>& cluster,
                                           const ClusterParams& params, const TablePlane* plane,
                                           WorkBudget* budget = nullptr);

}  // namespace detail
}  // namespace tabletop
