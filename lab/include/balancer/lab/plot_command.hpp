#pragma once
// balancer-lab plot FILE... --out DIR: the lab's figures (plot_runs: tilt and tilt rate over time,
// their FFTs, one PNG per input and an overlay) of recordings: balancerd --record's (replayed),
// balancer-echo's state CSV, or compare --csv's time series.

#include <CLI/CLI.hpp>
#include <string>
#include <vector>

namespace balancer {

struct PlotArgs {
  std::vector<std::string> files;
  std::string out_dir = "out/plot";
  std::string controller;  ///< with a recording: also what this one would have commanded
};

CLI::App* add_plot_command(CLI::App& app, PlotArgs& a);
/// Throws std::runtime_error naming a file it cannot read or tell the kind of.
int run_plot(const PlotArgs& a);

}  // namespace balancer
