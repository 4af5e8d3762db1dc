#include "refine.h"

#include <algorithm>

#include "grid.h"
#include "point_access.h"
#if defined(__SSE2__)
#include <emmintrin.h>
#endif
#include <cmath>
#include <deque>
#include <limits>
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
namespace
{

/// Candidates of one cell's neighbourhood for the crease test, as arrays (padded to whole SSE packets
/// with far-away points without normals, which never count).
struct CreaseScratch
{
  std::vector<int32_t> cand;
  std::vector<float> x, y, z, nx, ny, nz;
  std::vector<int32_t> index, valid;  // valid: -1 (all bits) for a point with a normal, else 0

  void load(const std::vector<int32_t>& c, const std::vector<Eigen::Vector3f>& P, const std::vector<Eigen::Vector3f>& N,
            const std::vector<uint8_t>& has_normal)
  {
    const std::size_t m = c.size(), padded = (m + 3) & ~std::size_t(3);
    for (auto* v : {&x, &y, &z, &nx, &ny, &nz}) v->resize(padded);
    index.resize(padded);
    valid.resize(padded);
    for (std::size_t a = 0; a < m; ++a)
    {
      const int32_t j = c[a];
      x[a] = P[j].x(), y[a] = P[j].y(), z[a] = P[j].z();
      nx[a] = N[j].x(), ny[a] = N[j].y(), nz[a] = N[j].z();
      index[a] = j;
      valid[a] = has_normal[j] ? -1 : 0;
    }
    for (std::size_t a = m; a < padded; ++a)
    {
      x[a] = y[a] = z[a] = 1e30f;
      nx[a] = ny[a] = nz[a] = 0.f;
      index[a] = -1;
      valid[a] = 0;
    }
  }

  /// True when a candidate j != i with a normal, within the radius, is across a fold or a concave
  /// crease from point i (the three tests of splitCluster's step 1).
  bool anyCrease(int32_t i, const Eigen::Vector3f& pi, const Eigen::Vector3f& ni, float R2, float quarter_R2,
                 float cos_fold, float cos_concave, float sin_concave) const
  {
    const std::size_t count = x.size();
#if defined(__SSE2__)
    const __m128 px = _mm_set1_ps(pi.x()), py = _mm_set1_ps(pi.y()), pz = _mm_set1_ps(pi.z());
    const __m128 qx = _mm_set1_ps(ni.x()), qy = _mm_set1_ps(ni.y()), qz = _mm_set1_ps(ni.z());
    const __m128 r2 = _mm_set1_ps(R2), qr2 = _mm_set1_ps(quarter_R2), zero = _mm_setzero_ps();
    const __m128 fold = _mm_set1_ps(cos_fold), concave = _mm_set1_ps(cos_concave), sinc = _mm_set1_ps(sin_concave);
    const __m128i self = _mm_set1_epi32(i);
    for (std::size_t a = 0; a < count; a += 4)
    {
      // d = P[i] - P[j]; d2 = d.squaredNorm() = (dx dx + dy dy) + dz dz
      const __m128 dx = _mm_sub_ps(px, _mm_loadu_ps(&x[a]));
      const __m128 dy = _mm_sub_ps(py, _mm_loadu_ps(&y[a]));
      const __m128 dz = _mm_sub_ps(pz, _mm_loadu_ps(&z[a]));
      const __m128 d2 = _mm_add_ps(_mm_add_ps(_mm_mul_ps(dx, dx), _mm_mul_ps(dy, dy)), _mm_mul_ps(dz, dz));
      const __m128i ok =
          _mm_andnot_si128(_mm_cmpeq_epi32(_mm_loadu_si128(reinterpret_cast<const __m128i*>(&index[a])), self),
                           _mm_loadu_si128(reinterpret_cast<const __m128i*>(&valid[a])));
      const __m128 in = _mm_and_ps(_mm_castsi128_ps(ok), _mm_cmple_ps(d2, r2));
      if (_mm_movemask_ps(in) == 0) continue;
      const __m128 mx = _mm_loadu_ps(&nx[a]), my = _mm_loadu_ps(&ny[a]), mz = _mm_loadu_ps(&nz[a]);
      // c = N[i].dot(N[j])
      const __m128 c = _mm_add_ps(_mm_add_ps(_mm_mul_ps(qx, mx), _mm_mul_ps(qy, my)), _mm_mul_ps(qz, mz));
      // (N[i] - N[j]).dot(d) < 0
      const __m128 ed = _mm_add_ps(_mm_add_ps(_mm_mul_ps(_mm_sub_ps(qx, mx), dx), _mm_mul_ps(_mm_sub_ps(qy, my), dy)),
                                   _mm_mul_ps(_mm_sub_ps(qz, mz), dz));
      // -d.dot(N[i]) > sin_concave * d.norm()
      const __m128 dn = _mm_add_ps(_mm_add_ps(_mm_mul_ps(dx, qx), _mm_mul_ps(dy, qy)), _mm_mul_ps(dz, qz));
      const __m128 rises =
          _mm_and_ps(_mm_cmpge_ps(d2, qr2), _mm_cmpgt_ps(_mm_sub_ps(zero, dn), _mm_mul_ps(sinc, _mm_sqrt_ps(d2))));
      const __m128 hit = _mm_or_ps(
          _mm_or_ps(_mm_cmplt_ps(c, fold), _mm_and_ps(_mm_cmplt_ps(c, concave), _mm_cmplt_ps(ed, zero))), rises);
      if (_mm_movemask_ps(_mm_and_ps(in, hit)) != 0) return true;
    }
    return false;
#else
    for (std::size_t a = 0; a < count; ++a)
    {
      if (!valid[a] || index[a] == i) continue;
      const Eigen::Vector3f d = pi - Eigen::Vector3f(x[a], y[a], z[a]);
      if (d.squaredNorm() > R2) continue;
      const Eigen::Vector3f nj(nx[a], ny[a], nz[a]);
      const float c = ni.dot(nj);
      if (c < cos_fold || (c < cos_concave && (ni - nj).dot(d) < 0.f) ||
          (d.squaredNorm() >= quarter_R2 && -d.dot(ni) > sin_concave * d.norm()))
        return true;
    }
    return false;
#endif
  }
};

}  // namespace

template <typename PointNT>
std::vector<std::vector<int>> splitCluster(const pcl::PointCloud<PointNT>& cloud, const std::vector<int>& cluster,
                                           const ClusterParams& params, const TablePlane* plane, WorkBudget* budget)
{
  (void)plane;
  const std::size_t n = cluster.size();
  if (n < 2 * static_cast<std::size_t>(params.min_segment_size) || n < 8) return {cluster};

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
  CellBuckets& near = detail::threadScratch<CellBuckets, NearTag>(n);
  near.build(n, R, [&](std::size_t m) { return P[m]; });
  const float cos_concave = static_cast<float>(std::cos(params.concave_angle_deg * M_PI / 180.0));
  const float cos_fold = static_cast<float>(std::cos(params.fold_angle_deg * M_PI / 180.0));
  const float sin_concave = static_cast<float>(std::sin(params.concave_angle_deg * M_PI / 180.0));
  const float R2 = R * R, quarter_R2 = 0.25f * R * R;
  std::vector<uint8_t> crease(n, 0);
  // Cell by cell: the points of the 3x3x3 cells around a cell are gathered once, then each point of
  // the cell is tested against all of them. The test of one pair is the scalar one, operation for
  // operation (same roundings), so the crease points are the same whatever the order or width.
  struct CreaseTag;
  CreaseScratch& cs = detail::threadScratch<CreaseScratch, CreaseTag>(n);
  for (std::size_t k = 0; k < near.numCells(); ++k)
  {
    cs.cand.clear();
    near.gatherAround(k, cs.cand);
    if (budget)
      budget->charge(cs.cand.size() * static_cast<uint64_t>(near.start(k + 1) - near.start(k)), "crease pairs");
    cs.load(cs.cand, P, N, has_normal);
    for (int32_t q = near.start(k); q < near.start(k + 1); ++q)
    {
      const int32_t i = near.order()[q];
      crease[i] = !has_normal[i] || cs.anyCrease(i, P[i], N[i], R2, quarter_R2, cos_fold, cos_concave, sin_concave);
    }
  }

  // 2. pieces of non-crease points
  const float adj = std::min(static_cast<float>(params.tolerance), 0.75f * R);
  struct AdjacentTag;
  CellBuckets& adjacent = detail::threadScratch<CellBuckets, AdjacentTag>(n);
  adjacent.build(n, adj, [&](std::size_t m) { return P[m]; });
  adjacent.linkNeighbours();
  if (budget) budget->charge(adjacent.pairWork(), "adjacent pairs");
  const float adj2 = adj * adj;
  UnionFind uf(n);
  for (std::size_t i = 0; i < n; ++i)
  {
    if (crease[i]) continue;
    adjacent.forNeighboursOf(i,
                             [&](int j)
                             {
                               if (static_cast<std::size_t>(j) <= i || crease[j]) return;
                               if ((P[i] - P[j]).squaredNorm() <= adj2) uf.unite(static_cast<int>(i), j);
                             });
  }
  std::vector<int> seg(n, -1);
  int num_seg = 0;
  {
    std::vector<int> root_seg(n, -1);
    for (std::size_t i = 0; i < n; ++i)
    {
      if (crease[i]) continue;
      const int r = uf.find(static_cast<int>(i));
      if (root_seg[r] < 0) root_seg[r] = num_seg++;
      seg[i] = root_seg[r];
    }
  }
  if (num_seg <= 1) return {cluster};

  // 3. crease points join the nearest piece (breadth-first over the cluster's own adjacency)
  const float tol2 = static_cast<float>(params.tolerance * params.tolerance);
  struct LinkedTag;
  CellBuckets& linked = detail::threadScratch<CellBuckets, LinkedTag>(n);
  linked.build(n, params.tolerance, [&](std::size_t m) { return P[m]; });
  linked.linkNeighbours();
  if (budget) budget->charge(2 * linked.pairWork(), "pairs between pieces");  // steps 3 and 4
  std::deque<int> queue;
  for (std::size_t i = 0; i < n; ++i)
    if (seg[i] >= 0) queue.push_back(static_cast<int>(i));
  while (!queue.empty())
  {
    const int i = queue.front();
    queue.pop_front();
    linked.forNeighboursOf(static_cast<std::size_t>(i),
                           [&](int j)
                           {
                             if (seg[j] >= 0 || (P[i] - P[j]).squaredNorm() > adj2) return;
                             seg[j] = seg[i];
                             queue.push_back(j);
                           });
  }
  for (std::size_t i = 0; i < n; ++i)  // crease points out of reach: their own piece
    if (seg[i] < 0) seg[i] = num_seg++;

  // 4. small pieces merge into the neighbour they touch most
  std::vector<int> size(num_seg, 0);
  for (int s : seg) ++size[s];
  std::map<std::pair<int, int>, int> contacts;
  const uint64_t max_contacts = kClusterContactsPerPoint * std::max<uint64_t>(n, kBudgetMinPoints);
  for (std::size_t i = 0; i < n; ++i)
    linked.forNeighboursOf(i,
                           [&](int j)
                           {
                             if (seg[j] == seg[i] || (P[i] - P[j]).squaredNorm() > tol2) return;
                             ++contacts[{seg[i], seg[j]}];
                             if (budget && contacts.size() > max_contacts)
                               throw OverBudget("over budget: clusters: contacts between pieces (more than " +
                                                std::to_string(max_contacts) + ")");
                           });
  UnionFind merged(num_seg);
  std::vector<int> order(num_seg);
  for (int s = 0; s < num_seg; ++s) order[s] = s;
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return size[a] < size[b]; });
  std::vector<int> merged_size = size;
  for (int s : order)
  {
    const int rs = merged.find(s);
    if (merged_size[rs] >= params.min_segment_size) continue;
    int best = -1, best_contacts = 0;
    // s's contacts only (the map is sorted by s first): the full scan's order, without its n^2
    for (auto it = contacts.lower_bound({s, std::numeric_limits<int>::min()});
         it != contacts.end() && it->first.first == s; ++it)
    {
      const auto& kv = *it;
      const int other = merged.find(kv.first.second);
      if (other == rs) continue;
      if (kv.second > best_contacts) best_contacts = kv.second, best = other;
    }
    if (best < 0) continue;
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
                                                         const ClusterParams&, const TablePlane*, WorkBudget*);
TABLETOP_FOR_NORMAL_TYPES(TABLETOP_INSTANTIATE)
#undef TABLETOP_INSTANTIATE

}  // namespace detail
}  // namespace tabletop
