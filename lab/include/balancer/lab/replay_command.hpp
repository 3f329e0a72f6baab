#pragma once
// balancer-lab replay FILE [--controller NAME] [--json] [--emit OUT]: lab/replay.hpp on the
// command line.

#include <CLI/CLI.hpp>
#include <string>

namespace balancer {

struct ReplayArgs {
  std::string file;
  std::string controller;  ///< "": the recorded one
  bool json = false;
  std::string emit;  ///< "": none
};

/// Adds the verb; run_replay() runs it once parsed.
CLI::App* add_replay_command(CLI::App& app, ReplayArgs& a);
/// Prints the report; 0, or 1 when the recorded controller's frames differ from the recording's.
/// Throws std::runtime_error for a recording it cannot read or an --emit file it cannot write.
int run_replay(const ReplayArgs& a);

}  // namespace balancer
