/**
 * \file parallel.h
 * \brief Internal: a small process-wide pool of helper threads for one stage's work on one frame.
 *
 * parallelFor(threads, tasks, fn) runs fn(0) ... fn(tasks - 1), each exactly once, on the calling
 * thread and up to threads - 1 helpers, and returns when all have run. Tasks are taken in order
 * from a shared counter, so a stage cuts its work into a few more tasks than threads and the
 * threads balance themselves. The helpers are started on first use and then sleep on a condition
 * variable (no spinning: an idle pool costs no CPU). The pool serves one call at a time: a call
 * made while another is running (two nodelets of one manager, say) runs its tasks on its own
 * thread, so a caller never waits for another stage's frame. The first exception thrown by a task
 * is rethrown to the caller after all tasks have ended.
 */
#pragma once

#include <functional>

namespace tabletop
{
namespace detail
{

/// \brief Threads to use for a `num_threads` parameter: 0 means one per core; at least 1.
int resolveThreads(int num_threads);

/// \brief Runs fn(t) for every t in [0, tasks) on up to `threads` threads (the caller included).
void parallelFor(int threads, int tasks, const std::function<void(int)>& fn);

}  // namespace detail
}  // namespace tabletop
