#include "balancer/servo/ball_screw_study.hpp"

#include <numbers>

namespace balancer {
namespace {

BallScrewCase tune_and_step(const BallScrewParams& p, const BallScrewSetup& s) {
  BallScrewCase c;
  {
    BallScrewTable table(p);
    RelaySetup r;
    r.relay = s.relay_V;
    r.duration_s = s.relay_duration_s;
    c.relay = relay_experiment(table, r);
  }
  const UltimatePoint u{2.0 * std::numbers::pi / c.relay.tu_s, c.relay.ku, c.relay.tu_s};
  c.pid = pid_from(ziegler_nichols(u).pid, p.period_s);
  c.pid.output_min = -p.supply_V;
  c.pid.output_max = p.supply_V;
  BallScrewTable table(p);
  ServoSetup st;
  st.pid = c.pid;
  st.duration_s = s.duration_s;
  st.setpoint = s.setpoint_m;
  c.trace = run_servo(table, st);
  c.metrics = step_metrics(c.trace, st);
  // Hunting: more than the scale's resolution, on the table position.
  c.hunting = measure_oscillation(c.trace.t, c.trace.y_true, p.encoder_resolution_m);
  return c;
}

}  // namespace

BallScrewStudy ball_screw_study(const BallScrewParams& p, const BallScrewSetup& s) {
  BallScrewStudy out;
  BallScrewParams rigid = p;
  rigid.backlash_m = 0.0;
  out.rigid = tune_and_step(rigid, s);
  out.backlash = tune_and_step(p, s);
  BallScrewTable table(p);
  ServoSetup st;
  st.pid = out.rigid.pid;
  st.duration_s = s.duration_s;
  st.setpoint = s.setpoint_m;
  out.worn_trace = run_servo(table, st);
  out.worn_metrics = step_metrics(out.worn_trace, st);
  out.worn_hunting =
      measure_oscillation(out.worn_trace.t, out.worn_trace.y_true, p.encoder_resolution_m);
  return out;
}

}  // namespace balancer
