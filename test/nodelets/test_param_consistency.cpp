// config/tabletop.yaml, the generated dynamic_reconfigure configs (cfg/*.cfg) and the core's
// parameterTable() must agree: the same parameters per stage, the same defaults, the same ranges.
#include <gtest/gtest.h>
#include <tabletop_segmentation/ClustersConfig.h>
#include <tabletop_segmentation/CropConfig.h>
#include <tabletop_segmentation/HullConfig.h>
#include <tabletop_segmentation/MeshConfig.h>
#include <tabletop_segmentation/NormalsConfig.h>
#include <tabletop_segmentation/OutlierRemovalConfig.h>
#include <tabletop_segmentation/PassthroughConfig.h>
#include <tabletop_segmentation/PlaneConfig.h>
#include <tabletop_segmentation/PrimitivesConfig.h>
#include <tabletop_segmentation/PrismConfig.h>
#include <tabletop_segmentation/TrackConfig.h>
#include <tabletop_segmentation/VoxelGridConfig.h>
#include <tabletop_segmentation/params.h>
#include <tabletop_segmentation/steps.h>
#include <yaml-cpp/yaml.h>

#include <map>
#include <set>

#include "nodelets/params_ros.h"

namespace
{

/// name -> value as double (bools 0/1); strings in a separate map.
struct Flat
{
  std::map<std::string, double> numbers;
  std::map<std::string, std::string> strings;
};

Flat flatten(const dynamic_reconfigure::Config& c)
{
  Flat f;
  for (const auto& b : c.bools) f.numbers[b.name] = b.value ? 1.0 : 0.0;
  for (const auto& i : c.ints) f.numbers[i.name] = i.value;
  for (const auto& d : c.doubles) f.numbers[d.name] = d.value;
  for (const auto& s : c.strs) f.strings[s.name] = s.value;
  return f;
}

std::vector<tabletop::ParamRow> rowsOf(const std::string& stage)
{
  std::vector<tabletop::ParamRow> rows;
  for (const auto& r : tabletop::parameterTable())
    if (r.stage == stage) rows.push_back(r);
  return rows;
}

template <class ConfigT>
void checkStage(const std::string& stage)
{
  SCOPED_TRACE(stage);
  const auto rows = rowsOf(stage);
  ASSERT_FALSE(rows.empty());
  dynamic_reconfigure::Config dflt, min, max;
  ConfigT::__getDefault__().__toMessage__(dflt);
  ConfigT::__getMin__().__toMessage__(min);
  ConfigT::__getMax__().__toMessage__(max);
  const Flat d = flatten(dflt), lo = flatten(min), hi = flatten(max);
  EXPECT_EQ(d.numbers.size() + d.strings.size(), rows.size()) << "the .cfg and the core list different parameters";

  const YAML::Node yaml = YAML::LoadFile(std::string(TABLETOP_SOURCE_DIR) + "/config/tabletop.yaml");
  ASSERT_TRUE(yaml[stage]) << "config/tabletop.yaml has no section " << stage;
  EXPECT_EQ(yaml[stage].size(), rows.size()) << "config/tabletop.yaml lists different parameters";

  for (const auto& r : rows)
  {
    const std::string name = r.info.name;
    SCOPED_TRACE(name);
    const YAML::Node y = yaml[stage][name];
    ASSERT_TRUE(y) << "missing in config/tabletop.yaml";
    if (r.kind == "string")
    {
      ASSERT_TRUE(d.strings.count(name)) << "missing in the .cfg";
      EXPECT_EQ(d.strings.at(name), r.default_value);
      EXPECT_EQ(y.as<std::string>(), r.default_value);
      continue;
    }
    ASSERT_TRUE(d.numbers.count(name)) << "missing in the .cfg";
    const double core = r.kind == "bool" ? (r.default_value == "true" ? 1.0 : 0.0) : std::stod(r.default_value);
    EXPECT_DOUBLE_EQ(d.numbers.at(name), core) << "cfg default";
    const double from_yaml = r.kind == "bool" ? (y.as<bool>() ? 1.0 : 0.0) : y.as<double>();
    EXPECT_DOUBLE_EQ(from_yaml, core) << "yaml default";
    if (r.kind != "bool")
    {
      EXPECT_DOUBLE_EQ(lo.numbers.at(name), r.info.min) << "cfg min";
      EXPECT_DOUBLE_EQ(hi.numbers.at(name), r.info.max) << "cfg max";
    }
  }
}

/// A step type outside the default list (no section in config/tabletop.yaml): its .cfg against the
/// core's parameters, name by name, default and range.
template <class ConfigT>
void checkStepType(tabletop::StepType type)
{
  SCOPED_TRACE(tabletop::stepTypeInfo(type).name);
  dynamic_reconfigure::Config dflt, min, max;
  ConfigT::__getDefault__().__toMessage__(dflt);
  ConfigT::__getMin__().__toMessage__(min);
  ConfigT::__getMax__().__toMessage__(max);
  const Flat d = flatten(dflt), lo = flatten(min), hi = flatten(max);
  std::size_t fields = 0;
  std::visit(
      [&](auto p)
      {
        p.visit(
            [&](auto& field, const tabletop::ParamInfo& info)
            {
              using T = std::decay_t<decltype(field)>;
              ++fields;
              SCOPED_TRACE(info.name);
              if constexpr (std::is_same_v<T, std::string>)
              {
                ASSERT_TRUE(d.strings.count(info.name)) << "missing in the .cfg";
                EXPECT_EQ(d.strings.at(info.name), field);
              }
              else
              {
                ASSERT_TRUE(d.numbers.count(info.name)) << "missing in the .cfg";
                EXPECT_DOUBLE_EQ(d.numbers.at(info.name), static_cast<double>(field)) << "cfg default";
                if constexpr (!std::is_same_v<T, bool>)
                {
                  EXPECT_DOUBLE_EQ(lo.numbers.at(info.name), info.min) << "cfg min";
                  EXPECT_DOUBLE_EQ(hi.numbers.at(info.name), info.max) << "cfg max";
                }
              }
            });
      },
      tabletop::defaultStepParams(type));
  EXPECT_EQ(d.numbers.size() + d.strings.size(), fields) << "the .cfg and the core list different parameters";
}

}  // namespace

TEST(ParamConsistency, Passthrough)
{
  checkStepType<tabletop_segmentation::PassthroughConfig>(tabletop::StepType::Passthrough);
}
TEST(ParamConsistency, OutlierRemoval)
{
  checkStepType<tabletop_segmentation::OutlierRemovalConfig>(tabletop::StepType::OutlierRemoval);
}

TEST(ParamConsistency, Primitives)
{
  checkStepType<tabletop_segmentation::PrimitivesConfig>(tabletop::StepType::Primitives);
}
TEST(ParamConsistency, Track)
{
  checkStepType<tabletop_segmentation::TrackConfig>(tabletop::StepType::Track);
}
TEST(ParamConsistency, Mesh)
{
  checkStepType<tabletop_segmentation::MeshConfig>(tabletop::StepType::Mesh);
}

TEST(ParamConsistency, VoxelGrid)
{
  checkStage<tabletop_segmentation::VoxelGridConfig>("voxel_grid");
}
TEST(ParamConsistency, Crop)
{
  checkStage<tabletop_segmentation::CropConfig>("crop");
}
TEST(ParamConsistency, Normals)
{
  checkStage<tabletop_segmentation::NormalsConfig>("normals");
}
TEST(ParamConsistency, Plane)
{
  checkStage<tabletop_segmentation::PlaneConfig>("plane");
}
TEST(ParamConsistency, Hull)
{
  checkStage<tabletop_segmentation::HullConfig>("hull");
}
TEST(ParamConsistency, Prism)
{
  checkStage<tabletop_segmentation::PrismConfig>("prism");
}
TEST(ParamConsistency, Clusters)
{
  checkStage<tabletop_segmentation::ClustersConfig>("clusters");
}

TEST(ParamConsistency, EveryStageHasASection)
{
  const YAML::Node yaml = YAML::LoadFile(std::string(TABLETOP_SOURCE_DIR) + "/config/tabletop.yaml");
  std::set<std::string> stages;
  for (const auto& r : tabletop::parameterTable()) stages.insert(r.stage);
  EXPECT_EQ(stages.size(), yaml.size());
  for (const auto& s : stages) EXPECT_TRUE(yaml[s]) << s;
  // The YAML also loads through the core's own loader.
  EXPECT_NO_THROW(tabletop::loadParamsYaml(std::string(TABLETOP_SOURCE_DIR) + "/config/tabletop.yaml"));
}

// The generic glue: a Config message round-trips through visit() without a hand-written copy,
// and checkRanges names the parameter and its range.
TEST(ParamGlue, ConfigRoundTripAndRangeMessage)
{
  tabletop::PlaneParams p;
  p.distance_threshold = 0.02;
  p.axis_mode = "fixed";
  p.max_iterations = 77;
  dynamic_reconfigure::Config msg;
  tabletop::toConfigMessage(p, msg);
  tabletop_segmentation::PlaneConfig config = tabletop_segmentation::PlaneConfig::__getDefault__();
  ASSERT_TRUE(config.__fromMessage__(msg));
  EXPECT_DOUBLE_EQ(config.distance_threshold, 0.02);
  EXPECT_EQ(config.axis_mode, "fixed");
  EXPECT_EQ(config.max_iterations, 77);
  dynamic_reconfigure::Config back;
  config.__toMessage__(back);
  tabletop::PlaneParams q;
  tabletop::fromConfigMessage(back, q);
  EXPECT_DOUBLE_EQ(q.distance_threshold, 0.02);
  EXPECT_EQ(q.axis_mode, "fixed");
  EXPECT_EQ(q.max_iterations, 77);

  q.distance_threshold = 5.0;
  try
  {
    tabletop::checkRanges(q, "/tabletop/plane/");
    FAIL() << "out of range accepted";
  }
  catch (const tabletop::InvalidParameter& e)
  {
    EXPECT_NE(std::string(e.what()).find("/tabletop/plane/distance_threshold"), std::string::npos) << e.what();
  }
  q.distance_threshold = 0.02;
  q.axis_mode = "sideways";
  EXPECT_THROW(tabletop::checkRanges(q, ""), tabletop::InvalidParameter);
}

int main(int argc, char** argv)
{
  testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
