// The step registry and the step list: parsing, checking, printing. Running a step is step_run.cpp.
#include <tabletop_segmentation/steps.h>
#include <yaml-cpp/yaml.h>

#include <fstream>
#include <set>
#include <sstream>

namespace tabletop
{
namespace
{

constexpr unsigned kAfterTable = kTable | kHull | kSelection;

const std::vector<StepTypeInfo> kTypes = {
    {StepType::VoxelGrid, "voxel_grid", nullptr, kPoints, kPoints, kNormals | kAfterTable | kClusters,
     "Averages the points of each voxel; labels reach the full resolution through the voxel of each point"},
    {StepType::Crop, "crop", nullptr, kPoints, kPoints, kClusters,
     "Keeps the points inside (or outside) an axis-aligned box"},
    {StepType::Passthrough, "passthrough", nullptr, kPoints, kPoints, kClusters,
     "Keeps the points whose field (x, y, z, r, g, b, intensity, normal_*, curvature) lies in [min, max]"},
    {StepType::OutlierRemoval, "outlier_removal", nullptr, kPoints, kPoints, kClusters,
     "Drops isolated points (statistical: mean distance to k neighbours; radius: neighbour count)"},
    {StepType::Normals, "normals", nullptr, kPoints, kPoints | kNormals, kNormals | kAfterTable | kClusters,
     "Surface normal and curvature of every point, facing the viewpoint"},
    {StepType::Plane, "plane", "table_plane", kPoints | kNormals, kTable, kAfterTable | kClusters,
     "The table: RANSAC for a plane whose normal is parallel to the (estimated or fixed) up axis"},
    {StepType::Hull, "hull", "table_hull", kPoints | kTable, kHull, kHull | kSelection | kClusters,
     "Convex hull of the table's inliers in its plane, scaled and padded"},
    {StepType::Prism, "prism", nullptr, kPoints | kTable | kHull, kSelection, kSelection | kClusters,
     "Selects the points between height_min and height_max above the table, inside its hull"},
    {StepType::Clusters, "clusters", nullptr, kPoints, kClusters, kClusters,
     "Euclidean clusters (of the selection, else of every point), split at creases; labels and objects "
     "at full resolution"},
    {StepType::Primitives, "primitives", nullptr, kPoints | kClusters, kPrimitives, kPrimitives,
     "Per object the box or upright cylinder that fits its full-resolution points better (residuals kept), and "
     "the table as a thin box under its hull"},
    {StepType::Track, "track", "ids", kPoints | kClusters, kIds, kIds,
     "Stable object ids from frame to frame (nearest centroid within max_distance, in the cloud's frame) and "
     "their age; tracks start over when the frame id changes or the stamp goes back"},
    {StepType::Mesh, "mesh", "meshes", kPoints | kClusters, kMeshes, kMeshes,
     "Per object a triangle mesh of its full-resolution points (the pixel grid for organized clouds, greedy "
     "projection otherwise)"},
};

const char* const kCapabilityNames[] = {"points",   "normals",    "table", "hull",  "selection",
                                        "clusters", "primitives", "ids",   "meshes"};

std::string capabilityHint(unsigned missing)
{
  if (missing & kNormals) return " (add a normals step before it)";
  if (missing & kTable) return " (add a plane step before it)";
  if (missing & kHull) return " (add a hull step before it)";
  if (missing & kClusters) return " (add a clusters step before it)";
  return "";
}

std::string label(const std::string& where, std::size_t pos, const Step& s)
{
  std::ostringstream os;
  os << where << " step " << pos + 1 << " '" << s.name << "'";
  if (s.name != s.info().name) os << " (" << s.info().name << ")";
  return os.str();
}

template <class F>
void withPrefix(const std::string& prefix, F&& f)
{
  try
  {
    f();
  }
  catch (const InvalidParameter& e)
  {
    throw InvalidParameter(prefix + ": " + e.what());
  }
}

void setFromText(Step& s, const std::string& param, const std::string& value)
{
  std::visit([&](auto& p) { setStageParameter(p, s.name, param, value); }, s.params);
}

void validateStep(const Step& s)
{
  std::visit([](const auto& p) { validate(p); }, s.params);
}

std::string scalarText(const YAML::Node& n, const std::string& where)
{
  if (!n.IsScalar()) throw InvalidParameter(where + ": expected a scalar value");
  return n.as<std::string>();
}

YAML::Node parseText(const std::string& text, const std::string& where)
{
  try
  {
    return YAML::Load(text);
  }
  catch (const YAML::Exception& e)
  {
    throw InvalidParameter(where + ": malformed YAML: " + e.what());
  }
}

Step makeStep(const std::string& type_name, const std::string& name, const std::string& where)
{
  const StepTypeInfo* info = findStepType(type_name);
  if (!info)
  {
    std::string known;
    for (const auto& t : kTypes) known += (known.empty() ? "" : ", ") + std::string(t.name);
    throw InvalidParameter(where + ": unknown step type '" + type_name + "' (known: " + known + ")");
  }
  Step s;
  s.type = info->type;
  s.name = name.empty() ? info->name : name;
  s.params = defaultStepParams(info->type);
  return s;
}

/// One step of a list: its type and name, and (in `params`) the parameters it gives, applied later.
Step parseStep(const YAML::Node& item, std::size_t pos, const std::string& where, YAML::Node& params)
{
  const std::string at = where + " step " + std::to_string(pos + 1);
  if (item.IsScalar()) return makeStep(item.as<std::string>(), "", at);
  if (!item.IsMap()) throw InvalidParameter(at + ": expected TYPE, {TYPE: {params}} or {name: NAME, TYPE: {params}}");
  std::string name, type;
  for (const auto& kv : item)
  {
    const std::string key = kv.first.as<std::string>();
    if (key == "name")
      name = scalarText(kv.second, at + ": name");
    else if (!type.empty())
      throw InvalidParameter(at + ": two step types ('" + type + "' and '" + key +
                             "') in one step; one step is {TYPE: {params}} or {name: NAME, TYPE: {params}}");
    else
    {
      type = key;
      params = kv.second;
    }
  }
  if (type.empty()) throw InvalidParameter(at + ": no step type (only a name)");
  Step s = makeStep(type, name, at);
  if (params && !params.IsNull() && !params.IsMap())
    throw InvalidParameter(at + " '" + s.name + "': the parameters of " + type + " must be a map ({param: value})");
  return s;
}

void applyParams(Step& s, const YAML::Node& params, const std::string& at)
{
  if (!params || params.IsNull()) return;
  for (const auto& kv : params)
  {
    const std::string key = kv.first.as<std::string>();
    withPrefix(at, [&] { setFromText(s, key, scalarText(kv.second, s.name + "." + key)); });
  }
}

std::string numberText(double v)
{
  std::ostringstream s;
  s.precision(10);
  s << v;
  return s.str();
}

}  // namespace

std::string describeCapabilities(unsigned caps)
{
  std::string out;
  for (unsigned i = 0; i < sizeof(kCapabilityNames) / sizeof(kCapabilityNames[0]); ++i)
    if (caps & (1u << i)) out += (out.empty() ? "" : ", ") + std::string(kCapabilityNames[i]);
  return out.empty() ? "nothing" : out;
}

const std::vector<StepTypeInfo>& stepTypes()
{
  return kTypes;
}

const StepTypeInfo* findStepType(const std::string& name)
{
  for (const auto& t : kTypes)
    if (name == t.name || (t.alias && name == t.alias)) return &t;
  return nullptr;
}

const StepTypeInfo& stepTypeInfo(StepType type)
{
  return kTypes[static_cast<std::size_t>(type)];
}

StepParams defaultStepParams(StepType type)
{
  switch (type)
  {
    case StepType::VoxelGrid:
      return VoxelGridParams();
    case StepType::Crop:
      return CropParams();
    case StepType::Passthrough:
      return PassthroughParams();
    case StepType::OutlierRemoval:
      return OutlierRemovalParams();
    case StepType::Normals:
      return NormalParams();
    case StepType::Plane:
      return PlaneParams();
    case StepType::Hull:
      return HullParams();
    case StepType::Prism:
      return PrismParams();
    case StepType::Clusters:
      return ClusterParams();
    case StepType::Primitives:
      return PrimitiveStepParams();
    case StepType::Track:
      return TrackStepParams();
    case StepType::Mesh:
      return MeshStepParams();
  }
  return VoxelGridParams();
}

std::string stepReferenceMarkdown()
{
  std::ostringstream os;
  for (const auto& t : kTypes)
  {
    os << "### `" << t.name << "`";
    if (t.alias) os << " (also `" << t.alias << "`)";
    os << "\n\n" << t.summary << ".\n\n";
    os << "- needs: " << describeCapabilities(t.needs) << "\n";
    os << "- provides: " << describeCapabilities(t.provides) << "\n";
    if (t.conflicts) os << "- not after: " << describeCapabilities(t.conflicts) << "\n";
    os << "\n| parameter | type | default | range | unit | meaning |\n|---|---|---|---|---|---|\n";
    std::visit(
        [&](auto p)
        {
          p.visit(
              [&](auto& field, const ParamInfo& info)
              {
                using T = std::decay_t<decltype(field)>;
                os << "| `" << info.name << "` | ";
                if constexpr (std::is_same_v<T, bool>)
                  os << "bool | " << (field ? "true" : "false") << " | | ";
                else if constexpr (std::is_same_v<T, std::string>)
                {
                  std::string choices = info.choices ? info.choices : "";
                  for (auto& c : choices)
                    if (c == '|') c = '/';
                  os << "string | " << field << " | " << choices << " | ";
                }
                else if constexpr (std::is_same_v<T, int>)
                  os << "int | " << field << " | " << numberText(info.min) << " .. " << numberText(info.max) << " | ";
                else
                  os << "double | " << numberText(field) << " | " << numberText(info.min) << " .. "
                     << numberText(info.max) << " | ";
                os << (info.unit ? info.unit : "") << " | " << info.description << " |\n";
              });
        },
        defaultStepParams(t.type));
    os << "\n";
  }
  return os.str();
}

StepList StepList::defaults(const PipelineParams& p)
{
  StepList list;
  auto add = [&](StepType t, StepParams params)
  {
    Step s;
    s.type = t;
    s.name = stepTypeInfo(t).name;
    s.params = std::move(params);
    list.steps_.push_back(std::move(s));
  };
  add(StepType::VoxelGrid, p.voxel_grid);
  add(StepType::Crop, p.crop);
  add(StepType::Normals, p.normals);
  add(StepType::Plane, p.plane);
  add(StepType::Hull, p.hull);
  add(StepType::Prism, p.prism);
  add(StepType::Clusters, p.clusters);
  list.check();
  return list;
}

StepList StepList::fromYaml(const std::string& text, const std::string& where, const std::string& base_sections,
                            const std::string& base_where)
{
  const YAML::Node root = parseText(text, where);
  // (const nodes throughout: assigning one yaml-cpp node to another rebinds what the first refers to)
  const YAML::Node seq = root.IsMap() ? root["pipeline"] : root;
  if (root.IsMap() && !seq)
    throw InvalidParameter(where + ": no 'pipeline' list (expected 'pipeline: [steps]' or a list of steps)");
  if (!seq.IsSequence()) throw InvalidParameter(where + ": 'pipeline' must be a list of steps");
  if (seq.size() == 0) throw InvalidParameter(where + ": the list of steps is empty");
  StepList list;
  std::vector<YAML::Node> inline_params(seq.size());
  for (std::size_t i = 0; i < seq.size(); ++i) list.steps_.push_back(parseStep(seq[i], i, where, inline_params[i]));
  // Lowest first: the core's defaults, the base sections (a config file), the list's own values,
  // then the sections next to the list.
  if (!base_sections.empty()) list.applySectionsUnchecked(base_sections, base_where);
  for (std::size_t i = 0; i < list.steps_.size(); ++i)
    applyParams(list.steps_[i], inline_params[i],
                where + " step " + std::to_string(i + 1) + " '" + list.steps_[i].name + "'");
  if (root.IsMap())
  {
    for (const auto& kv : root)
    {
      const std::string key = kv.first.as<std::string>();
      if (key == "pipeline") continue;
      if (!list.findMutable(key))
        throw InvalidParameter(where + ": '" + key + "' is neither 'pipeline' nor the name of one of its steps (" +
                               list.describe() + ")");
    }
    list.applySectionsUnchecked(text, where);
  }
  list.check();
  return list;
}

StepList StepList::fromFile(const std::string& path, const std::string& base_sections, const std::string& base_where)
{
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot read the file");
  std::stringstream ss;
  ss << in.rdbuf();
  return fromYaml(ss.str(), path, base_sections, base_where);
}

StepList StepList::fromNames(const std::string& comma_separated)
{
  StepList list;
  std::stringstream ss(comma_separated);
  std::string item;
  std::size_t pos = 0;
  while (std::getline(ss, item, ','))
  {
    const auto b = item.find_first_not_of(" \t");
    const auto e = item.find_last_not_of(" \t");
    item = b == std::string::npos ? std::string() : item.substr(b, e - b + 1);
    if (item.empty()) throw InvalidParameter("--steps: step " + std::to_string(pos + 1) + " is empty");
    list.steps_.push_back(makeStep(item, "", "--steps: step " + std::to_string(pos + 1)));
    ++pos;
  }
  if (list.steps_.empty()) throw InvalidParameter("--steps: the list of steps is empty");
  // Two steps of one type get the names TYPE and TYPE_2, TYPE_3, ... in order.
  std::set<std::string> used;
  for (auto& s : list.steps_)
  {
    std::string name = s.name;
    for (int k = 2; used.count(name); ++k) name = s.name + "_" + std::to_string(k);
    s.name = name;
    used.insert(name);
  }
  list.check();
  return list;
}

void StepList::set(const std::string& assignment)
{
  const auto eq = assignment.find('=');
  const auto dot = assignment.find('.');
  if (eq == std::string::npos || dot == std::string::npos || dot > eq || dot == 0 || dot + 1 == eq)
    throw InvalidParameter("--set " + assignment + ": expected STEP.PARAM=VALUE (e.g. clusters.tolerance=0.015)");
  set(assignment.substr(0, dot), assignment.substr(dot + 1, eq - dot - 1), assignment.substr(eq + 1));
}

void StepList::set(const std::string& step, const std::string& param, const std::string& value)
{
  Step* s = findMutable(step);
  if (!s)
    throw InvalidParameter("set " + step + "." + param + ": no step named '" + step + "' in the list (" + describe() +
                           ")");
  Step candidate = *s;
  setFromText(candidate, param, value);
  withPrefix("set " + step + "." + param, [&] { validateStep(candidate); });
  *s = std::move(candidate);
}

void StepList::applySections(const std::string& text, const std::string& where)
{
  StepList candidate = *this;
  candidate.applySectionsUnchecked(text, where);
  candidate.check();
  *this = std::move(candidate);
}

void StepList::applySectionsUnchecked(const std::string& text, const std::string& where)
{
  const YAML::Node root = parseText(text, where);
  if (!root || root.IsNull()) return;
  if (!root.IsMap()) throw InvalidParameter(where + ": expected a map of sections (step name: {param: value})");
  const YAML::Node sections = root["tabletop"] && root["tabletop"].IsMap() ? root["tabletop"] : root;
  for (const auto& kv : sections)
  {
    const std::string key = kv.first.as<std::string>();
    Step* s = findMutable(key);
    if (!s || key == "pipeline") continue;
    if (!kv.second.IsMap()) throw InvalidParameter(where + ": section '" + key + "' must be a map of parameters");
    applyParams(*s, kv.second, where);
  }
}

void StepList::check() const
{
  if (steps_.empty()) throw InvalidParameter("pipeline: the list of steps is empty");
  unsigned caps = kPoints;
  std::set<std::string> names;
  for (std::size_t i = 0; i < steps_.size(); ++i)
  {
    const Step& s = steps_[i];
    const std::string at = label("pipeline", i, s);
    if (s.name.empty() || s.name.find_first_of("./ =") != std::string::npos)
      throw InvalidParameter(at + ": a step name must be non-empty, without '.', '/', '=' or spaces");
    if (!names.insert(s.name).second)
      throw InvalidParameter(at + ": the name '" + s.name + "' is already used by an earlier step (give it a name:)");
    if (s.params.index() != static_cast<std::size_t>(s.type))
      throw InvalidParameter(at + ": parameters of another step type");
    const StepTypeInfo& info = s.info();
    const unsigned missing = info.needs & ~caps;
    if (missing)
      throw InvalidParameter(at + ": needs " + describeCapabilities(missing) + ", which no earlier step provides" +
                             capabilityHint(missing));
    const unsigned clash = info.conflicts & caps;
    if (clash)
      throw InvalidParameter(at + ": cannot come after a step that provided " + describeCapabilities(clash) +
                             " (they would no longer fit its output)");
    withPrefix(at, [&] { validateStep(s); });
    caps |= info.provides;
  }
}

void StepList::check(PointLayout layout) const
{
  check();
  unsigned caps = kPoints;
  for (std::size_t i = 0; i < steps_.size(); ++i)
  {
    const Step& s = steps_[i];
    if (s.type == StepType::Passthrough)
    {
      const std::string& f = std::get<PassthroughParams>(s.params).field;
      const bool color = f == "r" || f == "g" || f == "b";
      const bool normal = f == "normal_x" || f == "normal_y" || f == "normal_z" || f == "curvature";
      std::string why;
      if (color && layout != PointLayout::XYZRGB)
        why = "the field " + f + " needs a cloud with color, the input is " + toString(layout);
      else if (f == "intensity" && layout != PointLayout::XYZI)
        why = "the field intensity needs a cloud with intensity, the input is " + toString(layout);
      else if (normal && !(caps & kNormals))
        why = "the field " + f + " needs normals, and no normals step comes before it";
      if (!why.empty()) throw InvalidParameter(label("pipeline", i, s) + ": " + why);
    }
    caps |= s.info().provides;
  }
}

std::vector<std::string> StepList::notes() const
{
  std::vector<std::string> out;
  unsigned caps = kPoints;
  for (std::size_t i = 0; i < steps_.size(); ++i)
  {
    const Step& s = steps_[i];
    if (s.type == StepType::Clusters && std::get<ClusterParams>(s.params).refine && !(caps & kNormals))
      out.push_back(label("pipeline", i, s) +
                    ": refine needs normals and no normals step comes before it: clusters are not refined");
    if (s.type == StepType::Clusters && !(caps & kTable))
      out.push_back(label("pipeline", i, s) +
                    ": no table in the list: every point left after the filters is clustered");
    caps |= s.info().provides;
  }
  if (!(caps & kClusters)) out.push_back("pipeline: no clusters step: the results have no objects");
  return out;
}

const Step* StepList::find(const std::string& name) const
{
  for (const auto& s : steps_)
    if (s.name == name) return &s;
  return nullptr;
}

Step* StepList::findMutable(const std::string& name)
{
  for (auto& s : steps_)
    if (s.name == name) return &s;
  return nullptr;
}

void StepList::setParams(const std::string& name, const StepParams& params)
{
  Step* s = findMutable(name);
  if (!s) throw InvalidParameter("pipeline: no step named '" + name + "'");
  if (params.index() != s->params.index())
    throw InvalidParameter("pipeline: step '" + name + "' is a " + s->info().name + ", not that kind of step");
  Step candidate = *s;
  candidate.params = params;
  withPrefix("pipeline step '" + name + "'", [&] { validateStep(candidate); });
  *s = std::move(candidate);
}

std::string StepList::describe() const
{
  std::string out;
  for (const auto& s : steps_)
  {
    out += out.empty() ? "" : ", ";
    out += s.name;
    if (s.name != s.info().name) out += std::string(" (") + s.info().name + ")";
  }
  return out;
}

std::string StepList::toYaml() const
{
  std::ostringstream os;
  os << "pipeline:\n";
  for (const auto& s : steps_)
  {
    os << "  - ";
    if (s.name != s.info().name) os << "name: " << s.name << "\n    ";
    os << s.info().name << ": {";
    bool first = true;
    std::visit(
        [&](auto p)
        {
          p.visit(
              [&](auto& field, const ParamInfo& info)
              {
                using T = std::decay_t<decltype(field)>;
                os << (first ? "" : ", ") << info.name << ": ";
                first = false;
                if constexpr (std::is_same_v<T, bool>)
                  os << (field ? "true" : "false");
                else if constexpr (std::is_same_v<T, std::string>)
                  os << field;
                else if constexpr (std::is_same_v<T, int>)
                  os << field;
                else
                  os << numberText(field);
              });
        },
        s.params);
    os << "}\n";
  }
  return os.str();
}

unsigned StepList::provides() const
{
  unsigned caps = kPoints;
  for (const auto& s : steps_) caps |= s.info().provides;
  return caps;
}

}  // namespace tabletop
