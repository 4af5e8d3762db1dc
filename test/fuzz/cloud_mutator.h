/**
 * \file cloud_mutator.h
 * \brief Seeded malformed sensor_msgs/PointCloud2 messages for the pipelines' inputs: wrong,
 * duplicate and missing fields, offsets past point_step, row_step and data-size lies, width x
 * height overflow, big-endian, counts > 1, other datatypes, NaN / Inf / huge coordinates, tiny and
 * huge clouds, random bytes, odd frame_ids and stamps, with valid frames between.
 */
#pragma once

#include <sensor_msgs/PointCloud2.h>

#include <cstdint>
#include <random>
#include <string>
#include <vector>

namespace tabletop
{
namespace fuzz
{

/// \brief What a pipeline must answer a mutant with.
enum class Expect
{
  Valid,    ///< a well-formed cloud of a table scene: a result whose status starts with "ok"
  Invalid,  ///< cannot be read (the layout lies): an empty result whose status is "invalid input"
  Any       ///< a result, empty or not (the content decides)
};

/// \brief The valid clouds the mutations start from.
struct CloudSeeds
{
  std::vector<sensor_msgs::PointCloud2> clouds;  ///< xyzrgb, xyz, xyzi (small), xyzrgb 640x480
  std::vector<std::string> kinds;
  sensor_msgs::PointCloud2 huge;  ///< ~1.2 million points (the 640x480 scene, each point 4 times)
};

/// \brief The scene generator's scene `scene_seed` in the seeds' layouts.
CloudSeeds makeCloudSeeds(uint32_t scene_seed);

/// \brief One message to publish: the cloud (its header's stamp and frame_id set, maybe oddly),
/// what was done to it and what it must be answered with.
struct CloudMutant
{
  sensor_msgs::PointCloud2 cloud;
  std::string description;
  Expect expect = Expect::Any;
};

/// \brief The next message of a seeded stream: about 40 % valid frames (some with odd but legal
/// frame_ids and stamps), the rest 1-2 mutations. `index` is the message's position in the stream
/// (the stamps go forward with it, except where a mutation sends them back or to the edges).
CloudMutant mutateCloud(const CloudSeeds& seeds, std::mt19937& rng, std::size_t index);

const char* expectName(Expect e);

/// \brief stamp + seconds, clamped to what a ros::Time can hold (0 .. 4294967295 s): an earlier
/// mutation may have put the stamp at an edge already, and ros::Time throws outside it.
ros::Time shiftedStamp(const ros::Time& stamp, double seconds);

}  // namespace fuzz
}  // namespace tabletop
