// tabletop_fuzz_messages: the long run of the message fuzzer (message_fuzzer.h) against pipelines
// already running (test/fuzz/fuzz_messages.launch, scripts/fuzz_messages). Private parameters:
// ~messages (default 100000), ~seed (1), ~input (/fuzz/points), ~prefixes ([/chain, /composite]),
// ~timeout (s per message, 60), ~first (0: the messages of the stream before it are generated,
// not sent, to resume a run), ~rss_csv ("": none; else each manager's RSS every ~rss_every messages is
// appended there), ~rss_every (1000: messages between samples). Prints progress every 1000 messages (with each
// manager's RSS) and the report; exit 0 when the contract held.
#include <cstdio>

#include "message_fuzzer.h"

int main(int argc, char** argv)
{
  ros::init(argc, argv, "fuzz_messages");
  ros::NodeHandle nh, pnh("~");
  tabletop::fuzz::MessageFuzzOptions opts;
  int messages = 100000, seed = 1, first = 0;
  pnh.param("messages", messages, messages);
  pnh.param("first", first, first);
  opts.first = std::size_t(std::max(first, 0));
  pnh.param("seed", seed, seed);
  pnh.param("input", opts.input, opts.input);
  pnh.param("prefixes", opts.prefixes, opts.prefixes);
  pnh.param("timeout", opts.timeout_s, opts.timeout_s);
  pnh.param("rss_csv", opts.rss_csv, opts.rss_csv);
  int rss_every = 1000;
  pnh.param("rss_every", rss_every, rss_every);
  opts.rss_every = std::size_t(std::max(rss_every, 0));
  opts.messages = std::size_t(std::max(messages, 0));
  opts.seed = uint32_t(seed);
  opts.progress_every = 1000;
  ros::AsyncSpinner spinner(2);
  spinner.start();
  tabletop::fuzz::MessageFuzzReport rep;
  try
  {
    rep = tabletop::fuzz::runMessageFuzz(
        nh, opts,
        [](const tabletop::fuzz::MessageFuzzReport& r)
        {
          std::size_t missing = 0;
          for (const auto& p : r.pipelines) missing += p.missing;
          std::printf("fuzz_messages: %zu sent, %zu without a result, %.0f s; RSS", r.sent, missing, r.seconds);
          for (const auto& p : r.pipelines)
            std::printf(" %s %ld kB", p.manager.c_str(), p.rss_samples_kb.empty() ? -1L : p.rss_samples_kb.back());
          std::printf("\n");
          std::fflush(stdout);
        });
  }
  catch (const std::exception& e)
  {
    // The fuzzer's own failure, not the pipelines': said as such.
    std::printf("fuzz_messages: the fuzzer failed: %s\nFAILED\n", e.what());
    std::fflush(stdout);
    ros::shutdown();
    return 2;
  }
  std::printf("fuzz_messages (seed %d):\n%s\n", seed, rep.summary().c_str());
  std::fflush(stdout);
  ros::shutdown();
  return rep.passed() ? 0 : 1;
}
