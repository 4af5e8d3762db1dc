// doc/nodelets.md's parameter tables are the code's (tabletop::parameterTable()): regenerate them
// with `tabletop_param_table --update doc/nodelets.md` when a parameter changes.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "tools/param_docs.h"

TEST(ParamDocs, NodeletsDocTablesMatchTheCode)
{
  std::ifstream in(std::string(TABLETOP_SOURCE_DIR) + "/doc/nodelets.md");
  ASSERT_TRUE(in) << "cannot read doc/nodelets.md";
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string doc = ss.str();
  for (const char* stage : {"voxel_grid", "crop", "normals", "plane", "hull", "prism", "clusters"})
  {
    const std::string heading = std::string("#### `") + stage + "` parameters";
    EXPECT_NE(doc.find(heading), std::string::npos) << "doc/nodelets.md has no table for " << stage;
  }
  for (const char* stage : {"voxel_grid", "crop", "normals", "plane", "hull", "prism", "clusters"})
  {
    // The doc's table of this stage alone, regenerated: a drift names the stage.
    const std::string heading = std::string("#### `") + stage + "` parameters";
    const std::size_t at = doc.find(heading);
    if (at == std::string::npos) continue;
    const std::size_t end = doc.find("\n#", at + heading.size());
    const std::string section = doc.substr(at, end == std::string::npos ? std::string::npos : end - at + 1);
    int changed = -1;
    tabletop::updateParameterTables(section, changed);
    EXPECT_EQ(changed, 0) << "doc/nodelets.md's " << stage << " table differs from the code's parameter list:\n"
                          << tabletop::parameterTableMarkdown(stage)
                          << "run: tabletop_param_table --update doc/nodelets.md";
  }
}

TEST(ParamDocs, TableRowsComeFromTheParameterList)
{
  const std::string t = tabletop::parameterTableMarkdown("clusters");
  EXPECT_NE(t.find("| `tolerance` | double | 0.02 | [0.0005, 1.0] | m |"), std::string::npos) << t;
  EXPECT_NE(t.find("| `fold_angle_deg` |"), std::string::npos) << t;
  EXPECT_EQ(t.find("smooth_angle_deg"), std::string::npos) << t;
  EXPECT_NE(tabletop::parameterTableMarkdown("normals").find("grid \\| radius \\| knn"), std::string::npos);
  EXPECT_TRUE(tabletop::parameterTableMarkdown("nostage").empty());

  int changed = 0;
  const std::string stale = "#### `hull` parameters (x)\n\n| name |\n|---|\n| `scale` | old |\n\nafter\n";
  const std::string fixed = tabletop::updateParameterTables(stale, changed);
  EXPECT_EQ(changed, 1);
  EXPECT_EQ(fixed, "#### `hull` parameters (x)\n\n" + tabletop::parameterTableMarkdown("hull") + "\nafter\n");
}
