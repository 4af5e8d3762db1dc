#include "tools/param_docs.h"

#include <tabletop_segmentation/params.h>

#include <iomanip>
#include <sstream>
#include <vector>

namespace tabletop
{
namespace
{

/// A double as the docs write it: shortest exact-enough form, always with a decimal point.
std::string docNumber(double v, bool integer)
{
  std::ostringstream os;
  if (integer)
  {
    os << static_cast<long long>(v);
    return os.str();
  }
  os << std::setprecision(10) << v;
  std::string s = os.str();
  if (s.find_first_of(".en") == std::string::npos) s += ".0";
  return s;
}

std::string escapeCell(std::string s)
{
  std::string out;
  for (char c : s) out += c == '|' ? std::string(" \\| ") : std::string(1, c);
  return out;
}

}  // namespace

std::string parameterTableMarkdown(const std::string& stage)
{
  std::ostringstream os;
  bool any = false;
  for (const auto& r : parameterTable())
  {
    if (r.stage != stage) continue;
    if (!any) os << "| name | type | default | range | unit | description |\n|---|---|---|---|---|---|\n";
    any = true;
    std::string range, dflt = r.default_value;
    if (r.kind == "string")
      range = r.info.choices ? escapeCell(r.info.choices) : "";
    else if (r.kind != "bool")
      range = "[" + docNumber(r.info.min, r.kind == "int") + ", " + docNumber(r.info.max, r.kind == "int") + "]";
    if (r.kind == "double") dflt = docNumber(std::stod(r.default_value), false);
    os << "| `" << r.info.name << "` | " << r.kind << " | " << dflt << " | " << range << " | "
       << (r.info.unit ? r.info.unit : "") << " | " << (r.info.description ? r.info.description : "") << " |\n";
  }
  return os.str();
}

std::string updateParameterTables(const std::string& doc, int& changed)
{
  changed = 0;
  std::istringstream in(doc);
  std::vector<std::string> lines;
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  std::string out;
  for (std::size_t i = 0; i < lines.size(); ++i)
  {
    out += lines[i] + "\n";
    const std::string& l = lines[i];
    const std::string open = "#### `";
    const std::size_t close = l.find("` parameters");
    if (l.compare(0, open.size(), open) != 0 || close == std::string::npos) continue;
    const std::string stage = l.substr(open.size(), close - open.size());
    const std::string table = parameterTableMarkdown(stage);
    if (table.empty()) continue;
    // Keep the blank lines between the heading and the table; replace the table's lines.
    std::size_t j = i + 1;
    for (; j < lines.size() && lines[j].empty(); ++j) out += "\n";
    std::string old;
    for (; j < lines.size() && !lines[j].empty() && lines[j][0] == '|'; ++j) old += lines[j] + "\n";
    if (old != table) ++changed;
    out += table;
    i = j - 1;
  }
  if (!doc.empty() && doc.back() != '\n' && !out.empty()) out.pop_back();
  return out;
}

}  // namespace tabletop
