#include <pcl/features/normal_3d.h>
#include <pcl/search/kdtree.h>
#include <pcl/surface/gp3.h>
#include <tabletop_segmentation/mesh.h>

#include <algorithm>
#include <cmath>

#include "point_access.h"

namespace tabletop
{
namespace
{

constexpr int32_t kNotObject = -1;
constexpr int32_t kUnused = -2;  // an object pixel not yet a vertex of the mesh

/// The pixel grid mesh of one object. `vertex_of` has one entry per input point, kNotObject
/// everywhere but this object's points (which the caller sets to kUnused); it is returned so.
template <typename PointT>
TriangleMesh gridMesh(const pcl::PointCloud<PointT>& input, const std::vector<int>& indices, const MeshParams& params,
                      std::vector<int32_t>& vertex_of)
{
  TriangleMesh mesh;
  const std::size_t w = input.width, h = input.height;
  const std::size_t s = static_cast<std::size_t>(std::max(1, params.pixel_step));
  const float max_sq = params.max_edge * params.max_edge;
  auto pos = [&](std::size_t i) { return Eigen::Vector3f(input[i].x, input[i].y, input[i].z); };
  auto vertex = [&](std::size_t i) -> uint32_t
  {
    if (vertex_of[i] == kUnused)
    {
      vertex_of[i] = static_cast<int32_t>(mesh.vertices.size());
      mesh.vertices.push_back(pos(i));
    }
    return static_cast<uint32_t>(vertex_of[i]);
  };
  auto triangle = [&](std::size_t a, std::size_t b, std::size_t c)
  {
    const Eigen::Vector3f pa = pos(a), pb = pos(b), pc = pos(c);
    if ((pa - pb).squaredNorm() > max_sq || (pb - pc).squaredNorm() > max_sq || (pc - pa).squaredNorm() > max_sq)
      return;
    mesh.triangles.push_back({vertex(a), vertex(b), vertex(c)});
  };
  for (int idx : indices)
  {
    const std::size_t a = static_cast<std::size_t>(idx);
    const std::size_t row = a / w, col = a % w;
    if (row % s || col % s || row + s >= h || col + s >= w) continue;
    // a b / c d in the image; (a c b) and (b c d) are counter-clockwise seen from the sensor.
    const std::size_t b = a + s, c = a + s * w, d = c + s;
    const bool hb = vertex_of[b] != kNotObject, hc = vertex_of[c] != kNotObject, hd = vertex_of[d] != kNotObject;
    if (hb && hc && hd)
    {
      triangle(a, c, b);
      triangle(b, c, d);
    }
    else if (hb && hc)
      triangle(a, c, b);
    else if (hc && hd)
      triangle(a, c, d);
    else if (hb && hd)
      triangle(a, d, b);
  }
  // The quads whose top-left pixel is not the object's but whose three other corners are.
  for (int idx : indices)
  {
    const std::size_t d = static_cast<std::size_t>(idx);
    const std::size_t row = d / w, col = d % w;
    if (row % s || col % s || row < s || col < s) continue;
    const std::size_t a = d - s * w - s, b = a + s, c = d - s;
    if (vertex_of[a] == kNotObject && vertex_of[b] != kNotObject && vertex_of[c] != kNotObject) triangle(b, c, d);
  }
  return mesh;
}

/// Greedy projection triangulation of the object's points (normals from their neighbourhood,
/// facing the cloud's sensor origin); the vertices not in any triangle are dropped.
template <typename PointT>
TriangleMesh reconstruct(const pcl::PointCloud<PointT>& input, const std::vector<int>& indices,
                         const MeshParams& params)
{
  TriangleMesh mesh;
  auto xyz = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  const std::size_t stride =
      std::max<std::size_t>(1, indices.size() / static_cast<std::size_t>(std::max(3, params.max_points)));
  for (std::size_t m = 0; m < indices.size(); m += stride)
  {
    const std::size_t i = static_cast<std::size_t>(indices[m]);
    if (i < input.size() && detail::finiteXYZ(input[i]))
      xyz->push_back(pcl::PointXYZ(input[i].x, input[i].y, input[i].z));
  }
  if (xyz->size() < 3) return mesh;
  auto tree = std::make_shared<pcl::search::KdTree<pcl::PointXYZ>>();
  tree->setInputCloud(xyz);
  pcl::NormalEstimation<pcl::PointXYZ, pcl::Normal> ne;
  ne.setInputCloud(xyz);
  ne.setSearchMethod(tree);
  ne.setRadiusSearch(params.search_radius);
  const Eigen::Vector4f origin = input.sensor_origin_;
  ne.setViewPoint(origin.x(), origin.y(), origin.z());
  pcl::PointCloud<pcl::Normal> normals;
  ne.compute(normals);
  auto with_normals = std::make_shared<pcl::PointCloud<pcl::PointNormal>>();
  for (std::size_t i = 0; i < xyz->size(); ++i)
  {
    if (!std::isfinite(normals[i].normal_x))
      continue;  // too few neighbours for a normal: the point cannot be placed in the surface
    pcl::PointNormal p;
    p.x = (*xyz)[i].x, p.y = (*xyz)[i].y, p.z = (*xyz)[i].z;
    p.normal_x = normals[i].normal_x, p.normal_y = normals[i].normal_y, p.normal_z = normals[i].normal_z;
    with_normals->push_back(p);
  }
  if (with_normals->size() < 3) return mesh;
  auto tree_n = std::make_shared<pcl::search::KdTree<pcl::PointNormal>>();
  tree_n->setInputCloud(with_normals);
  pcl::GreedyProjectionTriangulation<pcl::PointNormal> gp3;
  gp3.setSearchRadius(params.search_radius);
  gp3.setMu(2.5);
  gp3.setMaximumNearestNeighbors(100);
  gp3.setMaximumSurfaceAngle(M_PI / 4);
  gp3.setMinimumAngle(M_PI / 18);
  gp3.setMaximumAngle(2 * M_PI / 3);
  gp3.setNormalConsistency(false);
  gp3.setInputCloud(with_normals);
  gp3.setSearchMethod(tree_n);
  std::vector<pcl::Vertices> polygons;
  gp3.reconstruct(polygons);
  std::vector<int32_t> vertex_of(with_normals->size(), -1);
  for (const auto& poly : polygons)
  {
    if (poly.vertices.size() != 3) continue;
    std::array<uint32_t, 3> t;
    for (int k = 0; k < 3; ++k)
    {
      const uint32_t v = poly.vertices[k];
      if (vertex_of[v] < 0)
      {
        vertex_of[v] = static_cast<int32_t>(mesh.vertices.size());
        const auto& p = (*with_normals)[v];
        mesh.vertices.emplace_back(p.x, p.y, p.z);
      }
      t[k] = static_cast<uint32_t>(vertex_of[v]);
    }
    mesh.triangles.push_back(t);
  }
  return mesh;
}

bool organized(std::size_t size, uint32_t width, uint32_t height)
{
  return height > 1 && width > 1 && std::size_t(width) * height == size;
}

}  // namespace

template <typename PointT>
std::vector<TriangleMesh> objectMeshes(const pcl::PointCloud<PointT>& input, const std::vector<ObjectInfo>& objects,
                                       const MeshParams& params)
{
  std::vector<TriangleMesh> out(objects.size());
  if (!organized(input.size(), input.width, input.height))
  {
    for (std::size_t k = 0; k < objects.size(); ++k) out[k] = reconstruct(input, objects[k].indices, params);
    return out;
  }
  std::vector<int32_t> vertex_of(input.size(), kNotObject);
  for (std::size_t k = 0; k < objects.size(); ++k)
  {
    std::vector<int> valid;
    valid.reserve(objects[k].indices.size());
    for (int i : objects[k].indices)
      if (i >= 0 && std::size_t(i) < input.size() && detail::finiteXYZ(input[std::size_t(i)]))
      {
        valid.push_back(i);
        vertex_of[std::size_t(i)] = kUnused;
      }
    out[k] = gridMesh(input, valid, params, vertex_of);
    for (int i : valid) vertex_of[std::size_t(i)] = kNotObject;
  }
  return out;
}

template <typename PointT>
TriangleMesh objectMesh(const pcl::PointCloud<PointT>& input, const std::vector<int>& indices, const MeshParams& params)
{
  ObjectInfo o;
  o.indices = indices;
  return objectMeshes(input, std::vector<ObjectInfo>{o}, params).front();
}

#define TABLETOP_INSTANTIATE(T)                                                                                 \
  template TriangleMesh objectMesh<T>(const pcl::PointCloud<T>&, const std::vector<int>&, const MeshParams&);   \
  template std::vector<TriangleMesh> objectMeshes<T>(const pcl::PointCloud<T>&, const std::vector<ObjectInfo>&, \
                                                     const MeshParams&);
TABLETOP_FOR_ALL_TYPES(TABLETOP_INSTANTIATE)
#undef TABLETOP_INSTANTIATE

}  // namespace tabletop
