/**
 * \file cloud_io.h
 * \brief Point cloud files for the offline tools: load a .pcd or .ply into the PCL type of its
 * layout (XYZ, XYZRGB, XYZI) plus an optional per-point `label` field, and write per-point labels
 * as a PCD or PLY (`x y z label`) with the input's width, height and point order, atomically, and
 * object meshes as PLY.
 *
 * ROS-free. Errors are tabletop::CloudIoError with a one-line reason (no file name, no newline),
 * so a tool can print "tool: <file>: <reason>".
 */
#pragma once

#include <pcl/PCLPointCloud2.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <tabletop_segmentation/mesh.h>
#include <tabletop_segmentation/point_types.h>

#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "common/malloc_tuning.h"

namespace tabletop
{

/// \brief A cloud file could not be read or written; what() is a one-line reason.
class CloudIoError : public std::runtime_error
{
public:
  explicit CloudIoError(const std::string& what) : std::runtime_error(what) {}
};

/// \brief A loaded cloud: exactly one of xyz / xyzrgb / xyzi is set, matching layout.
struct LoadedCloud
{
  std::string path;
  PointLayout layout = PointLayout::XYZ;
  std::string fields;  ///< the file's field names, comma separated, e.g. "label,x,y,z,rgba"
  uint32_t width = 0;  ///< as in the file; height > 1 means organized
  uint32_t height = 0;
  std::shared_ptr<const pcl::PointCloud<pcl::PointXYZ>> xyz;
  std::shared_ptr<const pcl::PointCloud<pcl::PointXYZRGB>> xyzrgb;
  std::shared_ptr<const pcl::PointCloud<pcl::PointXYZI>> xyzi;
  bool has_labels = false;       ///< the file has a `label` field
  std::vector<uint32_t> labels;  ///< per point, when has_labels
  std::string warning;           ///< non-empty when something was dropped (e.g. an unusable color field)

  /// \brief Number of points (width * height).
  std::size_t size() const { return static_cast<std::size_t>(width) * height; }
};

/// \brief Loads a .pcd or .ply file (other extensions: by content). Throws CloudIoError for a
/// missing, unreadable, empty or malformed file, a file that is not a point cloud, or one without
/// x, y, z fields.
LoadedCloud loadCloud(const std::string& path);

/// \brief Converts an in-memory PCLPointCloud2 the same way loadCloud does (path is only recorded).
/// Throws CloudIoError when x/y/z are missing or the blob is inconsistent.
LoadedCloud cloudFromBlob(const pcl::PCLPointCloud2& blob, const std::string& path = "");

/// \brief The field names of a PCD file from its header alone (cheap). Throws CloudIoError.
std::vector<std::string> pcdFieldNames(const std::string& path);

/// \brief Calls f(const pcl::PointCloud<T>&) with the cloud's typed points, T the layout's PCL
/// type, so callers write their code once. Returns what f returns (the same type for every T).
template <class F>
auto withTypedCloud(const LoadedCloud& c, F&& f) -> decltype(f(*c.xyz))
{
  switch (c.layout)
  {
    case PointLayout::XYZRGB:
      if (!c.xyzrgb) throw CloudIoError("internal: XYZRGB cloud missing");
      return f(*c.xyzrgb);
    case PointLayout::XYZI:
      if (!c.xyzi) throw CloudIoError("internal: XYZI cloud missing");
      return f(*c.xyzi);
    case PointLayout::XYZ:
    default:
      if (!c.xyz) throw CloudIoError("internal: XYZ cloud missing");
      return f(*c.xyz);
  }
}

/// \brief The label cloud: x, y, z of input and labels[i], same width, height, point order,
/// header and sensor pose. Throws CloudIoError when labels.size() != input.size().
template <typename PointT>
pcl::PointCloud<pcl::PointXYZL> makeLabelCloud(const pcl::PointCloud<PointT>& input,
                                               const std::vector<uint32_t>& labels);

/// \brief Writes a cloud as binary-compressed PCD atomically: into a temporary file in the same
/// directory, then renamed over path, so path is either untouched or complete. Throws CloudIoError.
void writePcdAtomic(const std::string& path, const pcl::PointCloud<pcl::PointXYZL>& cloud);

/// \brief Writes a cloud as binary PLY atomically (as writePcdAtomic), with PCL's camera element
/// so that the width and height (organized) read back as written. Throws CloudIoError.
void writePlyAtomic(const std::string& path, const pcl::PointCloud<pcl::PointXYZL>& cloud);

/// \brief writePlyAtomic for a path ending in .ply (any case), writePcdAtomic otherwise.
void writeLabelCloudAtomic(const std::string& path, const pcl::PointCloud<pcl::PointXYZL>& cloud);

/// \brief Writes a triangle mesh as binary PLY (vertex x y z, face vertex_indices) atomically.
/// Throws CloudIoError.
void writeMeshPlyAtomic(const std::string& path, const TriangleMesh& mesh);

/// \brief makeLabelCloud + writePcdAtomic for any loaded cloud.
void writeLabels(const std::string& path, const LoadedCloud& input, const std::vector<uint32_t>& labels);

/// \brief Writes text to path atomically (temporary file in the same directory, then rename). Throws CloudIoError.
void writeTextAtomic(const std::string& path, const std::string& text);

}  // namespace tabletop
