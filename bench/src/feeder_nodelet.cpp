/**
 * \file feeder_nodelet.cpp
 * \brief tabletop_bench/Feeder: the benchmark driver (driver.h) as a nodelet in the manager it
 * measures, like a camera driver nodelet in the pipeline's manager (bench/run --feed manager).
 *
 * Arguments are the driver's own, passed after the manager's name:
 *   rosrun nodelet nodelet load tabletop_bench/Feeder /bench_manager --no-bond --system ours
 *     --scenes LIST --summary-out FILE [driver options]
 * (--manager-pid is implied: this process). The feeder loads its scenes, runs both phases in a
 * thread of its own, writes the summary lines to FILE and then a last line "done rc=N".
 * Benchmarks only: built with the package, never installed.
 */
#include <nodelet/nodelet.h>

#include <memory>
#include <pluginlib/class_list_macros.hpp>
#include <thread>

#include "driver.h"

namespace tabletop
{
namespace bench
{

class FeederNodelet : public nodelet::Nodelet
{
public:
  ~FeederNodelet() override
  {
    if (driver_) driver_->stop();
    if (thread_.joinable()) thread_.join();
  }

private:
  void onInit() override
  {
    std::vector<std::string> args = getMyArgv();
    bool has_pid = false;
    for (const std::string& a : args) has_pid = has_pid || a == "--manager-pid";
    if (!has_pid) args.insert(args.end(), {"--manager-pid", "0"});
    Options o;
    try
    {
      o = parse(args);
      if (o.summary_out.empty()) throw std::invalid_argument("--summary-out is required");
    }
    catch (const std::exception& e)
    {
      NODELET_ERROR("tabletop_bench/Feeder: %s", e.what());
      return;
    }
    out_ = std::fopen(o.summary_out.c_str(), "w");
    if (!out_)
    {
      NODELET_ERROR("tabletop_bench/Feeder: cannot write %s", o.summary_out.c_str());
      return;
    }
    driver_ = std::make_unique<Driver>(o, out_);
    thread_ = std::thread([this] { run(); });
  }

  void run()
  {
    int rc = 1;
    try
    {
      driver_->load();
      rc = driver_->run();
    }
    catch (const std::exception& e)
    {
      NODELET_ERROR("tabletop_bench/Feeder: %s", e.what());
      std::fprintf(out_, "error %s\n", e.what());
    }
    std::fprintf(out_, "done rc=%d\n", rc);
    std::fclose(out_);
  }

  std::FILE* out_ = nullptr;
  std::unique_ptr<Driver> driver_;
  std::thread thread_;
};

}  // namespace bench
}  // namespace tabletop

PLUGINLIB_EXPORT_CLASS(tabletop::bench::FeederNodelet, nodelet::Nodelet)
