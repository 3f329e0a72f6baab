#include "balancer/lab/servo_commands.hpp"

#include <nlohmann/json.hpp>

#include <cmath>
#include <iostream>
#include <memory>
#include <string>

#include "balancer/config/ball_screw_file.hpp"
#include "balancer/lab/data_file.hpp"
#include "balancer/lab/servo_report.hpp"
#include "balancer/servo/ball_screw_study.hpp"
#include "balancer/servo/frequency_analysis.hpp"
#include "balancer/servo/servo.hpp"

namespace balancer {
namespace {

using nlohmann::json;

struct PlantArgs {
  std::string num, den;
  double delay_s = 0.0;
  double period_s = 0.01;
  [[nodiscard]] TransferFunction plant() const {
    TransferFunction g{parse_coefficients(num, "--num"), parse_coefficients(den, "--den"), delay_s};
    g.validate();
    return g;
  }
};

void add_plant_options(CLI::App* c, PlantArgs& p) {
  c->add_option("--num", p.num, "numerator coefficients, descending powers of s: 1 or 1,2")
      ->required();
  c->add_option("--den", p.den, "denominator coefficients, descending powers of s: 1,4,6,4,1")
      ->required();
  c->add_option("--delay", p.delay_s, "input dead time T (s)")->check(CLI::NonNegativeNumber);
  c->add_option("--period", p.period_s, "sample period of the simulated loop (s)")
      ->check(CLI::PositiveNumber);
}

/// --pid KP,KI,KD, or "zn" for the plant's Ziegler-Nichols PID.
PidParams pid_option(const std::string& text, const TransferFunction& g, double period_s) {
  if (text == "zn") return pid_from(ziegler_nichols(ultimate_point(g)).pid, period_s);
  const std::vector<double> k = parse_coefficients(text, "--pid");
  if (k.size() != 3) throw std::invalid_argument("--pid: expected KP,KI,KD (or zn), got " + text);
  ZnGains z{k[0], k[1] != 0.0 ? k[0] / k[1] : 0.0, k[0] != 0.0 ? k[2] / k[0] : 0.0, k[1], k[2]};
  return pid_from(z, period_s);
}

json gains_json(const ZnGains& z, bool ti, bool td) {
  json j{{"kp", z.kp}};
  if (ti) {
    j["ti"] = z.ti_s;
    j["ki"] = z.ki;
  }
  if (td) {
    j["td"] = z.td_s;
    j["kd"] = z.kd;
  }
  return j;
}

json zn_json(const UltimatePoint& u) {
  const ZnRules r = ziegler_nichols(u);
  return {{"wu", u.wu_rad_s},
          {"ku", u.ku},
          {"tu", u.tu_s},
          {"rules",
           {{"p", gains_json(r.p, false, false)},
            {"pi", gains_json(r.pi, true, false)},
            {"pid", gains_json(r.pid, true, true)}}}};
}

json oscillation_json(const std::optional<Oscillation>& o) {
  if (!o) return "none";
  return {{"amplitude", o->amplitude}, {"period_s", o->period_s}};
}

json metrics_json(const StepMetrics& m);

json ball_screw_case_json(const BallScrewCase& c) {
  return {{"relay", {{"ku", c.relay.ku}, {"tu", c.relay.tu_s}, {"amplitude", c.relay.amplitude}}},
          {"pid", {{"kp", c.pid.kp}, {"ki", c.pid.ki}, {"kd", c.pid.kd}}},
          {"step", metrics_json(c.metrics)},
          {"hunting", oscillation_json(c.hunting)}};
}

json metrics_json(const StepMetrics& m) {
  const auto num = [](double x) { return std::isfinite(x) ? json(x) : json(nullptr); };
  return {{"rise_time_s", num(m.rise_time_s)},
          {"peak_time_s", num(m.peak_time_s)},
          {"overshoot_pct", num(m.overshoot_pct)},
          {"settling_time_s", num(m.settling_time_s)},
          {"iae", num(m.iae)},
          {"steady_state_error", num(m.steady_state_error)},
          {"peak_error_after_load_step", num(m.peak_error_after_load_step)},
          {"iae_after_load_step", num(m.iae_after_load_step)}};
}

void print(const json& j, bool as_json) {
  std::cout << (as_json ? j.dump() : j.dump(2)) << '\n';
}

}  // namespace

std::vector<CLI::App*> add_servo_commands(CLI::App& app) {
  std::vector<CLI::App*> verbs;
  {
    auto p = std::make_shared<PlantArgs>();
    auto json_out = std::make_shared<bool>(false);
    auto* c = app.add_subcommand(
        "zn", "ultimate point (phase crossover, solved) and the Ziegler-Nichols table of seed 001");
    add_plant_options(c, *p);
    c->add_flag("--json", *json_out, "one line of JSON");
    verbs.push_back(c);
    c->callback([p, json_out] { print(zn_json(ultimate_point(p->plant())), *json_out); });
  }
  {
    auto p = std::make_shared<PlantArgs>();
    auto r = std::make_shared<RelaySetup>();
    auto json_out = std::make_shared<bool>(false);
    auto* c = app.add_subcommand(
        "relay-tune",
        "the Astrom-Hagglund relay experiment on the simulated plant, beside the "
        "exact ultimate point");
    add_plant_options(c, *p);
    c->add_option("--backlash", r->backlash_deadband, "dead band at the plant input")
        ->check(CLI::NonNegativeNumber);
    c->add_option("--noise", r->noise_std, "measurement noise, standard deviation")
        ->check(CLI::NonNegativeNumber);
    c->add_option("--relay", r->relay, "relay amplitude h")->check(CLI::PositiveNumber);
    c->add_option("--hysteresis", r->hysteresis, "relay hysteresis e")
        ->check(CLI::NonNegativeNumber);
    c->add_option("--duration", r->duration_s, "experiment length (s)")->check(CLI::PositiveNumber);
    c->add_option("--seed", r->seed, "noise seed");
    c->add_flag("--json", *json_out, "one line of JSON");
    verbs.push_back(c);
    c->callback([p, r, json_out] {
      const TransferFunction g = p->plant();
      r->period_s = p->period_s;
      const RelayResult rr = relay_experiment(g, *r);
      json j{{"relay",
              {{"ku", rr.ku},
               {"tu", rr.tu_s},
               {"amplitude", rr.amplitude},
               {"peak_amplitude", rr.peak_amplitude}}},
             {"setup",
              {{"relay", r->relay},
               {"hysteresis", r->hysteresis},
               {"backlash", r->backlash_deadband},
               {"noise", r->noise_std},
               {"period_s", r->period_s},
               {"duration_s", r->duration_s}}}};
      try {
        const UltimatePoint u = ultimate_point(g);
        j["exact"] = {{"ku", u.ku}, {"tu", u.tu_s}};
        j["ku_error_pct"] = (rr.ku - u.ku) / u.ku * 100.0;
        j["tu_error_pct"] = (rr.tu_s - u.tu_s) / u.tu_s * 100.0;
      } catch (const std::invalid_argument& e) {
        j["exact"] = nullptr;
        j["exact_note"] = e.what();
      }
      print(j, *json_out);
    });
  }
  {
    auto d = std::make_shared<double>(0.0);
    auto a = std::make_shared<double>(0.0);
    auto json_out = std::make_shared<bool>(false);
    auto* c = app.add_subcommand("df", "describing function of backlash (seed 001, eq. 3)");
    c->add_option("--deadband", *d, "dead band d, the whole width of the gap")
        ->required()
        ->check(CLI::NonNegativeNumber);
    c->add_option("--amplitude", *a, "input amplitude a (>= d/2)")
        ->required()
        ->check(CLI::PositiveNumber);
    c->add_flag("--json", *json_out, "one line of JSON");
    verbs.push_back(c);
    c->callback([d, a, json_out] {
      const std::complex<double> n = backlash_describing_function(*d, *a);
      print({{"re", n.real()},
             {"im", n.imag()},
             {"gain", std::abs(n)},
             {"phase_deg", std::arg(n) * 180.0 / std::acos(-1.0)}},
            *json_out);
    });
  }
  {
    auto p = std::make_shared<PlantArgs>();
    auto pid = std::make_shared<std::string>();
    auto d = std::make_shared<double>(0.0);
    auto duration = std::make_shared<double>(400.0);
    auto json_out = std::make_shared<bool>(false);
    auto* c = app.add_subcommand(
        "limit-cycle", "harmonic balance G(jw)C(jw) = -1/N(a), beside a simulation of the loop");
    add_plant_options(c, *p);
    c->add_option("--pid", *pid, "KP,KI,KD or zn")->required();
    c->add_option("--deadband", *d, "backlash dead band d")->required()->check(CLI::PositiveNumber);
    c->add_option("--duration", *duration, "simulated time (s); measured on its second half")
        ->check(CLI::PositiveNumber);
    c->add_flag("--json", *json_out, "one line of JSON");
    verbs.push_back(c);
    c->callback([p, pid, d, duration, json_out] {
      const TransferFunction g = p->plant();
      const PidParams k = pid_option(*pid, g, p->period_s);
      json predicted = json::array();
      for (const LimitCycle& lc : predict_limit_cycles(g, k, *d)) {
        predicted.push_back({{"amplitude", lc.amplitude},
                             {"output_amplitude", lc.output_amplitude},
                             {"period_s", lc.period_s},
                             {"w_rad_s", lc.w_rad_s},
                             {"stable", lc.stable}});
      }
      json simulated = nullptr;
      if (const auto sim = simulate_limit_cycle(g, k, *d, *duration)) {
        simulated = {{"amplitude", sim->amplitude},
                     {"output_amplitude", sim->output_amplitude},
                     {"period_s", sim->period_s}};
      }
      print({{"pid", {{"kp", k.kp}, {"ki", k.ki}, {"kd", k.kd}, {"tf", k.derivative_filter_s}}},
             {"deadband", *d},
             {"predicted", predicted.empty() ? json("none") : predicted},
             {"simulated", simulated.is_null() ? json("none") : simulated}},
            *json_out);
    });
  }
  {
    auto p = std::make_shared<PlantArgs>();
    auto pid = std::make_shared<std::string>();
    auto s = std::make_shared<ServoSetup>();
    auto load = std::make_shared<std::string>();
    auto plot = std::make_shared<std::string>();
    auto json_out = std::make_shared<bool>(false);
    auto* c = app.add_subcommand("step", "setpoint step (and load step) of the PID loop");
    add_plant_options(c, *p);
    c->add_option("--pid", *pid, "KP,KI,KD or zn")->required();
    c->add_option("--backlash", s->backlash_deadband, "dead band at the plant input")
        ->check(CLI::NonNegativeNumber);
    c->add_option("--noise", s->noise_std, "measurement noise, standard deviation")
        ->check(CLI::NonNegativeNumber);
    c->add_option("--load-step", *load, "T:V, a load V added at the process input from time T");
    auto weights = std::make_shared<std::string>("1,1");
    c->add_option("--setpoint-weights", *weights,
                  "B,C: P on B r - y, D on C r - y (1,1: eq. 1, the error form; 0,0: eq. 4)");
    c->add_option("--duration", s->duration_s, "simulated time (s)")->check(CLI::PositiveNumber);
    c->add_option("--seed", s->seed, "noise seed");
    c->add_option("--plot", *plot, "PNG of the response with and without the backlash");
    c->add_flag("--json", *json_out, "one line of JSON");
    verbs.push_back(c);
    c->callback([p, pid, s, load, plot, json_out, weights] {
      const TransferFunction g = p->plant();
      s->pid = pid_option(*pid, g, p->period_s);
      const std::vector<double> bc = parse_coefficients(*weights, "--setpoint-weights");
      if (bc.size() != 2) throw std::invalid_argument("--setpoint-weights: expected B,C");
      s->pid.setpoint_weight_p = bc[0];
      s->pid.setpoint_weight_d = bc[1];
      if (!load->empty()) {
        const auto colon = load->find(':');
        std::vector<double> tv;
        if (colon != std::string::npos) {
          tv = parse_coefficients(load->substr(0, colon) + "," + load->substr(colon + 1),
                                  "--load-step");
        }
        if (tv.size() != 2 || tv[0] < 0.0 || tv[0] >= s->duration_s)
          throw std::invalid_argument("--load-step: expected T:V with 0 <= T < duration, got " +
                                      *load);
        s->load_time_s = tv[0];
        s->load = tv[1];
      }
      const ServoTrace tr = run_servo(g, *s);
      if (!plot->empty()) {
        ServoSetup clean = *s;
        clean.backlash_deadband = 0.0;
        plot_step_responses(*plot, "step response",
                            {{"backlash " + std::to_string(s->backlash_deadband), tr},
                             {"no backlash", run_servo(g, clean)}});
      }
      print(metrics_json(step_metrics(tr, *s)), *json_out);
    });
  }
  {
    auto p = std::make_shared<PlantArgs>();
    auto pid = std::make_shared<std::string>();
    auto d = std::make_shared<double>(0.05);
    auto out = std::make_shared<std::string>();
    auto* c = app.add_subcommand("nyquist", "PNG: the loop's Nyquist curve and -1/N of backlash");
    add_plant_options(c, *p);
    c->add_option("--pid", *pid, "KP,KI,KD or zn")->required();
    c->add_option("--deadband", *d, "backlash dead band d (marks the predicted cycles)")
        ->check(CLI::PositiveNumber);
    c->add_option("--plot", *out, "PNG file")->required();
    verbs.push_back(c);
    c->callback([p, pid, d, out] {
      const TransferFunction g = p->plant();
      plot_nyquist(*out, "Nyquist: G(s) = (" + p->num + ")/(" + p->den + ")", g,
                   pid_option(*pid, g, p->period_s), *d);
    });
  }
  {
    auto file = std::make_shared<std::string>(data_file("config/ball-screw.yaml"));
    auto backlash = std::make_shared<double>(-1.0);
    auto s = std::make_shared<BallScrewSetup>();
    auto plot = std::make_shared<std::string>();
    auto json_out = std::make_shared<bool>(false);
    auto* c = app.add_subcommand(
        "ball-screw", "the seed's table: relay-tuned Z-N PID, step with and without backlash");
    c->add_option("--config", *file, "ball-screw YAML file")->check(CLI::ExistingFile);
    c->add_option("--backlash", *backlash, "gap between nut and table (m; default: the file's)")
        ->check(CLI::NonNegativeNumber);
    c->add_option("--setpoint", s->setpoint_m, "table step (m)")->check(CLI::PositiveNumber);
    c->add_option("--relay", s->relay_V, "relay amplitude of the tuning experiment (V)")
        ->check(CLI::PositiveNumber);
    c->add_option("--duration", s->duration_s, "each step run (s)")->check(CLI::PositiveNumber);
    c->add_option("--plot", *plot, "PNG of the table's step responses");
    c->add_flag("--json", *json_out, "one line of JSON");
    verbs.push_back(c);
    c->callback([file, backlash, s, plot, json_out] {
      BallScrewParams p = load_ball_screw(*file);
      if (*backlash >= 0.0) p.backlash_m = *backlash;
      const BallScrewStudy st = ball_screw_study(p, *s);
      if (!plot->empty()) {
        plot_step_responses(*plot, "ball-screw table, relay-tuned Z-N PID",
                            {{"no backlash", st.rigid.trace},
                             {"backlash, retuned", st.backlash.trace},
                             {"backlash, PID of the rigid axis", st.worn_trace}});
      }
      print({{"backlash_m", p.backlash_m},
             {"setpoint_m", s->setpoint_m},
             {"rigid", ball_screw_case_json(st.rigid)},
             {"backlash", ball_screw_case_json(st.backlash)},
             {"backlash_with_rigid_pid",
              {{"step", metrics_json(st.worn_metrics)},
               {"hunting", oscillation_json(st.worn_hunting)}}}},
            *json_out);
    });
  }
  return verbs;
}

}  // namespace balancer
