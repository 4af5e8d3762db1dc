#include <tabletop_segmentation/stages.h>

#include "eigen3.h"
#include "grid.h"
#include "parallel.h"
#include "point_access.h"

#include <pcl/common/eigen.h>
#include <pcl/features/normal_3d_omp.h>
#include <pcl/search/kdtree.h>

#include <limits>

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
  if (n.dot(view - ref) < 0.f)
    n = -n;
  q.normal_x = n[0];
  q.normal_y = n[1];
  q.normal_z = n[2];
  q.curvature = std::max(0.f, eigen_value) / trace;
}

/// Normals of the queries in cells [k0, k1) of qb, from the candidates in `buckets` (the surface).
template <typename PointT, typename PointNT>
void normalsOfCells(const pcl::PointCloud<PointT>& input, const pcl::PointCloud<PointT>& surface,
                    const detail::CellBuckets& buckets, const detail::CellBuckets* qb, bool same, float r2,
                    const Eigen::Vector3f& view, std::size_t k0, std::size_t k1, pcl::PointCloud<PointNT>& out)
{
  struct CandTag;
  std::vector<int32_t>& cand = detail::threadScratch<std::vector<int32_t>, CandTag>();
  struct Arrays
  {
    Eigen::ArrayXf cx, cy, cz, dx, dy, dz, w;
  };
  struct ArraysTag;
  Arrays& arrays = detail::threadScratch<Arrays, ArraysTag>();
  Eigen::ArrayXf &cx = arrays.cx, &cy = arrays.cy, &cz = arrays.cz;
  Eigen::ArrayXf &dx = arrays.dx, &dy = arrays.dy, &dz = arrays.dz, &w = arrays.w;  // scratch, sized per cell
#if defined(__SSE2__)
  (void)dx, (void)dy, (void)dz, (void)w;
#endif
  for (std::size_t k = k0; k < k1; ++k)
  {
    cand.clear();
    if (same)
      buckets.gatherAround(k, cand);
    else
    {
      const int32_t first = qb->order()[qb->start(k)];
      buckets.forNeighbourCells(Eigen::Vector3f(input[first].x, input[first].y, input[first].z),
                                [&](int j) { cand.push_back(j); });
    }
    const Eigen::Index nc = static_cast<Eigen::Index>(cand.size());
#if defined(__SSE2__)
    // Padded to whole SSE packets with far-away points (outside any radius, so weight 0).
    const Eigen::Index np = (nc + 3) & ~Eigen::Index(3);
    cx.resize(np), cy.resize(np), cz.resize(np);
    for (Eigen::Index m = 0; m < nc; ++m)
    {
      const PointT& c = surface[cand[m]];
      cx[m] = c.x, cy[m] = c.y, cz[m] = c.z;
    }
    for (Eigen::Index m = nc; m < np; ++m)
      cx[m] = cy[m] = cz[m] = 1e30f;
#else
    cx.resize(nc), cy.resize(nc), cz.resize(nc);
    dx.resize(nc), dy.resize(nc), dz.resize(nc), w.resize(nc);
    for (Eigen::Index m = 0; m < nc; ++m)
    {
      const PointT& c = surface[cand[m]];
      cx[m] = c.x, cy[m] = c.y, cz[m] = c.z;
    }
#endif
    for (int32_t m = qb->start(k); m < qb->start(k + 1); ++m)
    {
      const int32_t i = qb->order()[m];
      const Eigen::Vector3f p(input[i].x, input[i].y, input[i].z);
      // Moments relative to the query point (small numbers: float is exact enough); the radius
      // test is a 0/1 weight, so the loop has no branch.
#if defined(__SSE2__)
      // One pass over the candidates with all ten sums in registers (Eigen's expressions below
      // make one pass per sum: measured 1.6x more instructions for this stage).
      const __m128 qx = _mm_set1_ps(p.x()), qy = _mm_set1_ps(p.y()), qz = _mm_set1_ps(p.z());
      const __m128 radius2 = _mm_set1_ps(r2), one = _mm_set1_ps(1.f);
      __m128 ax = _mm_setzero_ps(), ay = ax, az = ax, axx = ax, axy = ax, axz = ax, ayy = ax, ayz = ax, azz = ax,
             an = ax;
      for (Eigen::Index j = 0; j < np; j += 4)
      {
        __m128 ex = _mm_sub_ps(_mm_loadu_ps(&cx[j]), qx);
        __m128 ey = _mm_sub_ps(_mm_loadu_ps(&cy[j]), qy);
        __m128 ez = _mm_sub_ps(_mm_loadu_ps(&cz[j]), qz);
        const __m128 d2 = _mm_add_ps(_mm_add_ps(_mm_mul_ps(ex, ex), _mm_mul_ps(ey, ey)), _mm_mul_ps(ez, ez));
        const __m128 in = _mm_cmple_ps(d2, radius2);
        ex = _mm_and_ps(in, ex);
        ey = _mm_and_ps(in, ey);
        ez = _mm_and_ps(in, ez);
        ax = _mm_add_ps(ax, ex);
        ay = _mm_add_ps(ay, ey);
        az = _mm_add_ps(az, ez);
        axx = _mm_add_ps(axx, _mm_mul_ps(ex, ex));
        axy = _mm_add_ps(axy, _mm_mul_ps(ex, ey));
        axz = _mm_add_ps(axz, _mm_mul_ps(ex, ez));
        ayy = _mm_add_ps(ayy, _mm_mul_ps(ey, ey));
        ayz = _mm_add_ps(ayz, _mm_mul_ps(ey, ez));
        azz = _mm_add_ps(azz, _mm_mul_ps(ez, ez));
        an = _mm_add_ps(an, _mm_and_ps(in, one));
      }
      auto hsum = [](__m128 v) {
        alignas(16) float f[4];
        _mm_store_ps(f, v);
        return (f[0] + f[1]) + (f[2] + f[3]);
      };
      const float sx = hsum(ax), sy = hsum(ay), sz = hsum(az);
      const float sxx = hsum(axx), sxy = hsum(axy), sxz = hsum(axz);
      const float syy = hsum(ayy), syz = hsum(ayz), szz = hsum(azz);
      const int count = static_cast<int>(hsum(an) + 0.5f);
#else
      dx = cx - p.x();
      dy = cy - p.y();
      dz = cz - p.z();
      w = ((dx.square() + dy.square() + dz.square()) <= r2).template cast<float>();
      dx *= w;  // from here on dx, dy, dz are the weighted offsets (0 outside the radius)
      dy *= w;
      dz *= w;
      const float sx = dx.sum(), sy = dy.sum(), sz = dz.sum();
      const float sxx = dx.square().sum(), sxy = (dx * dy).sum(), sxz = (dx * dz).sum();
      const float syy = dy.square().sum(), syz = (dy * dz).sum(), szz = dz.square().sum();
      const int count = static_cast<int>(w.sum() + 0.5f);
#endif
      const Eigen::Vector3d sum(sx, sy, sz);
      Eigen::Matrix3d outer;
      outer << sxx, sxy, sxz, sxy, syy, syz, sxz, syz, szz;
      normalFromMoments(sum, outer, count, p, view, out[i]);
    }
  }
}

template <typename PointT, typename PointNT>
void gridNormals(const pcl::PointCloud<PointT>& input, const pcl::PointCloud<PointT>& surface, const NormalParams& params,
                 pcl::PointCloud<PointNT>& out)
{
  struct BucketsTag;
  detail::CellBuckets& buckets = detail::threadScratch<detail::CellBuckets, BucketsTag>();
  buckets.build(surface.size(), params.radius,
                [&](std::size_t i) { return Eigen::Vector3f(surface[i].x, surface[i].y, surface[i].z); });
  const float r2 = static_cast<float>(params.radius * params.radius);
  const Eigen::Vector3f view = input.sensor_origin_.template head<3>();
  for (std::size_t i = 0; i < input.size(); ++i)
    setNaNNormal(out[i]);
  // Queries grouped by cell: the 27-cell neighbourhood is gathered once per cell into a
  // contiguous array, then every query of that cell scans it.
  const bool same = &input == &surface;
  struct QueryBucketsTag;
  detail::CellBuckets& query_buckets = detail::threadScratch<detail::CellBuckets, QueryBucketsTag>();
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
    while (k < cells && static_cast<std::size_t>(qb->start(k)) < queries * t / tasks)
      ++k;
    bounds[t] = k;
  }
  detail::parallelFor(threads, tasks, [&](int t) {
    normalsOfCells(input, surface, buckets, qb, same, r2, view, bounds[t], bounds[t + 1], out);
  });
}

template <typename PointT, typename PointNT>
void pclNormals(const typename pcl::PointCloud<PointT>::ConstPtr& input,
                const typename pcl::PointCloud<PointT>::ConstPtr& surface, const NormalParams& params,
                pcl::PointCloud<PointNT>& out)
{
  pcl::NormalEstimationOMP<PointT, PointNT> ne(params.num_threads);
  ne.setInputCloud(input);
  if (surface != input)
    ne.setSearchSurface(surface);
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
  for (std::size_t i = 0; i < input.size(); ++i)
    detail::copyPayload(input[i], out[i]);
  if (input.empty())
    return;
  const pcl::PointCloud<PointT>& surf = (surface && params.use_full_resolution_surface) ? *surface : input;
  if (params.method == "grid")
  {
    gridNormals(input, surf, params, out);
    return;
  }
  // kd-tree methods: PCL wants shared pointers; wrap without copying or owning.
  typename pcl::PointCloud<PointT>::ConstPtr in_ptr(&input, [](const pcl::PointCloud<PointT>*) {});
  typename pcl::PointCloud<PointT>::ConstPtr surf_ptr(&surf, [](const pcl::PointCloud<PointT>*) {});
  if (&surf == &input)
    surf_ptr = in_ptr;
  pclNormals<PointT, PointNT>(in_ptr, surf_ptr, params, out);
}

#define TABLETOP_INSTANTIATE(T)                                                                  \
  template void estimateNormals<T>(const pcl::PointCloud<T>&, const NormalParams&,             \
                                   pcl::PointCloud<typename WithNormal<T>::type>&, const pcl::PointCloud<T>*);
TABLETOP_FOR_INPUT_TYPES(TABLETOP_INSTANTIATE)
#undef TABLETOP_INSTANTIATE

}  // namespace tabletop
