/**
 * \file message_fuzzer.h
 * \brief Publishes a seeded stream of malformed and valid PointCloud2 messages (cloud_mutator.h)
 * to pipelines already running (the chain, the composite) and checks their contract: no crash,
 * every frame answered on <prefix>/objects with the input's header (an empty result for bad input)
 * within a time limit. One message at a time: the next is sent when every pipeline answered (or
 * the time limit passed), so no frame is dropped for being late.
 */
#pragma once

#include <ros/ros.h>

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "cloud_mutator.h"

namespace tabletop
{
namespace fuzz
{

struct MessageFuzzOptions
{
  std::size_t messages = 300;
  uint32_t seed = 1;
  std::string input = "/fuzz/points";
  std::vector<std::string> prefixes = {"/chain", "/composite"};  ///< results on <prefix>/objects
  double timeout_s = 60.0;                                       ///< per message, for every pipeline's answer
  std::size_t progress_every = 0;                                ///< > 0: the callback every that many messages
  std::size_t first = 0;         ///< the stream's messages before this one are generated, not sent (to resume a run)
  std::size_t rss_every = 1000;  ///< > 0: each manager's RSS sampled every that many messages sent
  std::string rss_csv;           ///< not empty: the samples are appended there as they are taken (sent,seconds,kB...)
};

/// \brief One pipeline's totals.
struct PipelineTotals
{
  std::string prefix, manager;
  std::size_t answered = 0, ok = 0, empty = 0;
  std::size_t missing = 0;         ///< frames without a result in time
  std::size_t wrong_header = 0;    ///< results whose header was not the input's (late answers)
  std::size_t broken_promise = 0;  ///< an Invalid mutant not refused, or a Valid frame not "ok"
  bool crashed = false;            ///< its manager stopped answering
  bool hung = false;               ///< alive, but 3 frames in a row without a result
  long rss_start_kb = -1, rss_end_kb = -1, rss_max_kb = -1;
  long rss_second_half_max_kb = -1;  ///< the largest sample taken after half of the messages were sent
  std::vector<long> rss_samples_kb;  ///< at MessageFuzzReport::rss_sent: the start, every rss_every, the end
  /// At the same times: the manager's heap in use, as its stages last reported it (diagnostics
  /// task "memory"), or -1 before the first report.
  std::vector<long> heap_samples_kb;
  /// RSS: the median of the samples in each tenth of the run, and whether it is flat (the last
  /// tenth's median within kFlatRssGrowth of the second tenth's, the first being the warm-up).
  std::vector<long> rss_tenths_kb, heap_tenths_kb;
  bool rss_flat = true;
};

/// How much more the last tenth's median RSS of a run may be than the second tenth's for the RSS
/// to count as flat: a manager's resident set moves by up to the memory it keeps mapped between
/// frames (malloc_tuning.h's budget) with what the frames in flight were at each sample.
constexpr double kFlatRssGrowth = 1.15;
/// Runs of fewer RSS samples than this are too short to tell (the verdict is then flat).
constexpr std::size_t kFlatRssMinSamples = 20;

struct MessageFuzzReport
{
  std::size_t requested = 0;  ///< messages - first: what a run that did not stop early sends
  std::size_t sent = 0, valid = 0, invalid = 0, any = 0;
  std::size_t fuzzer_errors = 0;  ///< messages the fuzzer itself failed to make (sent as the valid seed instead)
  std::vector<PipelineTotals> pipelines;
  std::vector<std::size_t> rss_sent;  ///< messages sent when each RSS sample was taken
  std::vector<std::string> failures;  ///< the first 50, one line each (message index, mutation, what went wrong)
  double seconds = 0.0;
  bool passed() const;
  std::string summary() const;
};

/// \brief The PID of a node (its XML-RPC getPid), or -1.
int nodePid(const std::string& node);
/// \brief VmRSS of a process in kB, or -1.
long rssKb(int pid);

/// \brief Runs the stream. Waits (up to 60 s) for every pipeline to subscribe first.
MessageFuzzReport runMessageFuzz(ros::NodeHandle& nh, const MessageFuzzOptions& opts,
                                 const std::function<void(const MessageFuzzReport&)>& progress = {});

}  // namespace fuzz
}  // namespace tabletop
