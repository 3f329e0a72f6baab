#include "balancer/lab/plot_command.hpp"

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>
#include <stdexcept>

#include "balancer/lab/replay.hpp"
#include "balancer/lab/report.hpp"
#include "balancer/rt/recording/mcap_reader.hpp"

namespace balancer {
namespace {

struct Table {
  std::vector<std::string> names;
  std::map<std::string, std::vector<double>> columns;
};

Table read_table(const std::string& file) {
  std::ifstream in(file);
  if (!in) throw std::runtime_error(file + ": cannot read it");
  Table t;
  std::string line;
  if (!std::getline(in, line)) throw std::runtime_error(file + ": empty");
  std::stringstream header(line);
  for (std::string n; std::getline(header, n, ',');) t.names.push_back(n);
  for (int row = 2; std::getline(in, line); ++row) {
    std::stringstream cells(line);
    std::size_t i = 0;
    for (std::string v; i < t.names.size() && std::getline(cells, v, ','); ++i) {
      char* end = nullptr;
      const double x = std::strtod(v.c_str(), &end);
      t.columns[t.names[i]].push_back(end != v.c_str() ? x : 0.0);  // a text cell (law): 0
    }
    if (i != t.names.size())
      throw std::runtime_error(file + ":" + std::to_string(row) + ": " + std::to_string(i) +
                               " cells, the header has " + std::to_string(t.names.size()));
  }
  return t;
}

const std::vector<double>& column(const Table& t, const std::string& name,
                                  const std::string& file) {
  const auto c = t.columns.find(name);
  if (c == t.columns.end()) throw std::runtime_error(file + ": no column " + name);
  return c->second;
}

// balancer-echo state --csv or an MCAP log's /balancer/state (stamp_ns, the estimate), or compare
// --csv (t_s, the model's truth).
RunResult trace_of_table(const Table& t, const std::string& file) {
  const bool echo = !t.names.empty() && t.names.front() == "stamp_ns";
  const bool lab = !t.names.empty() && t.names.front() == "t_s";
  if (!echo && !lab)
    throw std::runtime_error(file +
                             ": neither balancer-echo's state CSV (stamp_ns, ...) nor compare's "
                             "(t_s, ...)");
  const std::vector<double>& time = column(t, echo ? "stamp_ns" : "t_s", file);
  const std::vector<double>& tilt = column(t, "tilt_rad", file);
  const std::vector<double>& rate = column(t, "tilt_rate_rad_s", file);
  const std::vector<double>& wheel = column(t, "wheel_rad", file);
  const std::vector<double>& volts = column(t, echo ? "voltage_cmd_v" : "voltage_applied_V", file);
  RunResult r;
  for (std::size_t i = 0; i < time.size(); ++i) {
    TraceSample s;
    s.t_s = echo ? (time[i] - time.front()) * 1e-9 : time[i];
    s.tilt_rad = tilt[i];
    s.tilt_rate_rad_s = rate[i];
    s.wheel_rad = wheel[i];
    s.voltage_applied_V = s.voltage_cmd_V = volts[i];
    r.trace.push_back(s);
  }
  r.simulated_s = r.trace.empty() ? 0.0 : r.trace.back().t_s;
  return r;
}

// balancer-echo --mcap or balancerd --record-mcap: the state topic, decoded by its own schema.
Table table_of_mcap(const std::string& file) {
  mcap::McapTopic state = mcap::read_mcap_topic(file, "/balancer/state");
  if (!state.complete) {
    std::cerr << "balancer-lab: " << file << ": cut short (no footer): " << state.messages
              << " states, read to its last whole record\n";
  }
  Table t;
  for (const std::string& f : state.fields)
    if (state.columns.count(f) != 0) t.names.push_back(f);
  t.columns = std::move(state.columns);
  return t;
}

double sample_rate_hz(const RunResult& r, const std::string& file) {
  if (r.trace.size() < 2 || !(r.trace.back().t_s > r.trace.front().t_s))
    throw std::runtime_error(file + ": fewer than two samples in time order");
  return static_cast<double>(r.trace.size() - 1) / (r.trace.back().t_s - r.trace.front().t_s);
}

}  // namespace

CLI::App* add_plot_command(CLI::App& app, PlotArgs& a) {
  auto* c = app.add_subcommand(
      "plot",
      "the lab's figures (tilt, tilt rate, their FFTs) of recordings: balancerd --record FILE "
      "(replayed: the estimate), an MCAP log (balancer-echo --mcap, balancerd --record-mcap: "
      "its state), balancer-echo state --csv, or compare --csv");
  c->add_option("FILE", a.files, "recordings, each a PNG; an overlay of all")->required();
  c->add_option("--out", a.out_dir, "folder for the PNGs (default out/plot)");
  c->add_option("--controller", a.controller,
                "with a balancerd recording: also what this controller would have commanded")
      ->check(CLI::IsMember(controller_names()));
  return c;
}

int run_plot(const PlotArgs& a) {
  const bool any_recording = std::any_of(a.files.begin(), a.files.end(), [](const std::string& f) {
    return !f.ends_with(".csv") && !f.ends_with(".mcap");
  });
  if (!a.controller.empty() && !any_recording)
    throw std::runtime_error(
        "--controller needs a balancerd recording among the files (a CSV or an MCAP log "
        "holds no measurements to replay)");
  std::vector<std::string> names;
  std::vector<RunResult> runs;
  std::vector<std::string> command_names;  // a recording's controller beside another's, open loop
  std::vector<RunResult> commands;
  double fs = 0.0;
  for (const std::string& file : a.files) {
    const std::string stem = std::filesystem::path(file).stem().string();
    if (file.ends_with(".csv")) {
      runs.push_back(trace_of_table(read_table(file), file));
      names.push_back(stem);
    } else if (file.ends_with(".mcap")) {
      runs.push_back(trace_of_table(table_of_mcap(file), file));
      names.push_back(stem);
    } else {
      const Recording rec = read_recording(file);
      runs.push_back(replay(rec, {}).trace);
      names.push_back(stem + "-" + rec.header.controller);
      if (!a.controller.empty()) {
        ReplayOptions o;
        o.controller = parse_controller(a.controller);
        command_names.insert(command_names.end(),
                             {names.back(), stem + "-" + a.controller + "-open-loop"});
        commands.insert(commands.end(), {runs.back(), replay(rec, o).trace});
      }
    }
    const double rate = sample_rate_hz(runs.back(), file);
    fs = fs == 0.0 ? rate : std::min(fs, rate);
  }
  const std::filesystem::path dir(a.out_dir);
  // Two inputs of the same name (a/frames.log, b/frames.log) get figures of their own.
  for (std::size_t i = 0; i < names.size(); ++i) {
    int copies = 0;
    for (std::size_t k = 0; k < i; ++k) copies += names[k] == names[i] ? 1 : 0;
    if (copies > 0) names[i] += "-" + std::to_string(copies + 1);
  }
  plot_runs(dir, names, runs, 1.0, fs);
  for (const std::string& n : names) std::cout << (dir / (n + ".png")).string() << '\n';
  std::cout << (dir / "overlay.png").string() << '\n';
  if (!commands.empty()) {
    // Open loop the estimate is the recorded one: what differs is the command.
    const double zoom_from_s = std::max(1.0, commands.front().simulated_s / 2.0);
    plot_beside(dir / "commands.png",
                "recorded controller beside " + a.controller + ", from the same measurements",
                command_names, commands, 1.0, fs, zoom_from_s);
    std::cout << (dir / "commands.png").string() << '\n';
  }
  return 0;
}

}  // namespace balancer
