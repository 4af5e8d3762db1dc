/**
 * \file cloud_file_check.h
 * \brief Checks of a PCD or PLY file's header against the file itself, made before the file is
 * handed to PCL's readers: those trust the header (they allocate what it declares, and index
 * with its sizes), so a header that lies crashes or exhausts the process.
 *
 * ROS-free. Errors are tabletop::CloudIoError with a one-line reason, like cloud_io.h's.
 */
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "tools/cloud_io.h"

namespace tabletop
{

/// \brief What a checked PCD header declares.
struct PcdHeader
{
  std::vector<std::string> fields;  ///< field names in file order
  std::vector<unsigned> sizes;      ///< bytes per element of each field (1, 2, 4 or 8)
  std::vector<char> types;          ///< 'I', 'U' or 'F' per field
  std::vector<uint64_t> counts;     ///< elements per field (>= 1)
  uint64_t width = 0, height = 0;
  uint64_t points = 0;       ///< width * height
  uint64_t point_size = 0;   ///< bytes of one point in binary data (sum of size * count)
  std::string data;          ///< "ascii", "binary" or "binary_compressed"
  uint64_t data_offset = 0;  ///< byte offset of the data in the file
};

/// \brief What a checked PLY header declares (elements in file order).
struct PlyHeader
{
  struct Element
  {
    std::string name;
    uint64_t count = 0;
    unsigned properties = 0;     ///< number of properties (lists included)
    uint64_t min_row_bytes = 0;  ///< the smallest binary row (lists empty)
  };
  std::string format;  ///< "ascii", "binary_little_endian" or "binary_big_endian"
  std::vector<Element> elements;
  uint64_t data_offset = 0;
};

/// \brief Parses and checks a PCD header given the file's first bytes (at least the whole header
/// and, for binary_compressed, the 8 size bytes after it) and the file's total size.
/// Checks field/size/type/count agreement, sizes and types PCL knows, non-negative counts,
/// POINTS == WIDTH x HEIGHT, and that the data the header declares fits in the file (binary:
/// points x point size; binary_compressed: the stored compressed size fits, the stored
/// uncompressed size is points x point size and within LZF's expansion of the compressed size;
/// ascii: at least two characters per value). Throws CloudIoError.
PcdHeader checkPcdHeader(const std::string& head, uint64_t file_size);

/// \brief checkPcdHeader on the file at path. Throws CloudIoError.
PcdHeader checkPcdFile(const std::string& path);

/// \brief Parses and checks a PLY header (format, elements, property types, counts) against the
/// file's size: each element's rows, at their smallest, must fit in the data. Throws CloudIoError.
PlyHeader checkPlyHeader(const std::string& head, uint64_t file_size);

/// \brief checkPlyHeader on the file at path. Throws CloudIoError.
PlyHeader checkPlyFile(const std::string& path);

}  // namespace tabletop
