#pragma once
// The sweep behind docs/results.md's tables: every controller on the shipped robot and on robots
// whose assumed or uncertain parameters are moved (the gap, the body, the shaft), over many seeds,
// with the controllers and estimators always designed on the shipped robot.

#include <cstdint>
#include <filesystem>
#include <functional>
#include <iosfwd>
#include <string>
#include <vector>

#include "balancer/config/simulation_file.hpp"
#include "balancer/lab/metrics.hpp"

namespace balancer {

/// The plant's robot, moved from the configuration's in one parameter.
struct SweepVariant {
  std::string name;         ///< for --variants and the CSV: "gap-x2"
  std::string title;        ///< for the tables: "gap x2"
  std::string assumption;   ///< the group it probes: "gap", "body", "shaft damping", ...
  bool shaft_only = false;  ///< only the sandwich model has the shaft
  std::function<void(RobotParams&)> apply;
};

/// shipped, gap x0.5 / x2, body mass and pitch inertia +-20 %, shaft damping x0.5 / x2 / x4,
/// shaft at 30 / 40 Hz (stiffness scaled by (f / 35 Hz)^2: the shipped shaft is the 35 Hz mode).
[[nodiscard]] const std::vector<SweepVariant>& sweep_variants();

/// The plants a variant runs on: shipped on all three, the shaft's variants on the sandwich only.
[[nodiscard]] std::vector<BacklashModelKind> sweep_plants(const SweepVariant& v);

struct SweepOptions {
  std::vector<std::string> variants;  ///< names; empty = all
  std::uint64_t first_seed = 1;
  std::uint64_t last_seed = 20;
  double duration_s = 60.0;
  unsigned jobs = 0;  ///< worker threads; 0 = the machine's cores
};

/// One compare_controllers call: every controller on one plant and seed.
struct SweepRun {
  std::string variant;
  BacklashModelKind plant = BacklashModelKind::kSandwich;
  std::uint64_t seed = 0;
  std::vector<RunMetrics> metrics;  ///< kAllControllers order
};

/// Throws std::invalid_argument naming an unknown variant. Progress goes to `progress` if given.
[[nodiscard]] std::vector<SweepRun> run_sweep(const SimulationSetup& c, const SweepOptions& o,
                                              std::ostream* progress = nullptr);

/// One row per controller and run, every number to 17 digits (the Markdown is rebuilt from it
/// exactly). read_sweep_csv throws naming the line it cannot read.
void write_sweep_csv(std::ostream& out, const std::vector<SweepRun>& runs);
[[nodiscard]] std::vector<SweepRun> read_sweep_csv(std::istream& in);

/// The tables of docs/results.md's sweep block: every controller per plant (median / worst over
/// the seeds), each metric against each variant, the goal of issue 12 row by row, and the spread
/// each assumption causes.
[[nodiscard]] std::string sweep_markdown(const SimulationSetup& c,
                                         const std::vector<SweepRun>& runs);

/// The figures of the results: LQR and load-lqr on the shipped robot, one PNG per backlash plant
/// (plot_beside), from the given seed. Returns the PNGs' paths.
std::vector<std::filesystem::path> plot_load_lqr_beside_lqr(const SimulationSetup& c,
                                                            const std::filesystem::path& dir,
                                                            std::uint64_t seed, double duration_s);

}  // namespace balancer
