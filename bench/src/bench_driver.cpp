/**
 * \file bench_driver.cpp
 * \brief tabletop_bench_driver: the benchmark driver (driver.h) as a process of its own, feeding a
 * nodelet manager in another process over loopback TCP (bench/run --feed tcp, the default).
 */
#include "driver.h"

int main(int argc, char** argv)
{
  using tabletop::bench::Driver;
  ros::init(argc, argv, "tabletop_bench_driver", ros::init_options::AnonymousName);
  tabletop::bench::Options o;
  try
  {
    std::vector<std::string> args;
    ros::removeROSArgs(argc, argv, args);
    args.erase(args.begin());
    o = tabletop::bench::parse(args);
    if (o.manager_pid <= 0) throw std::invalid_argument("--manager-pid must name the manager's process");
  }
  catch (const std::exception& e)
  {
    std::cerr << "tabletop_bench_driver: " << e.what() << "\n" << tabletop::bench::kUsage;
    return 2;
  }
  try
  {
    if (!o.pair_input.empty()) return tabletop::bench::interleave(o, stdout);
    Driver d(o, stdout);
    d.load();
    return d.run();
  }
  catch (const std::exception& e)
  {
    std::cerr << "tabletop_bench_driver: " << e.what() << "\n";
    return 1;
  }
}
