#include <tabletop_segmentation/point_types.h>

#include <set>
#include <sstream>

namespace tabletop
{

std::string toString(PointLayout l)
{
  switch (l)
  {
    case PointLayout::XYZ:
      return "xyz";
    case PointLayout::XYZRGB:
      return "xyzrgb";
    case PointLayout::XYZI:
      return "xyzi";
  }
  return "unknown";
}

bool layoutFromFields(const std::string& comma_separated_fields, PointLayout& out)
{
  std::set<std::string> f;
  std::stringstream ss(comma_separated_fields);
  std::string name;
  while (std::getline(ss, name, ','))
  {
    // trim blanks
    const auto b = name.find_first_not_of(" \t");
    const auto e = name.find_last_not_of(" \t");
    if (b != std::string::npos) f.insert(name.substr(b, e - b + 1));
  }
  if (!f.count("x") || !f.count("y") || !f.count("z")) return false;
  if (f.count("rgb") || f.count("rgba"))
    out = PointLayout::XYZRGB;
  else if (f.count("intensity"))
    out = PointLayout::XYZI;
  else
    out = PointLayout::XYZ;
  return true;
}

}  // namespace tabletop
