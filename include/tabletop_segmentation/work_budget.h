/**
 * \file work_budget.h
 * \brief A per-frame work budget: stages whose cost grows faster than their input (neighbour
 * searches, whose cost is points x neighbours) count their work against a limit proportional to
 * the points they were given, and give up with OverBudget instead of running for minutes and
 * gigabytes on a parameter set such as a 1 mm voxel grid with a 1 m cluster tolerance.
 *
 * The limits are multiples of what a normal frame costs (doc/nodelets.md, "Work budget"), so
 * default parameters never reach them.
 */
#pragma once

#include <algorithm>
#include <cstdint>
#include <stdexcept>
#include <string>

namespace tabletop
{

/// \brief A stage's work on one frame exceeded its budget; the frame's result is empty.
/// what() is one line: "over budget: <stage>: <what> (<used> > <limit>)".
class OverBudget : public std::runtime_error
{
public:
  explicit OverBudget(const std::string& what) : std::runtime_error(what) {}
};

/// \brief Neighbour pairs (a point and one candidate of its neighbourhood) the clusters stage
/// may visit per point it is given, over clustering and refinement together.
constexpr uint64_t kClusterPairsPerPoint = 20000;
/// \brief Entries of the refinement's table of contacts between pieces, per point.
constexpr uint64_t kClusterContactsPerPoint = 16;
/// \brief The budgets of a frame with fewer points are those of a frame with this many.
constexpr uint64_t kBudgetMinPoints = 1000;

/// \brief Work counted against a limit; charge() throws OverBudget once the total passes it.
class WorkBudget
{
public:
  /// \param stage the stage named in the error; \param limit units of work allowed.
  WorkBudget(const char* stage, uint64_t limit) : stage_(stage), limit_(limit) {}

  /// Adds work; throws OverBudget when the total exceeds the limit. \param what names the work.
  void charge(uint64_t work, const char* what)
  {
    used_ = work > limit_ - std::min(used_, limit_) ? limit_ + 1 : used_ + work;
    if (used_ > limit_)
      throw OverBudget(std::string("over budget: ") + stage_ + ": " + what + " (more than " + std::to_string(limit_) +
                       ")");
  }

  uint64_t used() const { return used_; }
  uint64_t limit() const { return limit_; }

private:
  const char* stage_;
  uint64_t limit_;
  uint64_t used_ = 0;
};

}  // namespace tabletop
