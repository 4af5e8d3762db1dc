// tabletop_param_table: prints one stage's parameter table (markdown) from the code's parameter
// list, or rewrites the tables of a doc in place (--update doc/nodelets.md).
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>

#include "tools/param_docs.h"

int main(int argc, char** argv)
{
  const std::string usage =
      "Usage: tabletop_param_table STAGE            print STAGE's parameter table (markdown)\n"
      "       tabletop_param_table --update DOC.md  rewrite the table under each \"#### `<stage>` parameters\"\n";
  if (argc == 2 && std::string(argv[1]) != "--help" && std::string(argv[1]) != "-h")
  {
    const std::string table = tabletop::parameterTableMarkdown(argv[1]);
    if (table.empty())
    {
      std::cerr << "tabletop_param_table: unknown stage '" << argv[1] << "'\n";
      return 1;
    }
    std::cout << table;
    return 0;
  }
  if (argc == 3 && std::string(argv[1]) == "--update")
  {
    std::ifstream in(argv[2]);
    if (!in)
    {
      std::cerr << "tabletop_param_table: cannot read " << argv[2] << "\n";
      return 1;
    }
    std::stringstream ss;
    ss << in.rdbuf();
    int changed = 0;
    const std::string out = tabletop::updateParameterTables(ss.str(), changed);
    in.close();
    std::ofstream(argv[2]) << out;
    std::cout << argv[2] << ": " << changed << " table(s) updated\n";
    return 0;
  }
  std::cout << usage;
  return argc == 2 ? 0 : 2;
}
