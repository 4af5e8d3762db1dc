#include <tabletop_segmentation/params.h>
#include <tabletop_segmentation/result_steps.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>
#include <sstream>

namespace tabletop
{
namespace
{

std::string formatNumber(double v)
{
  std::ostringstream s;
  s.precision(10);
  s << v;
  return s.str();
}

[[noreturn]] void fail(const std::string& stage, const char* name, const std::string& value, const std::string& why)
{
  throw InvalidParameter(stage + "." + name + ": " + value + " " + why);
}

/// Range check of every numeric field and choice check of every string field.
struct RangeChecker
{
  std::string stage;
  void operator()(const bool&, const ParamInfo&) const {}
  void operator()(const int& v, const ParamInfo& i) const { check(static_cast<double>(v), i); }
  void operator()(const double& v, const ParamInfo& i) const
  {
    if (!std::isfinite(v)) fail(stage, i.name, formatNumber(v), "is not a finite number");
    check(v, i);
  }
  void operator()(const std::string& v, const ParamInfo& i) const
  {
    if (!i.choices) return;
    std::string all = i.choices;
    std::stringstream ss(all);
    std::string c;
    while (std::getline(ss, c, '|'))
      if (c == v) return;
    fail(stage, i.name, "\"" + v + "\"", "is not one of " + all);
  }
  void check(double v, const ParamInfo& i) const
  {
    if (v < i.min || v > i.max)
      fail(stage, i.name, formatNumber(v),
           "is out of range [" + formatNumber(i.min) + ", " + formatNumber(i.max) + "]");
  }
};

template <class P>
void checkRanges(const std::string& stage, const P& p)
{
  P copy = p;
  copy.visit(RangeChecker{stage});
}

struct TableBuilder
{
  std::vector<ParamRow>* rows;
  std::string stage;
  void operator()(bool& v, const ParamInfo& i) { rows->push_back({stage, i, "bool", v ? "true" : "false"}); }
  void operator()(int& v, const ParamInfo& i) { rows->push_back({stage, i, "int", std::to_string(v)}); }
  void operator()(double& v, const ParamInfo& i) { rows->push_back({stage, i, "double", formatNumber(v)}); }
  void operator()(std::string& v, const ParamInfo& i) { rows->push_back({stage, i, "string", v}); }
};

struct StageTable
{
  std::vector<ParamRow>* rows;
  template <class P>
  void stage(const char* name, P& p)
  {
    p.visit(TableBuilder{rows, name});
  }
};

bool parseBool(const std::string& s, bool& out)
{
  if (s == "true" || s == "True" || s == "1" || s == "yes") return out = true, true;
  if (s == "false" || s == "False" || s == "0" || s == "no") return out = false, true;
  return false;
}

struct Setter
{
  const std::string& stage;
  const std::string& name;
  const std::string& value;
  bool found = false;

  void operator()(bool& v, const ParamInfo& i)
  {
    if (name != i.name) return;
    found = true;
    if (!parseBool(value, v)) fail(stage, i.name, "\"" + value + "\"", "is not a bool (true/false)");
  }
  void operator()(int& v, const ParamInfo& i)
  {
    if (name != i.name) return;
    found = true;
    try
    {
      std::size_t pos = 0;
      long long x = std::stoll(value, &pos);
      if (pos != value.size() || x < INT32_MIN || x > INT32_MAX) throw std::invalid_argument("");
      v = static_cast<int>(x);
    }
    catch (const std::exception&)
    {
      fail(stage, i.name, "\"" + value + "\"", "is not an integer");
    }
  }
  void operator()(double& v, const ParamInfo& i)
  {
    if (name != i.name) return;
    found = true;
    try
    {
      std::size_t pos = 0;
      v = std::stod(value, &pos);
      if (pos != value.size()) throw std::invalid_argument("");
    }
    catch (const std::exception&)
    {
      fail(stage, i.name, "\"" + value + "\"", "is not a number");
    }
  }
  void operator()(std::string& v, const ParamInfo& i)
  {
    if (name != i.name) return;
    found = true;
    v = value;
  }
};

struct StageSetter
{
  const std::string& want_stage;
  const std::string& name;
  const std::string& value;
  bool stage_found = false;
  bool found = false;
  template <class P>
  void stage(const char* n, P& p)
  {
    if (want_stage != n) return;
    stage_found = true;
    Setter s{want_stage, name, value};
    p.visit(s);
    found = s.found;
  }
};

}  // namespace

void validate(const VoxelGridParams& p)
{
  checkRanges("voxel_grid", p);
}

void validate(const CropParams& p)
{
  checkRanges("crop", p);
  if (p.min_x > p.max_x)
    fail("crop", "min_x", formatNumber(p.min_x), "is greater than crop.max_x " + formatNumber(p.max_x));
  if (p.min_y > p.max_y)
    fail("crop", "min_y", formatNumber(p.min_y), "is greater than crop.max_y " + formatNumber(p.max_y));
  if (p.min_z > p.max_z)
    fail("crop", "min_z", formatNumber(p.min_z), "is greater than crop.max_z " + formatNumber(p.max_z));
}

void validate(const NormalParams& p)
{
  checkRanges("normals", p);
}

void validate(const PlaneParams& p)
{
  checkRanges("plane", p);
  double n = std::sqrt(p.axis_x * p.axis_x + p.axis_y * p.axis_y + p.axis_z * p.axis_z);
  if (n < 1e-6)
    fail("plane", "axis_x",
         "(" + formatNumber(p.axis_x) + ", " + formatNumber(p.axis_y) + ", " + formatNumber(p.axis_z) + ")",
         "(the axis) must not be the zero vector");
}

void validate(const HullParams& p)
{
  checkRanges("hull", p);
}

void validate(const PrismParams& p)
{
  checkRanges("prism", p);
  if (p.height_min >= p.height_max)
    fail("prism", "height_min", formatNumber(p.height_min),
         "must be less than prism.height_max " + formatNumber(p.height_max));
}

void validate(const ClusterParams& p)
{
  checkRanges("clusters", p);
  if (p.min_cluster_size > p.max_cluster_size)
    fail("clusters", "min_cluster_size", std::to_string(p.min_cluster_size),
         "is greater than clusters.max_cluster_size " + std::to_string(p.max_cluster_size));
}

void validate(const OutlierRemovalParams& p)
{
  checkRanges("outlier_removal", p);
}

void validate(const PassthroughParams& p)
{
  checkRanges("passthrough", p);
  if (p.min > p.max)
    fail("passthrough", "min", formatNumber(p.min), "is greater than passthrough.max " + formatNumber(p.max));
}

void validate(const PrimitiveStepParams& p)
{
  checkRanges("primitives", p);
}
void validate(const TrackStepParams& p)
{
  checkRanges("track", p);
}
void validate(const MeshStepParams& p)
{
  checkRanges("mesh", p);
}

PrimitiveParams PrimitiveStepParams::core() const
{
  PrimitiveParams c;
  c.table_thickness = static_cast<float>(table_thickness);
  c.outline_spacing = static_cast<float>(outline_spacing);
  c.trim = static_cast<float>(trim);
  return c;
}

TrackerParams TrackStepParams::core() const
{
  TrackerParams c;
  c.max_distance = static_cast<float>(max_distance);
  c.hold_frames = hold_frames;
  return c;
}

MeshParams MeshStepParams::core() const
{
  MeshParams c;
  c.max_edge = static_cast<float>(max_edge);
  c.pixel_step = pixel_step;
  c.search_radius = static_cast<float>(search_radius);
  c.max_points = max_points;
  return c;
}

void validate(const PipelineParams& p)
{
  validate(p.voxel_grid);
  validate(p.crop);
  validate(p.normals);
  validate(p.plane);
  validate(p.hull);
  validate(p.prism);
  validate(p.clusters);
}

std::vector<ParamRow> parameterTable()
{
  std::vector<ParamRow> rows;
  PipelineParams defaults;
  defaults.visitStages(StageTable{&rows});
  return rows;
}

void setParameter(PipelineParams& p, const std::string& stage, const std::string& name, const std::string& value)
{
  StageSetter s{stage, name, value};
  p.visitStages(s);
  if (!s.stage_found)
    throw InvalidParameter(stage +
                           ": unknown stage (expected voxel_grid, crop, normals, plane, hull, prism, clusters)");
  if (!s.found)
  {
    std::string known;
    for (const auto& r : parameterTable())
      if (r.stage == stage) known += (known.empty() ? "" : ", ") + std::string(r.info.name);
    throw InvalidParameter(stage + "." + name + ": unknown parameter (the parameters of " + stage + ": " + known + ")");
  }
}

template <class P>
void setStageParameter(P& p, const std::string& where, const std::string& name, const std::string& value)
{
  Setter s{where, name, value};
  p.visit(s);
  if (!s.found)
  {
    std::string known;
    for (const auto& n : parameterNames<P>()) known += (known.empty() ? "" : ", ") + n;
    throw InvalidParameter(where + "." + name + ": unknown parameter (known: " + known + ")");
  }
}

template <class P>
std::vector<std::string> parameterNames()
{
  std::vector<std::string> names;
  P p;
  p.visit([&](auto&, const ParamInfo& i) { names.push_back(i.name); });
  return names;
}

#define TABLETOP_INSTANTIATE_PARAMS(P)                                                                \
  template void setStageParameter<P>(P&, const std::string&, const std::string&, const std::string&); \
  template std::vector<std::string> parameterNames<P>();
TABLETOP_INSTANTIATE_PARAMS(VoxelGridParams)
TABLETOP_INSTANTIATE_PARAMS(CropParams)
TABLETOP_INSTANTIATE_PARAMS(PassthroughParams)
TABLETOP_INSTANTIATE_PARAMS(OutlierRemovalParams)
TABLETOP_INSTANTIATE_PARAMS(NormalParams)
TABLETOP_INSTANTIATE_PARAMS(PlaneParams)
TABLETOP_INSTANTIATE_PARAMS(HullParams)
TABLETOP_INSTANTIATE_PARAMS(PrismParams)
TABLETOP_INSTANTIATE_PARAMS(ClusterParams)
TABLETOP_INSTANTIATE_PARAMS(PrimitiveStepParams)
TABLETOP_INSTANTIATE_PARAMS(TrackStepParams)
TABLETOP_INSTANTIATE_PARAMS(MeshStepParams)
#undef TABLETOP_INSTANTIATE_PARAMS

PipelineParams loadParamsYaml(const std::string& path)
{
  YAML::Node root;
  try
  {
    root = YAML::LoadFile(path);
  }
  catch (const YAML::BadFile&)
  {
    throw std::runtime_error(path + ": cannot read the file");
  }
  catch (const YAML::Exception& e)
  {
    throw std::runtime_error(path + ": malformed YAML: " + e.what());
  }
  PipelineParams p;
  if (!root || root.IsNull()) return p;
  if (!root.IsMap()) throw std::runtime_error(path + ": expected a map of stages");
  if (root["tabletop"] && root["tabletop"].IsMap()) root = root["tabletop"];
  for (const auto& stage : root)
  {
    const std::string stage_name = stage.first.as<std::string>();
    static const char* const kStages[] = {"voxel_grid", "crop", "normals", "plane", "hull", "prism", "clusters"};
    bool known = false;
    for (const char* k : kStages) known = known || stage_name == k;
    if (!known && stage.second.IsMap())
    {
      // A section that is not a stage is a misspelt stage name ("cluster:"): its values would be
      // ignored, so it is refused.
      throw InvalidParameter(path + ": '" + stage_name +
                             "' is not a stage (the stages: voxel_grid, crop, normals, plane, hull, prism, clusters)");
    }
    if (!known || !stage.second.IsMap())
    {
      // Top-level scalars are the nodelets' own settings ("lazy", "point_type"), not the core's.
      continue;
    }
    for (const auto& kv : stage.second)
    {
      if (!kv.second.IsScalar())
        throw InvalidParameter(stage_name + "." + kv.first.as<std::string>() + ": expected a scalar value");
      setParameter(p, stage_name, kv.first.as<std::string>(), kv.second.as<std::string>());
    }
  }
  validate(p);
  return p;
}

}  // namespace tabletop
