#include "part_merge.h"

#include <algorithm>
#include <cmath>
#include <map>

#include "grid.h"
#include "point_access.h"
#include "refine.h"

namespace tabletop
{
namespace detail
{

/*
 * The refinement cuts a cluster where single points see a crease: their normals, estimated over a
 * few centimetres, turn towards each other. Under stereo or time-of-flight noise such creases also
 * appear inside one smooth surface (disparity steps and blobs, flying pixels at a silhouette), and
 * the cut follows them. What tells the two apart is measured along the whole boundary of two parts
 * (the pairs of their points closer than the cluster tolerance), not at one point:
 *
 * - A real junction of two objects (a box on a box, a cylinder against a box) is a crease along
 *   all of its length: a large share of the boundary's pairs are themselves concave creases
 *   (normals more than concave_angle_deg apart and turned towards each other). Noise makes creases
 *   in patches: when fewer than kCreasedShare of the pairs of a boundary of at least
 *   kMinContacts pairs are creased, the two parts are one surface and merge. (A boundary of a few
 *   pairs only is a corner touching a corner: left as it is.) Two parts of different colours
 *   (mean chromaticity kChromaStep apart) are never merged by this rule: noise makes no colour edge,
 *   and objects that touch along a soft crease (cylinders side by side) are often of different colours.
 * - A part seen edge-on (most of its normals nearly perpendicular to the sensor's ray) is no surface
 *   the sensor saw: no sensor samples a surface densely at grazing incidence. It is a sheet of
 *   mixed pixels between a silhouette and the surface behind (time of flight). It joins the part it
 *   shares most boundary with (preferably one that is not such a sheet itself); a whole cluster
 *   that is such a sheet is no object.
 */

namespace
{

/// |cos| of the angle between a normal and the ray below which the surface is seen edge-on (~75 deg).
constexpr float kGrazingCos = 0.25f;
/// Share of a part's normals that must be edge-on for the part to be a sheet of mixed pixels.
constexpr int kGrazingPercent = 60;
/// A boundary with fewer creased pairs than this share is no junction of two objects.
constexpr float kCreasedShare = 0.25f;
/// Boundaries with fewer pairs than this are corners touching; their share says nothing.
constexpr int kMinContacts = 10;

/// Parts whose mean chromaticities (r, g, b over r + g + b) differ by this much in one channel are
/// differently coloured: a colour edge, which noise does not make.
constexpr float kChromaStep = 0.05f;

/// Mean chromaticity of each part; empty for point types without colour.
template <typename PointNT>
std::vector<Eigen::Vector3f> meanChromaticity(const pcl::PointCloud<PointNT>& cloud,
                                              const std::vector<std::vector<int>>& parts)
{
  std::vector<Eigen::Vector3f> out;
  if constexpr (hasColor<PointNT>())
  {
    for (const auto& part : parts)
    {
      Eigen::Vector3f sum = Eigen::Vector3f::Zero();
      int k = 0;
      for (int i : part)
      {
        const PointNT& p = cloud[i];
        const float t = static_cast<float>(p.r) + p.g + p.b;
        if (t < 30.f)  // too dark for a hue
          continue;
        sum += Eigen::Vector3f(p.r, p.g, p.b) / t;
        ++k;
      }
      out.push_back(k ? Eigen::Vector3f(sum / static_cast<float>(k)) : Eigen::Vector3f::Constant(1.f / 3.f));
    }
  }
  (void)cloud;
  (void)parts;
  return out;
}

/// Along a boundary that noise made, the mean normals of its two sides are at most this far apart.
constexpr double kMaxSideAngleDeg = 30.0;

struct Boundary
{
  int contacts = 0;
  int creased = 0;  // contacts that are a concave crease themselves
  Eigen::Vector3f normal[2] = {Eigen::Vector3f::Zero(), Eigen::Vector3f::Zero()};  // sums, side a / b
};

/// True when most of the points with normals see the sensor at grazing incidence.
template <typename PointNT>
bool edgeOnSheet(const pcl::PointCloud<PointNT>& cloud, const std::vector<int>& part)
{
  const Eigen::Vector3f origin = cloud.sensor_origin_.template head<3>();
  int edge_on = 0, with_normal = 0;
  for (int i : part)
  {
    const PointNT& p = cloud[i];
    const Eigen::Vector3f n(p.normal_x, p.normal_y, p.normal_z), ray = Eigen::Vector3f(p.x, p.y, p.z) - origin;
    const float len = ray.norm();
    if (!n.allFinite() || !(len > 1e-6f)) continue;
    ++with_normal;
    edge_on += std::fabs(n.dot(ray)) < kGrazingCos * len;
  }
  return with_normal > 0 && edge_on * 100 > with_normal * kGrazingPercent;
}

}  // namespace

template <typename PointNT>
std::vector<std::vector<int>> mergeNoiseParts(const pcl::PointCloud<PointNT>& cloud,
                                              std::vector<std::vector<int>> parts, const ClusterParams& params)
{
  const int np = static_cast<int>(parts.size());
  if (np == 1 && edgeOnSheet(cloud, parts[0])) return {};
  if (np <= 1) return parts;

  std::vector<int> part_of;
  std::vector<Eigen::Vector3f> P, N;
  for (int k = 0; k < np; ++k)
    for (int i : parts[k])
    {
      const PointNT& p = cloud[i];
      part_of.push_back(k);
      P.emplace_back(p.x, p.y, p.z);
      N.emplace_back(p.normal_x, p.normal_y, p.normal_z);
    }
  const std::size_t n = part_of.size();

  const float tol = static_cast<float>(params.tolerance), tol2 = tol * tol;
  const float cos_concave = static_cast<float>(std::cos(params.concave_angle_deg * M_PI / 180.0));
  struct MergeTag;
  CellBuckets& grid = threadScratch<CellBuckets, MergeTag>(n);
  grid.build(n, tol, [&](std::size_t m) { return P[m]; });
  grid.linkNeighbours();
  std::map<std::pair<int, int>, Boundary> boundaries;
  for (std::size_t i = 0; i < n; ++i)
  {
    const int a = part_of[i];
    grid.forNeighboursOf(i,
                         [&](int j)
                         {
                           const int b = part_of[j];
                           if (b <= a || (P[i] - P[j]).squaredNorm() > tol2) return;
                           Boundary& bd = boundaries[{a, b}];
                           ++bd.contacts;
                           if (N[i].allFinite() && N[j].allFinite() && N[i].dot(N[j]) < cos_concave &&
                               (N[i] - N[j]).dot(P[i] - P[j]) < 0.f)
                             ++bd.creased;
                           if (N[i].allFinite()) bd.normal[0] += N[i];
                           if (N[j].allFinite()) bd.normal[1] += N[j];
                         });
  }

  const std::vector<Eigen::Vector3f> chroma = meanChromaticity(cloud, parts);
  const float cos_side = static_cast<float>(std::cos(kMaxSideAngleDeg * M_PI / 180.0));
  UnionFind uf(static_cast<std::size_t>(np));
  for (const auto& kv : boundaries)
  {
    const int a = kv.first.first, b = kv.first.second;
    const bool same_colour = chroma.empty() || (chroma[a] - chroma[b]).cwiseAbs().maxCoeff() < kChromaStep;
    const Boundary& bd = kv.second;
    const bool smooth = bd.normal[0].norm() > 0.f && bd.normal[1].norm() > 0.f &&
                        bd.normal[0].normalized().dot(bd.normal[1].normalized()) > cos_side;
    if (same_colour && smooth && kv.second.contacts >= kMinContacts &&
        kv.second.creased < kCreasedShare * kv.second.contacts)
      uf.unite(a, b);
  }

  std::vector<uint8_t> sheet(np, 0);
  for (int k = 0; k < np; ++k) sheet[k] = edgeOnSheet(cloud, parts[k]);
  for (int k = 0; k < np; ++k)
  {
    if (!sheet[k]) continue;
    int best = -1, best_contacts = 0, best_real = 0;
    for (const auto& kv : boundaries)
    {
      if (kv.first.first != k && kv.first.second != k) continue;
      const int other = kv.first.first == k ? kv.first.second : kv.first.first;
      const int real = sheet[other] ? 0 : 1;
      if (real > best_real || (real == best_real && kv.second.contacts > best_contacts))
        best = other, best_contacts = kv.second.contacts, best_real = real;
    }
    if (best >= 0) uf.unite(k, best);
  }

  std::vector<std::vector<int>> out;
  std::vector<int> out_of(np, -1);
  for (int k = 0; k < np; ++k)
  {
    const int r = uf.find(k);
    if (out_of[r] < 0)
    {
      out_of[r] = static_cast<int>(out.size());
      out.emplace_back();
    }
    std::vector<int>& dst = out[out_of[r]];
    dst.insert(dst.end(), parts[k].begin(), parts[k].end());
  }
  return out;
}

/*
 * Where two objects meet flush (equal boxes side by side, a box on a box with a side in one plane,
 * a cylinder standing on a box's edge), no normal turns and the refinement's creases see nothing;
 * what is left is the colour. But colour also changes inside one object (print on a box, a
 * highlight, a shadow), so a part is cut by colour only when it falls into a few large regions of
 * one colour each, with little in between:
 *
 * - region growing over the part's adjacency (neighbours within the refinement's adjacency
 *   distance), a point joining a region when its chromaticity is within kRegionChroma of the
 *   region's running mean (the mean, not the neighbour: mixed voxels on the edge do not chain two
 *   colours together);
 * - regions of at least max(min_segment_size, kBigRegionShare of the part) points are candidate
 *   objects, those whose mean colours are within kObjectChroma of each other one candidate (two
 *   shades of one surface differ less than two objects painted differently); when fewer than two,
 *   the part stays whole;
 * - when the small regions hold more than kMaxTextureShare of the part, it is a textured surface
 *   (many colour patches), not two objects side by side: the part stays whole;
 * - otherwise the small regions join the large region they reach first (breadth-first over the
 *   adjacency), and each large region is a part.
 */
namespace
{

/// A point joins a colour region when each of its chromaticity channels is this close to the region's mean.
constexpr float kRegionChroma = 0.035f;
/// Large colour regions whose mean chromaticities differ by less than this in every channel are
/// shades of one object (a highlight, a print in a similar colour), not two objects.
constexpr float kObjectChroma = 0.12f;
/// Share of a part that a colour region needs to count as a candidate object.
constexpr float kBigRegionShare = 0.04f;
/// Share of a part in small colour regions above which the part is textured: not cut by colour.
constexpr float kMaxTextureShare = 0.12f;
/// r + g + b below which a point is too dark for a chromaticity.
constexpr float kDarkSum = 30.f;

}  // namespace

template <typename PointNT>
std::vector<std::vector<int>> splitByColour(const pcl::PointCloud<PointNT>& cloud, std::vector<int> part,
                                            const ClusterParams& params, WorkBudget* budget)
{
  if constexpr (!hasColor<PointNT>())
  {
    (void)cloud;
    (void)params;
    (void)budget;
    return {std::move(part)};
  }
  else
  {
    const std::size_t n = part.size();
    const std::size_t big = std::max<std::size_t>(static_cast<std::size_t>(params.min_segment_size),
                                                  static_cast<std::size_t>(kBigRegionShare * n));
    if (n < 2 * big || n < 8) return {std::move(part)};

    std::vector<Eigen::Vector3f> P(n), C(n);
    std::vector<uint8_t> coloured(n, 0);
    for (std::size_t m = 0; m < n; ++m)
    {
      const PointNT& p = cloud[part[m]];
      P[m] = Eigen::Vector3f(p.x, p.y, p.z);
      const float t = static_cast<float>(p.r) + p.g + p.b;
      coloured[m] = t >= kDarkSum;
      C[m] = coloured[m] ? Eigen::Vector3f(Eigen::Vector3f(p.r, p.g, p.b) / t) : Eigen::Vector3f::Zero();
    }
    const float adj =
        std::min(static_cast<float>(params.tolerance), 0.75f * static_cast<float>(params.boundary_radius));
    const float adj2 = adj * adj;
    struct ColourTag;
    CellBuckets& grid = threadScratch<CellBuckets, ColourTag>(n);
    grid.build(n, adj, [&](std::size_t m) { return P[m]; });
    grid.linkNeighbours();
    if (budget) budget->charge(2 * grid.pairWork(), "colour regions");  // growing, then the rest's join

    // Regions of one colour (running mean), in index order of their seeds.
    std::vector<int> region(n, -1);
    std::vector<std::size_t> region_size;
    std::vector<int> queue;
    for (std::size_t s = 0; s < n; ++s)
    {
      if (region[s] >= 0 || !coloured[s]) continue;
      const int r = static_cast<int>(region_size.size());
      Eigen::Vector3f sum = C[s];
      std::size_t count = 1;
      region[s] = r;
      queue.assign(1, static_cast<int>(s));
      for (std::size_t q = 0; q < queue.size(); ++q)
      {
        const int i = queue[q];
        grid.forNeighboursOf(static_cast<std::size_t>(i),
                             [&](int j)
                             {
                               if (region[j] >= 0 || !coloured[j] || (P[i] - P[j]).squaredNorm() > adj2) return;
                               const Eigen::Vector3f mean = sum / static_cast<float>(count);
                               if ((C[j] - mean).cwiseAbs().maxCoeff() > kRegionChroma) return;
                               region[j] = r;
                               sum += C[j];
                               ++count;
                               queue.push_back(j);
                             });
      }
      region_size.push_back(count);
    }
    // Large regions whose mean colours are close are one object's shades (a highlight, a label in
    // a similar colour): one candidate.
    std::vector<Eigen::Vector3f> mean(region_size.size(), Eigen::Vector3f::Zero());
    for (std::size_t i = 0; i < n; ++i)
      if (region[i] >= 0) mean[region[i]] += C[i];
    std::vector<int> big_regions;
    std::size_t in_big = 0;
    for (std::size_t r = 0; r < region_size.size(); ++r)
      if (region_size[r] >= big)
      {
        mean[r] /= static_cast<float>(region_size[r]);
        big_regions.push_back(static_cast<int>(r));
        in_big += region_size[r];
      }
    UnionFind same(region_size.size());
    for (std::size_t a = 0; a < big_regions.size(); ++a)
      for (std::size_t b = a + 1; b < big_regions.size(); ++b)
        if ((mean[big_regions[a]] - mean[big_regions[b]]).cwiseAbs().maxCoeff() < kObjectChroma)
          same.unite(big_regions[a], big_regions[b]);
    std::vector<int> object_of(region_size.size(), -1), object_of_root(region_size.size(), -1);
    int num_objects = 0;
    for (int r : big_regions)
    {
      const int root = same.find(r);
      if (object_of_root[root] < 0) object_of_root[root] = num_objects++;
      object_of[r] = object_of_root[root];
    }
    if (num_objects < 2 || static_cast<float>(n - in_big) > kMaxTextureShare * static_cast<float>(n))
      return {std::move(part)};

    // The rest joins the large region it reaches first.
    std::vector<int> obj(n, -1);
    queue.clear();
    for (std::size_t i = 0; i < n; ++i)
      if (region[i] >= 0 && object_of[region[i]] >= 0)
      {
        obj[i] = object_of[region[i]];
        queue.push_back(static_cast<int>(i));
      }
    for (std::size_t q = 0; q < queue.size(); ++q)
    {
      const int i = queue[q];
      grid.forNeighboursOf(static_cast<std::size_t>(i),
                           [&](int j)
                           {
                             if (obj[j] >= 0 || (P[i] - P[j]).squaredNorm() > adj2) return;
                             obj[j] = obj[i];
                             queue.push_back(j);
                           });
    }
    std::vector<std::vector<int>> out(static_cast<std::size_t>(num_objects));
    for (std::size_t i = 0; i < n; ++i) out[static_cast<std::size_t>(obj[i] >= 0 ? obj[i] : 0)].push_back(part[i]);
    return out;
  }
}

#define TABLETOP_INSTANTIATE(T)                                                                                       \
  template std::vector<std::vector<int>> mergeNoiseParts<T>(const pcl::PointCloud<T>&, std::vector<std::vector<int>>, \
                                                            const ClusterParams&);
TABLETOP_FOR_NORMAL_TYPES(TABLETOP_INSTANTIATE)
#undef TABLETOP_INSTANTIATE
#define TABLETOP_INSTANTIATE(T)                                                                        \
  template std::vector<std::vector<int>> splitByColour<T>(const pcl::PointCloud<T>&, std::vector<int>, \
                                                          const ClusterParams&, WorkBudget*);
TABLETOP_FOR_NORMAL_TYPES(TABLETOP_INSTANTIATE)
#undef TABLETOP_INSTANTIATE

}  // namespace detail
}  // namespace tabletop
