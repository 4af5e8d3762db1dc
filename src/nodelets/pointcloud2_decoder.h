/**
 * \file pointcloud2_decoder.h
 * \brief From a sensor_msgs/PointCloud2 (validated, any field order) to one of our typed clouds.
 */
#pragma once

#include <sensor_msgs/PointCloud2.h>
#include <tabletop_segmentation/cloud_message.h>
#include <tabletop_segmentation/point_types.h>

#include <cstddef>
#include <cstdint>
#include <string>

namespace tabletop
{
/// \brief What a stage asks for when it converts a serialized cloud: "auto" takes the layout from
/// the fields (normals kept when present), otherwise the given layout (without normals).
struct LayoutRequest
{
  bool automatic = true;
  PointLayout layout = PointLayout::XYZ;
};

/// \brief Parses "auto" | "xyz" | "xyzrgb" | "xyzi"; false for anything else.
bool parseLayoutRequest(const std::string& text, LayoutRequest& out);

/// \brief Checks a PointCloud2 for consistency: point_step covers every field, row_step >= width *
/// point_step, data holds row_step * height bytes, x/y/z exist as FLOAT32. Returns "" when valid,
/// else the reason.
std::string checkPointCloud2(const sensor_msgs::PointCloud2& msg);

/// \brief Gives the typed cloud of a message: the held one (no copy), or the raw PointCloud2
/// validated and converted per `request` (auto: by its fields, normals kept when present).
/// Returns "" on success, else why it failed (out is then monostate).
std::string resolveCloud(const CloudMessage& msg, const LayoutRequest& request, AnyCloud& out);

/// \brief "xyz", "xyzrgb", "xyzi", "xyz+normal", ... for messages, "none" for monostate.
std::string describe(const AnyCloud& cloud);

/// \brief Number of points of the held cloud (0 for monostate).
std::size_t cloudSize(const AnyCloud& cloud);

/// \brief checkPointCloud2() for a message whose bytes (data_size of them) are held elsewhere
/// (read straight from roscpp's buffer).
std::string checkPointCloud2Layout(const sensor_msgs::PointCloud2& msg, uint64_t data_size);

/// \brief The field named `name`, or null.
const sensor_msgs::PointField* findField(const sensor_msgs::PointCloud2& msg, const std::string& name);

/// \brief "x y z rgb ..." for messages.
std::string fieldNames(const sensor_msgs::PointCloud2& raw);

/// \brief The typed layout a valid message decodes to under `request` (found; normals when the
/// message has them and the request is automatic). "" on success, else why none fits.
std::string chooseLayout(const sensor_msgs::PointCloud2& raw, const LayoutRequest& request, PointLayout& found,
                         PointLayout& layout, bool& normals);

}  // namespace tabletop
