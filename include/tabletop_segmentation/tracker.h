/**
 * \file tracker.h
 * \brief Stable object ids across frames. ROS-free.
 *
 * Labels are 1..N per frame; the tracker gives each object an id that stays while the object
 * stays: an object of the new frame takes the id of the nearest remembered object whose centroid
 * is within max_distance (pairs matched nearest first, each at most once). Centroids are compared
 * in the frame they are given in: a fixed frame (the cloud moved into ~target_frame) when the
 * camera moves, the camera frame when it does not. An object not seen keeps its id for
 * hold_frames frames (it may come back, e.g. after an occlusion); ids are never reused.
 */
#pragma once

#include <tabletop_segmentation/stages.h>

#include <Eigen/Core>
#include <cstdint>
#include <vector>

namespace tabletop
{

/// \brief Parameters of ObjectTracker.
struct TrackerParams
{
  float max_distance = 0.05f;  ///< meters, largest centroid move between two frames that keeps the id
  int hold_frames = 15;        ///< frames an unseen object keeps its id (0: it must be in every frame)
};

/// \brief Identity of one object in the frame just given to ObjectTracker::update().
struct TrackedId
{
  uint32_t id = 0;   ///< >= 1, the same from frame to frame while the object stays
  uint32_t age = 0;  ///< frames the object has been seen in (1 in its first)
};

/// \brief Keeps object ids stable from frame to frame (see the file's description).
class ObjectTracker
{
public:
  /// \throws std::invalid_argument for max_distance <= 0 (or not finite) or hold_frames < 0
  explicit ObjectTracker(const TrackerParams& params = TrackerParams());

  /// \brief Replaces the parameters (validated as in the constructor); the tracks stay.
  void setParams(const TrackerParams& params);
  const TrackerParams& params() const { return params_; }

  /// \brief One frame: the objects' centroids (meters, in the frame matched in). Returns one
  /// id per centroid, in order. Non-finite centroids get a new id and are not remembered.
  std::vector<TrackedId> update(const std::vector<Eigen::Vector3f>& centroids);

  /// \brief update() on the objects' centroids, when they are in the frame matched in.
  std::vector<TrackedId> update(const std::vector<ObjectInfo>& objects);

  /// \brief Forgets every object (ids still are not reused).
  void reset() { tracks_.clear(); }

  /// \brief Objects remembered (seen now, or within hold_frames).
  std::size_t size() const { return tracks_.size(); }

private:
  struct Track
  {
    uint32_t id = 0;
    uint32_t age = 0;
    int missed = 0;  ///< frames since it was last seen
    Eigen::Vector3f centroid = Eigen::Vector3f::Zero();
  };
  TrackerParams params_;
  std::vector<Track> tracks_;
  uint32_t next_id_ = 1;
};

}  // namespace tabletop
