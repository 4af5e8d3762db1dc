/**
 * \file params.h
 * \brief Plain, validated parameter structs for every stage of the tabletop pipeline.
 *
 * Every struct lists its fields once, in `visit()`: name, default, range, unit and
 * description. That single list drives validation, YAML loading (offline tools), ROS
 * parameter loading and dynamic_reconfigure (nodelets), and the test that checks that
 * config/tabletop.yaml and the cfg/ files agree with the core's defaults.
 *
 * No roscpp here.
 */
#pragma once

#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

namespace tabletop
{

/// \brief Thrown when a parameter is outside its allowed range; the message names field, value and range.
class InvalidParameter : public std::invalid_argument
{
public:
  explicit InvalidParameter(const std::string& what) : std::invalid_argument(what) {}
};

/// \brief Description of one parameter, as seen by a visitor.
struct ParamInfo
{
  const char* name;         ///< key inside its stage, e.g. "leaf_size"
  double min;               ///< smallest allowed value (numbers), ignored for strings
  double max;               ///< largest allowed value (numbers), ignored for strings
  const char* unit;         ///< "m", "deg", "points", "" ...
  const char* description;  ///< one line, for docs and dynamic_reconfigure
  const char* choices;      ///< for strings: allowed values separated by '|', else nullptr
};

/// \brief Voxel grid: averages all points that fall into one cell of a regular grid.
///
/// The grid is a hash of integer cell coordinates, so no extent/leaf combination can
/// overflow an index: points whose cell coordinate does not fit in 32 bits (|x| / leaf >= 2^31)
/// are dropped and counted as invalid instead.
struct VoxelGridParams
{
  bool enabled = true;           ///< false: every valid point passes through unchanged
  double leaf_x = 0.01;          ///< cell edge along x, meters
  double leaf_y = 0.01;          ///< cell edge along y, meters
  double leaf_z = 0.01;          ///< cell edge along z, meters
  int min_points_per_voxel = 1;  ///< cells with fewer points are dropped
  int num_threads = 0;           ///< threads of the stage (0 = all cores); the same voxels whatever the count

  template <class V>
  void visit(V&& v)
  {
    v(enabled, ParamInfo{"enabled", 0, 1, "", "Voxel grid on; off passes valid points through", nullptr});
    v(leaf_x, ParamInfo{"leaf_x", 0.001, 1.0, "m", "Voxel edge along x", nullptr});
    v(leaf_y, ParamInfo{"leaf_y", 0.001, 1.0, "m", "Voxel edge along y", nullptr});
    v(leaf_z, ParamInfo{"leaf_z", 0.001, 1.0, "m", "Voxel edge along z", nullptr});
    v(min_points_per_voxel,
      ParamInfo{"min_points_per_voxel", 1, 100000, "points", "Voxels with fewer points are dropped", nullptr});
    v(num_threads, ParamInfo{"num_threads", 0, 64, "", "Threads of the stage (0 = all cores)", nullptr});
  }
};

/// \brief Crop box / passthrough: keeps the points inside (or, negative, outside) an axis-aligned box.
///
/// A passthrough on one axis is the box with the two other axes left at their wide defaults.
struct CropParams
{
  bool enabled = true;
  double min_x = -5.0, max_x = 5.0;  ///< meters
  double min_y = -5.0, max_y = 5.0;  ///< meters
  double min_z = -5.0, max_z = 5.0;  ///< meters
  bool negative = false;             ///< keep the points outside the box instead
  bool keep_organized = false;       ///< removed points become NaN, width/height kept

  template <class V>
  void visit(V&& v)
  {
    v(enabled, ParamInfo{"enabled", 0, 1, "", "Crop on; off passes everything", nullptr});
    v(min_x, ParamInfo{"min_x", -1000, 1000, "m", "Box lower limit along x", nullptr});
    v(max_x, ParamInfo{"max_x", -1000, 1000, "m", "Box upper limit along x", nullptr});
    v(min_y, ParamInfo{"min_y", -1000, 1000, "m", "Box lower limit along y", nullptr});
    v(max_y, ParamInfo{"max_y", -1000, 1000, "m", "Box upper limit along y", nullptr});
    v(min_z, ParamInfo{"min_z", -1000, 1000, "m", "Box lower limit along z", nullptr});
    v(max_z, ParamInfo{"max_z", -1000, 1000, "m", "Box upper limit along z", nullptr});
    v(negative, ParamInfo{"negative", 0, 1, "", "Keep the points outside the box", nullptr});
    v(keep_organized,
      ParamInfo{"keep_organized", 0, 1, "", "Removed points become NaN and the cloud keeps width x height", nullptr});
  }
};

/// \brief Surface normal estimation.
///
/// method "grid": exact radius neighbourhood found through a spatial hash (fast, default);
/// method "radius": PCL kd-tree radius search; method "knn": PCL kd-tree k nearest neighbours.
/// Normals are flipped towards the viewpoint (the cloud's sensor origin).
struct NormalParams
{
  std::string method = "grid";
  double radius = 0.02;                      ///< meters, for "grid" and "radius"
  int k = 16;                                ///< neighbours, for "knn"
  int num_threads = 0;                       ///< threads of the stage (0 = all cores); results do not depend on it
  bool use_full_resolution_surface = false;  ///< search neighbours in the full-resolution input

  template <class V>
  void visit(V&& v)
  {
    v(method, ParamInfo{"method", 0, 0, "", "Neighbourhood: grid (spatial hash, radius), radius or knn (kd-tree)",
                        "grid|radius|knn"});
    v(radius, ParamInfo{"radius", 0.002, 1.0, "m", "Neighbourhood radius for grid and radius", nullptr});
    v(k, ParamInfo{"k", 3, 1000, "points", "Neighbours for knn", nullptr});
    v(num_threads, ParamInfo{"num_threads", 0, 64, "", "Threads of the stage (0 = all cores)", nullptr});
    v(use_full_resolution_surface, ParamInfo{"use_full_resolution_surface", 0, 1, "",
                                             "Search neighbours among the full-resolution points", nullptr});
  }
};

/// \brief Table plane: RANSAC with the normal-parallel-plane model (PCL's SACMODEL_NORMAL_PARALLEL_PLANE).
///
/// A plane is accepted when its normal is within angle_tolerance_deg of the axis. In
/// axis_mode "auto" the axis is estimated from the data first: the dominant surface normal
/// within auto_axis_max_angle_deg of the prior axis (axis_x, axis_y, axis_z). In "fixed" the
/// prior axis is used as given. The result says which axis was used.
struct PlaneParams
{
  std::string axis_mode = "auto";
  double axis_x = 0.0, axis_y = -1.0, axis_z = 0.0;  ///< prior "up" in the cloud's frame
  double auto_axis_max_angle_deg = 60.0;             ///< how far the estimate may be from the prior
  double angle_tolerance_deg = 10.0;                 ///< plane normal vs axis
  double distance_threshold = 0.01;                  ///< meters, inlier distance
  double normal_distance_weight = 0.1;               ///< 0..1, weight of the normal angle in the inlier distance
  int max_iterations = 200;
  double probability = 0.99;
  int seed = 0;           ///< RANSAC random seed, for repeatable results
  int min_inliers = 300;  ///< fewer: no table
  int max_surfaces = 1;   ///< horizontal surfaces at most: the table, then others with objects on them

  template <class V>
  void visit(V&& v)
  {
    v(axis_mode, ParamInfo{"axis_mode", 0, 0, "", "auto: estimate the up axis from the normals; fixed: use axis_x/y/z",
                           "auto|fixed"});
    v(axis_x, ParamInfo{"axis_x", -1, 1, "", "Prior up axis, x component (cloud frame)", nullptr});
    v(axis_y, ParamInfo{"axis_y", -1, 1, "", "Prior up axis, y component (cloud frame)", nullptr});
    v(axis_z, ParamInfo{"axis_z", -1, 1, "", "Prior up axis, z component (cloud frame)", nullptr});
    v(auto_axis_max_angle_deg, ParamInfo{"auto_axis_max_angle_deg", 0, 90, "deg",
                                         "auto: largest angle between the prior and the estimated axis", nullptr});
    v(angle_tolerance_deg,
      ParamInfo{"angle_tolerance_deg", 0.1, 90, "deg", "Largest angle between the plane normal and the axis", nullptr});
    v(distance_threshold, ParamInfo{"distance_threshold", 0.0005, 0.5, "m", "Inlier distance to the plane", nullptr});
    v(normal_distance_weight,
      ParamInfo{"normal_distance_weight", 0, 1, "", "Weight of the normal angle in the inlier distance", nullptr});
    v(max_iterations, ParamInfo{"max_iterations", 1, 100000, "", "RANSAC iterations at most", nullptr});
    v(probability, ParamInfo{"probability", 0.5, 0.99999, "", "RANSAC stops early at this confidence", nullptr});
    v(seed, ParamInfo{"seed", 0, 2147483647, "", "RANSAC random seed", nullptr});
    v(min_inliers,
      ParamInfo{"min_inliers", 3, 10000000, "points", "A table needs at least this many inliers", nullptr});
    v(max_surfaces,
      ParamInfo{"max_surfaces", 1, 8, "",
                "Horizontal surfaces at most (the table first), each with its hull, prism and objects", nullptr});
  }
};

/// \brief Table hull: convex hull of the projected inliers, scaled about its centroid, then padded.
struct HullParams
{
  double scale = 1.0;    ///< 1 = as found; 0.9 shrinks by 10 %
  double padding = 0.0;  ///< meters added outwards after scaling (negative shrinks)

  template <class V>
  void visit(V&& v)
  {
    v(scale, ParamInfo{"scale", 0.1, 10, "", "Scale of the hull about its centroid", nullptr});
    v(padding, ParamInfo{"padding", -1, 1, "m", "Offset of the hull edges outwards after scaling", nullptr});
  }
};

/// \brief Polygonal prism: points above the table inside the hull.
struct PrismParams
{
  double height_min = 0.01;  ///< meters above the table
  double height_max = 0.6;   ///< meters above the table

  template <class V>
  void visit(V&& v)
  {
    v(height_min, ParamInfo{"height_min", -1, 10, "m", "Lowest height above the table", nullptr});
    v(height_max, ParamInfo{"height_max", -1, 10, "m", "Highest height above the table", nullptr});
  }
};

/// \brief Euclidean clustering of the prism points, then an optional split of touching / stacked objects.
struct ClusterParams
{
  double tolerance = 0.02;          ///< meters, largest gap inside one cluster
  int min_cluster_size = 30;        ///< points of the clustered (downsampled) cloud
  int max_cluster_size = 1000000;   ///< points of the clustered (downsampled) cloud
  bool refine = true;               ///< split touching / stacked objects
  double concave_angle_deg = 25.0;  ///< refine: a concave crease sharper than this separates objects
  double fold_angle_deg = 120.0;    ///< refine: a fold sharper than this (e.g. a cup's rim) separates surfaces
  double boundary_radius = 0.02;    ///< refine: neighbourhood in which creases are looked for, meters
  int min_segment_size = 30;        ///< refine: smaller pieces merge back into a neighbour

  template <class V>
  void visit(V&& v)
  {
    v(tolerance, ParamInfo{"tolerance", 0.0005, 1.0, "m", "Largest gap between points of one object", nullptr});
    v(min_cluster_size,
      ParamInfo{"min_cluster_size", 1, 100000000, "points", "Smallest object (downsampled points)", nullptr});
    v(max_cluster_size,
      ParamInfo{"max_cluster_size", 1, 100000000, "points", "Largest object (downsampled points)", nullptr});
    v(refine, ParamInfo{"refine", 0, 1, "", "Split touching and stacked objects at concave creases", nullptr});
    v(concave_angle_deg, ParamInfo{"concave_angle_deg", 0, 180, "deg",
                                   "Refine: concave creases sharper than this separate objects", nullptr});
    v(fold_angle_deg, ParamInfo{"fold_angle_deg", 0, 180, "deg",
                                "Refine: folds sharper than this (cup rims) separate surfaces", nullptr});
    v(boundary_radius,
      ParamInfo{"boundary_radius", 0.001, 0.2, "m", "Refine: neighbourhood searched for creases", nullptr});
    v(min_segment_size,
      ParamInfo{"min_segment_size", 1, 100000000, "points", "Refine: smaller pieces merge into a neighbour", nullptr});
  }
};

/// \brief Outlier removal: drops isolated points.
///
/// method "statistical": a point is kept when its mean distance to its mean_k nearest neighbours
/// is at most (mean + stddev * standard deviation) of that distance over the cloud; method
/// "radius": a point is kept when at least min_neighbors other points lie within radius.
struct OutlierRemovalParams
{
  std::string method = "statistical";
  int mean_k = 16;        ///< statistical: neighbours per point
  double stddev = 1.0;    ///< statistical: multiplier of the standard deviation
  double radius = 0.02;   ///< radius: neighbourhood radius, meters
  int min_neighbors = 2;  ///< radius: fewer neighbours: outlier
  bool negative = false;  ///< keep the outliers instead

  template <class V>
  void visit(V&& v)
  {
    v(method, ParamInfo{"method", 0, 0, "", "statistical (mean distance to k neighbours) or radius (neighbour count)",
                        "statistical|radius"});
    v(mean_k, ParamInfo{"mean_k", 1, 1000, "points", "Statistical: neighbours per point", nullptr});
    v(stddev,
      ParamInfo{"stddev", 0, 100, "", "Statistical: points farther than mean + stddev * sigma are outliers", nullptr});
    v(radius, ParamInfo{"radius", 0.001, 1.0, "m", "Radius: neighbourhood radius", nullptr});
    v(min_neighbors,
      ParamInfo{"min_neighbors", 0, 1000, "points", "Radius: fewer neighbours within radius: outlier", nullptr});
    v(negative, ParamInfo{"negative", 0, 1, "", "Keep the outliers instead of the inliers", nullptr});
  }
};

/// \brief Passthrough: keeps the points whose field lies in [min, max] (or, negative, outside).
///
/// field is one of x y z (meters), r g b (0-255), intensity, normal_x normal_y normal_z, curvature.
/// A field the cloud does not have (intensity of an XYZRGB cloud, a normal before the normals step)
/// is refused when the list is checked against a point layout, else the frame's result is empty
/// with a status naming it.
struct PassthroughParams
{
  std::string field = "z";
  double min = -5.0;
  double max = 5.0;
  bool negative = false;  ///< keep the points outside [min, max]

  template <class V>
  void visit(V&& v)
  {
    v(field,
      ParamInfo{"field", 0, 0, "", "Field to filter on", "x|y|z|r|g|b|intensity|normal_x|normal_y|normal_z|curvature"});
    v(min, ParamInfo{"min", -100000, 100000, "", "Lowest kept value (meters for x y z)", nullptr});
    v(max, ParamInfo{"max", -100000, 100000, "", "Highest kept value (meters for x y z)", nullptr});
    v(negative, ParamInfo{"negative", 0, 1, "", "Keep the points outside [min, max]", nullptr});
  }
};

/// \brief All stages' parameters, as one struct. The stage names are the YAML sections and
///        the nodelet names' parameter namespaces.
struct PipelineParams
{
  VoxelGridParams voxel_grid;
  CropParams crop;
  NormalParams normals;
  PlaneParams plane;
  HullParams hull;
  PrismParams prism;
  ClusterParams clusters;

  /// Calls v.stage(name, params) for every stage, in pipeline order.
  template <class V>
  void visitStages(V&& v)
  {
    v.stage("voxel_grid", voxel_grid);
    v.stage("crop", crop);
    v.stage("normals", normals);
    v.stage("plane", plane);
    v.stage("hull", hull);
    v.stage("prism", prism);
    v.stage("clusters", clusters);
  }
};

// ---- validation (throws InvalidParameter naming stage.field, value and range) ----
void validate(const VoxelGridParams& p);
void validate(const CropParams& p);
void validate(const NormalParams& p);
void validate(const PlaneParams& p);
void validate(const HullParams& p);
void validate(const PrismParams& p);
void validate(const ClusterParams& p);
void validate(const OutlierRemovalParams& p);
void validate(const PassthroughParams& p);
void validate(const PipelineParams& p);

/// \brief One row of the flat parameter table: "stage.name", kind and default as text.
struct ParamRow
{
  std::string stage;
  ParamInfo info;
  std::string kind;           ///< "bool", "int", "double", "string"
  std::string default_value;  ///< as text (bools as true/false)
};

/// \brief Every parameter of the pipeline with its default, in pipeline order.
std::vector<ParamRow> parameterTable();

/// \brief Sets one parameter from text, e.g. setParameter(p, "clusters", "tolerance", "0.015").
/// Throws InvalidParameter for an unknown name or a value that does not parse. Does not validate ranges.
void setParameter(PipelineParams& p, const std::string& stage, const std::string& name, const std::string& value);

/// \brief Sets one field of one stage's parameters from text; `where` names the stage or step in
/// messages. Throws InvalidParameter for an unknown name or a value that does not parse. Does not
/// validate ranges. Instantiated for every Params struct of this file.
template <class P>
void setStageParameter(P& p, const std::string& where, const std::string& name, const std::string& value);

/// \brief Names of the fields of a Params struct, in visit() order.
template <class P>
std::vector<std::string> parameterNames();

/// \brief Loads a YAML file with the layout of config/tabletop.yaml (sections per stage; a top-level
/// "tabletop:" wrapper is accepted) over the defaults, and validates. Throws InvalidParameter or
/// std::runtime_error (file unreadable, YAML malformed).
PipelineParams loadParamsYaml(const std::string& path);

}  // namespace tabletop
