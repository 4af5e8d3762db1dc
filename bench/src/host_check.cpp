// tabletop_host_check: how fast this machine is right now, on work that is not ours.
//
// The same code costs up to 1.75x more on some hosts at some hours (a virtual machine shares its
// host's memory and cores). bench/run runs this before every system's round so that a run's numbers
// can be told apart from the host's state: the three figures below move with the host, never with
// our code, and a run whose figures moved is marked in results.md.
//
//   tabletop_host_check [--repeat N]
// Prints one line: "copy_gbps=X chase_ns=Y compute_ns=Z steal_pct=W" (medians of N repeats, default 5):
//   copy_gbps   memcpy of a 128 MB buffer: memory bandwidth
//   chase_ns    one load of a random pointer chase through 128 MB: memory latency
// (128 MB: larger than the caches of most machines; this VM reports a 480 MB L3 shared with its
// host's other tenants, so here both figures also show how much of that cache is left to us)
//   compute_ns  one step of a dependent floating-point chain in registers: core speed
//   steal_pct   CPU time the hypervisor took from this VM during the check (/proc/stat), in %
#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <numeric>
#include <sstream>
#include <string>
#include <vector>

namespace
{
double now() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

double median(std::vector<double> v)
{
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}

/// Total and steal jiffies of all CPUs (first line of /proc/stat); zeros when unreadable.
void cpuTimes(unsigned long long& total, unsigned long long& steal)
{
  total = steal = 0;
  std::ifstream f("/proc/stat");
  std::string line;
  if (!std::getline(f, line))
    return;
  std::istringstream in(line);
  std::string cpu;
  in >> cpu;
  unsigned long long v;
  for (int k = 0; in >> v; ++k)
  {
    if (k < 8)  // user nice system idle iowait irq softirq steal (guest is counted in user)
      total += v;
    if (k == 7)
      steal = v;
  }
}
}  // namespace

int main(int argc, char** argv)
{
  int repeat = 5;
  for (int i = 1; i < argc; ++i)
  {
    const std::string a = argv[i];
    if (a == "--repeat" && i + 1 < argc)
      repeat = std::max(1, std::atoi(argv[++i]));
    else
    {
      std::fprintf(stderr, "usage: tabletop_host_check [--repeat N]\n");
      return 2;
    }
  }
  unsigned long long total0, steal0, total1, steal1;
  cpuTimes(total0, steal0);

  constexpr std::size_t kBytes = 128u << 20;
  std::vector<char> src(kBytes, 1), dst(kBytes, 0);
  std::vector<double> copy, chase, compute;
  // A random cycle through all slots: every load depends on the one before and misses the caches.
  const std::size_t slots = kBytes / sizeof(uint32_t);
  std::vector<uint32_t> next(slots);
  {
    // Sattolo's shuffle (one cycle through every slot) with a xorshift generator: fast to build.
    std::iota(next.begin(), next.end(), 0u);
    uint64_t state = 88172645463325252ull;
    for (std::size_t k = slots - 1; k > 0; --k)
    {
      state ^= state << 13, state ^= state >> 7, state ^= state << 17;
      std::swap(next[k], next[state % k]);
    }
  }
  uint32_t at = 0;
  double x = 1.0;
  for (int r = 0; r < repeat; ++r)
  {
    src[static_cast<std::size_t>(r) * 4096 % kBytes] = static_cast<char>(r);
    double t = now();
    std::memcpy(dst.data(), src.data(), kBytes);
    asm volatile("" ::: "memory");
    copy.push_back(kBytes / (now() - t) / 1e9);

    constexpr int kLoads = 1 << 19;
    t = now();
    for (int k = 0; k < kLoads; ++k)
    {
      at = next[at];
      asm volatile("" : "+r"(at));  // kept inside the timed region (the result is used only at the end)
    }
    chase.push_back((now() - t) / kLoads * 1e9);

    constexpr int kSteps = 10000000;
    t = now();
    for (int k = 0; k < kSteps; ++k)
    {
      x = x * 0.999999 + 1e-6;  // a dependent multiply-add chain: its latency, not memory
      asm volatile("" : "+x"(x));
    }
    compute.push_back((now() - t) / kSteps * 1e9);
  }
  cpuTimes(total1, steal1);
  const double steal_pct = total1 > total0 ? 100.0 * (steal1 - steal0) / (total1 - total0) : 0.0;
  // at, x and dst are printed to stderr so that the compiler keeps the loops.
  std::fprintf(stderr, "(%u %.3f %d)\n", at, x, dst[kBytes / 2]);
  std::printf("copy_gbps=%.2f chase_ns=%.1f compute_ns=%.3f steal_pct=%.1f\n", median(copy), median(chase),
              median(compute), steal_pct);
  return 0;
}
