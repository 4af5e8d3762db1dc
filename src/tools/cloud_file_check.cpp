#include "tools/cloud_file_check.h"

#include <sys/stat.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <set>

namespace tabletop
{
namespace
{

// A header longer than this is not a header: PCL's readers would scan a garbage file for it.
constexpr std::size_t kMaxHeaderBytes = 1 << 20;
// Fields per point and elements per field beyond these are not a point cloud (and keep the
// products below far from overflow).
constexpr uint64_t kMaxFields = 4096;
constexpr uint64_t kMaxCount = 1 << 20;
// LZF turns at most 3 input bytes into 264 output bytes (a back reference), so a stored
// uncompressed size above this multiple of the compressed size is a lie.
constexpr uint64_t kLzfMaxExpansion = 88;

std::vector<std::string> split(const std::string& line)
{
  std::vector<std::string> out;
  std::size_t i = 0;
  while (i < line.size())
  {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t' || line[i] == '\r')) ++i;
    const std::size_t start = i;
    while (i < line.size() && line[i] != ' ' && line[i] != '\t' && line[i] != '\r') ++i;
    if (i > start) out.push_back(line.substr(start, i - start));
  }
  return out;
}

/// A printable excerpt of a token for an error message (no control bytes, bounded length).
std::string shown(const std::string& s)
{
  std::string out;
  for (unsigned char c : s.substr(0, 24)) out += (c >= 32 && c < 127) ? static_cast<char>(c) : '?';
  if (s.size() > 24) out += "...";
  return out;
}

/// A decimal count: digits only (no sign, no exponent), at most max.
uint64_t parseCount(const std::string& token, uint64_t max, const std::string& what)
{
  if (token.empty() || token.size() > 20) throw CloudIoError(what + " '" + shown(token) + "' is not a count");
  uint64_t v = 0;
  for (char c : token)
  {
    if (c < '0' || c > '9') throw CloudIoError(what + " '" + shown(token) + "' is not a count");
    if (v > (std::numeric_limits<uint64_t>::max() - 9) / 10)
      throw CloudIoError(what + " " + shown(token) + " is too large");
    v = v * 10 + static_cast<uint64_t>(c - '0');
  }
  if (v > max) throw CloudIoError(what + " " + shown(token) + " is too large (at most " + std::to_string(max) + ")");
  return v;
}

bool isNumber(const std::string& token)
{
  if (token.empty()) return false;
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(token.c_str(), &end);
  return end == token.c_str() + token.size() && errno == 0 && std::isfinite(v);
}

/// a * b, or a CloudIoError when it overflows.
uint64_t mul(uint64_t a, uint64_t b, const std::string& what)
{
  uint64_t r = 0;
  if (__builtin_mul_overflow(a, b, &r)) throw CloudIoError(what + " overflows");
  return r;
}

uint64_t add(uint64_t a, uint64_t b, const std::string& what)
{
  uint64_t r = 0;
  if (__builtin_add_overflow(a, b, &r)) throw CloudIoError(what + " overflows");
  return r;
}

/// Reads the file's size and its first bytes (up to the header limit plus a little).
std::string readHead(const std::string& path, uint64_t* file_size)
{
  struct stat st;
  if (::stat(path.c_str(), &st) != 0) throw CloudIoError(std::strerror(errno));
  if (!S_ISREG(st.st_mode)) throw CloudIoError("not a regular file");
  *file_size = static_cast<uint64_t>(st.st_size);
  std::ifstream in(path, std::ios::binary);
  if (!in) throw CloudIoError(std::string("cannot open: ") + std::strerror(errno));
  std::string head(static_cast<std::size_t>(std::min<uint64_t>(*file_size, kMaxHeaderBytes + 16)), '\0');
  in.read(&head[0], static_cast<std::streamsize>(head.size()));
  head.resize(static_cast<std::size_t>(in.gcount()));
  return head;
}

/// Calls f(line) for each line of head until f returns true; returns the offset after that line,
/// or throws with missing when no line did before the header limit.
template <class F>
uint64_t eachLine(const std::string& head, const std::string& missing, F&& f)
{
  std::size_t pos = 0;
  while (pos < head.size() && pos < kMaxHeaderBytes)
  {
    std::size_t nl = head.find('\n', pos);
    const bool last = nl == std::string::npos;
    if (last) nl = head.size();
    if (f(head.substr(pos, nl - pos))) return last ? head.size() : nl + 1;
    pos = nl + 1;
  }
  throw CloudIoError(missing);
}

}  // namespace

PcdHeader checkPcdHeader(const std::string& head, uint64_t file_size)
{
  PcdHeader h;
  std::set<std::string> seen;
  bool have_width = false, have_height = false, have_points = false, have_count = false;
  uint64_t points = 0;
  const std::string bad = "malformed PCD header: ";
  h.data_offset = eachLine(head, bad + "no DATA line",
                           [&](const std::string& line)
                           {
                             const std::vector<std::string> t = split(line);
                             if (t.empty() || t[0][0] == '#') return false;
                             std::string key = t[0];
                             if (key == "COLUMNS") key = "FIELDS";  // PCD v0.5
                             if (!seen.insert(key).second) throw CloudIoError(bad + key + " given twice");
                             const std::size_t n = t.size() - 1;
                             auto needFields = [&]()
                             {
                               if (h.fields.empty()) throw CloudIoError(bad + key + " before FIELDS");
                               if (n != h.fields.size())
                                 throw CloudIoError(bad + key + " has " + std::to_string(n) + " entries for " +
                                                    std::to_string(h.fields.size()) + " fields");
                             };
                             if (key == "VERSION")
                             {
                               if (n != 1) throw CloudIoError(bad + "VERSION takes one value");
                             }
                             else if (key == "FIELDS")
                             {
                               if (n == 0) throw CloudIoError(bad + "no fields");
                               if (n > kMaxFields)
                                 throw CloudIoError(bad + "more than " + std::to_string(kMaxFields) + " fields");
                               h.fields.assign(t.begin() + 1, t.end());
                             }
                             else if (key == "SIZE")
                             {
                               needFields();
                               for (std::size_t i = 1; i <= n; ++i)
                               {
                                 const uint64_t s = parseCount(t[i], 8, bad + "SIZE");
                                 if (s != 1 && s != 2 && s != 4 && s != 8)
                                   throw CloudIoError(bad + "SIZE " + shown(t[i]) + " of field '" +
                                                      shown(h.fields[i - 1]) + "' is not 1, 2, 4 or 8");
                                 h.sizes.push_back(static_cast<unsigned>(s));
                               }
                             }
                             else if (key == "TYPE")
                             {
                               needFields();
                               for (std::size_t i = 1; i <= n; ++i)
                               {
                                 if (t[i] != "I" && t[i] != "U" && t[i] != "F")
                                   throw CloudIoError(bad + "TYPE " + shown(t[i]) + " of field '" +
                                                      shown(h.fields[i - 1]) + "' is not I, U or F");
                                 h.types.push_back(t[i][0]);
                               }
                             }
                             else if (key == "COUNT")
                             {
                               needFields();
                               have_count = true;
                               for (std::size_t i = 1; i <= n; ++i)
                               {
                                 const uint64_t c = parseCount(t[i], kMaxCount, bad + "COUNT");
                                 if (c == 0)
                                   throw CloudIoError(bad + "COUNT 0 of field '" + shown(h.fields[i - 1]) + "'");
                                 h.counts.push_back(c);
                               }
                             }
                             else if (key == "WIDTH" || key == "HEIGHT" || key == "POINTS")
                             {
                               if (n != 1) throw CloudIoError(bad + key + " takes one value");
                               const uint64_t v = parseCount(t[1], std::numeric_limits<uint32_t>::max(), bad + key);
                               if (key == "WIDTH") h.width = v, have_width = true;
                               if (key == "HEIGHT") h.height = v, have_height = true;
                               if (key == "POINTS") points = v, have_points = true;
                             }
                             else if (key == "VIEWPOINT")
                             {
                               if (n != 7) throw CloudIoError(bad + "VIEWPOINT takes 7 values");
                               for (std::size_t i = 1; i <= n; ++i)
                                 if (!isNumber(t[i]))
                                   throw CloudIoError(bad + "VIEWPOINT value '" + shown(t[i]) + "' is not a number");
                             }
                             else if (key == "DATA")
                             {
                               if (n != 1 || (t[1] != "ascii" && t[1] != "binary" && t[1] != "binary_compressed"))
                                 throw CloudIoError(bad + "DATA is not ascii, binary or binary_compressed");
                               h.data = t[1];
                               return true;
                             }
                             else
                               throw CloudIoError(bad + "unknown line '" + shown(key) + "'");
                             return false;
                           });

  if (h.fields.empty()) throw CloudIoError(bad + "no FIELDS");
  if (h.sizes.size() != h.fields.size()) throw CloudIoError(bad + "no SIZE");
  if (h.types.size() != h.fields.size()) throw CloudIoError(bad + "no TYPE");
  if (!have_count) h.counts.assign(h.fields.size(), 1);
  for (std::size_t i = 0; i < h.fields.size(); ++i)
    if (h.types[i] == 'F' && h.sizes[i] != 4 && h.sizes[i] != 8)
      throw CloudIoError(bad + "field '" + shown(h.fields[i]) + "' is a float of " + std::to_string(h.sizes[i]) +
                         " bytes");
  if (!have_width && !have_points) throw CloudIoError(bad + "neither WIDTH nor POINTS");
  if (!have_width) h.width = points;
  if (!have_height) h.height = 1;
  h.points = h.width * h.height;  // both fit in 32 bits
  if (have_points && points != h.points)
    throw CloudIoError(bad + "POINTS " + std::to_string(points) + " is not WIDTH x HEIGHT (" +
                       std::to_string(h.points) + ")");
  uint64_t values = 0;
  for (std::size_t i = 0; i < h.fields.size(); ++i)
  {
    h.point_size += h.sizes[i] * h.counts[i];
    values += h.counts[i];
  }

  if (h.data_offset > file_size) throw CloudIoError(bad + "header runs past the end of the file");
  const uint64_t available = file_size - h.data_offset;
  const uint64_t needed = mul(h.points, h.point_size, "the data size");
  const std::string declared = std::to_string(h.points) + " points of " + std::to_string(h.point_size) + " bytes";
  if (h.data == "binary")
  {
    if (needed > available)
      throw CloudIoError("truncated PCD data: " + declared + " need " + std::to_string(needed) +
                         " bytes, the file has " + std::to_string(available));
  }
  else if (h.data == "binary_compressed")
  {
    if (h.points == 0) return h;
    if (available < 8 || head.size() < h.data_offset + 8)
      throw CloudIoError("truncated PCD data: no compressed sizes after the header");
    uint32_t compressed = 0, uncompressed = 0;
    std::memcpy(&compressed, head.data() + h.data_offset, 4);
    std::memcpy(&uncompressed, head.data() + h.data_offset + 4, 4);
    if (uncompressed != needed)
      throw CloudIoError("corrupt PCD data: uncompressed size " + std::to_string(uncompressed) + " is not " + declared +
                         " (" + std::to_string(needed) + ")");
    if (compressed == 0 || compressed > available - 8)
      throw CloudIoError("truncated PCD data: compressed size " + std::to_string(compressed) + ", the file has " +
                         std::to_string(available - 8) + " bytes of data");
    if (uncompressed > mul(compressed, kLzfMaxExpansion, "the compressed size"))
      throw CloudIoError("corrupt PCD data: " + std::to_string(compressed) + " compressed bytes cannot hold " +
                         std::to_string(uncompressed));
  }
  else  // ascii: each value is at least one character and one separator (the last may lack it)
  {
    const uint64_t min_chars = mul(mul(h.points, values, "the value count"), 2, "the ascii size");
    if (min_chars > add(available, 1, "the data size"))
      throw CloudIoError("truncated PCD data: " + std::to_string(h.points) + " points of " + std::to_string(values) +
                         " values cannot fit in " + std::to_string(available) + " bytes");
  }
  return h;
}

PcdHeader checkPcdFile(const std::string& path)
{
  uint64_t size = 0;
  const std::string head = readHead(path, &size);
  return checkPcdHeader(head, size);
}

PlyHeader checkPlyHeader(const std::string& head, uint64_t file_size)
{
  static const std::map<std::string, unsigned> kTypeSize = {
      {"char", 1},  {"uchar", 1},   {"int8", 1},   {"uint8", 1},   {"short", 2}, {"ushort", 2},
      {"int16", 2}, {"uint16", 2},  {"int", 4},    {"uint", 4},    {"int32", 4}, {"uint32", 4},
      {"float", 4}, {"float32", 4}, {"double", 8}, {"float64", 8},
  };
  static const std::set<std::string> kIntegers = {"char",  "uchar",  "int8", "uint8", "short", "ushort",
                                                  "int16", "uint16", "int",  "uint",  "int32", "uint32"};
  const std::string bad = "malformed PLY header: ";
  PlyHeader h;
  bool first = true;
  std::set<std::string> names;
  h.data_offset = eachLine(
      head, bad + "no end_header line",
      [&](const std::string& line)
      {
        const std::vector<std::string> t = split(line);
        if (first)
        {
          if (t.size() != 1 || t[0] != "ply") throw CloudIoError("not a PLY file (no 'ply' magic line)");
          first = false;
          return false;
        }
        if (t.empty()) throw CloudIoError(bad + "empty line");
        const std::string& key = t[0];
        if (key == "comment" || key == "obj_info") return false;
        if (key == "end_header")
        {
          if (t.size() != 1) throw CloudIoError(bad + "end_header takes no value");
          return true;
        }
        if (key == "format")
        {
          if (!h.format.empty()) throw CloudIoError(bad + "format given twice");
          if (t.size() != 3 || (t[1] != "ascii" && t[1] != "binary_little_endian" && t[1] != "binary_big_endian") ||
              t[2] != "1.0")
            throw CloudIoError(bad + "format is not ascii / binary_little_endian / binary_big_endian 1.0");
          h.format = t[1];
          return false;
        }
        if (h.format.empty()) throw CloudIoError(bad + "'" + shown(key) + "' before the format line");
        if (key == "element")
        {
          if (t.size() != 3) throw CloudIoError(bad + "element takes a name and a count");
          if (!names.insert(t[1]).second) throw CloudIoError(bad + "element '" + shown(t[1]) + "' given twice");
          PlyHeader::Element e;
          e.name = t[1];
          e.count = parseCount(t[2], std::numeric_limits<uint32_t>::max(), bad + "element " + shown(t[1]) + " count");
          h.elements.push_back(e);
          return false;
        }
        if (key == "property")
        {
          if (h.elements.empty()) throw CloudIoError(bad + "property before any element");
          PlyHeader::Element& e = h.elements.back();
          if (t.size() >= 2 && t[1] == "list")
          {
            if (t.size() != 5) throw CloudIoError(bad + "property list takes two types and a name");
            if (!kIntegers.count(t[2]))
              throw CloudIoError(bad + "list count type '" + shown(t[2]) + "' is not an integer");
            if (!kTypeSize.count(t[3])) throw CloudIoError(bad + "unknown property type '" + shown(t[3]) + "'");
            e.min_row_bytes += kTypeSize.at(t[2]);  // an empty list is its count alone
          }
          else
          {
            if (t.size() != 3) throw CloudIoError(bad + "property takes a type and a name");
            const auto it = kTypeSize.find(t[1]);
            if (it == kTypeSize.end()) throw CloudIoError(bad + "unknown property type '" + shown(t[1]) + "'");
            e.min_row_bytes += it->second;
          }
          if (++e.properties > kMaxFields)
            throw CloudIoError(bad + "more than " + std::to_string(kMaxFields) + " properties");
          return false;
        }
        throw CloudIoError(bad + "unknown line '" + shown(key) + "'");
      });
  if (h.format.empty()) throw CloudIoError(bad + "no format line");

  if (h.data_offset > file_size) throw CloudIoError(bad + "header runs past the end of the file");
  const uint64_t available = file_size - h.data_offset;
  uint64_t needed = 0;
  for (const auto& e : h.elements)
  {
    // A row without properties takes no bytes, so nothing would bound how long a reader loops.
    if (e.count > 0 && e.properties == 0)
      throw CloudIoError(bad + "element '" + shown(e.name) + "' has rows but no properties");
    const uint64_t row = h.format == "ascii" ? 2 * static_cast<uint64_t>(e.properties) : e.min_row_bytes;
    needed = add(needed, mul(e.count, row, "the data size"), "the data size");
  }
  // an ascii file's last value may lack its newline
  if (h.format == "ascii" && needed > 0) --needed;
  if (needed > available)
    throw CloudIoError("truncated PLY data: the elements need at least " + std::to_string(needed) +
                       " bytes, the file has " + std::to_string(available));
  return h;
}

PlyHeader checkPlyFile(const std::string& path)
{
  uint64_t size = 0;
  const std::string head = readHead(path, &size);
  return checkPlyHeader(head, size);
}

}  // namespace tabletop
