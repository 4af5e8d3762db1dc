/**
 * \file steps.h
 * \brief Pipelines as ordered lists of named steps: the registry of step types, the list (parsed
 * from YAML or from a comma-separated list of types, checked before any data flows) and the frame
 * that carries what earlier steps provided from one step to the next.
 *
 * The offline tools, the composite nodelet and the chain's step nodelets all run the same
 * `runStep()` on the same `Frame`, so a list means the same wherever it runs. What one step needs
 * from another (the voxel lineage back to the full-resolution input, the table, the height below
 * which full-resolution points stay table) travels on the frame, never through another step's
 * parameters.
 *
 * A list in YAML:
 * \code
 * pipeline:
 *   - voxel_grid: {leaf_x: 0.01, leaf_y: 0.01, leaf_z: 0.01}
 *   - name: near          # a step type may appear more than once; names tell them apart
 *     crop: {max_z: 1.6}
 *   - normals: {}
 *   - clusters: {tolerance: 0.02}
 * \endcode
 */
#pragma once

#include <pcl/point_cloud.h>
#include <tabletop_segmentation/params.h>
#include <tabletop_segmentation/point_types.h>
#include <tabletop_segmentation/result_steps.h>
#include <tabletop_segmentation/stages.h>

#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <variant>
#include <vector>

namespace tabletop
{

/// \brief Wall time of one stage, milliseconds.
struct StageTiming
{
  std::string name;
  double ms = 0.0;
};

/// \brief What a frame carries, as bits: each step type declares what it needs and provides.
enum Capability : unsigned
{
  kPoints = 1u << 0,      ///< a working cloud (every frame has one)
  kNormals = 1u << 1,     ///< the working cloud has normals
  kTable = 1u << 2,       ///< a table plane (its inliers index the working cloud)
  kHull = 1u << 3,        ///< the table's convex hull
  kSelection = 1u << 4,   ///< a selection of the working cloud (the points above the table)
  kClusters = 1u << 5,    ///< objects: clusters, labels at full resolution, object properties
  kPrimitives = 1u << 6,  ///< a box or cylinder per object, the table's box
  kIds = 1u << 7,         ///< a stable id and age per object
  kMeshes = 1u << 8,      ///< a triangle mesh per object
};

/// \brief "points, normals, table" for a set of capability bits ("nothing" for none).
std::string describeCapabilities(unsigned caps);

/// \brief The step types. The order is that of StepParams' alternatives.
enum class StepType
{
  VoxelGrid,
  Crop,
  Passthrough,
  OutlierRemoval,
  Normals,
  Plane,
  Hull,
  Prism,
  Clusters,
  Primitives,
  Track,
  Mesh,
};

/// \brief One step's parameters: the alternative matches its StepType.
using StepParams =
    std::variant<VoxelGridParams, CropParams, PassthroughParams, OutlierRemovalParams, NormalParams, PlaneParams,
                 HullParams, PrismParams, ClusterParams, PrimitiveStepParams, TrackStepParams, MeshStepParams>;

/// \brief What the registry knows of a step type.
struct StepTypeInfo
{
  StepType type;
  const char* name;     ///< as written in a list: "voxel_grid"
  const char* alias;    ///< another accepted spelling ("table_plane" for "plane"), or nullptr
  unsigned needs;       ///< capabilities an earlier step must have provided
  unsigned provides;    ///< capabilities the frame has after the step
  unsigned conflicts;   ///< capabilities that must not exist yet (they would no longer fit the cloud)
  const char* summary;  ///< one line, for docs and messages
};

/// \brief Every step type, in the order of StepType.
const std::vector<StepTypeInfo>& stepTypes();

/// \brief The type called `name` (or its alias), or nullptr.
const StepTypeInfo* findStepType(const std::string& name);

/// \brief The registry entry of a type.
const StepTypeInfo& stepTypeInfo(StepType type);

/// \brief Default parameters of a step type (the core's defaults, which config/tabletop.yaml repeats).
StepParams defaultStepParams(StepType type);

/// \brief The reference of every step type in Markdown (what it needs and provides, its parameters
/// with type, default, range, unit): the section of doc/pipelines.md between its markers, which a
/// test compares with this, and `tabletop_segment --list-steps` prints.
std::string stepReferenceMarkdown();

/// \brief What a step keeps from one frame to the next: the track step's ObjectTracker (step_run.cpp).
struct StepState;
/// \brief A new, empty StepState.
std::shared_ptr<StepState> makeStepState();

/// \brief One step of a list.
struct Step
{
  std::string name;  ///< unique in its list; the type's name unless given
  StepType type = StepType::VoxelGrid;
  StepParams params;
  /// Shared by the copies of a step (a list copied per frame keeps its tracks); a new Step starts
  /// empty. Thread-safe.
  std::shared_ptr<StepState> state = makeStepState();

  const StepTypeInfo& info() const { return stepTypeInfo(type); }
};

/// \brief An ordered list of steps. Every way of making one validates it: an impossible order, an
/// unknown step or parameter, or an invalid value throws InvalidParameter naming the step, its
/// position (1-based) and what is wrong or missing.
class StepList
{
public:
  /// \brief The default list: voxel_grid, crop, normals, plane, hull, prism, clusters, with `params`.
  static StepList defaults(const PipelineParams& params = PipelineParams());

  /// \brief A list from YAML text: either a sequence of steps or a map with a `pipeline` sequence.
  /// The map may also hold sections named after steps (`clusters: {tolerance: 0.015}`, the layout of
  /// config/tabletop.yaml), applied over the list's own values. `where` names the source in messages.
  /// `base_sections` (YAML text of sections, e.g. a --config file, named `base_where`) sets the steps
  /// of the same name below the list's own values: defaults < base sections < list < its sections.
  static StepList fromYaml(const std::string& yaml_text, const std::string& where = "pipeline",
                           const std::string& base_sections = "", const std::string& base_where = "");

  /// \brief fromYaml() of a file's contents (std::runtime_error when it cannot be read).
  static StepList fromFile(const std::string& path, const std::string& base_sections = "",
                           const std::string& base_where = "");

  /// \brief A list of step types with default parameters, e.g. "voxel_grid,crop,clusters".
  static StepList fromNames(const std::string& comma_separated);

  /// \brief Sets one parameter from "step.param=value" (the step by name). Revalidates.
  void set(const std::string& assignment);
  /// \brief Sets one parameter of the step called `step`. Revalidates.
  void set(const std::string& step, const std::string& param, const std::string& value);

  /// \brief Applies the sections of a YAML map (config/tabletop.yaml layout) to the steps of the same
  /// name; sections that name no step of this list are ignored (a config serves many lists), keys
  /// that are no parameter of their step are refused. Revalidates.
  void applySections(const std::string& yaml_text, const std::string& where);

  /// \brief Checks the order (every step's needs met, no conflict), the names (unique, non-empty)
  /// and every step's parameters. Throws InvalidParameter.
  void check() const;

  /// \brief check(), and that every field a step reads exists in clouds of `layout` (e.g. a
  /// passthrough on intensity for an xyzrgb input is refused). Throws InvalidParameter.
  void check(PointLayout layout) const;

  /// \brief Things the list does that a user may not expect, one line each (e.g. clusters without
  /// a normals step before them cannot refine).
  std::vector<std::string> notes() const;

  const std::vector<Step>& steps() const { return steps_; }
  std::size_t size() const { return steps_.size(); }
  const Step& operator[](std::size_t i) const { return steps_[i]; }

  /// \brief The step called `name`, or nullptr.
  const Step* find(const std::string& name) const;

  /// \brief Replaces the parameters of the step called `name` (same type required). Validates.
  void setParams(const std::string& name, const StepParams& params);

  /// \brief "voxel_grid, near (crop), normals, ...".
  std::string describe() const;

  /// \brief The list as YAML (`pipeline:` with every parameter), which fromYaml() reads back.
  std::string toYaml() const;

  /// \brief What the frame carries after the whole list.
  unsigned provides() const;

  /// \brief Adds a step at the end (no check: call check() when done).
  void push_back(Step step) { steps_.push_back(std::move(step)); }

private:
  Step* findMutable(const std::string& name);
  void applySectionsUnchecked(const std::string& yaml_text, const std::string& where);
  std::vector<Step> steps_;
};

/// \brief What travels from one step to the next for one input cloud. Every piece is shared and
/// immutable: a step makes new pieces for what it changes and keeps the others, so copying a frame
/// (as each nodelet of the chain does) copies no points.
template <typename PointT>
struct Frame
{
  using PointNT = typename WithNormal<PointT>::type;
  template <class T>
  using Ptr = std::shared_ptr<const T>;

  Ptr<pcl::PointCloud<PointT>> input;     ///< the full-resolution input
  Ptr<pcl::PointCloud<PointT>> points;    ///< the working cloud until a normals step
  Ptr<pcl::PointCloud<PointNT>> normals;  ///< the working cloud from a normals step on (then points is its input)
  Ptr<VoxelGridResult<PointT>> voxels;    ///< the last voxel grid's result (for intermediates)

  /// Lineage: labels reach the full-resolution input through a "base" cloud (the last voxel grid's
  /// output, or the input itself before any voxel grid).
  Ptr<std::vector<int>> input_to_base;  ///< per input point: base index or -1; null: the base is the input
  std::size_t base_size = 0;            ///< points of the base
  Ptr<std::vector<int>> origin;         ///< per working point: base index; null: working point i is base point i

  Ptr<TablePlane> plane;            ///< set by a plane step that found a table
  Ptr<TableHull> hull;              ///< set by a hull step
  Ptr<std::vector<int>> selection;  ///< set by a prism step: indices into the working cloud
  /// Full-resolution points lower than this above the table stay unlabelled (table points in a
  /// voxel that also holds object points); a prism step sets it to half its height_min.
  float label_min_height = -std::numeric_limits<float>::infinity();
  /// The horizontal surfaces after the table (a plane step with max_surfaces > 1 that found
  /// more): entry k is surface k + 1, its hull (hull step) and its selection (prism step). Null
  /// with one surface; each object says which surface it stands on (ObjectInfo::surface).
  Ptr<std::vector<TablePlane>> more_planes;
  Ptr<std::vector<TableHull>> more_hulls;
  Ptr<std::vector<std::vector<int>>> more_selections;

  Ptr<std::vector<std::vector<int>>> clusters;  ///< into the working cloud, largest first
  Ptr<std::vector<uint32_t>> labels;            ///< per input point: 0 or object label 1..N
  Ptr<std::vector<ObjectInfo>> objects;         ///< label i+1 is objects[i]

  Ptr<std::vector<Primitive>> primitives;  ///< set by a primitives step: one per object, in order
  Ptr<Primitive> table_primitive;          ///< set by a primitives step: the table's box (None without a hull)
  Ptr<std::vector<TrackedId>> ids;         ///< set by a track step: one per object, in order
  Ptr<std::vector<TriangleMesh>> meshes;   ///< set by a mesh step: one per object, in order (may be empty meshes)

  std::string status = "ok";  ///< "ok", "ok (no objects)", or why the result is empty
  bool stopped = false;       ///< a step gave up (status says why); the remaining steps do nothing
  std::vector<StageTiming> timings;

  /// \brief A frame at the start of a list.
  static Frame begin(Ptr<pcl::PointCloud<PointT>> input_cloud)
  {
    Frame f;
    f.input = input_cloud;
    f.points = input_cloud;
    f.base_size = input_cloud ? input_cloud->size() : 0;
    return f;
  }

  bool hasNormals() const { return normals != nullptr; }
  /// \brief Points of the working cloud.
  std::size_t size() const { return normals ? normals->size() : points ? points->size() : 0; }
  /// \brief Capabilities the frame has now.
  unsigned capabilities() const
  {
    return kPoints | (normals ? kNormals : 0u) | (plane ? kTable : 0u) | (hull ? kHull : 0u) |
           (selection ? kSelection : 0u) | (clusters ? kClusters : 0u) | (primitives ? kPrimitives : 0u) |
           (ids ? kIds : 0u) | (meshes ? kMeshes : 0u);
  }
};

/// \brief Runs one step on the frame. Never throws for bad data: an empty or all-NaN cloud, no
/// table, a field the cloud lacks or a step whose needs the frame does not meet stop the frame
/// with a status saying why (labels all zero, no objects). A stopped frame passes unchanged.
/// Parameters are those of the step, validated when the list was made.
template <typename PointT>
void runStep(const Step& step, Frame<PointT>& frame);

/// \brief Labels and objects of a frame that ended without clusters (all-zero labels, no objects),
/// so that every frame has full-resolution labels whatever list ran. No-op when already set.
template <typename PointT>
void finishFrame(Frame<PointT>& frame);

}  // namespace tabletop
