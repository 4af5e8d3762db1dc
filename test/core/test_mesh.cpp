// Object meshes on a generated scene: the pixel-grid mesh of the organized cloud and the greedy
// projection triangulation of the same points unorganized both lie on the object's points.
#include <gtest/gtest.h>
#include <pcl/kdtree/kdtree_flann.h>
#include <tabletop_segmentation/mesh.h>
#include <tabletop_segmentation/pipeline.h>

#include <cmath>

#include "generated_scene.h"
#include "scene/scene_generator.h"

namespace
{

struct Fixture
{
  pcl::PointCloud<pcl::PointXYZRGB> cloud;
  tabletop::PipelineResult<pcl::PointXYZRGB> result;
};

const Fixture& fixture()
{
  static const Fixture f = []
  {
    Fixture f;
    std::vector<uint32_t> gt;
    f.cloud = tabletop_test::colorCloud(tabletop::scene::generateScene(3).cloud, gt);
    tabletop::TabletopPipeline().process(f.cloud, f.result);
    return f;
  }();
  return f;
}

/// Largest distance (m) from the mesh's vertices and its triangles' centroids to the object's points.
double farthestFromPoints(const pcl::PointCloud<pcl::PointXYZRGB>& cloud, const std::vector<int>& indices,
                          const tabletop::TriangleMesh& mesh)
{
  auto pts = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  for (int i : indices) pts->push_back(pcl::PointXYZ(cloud[i].x, cloud[i].y, cloud[i].z));
  pcl::KdTreeFLANN<pcl::PointXYZ> tree;
  tree.setInputCloud(pts);
  std::vector<int> k(1);
  std::vector<float> d(1);
  double worst = 0.0;
  auto probe = [&](const Eigen::Vector3f& v)
  {
    tree.nearestKSearch(pcl::PointXYZ(v.x(), v.y(), v.z()), 1, k, d);
    worst = std::max(worst, std::sqrt(double(d[0])));
  };
  for (const auto& v : mesh.vertices) probe(v);
  for (const auto& t : mesh.triangles) probe((mesh.vertices[t[0]] + mesh.vertices[t[1]] + mesh.vertices[t[2]]) / 3.f);
  return worst;
}

}  // namespace

TEST(Mesh, OrganizedGridMeshLiesOnTheObjectAndFacesTheSensor)
{
  const Fixture& f = fixture();
  ASSERT_GE(f.result.objects.size(), 2u);
  tabletop::MeshParams params;
  const auto meshes = tabletop::objectMeshes(f.cloud, f.result.objects, params);
  ASSERT_EQ(meshes.size(), f.result.objects.size());
  for (std::size_t k = 0; k < meshes.size(); ++k)
  {
    const auto& o = f.result.objects[k];
    const auto& m = meshes[k];
    if (o.point_count < 300) continue;
    ASSERT_FALSE(m.empty()) << "object " << o.label;
    EXPECT_LE(farthestFromPoints(f.cloud, o.indices, m), 0.005) << "object " << o.label;
    // The grid mesh uses the full-resolution points: nearly all of them become vertices.
    EXPECT_GE(m.vertices.size(), 0.9 * o.point_count) << "object " << o.label;
    EXPECT_LE(m.vertices.size(), o.point_count);
    std::size_t facing = 0;
    for (const auto& t : m.triangles)
    {
      const Eigen::Vector3f a = m.vertices[t[0]], b = m.vertices[t[1]], c = m.vertices[t[2]];
      for (float e : {(a - b).norm(), (b - c).norm(), (c - a).norm()}) ASSERT_LE(e, params.max_edge + 1e-6f);
      facing += (b - a).cross(c - a).dot(a) < 0.f;  // the sensor is at the origin
    }
    EXPECT_GE(facing, 0.95 * m.triangles.size()) << "object " << o.label;
  }
  // A coarser grid: about a quarter of the vertices.
  params.pixel_step = 2;
  const auto coarse = tabletop::objectMeshes(f.cloud, f.result.objects, params);
  EXPECT_LT(coarse[0].vertices.size(), 0.35 * meshes[0].vertices.size());
  EXPECT_GT(coarse[0].vertices.size(), 0.15 * meshes[0].vertices.size());
}

TEST(Mesh, UnorganizedReconstructionLiesOnTheObject)
{
  const Fixture& f = fixture();
  ASSERT_GE(f.result.objects.size(), 1u);
  // The same points as an unorganized cloud (height 1), the object's indices remapped.
  pcl::PointCloud<pcl::PointXYZRGB> flat;
  std::vector<int> remap(f.cloud.size(), -1);
  for (std::size_t i = 0; i < f.cloud.size(); ++i)
    if (std::isfinite(f.cloud[i].z))
    {
      remap[i] = static_cast<int>(flat.size());
      flat.push_back(f.cloud[i]);
    }
  ASSERT_EQ(flat.height, 1u);
  const auto& o = f.result.objects.front();  // the largest
  std::vector<int> indices;
  for (int i : o.indices) indices.push_back(remap[i]);
  const tabletop::TriangleMesh m = tabletop::objectMesh(flat, indices);
  ASSERT_FALSE(m.empty());
  EXPECT_GE(m.vertices.size(), 0.5 * indices.size());
  EXPECT_LE(farthestFromPoints(flat, indices, m), 0.005);
  for (const auto& t : m.triangles)
    for (int j = 0; j < 3; ++j) ASSERT_LT(t[j], m.vertices.size());
}

TEST(Mesh, TooFewPointsGiveAnEmptyMesh)
{
  pcl::PointCloud<pcl::PointXYZ> cloud;
  cloud.push_back(pcl::PointXYZ(0.f, 0.f, 1.f));
  cloud.push_back(pcl::PointXYZ(0.01f, 0.f, 1.f));
  EXPECT_TRUE(tabletop::objectMesh(cloud, {0, 1}).empty());
  EXPECT_TRUE(tabletop::objectMesh(cloud, {}).empty());
  cloud.width = 1;
  cloud.height = 2;  // organized 1x2: no 2x2 block
  EXPECT_TRUE(tabletop::objectMesh(cloud, {0, 1, 5}).empty());
}
