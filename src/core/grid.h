/**
 * \file grid.h
 * \brief Internal: a spatial hash over integer grid cells (open addressing, linear probing).
 *
 * Keys are full 32-bit cell coordinates stored in the table, so no extent / cell size
 * combination can overflow or alias: a coordinate whose cell index does not fit in 32 bits is
 * rejected by cellOf() instead.
 */
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <initializer_list>
#include <limits>
#include <stdexcept>
#include <vector>

namespace tabletop
{
namespace detail
{

/// A thread's scratch is dropped once none of its last kScratchWindow frames needed half of it...
constexpr std::size_t kScratchWindow = 16;
/// ... unless it is sized for this many elements or fewer (a few MB at most: never dropped).
constexpr std::size_t kScratchFloor = 65536;

/// \brief What a thread's scratch is sized for and what its last frames needed: outgrown() says
/// when a rare frame far larger than the stream's (a 1280x960 cloud in a 640x480 stream, a cloud
/// whose points each fall in a cell of their own) left the scratch more than twice as large as any
/// of the last kScratchWindow frames needed. Scratch only grows, so without this such frames would
/// leave it at that size for good, in every thread they met, and a manager's heap in use would
/// grow in steps over a long mixed stream. A steady stream never drops its scratch. Not
/// thread-safe: one per thread (threadScratch<ScratchNeed, Tag>(0) gives one).
class ScratchNeed
{
public:
  /// \brief `floor`: a scratch sized for this many elements or fewer is never dropped.
  explicit ScratchNeed(std::size_t floor = kScratchFloor) : floor_(floor) {}

  /// \brief Records one frame's need; true when the scratch should start again empty (it is then
  /// sized for this frame).
  bool outgrown(std::size_t elements)
  {
    recent_[next_] = elements;
    next_ = (next_ + 1) % kScratchWindow;
    std::size_t window = 0;
    for (std::size_t r : recent_) window = r > window ? r : window;
    const bool drop = sized_for_ > floor_ && sized_for_ > 2 * window;
    if (drop) sized_for_ = 0;
    if (elements > sized_for_) sized_for_ = elements;
    return drop;
  }

private:
  std::size_t floor_;
  std::size_t recent_[kScratchWindow] = {};
  std::size_t next_ = 0;
  std::size_t sized_for_ = 0;  ///< the most elements asked for since the scratch was last new
};

/// \brief Per-thread scratch reused across frames (no allocation once warmed up), one per (T, Tag);
/// declare Tag as a local struct at the call site; `elements` is the number of points (or cells)
/// the caller is about to put in it. Returned through a call the optimiser cannot see into: with
/// `thread_local` in the hot function itself, GCC re-derives the variable's address in -fPIC code
/// at every use, i.e. a __tls_get_addr call per point. A scratch that outgrew the stream's frames
/// (ScratchNeed) starts again empty before the frame.
template <class T, class Tag>
__attribute__((noinline)) T& threadScratch(std::size_t elements)
{
  struct Slot
  {
    T scratch;
    ScratchNeed need;
  };
  static thread_local Slot slot;
  if (slot.need.outgrown(elements)) slot.scratch = T();
  return slot.scratch;
}

/// \brief Integer coordinates of one grid cell.
struct Cell
{
  int32_t x = 0, y = 0, z = 0;
  bool operator==(const Cell& o) const { return x == o.x && y == o.y && z == o.z; }
};

/// \brief floor() for |v| < 2^31 without a libm call (x86-64 baseline has no SSE4.1 round).
inline int32_t floorToInt(double v)
{
  const int32_t t = static_cast<int32_t>(v);  // truncates towards zero
  return t - (v < static_cast<double>(t) ? 1 : 0);
}

/// \brief Cell of a point for cell edges 1/inv; false for NaN/inf or out of the 32-bit range.
inline bool cellOf(float px, float py, float pz, const Eigen::Vector3d& inv, Cell& c)
{
  const double fx = px * inv[0];
  const double fy = py * inv[1];
  const double fz = pz * inv[2];
  constexpr double lim = 2147483000.0;
  if (!(std::fabs(fx) < lim && std::fabs(fy) < lim && std::fabs(fz) < lim))  // also false for NaN
    return false;
  c.x = floorToInt(fx);
  c.y = floorToInt(fy);
  c.z = floorToInt(fz);
  return true;
}

/// \brief Map from cell to a non-negative int (e.g. a voxel index); -1 means absent.
class CellMap
{
public:
  /// Empties the map and sizes it for about `expected` cells.
  void reset(std::size_t expected)
  {
    std::size_t cap = 64;
    while (cap < expected * 2) cap <<= 1;
    slots_.assign(cap, Slot{});
    mask_ = cap - 1;
    size_ = 0;
  }

  std::size_t size() const { return size_; }
  /// Bytes of the table as sized by the last reset() or growth.
  std::size_t tableBytes() const { return slots_.size() * sizeof(Slot); }

  /// Value stored for c, or -1.
  int32_t find(const Cell& c) const
  {
    std::size_t i = hash(c) & mask_;
    while (true)
    {
      const Slot& s = slots_[i];
      if (s.value < 0) return -1;
      if (s.cell == c) return s.value;
      i = (i + 1) & mask_;
    }
  }

  /// Value stored for c; if absent, stores `value` and returns it. `inserted` tells which.
  int32_t findOrInsert(const Cell& c, int32_t value, bool& inserted)
  {
    if ((size_ + 1) * 2 > slots_.size()) grow();
    std::size_t i = hash(c) & mask_;
    while (true)
    {
      Slot& s = slots_[i];
      if (s.value < 0)
      {
        s.cell = c;
        s.value = value;
        ++size_;
        inserted = true;
        return value;
      }
      if (s.cell == c)
      {
        inserted = false;
        return s.value;
      }
      i = (i + 1) & mask_;
    }
  }

private:
  struct Slot
  {
    Cell cell;
    int32_t value = -1;
  };

  static std::size_t hash(const Cell& c)
  {
    uint64_t h = static_cast<uint32_t>(c.x) * 0x9E3779B97F4A7C15ull;
    h ^= static_cast<uint32_t>(c.y) * 0xC2B2AE3D27D4EB4Full + (h >> 29);
    h ^= static_cast<uint32_t>(c.z) * 0x165667B19E3779F9ull + (h >> 32);
    h ^= h >> 31;
    return static_cast<std::size_t>(h);
  }

  void grow()
  {
    std::vector<Slot> old;
    old.swap(slots_);
    slots_.assign(old.empty() ? 64 : old.size() * 2, Slot{});
    mask_ = slots_.size() - 1;
    size_ = 0;
    bool ins;
    for (const Slot& s : old)
      if (s.value >= 0) findOrInsert(s.cell, s.value, ins);
  }

  std::vector<Slot> slots_;
  std::size_t mask_ = 0;
  std::size_t size_ = 0;
};

/// \brief Points bucketed by cell (compressed rows): the points of cell k are
/// order[start[k] .. start[k+1]). Build once, then query the 27 cells around a point.
class CellBuckets
{
public:
  /// Buckets the points given by `index_of(i)` for i in [0, n) with cell edge `edge`; a point
  /// whose position(i) is not finite is skipped. position(i) returns Eigen::Vector3f.
  template <class PositionFn>
  void build(std::size_t n, double edge, PositionFn&& position)
  {
    // The buckets are a thread's scratch: they grow with cells, which the count of points a
    // caller's threadScratch() sees does not tell (scattered points: a cell each). Sized by a
    // rare frame far larger than the stream's, they start again empty (see ScratchNeed).
    if (need_.outgrown(usedBytes())) release();
    inv_ = Eigen::Vector3d::Constant(1.0 / edge);
    linked_ = false;
    map_.reset(n / 4 + 16);
    cell_of_point_.assign(n, -1);
    counts_.clear();
    cells_.clear();
    for (std::size_t i = 0; i < n; ++i)
    {
      const Eigen::Vector3f p = position(i);
      Cell c;
      if (!cellOf(p.x(), p.y(), p.z(), inv_, c)) continue;
      bool inserted;
      const int32_t k = map_.findOrInsert(c, static_cast<int32_t>(counts_.size()), inserted);
      if (inserted) counts_.push_back(0);
      if (inserted) cells_.push_back(c);
      ++counts_[k];
      cell_of_point_[i] = k;
    }
    start_.assign(counts_.size() + 1, 0);
    for (std::size_t k = 0; k < counts_.size(); ++k) start_[k + 1] = start_[k] + counts_[k];
    order_.assign(start_.back(), 0);
    std::vector<int32_t> fill(start_.begin(), start_.end() - 1);
    for (std::size_t i = 0; i < n; ++i)
      if (cell_of_point_[i] >= 0) order_[fill[cell_of_point_[i]]++] = static_cast<int32_t>(i);
  }

  /// Calls f(j) for every bucketed point j in the 3x3x3 cells around p.
  template <class F>
  void forNeighbourCells(const Eigen::Vector3f& p, F&& f) const
  {
    Cell c;
    if (!cellOf(p.x(), p.y(), p.z(), inv_, c)) return;
    forCellsAround(c,
                   [&](int32_t k)
                   {
                     for (int32_t m = start_[k]; m < start_[k + 1]; ++m) f(order_[m]);
                   });
  }

  /// Links every cell to its non-empty neighbours (the 3x3x3 cells around it, in the order
  /// forNeighbourCells visits them), for forNeighboursOf(). Call after build(). Queries about the
  /// bucketed points themselves then cost no hash lookup: 27 lookups per cell here instead of 27
  /// per query (a cell holds several points).
  void linkNeighbours()
  {
    neighbour_start_.assign(cells_.size() + 1, 0);
    neighbours_.clear();
    for (std::size_t k = 0; k < cells_.size(); ++k)
    {
      forCellsAround(cells_[k], [&](int32_t m) { neighbours_.push_back(m); });
      neighbour_start_[k + 1] = static_cast<int32_t>(neighbours_.size());
    }
    linked_ = true;
  }

  /// Calls f(j) for every bucketed point j in the 3x3x3 cells around bucketed point i's cell: the
  /// same points in the same order as forNeighbourCells(position(i)); nothing when i was not
  /// bucketed. Needs linkNeighbours() after the last build().
  template <class F>
  void forNeighboursOf(std::size_t i, F&& f) const
  {
    if (!linked_) throw std::logic_error("CellBuckets::forNeighboursOf without linkNeighbours() after build()");
    const int32_t k = cell_of_point_[i];
    if (k < 0) return;
    for (int32_t a = neighbour_start_[k]; a < neighbour_start_[k + 1]; ++a)
    {
      const int32_t m = neighbours_[a];
      for (int32_t q = start_[m]; q < start_[m + 1]; ++q) f(order_[q]);
    }
  }

  /// Number of non-empty cells.
  std::size_t numCells() const { return cells_.size(); }

  /// Number of (point, candidate) pairs that visiting the 3x3x3 neighbourhood of every bucketed
  /// point visits: known before the visit, so a caller can refuse work it cannot afford.
  uint64_t pairWork() const
  {
    uint64_t work = 0;
    for (std::size_t k = 0; k < cells_.size(); ++k)
    {
      uint64_t around = 0;
      if (linked_)
        for (int32_t a = neighbour_start_[k]; a < neighbour_start_[k + 1]; ++a)
          around += static_cast<uint64_t>(counts_[neighbours_[a]]);
      else
        forCellsAround(cells_[k], [&](int32_t m) { around += static_cast<uint64_t>(counts_[m]); });
      work += static_cast<uint64_t>(counts_[k]) * around;
    }
    return work;
  }

  /// Points of cell k: order()[start(k) .. start(k + 1)).
  int32_t start(std::size_t k) const { return start_[k]; }
  const std::vector<int32_t>& order() const { return order_; }

  /// Calls f(m) for every non-empty cell m of the 3x3x3 around cell k (k's own included), in the
  /// order gatherAround() and forNeighbourCells() visit them.
  template <class F>
  void forCellsAroundCell(std::size_t k, F&& f) const
  {
    forCellsAround(cells_[k], f);
  }

  /// Calls f(m) for every non-empty cell m of the 3x3x3 around the cell of p (nothing for a
  /// non-finite p), in the order forNeighbourCells() visits them.
  template <class F>
  void forCellsAroundPoint(const Eigen::Vector3f& p, F&& f) const
  {
    Cell c;
    if (cellOf(p.x(), p.y(), p.z(), inv_, c)) forCellsAround(c, f);
  }

  /// Appends to out the points of the 3x3x3 cells around cell k (k's own included).
  void gatherAround(std::size_t k, std::vector<int32_t>& out) const
  {
    forCellsAround(cells_[k], [&](int32_t m)
                   { out.insert(out.end(), order_.begin() + start_[m], order_.begin() + start_[m + 1]); });
  }

private:
  /// Calls f(m) for every non-empty cell m of the 3x3x3 around c, in a fixed order (x, then y, then z).
  template <class F>
  void forCellsAround(const Cell& c, F&& f) const
  {
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz)
        {
          const int32_t m = map_.find(Cell{c.x + dx, c.y + dy, c.z + dz});
          if (m >= 0) f(m);
        }
  }

  /// Bytes the last build (and linkNeighbours) filled.
  std::size_t usedBytes() const
  {
    return map_.tableBytes() + cells_.size() * sizeof(Cell) +
           sizeof(int32_t) * (cell_of_point_.size() + counts_.size() + start_.size() + order_.size() +
                              neighbour_start_.size() + neighbours_.size());
  }

  void release()
  {
    map_ = CellMap();
    std::vector<Cell>().swap(cells_);
    for (std::vector<int32_t>* v : {&cell_of_point_, &counts_, &start_, &order_, &neighbour_start_, &neighbours_})
      std::vector<int32_t>().swap(*v);
  }

  ScratchNeed need_{std::size_t(1) << 20};  // in bytes
  Eigen::Vector3d inv_ = Eigen::Vector3d::Ones();
  CellMap map_;
  std::vector<Cell> cells_;
  std::vector<int32_t> cell_of_point_, counts_, start_, order_;
  std::vector<int32_t> neighbour_start_, neighbours_;
  bool linked_ = false;
};

}  // namespace detail
}  // namespace tabletop
