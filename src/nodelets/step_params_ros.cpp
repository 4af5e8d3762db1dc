#include "nodelets/step_params_ros.h"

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
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <sstream>

namespace tabletop
{
namespace
{

template <class P, class ConfigT>
class StepParamsImpl : public StepParamsRos
{
public:
  StepParamsImpl(const std::string& name, const ros::NodeHandle& nh, boost::recursive_mutex& mutex)
      : params_(name, mutex)
  {
    params_.load(nh);
  }
  StepParams get() const override { return params_.get(); }
  void start() override { params_.start(); }

private:
  ReconfigurableParams<P, ConfigT> params_;
};

/// An XmlRpc value as a YAML node (scalars keep their text, so the core parses them as it does a file).
YAML::Node toYaml(XmlRpc::XmlRpcValue& v)
{
  switch (v.getType())
  {
    case XmlRpc::XmlRpcValue::TypeArray:
    {
      YAML::Node seq(YAML::NodeType::Sequence);
      for (int i = 0; i < v.size(); ++i) seq.push_back(toYaml(v[i]));
      return seq;
    }
    case XmlRpc::XmlRpcValue::TypeStruct:
    {
      YAML::Node map(YAML::NodeType::Map);
      for (auto it = v.begin(); it != v.end(); ++it) map[it->first] = toYaml(it->second);
      return map;
    }
    case XmlRpc::XmlRpcValue::TypeBoolean:
      return YAML::Node(static_cast<bool>(v) ? "true" : "false");
    case XmlRpc::XmlRpcValue::TypeInt:
      return YAML::Node(std::to_string(static_cast<int>(v)));
    case XmlRpc::XmlRpcValue::TypeDouble:
    {
      std::ostringstream s;
      s.precision(17);
      s << static_cast<double>(v);
      return YAML::Node(s.str());
    }
    case XmlRpc::XmlRpcValue::TypeString:
      return YAML::Node(static_cast<std::string>(v));
    default:
      return YAML::Node();
  }
}

/// Writes a text value into the parameter server with the type of the field it sets (the core's
/// parser converts it, and refuses an unknown key or a bad value naming the step).
void setTyped(const ros::NodeHandle& nh, const std::string& key, const Step& step, const std::string& text)
{
  StepParams parsed = step.params;
  std::visit([&](auto& p) { setStageParameter(p, step.name, key, text); }, parsed);
  std::visit(
      [&](auto& p)
      {
        p.visit(
            [&](auto& field, const ParamInfo& info)
            {
              if (key == info.name) nh.setParam(step.name + "/" + key, field);
            });
      },
      parsed);
}

}  // namespace

std::unique_ptr<StepParamsRos> makeStepParamsRos(StepType type, const std::string& name, const ros::NodeHandle& nh,
                                                 boost::recursive_mutex& mutex)
{
  using namespace tabletop_segmentation;
  switch (type)
  {
    case StepType::VoxelGrid:
      return std::make_unique<StepParamsImpl<VoxelGridParams, VoxelGridConfig>>(name, nh, mutex);
    case StepType::Crop:
      return std::make_unique<StepParamsImpl<CropParams, CropConfig>>(name, nh, mutex);
    case StepType::Passthrough:
      return std::make_unique<StepParamsImpl<PassthroughParams, PassthroughConfig>>(name, nh, mutex);
    case StepType::OutlierRemoval:
      return std::make_unique<StepParamsImpl<OutlierRemovalParams, OutlierRemovalConfig>>(name, nh, mutex);
    case StepType::Normals:
      return std::make_unique<StepParamsImpl<NormalParams, NormalsConfig>>(name, nh, mutex);
    case StepType::Plane:
      return std::make_unique<StepParamsImpl<PlaneParams, PlaneConfig>>(name, nh, mutex);
    case StepType::Hull:
      return std::make_unique<StepParamsImpl<HullParams, HullConfig>>(name, nh, mutex);
    case StepType::Prism:
      return std::make_unique<StepParamsImpl<PrismParams, PrismConfig>>(name, nh, mutex);
    case StepType::Clusters:
      return std::make_unique<StepParamsImpl<ClusterParams, ClustersConfig>>(name, nh, mutex);
    case StepType::Primitives:
      return std::make_unique<StepParamsImpl<PrimitiveStepParams, PrimitivesConfig>>(name, nh, mutex);
    case StepType::Track:
      return std::make_unique<StepParamsImpl<TrackStepParams, TrackConfig>>(name, nh, mutex);
    case StepType::Mesh:
      return std::make_unique<StepParamsImpl<MeshStepParams, MeshConfig>>(name, nh, mutex);
  }
  throw InvalidParameter(name + ": unknown step type");
}

void checkNamespaceKeys(const ros::NodeHandle& nh, const std::vector<std::string>& known)
{
  std::vector<std::string> names;
  if (!nh.getParamNames(names)) return;  // no master answer: nothing to compare with
  const std::string ns = nh.getNamespace() == "/" ? "/" : nh.getNamespace() + "/";
  for (const auto& full : names)
  {
    if (full.compare(0, ns.size(), ns) != 0) continue;
    const std::string key = full.substr(ns.size(), full.find('/', ns.size()) - ns.size());
    if (std::find(known.begin(), known.end(), key) != known.end()) continue;
    std::string list;
    for (const auto& k : known)
      if (list.find(" " + k + ",") == std::string::npos) list += " " + k + ",";
    list.pop_back();
    throw InvalidParameter(ns + key + " is not a parameter here (the keys known here:" + list + ")");
  }
}

void readStepParams(const ros::NodeHandle& nh, StepList& list)
{
  for (const Step& step : list.steps())
  {
    const ros::NodeHandle ns(nh, step.name);
    StepParams params = step.params;
    std::visit(
        [&](auto& p)
        {
          readParams(ns, p);
          checkRanges(p, ns.getNamespace() + "/");
        },
        params);
    list.setParams(step.name, params);
  }
}

StepList loadStepListParam(const ros::NodeHandle& nh, const std::string& key)
{
  StepList list = StepList::defaults();
  if (nh.hasParam(key))
  {
    XmlRpc::XmlRpcValue value;
    nh.getParam(key, value);
    const std::string where = nh.resolveName(key);
    YAML::Node doc;
    if (value.getType() == XmlRpc::XmlRpcValue::TypeString)
    {
      try
      {
        doc = YAML::Load(static_cast<std::string>(value));
      }
      catch (const YAML::Exception& e)
      {
        throw InvalidParameter(where + ": malformed YAML: " + e.what());
      }
    }
    else
      doc = toYaml(value);
    // (a new node, not an assignment: assigning a yaml-cpp node rebinds what it refers to)
    const YAML::Node root = doc.IsMap() && doc["pipeline"] ? doc["pipeline"] : doc;
    if (!root.IsSequence()) throw InvalidParameter(where + ": expected a list of steps");
    // The list without its parameters gives the types and names (and checks the order); the
    // parameters given in it go to the parameter server, where the steps read them.
    YAML::Node bare(YAML::NodeType::Sequence);
    std::vector<YAML::Node> inline_params(root.size());
    for (std::size_t i = 0; i < root.size(); ++i)
    {
      const YAML::Node item = root[i];
      if (!item.IsMap())
      {
        bare.push_back(item);
        continue;
      }
      YAML::Node stripped(YAML::NodeType::Map);
      for (const auto& kv : item)
      {
        const std::string k = kv.first.as<std::string>();
        if (k == "name")
          stripped[k] = kv.second;
        else
        {
          stripped[k] = YAML::Node(YAML::NodeType::Null);
          inline_params[i] = kv.second;
        }
      }
      bare.push_back(stripped);
    }
    YAML::Emitter out;
    out << bare;
    list = StepList::fromYaml(out.c_str(), where);
    for (std::size_t i = 0; i < list.size(); ++i)
    {
      const YAML::Node& params = inline_params[i];
      if (!params || params.IsNull()) continue;
      if (!params.IsMap())
        throw InvalidParameter(where + " step " + std::to_string(i + 1) + " '" + list[i].name +
                               "': the parameters must be a map ({param: value})");
      for (const auto& kv : params)
      {
        if (!kv.second.IsScalar())
          throw InvalidParameter(where + " step " + std::to_string(i + 1) + " '" + list[i].name +
                                 "': " + kv.first.as<std::string>() + " must be a scalar");
        try
        {
          setTyped(nh, kv.first.as<std::string>(), list[i], kv.second.as<std::string>());
        }
        catch (const InvalidParameter& e)
        {
          throw InvalidParameter(where + " step " + std::to_string(i + 1) + " '" + list[i].name + "': " + e.what());
        }
      }
    }
  }
  readStepParams(nh, list);
  list.check();
  return list;
}

}  // namespace tabletop
