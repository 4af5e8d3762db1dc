/**
 * \file result_steps.h
 * \brief Parameters of the steps that come after the objects: `primitives` (a box or cylinder per
 * object, the table as a thin box), `track` (stable ids) and `mesh` (a triangle mesh per object).
 * Each wraps the parameters of its core function (primitives.h, tracker.h, mesh.h) in the form the
 * step registry reads: doubles and ints with ranges, one visit() listing them.
 */
#pragma once

#include <tabletop_segmentation/mesh.h>
#include <tabletop_segmentation/params.h>
#include <tabletop_segmentation/primitives.h>
#include <tabletop_segmentation/tracker.h>

namespace tabletop
{

/// \brief The `primitives` step: fitPrimitives() and tablePrimitive().
struct PrimitiveStepParams
{
  double table_thickness = 0.02;   ///< meters, thickness of the table's box (its top on the plane)
  double outline_spacing = 0.002;  ///< meters between the outline samples the residuals are taken over
  double trim = 0.01;              ///< fraction of the points left out at each end of the extents

  template <class V>
  void visit(V&& v)
  {
    v(table_thickness, ParamInfo{"table_thickness", 0.0001, 1.0, "m", "Thickness of the table's box", nullptr});
    v(outline_spacing,
      ParamInfo{"outline_spacing", 0.0005, 0.05, "m", "Spacing of the outline samples the residuals use", nullptr});
    v(trim, ParamInfo{"trim", 0.0, 0.4, "", "Fraction of points left out at each end of extents and height", nullptr});
  }

  PrimitiveParams core() const;
};

/// \brief The `track` step: ObjectTracker (ids that stay while the object stays).
struct TrackStepParams
{
  double max_distance = 0.05;  ///< meters, largest centroid move between two frames that keeps the id
  int hold_frames = 15;        ///< frames an unseen object keeps its id

  template <class V>
  void visit(V&& v)
  {
    v(max_distance, ParamInfo{"max_distance", 0.0001, 10.0, "m", "Largest centroid move that keeps an id", nullptr});
    v(hold_frames, ParamInfo{"hold_frames", 0, 100000, "frames", "Frames an unseen object keeps its id", nullptr});
  }

  TrackerParams core() const;
};

/// \brief The `mesh` step: objectMeshes() from the full-resolution points.
struct MeshStepParams
{
  double max_edge = 0.02;        ///< meters; organized: longer triangle edges span a depth step
  int pixel_step = 1;            ///< organized: pixels between grid vertices
  double search_radius = 0.025;  ///< meters; unorganized: neighbourhood and longest edge
  int max_points = 20000;        ///< unorganized: points per object at most (evenly strided)

  template <class V>
  void visit(V&& v)
  {
    v(max_edge, ParamInfo{"max_edge", 0.0001, 1.0, "m", "Organized: longest triangle edge (depth steps cut)", nullptr});
    v(pixel_step, ParamInfo{"pixel_step", 1, 16, "pixels", "Organized: pixels between mesh vertices", nullptr});
    v(search_radius,
      ParamInfo{"search_radius", 0.0001, 1.0, "m", "Unorganized: neighbourhood and longest edge", nullptr});
    v(max_points, ParamInfo{"max_points", 3, 100000000, "points", "Unorganized: points per object at most", nullptr});
  }

  MeshParams core() const;
};

void validate(const PrimitiveStepParams& p);
void validate(const TrackStepParams& p);
void validate(const MeshStepParams& p);

}  // namespace tabletop
