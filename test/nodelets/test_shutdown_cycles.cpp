// The short version of scripts/shutdown_cycles (the long one is `scripts/shutdown_cycles 100`):
// three start / stream / SIGINT cycles of the chain in tabletop_manager, each on its own master;
// none may crash, leave a core file or a node running, or fail to end within 30 s of SIGINT.
#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <string>

TEST(ShutdownCycles, ThreeCyclesClean)
{
  const std::string cmd = std::string("TABLETOP_BUILD_DIR='") + TABLETOP_BUILD_DIR + "' '" + TABLETOP_SOURCE_DIR +
                          "/scripts/shutdown_cycles' 3 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  ASSERT_NE(p, nullptr);
  std::string out;
  std::array<char, 4096> buf{};
  while (fgets(buf.data(), int(buf.size()), p)) out += buf.data();
  const int status = pclose(p);
  std::printf("%s", out.c_str());
  EXPECT_NE(out.find("3 cycles, 0 failed"), std::string::npos) << out;
  EXPECT_EQ(status, 0) << out;
}
