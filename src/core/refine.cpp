#include "refine.h"

#include "grid.h"
#include "point_access.h"

#include <algorithm>
#include <cmath>
#include <deque>
#include <map>

namespace tabletop
{
namespace detail
{

/*
 * Splitting one Euclidean cluster into objects.
 *
 * 1. Crease voxels: a point whose neighbourhood (boundary_radius) holds a point across a concave
 *    crease sharper than concave_angle_deg (normals turned towards each other, or a neighbour at
 *    least half the radius away rising out of the point's tangent plane by more than that angle:
 *    stacked or touching objects), or across a fold sharper than fold_angle_deg (a cup's rim
 *    between its outside and its inside), is a boundary point.
 * 2. The other points are grouped into connected pieces (gaps larger than the adjacency distance
 *    separate them: the crease band is such a gap).
 * 3. Boundary points join the piece they are nearest to along the cluster (breadth-first growth).
 * 4. Pieces smaller than min_segment_size merge into the neighbour they share most contacts with.
 */
template <typename PointNT>
std::vector<std::vector<int>> splitCluster(const pcl::PointCloud<PointNT>& cloud, const std::vector<int>& cluster,
                                           const ClusterParams& params, const TablePlane* plane)
{
  (void)plane;
  const std::size_t n = cluster.size();
  if (n < 2 * static_cast<std::size_t>(params.min_segment_size) || n < 8)
    return {cluster};

  std::vector<Eigen::Vector3f> P(n), N(n);
  std::vector<uint8_t> has_normal(n, 0);
  for (std::size_t m = 0; m < n; ++m)
  {
    const PointNT& p = cloud[cluster[m]];
    P[m] = Eigen::Vector3f(p.x, p.y, p.z);
    N[m] = Eigen::Vector3f(p.normal_x, p.normal_y, p.normal_z);
    has_normal[m] = N[m].allFinite() ? 1 : 0;
  }

  // 1. crease points
  const float R = static_cast<float>(params.boundary_radius);
  struct NearTag;
  CellBuckets& near = detail::threadScratch<CellBuckets, NearTag>();
  near.build(n, R, [&](std::size_t m) { return P[m]; });
  near.linkNeighbours();
  const float cos_concave = static_cast<float>(std::cos(params.concave_angle_deg * M_PI / 180.0));
  const float cos_fold = static_cast<float>(std::cos(params.fold_angle_deg * M_PI / 180.0));
  const float sin_concave = static_cast<float>(std::sin(params.concave_angle_deg * M_PI / 180.0));
  std::vector<uint8_t> crease(n, 0);
  for (std::size_t i = 0; i < n; ++i)
  {
    if (!has_normal[i])
    {
      crease[i] = 1;
      continue;
    }
    bool found = false;
    near.forNeighboursOf(i, [&](int j) {
      if (found || static_cast<std::size_t>(j) == i || !has_normal[j])
        return;
      const Eigen::Vector3f d = P[i] - P[j];
      if (d.squaredNorm() > R * R)
        return;
      const float c = N[i].dot(N[j]);
      if (c < cos_fold)
        found = true;
      else if (c < cos_concave && (N[i] - N[j]).dot(d) < 0.f)
        found = true;
      else if (d.squaredNorm() >= 0.25f * R * R && -d.dot(N[i]) > sin_concave * d.norm())
        found = true;  // the other surface rises out of this point's tangent plane: a concave crease
    });
    crease[i] = found ? 1 : 0;
  }

  // 2. pieces of non-crease points
  const float adj = std::min(static_cast<float>(params.tolerance), 0.75f * R);
  struct AdjacentTag;
  CellBuckets& adjacent = detail::threadScratch<CellBuckets, AdjacentTag>();
  adjacent.build(n, adj, [&](std::size_t m) { return P[m]; });
  adjacent.linkNeighbours();
  const float adj2 = adj * adj;
  UnionFind uf(n);
  for (std::size_t i = 0; i < n; ++i)
  {
    if (crease[i])
      continue;
    adjacent.forNeighboursOf(i, [&](int j) {
      if (static_cast<std::size_t>(j) <= i || crease[j])
        return;
      if ((P[i] - P[j]).squaredNorm() <= adj2)
        uf.unite(static_cast<int>(i), j);
    });
  }
  std::vector<int> seg(n, -1);
  int num_seg = 0;
  {
    std::vector<int> root_seg(n, -1);
    for (std::size_t i = 0; i < n; ++i)
    {
      if (crease[i])
        continue;
      const int r = uf.find(static_cast<int>(i));
      if (root_seg[r] < 0)
        root_seg[r] = num_seg++;
      seg[i] = root_seg[r];
    }
  }
  if (num_seg <= 1)
    return {cluster};

  // 3. crease points join the nearest piece (breadth-first over the cluster's own adjacency)
  const float tol2 = static_cast<float>(params.tolerance * params.tolerance);
  struct LinkedTag;
  CellBuckets& linked = detail::threadScratch<CellBuckets, LinkedTag>();
  linked.build(n, params.tolerance, [&](std::size_t m) { return P[m]; });
  linked.linkNeighbours();
  std::deque<int> queue;
  for (std::size_t i = 0; i < n; ++i)
    if (seg[i] >= 0)
      queue.push_back(static_cast<int>(i));
  while (!queue.empty())
  {
    const int i = queue.front();
    queue.pop_front();
    linked.forNeighboursOf(static_cast<std::size_t>(i), [&](int j) {
      if (seg[j] >= 0 || (P[i] - P[j]).squaredNorm() > adj2)
        return;
      seg[j] = seg[i];
      queue.push_back(j);
    });
  }
  for (std::size_t i = 0; i < n; ++i)  // crease points out of reach: their own piece
    if (seg[i] < 0)
      seg[i] = num_seg++;

  // 4. small pieces merge into the neighbour they touch most
  std::vector<int> size(num_seg, 0);
  for (int s : seg)
    ++size[s];
  std::map<std::pair<int, int>, int> contacts;
  for (std::size_t i = 0; i < n; ++i)
    linked.forNeighboursOf(i, [&](int j) {
      if (seg[j] == seg[i] || (P[i] - P[j]).squaredNorm() > tol2)
        return;
      ++contacts[{seg[i], seg[j]}];
    });
  UnionFind merged(num_seg);
  std::vector<int> order(num_seg);
  for (int s = 0; s < num_seg; ++s)
    order[s] = s;
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return size[a] < size[b]; });
  std::vector<int> merged_size = size;
  for (int s : order)
  {
    const int rs = merged.find(s);
    if (merged_size[rs] >= params.min_segment_size)
      continue;
    int best = -1, best_contacts = 0;
    for (const auto& kv : contacts)
    {
      if (kv.first.first != s)
        continue;
      const int other = merged.find(kv.first.second);
      if (other == rs)
        continue;
      if (kv.second > best_contacts)
        best_contacts = kv.second, best = other;
    }
    if (best < 0)
      continue;
    const int total = merged_size[rs] + merged_size[best];
    merged.unite(rs, best);
    merged_size[merged.find(rs)] = total;
  }

  std::vector<std::vector<int>> parts;
  std::vector<int> part_of(num_seg, -1);
  for (std::size_t i = 0; i < n; ++i)
  {
    const int r = merged.find(seg[i]);
    if (part_of[r] < 0)
    {
      part_of[r] = static_cast<int>(parts.size());
      parts.emplace_back();
    }
    parts[part_of[r]].push_back(cluster[i]);
  }
  return parts;
}

#define TABLETOP_INSTANTIATE(T)                                                                              \
  template std::vector<std::vector<int>> splitCluster<T>(const pcl::PointCloud<T>&, const std::vector<int>&, \
                                                         const ClusterParams&, const TablePlane*);
TABLETOP_FOR_NORMAL_TYPES(TABLETOP_INSTANTIATE)
#undef TABLETOP_INSTANTIATE

}  // namespace detail
}  // namespace tabletop
