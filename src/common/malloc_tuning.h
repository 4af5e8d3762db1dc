/**
 * \file malloc_tuning.h
 * \brief keepLargeBuffersMapped(): keeps large per-frame buffers mapped between frames.
 *
 * glibc returns every freed block above its mmap threshold (128 KiB at start, raised dynamically
 * only up to the largest block freed so far, per arena) to the kernel, so each 640x480 frame's
 * buffers are mapped and page-faulted in again on the next frame, which costs more than the
 * pipeline's own work on them.
 * Process-wide, so it is the program's choice (a tool's main(), or a nodelet's
 * ~keep_buffers_mapped), never the core library's. Costs address space that stays mapped after a
 * peak.
 */
#pragma once

#include <malloc.h>

namespace tabletop
{

inline void keepLargeBuffersMapped()
{
  mallopt(M_MMAP_THRESHOLD, 512 << 20);
  mallopt(M_TRIM_THRESHOLD, 512 << 20);
  mallopt(M_TOP_PAD, 64 << 20);
  // At most two heaps: each of a manager's worker threads would otherwise get its own arena that
  // keeps its own copy of the frame buffers, and RSS grows in steps as the frames wander between
  // threads; two keep it flat. Only takes effect for
  // threads that have not allocated yet; MALLOC_ARENA_MAX=2 in the environment covers them all.
  mallopt(M_ARENA_MAX, 2);
}

}  // namespace tabletop
