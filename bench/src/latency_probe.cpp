// tabletop_latency_probe: how late this machine wakes a thread that asks for nothing but 1 ms sleeps.
//
// bench/run starts one per CPU (pinned, SCHED_FIFO when allowed) during its fixed-rate runs, so that a
// latency episode of a measured system can be told apart from the machine itself stalling (a virtual
// CPU descheduled by its host wakes this thread late too, whatever runs on it).
//
//   tabletop_latency_probe [--cpu N] [--seconds S] [--threshold-ms T]
// Prints "late <steady clock s> <ms late>" for every wake-up later than T ms (default 10), then
// "summary cpu=N wakeups=... late_10ms=... late_50ms=... worst_ms=...". Ends early on SIGINT/SIGTERM.
#include <sched.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <thread>

namespace
{
std::atomic<bool> stop{false};
void onSignal(int)
{
  stop = true;
}
double now()
{
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}
}  // namespace

int main(int argc, char** argv)
{
  int cpu = -1;
  double seconds = 60.0, threshold_ms = 10.0;
  for (int i = 1; i < argc; ++i)
  {
    const std::string a = argv[i];
    if (a == "--cpu" && i + 1 < argc)
      cpu = std::atoi(argv[++i]);
    else if (a == "--seconds" && i + 1 < argc)
      seconds = std::atof(argv[++i]);
    else if (a == "--threshold-ms" && i + 1 < argc)
      threshold_ms = std::atof(argv[++i]);
    else
    {
      std::fprintf(stderr, "usage: tabletop_latency_probe [--cpu N] [--seconds S] [--threshold-ms T]\n");
      return 2;
    }
  }
  if (cpu >= 0)
  {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(cpu, &set);
    if (sched_setaffinity(0, sizeof(set), &set) != 0) std::perror("tabletop_latency_probe: sched_setaffinity");
  }
  sched_param prio{};
  prio.sched_priority = 50;
  const bool realtime = sched_setscheduler(0, SCHED_FIFO, &prio) == 0;  // else: normal priority, said in the summary
  std::signal(SIGINT, onSignal);
  std::signal(SIGTERM, onSignal);
  long wakeups = 0, late10 = 0, late50 = 0;
  double worst = 0.0;
  const double end = now() + seconds;
  while (!stop && now() < end)
  {
    const double before = now();
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
    const double late = (now() - before) * 1e3 - 1.0;
    ++wakeups;
    if (late > worst) worst = late;
    if (late > 10.0) ++late10;
    if (late > 50.0) ++late50;
    if (late > threshold_ms)
    {
      std::printf("late %.4f %.1f\n", before, late);
      std::fflush(stdout);
    }
  }
  std::printf("summary cpu=%d realtime=%d wakeups=%ld late_10ms=%ld late_50ms=%ld worst_ms=%.1f\n", cpu,
              realtime ? 1 : 0, wakeups, late10, late50, worst);
  return 0;
}
