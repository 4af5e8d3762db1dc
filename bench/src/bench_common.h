/**
 * \file bench_common.h
 * \brief Small helpers shared by the benchmark executables: process CPU time and memory from
 * /proc, scene list loading, one-line result output. Benchmarks only; not part of the package API.
 */
#pragma once

#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace tabletop
{
namespace bench
{

/// \brief utime + stime of a process (all its threads), seconds, from /proc/<pid>/stat; -1 on error.
inline double processCpuSeconds(int pid)
{
  std::ifstream f("/proc/" + (pid > 0 ? std::to_string(pid) : std::string("self")) + "/stat");
  std::string line;
  if (!std::getline(f, line)) return -1.0;
  // the command name (field 2) may contain spaces: fields after the last ')'
  const std::size_t close = line.rfind(')');
  if (close == std::string::npos) return -1.0;
  std::istringstream rest(line.substr(close + 2));
  std::string field;
  unsigned long long utime = 0, stime = 0;
  // fields from 3 on: state(3) ... utime(14) stime(15)
  for (int i = 3; i <= 15 && (rest >> field); ++i)
  {
    if (i == 14) utime = std::stoull(field);
    if (i == 15) stime = std::stoull(field);
  }
  return static_cast<double>(utime + stime) / static_cast<double>(sysconf(_SC_CLK_TCK));
}

/// \brief A "VmXXX:" value of /proc/<pid>/status in kB (VmHWM = peak RSS, VmRSS = current); -1 on error.
inline long processStatusKb(int pid, const std::string& key)
{
  std::ifstream f("/proc/" + (pid > 0 ? std::to_string(pid) : std::string("self")) + "/status");
  std::string line;
  while (std::getline(f, line))
    if (line.compare(0, key.size() + 1, key + ":") == 0) return std::stol(line.substr(key.size() + 1));
  return -1;
}

/// \brief Seconds on the monotonic clock.
inline double monotonicSeconds()
{
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

/// \brief Lines of a text file (a scene list), empty lines and '#' comments skipped.
inline std::vector<std::string> readLines(const std::string& path)
{
  std::vector<std::string> out;
  std::ifstream f(path);
  std::string line;
  while (std::getline(f, line))
    if (!line.empty() && line[0] != '#') out.push_back(line);
  return out;
}

/// \brief Per-frame record written by every bench: one line "frame scene latency_ms objects".
struct FrameRecord
{
  int frame = 0;
  int scene = 0;
  double latency_ms = 0.0;
  int objects = 0;
  double sent_s = 0.0;  // when the frame was due / published (steady clock, s): lines frames up with other logs
};

/// \brief Writes the per-frame records as CSV (frame,scene,latency_ms,objects,sent_s). False on error.
inline bool writeFrames(const std::string& path, const std::vector<FrameRecord>& frames)
{
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (!f) return false;
  std::fprintf(f, "frame,scene,latency_ms,objects,sent_s\n");
  for (const FrameRecord& r : frames)
    std::fprintf(f, "%d,%d,%.4f,%d,%.4f\n", r.frame, r.scene, r.latency_ms, r.objects, r.sent_s);
  return std::fclose(f) == 0;
}

}  // namespace bench
}  // namespace tabletop
