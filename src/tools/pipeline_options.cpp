#include "tools/pipeline_options.h"

#include <yaml-cpp/yaml.h>

#include <fstream>
#include <sstream>
#include <stdexcept>

namespace tabletop
{
namespace
{

std::string readFile(const std::string& path)
{
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot read the file");
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

bool holdsList(const std::string& text)
{
  // A bare sequence or a top-level "pipeline" key makes a file a list rather than sections.
  try
  {
    const YAML::Node root = YAML::Load(text);
    return root.IsSequence() || (root.IsMap() && root["pipeline"]);
  }
  catch (const YAML::Exception&)
  {
    return false;  // applySections reports the malformed YAML
  }
}

}  // namespace

bool PipelineOptions::take(int argc, char** argv, int& i)
{
  const std::string a = argv[i];
  auto value = [&]() -> std::string
  {
    if (i + 1 >= argc) throw std::invalid_argument(a + " needs a value");
    return argv[++i];
  };
  if (a == "--pipeline" || a == "-p")
    pipeline_file = value();
  else if (a == "--steps")
    steps = value();
  else if (a == "--config" || a == "-c")
    config = value();
  else if (a == "--set")
    sets.push_back(value());
  else
    return false;
  return true;
}

StepList PipelineOptions::build() const
{
  if (!pipeline_file.empty() && !steps.empty())
    throw InvalidParameter("--pipeline and --steps both give a list: use one");
  std::string config_text;
  bool config_is_list = false;
  if (!config.empty())
  {
    config_text = readFile(config);
    config_is_list = holdsList(config_text);
    if (config_is_list && (!pipeline_file.empty() || !steps.empty()))
      throw InvalidParameter(config + ": holds a pipeline list, and --pipeline or --steps gives another: use one");
  }
  // A config's sections lie below a list's own values (and --set above both).
  const std::string base = config_is_list ? std::string() : config_text;
  StepList list = !pipeline_file.empty() ? StepList::fromFile(pipeline_file, base, config)
                  : config_is_list       ? StepList::fromYaml(config_text, config)
                  : !steps.empty()       ? StepList::fromNames(steps)
                                         : StepList::defaults();
  if (pipeline_file.empty() && !config_is_list && !config.empty()) list.applySections(config_text, config);
  for (const auto& s : sets) list.set(s);
  return list;
}

const char* PipelineOptions::help()
{
  return "  --pipeline FILE.yaml   the step list (pipeline: [- voxel_grid: {...}, - crop: {...}, ...]); see\n"
         "                         doc/pipelines.md. Default: the list of config/tabletop.yaml's stages.\n"
         "  --steps A,B,C          a list of step types with default parameters (voxel_grid,crop,clusters)\n"
         "  --config FILE.yaml     parameters per step name (config/tabletop.yaml's layout), or a list\n"
         "  --set STEP.PARAM=VALUE sets one parameter of the step so named (repeatable, applied last)\n";
}

}  // namespace tabletop
