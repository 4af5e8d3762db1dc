/**
 * \file scene_clutter.h
 * \brief Cluttered synthetic tables: many objects close together (scene_generator.h's World, Camera
 * and render(); the same label convention and ground truth).
 *
 * A clutter world packs 12-25 boxes and cylinders into the middle of the table: many in side
 * contact, some stacked two or three high, some standing just behind a taller object (partly hidden
 * from the robot's camera), and some flush pairs of equal boxes (same size and orientation, side by
 * side with their faces in one plane). Objects in contact or stacked get hues far apart, so a colour
 * edge marks where the geometry does not.
 *
 * A pure function of the seed, like generateWorld(). ROS-free.
 */
#pragma once

#include "scene/scene_generator.h"

namespace tabletop
{
namespace scene
{

/// \brief Largest number of objects generateClutterWorld() accepts.
constexpr int kMaxClutterObjects = 30;

/// \brief What generateClutterWorld() makes. Invalid values make it throw std::invalid_argument.
struct ClutterSpec
{
  uint32_t seed = 0;     ///< everything random in the world comes from this seed
  int min_objects = 12;  ///< 1 .. kMaxClutterObjects
  int max_objects = 25;  ///< min_objects .. kMaxClutterObjects
};

/// \brief A table (as generateWorld()) with min..max objects in clutter (see the file comment).
/// Object::stacked / supported_by / touching_labels say which objects stand on and touch which.
/// \throws std::invalid_argument on an invalid spec, std::runtime_error when min_objects cannot be placed
World generateClutterWorld(const ClutterSpec& spec);

/// \brief generateClutterWorld(seed) + defaultCamera() + render() with default specs, all seeded from seed.
Scene generateClutterScene(uint32_t seed);

}  // namespace scene
}  // namespace tabletop
