#include "file_mutator.h"

#include <pcl/common/io.h>
#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <thread>

#include "scene/scene_generator.h"

namespace tabletop
{
namespace fuzz
{
namespace
{

namespace fs = std::filesystem;

std::string readAll(const std::string& path)
{
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void writeAll(const std::string& path, const std::string& bytes)
{
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << bytes;
}

/// End of the header: after the DATA line (PCD) or the end_header line (PLY); npos when absent.
std::size_t headerEnd(const std::string& f)
{
  std::size_t at = f.find("\nDATA ");
  if (at == std::string::npos) at = f.find("\nend_header");
  if (at == std::string::npos) return std::string::npos;
  const std::size_t nl = f.find('\n', at + 1);
  return nl == std::string::npos ? f.size() : nl + 1;
}

const char* const kHostileTokens[] = {
    "-1",
    "0",
    "1",
    "-4",
    "3",
    "7",
    "8",
    "16",
    "1000000000",
    "99999999999",
    "4294967295",
    "4294967296",
    "18446744073709551615",
    "-2147483648",
    "2147483647",
    "nan",
    "inf",
    "-0",
    "1e9",
    "0x10",
    "abc",
    "",
    "F",
    "I",
    "U",
    "D",
    "list",
    "float",
    "double",
    "uchar",
    "vertex",
    "binary",
    "ascii",
    "binary_compressed",
    "x",
    "rgb",
    "1.5",
};

std::string randomDigits(std::mt19937& rng)
{
  std::uniform_int_distribution<int> len(1, 21), digit(0, 9);
  std::string s;
  for (int i = len(rng); i > 0; --i) s += static_cast<char>('0' + digit(rng));
  return s;
}

/// Replaces one whitespace-separated token of the header with a hostile one.
void replaceToken(std::string& f, std::mt19937& rng, std::string& what)
{
  const std::size_t end = std::min(headerEnd(f), f.size());
  if (end == 0 || end == std::string::npos) return;
  std::vector<std::pair<std::size_t, std::size_t>> tokens;
  for (std::size_t i = 0; i < end;)
  {
    while (i < end && (f[i] == ' ' || f[i] == '\n' || f[i] == '\r')) ++i;
    const std::size_t s = i;
    while (i < end && f[i] != ' ' && f[i] != '\n' && f[i] != '\r') ++i;
    if (i > s) tokens.emplace_back(s, i - s);
  }
  if (tokens.empty()) return;
  const auto t = tokens[std::uniform_int_distribution<std::size_t>(0, tokens.size() - 1)(rng)];
  std::string with;
  if (std::uniform_int_distribution<int>(0, 3)(rng) == 0)
    with = randomDigits(rng);
  else
    with = kHostileTokens[std::uniform_int_distribution<std::size_t>(0, std::size(kHostileTokens) - 1)(rng)];
  what += " token '" + f.substr(t.first, std::min<std::size_t>(t.second, 20)) + "'->'" + with + "'";
  f.replace(t.first, t.second, with);
}

/// Drops or duplicates one header line.
void editLine(std::string& f, std::mt19937& rng, std::string& what)
{
  const std::size_t end = headerEnd(f);
  if (end == std::string::npos || end == 0) return;
  std::vector<std::size_t> starts = {0};
  for (std::size_t i = 0; i + 1 < end; ++i)
    if (f[i] == '\n') starts.push_back(i + 1);
  const std::size_t k = std::uniform_int_distribution<std::size_t>(0, starts.size() - 1)(rng);
  const std::size_t s = starts[k], e = k + 1 < starts.size() ? starts[k + 1] : end;
  const std::string line = f.substr(s, e - s);
  if (std::uniform_int_distribution<int>(0, 1)(rng) == 0)
  {
    what += " drop line '" + line.substr(0, std::min<std::size_t>(line.size(), 20)) + "'";
    f.erase(s, e - s);
  }
  else
  {
    what += " duplicate line '" + line.substr(0, std::min<std::size_t>(line.size(), 20)) + "'";
    f.insert(s, line);
  }
}

/// Overwrites the compressed or uncompressed size of a binary_compressed PCD.
void compressedSizes(std::string& f, std::mt19937& rng, std::string& what)
{
  if (f.find("DATA binary_compressed") == std::string::npos) return;
  const std::size_t at = headerEnd(f);
  if (at == std::string::npos || at + 8 > f.size()) return;
  static const uint32_t values[] = {0u, 1u, 7u, 0xffffffffu, 0x7fffffffu, 0x80000000u, 1000000u};
  const int which = std::uniform_int_distribution<int>(0, 1)(rng);
  uint32_t v = std::uniform_int_distribution<int>(0, 3)(rng) == 0
                   ? static_cast<uint32_t>(rng())
                   : values[std::uniform_int_distribution<std::size_t>(0, std::size(values) - 1)(rng)];
  if (std::uniform_int_distribution<int>(0, 3)(rng) == 0)  // off by a little
  {
    uint32_t cur;
    std::memcpy(&cur, &f[at + 4 * which], 4);
    v = cur + static_cast<uint32_t>(std::uniform_int_distribution<int>(-8, 8)(rng));
  }
  std::memcpy(&f[at + 4 * which], &v, 4);
  what += std::string(which ? " uncompressed" : " compressed") + " size=" + std::to_string(v);
}

void truncate(std::string& f, std::mt19937& rng, std::string& what)
{
  if (f.empty()) return;
  const std::size_t n = std::uniform_int_distribution<std::size_t>(0, f.size() - 1)(rng);
  what += " truncate " + std::to_string(n) + "/" + std::to_string(f.size());
  f.resize(n);
}

void flipBytes(std::string& f, std::mt19937& rng, std::string& what)
{
  if (f.empty()) return;
  const int k = std::uniform_int_distribution<int>(1, 16)(rng);
  // mostly in the header and just after it (sizes, first points), sometimes anywhere
  const std::size_t end = headerEnd(f);
  const std::size_t span = std::uniform_int_distribution<int>(0, 1)(rng) == 0 && end != std::string::npos
                               ? std::min(f.size(), end + 64)
                               : f.size();
  for (int i = 0; i < k; ++i)
  {
    const std::size_t at = std::uniform_int_distribution<std::size_t>(0, span - 1)(rng);
    f[at] = static_cast<char>(f[at] ^ static_cast<char>(std::uniform_int_distribution<int>(1, 255)(rng)));
  }
  what += " flip " + std::to_string(k) + " bytes";
}

void garbage(std::string& f, std::mt19937& rng, std::string& what)
{
  const std::size_t n = std::uniform_int_distribution<std::size_t>(1, 4096)(rng);
  std::string g(n, '\0');
  for (auto& c : g) c = static_cast<char>(rng());
  const std::size_t at = std::uniform_int_distribution<int>(0, 1)(rng) == 0
                             ? f.size()
                             : std::uniform_int_distribution<std::size_t>(0, f.size())(rng);
  f.insert(at, g);
  what += " garbage " + std::to_string(n) + "@" + std::to_string(at);
}

}  // namespace

Seeds makeSeeds(uint32_t scene_seed, int step, const std::string& scratch_dir)
{
  const scene::Scene s = scene::generateScene(scene_seed);
  pcl::PointCloud<pcl::PointXYZRGB> small;
  small.width = s.cloud.width / static_cast<uint32_t>(step);
  small.height = s.cloud.height / static_cast<uint32_t>(step);
  small.resize(std::size_t(small.width) * small.height);
  for (uint32_t v = 0; v < small.height; ++v)
    for (uint32_t u = 0; u < small.width; ++u)
    {
      const auto& p = s.cloud.at(u * step, v * step);
      auto& q = small.at(u, v);
      q.x = p.x, q.y = p.y, q.z = p.z, q.rgba = p.rgba;
    }
  small.is_dense = false;
  fs::create_directories(scratch_dir);
  Seeds seeds;
  auto add = [&](const std::string& kind, const std::string& ext, auto&& write)
  {
    const std::string path = scratch_dir + "/seed." + ext;
    if (write(path) != 0) throw std::runtime_error("cannot write seed " + kind);
    seeds.files.emplace_back(ext, readAll(path));
    seeds.kinds.push_back(kind);
    fs::remove(path);
  };
  add("pcd ascii", "pcd", [&](const std::string& p) { return pcl::io::savePCDFileASCII(p, small); });
  add("pcd binary", "pcd", [&](const std::string& p) { return pcl::io::savePCDFileBinary(p, small); });
  add("pcd binary_compressed", "pcd",
      [&](const std::string& p) { return pcl::io::savePCDFileBinaryCompressed(p, small); });
  add("ply ascii", "ply", [&](const std::string& p) { return pcl::io::savePLYFileASCII(p, small); });
  add("ply binary", "ply", [&](const std::string& p) { return pcl::io::savePLYFileBinary(p, small); });
  return seeds;
}

Mutant mutate(const Seeds& seeds, std::mt19937& rng)
{
  const std::size_t k = std::uniform_int_distribution<std::size_t>(0, seeds.files.size() - 1)(rng);
  Mutant m;
  m.ext = seeds.files[k].first;
  m.bytes = seeds.files[k].second;
  m.description = seeds.kinds[k] + ":";
  const int n = std::uniform_int_distribution<int>(1, 3)(rng);
  for (int i = 0; i < n; ++i)
  {
    switch (std::uniform_int_distribution<int>(0, 9)(rng))
    {
      case 0:
      case 1:
      case 2:
        replaceToken(m.bytes, rng, m.description);
        break;
      case 3:
        editLine(m.bytes, rng, m.description);
        break;
      case 4:
      case 5:
        compressedSizes(m.bytes, rng, m.description);
        break;
      case 6:
        truncate(m.bytes, rng, m.description);
        break;
      case 7:
      case 8:
        flipBytes(m.bytes, rng, m.description);
        break;
      default:
        garbage(m.bytes, rng, m.description);
        break;
    }
  }
  return m;
}

namespace
{

struct Child
{
  bool exited = false, timed_out = false;
  int code = -1, signal = 0;
  long max_rss_kb = 0;
  double seconds = 0;
  std::string err;
};

/// Runs exe args with stdout to /dev/null, stderr captured, an address-space limit and a timeout.
Child runChild(const std::string& exe, const std::vector<std::string>& args, const std::string& err_path,
               double timeout_s, long as_mb)
{
  Child c;
  const auto start = std::chrono::steady_clock::now();
  const pid_t pid = ::fork();
  if (pid == 0)
  {
    rlimit lim{};
    lim.rlim_cur = lim.rlim_max = static_cast<rlim_t>(as_mb) * 1024 * 1024;
    ::setrlimit(RLIMIT_AS, &lim);
    rlimit core{};
    ::setrlimit(RLIMIT_CORE, &core);
    FILE* null = std::freopen("/dev/null", "w", stdout);
    FILE* err = std::freopen(err_path.c_str(), "w", stderr);
    (void)null;
    (void)err;
    std::vector<char*> argv;
    argv.push_back(const_cast<char*>(exe.c_str()));
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    ::execv(exe.c_str(), argv.data());
    ::_exit(127);
  }
  if (pid < 0)
  {
    c.err = "fork failed";
    return c;
  }
  int status = 0;
  rusage ru{};
  while (true)
  {
    const pid_t r = ::wait4(pid, &status, WNOHANG, &ru);
    if (r == pid) break;
    if (std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() > timeout_s)
    {
      c.timed_out = true;
      ::kill(pid, SIGKILL);
      ::wait4(pid, &status, 0, &ru);
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  c.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  c.max_rss_kb = ru.ru_maxrss;
  if (WIFEXITED(status))
  {
    c.exited = true;
    c.code = WEXITSTATUS(status);
  }
  else if (WIFSIGNALED(status))
    c.signal = WTERMSIG(status);
  c.err = readAll(err_path);
  return c;
}

std::vector<std::string> lines(const std::string& s)
{
  std::vector<std::string> out;
  std::istringstream in(s);
  std::string l;
  while (std::getline(in, l)) out.push_back(l);
  return out;
}

std::string describeChild(const Child& c)
{
  if (c.timed_out) return "no answer within the time limit (killed)";
  if (!c.exited) return "killed by signal " + std::to_string(c.signal) + " (" + strsignal(c.signal) + ")";
  return "exit " + std::to_string(c.code);
}

}  // namespace

Report run(const RunOptions& opts, void (*progress)(const Report&))
{
  Report rep;
  fs::create_directories(opts.work_dir);
  const Seeds seeds = makeSeeds(opts.seed, 8, opts.work_dir + "/seeds");
  std::mt19937 rng(opts.seed);
  const std::string tool = "tabletop_segment: ";
  for (std::size_t first = 0; first < opts.files; first += opts.batch)
  {
    const std::size_t count = std::min(opts.batch, opts.files - first);
    const std::string in = opts.work_dir + "/in-" + std::to_string(rep.batches);
    const std::string out = opts.work_dir + "/out-" + std::to_string(rep.batches);
    fs::remove_all(in);
    fs::remove_all(out);
    fs::create_directories(in);
    std::vector<std::string> names;
    std::map<std::string, std::string> description;
    for (std::size_t i = 0; i < count; ++i)
    {
      const Mutant m = mutate(seeds, rng);
      char name[32];
      std::snprintf(name, sizeof(name), "m%06zu.%s", first + i, m.ext.c_str());
      writeAll(in + "/" + name, m.bytes);
      names.push_back(name);
      description[name] = m.description;
    }
    ++rep.batches;
    if (opts.only_batch >= 0 && static_cast<long>(rep.batches - 1) != opts.only_batch)
    {
      fs::remove_all(in);
      continue;
    }
    const Child c = runChild(opts.segment_exe, {"--quiet", in, "--output", out}, opts.work_dir + "/stderr.txt",
                             opts.timeout_s, opts.address_space_mb);
    rep.max_batch_s = std::max(rep.max_batch_s, c.seconds);
    rep.max_rss_kb = std::max(rep.max_rss_kb, c.max_rss_kb);

    // The batch's contract: exit 0 / 1, and per file one line or one labels file, never both.
    std::string batch_problem;
    std::map<std::string, int> error_lines;
    if (!c.exited || (c.code != 0 && c.code != 1)) batch_problem = describeChild(c);
    for (const std::string& l : lines(c.err))
    {
      bool matched = false;
      if (l.rfind(tool, 0) == 0 && l.find(" inputs failed") != std::string::npos && l.find(": ") == tool.size() - 2)
        continue;  // the closing "N of M inputs failed"
      for (const auto& n : names)
        if (l.rfind(tool + in + "/" + n + ": ", 0) == 0 && l.size() > tool.size() + in.size() + n.size() + 3)
        {
          ++error_lines[n];
          matched = true;
          break;
        }
      if (!matched && batch_problem.empty()) batch_problem = "unexpected stderr line: " + l.substr(0, 200);
    }
    for (const auto& n : names)
    {
      Outcome o;
      o.path = in + "/" + n;
      o.description = description[n];
      const bool labels = fs::exists(out + "/" + fs::path(n).stem().string() + "_labels.pcd");
      const int errs = error_lines.count(n) ? error_lines[n] : 0;
      o.loaded = labels;
      if (!batch_problem.empty())
      {
        // Rerun alone to tell which file broke the batch.
        const std::string one = opts.work_dir + "/one_labels.pcd";
        fs::remove(one);
        const Child s = runChild(opts.segment_exe, {"--quiet", o.path, "--output", one}, opts.work_dir + "/stderr1.txt",
                                 opts.timeout_s, opts.address_space_mb);
        const auto ls = lines(s.err);
        if (s.exited && s.code == 0 && fs::exists(one) && ls.empty())
          o.ok = o.loaded = true;
        else if (s.exited && s.code == 1 && !fs::exists(one) && ls.size() == 1 &&
                 ls[0].rfind(tool + o.path + ": ", 0) == 0)
          o.ok = true, o.loaded = false;
        else
          o.why = describeChild(s) + ", stderr: " + s.err.substr(0, 300);
      }
      else if (errs == 1 && !labels)
        o.ok = true;
      else if (errs == 0 && labels)
        o.ok = true;
      else
        o.why = std::to_string(errs) + " error lines and " + (labels ? "a" : "no") + " labels file";
      ++rep.files;
      if (o.ok)
        ++(o.loaded ? rep.results : rep.refused);
      else
      {
        ++rep.failures;
        if (opts.keep_failures)
        {
          fs::create_directories(opts.work_dir + "/failures");
          fs::copy_file(o.path, opts.work_dir + "/failures/" + n, fs::copy_options::overwrite_existing);
        }
        rep.failed.push_back(o);
      }
    }
    if (batch_problem.empty() && ((c.code == 1) != !error_lines.empty()))
    {
      Outcome o;
      o.path = in;
      o.why = "exit " + std::to_string(c.code) + " with " + std::to_string(error_lines.size()) + " failed inputs";
      ++rep.failures;
      rep.failed.push_back(o);
    }
    fs::remove_all(out);
    if (opts.only_batch < 0) fs::remove_all(in);  // failing files were copied to failures/; a replayed batch is kept
    if (progress) progress(rep);
  }
  return rep;
}

}  // namespace fuzz
}  // namespace tabletop
