/**
 * \file pipeline_options.h
 * \brief The command-line options that choose a step list, shared by tabletop_segment and
 * tabletop_eval: --pipeline FILE.yaml, --steps a,b,c, --config FILE.yaml, --set step.param=value.
 */
#pragma once

#include <tabletop_segmentation/steps.h>

#include <string>
#include <vector>

namespace tabletop
{

struct PipelineOptions
{
  std::string pipeline_file;      ///< --pipeline: a list (pipeline: [...]) with optional sections
  std::string steps;              ///< --steps: comma-separated step types
  std::string config;             ///< --config: sections per step name (config/tabletop.yaml), or a list
  std::vector<std::string> sets;  ///< --set step.param=value, applied last, in order

  /// \brief Takes argv[i] (and its value, advancing i) when it is one of the options above. A missing
  /// value throws std::invalid_argument naming the option.
  bool take(int argc, char** argv, int& i);

  /// \brief The list the options describe (the default list when none): --pipeline or --steps (or a
  /// --config that holds a `pipeline:` list), then the --config sections, then every --set. Throws
  /// InvalidParameter (a message naming the step) or std::runtime_error (a file that cannot be read).
  StepList build() const;

  /// \brief The options' help text.
  static const char* help();
};

}  // namespace tabletop
