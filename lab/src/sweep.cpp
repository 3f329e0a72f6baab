#include "balancer/lab/sweep.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <istream>
#include <limits>
#include <ostream>
#include <sstream>
#include <stdexcept>

#include "balancer/control/controllers.hpp"
#include "balancer/lab/closed_loop.hpp"
#include "balancer/lab/parallel.hpp"
#include "balancer/lab/report.hpp"

namespace balancer {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

SweepVariant scaled(std::string name, std::string title, std::string assumption, bool shaft_only,
                    double RobotParams::*field, double factor) {
  return {std::move(name), std::move(title), std::move(assumption), shaft_only,
          [field, factor](RobotParams& p) { p.*field *= factor; }};
}

const SweepVariant& find_variant(const std::string& name) {
  for (const auto& v : sweep_variants()) {
    if (v.name == name) return v;
  }
  std::string known;
  for (const auto& v : sweep_variants()) known += (known.empty() ? "" : ", ") + v.name;
  throw std::invalid_argument("unknown sweep variant '" + name + "' (known: " + known + ")");
}

std::string fmt(const char* f, double v) {
  if (!std::isfinite(v)) return "fell";
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

// The metrics the tables aggregate; a run that fell counts as +inf in every one (a fall is the
// worst outcome, whatever its partial statistics).
struct Metric {
  const char* key;  // the CSV's column
  const char* title;
  const char* format;
  double RunMetrics::*field;
};
constexpr Metric kMetrics[] = {
    {"tilt_p2p_rad", "tilt p2p (rad)", "%.4f", &RunMetrics::tilt_p2p_rad},
    {"tilt_rms_rad", "tilt rms (rad)", "%.4f", &RunMetrics::tilt_rms_rad},
    {"rate_rms_rad_s", "rate rms (rad/s)", "%.3f", &RunMetrics::rate_rms_rad_s},
    {"band_30_40hz_db", "30-40 Hz (dB)", "%.1f", &RunMetrics::band_30_40hz_db},
    {"control_rms_v", "V rms", "%.2f", &RunMetrics::control_rms_v},
    {"gear_contacts_per_s", "impacts/s", "%.1f", &RunMetrics::gear_contacts_per_s},
    {"contact_speed_median_rad_s", "v_imp (rad/s)", "%.1f",
     &RunMetrics::contact_speed_median_rad_s},
    {"wheel_p2p_rad", "wheel (rad)", "%.1f", &RunMetrics::wheel_p2p_rad},
};

double value(const RunMetrics& m, double RunMetrics::*field) {
  return m.fell ? kInf : m.*field;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  if (n == 0) return std::nan("");
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

double worst(const std::vector<double>& v) {
  return v.empty() ? std::nan("") : *std::max_element(v.begin(), v.end());
}

// The runs of one variant on one plant.
struct Cell {
  const SweepVariant* variant;
  BacklashModelKind plant;
  std::vector<const SweepRun*> runs;
};

std::vector<Cell> cells(const std::vector<SweepRun>& runs) {
  std::vector<Cell> out;
  for (const auto& v : sweep_variants()) {
    for (const auto plant : sweep_plants(v)) {
      Cell c{&v, plant, {}};
      for (const auto& r : runs) {
        if (r.variant == v.name && r.plant == plant) c.runs.push_back(&r);
      }
      if (!c.runs.empty()) out.push_back(std::move(c));
    }
  }
  return out;
}

std::size_t index_of(const SweepRun& r, const std::string& controller) {
  for (std::size_t i = 0; i < r.metrics.size(); ++i) {
    if (r.metrics[i].controller == controller) return i;
  }
  throw std::invalid_argument("sweep run (" + r.variant + ", seed " + std::to_string(r.seed) +
                              ") has no controller " + controller);
}

std::vector<double> column(const Cell& c, const std::string& controller,
                           double RunMetrics::*field) {
  std::vector<double> v;
  for (const auto* r : c.runs) v.push_back(value(r->metrics[index_of(*r, controller)], field));
  return v;
}

int falls(const Cell& c, const std::string& controller) {
  int n = 0;
  for (const auto* r : c.runs) n += r->metrics[index_of(*r, controller)].fell ? 1 : 0;
  return n;
}

std::string plant_title(BacklashModelKind k) {
  return k == BacklashModelKind::kNone ? "rigid gear" : to_string(k);
}

std::string row_title(const Cell& c) {
  return c.variant->title + " | " + plant_title(c.plant);
}

std::vector<std::string> controller_names() {
  std::vector<std::string> out;
  for (const auto k : kAllControllers) out.emplace_back(to_string(k));
  return out;
}

void every_controller_table(std::ostringstream& md, const Cell& c) {
  md << "| controller | falls |";
  for (const auto& m : kMetrics) md << ' ' << m.title << " |";
  md << "\n|---|---|";
  for (std::size_t i = 0; i < std::size(kMetrics); ++i) md << "---|";
  md << '\n';
  for (const auto& name : controller_names()) {
    md << "| " << name << " | " << falls(c, name) << " |";
    for (const auto& m : kMetrics) {
      const auto v = column(c, name, m.field);
      md << ' ' << fmt(m.format, median(v)) << " / " << fmt(m.format, worst(v)) << " |";
    }
    md << '\n';
  }
  md << '\n';
}

// The header of a table with one row per variant and plant and one column per controller.
std::vector<std::string> per_controller_header(std::ostringstream& md) {
  md << "| plant's robot | plant |";
  const auto names = controller_names();
  for (const auto& n : names) md << ' ' << n << " |";
  md << "\n|---|---|";
  for (std::size_t i = 0; i < names.size(); ++i) md << "---|";
  md << '\n';
  return names;
}

void sensitivity_table(std::ostringstream& md, const std::vector<Cell>& all, const Metric& m) {
  md << "#### " << m.title << ": median (worst)\n\n";
  const auto names = per_controller_header(md);
  for (const auto& c : all) {
    md << "| " << row_title(c) << " |";
    for (const auto& n : names) {
      const auto v = column(c, n, m.field);
      md << ' ' << fmt(m.format, median(v)) << " (" << fmt(m.format, worst(v)) << ") |";
    }
    md << '\n';
  }
  md << '\n';
}

void falls_table(std::ostringstream& md, const std::vector<Cell>& all) {
  md << "#### Falls (runs of " << all.front().runs.size() << ")\n\n";
  const auto names = per_controller_header(md);
  for (const auto& c : all) {
    md << "| " << row_title(c) << " |";
    for (const auto& n : names) {
      const int f = falls(c, n);
      md << ' ' << (f ? "**" + std::to_string(f) + "**" : "0") << " |";
    }
    md << '\n';
  }
  md << '\n';
}

// Issue 12's goal for load-lqr against the LQR of the same run, one row per variant and plant.
struct Goal {
  const char* title;
  const char* format;
  bool (*met)(double);
};

int goal_table(std::ostringstream& md, const std::vector<Cell>& all, int& rows) {
  const Goal goals[] = {
      {"load-lqr falls (goal 0)", "%.0f", [](double v) { return v == 0.0; }},
      {"tilt p2p ratio, median (<= 1.0)", "%.2f", [](double v) { return v <= 1.0; }},
      {"tilt p2p ratio, worst (<= 1.1)", "%.2f", [](double v) { return v <= 1.1; }},
      {"30-40 Hz, dB lower, median (>= 10)", "%.1f", [](double v) { return v >= 10.0; }},
      {"V rms ratio, median (<= 0.5)", "%.2f", [](double v) { return v <= 0.5; }},
      {"impacts/s ratio, median (< 1)", "%.2f", [](double v) { return v < 1.0; }},
      {"v_imp ratio, median (< 1)", "%.2f", [](double v) { return v < 1.0; }},
  };
  md << "| plant's robot | plant |";
  for (const auto& g : goals) md << ' ' << g.title << " |";
  md << "\n|---|---|";
  for (std::size_t i = 0; i < std::size(goals); ++i) md << "---|";
  md << '\n';
  int rows_met = 0;
  for (const auto& c : all) {
    if (c.plant == BacklashModelKind::kNone) continue;
    // A run that fell is infinite in every metric (value()): load-lqr's fall is a miss whatever
    // the LQR did, the LQR's alone counts for load-lqr.
    auto ratio = [&](double RunMetrics::*f) {
      const auto a = column(c, "load-lqr", f);
      const auto b = column(c, "lqr", f);
      std::vector<double> r;
      for (std::size_t i = 0; i < a.size(); ++i)
        r.push_back(std::isinf(a[i]) ? kInf : std::isinf(b[i]) ? 0.0 : a[i] / b[i]);
      return r;
    };
    std::vector<double> band_lower;
    const auto a = column(c, "load-lqr", &RunMetrics::band_30_40hz_db);
    const auto b = column(c, "lqr", &RunMetrics::band_30_40hz_db);
    for (std::size_t i = 0; i < a.size(); ++i)
      band_lower.push_back(std::isinf(a[i]) ? -kInf : std::isinf(b[i]) ? kInf : b[i] - a[i]);
    const auto p2p = ratio(&RunMetrics::tilt_p2p_rad);
    const double values[] = {static_cast<double>(falls(c, "load-lqr")),
                             median(p2p),
                             worst(p2p),
                             median(band_lower),
                             median(ratio(&RunMetrics::control_rms_v)),
                             median(ratio(&RunMetrics::gear_contacts_per_s)),
                             median(ratio(&RunMetrics::contact_speed_median_rad_s))};
    md << "| " << row_title(c) << " |";
    bool all_met = true;
    for (std::size_t i = 0; i < std::size(goals); ++i) {
      const bool met = !std::isnan(values[i]) && goals[i].met(values[i]);
      all_met = all_met && met;
      char b2[64];
      std::snprintf(b2, sizeof b2, goals[i].format, values[i]);
      md << ' ' << (met ? std::string(b2) : "**" + std::string(b2) + " no**") << " |";
    }
    md << '\n';
    rows_met += all_met ? 1 : 0;
    ++rows;
  }
  md << '\n';
  return rows_met;
}

// How far each assumption moves each controller's medians: min - max over the shipped robot and
// the group's variants.
void assumption_table(std::ostringstream& md, const std::vector<Cell>& all) {
  const Metric* shown[] = {&kMetrics[0], &kMetrics[3], &kMetrics[4], &kMetrics[5]};
  const auto names = controller_names();
  md << "| assumption | plant | metric |";
  for (const auto& n : names) md << ' ' << n << " |";
  md << "\n|---|---|---|";
  for (std::size_t i = 0; i < names.size(); ++i) md << "---|";
  md << '\n';
  std::vector<std::string> groups;
  for (const auto& v : sweep_variants()) {
    if (!v.assumption.empty() &&
        std::find(groups.begin(), groups.end(), v.assumption) == groups.end())
      groups.push_back(v.assumption);
  }
  for (const auto plant : {BacklashModelKind::kSandwich, BacklashModelKind::kHysteresis}) {
    for (const auto& g : groups) {
      std::vector<const Cell*> in;
      for (const auto& c : all) {
        if (c.plant == plant && (c.variant->assumption == g || c.variant->assumption.empty()))
          in.push_back(&c);
      }
      if (in.size() < 2) continue;  // the shaft's variants have no hysteresis rows
      for (const Metric* m : shown) {
        md << "| " << g << " | " << plant_title(plant) << " | " << m->title << " |";
        for (const auto& n : names) {
          double lo = kInf, hi = -kInf;
          for (const Cell* c : in) {
            const double v = median(column(*c, n, m->field));
            lo = std::min(lo, v);
            hi = std::max(hi, v);
          }
          md << ' ' << fmt(m->format, lo) << " - " << fmt(m->format, hi) << " |";
        }
        md << '\n';
      }
    }
  }
  md << '\n';
}

std::vector<std::string> split(const std::string& line, char sep) {
  std::vector<std::string> out;
  std::string field;
  std::istringstream in(line);
  while (std::getline(in, field, sep)) out.push_back(field);
  if (!line.empty() && line.back() == sep) out.emplace_back();
  return out;
}

}  // namespace

const std::vector<SweepVariant>& sweep_variants() {
  static const std::vector<SweepVariant> variants = [] {
    using P = RobotParams;
    std::vector<SweepVariant> v;
    v.push_back({"shipped", "shipped", "", false, [](RobotParams&) {}});
    v.push_back(scaled("gap-x0.5", "gap x0.5", "gap", false, &P::backlash_gap_motor_rad, 0.5));
    v.push_back(scaled("gap-x2", "gap x2", "gap", false, &P::backlash_gap_motor_rad, 2.0));
    v.push_back(scaled("mass+20%", "body mass +20 %", "body mass", false, &P::body_mass_kg, 1.2));
    v.push_back(scaled("mass-20%", "body mass -20 %", "body mass", false, &P::body_mass_kg, 0.8));
    v.push_back(scaled("inertia+20%", "pitch inertia +20 %", "pitch inertia", false,
                       &P::body_inertia_kgm2, 1.2));
    v.push_back(scaled("inertia-20%", "pitch inertia -20 %", "pitch inertia", false,
                       &P::body_inertia_kgm2, 0.8));
    for (const double f : {0.5, 2.0, 4.0}) {
      std::ostringstream n;
      n << f;
      v.push_back(scaled("damping-x" + n.str(), "shaft damping x" + n.str(), "shaft damping", true,
                         &P::shaft_damping_Nm_s_per_rad, f));
    }
    for (const int hz : {30, 40}) {
      const double f = (hz / 35.0) * (hz / 35.0);
      char t[64];
      std::snprintf(t, sizeof t, "shaft at %d Hz (stiffness x%.2f)", hz, f);
      v.push_back(scaled("shaft-" + std::to_string(hz) + "Hz", t, "shaft stiffness", true,
                         &P::shaft_stiffness_Nm_per_rad, f));
    }
    return v;
  }();
  return variants;
}

std::vector<BacklashModelKind> sweep_plants(const SweepVariant& v) {
  if (v.shaft_only) return {BacklashModelKind::kSandwich};
  if (v.name == "shipped")
    return {BacklashModelKind::kSandwich, BacklashModelKind::kHysteresis, BacklashModelKind::kNone};
  return {BacklashModelKind::kSandwich, BacklashModelKind::kHysteresis};
}

std::vector<SweepRun> run_sweep(const SimulationSetup& c, const SweepOptions& o,
                                std::ostream* progress) {
  if (o.first_seed > o.last_seed) throw std::invalid_argument("sweep: first seed > last seed");
  std::vector<const SweepVariant*> variants;
  if (o.variants.empty()) {
    for (const auto& v : sweep_variants()) variants.push_back(&v);
  } else {
    for (const auto& n : o.variants) variants.push_back(&find_variant(n));
  }
  std::vector<SweepRun> runs;
  std::vector<RunOptions> options;
  for (const auto* v : variants) {
    for (const auto plant : sweep_plants(*v)) {
      for (auto seed = o.first_seed; seed <= o.last_seed; ++seed) {
        RunOptions r = default_run_options(c);
        r.duration_s = o.duration_s;
        r.plant = plant;
        r.seed = seed;
        RobotParams robot = c.robot;
        v->apply(robot);
        r.plant_robot = robot;
        options.push_back(r);
        runs.push_back({v->name, plant, seed, {}});
      }
    }
  }
  parallel_for(
      runs.size(), o.jobs,
      [&](std::size_t i) { runs[i].metrics = compare_controllers(c, options[i]).metrics; },
      progress, "sweep runs");
  return runs;
}

void write_sweep_csv(std::ostream& out, const std::vector<SweepRun>& runs) {
  out << "variant,plant,seed,controller,fell";
  for (const auto& m : kMetrics) out << ',' << m.key;
  out << '\n';
  char b[64];
  for (const auto& r : runs) {
    for (const auto& m : r.metrics) {
      out << r.variant << ',' << to_string(r.plant) << ',' << r.seed << ',' << m.controller << ','
          << (m.fell ? 1 : 0);
      for (const auto& k : kMetrics) {
        std::snprintf(b, sizeof b, "%.17g", m.*k.field);
        out << ',' << b;
      }
      out << '\n';
    }
  }
}

std::vector<SweepRun> read_sweep_csv(std::istream& in) {
  std::vector<SweepRun> runs;
  std::string line;
  std::getline(in, line);
  const std::size_t columns = 5 + std::size(kMetrics);
  if (split(line, ',').size() != columns)
    throw std::invalid_argument("sweep CSV: line 1 is not the header write_sweep_csv writes");
  for (int n = 2; std::getline(in, line); ++n) {
    const auto f = split(line, ',');
    auto bad = [&](const std::string& what) {
      return std::invalid_argument("sweep CSV: line " + std::to_string(n) + ": " + what);
    };
    if (f.size() != columns) throw bad("expected " + std::to_string(columns) + " fields");
    (void)find_variant(f[0]);
    RunMetrics m;
    m.controller = f[3];
    m.fell = f[4] == "1";
    try {
      for (std::size_t k = 0; k < std::size(kMetrics); ++k) {
        std::size_t used = 0;
        m.*kMetrics[k].field = std::stod(f[5 + k], &used);
        if (used != f[5 + k].size()) throw std::invalid_argument(f[5 + k]);
      }
      const auto plant = parse_backlash_model(f[1]);
      const auto seed = std::stoull(f[2]);
      if (runs.empty() || runs.back().variant != f[0] || runs.back().plant != plant ||
          runs.back().seed != seed)
        runs.push_back({f[0], plant, seed, {}});
    } catch (const std::exception& e) {
      throw bad(std::string("not a number or a plant: ") + e.what());
    }
    runs.back().metrics.push_back(m);
  }
  return runs;
}

std::string sweep_markdown(const SimulationSetup& c, const std::vector<SweepRun>& runs) {
  if (runs.empty()) throw std::invalid_argument("sweep: no runs");
  std::ostringstream md;
  const auto all = cells(runs);
  std::uint64_t lo = runs.front().seed, hi = lo;
  for (const auto& r : runs) {
    lo = std::min(lo, r.seed);
    hi = std::max(hi, r.seed);
  }
  md << "Seeds " << lo << "-" << hi << " (" << all.front().runs.size()
     << " runs per row), every controller designed on `config/"
     << std::filesystem::path(c.source).filename().string()
     << "`'s robot; the plant's robot moved as the row says. Cells are the median / worst over "
        "the seeds (worst: the largest value); a run that fell counts as the worst in every "
        "metric (\"fell\"). v_imp: the median, over the periods with a gear contact, of each "
        "period's fastest closing speed, motor side; wheel: the true wheel's max - min.\n\n";
  for (const auto& cell : all) {
    if (cell.variant->name != "shipped") continue;
    md << "### Every controller, shipped robot, " << plant_title(cell.plant)
       << (cell.plant == BacklashModelKind::kNone ? " (no backlash)\n\n" : " plant\n\n");
    every_controller_table(md, cell);
  }
  md << "### Each metric against each assumption, every controller\n\n";
  falls_table(md, all);
  for (const std::size_t k : {0U, 3U, 4U, 5U, 6U}) sensitivity_table(md, all, kMetrics[k]);

  md << "### The goal of issue 12: load-lqr against the LQR of the same run\n\n"
     << "Ratios are load-lqr's value over the LQR's in the same run (seed, pushes, plant), then "
        "the median or the worst over the seeds; \"dB lower\" is the LQR's 30-40 Hz peak minus "
        "load-lqr's, per run. A run where the LQR fell and load-lqr stood gives a ratio of 0 and "
        "an infinite dB lower; one where load-lqr fell, the opposite.\n\n";
  int rows = 0;
  const int met = goal_table(md, all, rows);
  md << "Every goal met in " << met << " of " << rows << " rows.\n\n";

  md << "### How far each assumption moves each metric\n\n"
     << "The range (min - max) of the medians over the shipped robot and the assumption's "
        "variants.\n\n";
  assumption_table(md, all);
  return md.str();
}

std::vector<std::filesystem::path> plot_load_lqr_beside_lqr(const SimulationSetup& c,
                                                            const std::filesystem::path& dir,
                                                            std::uint64_t seed, double duration_s) {
  std::filesystem::create_directories(dir);
  std::vector<std::filesystem::path> pngs;
  for (const auto plant : {BacklashModelKind::kSandwich, BacklashModelKind::kHysteresis}) {
    RunOptions o = default_run_options(c);
    o.plant = plant;
    o.seed = seed;
    o.duration_s = duration_s;
    std::vector<std::string> names;
    std::vector<RunResult> runs;
    for (const auto kind : {ControllerKind::kLqr, ControllerKind::kLoadLqr}) {
      auto controller = make_controller(kind, c.robot, c.control);
      names.emplace_back(to_string(kind));
      runs.push_back(run_closed_loop(c, *controller, o));
    }
    std::ostringstream title;
    title << to_string(plant) << " plant, seed " << seed << ", " << duration_s << " s";
    pngs.push_back(dir / (std::string("load-lqr-vs-lqr-") + to_string(plant) + ".png"));
    plot_beside(pngs.back(), title.str(), names, runs, c.simulation.steady_start_s,
                1.0 / c.control.period_s, 0.5 * duration_s);
  }
  return pngs;
}

}  // namespace balancer
