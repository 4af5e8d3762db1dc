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
  CellBuckets& grid = threadScratch<CellBuckets, MergeTag>();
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

#define TABLETOP_INSTANTIATE(T)                                                                                       \
  template std::vector<std::vector<int>> mergeNoiseParts<T>(const pcl::PointCloud<T>&, std::vector<std::vector<int>>, \
                                                            const ClusterParams&);
TABLETOP_FOR_NORMAL_TYPES(TABLETOP_INSTANTIATE)
#undef TABLETOP_INSTANTIATE

}  // namespace detail
}  // namespace tabletop
