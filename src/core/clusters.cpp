#include <tabletop_segmentation/stages.h>
#include <tabletop_segmentation/work_budget.h>

#include <algorithm>
#include <numeric>

#include "grid.h"
#include "part_merge.h"
#include "point_access.h"
#include "refine.h"

namespace tabletop
{
namespace detail
{

int UnionFind::find(int a)
{
  while (parent[a] != a)
  {
    parent[a] = parent[parent[a]];
    a = parent[a];
  }
  return a;
}

void UnionFind::unite(int a, int b)
{
  a = find(a);
  b = find(b);
  if (a == b) return;
  if (a < b) std::swap(a, b);
  parent[a] = b;  // the smaller index is the root: deterministic
}

std::vector<std::vector<int>> groupsOf(UnionFind& uf, const std::vector<int>& members)
{
  std::vector<std::vector<int>> groups;
  std::vector<int> slot(uf.parent.size(), -1);
  for (int m = 0; m < static_cast<int>(members.size()); ++m)
  {
    const int r = uf.find(m);
    if (slot[r] < 0)
    {
      slot[r] = static_cast<int>(groups.size());
      groups.emplace_back();
    }
    groups[slot[r]].push_back(members[m]);
  }
  return groups;
}

void sortLargestFirst(std::vector<std::vector<int>>& clusters)
{
  for (auto& c : clusters) std::sort(c.begin(), c.end());
  std::stable_sort(clusters.begin(), clusters.end(),
                   [](const std::vector<int>& a, const std::vector<int>& b)
                   {
                     if (a.size() != b.size()) return a.size() > b.size();
                     return a.front() < b.front();
                   });
}

}  // namespace detail

template <typename PointNT>
std::vector<std::vector<int>> clusterObjects(const pcl::PointCloud<PointNT>& cloud, const std::vector<int>& indices,
                                             const ClusterParams& params, const TablePlane* plane)
{
  validate(params);
  std::vector<int> members;
  if (indices.empty())
  {
    members.resize(cloud.size());
    std::iota(members.begin(), members.end(), 0);
  }
  else
    members = indices;
  members.erase(
      std::remove_if(members.begin(), members.end(),
                     [&](int i)
                     { return i < 0 || static_cast<std::size_t>(i) >= cloud.size() || !detail::finiteXYZ(cloud[i]); }),
      members.end());
  std::vector<std::vector<int>> out;
  if (members.empty()) return out;

  struct BucketsTag;
  detail::CellBuckets& buckets = detail::threadScratch<detail::CellBuckets, BucketsTag>(members.size());
  buckets.build(members.size(), params.tolerance,
                [&](std::size_t m)
                {
                  const PointNT& p = cloud[members[m]];
                  return Eigen::Vector3f(p.x, p.y, p.z);
                });
  buckets.linkNeighbours();
  // Work that grows with points x neighbours is counted before it is done (see work_budget.h).
  WorkBudget budget("clusters", kClusterPairsPerPoint * std::max<uint64_t>(members.size(), kBudgetMinPoints));
  budget.charge(buckets.pairWork(), "neighbour pairs within the tolerance's cells");
  detail::UnionFind uf(members.size());
  const float tol2 = static_cast<float>(params.tolerance * params.tolerance);
  for (std::size_t m = 0; m < members.size(); ++m)
  {
    const PointNT& p = cloud[members[m]];
    buckets.forNeighboursOf(m,
                            [&](int j)
                            {
                              if (static_cast<std::size_t>(j) <= m) return;
                              const PointNT& q = cloud[members[j]];
                              const float dx = q.x - p.x, dy = q.y - p.y, dz = q.z - p.z;
                              if (dx * dx + dy * dy + dz * dz <= tol2) uf.unite(static_cast<int>(m), j);
                            });
  }
  std::vector<std::vector<int>> groups = detail::groupsOf(uf, members);
  for (auto& g : groups)
  {
    if (g.size() < static_cast<std::size_t>(params.min_cluster_size) ||
        g.size() > static_cast<std::size_t>(params.max_cluster_size))
      continue;
    if (!params.refine)
    {
      out.push_back(std::move(g));
      continue;
    }
    std::vector<std::vector<int>> parts =
        detail::mergeNoiseParts(cloud, detail::splitCluster(cloud, g, params, plane, &budget), params);
    for (auto& whole : parts)
      for (auto& part : detail::splitByColour(cloud, std::move(whole), params, &budget))
        if (part.size() >= static_cast<std::size_t>(params.min_cluster_size)) out.push_back(std::move(part));
  }
  detail::sortLargestFirst(out);
  return out;
}

#define TABLETOP_INSTANTIATE(T)                                                                                \
  template std::vector<std::vector<int>> clusterObjects<T>(const pcl::PointCloud<T>&, const std::vector<int>&, \
                                                           const ClusterParams&, const TablePlane*);
TABLETOP_FOR_NORMAL_TYPES(TABLETOP_INSTANTIATE)
#undef TABLETOP_INSTANTIATE

}  // namespace tabletop
