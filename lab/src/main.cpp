// balancer-lab: offline experiments on the project's models and controllers.
#include <CLI/CLI.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "balancer/control/controllers.hpp"
#include "balancer/lab/closed_loop.hpp"
#include "balancer/lab/data_file.hpp"
#include "balancer/lab/identify_gap.hpp"
#include "balancer/lab/metrics.hpp"
#include "balancer/lab/plot_command.hpp"
#include "balancer/lab/replay_command.hpp"
#include "balancer/lab/report.hpp"
#include "balancer/lab/results.hpp"
#include "balancer/lab/servo_commands.hpp"
#include "balancer/lab/servo_results.hpp"
#include "balancer/lab/sweep.hpp"

namespace {

using balancer::Config;
using balancer::SimulationSetup;

int cmd_lqr(const Config& c, bool json) {
  const balancer::LqrDesign d = balancer::lqr_design(c.robot, c.control);
  if (json) {
    std::cout << balancer::to_json(d).dump() << '\n';
    return 0;
  }
  std::cout << "discrete model at dt = " << d.period_s
            << " s, x = [tilt, tilt_rate, wheel, wheel_rate]\n"
            << "A =\n"
            << d.discrete.A << "\nB =\n"
            << d.discrete.B.transpose() << "\nK (u = -K x) = " << d.K
            << "\nclosed-loop eigenvalues: " << d.closed_loop_eigenvalues.transpose()
            << "\nRiccati relative residual: " << d.riccati_relative_residual << '\n';
  return 0;
}

struct CompareArgs {
  double duration_s = 0.0;
  std::int64_t seed = -1;
  std::string plant;
  std::vector<std::string> plant_config;
  bool json = false;
  std::string csv_dir;
  std::string plot_dir;
};

int cmd_compare(const SimulationSetup& c, const CompareArgs& a) {
  balancer::RunOptions o = balancer::default_run_options(c);
  if (a.duration_s > 0.0) o.duration_s = a.duration_s;
  if (a.seed >= 0) o.seed = static_cast<std::uint64_t>(a.seed);
  if (!a.plant.empty()) o.plant = balancer::parse_backlash_model(a.plant);
  std::string plant_source;
  if (!a.plant_config.empty()) {
    const balancer::Config plant = balancer::load_config(a.plant_config);
    o.plant_robot = plant.robot;
    plant_source = plant.source;
  }
  const double steady = c.simulation.steady_start_s;
  if (o.duration_s < steady + 1.0) {
    throw std::invalid_argument(
        "--duration must be at least steady_start_s + 1 = " + std::to_string(steady + 1.0) + " s");
  }
  const double fs = 1.0 / c.control.period_s;
  const balancer::Comparison cmp = balancer::compare_controllers(c, o);
  const auto& [names, runs, metrics] = cmp;
  if (!a.csv_dir.empty()) {
    std::filesystem::create_directories(a.csv_dir);
    for (std::size_t i = 0; i < runs.size(); ++i) {
      balancer::write_trace_csv(std::filesystem::path(a.csv_dir) / (names[i] + ".csv"), runs[i]);
    }
  }
  if (!a.plot_dir.empty()) balancer::plot_runs(a.plot_dir, names, runs, steady, fs);

  if (a.json) {
    nlohmann::json j;
    j["config"] = c.source;
    j["sim_config"] = c.simulation_source;
    j["plant"] = balancer::to_string(o.plant);
    j["plant_config"] = plant_source.empty() ? c.source : plant_source;
    j["duration_s"] = o.duration_s;
    j["seed"] = o.seed;
    j["initial_tilt_rad"] = o.initial_tilt_rad;
    j["steady_from_s"] = steady;
    j["runs"] = nlohmann::json::array();
    for (const auto& m : metrics) j["runs"].push_back(balancer::to_json(m));
    std::cout << j.dump(2) << '\n';
  } else {
    std::cout << "plant: " << balancer::to_string(o.plant) << " backlash model, " << o.duration_s
              << " s, seed " << o.seed << ", initial tilt " << o.initial_tilt_rad
              << " rad; metrics over t >= " << steady << " s"
              << (plant_source.empty() ? "" : "; plant from " + plant_source) << "\n"
              << balancer::metrics_table(metrics);
  }
  return 0;
}

struct SweepArgs {
  std::string seeds = "1-20";
  double duration_s = 60.0;
  std::vector<std::string> variants;
  unsigned jobs = 0;
  std::string csv;
  std::string from_csv;
  std::string figures;
};

std::pair<std::uint64_t, std::uint64_t> parse_seeds(const std::string& s) {
  const auto dash = s.find('-');
  try {
    std::size_t used = 0;
    const std::string a = s.substr(0, dash);
    const auto first = std::stoull(a, &used);
    if (used != a.size()) throw std::invalid_argument(a);
    if (dash == std::string::npos) return {first, first};
    const std::string b = s.substr(dash + 1);
    const auto last = std::stoull(b, &used);
    if (used != b.size() || last < first) throw std::invalid_argument(b);
    return {first, last};
  } catch (const std::exception&) {
    throw std::invalid_argument("--seeds '" + s + "': expected N or FIRST-LAST, FIRST <= LAST");
  }
}

int cmd_sweep(const SimulationSetup& c, const SweepArgs& a) {
  balancer::SweepOptions o;
  std::tie(o.first_seed, o.last_seed) = parse_seeds(a.seeds);
  o.duration_s = a.duration_s;
  o.variants = a.variants;
  o.jobs = a.jobs;
  if (o.duration_s < c.simulation.steady_start_s + 1.0) {
    throw std::invalid_argument("--duration must be at least steady_start_s + 1 = " +
                                std::to_string(c.simulation.steady_start_s + 1.0) + " s");
  }
  std::vector<balancer::SweepRun> runs;
  if (!a.from_csv.empty()) {
    std::ifstream in(a.from_csv);
    if (!in) throw std::runtime_error(a.from_csv + ": cannot open");
    runs = balancer::read_sweep_csv(in);
  } else {
    runs = balancer::run_sweep(c, o, &std::cerr);
  }
  if (a.csv == "-") {
    balancer::write_sweep_csv(std::cout, runs);
  } else {
    if (!a.csv.empty()) {
      std::ofstream out(a.csv);
      balancer::write_sweep_csv(out, runs);
      if (!out) throw std::runtime_error(a.csv + ": write failed");
    }
    std::cout << balancer::sweep_markdown(c, runs);
  }
  if (!a.figures.empty())
    (void)balancer::plot_load_lqr_beside_lqr(c, a.figures, o.first_seed, o.duration_s);
  return 0;
}

struct IdentifyGapArgs {
  std::string plant;
  std::int64_t seed = -1;
  std::vector<std::string> plant_config;
  balancer::GapDither dither;
  bool json = false;
  std::string table_seeds;  // "": one run
  unsigned jobs = 0;
};

nlohmann::json number_or_null(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
}

int cmd_identify_gap(const SimulationSetup& c, const IdentifyGapArgs& a) {
  if (!a.table_seeds.empty()) {
    const auto [first, last] = parse_seeds(a.table_seeds);
    std::cout << balancer::gap_identification_markdown(c, first, last, a.jobs);
    return 0;
  }
  balancer::RunOptions o = balancer::default_run_options(c);
  if (a.seed >= 0) o.seed = static_cast<std::uint64_t>(a.seed);
  if (!a.plant.empty()) o.plant = balancer::parse_backlash_model(a.plant);
  std::string plant_source = c.source;
  if (!a.plant_config.empty()) {
    const balancer::Config plant = balancer::load_config(a.plant_config);
    o.plant_robot = plant.robot;
    plant_source = plant.source;
  }
  const balancer::GapIdentification g = balancer::identify_gap(c, o, a.dither);
  const balancer::GapEstimate& e = g.estimate;
  if (a.json) {
    nlohmann::json j;
    j["gap_rad"] = number_or_null(e.gap_rad);
    j["seconds"] = e.dither_s;
    j["method"] = balancer::to_string(e.method);
    j["plant_gap_rad"] = g.plant_gap_rad;
    j["error"] = number_or_null(g.error);
    j["plateau_gap_rad"] = number_or_null(e.plateau_gap_rad);
    j["rebound_gap_rad"] = number_or_null(e.rebound_gap_rad);
    j["plateau_jumps"] = e.plateau_jumps;
    j["jump_low_rad"] = number_or_null(e.jump_low_rad);
    j["jump_high_rad"] = number_or_null(e.jump_high_rad);
    j["rebounds"] = e.rebounds;
    j["fell"] = g.fell;
    j["max_tilt_rad"] = g.max_tilt_rad;
    j["controller"] = "load-lqr";
    j["plant"] = balancer::to_string(o.plant);
    j["plant_config"] = plant_source;
    j["config"] = c.source;
    j["seed"] = o.seed;
    j["dither"] = {{"amplitude_V", a.dither.amplitude_V},
                   {"frequency_hz", a.dither.frequency_hz},
                   {"duration_s", a.dither.duration_s}};
    std::cout << j.dump(2) << '\n';
  } else {
    std::cout << "gap " << e.gap_rad << " rad (motor side) by " << balancer::to_string(e.method)
              << " in " << e.dither_s << " s; the plant's " << g.plant_gap_rad << " rad, error "
              << 100.0 * g.error << " %; plateaus " << e.plateau_gap_rad << " rad from "
              << e.plateau_jumps << " jumps, rebounds " << e.rebound_gap_rad << " rad from "
              << e.rebounds << (g.fell ? "; THE ROBOT FELL" : "") << '\n';
  }
  return g.fell || !std::isfinite(e.gap_rad) ? 1 : 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "balancer-lab: offline experiments on the balancing robot's models and controllers, and on "
      "servo loops with backlash"};
  app.require_subcommand(1);
  std::string config_path = balancer::data_file("config/paper-robot.yaml");
  std::string sim_config_path;  // "": simulation.yaml beside the robot's file
  const char* sim_config_help = "simulation YAML file (default: simulation.yaml beside --config)";

  auto* lqr = app.add_subcommand("lqr", "LQR design on the discretised linear model");
  lqr->add_option("--config", config_path, "robot YAML file")->check(CLI::ExistingFile);
  bool lqr_json = false;
  lqr->add_flag("--json", lqr_json, "print one JSON object");

  auto* compare = app.add_subcommand(
      "compare", "LQR, PID, switching, weighted switching and load-lqr on the nonlinear model");
  CompareArgs ca;
  compare->add_option("--config", config_path, "robot YAML file")->check(CLI::ExistingFile);
  compare->add_option("--sim-config", sim_config_path, sim_config_help)->check(CLI::ExistingFile);
  compare->add_option("--duration", ca.duration_s, "simulated seconds (default: the config's)")
      ->check(CLI::PositiveNumber);
  compare->add_option("--seed", ca.seed, "noise and disturbance seed (default: the config's)")
      ->check(CLI::NonNegativeNumber);
  compare
      ->add_option("--plant", ca.plant, "backlash model of the plant: none, hysteresis, sandwich")
      ->check(CLI::IsMember({"none", "hysteresis", "sandwich"}));
  compare
      ->add_option("--plant-config", ca.plant_config,
                   "simulate the plant's robot from these robot YAML files (a file, then overlays) "
                   "while the controllers and estimators are designed from --config")
      ->check(CLI::ExistingFile);
  compare->add_flag("--json", ca.json, "print one JSON object with a \"runs\" array");
  compare->add_option("--csv", ca.csv_dir, "write each run's time series to DIR/<controller>.csv");
  compare->add_option("--plot", ca.plot_dir, "write PNG figures to DIR");

  auto* results = app.add_subcommand("results", "the generated part of docs/results.md (Markdown)");
  results->add_option("--config", config_path, "robot YAML file")->check(CLI::ExistingFile);
  results->add_option("--sim-config", sim_config_path, sim_config_help)->check(CLI::ExistingFile);

  auto* sweep = app.add_subcommand(
      "sweep",
      "every controller over seeds and plant variants (gap, body, shaft): docs/results.md's "
      "sweep tables (Markdown)");
  SweepArgs sa;
  sweep->add_option("--config", config_path, "robot YAML file")->check(CLI::ExistingFile);
  sweep->add_option("--sim-config", sim_config_path, sim_config_help)->check(CLI::ExistingFile);
  sweep->add_option("--seeds", sa.seeds, "N or FIRST-LAST (default 1-20)");
  sweep->add_option("--duration", sa.duration_s, "simulated seconds per run (default 60)")
      ->check(CLI::PositiveNumber);
  std::string variant_help = "plant variants, comma-separated (default: all):";
  for (const auto& v : balancer::sweep_variants()) variant_help += " " + v.name;
  sweep->add_option("--variants", sa.variants, variant_help)->delimiter(',');
  sweep->add_option("--jobs", sa.jobs, "worker threads (default: one per core)")
      ->check(CLI::PositiveNumber);
  sweep->add_option("--csv", sa.csv,
                    "write every run's metrics to FILE ('-': to stdout, no Markdown)");
  sweep->add_option("--from-csv", sa.from_csv, "tabulate FILE (from --csv) instead of running")
      ->check(CLI::ExistingFile);
  sweep->add_option("--figures", sa.figures,
                    "also draw LQR beside load-lqr, shipped robot, first seed, to DIR/*.png");

  auto* identify = app.add_subcommand(
      "identify-gap",
      "the gap routine: balance with load-lqr, dither, identify the gear's gap 2*alpha");
  IdentifyGapArgs ia;
  identify->add_option("--config", config_path, "robot YAML file")->check(CLI::ExistingFile);
  identify->add_option("--sim-config", sim_config_path, sim_config_help)->check(CLI::ExistingFile);
  identify
      ->add_option("--plant", ia.plant, "backlash model of the plant: none, hysteresis, sandwich")
      ->check(CLI::IsMember({"none", "hysteresis", "sandwich"}));
  identify->add_option("--seed", ia.seed, "noise and disturbance seed (default: the config's)")
      ->check(CLI::NonNegativeNumber);
  identify
      ->add_option("--plant-config", ia.plant_config,
                   "simulate the plant's robot from these robot YAML files (a file, then overlays)")
      ->check(CLI::ExistingFile);
  identify->add_option("--dither-V", ia.dither.amplitude_V, "dither amplitude A (then 2A), V");
  identify->add_option("--dither-hz", ia.dither.frequency_hz, "dither frequency, Hz");
  identify->add_option("--duration", ia.dither.duration_s, "seconds of dither");
  identify->add_flag("--json", ia.json, "print one JSON object");
  auto* table = identify->add_option(
      "--table", ia.table_seeds,
      "over seeds N or FIRST-LAST and every sweep variant, the shipped dither: docs/results.md's "
      "gap table (Markdown)");
  identify->add_option("--jobs", ia.jobs, "worker threads for --table (default: one per core)")
      ->check(CLI::PositiveNumber)
      ->needs(table);
  for (const char* one_run :
       {"--plant", "--seed", "--plant-config", "--dither-V", "--dither-hz", "--duration", "--json"})
    table->excludes(identify->get_option(one_run));

  balancer::ReplayArgs ra;
  const CLI::App* replay = balancer::add_replay_command(app, ra);
  balancer::PlotArgs pa;
  const CLI::App* plot = balancer::add_plot_command(app, pa);
  const std::vector<CLI::App*> servo = balancer::add_servo_commands(app);
  auto* servo_results =
      app.add_subcommand("servo-results", "the generated part of docs/servo-results.md (Markdown)");
  std::string figures;
  servo_results->add_option("--figures", figures, "also write its PNG figures to DIR");

  try {
    app.parse(argc, argv);  // the servo verbs run here, from their callbacks
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const std::exception& e) {
    std::cerr << "balancer-lab: " << e.what() << '\n';
    return 2;
  }
  for (const CLI::App* v : servo) {
    if (v->parsed()) return 0;
  }
  try {
    if (*servo_results) {
      std::cout << balancer::servo_results_markdown(figures);
      return 0;
    }
    if (*replay) return balancer::run_replay(ra);
    if (*plot) return balancer::run_plot(pa);
    if (*lqr) return cmd_lqr(balancer::load_config(config_path), lqr_json);
    const SimulationSetup c = balancer::load_simulation({config_path}, sim_config_path);
    if (*results) {
      std::cout << balancer::results_markdown(c);
      return 0;
    }
    if (*sweep) return cmd_sweep(c, sa);
    if (*identify) return cmd_identify_gap(c, ia);
    return cmd_compare(c, ca);
  } catch (const std::exception& e) {
    std::cerr << "balancer-lab: " << e.what() << '\n';
    return 2;
  }
}
