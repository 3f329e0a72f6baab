#pragma once
// Servo and process loops of the backlash study (seed 001): a PID (control/pid) closing the loop
// around a transfer-function plant (sim/tf_plant) with backlash, noise and load steps, the
// relay experiment of Astrom and Hagglund, and what is measured on them.

#include <optional>
#include <vector>

#include "balancer/control/pid.hpp"
#include "balancer/servo/frequency_analysis.hpp"
#include "balancer/servo/servo_plant.hpp"
#include "balancer/servo/tf_plant.hpp"
#include "balancer/servo/transfer_function.hpp"

namespace balancer {

struct ServoSetup {
  PidParams pid;  ///< period_s is the sample period of loop and plant
  double duration_s = 60.0;
  double setpoint = 1.0;  ///< step at t = 0 (0: regulation only)
  double backlash_deadband = 0.0;
  double noise_std = 0.0;
  std::uint64_t seed = 1;
  double load_time_s = -1.0;  ///< a load step at the process input; < 0: none
  double load = 0.0;
};

struct ServoTrace {
  std::vector<double> t, r, y, y_true, u, ub;  ///< y: measured (with noise)
};
/// The loop around any plant (its own backlash and noise; those of the setup are not used).
[[nodiscard]] ServoTrace run_servo(ServoPlant& plant, const ServoSetup& s);
/// The loop around G(s) as a TfPlant with the setup's backlash, noise and seed. Set-up errors
/// throw; the run is deterministic for a seed.
[[nodiscard]] ServoTrace run_servo(const TransferFunction& g, const ServoSetup& s);

/// Step-response figures on the noiseless output. Definitions: rise time 10 % -> 90 % of the
/// setpoint (first crossings); peak time at the maximum; overshoot = (max - r) / r; settling
/// time: last time |y - r| > 2 % of r (0 if never); IAE = integral of |r - y| over the run;
/// steady-state error r - mean(y) over the last 10 % before the load step (or of the run); peak
/// error after the load step = max |r - y| after it (0 without one).
struct StepMetrics {
  double rise_time_s = 0.0, peak_time_s = 0.0, overshoot_pct = 0.0, settling_time_s = 0.0;
  double iae = 0.0, steady_state_error = 0.0, peak_error_after_load_step = 0.0;
  double iae_after_load_step = 0.0;
};
[[nodiscard]] StepMetrics step_metrics(const ServoTrace& tr, const ServoSetup& s);

/// A sustained oscillation measured on the last half of a signal: amplitude (max - min)/2 and
/// period (mean spacing of upward crossings of the mean). Empty if it has died out (amplitude
/// below `floor`) or crosses fewer than 3 times.
struct Oscillation {
  double amplitude = 0.0;
  double period_s = 0.0;
};
[[nodiscard]] std::optional<Oscillation> measure_oscillation(const std::vector<double>& t,
                                                             const std::vector<double>& x,
                                                             double floor);

/// The loop of `pid` around g with a backlash of dead band d at the plant input, from rest,
/// simulated for duration_s: the oscillation of the controller output u (the amplitude harmonic
/// balance predicts, before the backlash; its period) and of the plant output, measured on the
/// second half. Empty if either has died out (floors 1e-3 d and 1e-6 d).
struct SimulatedLimitCycle {
  double amplitude = 0.0;
  double output_amplitude = 0.0;
  double period_s = 0.0;
};
[[nodiscard]] std::optional<SimulatedLimitCycle> simulate_limit_cycle(const TransferFunction& g,
                                                                      const PidParams& pid,
                                                                      double deadband,
                                                                      double duration_s);

/// The first harmonic of the last half of a signal: its frequency (the spectrum's highest peak,
/// refined by maximising the single-tone projection) and amplitude (that of the fundamental, as
/// the describing-function analysis of the relay assumes; noise averages out of it).
[[nodiscard]] Oscillation first_harmonic(const std::vector<double>& t,
                                         const std::vector<double>& x);

/// Relay feedback (Astrom-Hagglund): u = +h / -h on the sign of -y with hysteresis e, through
/// the plant's backlash, with measurement noise. Ku = 4 h / (pi a), Tu = the oscillation period,
/// a and Tu from the first harmonic of the measured output.
struct RelaySetup {
  double relay = 1.0;              ///< h
  double hysteresis = 0.0;         ///< e
  double backlash_deadband = 0.0;  ///< these four: for the TfPlant the setup builds
  double noise_std = 0.0;
  std::uint64_t seed = 1;
  double period_s = 0.01;
  double duration_s = 200.0;
};
struct RelayResult {
  double amplitude = 0.0;       ///< a, first harmonic of the measured plant output
  double peak_amplitude = 0.0;  ///< (max - min) / 2 of the measured output, noise included
  double period_s = 0.0;
  double ku = 0.0;
  double tu_s = 0.0;
};
/// On any plant (relay, hysteresis and duration of the setup; the plant has its own backlash,
/// noise and period). Throws std::runtime_error if no steady oscillation forms.
[[nodiscard]] RelayResult relay_experiment(ServoPlant& plant, const RelaySetup& s);
/// On G(s) as a TfPlant with the setup's backlash, noise, seed and period.
[[nodiscard]] RelayResult relay_experiment(const TransferFunction& g, const RelaySetup& s);

/// The PID of a Z-N rule with the derivative filtered (Tf = Td / 10) for a sample period.
[[nodiscard]] PidParams pid_from(const ZnGains& z, double period_s);

}  // namespace balancer
