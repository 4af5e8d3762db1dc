/**
 * \file shelves.h
 * \brief Synthetic scenes with two or three horizontal surfaces at different heights (the table,
 * a side table beside it, a shelf board behind it), objects on each, and ground truth saying
 * which surface every object stands on.
 *
 * Labels extend the mOSD convention of scene_generator.h: 0 invalid, 1 the table, 2 and 3 the
 * other surfaces (mOSD's 1-9 are all "table"), 20, 30, ... the objects. The surfaces' projections
 * onto the floor do not overlap (a gap of 5-8 cm), so no surface stands in another's prism.
 * Everything is a pure function of the seed, as in scene_generator.h.
 */
#pragma once

#include <string>
#include <vector>

#include "scene/scene_generator.h"

namespace tabletop
{
namespace scene
{

/// \brief Fewest and most surfaces generateShelfScene() makes.
constexpr int kMinShelfSurfaces = 2;
constexpr int kMaxShelfSurfaces = 3;

/// \brief One horizontal surface of a shelf scene.
struct ShelfSurface
{
  uint32_t label = 0;                                      ///< 1 (the table), 2, 3
  std::string kind;                                        ///< "table", "side table" or "shelf"
  Eigen::Isometry3f pose = Eigen::Isometry3f::Identity();  ///< center of its top, z up (base frame)
  Eigen::Vector2f size = Eigen::Vector2f::Zero();          ///< meters along its x and y
  Eigen::Vector4f plane_camera = Eigen::Vector4f::Zero();  ///< its top: a b c d, unit normal up, camera frame
  int visible_points = 0;                                  ///< valid points with its label
};

/// \brief What generateShelfScene() makes.
struct ShelfSpec
{
  uint32_t seed = 0;
  int surfaces = 2;     ///< kMinShelfSurfaces .. kMaxShelfSurfaces
  int min_objects = 2;  ///< per surface, 1 .. 6
  int max_objects = 4;  ///< per surface, min_objects .. 6
  RenderSpec render;    ///< noise, holes and their seed
};

/// \brief A rendered shelf scene. scene.world.objects are the objects only (the surfaces other
/// than the table are in `surfaces`); scene.cloud carries the labels described above.
struct ShelfScene
{
  Scene scene;
  std::vector<ShelfSurface> surfaces;  ///< surfaces[0] is the table (label 1)
  std::vector<int> object_surface;     ///< per object of scene.world.objects: index into surfaces
};

/// \brief The table (0.6-0.8 x 0.5-0.6 m, top 0.65-0.8 m high); a side table to its left or right
/// (0.35-0.45 m square, top 12-25 cm lower or higher; lower with three surfaces); with three
/// surfaces also a shelf board behind it (15-28 cm higher). min..max boxes and cylinders (5-12 cm
/// wide) on each surface, none touching. The camera looks at the middle of the surfaces as a
/// robot's would, all in view.
/// \throws std::invalid_argument on an invalid spec
ShelfScene generateShelfScene(const ShelfSpec& spec);

/// \brief Ground truth as JSON: seed, camera, surfaces (label, kind, plane in the camera frame,
/// size, height, visible points), objects (label, shape, surface index and label, dimensions,
/// poses, color, visible points). Returns false when the file cannot be written.
bool writeShelfGroundTruthJson(const ShelfScene& scene, const std::string& path);

}  // namespace scene
}  // namespace tabletop
