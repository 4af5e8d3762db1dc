// tabletop_host_check: how fast this machine is right now, on work that is not ours.
//
// The same code costs up to 1.75x more on some hosts at some hours (a virtual machine shares its
// host's memory and cores). bench/run runs this before every system's round so that a run's numbers
// can be told apart from the host's state: the three figures below move with the host, never with
// our code, and a run whose figures moved is marked in results.md.
//
//   tabletop_host_check [--repeat N]
// Prints one line: "copy_gbps=.. chase_ns=.. compute_ns=.. loopback_ms=.. wake_us=.. steal_pct=.." (medians
// of N repeats, default 5):
//   copy_gbps   memcpy of a 128 MB buffer: memory bandwidth
//   chase_ns    one load of a random pointer chase through 128 MB: memory latency
// (128 MB: larger than the caches of most machines; this VM reports a 480 MB L3 shared with its
// host's other tenants, so here both figures also show how much of that cache is left to us)
//   compute_ns  one step of a dependent floating-point chain in registers: core speed
//   loopback_ms one 640x480 cloud's 9.8 MB through a loopback TCP connection, thread to thread: the
//               kernel path every ROS system's input takes (the in-process systems do not take it)
//   wake_us     one round trip of a byte between two threads on two CPUs through two pipes: a thread
//               woken by another on the other CPU, as in nodelet handoffs and ROS messages
//   steal_pct   CPU time the hypervisor took from this VM during the check (/proc/stat), in %
#include <arpa/inet.h>
#include <netinet/in.h>
#include <pthread.h>
#include <sched.h>
#include <sys/socket.h>
#include <unistd.h>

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
#include <thread>
#include <vector>

namespace
{
double now()
{
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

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
  if (!std::getline(f, line)) return;
  std::istringstream in(line);
  std::string cpu;
  in >> cpu;
  unsigned long long v;
  for (int k = 0; in >> v; ++k)
  {
    if (k < 8)  // user nice system idle iowait irq softirq steal (guest is counted in user)
      total += v;
    if (k == 7) steal = v;
  }
}

bool sendAll(int fd, const char* p, std::size_t n)
{
  while (n > 0)
  {
    const ssize_t w = ::send(fd, p, n, 0);
    if (w <= 0) return false;
    p += w, n -= static_cast<std::size_t>(w);
  }
  return true;
}

bool recvAll(int fd, char* p, std::size_t n)
{
  while (n > 0)
  {
    const ssize_t r = ::recv(fd, p, n, 0);
    if (r <= 0) return false;
    p += r, n -= static_cast<std::size_t>(r);
  }
  return true;
}

/// ms per 9.8 MB message through loopback TCP (sender thread, receiver here), one per repeat; empty
/// when sockets are unavailable.
std::vector<double> loopbackMs(int repeat)
{
  std::vector<double> out;
  constexpr std::size_t kMessage = 640 * 480 * 32;
  const int ls = ::socket(AF_INET, SOCK_STREAM, 0);
  if (ls < 0) return out;
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = 0;  // any free port
  socklen_t len = sizeof(a);
  if (::bind(ls, reinterpret_cast<sockaddr*>(&a), sizeof(a)) != 0 || ::listen(ls, 1) != 0 ||
      ::getsockname(ls, reinterpret_cast<sockaddr*>(&a), &len) != 0)
  {
    ::close(ls);
    return out;
  }
  const int cs = ::socket(AF_INET, SOCK_STREAM, 0);
  if (cs < 0 || ::connect(cs, reinterpret_cast<sockaddr*>(&a), sizeof(a)) != 0)
  {
    ::close(ls);
    if (cs >= 0) ::close(cs);
    return out;
  }
  const int rs = ::accept(ls, nullptr, nullptr);
  ::close(ls);
  if (rs < 0)
  {
    ::close(cs);
    return out;
  }
  std::vector<char> sbuf(kMessage, 2), rbuf(kMessage);
  char go = 0;
  std::thread sender(
      [&]
      {
        for (int r = 0; r < repeat + 1; ++r)
        {
          if (!recvAll(cs, &go, 1) || !sendAll(cs, sbuf.data(), kMessage)) return;
        }
      });
  for (int r = 0; r < repeat + 1; ++r)  // the first message warms the connection up, unmeasured
  {
    const double t = now();
    if (!sendAll(rs, &go, 1) || !recvAll(rs, rbuf.data(), kMessage)) break;
    if (r > 0) out.push_back((now() - t) * 1e3);
  }
  ::shutdown(rs, SHUT_RDWR);
  sender.join();
  ::close(rs);
  ::close(cs);
  return out;
}

/// us per round trip of one byte between two threads through two pipes (median of 2000 per repeat).
std::vector<double> wakeUs(int repeat)
{
  std::vector<double> out;
  int ping[2], pong[2];
  if (::pipe(ping) != 0) return out;
  if (::pipe(pong) != 0)
  {
    ::close(ping[0]), ::close(ping[1]);
    return out;
  }
  // The two threads on two different CPUs when there are two: a wake-up across CPUs, as between a
  // nodelet manager's threads (on one CPU a pipe round trip needs no wake-up of an idle CPU and is
  // 20-30x cheaper here).
  std::vector<int> cpus;
  {
    cpu_set_t set;
    CPU_ZERO(&set);
    if (::sched_getaffinity(0, sizeof(set), &set) == 0)
      for (int c = 0; c < CPU_SETSIZE && cpus.size() < 2; ++c)
        if (CPU_ISSET(c, &set)) cpus.push_back(c);
  }
  auto pin = [&](int which)
  {
    if (cpus.size() < 2) return;
    cpu_set_t one;
    CPU_ZERO(&one);
    CPU_SET(cpus[which], &one);
    ::pthread_setaffinity_np(::pthread_self(), sizeof(one), &one);
  };
  constexpr int kTrips = 2000;
  std::thread echo(
      [&]
      {
        pin(1);
        char c;
        for (int k = 0; k < repeat * kTrips; ++k)
          if (::read(ping[0], &c, 1) != 1 || ::write(pong[1], &c, 1) != 1) return;
      });
  cpu_set_t before;
  const bool restore = ::pthread_getaffinity_np(::pthread_self(), sizeof(before), &before) == 0;
  pin(0);
  for (int r = 0; r < repeat; ++r)
  {
    std::vector<double> trips;
    char c = 1;
    for (int k = 0; k < kTrips; ++k)
    {
      const double t = now();
      if (::write(ping[1], &c, 1) != 1 || ::read(pong[0], &c, 1) != 1) break;
      trips.push_back((now() - t) * 1e6);
    }
    out.push_back(median(trips));
  }
  if (restore) ::pthread_setaffinity_np(::pthread_self(), sizeof(before), &before);
  ::close(ping[1]);  // ends the echo thread's reads, should a trip have failed
  echo.join();
  for (int fd : {ping[0], pong[0], pong[1]}) ::close(fd);
  return out;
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
  const std::vector<double> loopback = loopbackMs(repeat);
  const std::vector<double> wake = wakeUs(repeat);
  cpuTimes(total1, steal1);
  const double steal_pct = total1 > total0 ? 100.0 * (steal1 - steal0) / (total1 - total0) : 0.0;
  // at, x and dst are printed to stderr so that the compiler keeps the loops.
  std::fprintf(stderr, "(%u %.3f %d)\n", at, x, dst[kBytes / 2]);
  std::printf("copy_gbps=%.2f chase_ns=%.1f compute_ns=%.3f loopback_ms=%.2f wake_us=%.1f steal_pct=%.1f\n",
              median(copy), median(chase), median(compute), loopback.empty() ? -1.0 : median(loopback),
              wake.empty() ? -1.0 : median(wake), steal_pct);
  return 0;
}
