/**
 * \file scene_generator.h
 * \brief Deterministic synthetic tabletop RGB-D scenes with exact ground truth (mOSD label convention).
 *
 * A World (table + boxes and cylinders, some touching, some stacked) is generated from a seed, a
 * Camera is placed looking at it like a Kinect on a robot, and render() ray casts every pixel into
 * an organized 640x480 pcl::PointCloud<pcl::PointXYZRGBL> in the camera optical frame.
 *
 * Labels follow the Object Segmentation Database (mOSD): 0 invalid (NaN), 1 table, 20, 30, 40, ...
 * one per object. All lengths are meters, angles radians, unless a name says otherwise.
 *
 * Everything is a pure function of its inputs and seeds: no global state, no clock. The random
 * numbers come from std::mt19937 (explicitly seeded) with our own uniform/normal transforms, so the
 * scenes do not depend on the standard library's distributions.
 *
 * ROS-free: PCL common/io and Eigen only; does not depend on tabletop_core.
 */
#pragma once

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <vector>

namespace tabletop
{
namespace scene
{

/// \brief Label of invalid (NaN) points.
constexpr uint32_t kInvalidLabel = 0;
/// \brief Label of table points.
constexpr uint32_t kTableLabel = 1;
/// \brief Label of the first object; object i (0-based) has kFirstObjectLabel + kLabelStep * i.
constexpr uint32_t kFirstObjectLabel = 20;
/// \brief Distance between consecutive object labels.
constexpr uint32_t kLabelStep = 10;
/// \brief Largest number of objects generateWorld() accepts.
constexpr int kMaxObjects = 12;
/// \brief Largest number of cameras viewpointsAround() makes.
constexpr int kMaxViewpoints = 1000;

/// \brief What generateWorld() makes. Invalid values make generateWorld() throw std::invalid_argument.
struct WorldSpec
{
  uint32_t seed = 0;                   ///< everything random in the world comes from this seed
  int min_objects = 3;                 ///< 0 .. kMaxObjects
  int max_objects = 7;                 ///< min_objects .. kMaxObjects
  bool allow_stacked = true;           ///< some boxes may stand on other boxes
  bool allow_touching = true;          ///< some pairs of objects may be in contact side by side
  double stacked_probability = 0.3;    ///< 0..1, chance that an object is tried as stacked (when a support exists)
  double touching_probability = 0.25;  ///< 0..1, chance that an object is tried as touching another one
  double clearance = 0.03;             ///< meters, smallest gap between objects that do not touch (0.005 .. 0.2)
};

/// \brief One solid on the table.
struct Object
{
  uint32_t label = 0;                                      ///< mOSD label: 20, 30, 40, ...
  std::string shape;                                       ///< "box" or "cylinder"
  Eigen::Isometry3f pose = Eigen::Isometry3f::Identity();  ///< center of the solid (base frame)
  Eigen::Vector3f dimensions = Eigen::Vector3f::Zero();    ///< meters; box: x y z, cylinder: diameter diameter height
  uint8_t r = 0, g = 0, b = 0;                             ///< base color (the rendered points carry it, plus noise)
  bool stacked = false;                   ///< stands on another object (supported_by), not on the table
  bool touching = false;                  ///< in side contact with at least one other object (touching_labels)
  uint32_t supported_by = 0;              ///< label of the object below when stacked, else 0 (the table)
  std::vector<uint32_t> touching_labels;  ///< labels of the objects it is in side contact with
};

/// \brief The table and its objects, in a base frame with z up (a robot's base: x forward).
struct World
{
  uint32_t seed = 0;                                             ///< WorldSpec::seed it came from
  Eigen::Vector2f table_size = Eigen::Vector2f::Zero();          ///< meters, along the table frame's x and y
  float table_height = 0.f;                                      ///< meters, z of the table top in the base frame
  Eigen::Isometry3f table_pose = Eigen::Isometry3f::Identity();  ///< table frame: origin at the center of the top, z up
  uint8_t table_r = 0, table_g = 0, table_b = 0;                 ///< table color (low saturation)
  std::vector<Object> objects;                                   ///< labels 20, 30, ... in this order
};

/// \brief A pinhole RGB-D camera. The optical frame is REP-103 optical: z forward, x right, y down.
struct Camera
{
  int width = 640;
  int height = 480;
  double fx = 525, fy = 525;      ///< focal lengths, pixels
  double cx = 319.5, cy = 239.5;  ///< principal point, pixels
  Eigen::Isometry3f pose_in_base =
      Eigen::Isometry3f::Identity();  ///< optical frame in the base frame (p_base = pose * p_cam)
};

/// \brief Depth noise models of render() (RenderSpec::noise_model).
enum class NoiseModel
{
  kinect,  ///< structured light: white noise along the ray, sigma(z) = 0.0012 + 0.0019 (z - 0.4)^2 m
  stereo,  ///< block-matching stereo (f = 525 px, baseline 0.12 m): disparity noise correlated over
           ///< ~8 px patches (0.15 px) plus white (0.08 px), and disparities quantized to 1/8 px;
           ///< noisier than the Kinect beyond ~1 m, in blobs and steps rather than per pixel
  tof      ///< time of flight: white noise sigma(z) = 0.0015 + 0.0015 z m, and flying pixels: at a depth
           ///< edge (> 4 cm to a 4-neighbour) half of the pixels get a depth between the two surfaces
};

/// \brief Name of a noise model ("kinect", "stereo", "tof").
const char* noiseModelName(NoiseModel m);
/// \brief The noise model of a name (as noiseModelName). \throws std::invalid_argument for another name
NoiseModel noiseModelFromName(const std::string& name);

/// \brief Rendering options.
struct RenderSpec
{
  bool noise = true;                            ///< depth noise of noise_model, and color noise
  NoiseModel noise_model = NoiseModel::kinect;  ///< which depth noise, when noise
  bool nan_holes = true;                        ///< a few random elliptic blobs of invalid pixels
  uint32_t seed = 0;                            ///< seed of the noise and the holes
  float min_range = 0.3f;                       ///< meters, depths below are invalid (Kinect near limit)
  float max_range = 5.0f;                       ///< meters, depths beyond are invalid
};

/// \brief A rendered view with its ground truth.
struct Scene
{
  /// organized width x height, camera optical frame; invalid = NaN xyz with label 0; table 1; objects as in World
  pcl::PointCloud<pcl::PointXYZRGBL> cloud;
  Eigen::Vector4f table_plane_camera = Eigen::Vector4f::Zero();  ///< a b c d (unit normal pointing up), camera frame
  std::vector<Object> objects_camera;                            ///< World::objects with poses in the camera frame
  std::vector<int> visible_points;  ///< per object (same order), number of valid points with its label
  int table_points = 0;             ///< number of valid points labeled table
  Camera camera;                    ///< the camera it was rendered with
  World world;                      ///< the world it was rendered from
};

/// \brief Makes a table (0.8-1.6 m x 0.6-1.0 m, top 0.6-0.9 m high) in front of the base origin
/// and min..max boxes and cylinders (4-25 cm) on it without interpenetration; with the flags,
/// some pairs touch (faces in contact) and some boxes stand on other boxes. Distinct saturated colors.
/// \throws std::invalid_argument on an invalid spec
World generateWorld(const WorldSpec& spec);

/// \brief A camera 0.7-1.2 m from a point near the table center, pitched down so that the table
/// normal is 30-50 degrees from the camera's -y (mOSD has 34-43), most objects in view.
Camera defaultCamera(const World& world, uint32_t seed);

/// \brief n cameras at evenly spread azimuths around the table (each like defaultCamera()).
/// Returns an empty vector for n <= 0. \throws std::invalid_argument for n > kMaxViewpoints
std::vector<Camera> viewpointsAround(const World& world, int n, uint32_t seed);

/// \brief Ray casts every pixel against the table top (finite rectangle) and the objects, nearest
/// hit wins; rays that miss everything are NaN (no floor, no walls). Then noise and holes.
/// \throws std::invalid_argument for a camera with size outside [1, 8192] or a non-positive focal length
Scene render(const World& world, const Camera& camera, const RenderSpec& spec);

/// \brief generateWorld(seed) + defaultCamera() + render() with default specs, all seeded from seed.
Scene generateScene(uint32_t seed);

/// \brief The table plane (a b c d, unit normal up) in the camera frame.
Eigen::Vector4f tablePlaneInCamera(const World& world, const Camera& camera);

/// \brief Projects a base-frame point into the image. Returns false when it is behind the camera.
bool projectToImage(const Camera& camera, const Eigen::Vector3f& p_base, Eigen::Vector2f& pixel);

/// \brief Height of the object's top above the table top, meters.
float topAboveTable(const World& world, const Object& object);

/// \brief Writes the cloud as binary_compressed PCD (fields x y z rgba label), organized.
/// \throws std::runtime_error when the file cannot be written
void writeScenePcd(const Scene& scene, const std::string& path);

/// \brief Writes the ground truth as JSON: camera, table plane (camera frame), table size/pose,
/// per object label, shape, pose (camera and base frames), dimensions, color, visible points,
/// stacked/touching. Returns false when the file cannot be written.
bool writeGroundTruthJson(const Scene& scene, const std::string& path);

}  // namespace scene
}  // namespace tabletop
