#include <pcl/common/eigen.h>
#include <pcl/features/normal_3d_omp.h>
#include <pcl/search/kdtree.h>
#include <tabletop_segmentation/stages.h>

#include <limits>

#include "eigen3.h"
#include "grid.h"
#include "parallel.h"
#include "point_access.h"

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace tabletop
{
namespace
{

template <typename PointNT>
void setNaNNormal(PointNT& q)
{
  q.normal_x = q.normal_y = q.normal_z = std::numeric_limits<float>::quiet_NaN();
  q.curvature = std::numeric_limits<float>::quiet_NaN();
}

/// Normal of the points summed in (sum, sum of outer products) relative to `ref`, flipped towards `view`.
template <typename PointNT>
void normalFromMoments(const Eigen::Vector3d& sum, const Eigen::Matrix3d& outer, int count, const Eigen::Vector3f& ref,
                       const Eigen::Vector3f& view, PointNT& q)
{
  if (count < 3)
  {
    setNaNNormal(q);
    return;
  }
  const Eigen::Vector3d mean = sum / count;
  Eigen::Matrix3f cov = (outer / count - mean * mean.transpose()).cast<float>();
  float eigen_value;
  Eigen::Vector3f n;
  detail::smallestEigen(cov, eigen_value, n);
  const float trace = cov.trace();
  if (!std::isfinite(n[0]) || trace <= 0.f)
  {
    setNaNNormal(q);
    return;
  }
  if (n.dot(view - ref) < 0.f) n = -n;
  q.normal_x = n[0];
  q.normal_y = n[1];
  q.normal_z = n[2];
  q.curvature = std::max(0.f, eigen_value) / trace;
}

/// The ten sums of the candidates within the radius of q (offsets from q): x, y, z, xx, xy, xz,
/// yy, yz, zz, then the count. cx/cy/cz hold np candidates, np a multiple of the vector width, the
/// padding far away (weight 0).
struct Moments
{
  float s[10];
};

#if defined(__SSE2__)
inline Moments momentsSse(const float* cx, const float* cy, const float* cz, std::size_t np, const Eigen::Vector3f& q,
                          float r2)
{
  // One pass over the candidates with all ten sums in registers (Eigen's expressions make one
  // pass per sum). The radius test is a 0/1
  // weight, so the loop has no branch.
  const __m128 qx = _mm_set1_ps(q.x()), qy = _mm_set1_ps(q.y()), qz = _mm_set1_ps(q.z());
  const __m128 radius2 = _mm_set1_ps(r2), one = _mm_set1_ps(1.f);
  __m128 acc[10];
  for (__m128& a : acc) a = _mm_setzero_ps();
  for (std::size_t j = 0; j < np; j += 4)
  {
    __m128 ex = _mm_sub_ps(_mm_loadu_ps(cx + j), qx);
    __m128 ey = _mm_sub_ps(_mm_loadu_ps(cy + j), qy);
    __m128 ez = _mm_sub_ps(_mm_loadu_ps(cz + j), qz);
    const __m128 d2 = _mm_add_ps(_mm_add_ps(_mm_mul_ps(ex, ex), _mm_mul_ps(ey, ey)), _mm_mul_ps(ez, ez));
    const __m128 in = _mm_cmple_ps(d2, radius2);
    ex = _mm_and_ps(in, ex);
    ey = _mm_and_ps(in, ey);
    ez = _mm_and_ps(in, ez);
    acc[0] = _mm_add_ps(acc[0], ex);
    acc[1] = _mm_add_ps(acc[1], ey);
    acc[2] = _mm_add_ps(acc[2], ez);
    acc[3] = _mm_add_ps(acc[3], _mm_mul_ps(ex, ex));
    acc[4] = _mm_add_ps(acc[4], _mm_mul_ps(ex, ey));
    acc[5] = _mm_add_ps(acc[5], _mm_mul_ps(ex, ez));
    acc[6] = _mm_add_ps(acc[6], _mm_mul_ps(ey, ey));
    acc[7] = _mm_add_ps(acc[7], _mm_mul_ps(ey, ez));
    acc[8] = _mm_add_ps(acc[8], _mm_mul_ps(ez, ez));
    acc[9] = _mm_add_ps(acc[9], _mm_and_ps(in, one));
  }
  Moments m;
  for (int k = 0; k < 10; ++k)
  {
    alignas(16) float f[4];
    _mm_store_ps(f, acc[k]);
    m.s[k] = (f[0] + f[1]) + (f[2] + f[3]);
  }
  return m;
}
#endif

/// The surface's coordinates in bucket order (entry m is point order()[m]): a cell's
/// neighbourhood is then copied from a few contiguous runs instead of point by point through the
/// point indices (that gather, memcpy calls of a few indices and then one scattered point read per
/// candidate, cost as much as the moments themselves).
struct SurfaceSoa
{
  std::vector<float> x, y, z;
};

/// Normals of the queries in cells [k0, k1) of qb, from the candidates in `buckets` (the surface).
template <typename PointT, typename PointNT>
void normalsOfCells(const pcl::PointCloud<PointT>& input, const detail::CellBuckets& buckets, const SurfaceSoa& soa,
                    const detail::CellBuckets* qb, bool same, float r2, const Eigen::Vector3f& view, std::size_t k0,
                    std::size_t k1, pcl::PointCloud<PointNT>& out)
{
  struct Arrays
  {
    std::vector<float> cx, cy, cz;
  };
  struct ArraysTag;
  Arrays& arrays = detail::threadScratch<Arrays, ArraysTag>(soa.x.size());
  std::vector<float>&cx = arrays.cx, &cy = arrays.cy,
  &cz = arrays.cz;  // scratch: grown, dropped only after a far larger frame
  int32_t run_begin[27], run_end[27];
  constexpr std::size_t lanes = 4;
  for (std::size_t k = k0; k < k1; ++k)
  {
    // The 3x3x3 cells around cell k (same order as before: the sums come out bit for bit the same).
    int runs = 0;
    std::size_t nc = 0;
    auto addCell = [&](int32_t m)
    {
      run_begin[runs] = buckets.start(m);
      run_end[runs] = buckets.start(m + 1);
      nc += static_cast<std::size_t>(run_end[runs] - run_begin[runs]);
      ++runs;
    };
    if (same)
      buckets.forCellsAroundCell(k, addCell);
    else
    {
      const int32_t first = qb->order()[qb->start(k)];
      buckets.forCellsAroundPoint(Eigen::Vector3f(input[first].x, input[first].y, input[first].z), addCell);
    }
    // Padded to whole vectors with far-away points (outside any radius, so weight 0).
    const std::size_t np = (nc + lanes - 1) / lanes * lanes;
    if (cx.size() < np) cx.resize(np), cy.resize(np), cz.resize(np);
    std::size_t o = 0;
    for (int r = 0; r < runs; ++r)
      for (int32_t q = run_begin[r]; q < run_end[r]; ++q, ++o) cx[o] = soa.x[q], cy[o] = soa.y[q], cz[o] = soa.z[q];
    for (; o < np; ++o) cx[o] = cy[o] = cz[o] = 1e30f;
    for (int32_t m = qb->start(k); m < qb->start(k + 1); ++m)
    {
      const int32_t i = qb->order()[m];
      const Eigen::Vector3f p =
          same ? Eigen::Vector3f(soa.x[m], soa.y[m], soa.z[m]) : Eigen::Vector3f(input[i].x, input[i].y, input[i].z);
      // Moments relative to the query point (small numbers: float is exact enough).
#if defined(__SSE2__)
      const Moments mo = momentsSse(cx.data(), cy.data(), cz.data(), np, p, r2);
#else
      Moments mo;
      {
        const Eigen::Index n = static_cast<Eigen::Index>(np);
        const Eigen::Map<const Eigen::ArrayXf> ax(cx.data(), n), ay(cy.data(), n), az(cz.data(), n);
        const Eigen::ArrayXf w =
            (((ax - p.x()).square() + (ay - p.y()).square() + (az - p.z()).square()) <= r2).template cast<float>();
        const Eigen::ArrayXf dx = (ax - p.x()) * w, dy = (ay - p.y()) * w, dz = (az - p.z()) * w;  // 0 outside
        const float v[10] = {dx.sum(),        (dy).sum(),        dz.sum(),        dx.square().sum(), (dx * dy).sum(),
                             (dx * dz).sum(), dy.square().sum(), (dy * dz).sum(), dz.square().sum(), w.sum()};
        std::copy(v, v + 10, mo.s);
      }
#endif
      const float sx = mo.s[0], sy = mo.s[1], sz = mo.s[2];
      const float sxx = mo.s[3], sxy = mo.s[4], sxz = mo.s[5];
      const float syy = mo.s[6], syz = mo.s[7], szz = mo.s[8];
      const int count = static_cast<int>(mo.s[9] + 0.5f);
      const Eigen::Vector3d sum(sx, sy, sz);
      Eigen::Matrix3d outer;
      outer << sxx, sxy, sxz, sxy, syy, syz, sxz, syz, szz;
      normalFromMoments(sum, outer, count, p, view, out[i]);
    }
  }
}

template <typename PointT, typename PointNT>
void gridNormals(const pcl::PointCloud<PointT>& input, const pcl::PointCloud<PointT>& surface,
                 const NormalParams& params, pcl::PointCloud<PointNT>& out)
{
  struct BucketsTag;
  detail::CellBuckets& buckets = detail::threadScratch<detail::CellBuckets, BucketsTag>(surface.size());
  buckets.build(surface.size(), params.radius,
                [&](std::size_t i) { return Eigen::Vector3f(surface[i].x, surface[i].y, surface[i].z); });
  struct SoaTag;
  SurfaceSoa& soa = detail::threadScratch<SurfaceSoa, SoaTag>(surface.size());
  const std::size_t bucketed = buckets.numCells() ? static_cast<std::size_t>(buckets.start(buckets.numCells())) : 0;
  soa.x.resize(bucketed), soa.y.resize(bucketed), soa.z.resize(bucketed);
  for (std::size_t m = 0; m < bucketed; ++m)
  {
    const PointT& c = surface[buckets.order()[m]];
    soa.x[m] = c.x, soa.y[m] = c.y, soa.z[m] = c.z;
  }
  const float r2 = static_cast<float>(params.radius * params.radius);
  const Eigen::Vector3f view = input.sensor_origin_.template head<3>();
  for (std::size_t i = 0; i < input.size(); ++i) setNaNNormal(out[i]);
  // Queries grouped by cell: the 27-cell neighbourhood is gathered once per cell into a
  // contiguous array, then every query of that cell scans it.
  const bool same = &input == &surface;
  struct QueryBucketsTag;
  detail::CellBuckets& query_buckets = detail::threadScratch<detail::CellBuckets, QueryBucketsTag>(input.size());
  const detail::CellBuckets* qb = &buckets;
  if (!same)
  {
    query_buckets.build(input.size(), params.radius,
                        [&](std::size_t i) { return Eigen::Vector3f(input[i].x, input[i].y, input[i].z); });
    qb = &query_buckets;
  }
  // Cells are cut into ranges of about equal query counts, a few per thread (a thread takes the
  // next range when it is done). A query's normal depends only on the read-only buckets, so the
  // result is the same for any number of threads.
  const int threads = detail::resolveThreads(params.num_threads);
  const int tasks = threads > 1 ? 4 * threads : 1;
  const std::size_t cells = qb->numCells();
  std::vector<std::size_t> bounds(static_cast<std::size_t>(tasks) + 1, cells);
  bounds[0] = 0;
  const std::size_t queries = cells ? static_cast<std::size_t>(qb->start(cells)) : 0;
  for (std::size_t t = 1, k = 0; t < static_cast<std::size_t>(tasks); ++t)
  {
    while (k < cells && static_cast<std::size_t>(qb->start(k)) < queries * t / tasks) ++k;
    bounds[t] = k;
  }
  detail::parallelFor(threads, tasks,
                      [&](int t)
                      { normalsOfCells(input, buckets, soa, qb, same, r2, view, bounds[t], bounds[t + 1], out); });
}

template <typename PointT, typename PointNT>
void pclNormals(const typename pcl::PointCloud<PointT>::ConstPtr& input,
                const typename pcl::PointCloud<PointT>::ConstPtr& surface, const NormalParams& params,
                pcl::PointCloud<PointNT>& out)
{
  pcl::NormalEstimationOMP<PointT, PointNT> ne(params.num_threads);
  ne.setInputCloud(input);
  if (surface != input) ne.setSearchSurface(surface);
  typename pcl::search::KdTree<PointT>::Ptr tree(new pcl::search::KdTree<PointT>(false));
  ne.setSearchMethod(tree);
  if (params.method == "knn")
    ne.setKSearch(params.k);
  else
    ne.setRadiusSearch(params.radius);
  const Eigen::Vector4f& o = input->sensor_origin_;
  ne.setViewPoint(o[0], o[1], o[2]);
  pcl::PointCloud<PointNT> normals;
  ne.compute(normals);  // writes only normal_x/y/z and curvature of the output type
  for (std::size_t i = 0; i < out.size() && i < normals.size(); ++i)
  {
    out[i].normal_x = normals[i].normal_x;
    out[i].normal_y = normals[i].normal_y;
    out[i].normal_z = normals[i].normal_z;
    out[i].curvature = normals[i].curvature;
  }
}

}  // namespace

template <typename PointT>
void estimateNormals(const pcl::PointCloud<PointT>& input, const NormalParams& params,
                     pcl::PointCloud<typename WithNormal<PointT>::type>& out, const pcl::PointCloud<PointT>* surface)
{
  using PointNT = typename WithNormal<PointT>::type;
  validate(params);
  out.clear();
  out.header = input.header;
  out.sensor_origin_ = input.sensor_origin_;
  out.sensor_orientation_ = input.sensor_orientation_;
  out.resize(input.size());
  out.width = input.width;
  out.height = input.height;
  out.is_dense = false;
  for (std::size_t i = 0; i < input.size(); ++i) detail::copyPayload(input[i], out[i]);
  if (input.empty()) return;
  const pcl::PointCloud<PointT>& surf = (surface && params.use_full_resolution_surface) ? *surface : input;
  if (params.method == "grid")
  {
    gridNormals(input, surf, params, out);
    return;
  }
  // kd-tree methods: PCL wants shared pointers; wrap without copying or owning.
  typename pcl::PointCloud<PointT>::ConstPtr in_ptr(&input, [](const pcl::PointCloud<PointT>*) {});
  typename pcl::PointCloud<PointT>::ConstPtr surf_ptr(&surf, [](const pcl::PointCloud<PointT>*) {});
  if (&surf == &input) surf_ptr = in_ptr;
  pclNormals<PointT, PointNT>(in_ptr, surf_ptr, params, out);
}

#define TABLETOP_INSTANTIATE(T)                                                    \
  template void estimateNormals<T>(const pcl::PointCloud<T>&, const NormalParams&, \
                                   pcl::PointCloud<typename WithNormal<T>::type>&, const pcl::PointCloud<T>*);
TABLETOP_FOR_INPUT_TYPES(TABLETOP_INSTANTIATE)
#undef TABLETOP_INSTANTIATE

}  // namespace tabletop
