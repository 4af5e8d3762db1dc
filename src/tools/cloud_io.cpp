#include "tools/cloud_io.h"

#include <pcl/common/io.h>
#include <pcl/console/print.h>
#include <pcl/conversions.h>
#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <limits>
#include <new>
#include <sstream>

#include "tools/cloud_file_check.h"

namespace tabletop
{
namespace
{

/// Silences PCL's console output while alive (its messages are multi-line and we give our own).
class QuietPcl
{
public:
  QuietPcl() : old_(pcl::console::getVerbosityLevel()) { pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS); }
  ~QuietPcl() { pcl::console::setVerbosityLevel(old_); }
  QuietPcl(const QuietPcl&) = delete;
  QuietPcl& operator=(const QuietPcl&) = delete;

private:
  pcl::console::VERBOSITY_LEVEL old_;
};

std::string lower(std::string s)
{
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

std::string extensionOf(const std::string& path)
{
  const auto slash = path.find_last_of('/');
  const auto dot = path.find_last_of('.');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return "";
  return lower(path.substr(dot + 1));
}

/// Checks that path is an existing, readable, non-empty regular file; returns its first bytes.
std::string checkFile(const std::string& path)
{
  struct stat st;
  if (::stat(path.c_str(), &st) != 0) throw CloudIoError(std::strerror(errno));
  if (S_ISDIR(st.st_mode)) throw CloudIoError("is a directory, not a point cloud file");
  if (!S_ISREG(st.st_mode)) throw CloudIoError("not a regular file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw CloudIoError(std::string("cannot open: ") + std::strerror(errno));
  if (st.st_size == 0) throw CloudIoError("empty file");
  std::string head(64, '\0');
  in.read(&head[0], static_cast<std::streamsize>(head.size()));
  head.resize(static_cast<std::size_t>(in.gcount()));
  if (head.empty()) throw CloudIoError("cannot read");
  return head;
}

bool looksLikePly(const std::string& head)
{
  return head.compare(0, 3, "ply") == 0;
}

bool looksLikePcd(const std::string& head)
{
  // A PCD header starts with comments or one of its keywords.
  std::size_t i = 0;
  while (i < head.size() && (head[i] == ' ' || head[i] == '\t' || head[i] == '\r' || head[i] == '\n')) ++i;
  const std::string rest = head.substr(i);
  for (const char* kw :
       {"#", "VERSION", "FIELDS", "SIZE", "TYPE", "COUNT", "WIDTH", "HEIGHT", "VIEWPOINT", "POINTS", "DATA"})
    if (rest.compare(0, std::strlen(kw), kw) == 0) return true;
  return false;
}

const pcl::PCLPointField* findField(const pcl::PCLPointCloud2& blob, const std::string& name)
{
  for (const auto& f : blob.fields)
    if (f.name == name) return &f;
  return nullptr;
}

std::size_t datatypeSize(uint8_t t)
{
  switch (t)
  {
    case pcl::PCLPointField::INT8:
    case pcl::PCLPointField::UINT8:
      return 1;
    case pcl::PCLPointField::INT16:
    case pcl::PCLPointField::UINT16:
      return 2;
    case pcl::PCLPointField::INT32:
    case pcl::PCLPointField::UINT32:
    case pcl::PCLPointField::FLOAT32:
      return 4;
    case pcl::PCLPointField::FLOAT64:
      return 8;
    default:
      return 0;
  }
}

template <typename T>
double readAs(const uint8_t* p)
{
  T v;
  std::memcpy(&v, p, sizeof(T));
  return static_cast<double>(v);
}

double readScalar(const uint8_t* p, uint8_t t)
{
  switch (t)
  {
    case pcl::PCLPointField::INT8:
      return readAs<int8_t>(p);
    case pcl::PCLPointField::UINT8:
      return readAs<uint8_t>(p);
    case pcl::PCLPointField::INT16:
      return readAs<int16_t>(p);
    case pcl::PCLPointField::UINT16:
      return readAs<uint16_t>(p);
    case pcl::PCLPointField::INT32:
      return readAs<int32_t>(p);
    case pcl::PCLPointField::UINT32:
      return readAs<uint32_t>(p);
    case pcl::PCLPointField::FLOAT32:
      return readAs<float>(p);
    case pcl::PCLPointField::FLOAT64:
      return readAs<double>(p);
    default:
      return std::numeric_limits<double>::quiet_NaN();
  }
}

/// Byte offset of point i of the blob.
std::size_t pointOffset(const pcl::PCLPointCloud2& blob, std::size_t i)
{
  return (i / blob.width) * blob.row_step + (i % blob.width) * blob.point_step;
}

/// Values of one scalar field as doubles (any numeric type).
std::vector<double> fieldAsDouble(const pcl::PCLPointCloud2& blob, const pcl::PCLPointField& f)
{
  const std::size_t n = static_cast<std::size_t>(blob.width) * blob.height;
  std::vector<double> out(n);
  for (std::size_t i = 0; i < n; ++i) out[i] = readScalar(&blob.data[pointOffset(blob, i) + f.offset], f.datatype);
  return out;
}

/// Checks that the blob's sizes and field offsets are consistent, so nothing reads out of bounds.
void checkBlob(const pcl::PCLPointCloud2& blob)
{
  const std::size_t n = static_cast<std::size_t>(blob.width) * blob.height;
  if (n == 0) return;
  if (blob.point_step == 0) throw CloudIoError("malformed cloud: point size 0");
  if (blob.row_step < static_cast<std::size_t>(blob.width) * blob.point_step)
    throw CloudIoError("malformed cloud: row size smaller than width x point size");
  if (blob.data.size() < static_cast<std::size_t>(blob.height) * blob.row_step)
    throw CloudIoError("truncated data: " + std::to_string(blob.data.size()) + " bytes for " + std::to_string(n) +
                       " points");
  for (const auto& f : blob.fields)
  {
    const std::size_t s = datatypeSize(f.datatype);
    const std::size_t count = std::max<std::size_t>(f.count, 1);
    if (s != 0 && f.offset + s * count > blob.point_step)
      throw CloudIoError("malformed cloud: field '" + f.name + "' lies outside the point");
  }
}

bool isScalar(const pcl::PCLPointField* f, uint8_t type)
{
  return f != nullptr && f->datatype == type && f->count <= 1;
}

/// Overwrites member `m` of every point from field f when PCL's conversion could not map it
/// (f is not a single float32).
template <typename PointT, typename Setter>
void fillFromField(const pcl::PCLPointCloud2& blob, const pcl::PCLPointField* f, pcl::PointCloud<PointT>& cloud,
                   Setter set)
{
  if (f == nullptr || isScalar(f, pcl::PCLPointField::FLOAT32)) return;
  if (datatypeSize(f->datatype) == 0) throw CloudIoError("field '" + f->name + "' has an unsupported data type");
  const std::vector<double> v = fieldAsDouble(blob, *f);
  for (std::size_t i = 0; i < cloud.size(); ++i) set(cloud[i], static_cast<float>(v[i]));
}

template <typename PointT>
std::shared_ptr<const pcl::PointCloud<PointT>> convert(const pcl::PCLPointCloud2& blob)
{
  auto cloud = std::make_shared<pcl::PointCloud<PointT>>();
  if (static_cast<std::size_t>(blob.width) * blob.height == 0)
  {
    // fromPCLPointCloud2 walks every row even of an empty cloud: 2^31 of them for a file that
    // says width 0, height 2147483648 (seconds for nothing).
    cloud->width = blob.width;
    cloud->height = blob.height;
    return cloud;
  }
  pcl::fromPCLPointCloud2(blob, *cloud);
  // fromPCLPointCloud2 maps only fields of the exact type; coordinates stored as double,
  // int16 (some PLY files) or intensity as uint8 are converted here.
  fillFromField(blob, findField(blob, "x"), *cloud, [](PointT& p, float v) { p.x = v; });
  fillFromField(blob, findField(blob, "y"), *cloud, [](PointT& p, float v) { p.y = v; });
  fillFromField(blob, findField(blob, "z"), *cloud, [](PointT& p, float v) { p.z = v; });
  if constexpr (std::is_same<PointT, pcl::PointXYZI>::value)
    fillFromField(blob, findField(blob, "intensity"), *cloud, [](PointT& p, float v) { p.intensity = v; });
  cloud->width = blob.width;
  cloud->height = blob.height;
  return cloud;
}

std::string joinFieldNames(const pcl::PCLPointCloud2& blob)
{
  std::string s;
  for (const auto& f : blob.fields)
  {
    if (!s.empty()) s += ',';
    s += f.name;
  }
  return s;
}

}  // namespace

LoadedCloud cloudFromBlob(const pcl::PCLPointCloud2& blob, const std::string& path)
{
  QuietPcl quiet;
  LoadedCloud c;
  c.path = path;
  c.fields = joinFieldNames(blob);
  if (!layoutFromFields(c.fields, c.layout))
    throw CloudIoError("no x/y/z fields (fields: " + (c.fields.empty() ? std::string("none") : c.fields) + ")");
  checkBlob(blob);
  for (const char* axis : {"x", "y", "z"})
    if (datatypeSize(findField(blob, axis)->datatype) == 0)
      throw CloudIoError(std::string("field '") + axis + "' has an unsupported data type");
  c.width = blob.width;
  c.height = blob.height;

  if (c.layout == PointLayout::XYZRGB)
  {
    // PCL maps "rgb" (float32 or uint32) and "rgba" (uint32) to PointXYZRGB's color.
    const pcl::PCLPointField* rgb = findField(blob, "rgb");
    const pcl::PCLPointField* rgba = findField(blob, "rgba");
    const bool ok =
        (rgb && (isScalar(rgb, pcl::PCLPointField::FLOAT32) || isScalar(rgb, pcl::PCLPointField::UINT32))) ||
        (rgba && isScalar(rgba, pcl::PCLPointField::UINT32));
    if (!ok)
    {
      c.warning = "color field is not a packed 32-bit rgb/rgba value: ignored";
      c.layout = findField(blob, "intensity") ? PointLayout::XYZI : PointLayout::XYZ;
    }
  }
  switch (c.layout)
  {
    case PointLayout::XYZRGB:
      c.xyzrgb = convert<pcl::PointXYZRGB>(blob);
      break;
    case PointLayout::XYZI:
      c.xyzi = convert<pcl::PointXYZI>(blob);
      break;
    case PointLayout::XYZ:
      c.xyz = convert<pcl::PointXYZ>(blob);
      break;
  }

  if (const pcl::PCLPointField* lf = findField(blob, "label"))
  {
    if (datatypeSize(lf->datatype) == 0) throw CloudIoError("field 'label' has an unsupported data type");
    const std::vector<double> v = fieldAsDouble(blob, *lf);
    c.labels.resize(v.size());
    for (std::size_t i = 0; i < v.size(); ++i)
    {
      if (!(v[i] >= 0.0 && v[i] <= 4294967295.0) || v[i] != std::floor(v[i]))
        throw CloudIoError("field 'label' holds a value that is not a label (point " + std::to_string(i) + ")");
      c.labels[i] = static_cast<uint32_t>(v[i]);
    }
    c.has_labels = true;
  }
  return c;
}

LoadedCloud loadCloud(const std::string& path)
{
  const std::string head = checkFile(path);
  std::string ext = extensionOf(path);
  if (ext != "pcd" && ext != "ply")
  {
    if (looksLikePly(head))
      ext = "ply";
    else if (looksLikePcd(head))
      ext = "pcd";
    else
      throw CloudIoError("not a point cloud file (expected .pcd or .ply)");
  }

  QuietPcl quiet;
  pcl::PCLPointCloud2 blob;
  if (ext == "ply")
  {
    if (!looksLikePly(head)) throw CloudIoError("not a PLY file (no 'ply' magic line)");
    checkPlyFile(path);  // PCL's reader trusts the header's counts
    int r = -1;
    try
    {
      r = pcl::io::loadPLYFile(path, blob);
    }
    catch (const std::bad_alloc&)
    {
      throw CloudIoError("unreadable PLY file: more points than can be loaded");
    }
    catch (const std::exception& e)
    {
      throw CloudIoError(std::string("unreadable PLY file: ") + e.what());
    }
    if (r < 0) throw CloudIoError("unreadable PLY file (malformed header or truncated data)");
  }
  else
  {
    if (!looksLikePcd(head)) throw CloudIoError("not a PCD file (no PCD header)");
    // PCL's reader allocates what the header declares and indexes with its sizes: check first.
    checkPcdFile(path);
    pcl::PCDReader reader;
    pcl::PCLPointCloud2 header_only;
    Eigen::Vector4f origin;
    Eigen::Quaternionf orientation;
    int version = 0, data_type = 0;
    unsigned int data_idx = 0;
    int r = -1;
    try
    {
      r = reader.readHeader(path, header_only, origin, orientation, version, data_type, data_idx);
    }
    catch (const std::bad_alloc&)
    {
      throw CloudIoError("malformed PCD header: more points than can be loaded");
    }
    catch (const std::exception& e)
    {
      throw CloudIoError(std::string("malformed PCD header: ") + e.what());
    }
    if (r < 0) throw CloudIoError("malformed PCD header");
    try
    {
      r = reader.read(path, blob, origin, orientation, version);
    }
    catch (const std::bad_alloc&)
    {
      throw CloudIoError("unreadable PCD data: more points than can be loaded");
    }
    catch (const std::exception& e)
    {
      throw CloudIoError(std::string("unreadable PCD data: ") + e.what());
    }
    if (r < 0) throw CloudIoError("unreadable PCD data (truncated or corrupt)");
  }
  if (blob.fields.empty()) throw CloudIoError("not a point cloud (no fields)");
  return cloudFromBlob(blob, path);
}

std::vector<std::string> pcdFieldNames(const std::string& path)
{
  const std::string head = checkFile(path);
  if (!looksLikePcd(head)) throw CloudIoError("not a PCD file (no PCD header)");
  // Our own parse: PCL's readHeader allocates the points the header declares.
  return checkPcdFile(path).fields;
}

template <typename PointT>
pcl::PointCloud<pcl::PointXYZL> makeLabelCloud(const pcl::PointCloud<PointT>& input,
                                               const std::vector<uint32_t>& labels)
{
  if (labels.size() != input.size())
    throw CloudIoError("label count " + std::to_string(labels.size()) + " differs from point count " +
                       std::to_string(input.size()));
  pcl::PointCloud<pcl::PointXYZL> out;
  out.header = input.header;
  out.sensor_origin_ = input.sensor_origin_;
  out.sensor_orientation_ = input.sensor_orientation_;
  out.resize(input.size());
  for (std::size_t i = 0; i < input.size(); ++i)
  {
    out[i].x = input[i].x;
    out[i].y = input[i].y;
    out[i].z = input[i].z;
    out[i].label = labels[i];
  }
  out.width = input.width;
  out.height = input.height;
  out.is_dense = input.is_dense;
  return out;
}

template pcl::PointCloud<pcl::PointXYZL> makeLabelCloud(const pcl::PointCloud<pcl::PointXYZ>&,
                                                        const std::vector<uint32_t>&);
template pcl::PointCloud<pcl::PointXYZL> makeLabelCloud(const pcl::PointCloud<pcl::PointXYZRGB>&,
                                                        const std::vector<uint32_t>&);
template pcl::PointCloud<pcl::PointXYZL> makeLabelCloud(const pcl::PointCloud<pcl::PointXYZI>&,
                                                        const std::vector<uint32_t>&);

namespace
{

/// Creates a unique temporary file next to path; returns its name.
std::string makeTempNextTo(const std::string& path)
{
  const auto slash = path.find_last_of('/');
  const std::string dir = slash == std::string::npos ? std::string(".") : path.substr(0, slash == 0 ? 1 : slash);
  const std::string base = slash == std::string::npos ? path : path.substr(slash + 1);
  if (base.empty()) throw CloudIoError("output path names a directory");
  struct stat st;
  if (::stat(dir.c_str(), &st) != 0 || !S_ISDIR(st.st_mode))
    throw CloudIoError("output directory " + dir + " does not exist");
  std::string tmpl = dir + "/." + base + ".tmp.XXXXXX";
  std::vector<char> buf(tmpl.begin(), tmpl.end());
  buf.push_back('\0');
  const int fd = ::mkstemp(buf.data());
  if (fd < 0) throw CloudIoError("cannot create a file in " + dir + ": " + std::strerror(errno));
  ::close(fd);
  return std::string(buf.data());
}

void commitTemp(const std::string& tmp, const std::string& path)
{
  // Make the data durable before the rename publishes it.
  {
    FILE* f = std::fopen(tmp.c_str(), "rb");
    if (f)
    {
      ::fsync(::fileno(f));
      std::fclose(f);
    }
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0)
  {
    const std::string err = std::strerror(errno);
    std::remove(tmp.c_str());
    throw CloudIoError("cannot rename into place: " + err);
  }
}

/// Runs write(tmp) into a temporary file next to path, then renames it over path.
/// write returns PCL's status (< 0 on failure).
template <class Write>
void writeAtomically(const std::string& path, Write&& write)
{
  const std::string tmp = makeTempNextTo(path);
  QuietPcl quiet;
  int r = -1;
  try
  {
    r = write(tmp);
  }
  catch (const std::exception& e)
  {
    std::remove(tmp.c_str());
    throw CloudIoError(std::string("cannot write: ") + e.what());
  }
  if (r < 0)
  {
    std::remove(tmp.c_str());
    throw CloudIoError("cannot write (disk full or permission denied?)");
  }
  // mkstemp creates the file 0600; give it the usual permissions.
  const mode_t mask = ::umask(0);
  ::umask(mask);
  ::chmod(tmp.c_str(), 0666 & ~mask);
  commitTemp(tmp, path);
}

bool hasPlyExtension(const std::string& path)
{
  const auto dot = path.find_last_of('.');
  if (dot == std::string::npos || path.find('/', dot) != std::string::npos) return false;
  std::string ext = path.substr(dot + 1);
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char ch) { return static_cast<char>(std::tolower(ch)); });
  return ext == "ply";
}

}  // namespace

void writePcdAtomic(const std::string& path, const pcl::PointCloud<pcl::PointXYZL>& cloud)
{
  writeAtomically(path,
                  [&](const std::string& tmp)
                  {
                    pcl::PCDWriter writer;
                    // binary_compressed refuses empty clouds; an empty result is written uncompressed.
                    return cloud.empty() ? writer.writeBinary(tmp, cloud) : writer.writeBinaryCompressed(tmp, cloud);
                  });
}

void writePlyAtomic(const std::string& path, const pcl::PointCloud<pcl::PointXYZL>& cloud)
{
  writeAtomically(path,
                  [&](const std::string& tmp)
                  {
                    pcl::PCLPointCloud2 blob;
                    pcl::toPCLPointCloud2(cloud, blob);
                    pcl::PLYWriter writer;
                    // The camera element keeps the width and height, so an organized result reads back organized.
                    return writer.writeBinary(tmp, blob, cloud.sensor_origin_, cloud.sensor_orientation_, true);
                  });
}

void writeLabelCloudAtomic(const std::string& path, const pcl::PointCloud<pcl::PointXYZL>& cloud)
{
  if (hasPlyExtension(path))
    writePlyAtomic(path, cloud);
  else
    writePcdAtomic(path, cloud);
}

void writeMeshPlyAtomic(const std::string& path, const TriangleMesh& mesh)
{
  writeAtomically(path,
                  [&](const std::string& tmp)
                  {
                    pcl::PolygonMesh pm;
                    pcl::PointCloud<pcl::PointXYZ> v;
                    v.reserve(mesh.vertices.size());
                    for (const auto& p : mesh.vertices) v.push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
                    pcl::toPCLPointCloud2(v, pm.cloud);
                    pm.polygons.reserve(mesh.triangles.size());
                    for (const auto& t : mesh.triangles)
                    {
                      pcl::Vertices f;
                      for (uint32_t v : t) f.vertices.push_back(static_cast<pcl::index_t>(v));
                      pm.polygons.push_back(std::move(f));
                    }
                    return pcl::io::savePLYFileBinary(tmp, pm);
                  });
}

void writeLabels(const std::string& path, const LoadedCloud& input, const std::vector<uint32_t>& labels)
{
  withTypedCloud(input, [&](const auto& cloud) { writePcdAtomic(path, makeLabelCloud(cloud, labels)); });
}

void writeTextAtomic(const std::string& path, const std::string& text)
{
  const std::string tmp = makeTempNextTo(path);
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    out << text;
    out.flush();
    if (!out)
    {
      std::remove(tmp.c_str());
      throw CloudIoError("cannot write");
    }
  }
  const mode_t mask = ::umask(0);
  ::umask(mask);
  ::chmod(tmp.c_str(), 0666 & ~mask);
  commitTemp(tmp, path);
}

}  // namespace tabletop
