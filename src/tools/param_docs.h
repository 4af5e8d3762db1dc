/**
 * \file param_docs.h
 * \brief The parameter tables of doc/nodelets.md, generated from tabletop::parameterTable(), so
 * that the reference cannot drift from the code (test_param_docs compares them).
 */
#pragma once

#include <string>

namespace tabletop
{

/// \brief The markdown table of one stage's parameters (header, separator, one row per parameter,
/// each line ending in '\n'): name, type, default, range (numbers) or choices (strings), unit,
/// description. Empty when the stage does not exist.
std::string parameterTableMarkdown(const std::string& stage);

/// \brief `doc` with the table that follows each "#### `<stage>` parameters" heading replaced by
/// parameterTableMarkdown(stage). Sets `changed` to the number of tables that differed.
std::string updateParameterTables(const std::string& doc, int& changed);

}  // namespace tabletop
