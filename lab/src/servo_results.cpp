#include "balancer/lab/servo_results.hpp"

#include <cmath>
#include <iomanip>
#include <sstream>

#include "balancer/config/ball_screw_file.hpp"
#include "balancer/lab/data_file.hpp"
#include "balancer/lab/servo_report.hpp"
#include "balancer/servo/ball_screw_study.hpp"
#include "balancer/servo/frequency_analysis.hpp"
#include "balancer/servo/servo.hpp"

namespace balancer {
namespace {

const TransferFunction kP1{{1.0}, {0.8, 1.0, 0.0}, 0.2};            // e^{-0.2 s} / (s (1 + 0.8 s))
const TransferFunction kP2{{1.0}, {1.0, 4.0, 6.0, 4.0, 1.0}, 0.0};  // 1 / (1 + s)^4
constexpr double kPeriod = 0.01;
constexpr double kNoise = 0.01;  // the seed adds "noise" without a level: 1 % of the setpoint

std::string f(double x, int digits = 3) {
  if (!std::isfinite(x)) return "-";
  std::ostringstream o;
  o << std::fixed << std::setprecision(digits) << x;
  return o.str();
}

std::string pct(double x) {
  std::ostringstream o;
  o << std::showpos << std::fixed << std::setprecision(0) << x << " %";
  return o.str();
}

PidParams zn_pid(const TransferFunction& g) {
  return pid_from(ziegler_nichols(ultimate_point(g)).pid, kPeriod);
}

void ultimate_section(std::ostringstream& md) {
  const UltimatePoint u2 = ultimate_point(kP2);
  const ZnGains z2 = ziegler_nichols(u2).pid;
  const UltimatePoint u1 = ultimate_point(kP1);
  const ZnGains z1 = ziegler_nichols(u1).pid;
  md << "### Ultimate point and Ziegler-Nichols PID\n\n"
     << "`balancer-lab zn` (phase crossover solved by bisection on the unwrapped phase):\n\n"
     << "| plant | source | wu (rad/s) | Ku | Tu (s) | Kp | Ki | Kd |\n"
     << "| --- | --- | --- | --- | --- | --- | --- | --- |\n"
     << "| 1/(1+s)^4 | seed (read off a Nyquist plot) | 1.01 | 4.115 | 6.217 | 2.469 | 0.794 | "
        "1.918 |\n"
     << "| 1/(1+s)^4 | balancer | " << f(u2.wu_rad_s, 4) << " | " << f(u2.ku, 4) << " | "
     << f(u2.tu_s, 4) << " | " << f(z2.kp) << " | " << f(z2.ki) << " | " << f(z2.kd) << " |\n"
     << "| e^-0.2s/(s(1+0.8s)) | balancer | " << f(u1.wu_rad_s, 4) << " | " << f(u1.ku, 4) << " | "
     << f(u1.tu_s, 4) << " | " << f(z1.kp) << " | " << f(z1.ki) << " | " << f(z1.kd) << " |\n\n";
}

void relay_section(std::ostringstream& md) {
  const UltimatePoint u = ultimate_point(kP2);
  md << "### Relay experiment (Astrom-Hagglund) on 1/(1+s)^4\n\n"
     << "`balancer-lab relay-tune`, relay h = 1, 200 s, Ku = 4h/(pi a) and Tu from the first "
        "harmonic of the measured output; exact Ku = "
     << f(u.ku) << ", Tu = " << f(u.tu_s) << " s.\n\n"
     << "| backlash d | noise sd | hysteresis | Ku | Tu (s) | Ku error | Tu error |\n"
     << "| --- | --- | --- | --- | --- | --- | --- |\n";
  struct Case {
    double d, noise, eps;
  };
  for (const Case c : {Case{0, 0, 0}, Case{0.05, 0, 0}, Case{0.1, 0, 0}, Case{0.2, 0, 0},
                       Case{0, kNoise, 0.03}, Case{0.1, kNoise, 0.03}}) {
    RelaySetup r;
    r.backlash_deadband = c.d;
    r.noise_std = c.noise;
    r.hysteresis = c.eps;
    r.period_s = kPeriod;
    const RelayResult rr = relay_experiment(kP2, r);
    md << "| " << f(c.d, 2) << " | " << f(c.noise, 2) << " | " << f(c.eps, 2) << " | " << f(rr.ku)
       << " | " << f(rr.tu_s) << " | " << pct((rr.ku - u.ku) / u.ku * 100.0) << " | "
       << pct((rr.tu_s - u.tu_s) / u.tu_s * 100.0) << " |\n";
  }
  md << "\nThe relay's swing reaches the process reduced by d/2 on each side, so a shrinks and Ku "
        "is overestimated by about h/(h - d/2); the period is unchanged. Noise needs the "
        "hysteresis (here 3 sd), which delays each switch: Tu grows and Ku falls.\n\n";
}

void step_section(std::ostringstream& md, const std::filesystem::path& figures) {
  md << "### Step response of 1/(1+s)^4 under its Z-N PID\n\n"
     << "`balancer-lab step --pid zn`, Tf = Td/10, sample period 10 ms, 60 s. Rise 10-90 %, "
        "settling to 2 %.\n\n"
     << "| case | rise (s) | peak time (s) | overshoot | settling (s) | IAE | steady-state "
        "error |\n"
     << "| --- | --- | --- | --- | --- | --- | --- |\n";
  ServoSetup s;
  s.pid = zn_pid(kP2);
  std::vector<LabelledTrace> traces;
  struct Case {
    const char* name;
    double d, noise, weight;
  };
  for (const Case c : {Case{"no backlash", 0.0, 0.0, 1.0}, Case{"5 % backlash", 0.05, 0.0, 1.0},
                       Case{"5 % backlash + noise", 0.05, kNoise, 1.0},
                       Case{"eq. 4 (P, D on y), no backlash", 0.0, 0.0, 0.0},
                       Case{"eq. 4, 5 % backlash + noise", 0.05, kNoise, 0.0}}) {
    s.backlash_deadband = c.d;
    s.noise_std = c.noise;
    s.pid.setpoint_weight_p = s.pid.setpoint_weight_d = c.weight;
    const ServoTrace tr = run_servo(kP2, s);
    const StepMetrics m = step_metrics(tr, s);
    md << "| " << c.name << " | " << f(m.rise_time_s, 2) << " | " << f(m.peak_time_s, 2) << " | "
       << f(m.overshoot_pct, 1) << " % | " << f(m.settling_time_s, 2) << " | " << f(m.iae) << " | "
       << f(m.steady_state_error, 4) << " |\n";
    traces.push_back({c.name, tr});
  }
  md << "\nZ-N's quarter-decay tuning overshoots by almost 40 % with or without the backlash. The "
        "5 % backlash leaves the controller output inside the gap near the end, where only the "
        "integrator moves it: the last 2 % take longer. The noise dithers the backlash and "
        "removes most of that. The seed's eq. 4 structure (proportional and derivative action on "
        "the measurement, set-point weights 0) takes the kick out of a setpoint step: far less "
        "overshoot for a slower rise, the same loop otherwise.\n\n";
  if (!figures.empty()) plot_step_responses(figures / "step-p2.png", "1/(1+s)^4, Z-N PID", traces);
}

void limit_cycle_section(std::ostringstream& md) {
  md << "### Limit cycles: describing function against simulation\n\n"
     << "`balancer-lab limit-cycle --pid zn` (400 s simulated, measured on the second half). "
        "Amplitudes: of the controller output u (the backlash's input) and of the process "
        "output y.\n\n"
     << "| plant | d | predicted period (s) | simulated | predicted u amp. | simulated | "
        "predicted y amp. | simulated |\n"
     << "| --- | --- | --- | --- | --- | --- | --- | --- |\n";
  for (const auto& [name, g] :
       {std::pair{"e^-0.2s/(s(1+0.8s))", kP1}, std::pair{"1/(1+s)^4", kP2}}) {
    const PidParams pid = zn_pid(g);
    for (const double d : {0.05, 0.1, 0.2}) {
      const auto predicted = predict_limit_cycles(g, pid, d);
      const auto sim = simulate_limit_cycle(g, pid, d, 400.0);
      md << "| " << name << " | " << f(d, 2) << " | "
         << (predicted.empty() ? "none" : f(predicted[0].period_s)) << " | "
         << (sim ? f(sim->period_s) : "none") << " | "
         << (predicted.empty() ? "-" : f(predicted[0].amplitude, 4)) << " | "
         << (sim ? f(sim->amplitude, 4) : "-") << " | "
         << (predicted.empty() ? "-" : f(predicted[0].output_amplitude, 4)) << " | "
         << (sim ? f(sim->output_amplitude, 4) : "-") << " |\n";
    }
  }
  md << "\nThe seed's statements hold: the integrating process under a PID limit-cycles, the "
        "stable one does not; the period does not depend on d and the amplitude is proportional "
        "to it (eq. 3 depends on d/a only).\n\n";
}

void load_section(std::ostringstream& md) {
  md << "### The seed's claim: 10 % backlash adds 50 % to the peak error and 100 % to the IAE "
        "at load disturbances\n\n"
     << "1/(1+s)^4 under its Z-N PID, setpoint 1 at t = 0, a load step L at the process input "
        "at t = 60 s, 150 s in all; peak |r - y| and IAE after the load step. The controller "
        "output sits inside the gap when the load arrives, so the sign of L matters.\n\n"
     << "| load L | peak error d = 0 | d = 0.1 | change | IAE d = 0 | d = 0.1 | change |\n"
     << "| --- | --- | --- | --- | --- | --- | --- |\n";
  for (const double load : {-2.0, -1.0, -0.5, 0.5, 1.0, 2.0}) {
    StepMetrics m[2];
    for (int i = 0; i < 2; ++i) {
      ServoSetup s;
      s.pid = zn_pid(kP2);
      s.duration_s = 150.0;
      s.load_time_s = 60.0;
      s.load = load;
      s.backlash_deadband = i == 0 ? 0.0 : 0.1;
      m[i] = step_metrics(run_servo(kP2, s), s);
    }
    md << "| " << f(load, 1) << " | " << f(m[0].peak_error_after_load_step) << " | "
       << f(m[1].peak_error_after_load_step) << " | "
       << pct((m[1].peak_error_after_load_step / m[0].peak_error_after_load_step - 1.0) * 100.0)
       << " | " << f(m[0].iae_after_load_step) << " | " << f(m[1].iae_after_load_step) << " | "
       << pct((m[1].iae_after_load_step / m[0].iae_after_load_step - 1.0) * 100.0) << " |\n";
  }
  md << "\n";
}

void ball_screw_section(std::ostringstream& md, const std::filesystem::path& figures) {
  const BallScrewParams p = load_ball_screw(data_file("config/ball-screw.yaml"));
  const BallScrewSetup setup;
  const BallScrewStudy st = ball_screw_study(p, setup);
  md << "### The ball-screw table\n\n"
     << "`balancer-lab ball-screw` (config/ball-screw.yaml: every value an assumption, stated "
        "there): position loop on the table's 1 um scale at 1 kHz, the PID tuned the way it is "
        "done on a machine, by a relay experiment (h = "
     << f(setup.relay_V, 1) << " V) and the Z-N table; then a " << f(setup.setpoint_m * 1e3, 1)
     << " mm step, " << f(setup.duration_s, 1) << " s, hunting measured on its second half. "
     << "Backlash between nut and table: " << f(p.backlash_m * 1e6, 1) << " um.\n\n"
     << "| axis | relay Ku (V/m) | Tu (ms) | Kp | Ki | Kd | overshoot | settling (ms) | hunting "
        "amplitude (um) | period (ms) |\n"
     << "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n";
  const auto row = [&](const char* name, const RelayResult* r, const PidParams& k,
                       const StepMetrics& m, const std::optional<Oscillation>& h) {
    md << "| " << name << " | " << (r ? f(r->ku, 0) : "-") << " | "
       << (r ? f(r->tu_s * 1e3, 1) : "-") << " | " << f(k.kp, 0) << " | " << f(k.ki, 0) << " | "
       << f(k.kd, 1) << " | " << f(m.overshoot_pct, 1) << " % | " << f(m.settling_time_s * 1e3, 0)
       << " | " << (h ? f(h->amplitude * 1e6, 1) : "none") << " | "
       << (h ? f(h->period_s * 1e3, 1) : "-") << " |\n";
  };
  row("no backlash", &st.rigid.relay, st.rigid.pid, st.rigid.metrics, st.rigid.hunting);
  row("backlash, tuned on it", &st.backlash.relay, st.backlash.pid, st.backlash.metrics,
      st.backlash.hunting);
  row("backlash, PID of the rigid axis", nullptr, st.rigid.pid, st.worn_metrics, st.worn_hunting);
  md << "\nWith the gap inside the loop (between the driven nut and the measured table) the "
        "relay sees more phase lag, so Ku falls and Tu grows: the opposite of a gap at the "
        "plant's input. Either way the axis, an integrating process under a PID, hunts around "
        "the setpoint with an amplitude of the order of half the gap, as the describing-function "
        "argument predicts; without backlash it settles.\n\n";
  if (!figures.empty()) {
    plot_step_responses(figures / "ball-screw-step.png", "ball-screw table, 1 mm step",
                        {{"no backlash", st.rigid.trace},
                         {"backlash, tuned on it", st.backlash.trace},
                         {"backlash, PID of the rigid axis", st.worn_trace}});
  }
}

}  // namespace

std::string servo_results_markdown(const std::filesystem::path& figures) {
  std::ostringstream md;
  ultimate_section(md);
  relay_section(md);
  step_section(md, figures);
  limit_cycle_section(md);
  load_section(md);
  ball_screw_section(md, figures);
  if (!figures.empty()) {
    plot_nyquist(figures / "nyquist-p1.png", "e^{-0.2s}/(s(1+0.8s)), Z-N PID, d = 0.1", kP1,
                 zn_pid(kP1), 0.1);
    plot_nyquist(figures / "nyquist-p2.png", "1/(1+s)^4, Z-N PID, d = 0.05", kP2, zn_pid(kP2),
                 0.05);
  }
  return md.str();
}

}  // namespace balancer
