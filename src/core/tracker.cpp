#include <tabletop_segmentation/tracker.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <tuple>

namespace tabletop
{
namespace
{
void check(const TrackerParams& p)
{
  if (!(p.max_distance > 0.f) || !std::isfinite(p.max_distance))
    throw std::invalid_argument("tracker max_distance must be > 0 m, got " + std::to_string(p.max_distance));
  if (p.hold_frames < 0)
    throw std::invalid_argument("tracker hold_frames must be >= 0, got " + std::to_string(p.hold_frames));
}
}  // namespace

ObjectTracker::ObjectTracker(const TrackerParams& params) : params_(params)
{
  check(params_);
}

void ObjectTracker::setParams(const TrackerParams& params)
{
  check(params);
  params_ = params;
}

std::vector<TrackedId> ObjectTracker::update(const std::vector<ObjectInfo>& objects)
{
  std::vector<Eigen::Vector3f> c;
  c.reserve(objects.size());
  for (const auto& o : objects) c.push_back(o.centroid);
  return update(c);
}

std::vector<TrackedId> ObjectTracker::update(const std::vector<Eigen::Vector3f>& centroids)
{
  // Every pair within reach, nearest first; a pair is taken when neither side is taken yet.
  // Greedy rather than optimal assignment: objects on a table are several centimeters apart, so
  // the nearest pair is the right one, and the frame's few dozen pairs sort in microseconds.
  const float reach_sq = params_.max_distance * params_.max_distance;
  std::vector<std::tuple<float, std::size_t, std::size_t>> pairs;
  for (std::size_t t = 0; t < tracks_.size(); ++t)
    for (std::size_t k = 0; k < centroids.size(); ++k)
    {
      if (!centroids[k].allFinite()) continue;
      const float d = (tracks_[t].centroid - centroids[k]).squaredNorm();
      if (d <= reach_sq) pairs.emplace_back(d, t, k);
    }
  std::sort(pairs.begin(), pairs.end());
  std::vector<int> track_of(centroids.size(), -1);
  std::vector<bool> track_taken(tracks_.size(), false);
  for (const auto& [d, t, k] : pairs)
  {
    if (track_taken[t] || track_of[k] >= 0) continue;
    track_taken[t] = true;
    track_of[k] = static_cast<int>(t);
  }

  std::vector<TrackedId> out(centroids.size());
  std::vector<Track> next;
  next.reserve(tracks_.size() + centroids.size());
  for (std::size_t k = 0; k < centroids.size(); ++k)
  {
    Track tr;
    if (track_of[k] >= 0)
    {
      tr = tracks_[static_cast<std::size_t>(track_of[k])];
      ++tr.age;
    }
    else
    {
      tr.id = next_id_++;
      tr.age = 1;
    }
    tr.missed = 0;
    tr.centroid = centroids[k];
    out[k] = TrackedId{tr.id, tr.age};
    if (centroids[k].allFinite()) next.push_back(tr);
  }
  for (std::size_t t = 0; t < tracks_.size(); ++t)
    if (!track_taken[t] && tracks_[t].missed + 1 <= params_.hold_frames)
    {
      Track tr = tracks_[t];
      ++tr.missed;
      next.push_back(tr);
    }
  tracks_ = std::move(next);
  return out;
}

}  // namespace tabletop
