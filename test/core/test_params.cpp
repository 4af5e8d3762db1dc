#include <gtest/gtest.h>
#include <tabletop_segmentation/params.h>

#include <cstdio>
#include <fstream>
#include <set>

namespace
{

std::string errorOf(const std::function<void()>& f)
{
  try
  {
    f();
  }
  catch (const tabletop::InvalidParameter& e)
  {
    return e.what();
  }
  return "";
}

std::string writeTemp(const std::string& text)
{
  char name[] = "/tmp/tabletop_params_XXXXXX";
  const int fd = mkstemp(name);
  EXPECT_GE(fd, 0);
  close(fd);
  std::ofstream(name) << text;
  return name;
}

}  // namespace

TEST(Params, DefaultsAreValid)
{
  tabletop::PipelineParams p;
  EXPECT_NO_THROW(tabletop::validate(p));
}

TEST(Params, NegativeLeafNamesFieldValueAndRange)
{
  tabletop::PipelineParams p;
  p.voxel_grid.leaf_x = -0.01;
  const std::string e = errorOf([&] { tabletop::validate(p); });
  EXPECT_NE(e.find("voxel_grid.leaf_x"), std::string::npos) << e;
  EXPECT_NE(e.find("-0.01"), std::string::npos) << e;
  EXPECT_NE(e.find("[0.001, 1]"), std::string::npos) << e;
}

TEST(Params, HeightMinAboveHeightMaxIsRefused)
{
  tabletop::PrismParams p;
  p.height_min = 0.5;
  p.height_max = 0.1;
  const std::string e = errorOf([&] { tabletop::validate(p); });
  EXPECT_NE(e.find("prism.height_min"), std::string::npos) << e;
  EXPECT_NE(e.find("height_max"), std::string::npos) << e;
}

TEST(Params, ZeroToleranceIsRefused)
{
  tabletop::ClusterParams p;
  p.tolerance = 0.0;
  EXPECT_NE(errorOf([&] { tabletop::validate(p); }).find("clusters.tolerance"), std::string::npos);
}

TEST(Params, NonFiniteAndBadChoiceAreRefused)
{
  tabletop::PlaneParams p;
  p.distance_threshold = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(errorOf([&] { tabletop::validate(p); }).find("plane.distance_threshold"), std::string::npos);
  tabletop::PlaneParams q;
  q.axis_mode = "sideways";
  EXPECT_NE(errorOf([&] { tabletop::validate(q); }).find("auto|fixed"), std::string::npos);
  tabletop::PlaneParams z;
  z.axis_x = z.axis_y = z.axis_z = 0;
  EXPECT_NE(errorOf([&] { tabletop::validate(z); }).find("zero vector"), std::string::npos);
  tabletop::CropParams c;
  c.min_z = 2;
  c.max_z = 1;
  EXPECT_NE(errorOf([&] { tabletop::validate(c); }).find("crop.min_z"), std::string::npos);
}

TEST(Params, SetParameterParsesAndRejects)
{
  tabletop::PipelineParams p;
  tabletop::setParameter(p, "clusters", "tolerance", "0.015");
  EXPECT_DOUBLE_EQ(p.clusters.tolerance, 0.015);
  tabletop::setParameter(p, "plane", "max_iterations", "77");
  EXPECT_EQ(p.plane.max_iterations, 77);
  tabletop::setParameter(p, "crop", "negative", "true");
  EXPECT_TRUE(p.crop.negative);
  tabletop::setParameter(p, "normals", "method", "knn");
  EXPECT_EQ(p.normals.method, "knn");
  EXPECT_NE(errorOf([&] { tabletop::setParameter(p, "clusters", "tolerance", "abc"); }).find("not a number"),
            std::string::npos);
  EXPECT_NE(errorOf([&] { tabletop::setParameter(p, "plane", "max_iterations", "1.5"); }).find("not an integer"),
            std::string::npos);
  EXPECT_NE(errorOf([&] { tabletop::setParameter(p, "clusters", "nope", "1"); }).find("unknown parameter"),
            std::string::npos);
  EXPECT_NE(errorOf([&] { tabletop::setParameter(p, "nostage", "x", "1"); }).find("unknown stage"), std::string::npos);
}

TEST(Params, TableListsEveryStageWithDefaults)
{
  const auto rows = tabletop::parameterTable();
  std::set<std::string> stages;
  bool saw_leaf = false;
  for (const auto& r : rows)
  {
    stages.insert(r.stage);
    if (r.stage == "voxel_grid" && std::string(r.info.name) == "leaf_x")
    {
      saw_leaf = true;
      EXPECT_EQ(r.kind, "double");
      EXPECT_DOUBLE_EQ(std::stod(r.default_value), tabletop::VoxelGridParams().leaf_x);
    }
  }
  EXPECT_TRUE(saw_leaf);
  EXPECT_EQ(stages, (std::set<std::string>{"voxel_grid", "crop", "normals", "plane", "hull", "prism", "clusters"}));
}

TEST(Params, YamlOverridesDefaultsAndValidates)
{
  const std::string f =
      writeTemp("tabletop:\n  lazy: false\n  clusters:\n    tolerance: 0.03\n  prism:\n    height_max: 0.4\n");
  const tabletop::PipelineParams p = tabletop::loadParamsYaml(f);
  EXPECT_DOUBLE_EQ(p.clusters.tolerance, 0.03);
  EXPECT_DOUBLE_EQ(p.prism.height_max, 0.4);
  EXPECT_DOUBLE_EQ(p.prism.height_min, tabletop::PrismParams().height_min);
  std::remove(f.c_str());

  const std::string bad = writeTemp("voxel_grid:\n  leaf_x: -1\n");
  EXPECT_THROW(tabletop::loadParamsYaml(bad), tabletop::InvalidParameter);
  std::remove(bad.c_str());
  const std::string typo = writeTemp("clusters:\n  tolerence: 0.1\n");
  EXPECT_THROW(tabletop::loadParamsYaml(typo), tabletop::InvalidParameter);
  std::remove(typo.c_str());
  const std::string garbage = writeTemp("clusters: [1, 2\n");
  EXPECT_THROW(tabletop::loadParamsYaml(garbage), std::runtime_error);
  std::remove(garbage.c_str());
  EXPECT_THROW(tabletop::loadParamsYaml("/nonexistent/file.yaml"), std::runtime_error);
}

// A misspelt key is refused with the keys that exist, and so is a misspelt stage section (its values
// would otherwise be ignored); top-level scalars (the nodelets' own settings) are not the core's.
TEST(Params, YamlMisspeltKeysRefusedWithTheKnownKeys)
{
  const std::string typo = writeTemp("clusters:\n  tolerence: 0.1\n");
  const std::string why = errorOf([&] { tabletop::loadParamsYaml(typo); });
  std::remove(typo.c_str());
  EXPECT_NE(why.find("tolerence"), std::string::npos) << why;
  EXPECT_NE(why.find("tolerance, min_cluster_size"), std::string::npos) << "the known keys must be listed: " << why;

  const std::string stage = writeTemp("cluster:\n  tolerance: 0.1\n");
  const std::string why_stage = errorOf([&] { tabletop::loadParamsYaml(stage); });
  std::remove(stage.c_str());
  EXPECT_NE(why_stage.find("'cluster' is not a stage"), std::string::npos) << why_stage;
  EXPECT_NE(why_stage.find("clusters"), std::string::npos) << why_stage;

  const std::string scalars = writeTemp("lazy: false\npoint_type: xyz\nclusters:\n  tolerance: 0.03\n");
  EXPECT_DOUBLE_EQ(tabletop::loadParamsYaml(scalars).clusters.tolerance, 0.03);
  std::remove(scalars.c_str());
}
